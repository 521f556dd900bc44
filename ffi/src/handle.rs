//! Objects in caller memory, with magic-tagged handles (DESIGN.md section 4).
//!
//! The C caller owns the memory: it asks `consim_X_footprint` (or uses the
//! `CONSIM_X_FOOTPRINT` macro for a static array), passes the block to `consim_X_init`, and
//! gets back a handle that is simply the start of the block. The block begins with a [`Slot`]:
//! a magic tag naming the object type, then the object's fixed-size state. Objects whose size
//! depends on their configuration keep their arrays in an `f32` *arena* that follows the slot
//! at a fixed offset ([`Object::HEADER_BYTES`]), so a C macro can compute the footprint.
//!
//! A handle is accepted only if it is non-NULL, aligned to `CONSIM_ALIGN`, and its tag is the
//! type's live tag; `consim_X_deinit` overwrites the tag with [`FREED`], so any later use
//! (or a second deinit) gives `CONSIM_STATUS_INVALID_HANDLE`. The slot holds no pointers, so
//! an object stays valid if the caller moves its memory with `memcpy`.

use crate::check::Out;
use crate::status::consim_status_t::{self, *};
use crate::version::CONSIM_ALIGN;
use core::mem::{align_of, size_of};

/// Tag written over a live tag by `deinit`.
pub(crate) const FREED: u32 = 0xDEAD_F4EE;

/// A type that lives in caller memory behind a handle.
pub(crate) trait Object: Sized {
    /// The live tag of this type (distinct for every type).
    const MAGIC: u32;
    /// Bytes reserved for the slot (tag + state) before the arena; a multiple of
    /// `CONSIM_ALIGN`, at least `size_of::<Slot<Self>>()` (checked at compile time by
    /// [`assert_layout`]). Also the whole footprint of objects without an arena.
    const HEADER_BYTES: usize;
    /// Number of `f32` in this object's arena (0 for objects without one).
    fn arena_floats(&self) -> usize {
        0
    }
}

/// The start of an object's memory: tag, then state.
#[repr(C)]
pub(crate) struct Slot<T> {
    magic: u32,
    _reserved: u32,
    value: T,
}

/// Compile-time layout check of an [`Object`]; use as `const _: () = assert_layout::<T>();`.
pub(crate) const fn assert_layout<T: Object>() {
    assert!(size_of::<Slot<T>>() <= T::HEADER_BYTES);
    assert!(T::HEADER_BYTES % CONSIM_ALIGN == 0);
    assert!(align_of::<Slot<T>>() <= CONSIM_ALIGN);
}

/// Footprint in bytes of an object with `arena_floats` floats of arena, or `None` on overflow.
pub(crate) const fn footprint<T: Object>(arena_floats: usize) -> Option<usize> {
    match arena_floats.checked_mul(size_of::<f32>()) {
        Some(b) => match b.checked_add(T::HEADER_BYTES) {
            // Round up to CONSIM_ALIGN so arrays of objects stay aligned.
            Some(t) => match t.checked_add(CONSIM_ALIGN - 1) {
                Some(u) if u <= isize::MAX as usize => Some(u / CONSIM_ALIGN * CONSIM_ALIGN),
                _ => None,
            },
            None => None,
        },
        None => None,
    }
}

/// Writes `value` into `mem` and returns the handle through `out`.
///
/// Checks, in order: `mem` and `out` non-NULL; `mem` aligned to `CONSIM_ALIGN`; `mem_len` at
/// least the object's footprint. Nothing is written unless all pass.
///
/// # Safety
/// `mem` must be valid for writes of `mem_len` bytes and not in use by another live object;
/// `out` must be valid for writing one pointer.
pub(crate) unsafe fn init<T: Object, H>(
    mem: *mut core::ffi::c_void,
    mem_len: usize,
    value: T,
    out: *mut *mut H,
) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let out = tri!(unsafe { Out::new(out) });
    if mem.is_null() {
        return CONSIM_STATUS_NULL_POINTER;
    }
    if (mem as usize) % CONSIM_ALIGN != 0 {
        return CONSIM_STATUS_MISALIGNED;
    }
    let Some(need) = footprint::<T>(value.arena_floats()) else {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    };
    if mem_len < need {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    let slot = mem.cast::<Slot<T>>();
    // SAFETY: mem is non-NULL, aligned to CONSIM_ALIGN ≥ align_of::<Slot<T>>() (assert_layout)
    // and holds ≥ HEADER_BYTES ≥ size_of::<Slot<T>>() writable bytes (checked above).
    unsafe {
        slot.write(Slot {
            magic: T::MAGIC,
            _reserved: 0,
            value,
        })
    };
    out.write(mem.cast());
    CONSIM_STATUS_OK
}

/// Checks a handle and returns the object it names.
///
/// # Safety
/// If `h` is non-NULL it must point to memory readable for `HEADER_BYTES` bytes that the
/// caller passed to `init` (a handle of any type, or of a de-initialised object, is caught by
/// the tag; memory that was never passed to any init is caught with overwhelming probability).
pub(crate) unsafe fn get<'a, T: Object, H>(h: *mut H) -> Result<&'a mut T, consim_status_t> {
    if h.is_null() {
        return Err(CONSIM_STATUS_NULL_POINTER);
    }
    if (h as usize) % CONSIM_ALIGN != 0 {
        return Err(CONSIM_STATUS_MISALIGNED);
    }
    let slot = h.cast::<Slot<T>>();
    // SAFETY: h is non-NULL and aligned; reading the leading u32 tag is in bounds of any
    // object's memory (every footprint is ≥ 8 bytes).
    let magic = unsafe { core::ptr::addr_of!((*slot).magic).read() };
    if magic != T::MAGIC {
        return Err(CONSIM_STATUS_INVALID_HANDLE);
    }
    // SAFETY: the tag proves `init::<T>` wrote a valid Slot<T> here and no deinit happened.
    Ok(unsafe { &mut (*slot).value })
}

/// Checks a handle and returns the object together with its arena.
///
/// # Safety
/// As [`get`]; additionally the memory must still be the `mem_len ≥ footprint` bytes given to
/// `init`.
pub(crate) unsafe fn get_with_arena<'a, T: Object, H>(
    h: *mut H,
) -> Result<(&'a mut T, &'a mut [f32]), consim_status_t> {
    // SAFETY: forwarded.
    let obj: &'a mut T = unsafe { get::<T, H>(h)? };
    let n = obj.arena_floats();
    // SAFETY: init checked that the block holds HEADER_BYTES + 4·n bytes; HEADER_BYTES is a
    // multiple of CONSIM_ALIGN, so the arena is aligned for f32; it does not overlap the slot.
    let arena = unsafe {
        core::slice::from_raw_parts_mut(h.cast::<u8>().add(T::HEADER_BYTES).cast::<f32>(), n)
    };
    Ok((obj, arena))
}

/// De-initialises a handle: overwrites its tag with [`FREED`].
///
/// # Safety
/// As [`get`].
pub(crate) unsafe fn deinit<T: Object, H>(h: *mut H) -> consim_status_t {
    // SAFETY: forwarded.
    tri!(unsafe { get::<T, H>(h) });
    let slot = h.cast::<Slot<T>>();
    // SAFETY: `get` just validated that a live Slot<T> is here.
    unsafe { core::ptr::addr_of_mut!((*slot).magic).write(FREED) };
    CONSIM_STATUS_OK
}

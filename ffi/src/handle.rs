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
//!
//! Memory changed behind the library's back is caught before any use: `init` records the
//! arena length (in floats, hence the memory the object may touch) in the slot together with
//! a seal (a mix of the tag and that length). `get` accepts a slot only if the seal matches,
//! the state's own configuration still asks for exactly the recorded arena, and the state is
//! internally consistent ([`Object::consistent`]: configuration in range, counters within
//! capacities); otherwise it gives `CONSIM_STATUS_CORRUPT` and touches nothing. So no
//! corruption of the header can make the library read or write outside the memory given to
//! `init`. `init` zeroes the whole footprint first, so unused bytes are reproducible.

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
    /// Whether the state is one that `init` and the methods can produce (configuration in
    /// range, counters within capacities). Checked by [`get`] before every use, and before
    /// [`Object::arena_floats`] (which may overflow on sizes out of range).
    fn consistent(&self) -> bool {
        true
    }
}

/// The start of an object's memory: tag, then state.
#[repr(C)]
pub(crate) struct Slot<T> {
    magic: u32,
    /// [`seal`] of `magic` and `arena_floats`.
    seal: u32,
    /// Arena length in floats, fixed at init (the memory bound of every later view).
    arena_floats: u64,
    value: T,
}

/// Bytes of the slot before the object's state (tag, seal, recorded arena length).
pub const SLOT_PREFIX_BYTES: usize = 16;

/// The seal of a slot: the low half of SplitMix64's finaliser (a bijection of `u64`) of the
/// tag and the arena length, so any change of either is caught (but for a 2^-32 chance).
const fn seal(magic: u32, arena_floats: u64) -> u32 {
    let mut z = arena_floats ^ ((magic as u64) << 32) ^ 0x9E37_79B9_7F4A_7C15;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    z as u32
}

/// Compile-time layout check of an [`Object`]; use as `const _: () = assert_layout::<T>();`.
pub(crate) const fn assert_layout<T: Object>() {
    assert!(size_of::<Slot<T>>() <= T::HEADER_BYTES);
    assert!(core::mem::offset_of!(Slot<T>, value) == SLOT_PREFIX_BYTES);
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
/// Checks, in order: `out` and `mem` non-NULL; `mem` aligned to `CONSIM_ALIGN`; `mem_len` at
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
    let floats = value.arena_floats();
    // SAFETY: forwarded from this function's contract.
    unsafe { init_with(mem, mem_len, floats, |_| Ok(value), out) }
}

/// Checks `out`, `mem` and `mem_len` for an object with `arena_floats` floats of arena,
/// zeroes the whole footprint, lets `make` build the object over its (zeroed) arena, then
/// writes the sealed slot and returns the handle through `out`.
///
/// Nothing is written if a check fails. If `make` fails the footprint is left zeroed (no
/// handle is returned, so no object exists there).
///
/// # Safety
/// As [`init`].
pub(crate) unsafe fn init_with<T: Object, H>(
    mem: *mut core::ffi::c_void,
    mem_len: usize,
    arena_floats: usize,
    make: impl FnOnce(&mut [f32]) -> Result<T, consim_status_t>,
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
    let Some(need) = footprint::<T>(arena_floats) else {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    };
    if mem_len < need {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    // SAFETY: mem is valid for writes of mem_len ≥ need bytes (contract, checked above).
    unsafe { core::ptr::write_bytes(mem.cast::<u8>(), 0, need) };
    // SAFETY: the block holds HEADER_BYTES + 4·arena_floats ≤ need bytes, now initialised
    // (zeroed, a valid f32 pattern); HEADER_BYTES is a multiple of CONSIM_ALIGN, so the arena
    // is aligned for f32; it does not overlap the slot, which is written only after `make`.
    let arena = unsafe {
        core::slice::from_raw_parts_mut(
            mem.cast::<u8>().add(T::HEADER_BYTES).cast::<f32>(),
            arena_floats,
        )
    };
    let value = tri!(make(arena));
    if value.arena_floats() != arena_floats {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    let recorded = arena_floats as u64;
    let slot = mem.cast::<Slot<T>>();
    // SAFETY: mem is non-NULL, aligned to CONSIM_ALIGN ≥ align_of::<Slot<T>>() (assert_layout)
    // and holds ≥ HEADER_BYTES ≥ size_of::<Slot<T>>() writable bytes (checked above). Field by
    // field, so a padding byte after the state (on some targets) keeps the zero written above
    // instead of a byte of a stack temporary.
    unsafe {
        core::ptr::addr_of_mut!((*slot).magic).write(T::MAGIC);
        core::ptr::addr_of_mut!((*slot).seal).write(seal(T::MAGIC, recorded));
        core::ptr::addr_of_mut!((*slot).arena_floats).write(recorded);
        core::ptr::addr_of_mut!((*slot).value).write(value);
    }
    out.write(mem.cast());
    CONSIM_STATUS_OK
}

/// An [`Object`] without an arena that can be built in place ([`init_in_place`]): a constant
/// blank value to write first, then filled through `&mut` (so the object, e.g. a 1.9 KB
/// world, never passes through the stack by value).
pub(crate) trait Blank: Object {
    /// The blank state written over the zeroed footprint before it is filled.
    const BLANK: Self;
}

/// As [`init_with`] for an object without an arena, built in place: checks `out`, `mem` and
/// `mem_len`, zeroes the footprint, writes [`Blank::BLANK`] into the slot, lets `fill` build
/// the object there through `&mut`, then writes the tag and seal and returns the handle.
///
/// Nothing is written if a check fails; if `fill` fails the footprint is zeroed again (no
/// handle is returned, so no object exists there).
///
/// # Safety
/// As [`init`].
pub(crate) unsafe fn init_in_place<T: Blank, H>(
    mem: *mut core::ffi::c_void,
    mem_len: usize,
    fill: impl FnOnce(&mut T) -> Result<(), consim_status_t>,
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
    let need = T::HEADER_BYTES;
    if mem_len < need {
        return CONSIM_STATUS_BUFFER_TOO_SMALL;
    }
    // SAFETY: mem is valid for writes of mem_len ≥ need bytes (contract, checked above).
    unsafe { core::ptr::write_bytes(mem.cast::<u8>(), 0, need) };
    let slot = mem.cast::<Slot<T>>();
    // SAFETY: mem is non-NULL, aligned to CONSIM_ALIGN ≥ align_of::<Slot<T>>() (assert_layout)
    // and holds ≥ HEADER_BYTES ≥ size_of::<Slot<T>>() writable bytes (checked above); the
    // tag is still 0 (zeroed), so no handle names this memory while `fill` runs.
    let value = unsafe {
        let v = core::ptr::addr_of_mut!((*slot).value);
        v.write(T::BLANK);
        &mut *v
    };
    if let Err(e) = fill(value) {
        // SAFETY: as the first zeroing.
        unsafe { core::ptr::write_bytes(mem.cast::<u8>(), 0, need) };
        return e;
    }
    if value.arena_floats() != 0 {
        // SAFETY: as the first zeroing.
        unsafe { core::ptr::write_bytes(mem.cast::<u8>(), 0, need) };
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    // SAFETY: the slot's prefix fields are plain integers inside the checked block.
    unsafe {
        core::ptr::addr_of_mut!((*slot).magic).write(T::MAGIC);
        core::ptr::addr_of_mut!((*slot).seal).write(seal(T::MAGIC, 0));
        core::ptr::addr_of_mut!((*slot).arena_floats).write(0);
    }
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
    // object's memory (every footprint is ≥ 16 bytes).
    let magic = unsafe { core::ptr::addr_of!((*slot).magic).read() };
    if magic != T::MAGIC {
        return Err(CONSIM_STATUS_INVALID_HANDLE);
    }
    // SAFETY: the tag says `init::<T>` wrote a Slot<T> here; the seal and the recorded
    // length are plain integers (any bit pattern is valid), read before the state.
    let (sealed, recorded) = unsafe {
        (
            core::ptr::addr_of!((*slot).seal).read(),
            core::ptr::addr_of!((*slot).arena_floats).read(),
        )
    };
    if sealed != seal(magic, recorded) {
        return Err(CONSIM_STATUS_CORRUPT);
    }
    // SAFETY: the tag proves `init::<T>` wrote a valid Slot<T> here and no deinit happened.
    // Every state type is plain data (integers, floats, and field-less enums or bools whose
    // bytes are only ever written by the library); `consistent` then checks its values.
    let value = unsafe { &mut (*slot).value };
    // `consistent` first: it bounds the sizes that `arena_floats` multiplies.
    if !value.consistent() || value.arena_floats() as u64 != recorded {
        return Err(CONSIM_STATUS_CORRUPT);
    }
    Ok(value)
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
    // SAFETY: init checked that the block holds HEADER_BYTES + 4·n bytes (`get` checked that
    // n is still the length recorded, under seal, at init); HEADER_BYTES is a multiple of
    // CONSIM_ALIGN, so the arena is aligned for f32; it does not overlap the slot.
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

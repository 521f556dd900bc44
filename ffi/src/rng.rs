//! `consim_rng_t`: a seeded random stream in caller memory (xoshiro128++, the core's
//! [`consim_core::rng::Rng`]). It is the first object of the handle pattern and gives C code
//! the same random numbers the core uses internally.

use crate::check::{output, Out};
use crate::handle::{self, assert_layout, Object};
use crate::status::consim_status_t::{self, *};
use consim_core::rng::{Rng, StreamId, MAX_STREAM};
use core::ffi::c_void;

/// Bytes of memory a `consim_rng_t` needs (equals `consim_rng_footprint`, tested).
pub const CONSIM_RNG_FOOTPRINT: usize = 32;

/// Opaque handle of a random stream; points into memory the caller owns.
pub struct consim_rng_t {
    _private: [u8; 0],
}

impl Object for Rng {
    const MAGIC: u32 = 0xC515_0001;
    const HEADER_BYTES: usize = CONSIM_RNG_FOOTPRINT;
}
const _: () = assert_layout::<Rng>();

/// Writes the number of bytes a `consim_rng_t` needs to `*out_bytes` (always
/// `CONSIM_RNG_FOOTPRINT`).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` if `out_bytes` is NULL, `CONSIM_STATUS_MISALIGNED`
/// if it is not aligned for `size_t`.
///
/// # Safety
/// `out_bytes` must be NULL or valid for writing one `size_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_rng_footprint(out_bytes: *mut usize) -> consim_status_t {
    // SAFETY: forwarded from this function's contract.
    let out = tri!(unsafe { Out::new(out_bytes) });
    out.write(CONSIM_RNG_FOOTPRINT);
    CONSIM_STATUS_OK
}

/// Creates random stream `stream` (0..=255) of `seed` in `mem` and writes its handle to
/// `*out_rng`.
///
/// Stream `k` is the seed's xoshiro128++ generator advanced by `k` jumps of 2^64 steps, so
/// streams of one seed never overlap. The core's own streams are 0..=9 (prior, MCMC,
/// resampling, user, simulator, expert, query, network init, training, rollout); 32 and above
/// are free for the caller.
///
/// Ownership: `mem` stays the caller's; the handle is valid until `consim_rng_deinit` or
/// until the memory is reused. No allocation.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER` (`mem` or `out_rng` NULL), `CONSIM_STATUS_MISALIGNED`
/// (`mem` not aligned to `CONSIM_ALIGN`), `CONSIM_STATUS_BUFFER_TOO_SMALL`
/// (`mem_len < CONSIM_RNG_FOOTPRINT`), `CONSIM_STATUS_INVALID_ARGUMENT` (`stream > 255`).
/// Nothing is written on error.
///
/// # Safety
/// `mem` must be valid for writes of `mem_len` bytes and not hold another live object;
/// `out_rng` must be NULL or valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn consim_rng_init(
    mem: *mut c_void,
    mem_len: usize,
    seed: u64,
    stream: u32,
    out_rng: *mut *mut consim_rng_t,
) -> consim_status_t {
    if stream > MAX_STREAM {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    // SAFETY: forwarded from this function's contract.
    unsafe { handle::init(mem, mem_len, Rng::stream(seed, StreamId(stream)), out_rng) }
}

/// De-initialises `rng`; any later use of the handle gives `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`.
/// The memory is the caller's again.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT` (not a live `consim_rng_t`, e.g. a second deinit).
///
/// # Safety
/// `rng` must be NULL or point to at least `CONSIM_RNG_FOOTPRINT` readable and writable bytes.
#[no_mangle]
pub unsafe extern "C" fn consim_rng_deinit(rng: *mut consim_rng_t) -> consim_status_t {
    // SAFETY: forwarded.
    unsafe { handle::deinit::<Rng, _>(rng) }
}

/// Draws the next 32 random bits into `*out`.
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`. On error neither `*out` nor the stream changes.
///
/// # Safety
/// `rng` as for `consim_rng_deinit`; `out` NULL or valid for writing one `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn consim_rng_next_u32(
    rng: *mut consim_rng_t,
    out: *mut u32,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { Out::new(out) });
    // SAFETY: forwarded.
    let r = tri!(unsafe { handle::get::<Rng, _>(rng) });
    out.write(r.next_u32());
    CONSIM_STATUS_OK
}

/// Fills `out[0..len]` with uniform numbers on [0, 1) (multiples of 2^-24).
///
/// Errors: `CONSIM_STATUS_NULL_POINTER`, `CONSIM_STATUS_MISALIGNED`,
/// `CONSIM_STATUS_INVALID_HANDLE`, `CONSIM_STATUS_CORRUPT`, `CONSIM_STATUS_INVALID_ARGUMENT` (`len` so large that the
/// byte size overflows). `len == 0` is allowed and draws nothing. On error nothing changes.
///
/// # Safety
/// `rng` as for `consim_rng_deinit`; `out` valid for writing `len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_rng_fill_uniform(
    rng: *mut consim_rng_t,
    out: *mut f32,
    len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, len) });
    // SAFETY: forwarded.
    let r = tri!(unsafe { handle::get::<Rng, _>(rng) });
    out.iter_mut().for_each(|v| *v = r.uniform());
    CONSIM_STATUS_OK
}

/// Fills `out[0..len]` with independent standard normal numbers (Marsaglia's polar method in
/// single precision with the core's own logarithm: the same bits on every target).
///
/// Errors and safety: as `consim_rng_fill_uniform`.
///
/// # Safety
/// `rng` as for `consim_rng_deinit`; `out` valid for writing `len` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_rng_fill_normal(
    rng: *mut consim_rng_t,
    out: *mut f32,
    len: usize,
) -> consim_status_t {
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, len) });
    // SAFETY: forwarded.
    let r = tri!(unsafe { handle::get::<Rng, _>(rng) });
    r.fill_normal(out);
    CONSIM_STATUS_OK
}

/// Writes one point drawn uniformly from the unit ball of dimension `dim` to `out[0..dim]`:
/// the prior over reward weights `w` of the thesis (section 5.3, ‖w‖ ≤ 1).
///
/// Errors: as `consim_rng_fill_uniform`, plus `CONSIM_STATUS_INVALID_ARGUMENT` for
/// `dim == 0`. On error nothing changes.
///
/// # Safety
/// `rng` as for `consim_rng_deinit`; `out` valid for writing `dim` floats.
#[no_mangle]
pub unsafe extern "C" fn consim_rng_unit_ball(
    rng: *mut consim_rng_t,
    out: *mut f32,
    dim: usize,
) -> consim_status_t {
    if dim == 0 {
        return CONSIM_STATUS_INVALID_ARGUMENT;
    }
    // SAFETY: forwarded.
    let out = tri!(unsafe { output(out, dim) });
    // SAFETY: forwarded.
    let r = tri!(unsafe { handle::get::<Rng, _>(rng) });
    tri_core!(r.unit_ball(out));
    CONSIM_STATUS_OK
}

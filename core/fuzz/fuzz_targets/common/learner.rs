//! A small learner for the learner fuzz targets, and its saved bytes. Shared by the targets
//! through `#[path]` (each target is its own binary).

use consim::learner::*;
use consim::status::consim_status_t::*;

/// A learner in `mem` (aligned, large enough) of the default configuration for `method`
/// (overtaking) with 16 samples, a 16-row evidence store, no synthesis and 2 candidates, as
/// `change` then adjusts it.
pub fn learner(
    mem: &mut [u64],
    method: u32,
    change: impl FnOnce(&mut consim_learner_config_t),
) -> *mut consim_learner_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    unsafe {
        assert_eq!(
            consim_learner_config_default(method, 0, c.as_mut_ptr()),
            CONSIM_STATUS_OK
        )
    };
    // SAFETY: written on success.
    let mut c = unsafe { c.assume_init() };
    c.posterior.samples = 16;
    c.posterior.evidence_capacity = 16;
    c.max_candidates = 2;
    c.synthesis.horizon = 0;
    change(&mut c);
    let mut h = std::ptr::null_mut();
    // SAFETY: `mem` is aligned and large enough (checked by init).
    let s = unsafe { consim_learner_init(mem.as_mut_ptr().cast(), mem.len() * 8, &c, &mut h) };
    assert_eq!(s, CONSIM_STATUS_OK);
    h
}

/// The learner's saved bytes.
pub fn save(h: *mut consim_learner_t) -> Vec<u8> {
    let mut n = 0usize;
    // SAFETY: valid handle and pointers.
    unsafe { assert_eq!(consim_learner_save_size(h, &mut n), CONSIM_STATUS_OK) };
    let mut b = vec![0u8; n];
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            consim_learner_save(h, b.as_mut_ptr(), n, &mut n),
            CONSIM_STATUS_OK
        )
    };
    b
}

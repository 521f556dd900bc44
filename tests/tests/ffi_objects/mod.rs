//! Objects of the C API built through the C API, in guarded memory, shared by the C-ABI
//! tests (`hardening.rs`, `robustness.rs`).
#![allow(dead_code)]

use consim::bnn::*;
use consim::posterior::*;
use consim::rng::*;
use consim::status::consim_status_t::{self, *};
use std::ptr::null_mut;

/// Bytes after every object's footprint that must never change (an out-of-bounds write by a
/// call on a corrupted header lands here).
pub const GUARD: usize = 4096;
pub const GUARD_BYTE: u8 = 0xA5;

/// Object memory (8-aligned) followed by a guard zone.
pub struct Block {
    pub words: Vec<u64>,
    pub len: usize,
}

impl Block {
    pub fn new(len: usize, fill: u8) -> Block {
        let words = (len + GUARD).div_ceil(8);
        let mut b = Block {
            words: vec![0; words],
            len,
        };
        b.bytes_mut().fill(fill);
        let l = b.len;
        b.bytes_mut()[l..].fill(GUARD_BYTE);
        b
    }
    pub fn ptr(&mut self) -> *mut std::ffi::c_void {
        self.words.as_mut_ptr().cast()
    }
    pub fn bytes(&self) -> &[u8] {
        // SAFETY: a Vec<u64> of `words` elements holds 8·words initialised bytes.
        unsafe { std::slice::from_raw_parts(self.words.as_ptr().cast(), self.words.len() * 8) }
    }
    pub fn bytes_mut(&mut self) -> &mut [u8] {
        // SAFETY: as above, uniquely borrowed.
        unsafe {
            std::slice::from_raw_parts_mut(self.words.as_mut_ptr().cast(), self.words.len() * 8)
        }
    }
    pub fn object(&self) -> &[u8] {
        &self.bytes()[..self.len]
    }
    pub fn guard_intact(&self) -> bool {
        self.bytes()[self.len..self.len + GUARD]
            .iter()
            .all(|b| *b == GUARD_BYTE)
    }
}

pub fn posterior_config() -> consim_posterior_config_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    let s = unsafe { consim_posterior_config_default(3, 16, 8, c.as_mut_ptr()) };
    assert_eq!(s, CONSIM_STATUS_OK);
    // SAFETY: written on OK.
    unsafe { c.assume_init() }
}

pub fn new_posterior(fill: u8) -> (Block, *mut consim_posterior_t) {
    let c = posterior_config();
    let mut n = 0;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_posterior_footprint(&c, &mut n) },
        CONSIM_STATUS_OK
    );
    let mut b = Block::new(n, fill);
    let mut h = null_mut();
    // SAFETY: b holds n + GUARD writable bytes, 8-aligned.
    let s = unsafe { consim_posterior_init(b.ptr(), n, &c, 7, &mut h) };
    assert_eq!(s, CONSIM_STATUS_OK);
    (b, h)
}

pub fn bnn_config() -> consim_bnn_config_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    let s = unsafe { consim_bnn_config_default(2, 1, 8, 1, 16, c.as_mut_ptr()) };
    assert_eq!(s, CONSIM_STATUS_OK);
    // SAFETY: written on OK.
    let mut c = unsafe { c.assume_init() };
    c.batch = 4;
    c.max_samples = 4;
    c
}

pub fn new_bnn(fill: u8) -> (Block, *mut consim_bnn_t) {
    let c = bnn_config();
    let mut n = 0;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_bnn_footprint(&c, &mut n) },
        CONSIM_STATUS_OK
    );
    let mut b = Block::new(n, fill);
    let mut h = null_mut();
    // SAFETY: b holds n + GUARD writable bytes, 8-aligned.
    let s = unsafe { consim_bnn_init(b.ptr(), n, &c, &mut h) };
    assert_eq!(s, CONSIM_STATUS_OK);
    (b, h)
}

/// Four transitions of `x' = x + (u, −u)` for the 2-state, 1-action model.
pub const X: [f32; 8] = [0.0, 1.0, 0.5, -0.5, 1.0, 0.0, -1.0, 2.0];
pub const U: [f32; 4] = [0.1, -0.2, 0.3, 0.0];
pub fn x_next() -> [f32; 8] {
    let mut n = X;
    for (i, u) in U.iter().enumerate() {
        n[2 * i] += u;
        n[2 * i + 1] -= u;
    }
    n
}

pub fn add_data(h: *mut consim_bnn_t) -> consim_status_t {
    let xn = x_next();
    // SAFETY: arrays of the stated lengths.
    unsafe { consim_bnn_add_transitions(h, X.as_ptr(), 8, U.as_ptr(), 4, xn.as_ptr(), 8) }
}

pub fn new_rng(mem: &mut [u64; 4]) -> *mut consim_rng_t {
    let mut r = null_mut();
    // SAFETY: 32 aligned bytes.
    let s = unsafe { consim_rng_init(mem.as_mut_ptr().cast(), 32, 1, 0, &mut r) };
    assert_eq!(s, CONSIM_STATUS_OK);
    r
}

pub fn rollout_config() -> consim_rollout_config_t {
    consim_rollout_config_t {
        particles: 8,
        horizon: 3,
        policy_depth: 0,
        policy_hidden: [0; 4],
        policy_dropout: 0.0,
        jitter: 1e-6,
        jitter_tries: 3,
        seed: 5,
    }
}

pub fn new_rollout() -> (Block, *mut consim_rollout_t) {
    let (bc, rc) = (bnn_config(), rollout_config());
    let mut n = 0;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_rollout_footprint(&bc, &rc, &mut n) },
        CONSIM_STATUS_OK
    );
    let mut b = Block::new(n, 0x5A);
    let mut h = null_mut();
    // SAFETY: b holds n + GUARD writable bytes, 8-aligned.
    let s = unsafe { consim_rollout_init(b.ptr(), n, &bc, &rc, &mut h) };
    assert_eq!(s, CONSIM_STATUS_OK);
    (b, h)
}

/// One rollout run of the 2-state model from `N(mean, cov)` under the linear policy `u = 0.1
/// x_0`.
pub fn run(
    ro: *mut consim_rollout_t,
    bnn: *mut consim_bnn_t,
    mean: [f32; 2],
    cov: [f32; 4],
) -> (consim_status_t, Vec<f32>) {
    let pp = [0.1f32, 0.0, 0.0];
    let (lo, hi) = ([-1.0f32], [1.0f32]);
    let mut means = vec![0.0f32; 4 * 2];
    let mut covs = vec![0.0f32; 4 * 4];
    // SAFETY: arrays of the stated lengths.
    let s = unsafe {
        consim_rollout_run(
            ro,
            bnn,
            pp.as_ptr(),
            3,
            lo.as_ptr(),
            hi.as_ptr(),
            1,
            mean.as_ptr(),
            2,
            cov.as_ptr(),
            4,
            means.as_mut_ptr(),
            means.len(),
            covs.as_mut_ptr(),
            covs.len(),
        )
    };
    means.extend(covs);
    (s, means)
}

pub fn particles(ro: *mut consim_rollout_t) -> (consim_status_t, Vec<f32>) {
    let mut p = vec![0.0f32; 4 * 8 * 2];
    // SAFETY: array of the stated length.
    let s = unsafe { consim_rollout_particles(ro, p.as_mut_ptr(), p.len()) };
    (s, p)
}

//! Drives the K-way entry points `consim_posterior_add_choice`, `_choice_information`,
//! `_greedy_choice`, `_batch_pairs` and `_dpp_pairs` (arbitrary pool, γ, bandwidth) with arbitrary K, orders (repeated, out of range), feature values (NaN,
//! inf, huge, equal options) and kinds. Every failed call must leave the object memory
//! bit-identical; every successful update keeps normalised, finite weights; every
//! information is finite and within [0, ln(#answers)].
#![no_main]

use consim::choice::*;
use consim::posterior::*;
use consim::status::consim_status_t::*;
use libfuzzer_sys::fuzz_target;

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 {
        return;
    }
    let (head, rest) = data.split_at(8);
    let x = floats(rest);
    let dim = 1 + (head[0] as u32) % 4;
    let samples = 2 + (head[1] as u32) % 15;
    let cap = 1 + (head[2] as u32) % 12;
    let mut cfg = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    unsafe { assert_eq!(consim_posterior_config_default(dim, samples, cap, cfg.as_mut_ptr()), CONSIM_STATUS_OK) };
    // SAFETY: written on success.
    let mut cfg = unsafe { cfg.assume_init() };
    if head[3] & 0x80 != 0 {
        cfg.delta = 0.5;
    }
    let mut mem = vec![0u64; 4096];
    let bytes = mem.len() * 8;
    let mut h = std::ptr::null_mut();
    // SAFETY: `mem` is aligned and holds `bytes` bytes.
    let s = unsafe { consim_posterior_init(mem.as_mut_ptr().cast(), bytes, &cfg, u64::from(head[4]), &mut h) };
    assert_eq!(s, CONSIM_STATUS_OK);
    let d = dim as usize;
    let m = samples as usize;
    for step in 0..8u8 {
        let k = 1 + usize::from(head[5].wrapping_add(step.wrapping_mul(3))) % 10; // 1..=10
        let n = (k * d).min(x.len());
        let f = &x[..n];
        let order: Vec<u32> = (0..1 + usize::from(head[6].wrapping_add(step)) % 10)
            .map(|i| u32::from(head[7].wrapping_add(i as u8).wrapping_mul(step | 1)) % 11)
            .collect();
        let kind = u32::from(head[3].wrapping_add(step)) % 3; // 2 is unknown
        let before = mem.clone();
        // SAFETY: valid handle, arrays of the given lengths.
        let s = unsafe { consim_posterior_add_choice(h, f.as_ptr(), n, k, order.as_ptr(), order.len()) };
        if s != CONSIM_STATUS_OK {
            assert_eq!(mem, before, "failed add_choice changed the posterior");
        } else {
            let mut w = vec![0.0f32; m];
            // SAFETY: valid handle and buffer.
            unsafe { assert_eq!(consim_posterior_weights(h, w.as_mut_ptr(), m), CONSIM_STATUS_OK) };
            let sum: f32 = w.iter().sum();
            assert!(w.iter().all(|p| p.is_finite() && *p >= 0.0));
            assert!((sum - 1.0).abs() < 1e-3, "weights sum {sum}");
        }
        let before = mem.clone();
        let mut v = -1.0f32;
        // SAFETY: valid handle, arrays of the given lengths.
        let s = unsafe { consim_posterior_choice_information(h, f.as_ptr(), n, k, kind, &mut v) };
        if s == CONSIM_STATUS_OK {
            let answers: usize = if kind == CONSIM_CHOICE_RANKING { (1..=k).product() } else { k };
            assert!(v.is_finite() && v >= 0.0 && v <= (answers as f32).ln() + 1e-4, "information {v}");
        } else {
            assert_eq!(v, -1.0, "failed call wrote its output");
        }
        let nc = (x.len() / d).min(12);
        let mut idx = [99u32; 10];
        let kk = k.min(10);
        // SAFETY: valid handle, arrays of the given lengths.
        let s = unsafe {
            consim_posterior_greedy_choice(h, x.as_ptr(), nc * d, nc, kind, idx.as_mut_ptr(), kk, &mut v)
        };
        if s == CONSIM_STATUS_OK {
            assert!(idx[..kk].iter().all(|&i| (i as usize) < nc));
        } else {
            assert!(idx.iter().all(|&i| i == 99), "failed call wrote its output");
        }
        let (mut bf, mut bs) = ([99u32; 10], [99u32; 10]);
        let cap = 1 + usize::from(head[2].wrapping_add(step)) % 20;
        // SAFETY: valid handle, arrays of the given lengths.
        let s = unsafe {
            consim_posterior_batch_pairs(h, x.as_ptr(), nc * d, nc, cap, bf.as_mut_ptr(), bs.as_mut_ptr(), kk, &mut v)
        };
        if s == CONSIM_STATUS_OK {
            assert!(bf[..kk].iter().zip(&bs[..kk]).all(|(&i, &j)| i < j && (j as usize) < nc));
            assert!(v.is_finite() && v >= 0.0);
        } else {
            assert!(bf.iter().chain(&bs).all(|&i| i == 99), "failed call wrote its output");
        }
        let (mut df, mut ds) = ([99u32; 10], [99u32; 10]);
        let pool = u32::from(head[7].wrapping_add(step)) % 70; // 0 and > 64 invalid
        let gamma = x.get(usize::from(step)).copied().unwrap_or(1.0);
        let bandwidth = x.get(usize::from(step) + 8).copied().unwrap_or(0.0);
        let mut dv = -1.0f32;
        // SAFETY: valid handle, arrays of the given lengths.
        let s = unsafe {
            consim_posterior_dpp_pairs(
                h, x.as_ptr(), nc * d, nc, cap, pool, gamma, bandwidth, df.as_mut_ptr(), ds.as_mut_ptr(), kk, &mut dv,
            )
        };
        if s == CONSIM_STATUS_OK {
            assert!(df[..kk].iter().zip(&ds[..kk]).all(|(&i, &j)| i < j && (j as usize) < nc));
            assert!(dv.is_finite() && dv >= 0.0, "DPP joint information {dv}");
        } else {
            assert!(df.iter().chain(&ds).all(|&i| i == 99) && dv == -1.0, "failed call wrote its output");
        }
        assert_eq!(mem, before, "a query changed the posterior");
    }
});

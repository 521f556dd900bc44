//! Drives the C entry points `consim_posterior_*` and `consim_user_*` with arbitrary sizes,
//! feature values (NaN, inf, huge, zero), answer codes and enum values. Every failed call
//! must leave the object memory bit-identical; every successful update keeps normalised,
//! finite weights and samples inside the unit ball.
#![no_main]

use consim::posterior::*;
use consim::status::consim_status_t::*;
use consim::user::*;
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
    let cap = 1 + (head[2] as u32) % 8;
    let mut cfg = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    unsafe { assert_eq!(consim_posterior_config_default(dim, samples, cap, cfg.as_mut_ptr()), CONSIM_STATUS_OK) };
    // SAFETY: written on success.
    let mut cfg = unsafe { cfg.assume_init() };
    cfg.sampler = (head[3] % 3) as u32; // 2 is an unknown sampler
    if head[3] & 0x80 != 0 {
        cfg.delta = 0.5;
    }
    if cfg.sampler == 1 {
        cfg.burn_in = 5;
        cfg.thinning = 2;
    }
    // Ball, sphere, or (rarely) an unknown prior code.
    cfg.prior = match head[3] & 0x70 {
        0x70 => 2,
        v => u32::from(v & 0x10 != 0),
    };
    let mut mem = vec![0u64; 4096];
    let bytes = mem.len() * 8;
    let mut h = std::ptr::null_mut();
    // SAFETY: `mem` is aligned and holds `bytes` bytes.
    let s = unsafe { consim_posterior_init(mem.as_mut_ptr().cast(), bytes, &cfg, u64::from(head[4]), &mut h) };
    if cfg.sampler == 2 || cfg.prior == 2 {
        assert_eq!(s, CONSIM_STATUS_UNKNOWN_ENUM);
        return;
    }
    assert_eq!(s, CONSIM_STATUS_OK);
    let d = dim as usize;
    let m = samples as usize;
    let mut pos = 0usize;
    for step in 0..16u8 {
        if pos + d > x.len() {
            break;
        }
        let psi = &x[pos..pos + d];
        pos += d;
        let code = (head[5].wrapping_add(step) as i32 % 5) - 2; // −2..=2
        let before = mem.clone();
        // SAFETY: valid handle, arrays of the given lengths.
        let s = unsafe {
            match (head[6].wrapping_add(step)) % 4 {
                0 | 1 => consim_posterior_add_answer(h, psi.as_ptr(), d, code),
                2 => {
                    let k = ((x.len() - pos) / d).min(3);
                    let codes = [code, -code, 1];
                    consim_posterior_add_answers(h, x[pos - d..].as_ptr(), k * d, codes.as_ptr(), k)
                }
                _ => {
                    let n = (x.len() / d).min(6);
                    let (mut i, mut j, mut sc) = (0u32, 0u32, 0.0f32);
                    let acq = u32::from(head[7] % 4);
                    let cap = 1 + usize::from(head[5] % 16);
                    let s = consim_posterior_best_pair_capped(h, x.as_ptr(), n * d, n, acq, cap, &mut i, &mut j, &mut sc);
                    if s == CONSIM_STATUS_OK {
                        assert!(i < j && (j as usize) < n);
                        assert!(sc.is_finite());
                    }
                    let mut v = 0.0f32;
                    let _ = consim_posterior_joint_information(h, x.as_ptr(), n.min(8) * d, n.min(8), &mut v);
                    if s != CONSIM_STATUS_OK {
                        assert_eq!(mem, before, "failed call changed the posterior");
                    }
                    continue;
                }
            }
        };
        if s != CONSIM_STATUS_OK {
            assert_eq!(mem, before, "failed call changed the posterior");
            continue;
        }
        let mut w = vec![0.0f32; m];
        let mut smp = vec![0.0f32; m * d];
        // SAFETY: valid handle and buffers.
        unsafe {
            assert_eq!(consim_posterior_weights(h, w.as_mut_ptr(), m), CONSIM_STATUS_OK);
            assert_eq!(consim_posterior_samples(h, smp.as_mut_ptr(), m * d), CONSIM_STATUS_OK);
        }
        let sum: f32 = w.iter().sum();
        assert!(w.iter().all(|p| p.is_finite() && *p >= 0.0));
        assert!((sum - 1.0).abs() < 1e-3, "weights sum {sum}");
        for row in smp.chunks(d) {
            let n2: f32 = row.iter().map(|v| v * v).sum();
            assert!(n2 <= 1.0 + 1e-5, "sample outside the unit ball");
        }
    }
    // A moved copy of the posterior (after its answers) with one header byte changed:
    // rejected, or used without writing past its footprint.
    {
        let at = usize::from(head[0] ^ head[5]) % CONSIM_POSTERIOR_HEADER_BYTES;
        let mut copy = mem.clone();
        copy.extend_from_slice(&[0xA5A5_A5A5_A5A5_A5A5u64; 512]);
        let base = copy.as_mut_ptr().cast::<u8>();
        // SAFETY: `at` is inside the copy; the copy is a valid memory block for the calls
        // (any header is allowed: the library must reject or tolerate it).
        unsafe {
            *base.add(at) ^= 1 << (head[6] % 8);
            let h2 = base.cast::<consim_posterior_t>();
            let psi = [0.25f32; 16];
            let _ = consim_posterior_add_answer(h2, psi.as_ptr(), d, 1);
            let mut out = [0.0f32; 16];
            let _ = consim_posterior_mean(h2, 0, out.as_mut_ptr(), 16);
        }
        assert!(
            copy[mem.len()..].iter().all(|w| *w == 0xA5A5_A5A5_A5A5_A5A5),
            "write past a corrupted posterior"
        );
    }
    // SAFETY: valid handle.
    unsafe {
        assert_eq!(consim_posterior_deinit(h), CONSIM_STATUS_OK);
    }
    // Simulated user on arbitrary weights.
    if x.len() >= 2 * d {
        let ucfg = consim_user_config_t {
            beta: 1.0,
            deterministic: u32::from(head[7] & 1),
            mistake_rate: 0.1,
            equal_threshold: 0.0,
            myopic_gamma: 1.0,
            skip: 0,
            skip_threshold: 0.0,
        };
        let mut um = [0u64; CONSIM_USER_FOOTPRINT / 8];
        let mut u = std::ptr::null_mut();
        // SAFETY: aligned memory of the documented size; arrays of the given lengths.
        unsafe {
            if consim_user_init(um.as_mut_ptr().cast(), CONSIM_USER_FOOTPRINT, &ucfg, x.as_ptr(), d, 1, &mut u)
                == CONSIM_STATUS_OK
            {
                let mut a = 7i32;
                let s = consim_user_answer(u, x[d..].as_ptr(), d, &mut a);
                if s == CONSIM_STATUS_OK {
                    assert!(a == 1 || a == -1);
                } else {
                    assert_eq!(a, 7);
                }
                assert_eq!(consim_user_deinit(u), CONSIM_STATUS_OK);
            }
        }
    }
});

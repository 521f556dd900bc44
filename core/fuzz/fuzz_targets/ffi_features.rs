//! Drives `consim_features_step`, `consim_features_sum` and `consim_features_per_step` with
//! arbitrary world configs (ids, observation, flags, horizon, dt incl. NaN), states/actions
//! (NaN, inf, huge), lengths, step counts, ranges and NULL pointers. Real buffers, so lengths
//! never lie. Checks: a failed call writes nothing; success gives finite features, the sum
//! equals the per-step rows summed in order, and the step call agrees with the per-step row.
#![no_main]

use consim::features::*;
use consim::status::consim_status_t::*;
use consim::world::consim_world_config_t;
use libfuzzer_sys::fuzz_target;

const SENTINEL: f32 = -12345.5;

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 12 {
        return;
    }
    let (h, rest) = data.split_at(12);
    let x = floats(rest);
    let dt = match h[4] % 4 {
        0 => 0.0,
        1 => 0.1,
        2 => f32::NAN,
        _ => f32::from(h[5]) / 128.0,
    };
    let cfg = consim_world_config_t {
        scenario: u32::from(h[0] % 7),
        horizon: u32::from(h[1]),
        observation: u32::from(h[2] % 5),
        flags: u32::from(h[3] % 3),
        dt,
    };
    let null = h[6];
    let cp: *const consim_world_config_t = if null & 1 != 0 { std::ptr::null() } else { &cfg };

    // One step.
    let mut st = [0.0f32; 10];
    for (d, s) in st.iter_mut().zip(x.iter()) {
        *d = *s;
    }
    let mut out = [SENTINEL; CONSIM_FEATURES];
    let eptr = if null & 2 != 0 { std::ptr::null() } else { st.as_ptr() };
    let optr = if null & 4 != 0 { std::ptr::null_mut() } else { out.as_mut_ptr() };
    // SAFETY: real buffers of 4, 2, 4 and 5 floats (or NULL).
    let s1 = unsafe { consim_features_step(cp, eptr, 4, st[4..].as_ptr(), 2, st[6..].as_ptr(), 4, optr, 5) };
    if s1 == CONSIM_STATUS_OK {
        assert!(out.iter().all(|v| v.is_finite()), "non-finite feature {out:?}");
    } else {
        assert!(out.iter().all(|v| v.to_bits() == SENTINEL.to_bits()), "failed step wrote");
    }

    // Trajectory arrays: lengths may be short of n_steps.
    let n_steps = usize::from(h[7] % 12);
    let avail = x.len();
    let el = (usize::from(h[8]) % (4 * n_steps + 3)).min(avail);
    let al = (usize::from(h[9]) % (2 * n_steps + 3)).min(avail);
    let nl = (usize::from(h[10]) % (4 * n_steps + 3)).min(avail);
    let (e, a, n) = (&x[..el], &x[avail - al..], &x[..nl]);
    let begin = usize::from(h[11] & 0x0f);
    let end = usize::from(h[11] >> 4);
    let mut sum = [SENTINEL; CONSIM_FEATURES];
    // SAFETY: slices of their own lengths.
    let s2 = unsafe {
        consim_features_sum(
            cp,
            e.as_ptr(),
            e.len(),
            a.as_ptr(),
            a.len(),
            n.as_ptr(),
            n.len(),
            n_steps,
            begin,
            end,
            if null & 8 != 0 { std::ptr::null_mut() } else { sum.as_mut_ptr() },
            5,
        )
    };
    if s2 == CONSIM_STATUS_OK {
        assert!(sum.iter().all(|v| v.is_finite()));
        assert!(begin < end && end <= n_steps);
    } else {
        assert!(sum.iter().all(|v| v.to_bits() == SENTINEL.to_bits()), "failed sum wrote");
    }
    let out_len = (usize::from(h[5]) % (CONSIM_FEATURES * n_steps + 6)).min(64);
    let mut rows = vec![SENTINEL; out_len];
    // SAFETY: slices of their own lengths.
    let s3 = unsafe {
        consim_features_per_step(
            cp,
            e.as_ptr(),
            e.len(),
            a.as_ptr(),
            a.len(),
            n.as_ptr(),
            n.len(),
            n_steps,
            rows.as_mut_ptr(),
            rows.len(),
        )
    };
    if s3 != CONSIM_STATUS_OK {
        assert!(rows.iter().all(|v| v.to_bits() == SENTINEL.to_bits()), "failed per_step wrote");
        return;
    }
    assert!(n_steps >= 1 && rows.len() >= CONSIM_FEATURES * n_steps);
    assert!(rows[..CONSIM_FEATURES * n_steps].iter().all(|v| v.is_finite()));
    assert!(rows[CONSIM_FEATURES * n_steps..].iter().all(|v| v.to_bits() == SENTINEL.to_bits()));
    if s2 == CONSIM_STATUS_OK {
        let mut acc = [0.0f32; CONSIM_FEATURES];
        for r in rows[CONSIM_FEATURES * begin..CONSIM_FEATURES * end].chunks(CONSIM_FEATURES) {
            for (s, v) in acc.iter_mut().zip(r) {
                *s += v;
            }
        }
        for (p, q) in acc.iter().zip(sum) {
            assert!((p - q).abs() <= 1e-4 * (1.0 + p.abs()), "sum {sum:?} vs rows {acc:?}");
        }
    }
    // Step 0 via consim_features_step equals row 0 (the step call takes the action too).
    let mut one = [SENTINEL; CONSIM_FEATURES];
    // SAFETY: e, a, n hold at least one step (per_step succeeded).
    let s4 = unsafe { consim_features_step(cp, e.as_ptr(), 4, a.as_ptr(), 2, n.as_ptr(), 4, one.as_mut_ptr(), 5) };
    assert_eq!(s4, CONSIM_STATUS_OK);
    for (p, q) in one.iter().zip(&rows[..CONSIM_FEATURES]) {
        assert!((p - q).abs() <= 1e-5 * (1.0 + p.abs()), "step {one:?} vs row0");
    }
});

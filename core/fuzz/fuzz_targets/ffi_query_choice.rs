//! Drives `consim_choice_synthesis_work_floats` and `consim_query_synthesize_choice` with
//! arbitrary `k` (0..=10), config fields (scenario, objective, intervals, bounds incl.
//! NaN/inf/inverted, optimised start, seeds), posteriors of dimension 5 or not and after
//! answers, short workspaces and output buffers, a drawn `totals_len` and NULL pointers.
//! Horizon ≤ 16 (or above the 200 cap) and evaluations ≤ 24 so each run is fast. Checks: a
//! failed call writes no output and leaves the posterior bit-identical; success gives finite
//! trajectories sharing their start, totals equal to the sums of the per-step features, and a
//! value in [0, ln k] equal to `consim_posterior_choice_information` of the totals; the
//! posterior is unchanged; and the same call again gives the same bits.
#![no_main]

#[path = "common/lengths.rs"]
mod lengths;

use consim::choice::*;
use consim::query_choice::*;
use consim::posterior::*;
use consim::query::*;
use consim::status::consim_status_t::*;
use libfuzzer_sys::fuzz_target;

const S: f32 = -12345.5;

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fn untouched(v: &[f32]) -> bool {
    v.iter().all(|x| x.to_bits() == S.to_bits())
}

/// Outputs of one call: status, states, controls, phi, totals, value.
type Outputs = (consim::status::consim_status_t, Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>, f32);

#[allow(clippy::too_many_arguments)]
fn call(
    c: Option<&consim_synthesis_config_t>,
    p: *mut consim_posterior_t,
    k: usize,
    work_len: usize,
    lens: [usize; 4],
    null_work: bool,
    null_value: bool,
) -> Outputs {
    let mut work = vec![S; work_len];
    let (mut st, mut co, mut ph, mut to) =
        (vec![S; lens[0]], vec![S; lens[1]], vec![S; lens[2]], vec![S; lens[3]]);
    let mut value = S;
    // SAFETY: every buffer is a real allocation of the length passed (or NULL).
    let s = unsafe {
        consim_query_synthesize_choice(
            c.map_or(std::ptr::null(), |c| c as *const _),
            p,
            k,
            if null_work { std::ptr::null_mut() } else { work.as_mut_ptr() },
            work.len(),
            st.as_mut_ptr(),
            st.len(),
            co.as_mut_ptr(),
            co.len(),
            ph.as_mut_ptr(),
            ph.len(),
            to.as_mut_ptr(),
            to.len(),
            if null_value { std::ptr::null_mut() } else { &mut value },
        )
    };
    (s, st, co, ph, to, value)
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 16 {
        return;
    }
    let (h, rest) = data.split_at(16);
    let x = floats(rest);
    let r = |i: usize, d: f32| x.get(i).copied().unwrap_or(d);

    let scenario = u32::from(h[0] % 5);
    let mut c = std::mem::MaybeUninit::<consim_synthesis_config_t>::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(unsafe { consim_synthesis_config_default(scenario, c.as_mut_ptr()) }, CONSIM_STATUS_OK);
    // SAFETY: written on success.
    let mut c = unsafe { c.assume_init() };
    let k = usize::from(h[1] % 11);
    c.horizon = if h[2] == 0xff { 201 } else { 1 + u32::from(h[2]) % 16 };
    c.intervals = u32::from(h[3] % 12);
    c.starts = u32::from(h[4] % 4);
    c.evaluations = u32::from(h[5]) % 25;
    c.objective = match h[6] % 8 {
        0 => CONSIM_ACQUISITION_VOLUME_REMOVAL,
        1 => CONSIM_ACQUISITION_RANDOM,
        2 => CONSIM_ACQUISITION_JOINT_INFORMATION,
        3 => 7,
        _ => CONSIM_ACQUISITION_INFORMATION_GAIN,
    };
    c.optimize_start = u32::from(h[7] % 3);
    if h[8] & 1 != 0 {
        for i in 0..4 {
            c.start_lower[i] = r(i, 0.0);
            c.start_upper[i] = r(4 + i, 1.0);
        }
    } else if c.optimize_start == 1 {
        c.start_lower = [0.0, -1.0, -0.1, 5.0];
        c.start_upper = [10.0, 1.0, 0.1, 10.0];
    }
    if h[8] & 2 != 0 {
        c.control_lower = [r(8, -0.5), r(9, -3.0)];
        c.control_upper = [r(10, 0.5), r(11, 3.0)];
    }
    c.seed = u64::from(h[9]);
    c.world_seed = u64::from(h[10]);

    // Work floats.
    let mut wf = 0usize;
    // SAFETY: valid out pointer.
    let sw = unsafe { consim_choice_synthesis_work_floats(k, c.horizon, &mut wf) };
    let hh = c.horizon.min(CONSIM_SYNTHESIS_MAX_HORIZON) as usize;
    if k > CONSIM_CHOICE_MAX_OPTIONS || c.horizon > CONSIM_SYNTHESIS_MAX_HORIZON {
        assert_eq!(sw, CONSIM_STATUS_CAPACITY_EXCEEDED);
        assert_eq!(wf, 0);
        wf = CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS + 64;
    } else if k < 2 {
        assert_eq!(sw, CONSIM_STATUS_INVALID_ARGUMENT);
        wf = CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS + 64;
    } else {
        assert_eq!(sw, CONSIM_STATUS_OK);
        assert_eq!(wf, CONSIM_CHOICE_SYNTHESIS_SCRATCH_FLOATS + 29 * k * hh + 4 * hh + 10 * k);
    }

    // Posterior (dimension 4 sometimes), after a few answers.
    let dim = if h[11] % 8 == 0 { 4 } else { 5 };
    let samples = 4 + u32::from(h[12] % 29);
    let mut pc = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    unsafe { assert_eq!(consim_posterior_config_default(dim, samples, 4, pc.as_mut_ptr()), CONSIM_STATUS_OK) };
    // SAFETY: written on success.
    let pc = unsafe { pc.assume_init() };
    let mut bytes = 0usize;
    // SAFETY: valid pointers.
    unsafe { assert_eq!(consim_posterior_footprint(&pc, &mut bytes), CONSIM_STATUS_OK) };
    let mut pm = vec![0u64; bytes / 8 + 1];
    let mut p = std::ptr::null_mut();
    // SAFETY: aligned memory of `bytes` bytes.
    unsafe { assert_eq!(consim_posterior_init(pm.as_mut_ptr().cast(), bytes, &pc, u64::from(h[13]), &mut p), CONSIM_STATUS_OK) };
    for a in 0..usize::from(h[13] >> 6) {
        let psi: Vec<f32> = (0..dim as usize).map(|i| r(12 + a * 5 + i, 0.1)).collect();
        let before = pm.clone();
        // SAFETY: valid handle, psi.len() floats.
        if unsafe { consim_posterior_add_answer(p, psi.as_ptr(), psi.len(), 1) } != CONSIM_STATUS_OK {
            assert_eq!(pm, before, "a failed answer changed the posterior");
        }
    }
    let post_before = pm.clone();

    // Buffers, sometimes short; totals_len drawn.
    let kk = k.min(10);
    let short = |b: u8, n: usize| if b % 8 == 0 { n.saturating_sub(1 + usize::from(b >> 3) % 4) } else { n };
    let lens = [
        short(h[14], kk * (hh + 1) * 4),
        short(h[14] >> 1, kk * 2 * hh),
        short(h[14] >> 2, kk * 5 * hh),
        lengths::drawn(h[15], 5 * kk),
    ];
    let work_len = short(h[15] >> 3, wf);
    let nul = h[12] >> 5;
    let (s, st, co, ph, to, value) = call(
        if nul == 1 { None } else { Some(&c) },
        if nul == 2 { std::ptr::null_mut() } else { p },
        k,
        work_len,
        lens,
        nul == 3,
        nul == 4,
    );
    assert_eq!(pm, post_before, "synthesis changed the posterior");
    if s != CONSIM_STATUS_OK {
        for b in [&st, &co, &ph, &to] {
            assert!(untouched(b), "failed synthesis wrote an output ({s:?})");
        }
        assert_eq!(value.to_bits(), S.to_bits(), "failed synthesis wrote the value");
    } else {
        assert!(dim == 5 && (2..=8).contains(&k) && lens[3] == 5 * k);
        assert!(value.is_finite() && value >= 0.0 && value <= (k as f32).ln() + 1e-4, "value {value}");
        for b in [&st, &co, &ph, &to] {
            assert!(b.iter().all(|v| v.is_finite()), "non-finite output");
        }
        for o in 0..k {
            assert_eq!(st[o * (hh + 1) * 4..][..4], st[..4], "options start apart");
            for i in 0..5 {
                let sum: f32 = (0..hh).map(|t| ph[(o * hh + t) * 5 + i]).sum();
                let q = to[o * 5 + i];
                assert!((sum - q).abs() <= 1e-3 * (1.0 + sum.abs()), "Φ[{o}][{i}] {q} vs {sum}");
            }
        }
        let mut ig = S;
        // SAFETY: valid handle and buffers.
        let si = unsafe { consim_posterior_choice_information(p, to.as_ptr(), to.len(), k, CONSIM_CHOICE_BEST_OF, &mut ig) };
        assert_eq!(si, CONSIM_STATUS_OK);
        assert!((ig - value).abs() <= 1e-4, "information {ig} vs reported {value}");
        // Deterministic: the same call again gives the same bits.
        let again = call(Some(&c), p, k, work_len, lens, false, false);
        assert_eq!(again.0, CONSIM_STATUS_OK);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&again.1), bits(&st));
        assert_eq!(bits(&again.4), bits(&to));
        assert_eq!(again.5.to_bits(), value.to_bits());
    }
    // SAFETY: valid handle.
    unsafe { assert_eq!(consim_posterior_deinit(p), CONSIM_STATUS_OK) };
});

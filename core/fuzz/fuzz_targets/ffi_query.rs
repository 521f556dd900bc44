//! Drives `consim_synthesis_config_default`, `consim_synthesis_work_floats` and
//! `consim_query_synthesize` with arbitrary config fields (scenario, objective, intervals,
//! segments and ends, bounds incl. NaN/inf/inverted, seeds), posteriors of dimension 5 or
//! not, short workspaces and output buffers, NULL pointers. Horizon is kept ≤ 20 (or above
//! the 200 cap) and evaluations ≤ 30 so each run is fast. Checks: a failed call writes no
//! output and leaves the posterior bit-identical; success gives finite trajectories,
//! features, ψ = Φ_A − Φ_B and value, and the posterior is unchanged.
//!
//! The posterior is driven into every state first (issue 14): fresh, after answers, after a
//! failed answer (NaN ψ), after answers up to and past its evidence capacity. After the
//! fuzzed call (failed or not) the same posterior synthesises again with full buffers, and
//! must give bit for bit what a byte copy of it taken before that call gives.
//!
//! `psi_len` (ABI 4) is drawn from the input (mostly 5, sometimes one off or 0): a wrong one
//! gives `CONSIM_STATUS_DIMENSION_MISMATCH` (unless the config or ψ pointer is NULL) and
//! writes nothing.
#![no_main]

#[path = "common/lengths.rs"]
mod lengths;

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

fuzz_target!(|data: &[u8]| {
    if data.len() < 21 {
        return;
    }
    let (h, rest) = data.split_at(21);
    let x = floats(rest);
    let r = |i: usize, d: f32| x.get(i).copied().unwrap_or(d);

    let scenario = u32::from(h[0] % 6); // 5 is unknown
    let mut c = std::mem::MaybeUninit::<consim_synthesis_config_t>::uninit();
    // SAFETY: valid out pointer.
    let s = unsafe { consim_synthesis_config_default(scenario, c.as_mut_ptr()) };
    if scenario == 5 {
        assert_eq!(s, CONSIM_STATUS_UNKNOWN_ENUM);
        return;
    }
    assert_eq!(s, CONSIM_STATUS_OK);
    // SAFETY: written on success.
    let mut c = unsafe { c.assume_init() };
    // SAFETY: NULL is allowed.
    unsafe { assert_eq!(consim_synthesis_config_default(0, std::ptr::null_mut()), CONSIM_STATUS_NULL_POINTER) };

    c.horizon = if h[1] == 0xff { 201 + u32::from(h[2]) } else { 1 + u32::from(h[1]) % 20 };
    c.intervals = u32::from(h[2] % 12);
    c.starts = u32::from(h[3] % 4);
    c.evaluations = u32::from(h[4]) % 31;
    c.objective = u32::from(h[5] % 4);
    c.segments = u32::from(h[6] % 10);
    for (i, e) in c.segment_ends.iter_mut().enumerate() {
        *e = if h[7] & 1 != 0 {
            // Plausible: evenly spaced, last = horizon.
            (c.horizon * (i as u32 + 1)) / c.segments.max(1)
        } else {
            u32::from(h[8].wrapping_add(i as u8 * 3)) % 24
        };
    }
    c.optimize_start = u32::from(h[9] % 3);
    if h[10] & 1 != 0 {
        for i in 0..4 {
            c.start_lower[i] = r(i, 0.0);
            c.start_upper[i] = r(4 + i, 1.0);
        }
    } else if c.optimize_start == 1 {
        c.start_lower = [0.0, -1.0, -0.1, 5.0];
        c.start_upper = [10.0, 1.0, 0.1, 10.0];
    }
    if h[10] & 2 != 0 {
        c.control_lower = [r(8, -0.5), r(9, -3.0)];
        c.control_upper = [r(10, 0.5), r(11, 3.0)];
    }
    c.seed = u64::from(h[11]);
    c.world_seed = u64::from(h[12]);

    // Work floats.
    let mut wf = 0usize;
    // SAFETY: valid out pointer.
    let sw = unsafe { consim_synthesis_work_floats(c.horizon, &mut wf) };
    if c.horizon > CONSIM_SYNTHESIS_MAX_HORIZON {
        assert_eq!(sw, CONSIM_STATUS_CAPACITY_EXCEEDED);
        assert_eq!(wf, 0);
        wf = 64;
    } else {
        assert_eq!(sw, CONSIM_STATUS_OK);
        assert!(wf >= 16);
    }
    let mut z = 3usize;
    // SAFETY: valid out pointer.
    unsafe { assert_eq!(consim_synthesis_work_floats(0, &mut z), CONSIM_STATUS_INVALID_ARGUMENT) };
    assert_eq!(z, 3);

    // Posterior.
    let dim = if h[13] % 8 == 0 { 4 } else { 5 };
    let samples = 4 + u32::from(h[14] % 29);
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
    unsafe { assert_eq!(consim_posterior_init(pm.as_mut_ptr().cast(), bytes, &pc, u64::from(h[15]), &mut p), CONSIM_STATUS_OK) };
    // The posterior's state: 0 fresh, 1 after one or two answers, 2 after an answer and a
    // failed one (NaN ψ), 3 after four answers (its capacity) and one more.
    let state = h[16] % 4;
    let answers = [0, 1 + usize::from(h[16] >> 2) % 2, 1, 4][usize::from(state)];
    let answer = |p: *mut consim_posterior_t, psi: &[f32]| {
        // SAFETY: valid handle, psi.len() floats.
        unsafe { consim_posterior_add_answer(p, psi.as_ptr(), psi.len(), 1) }
    };
    for k in 0..answers {
        let psi: Vec<f32> = (0..dim as usize).map(|i| r(12 + k * 5 + i, 0.1)).collect();
        let before = pm.clone();
        if answer(p, &psi) != CONSIM_STATUS_OK {
            assert_eq!(pm, before, "a failed answer changed the posterior");
        }
    }
    if state >= 2 {
        let mut psi: Vec<f32> = (0..dim as usize).map(|i| 0.2 * i as f32 - 0.3).collect();
        if state == 2 {
            let at = usize::from(h[16] >> 4) % psi.len();
            psi[at] = f32::NAN;
        }
        let before = pm.clone();
        let s = answer(p, &psi);
        if state == 2 {
            assert_eq!(s, CONSIM_STATUS_NON_FINITE);
        }
        if s != CONSIM_STATUS_OK {
            assert_eq!(pm, before, "a failed answer changed the posterior");
        }
    }
    let post_before = pm.clone();

    // Buffers, sometimes short.
    let hh = c.horizon.min(CONSIM_SYNTHESIS_MAX_HORIZON) as usize;
    let short = |b: u8, n: usize| if b % 8 == 0 { n.saturating_sub(1 + usize::from(b >> 3) % 4) } else { n };
    let mut work = vec![S; short(h[17], wf)];
    let sl = short(h[18], (hh + 1) * 4);
    let cl = short(h[18] >> 1, 2 * hh);
    let fl = short(h[19], 5 * hh);
    let (mut sa, mut sb) = (vec![S; sl], vec![S; sl]);
    let (mut ca, mut cb) = (vec![S; cl], vec![S; cl]);
    let (mut fa, mut fb) = (vec![S; fl], vec![S; fl]);
    let mut psi = [S; 6];
    let psi_len = lengths::drawn(h[20], 5);
    let mut value = S;
    let nul = h[19] >> 3;
    // SAFETY: every buffer is a real allocation of the length passed (or NULL).
    let s = unsafe {
        consim_query_synthesize(
            if nul == 1 { std::ptr::null() } else { &c },
            if nul == 2 { std::ptr::null_mut() } else { p },
            work.as_mut_ptr(),
            work.len(),
            sa.as_mut_ptr(),
            sb.as_mut_ptr(),
            sl,
            ca.as_mut_ptr(),
            cb.as_mut_ptr(),
            cl,
            fa.as_mut_ptr(),
            fb.as_mut_ptr(),
            fl,
            if nul == 3 { std::ptr::null_mut() } else { psi.as_mut_ptr() },
            psi_len,
            if nul == 4 { std::ptr::null_mut() } else { &mut value },
        )
    };
    assert_eq!(pm, post_before, "synthesis changed the posterior");
    if psi_len != 5 && nul != 1 && nul != 3 {
        assert_eq!(s, CONSIM_STATUS_DIMENSION_MISMATCH, "psi_len {psi_len}");
    }
    if s != CONSIM_STATUS_OK {
        for b in [&sa, &sb, &ca, &cb, &fa, &fb] {
            assert!(untouched(b), "failed synthesis wrote an output ({s:?})");
        }
        assert!(untouched(&psi) && value.to_bits() == S.to_bits(), "failed synthesis wrote ψ/value");
    } else {
        assert_eq!(dim, 5);
        assert!(value.is_finite(), "value {value}");
        for b in [&sa, &sb, &ca, &cb, &fa, &fb] {
            assert!(b.iter().all(|v| v.is_finite()), "non-finite output");
        }
        assert_eq!(psi_len, 5);
        assert!(psi[..5].iter().all(|v| v.is_finite()));
        assert_eq!(psi[5].to_bits(), S.to_bits(), "ψ written past 5");
        for (i, q) in psi[..5].iter().enumerate() {
            let pa: f32 = (0..hh).map(|t| fa[5 * t + i]).sum();
            let pb: f32 = (0..hh).map(|t| fb[5 * t + i]).sum();
            let d = pa - pb;
            assert!((d - q).abs() <= 1e-3 * (1.0 + pa.abs() + pb.abs()), "ψ[{i}] {q} vs Φ_A−Φ_B {d}");
        }
    }
    // After that call the posterior synthesises as before it: compare with a byte copy of
    // it taken before the call (objects may be moved with memcpy), with full buffers.
    if c.horizon <= CONSIM_SYNTHESIS_MAX_HORIZON && nul == 0 {
        let mut copy = post_before.clone();
        let q = copy.as_mut_ptr().cast::<consim_posterior_t>();
        let again = |p: *mut consim_posterior_t| {
            let mut work = vec![S; wf];
            let mut out = vec![S; 2 * (hh + 1) * 4 + 2 * 2 * hh + 2 * 5 * hh + 6];
            let (st, rest) = out.split_at_mut(2 * (hh + 1) * 4);
            let (sa, sb) = st.split_at_mut((hh + 1) * 4);
            let (co, rest) = rest.split_at_mut(2 * 2 * hh);
            let (ca, cb) = co.split_at_mut(2 * hh);
            let (fe, rest) = rest.split_at_mut(2 * 5 * hh);
            let (fa, fb) = fe.split_at_mut(5 * hh);
            let (psi, value) = rest.split_at_mut(5);
            // SAFETY: every buffer is a disjoint part of a real allocation of its length.
            let s = unsafe {
                consim_query_synthesize(
                    &c,
                    p,
                    work.as_mut_ptr(),
                    work.len(),
                    sa.as_mut_ptr(),
                    sb.as_mut_ptr(),
                    (hh + 1) * 4,
                    ca.as_mut_ptr(),
                    cb.as_mut_ptr(),
                    2 * hh,
                    fa.as_mut_ptr(),
                    fb.as_mut_ptr(),
                    5 * hh,
                    psi.as_mut_ptr(),
                    5,
                    value.as_mut_ptr(),
                )
            };
            (s, out.iter().map(|v| v.to_bits()).collect::<Vec<u32>>())
        };
        let (s1, o1) = again(p);
        let (s2, o2) = again(q);
        assert_eq!(s1, s2, "a synthesis after the call differs from one before it");
        assert_eq!(o1, o2, "a synthesis after the call differs from one before it");
        assert_eq!(copy, post_before, "synthesis changed the posterior copy");
    }
    // SAFETY: valid handle.
    unsafe { assert_eq!(consim_posterior_deinit(p), CONSIM_STATUS_OK) };
});

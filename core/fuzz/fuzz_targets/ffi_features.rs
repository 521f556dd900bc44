//! Drives `consim_features_step`, `consim_features_sum` and `consim_features_per_step` with
//! arbitrary world configs (ids, observation, flags, horizon, dt incl. NaN), states/actions
//! (NaN, inf, huge), lengths, step counts, ranges and NULL pointers, and `consim_road_features_step`
//! on a caller road; the step calls' four lengths (ABI 4) are drawn from the input (mostly
//! right, sometimes one off or 0). Real buffers, so lengths never lie. Checks: a failed call
//! writes nothing, a wrong step length gives `CONSIM_STATUS_DIMENSION_MISMATCH`; success gives
//! finite features, the sum equals the per-step rows summed in order, and the step call agrees
//! with the per-step row.
#![no_main]

#[path = "common/lengths.rs"]
mod lengths;

use consim::features::*;
use consim::road::*;
use consim::status::consim_status_t::*;
use consim::world::consim_world_config_t;
use libfuzzer_sys::fuzz_target;

const SENTINEL: f32 = -12345.5;

#[repr(C, align(8))]
struct RoadMem([u8; CONSIM_ROAD_FOOTPRINT]);

/// A road of one straight lane along +x (from x = −50 to 400 m) between two borders.
fn straight_road() -> consim_road_config_t {
    let line = |y: f32| {
        let piece = consim_road_piece_t {
            kind: CONSIM_ROAD_PIECE_LINE,
            x0: -50.0,
            y0: y,
            x1: 400.0,
            y1: y,
            radius: 0.0,
            start: 0.0,
            sweep: 0.0,
        };
        consim_road_path_t { n_pieces: 1, pieces: [piece; CONSIM_ROAD_MAX_PIECES] }
    };
    consim_road_config_t {
        lane_width: 4.0,
        speed_limit: 15.0,
        n_lanes: 1,
        n_borders: 2,
        lanes: [line(0.0); CONSIM_ROAD_MAX_LANES],
        borders: [line(-2.0), line(2.0), line(2.0), line(2.0)],
    }
}

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 14 {
        return;
    }
    let (h, rest) = data.split_at(14);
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

    // One step, with its four lengths drawn from the input (each buffer holds one float
    // more than its array); the step on a caller road takes the same arrays.
    let mut st = [0.0f32; 10];
    for (d, s) in st.iter_mut().zip(x.iter()) {
        *d = *s;
    }
    let (mut ego, mut act, mut npc) = ([0.0f32; 5], [0.0f32; 3], [0.0f32; 5]);
    ego[..4].copy_from_slice(&st[..4]);
    act[..2].copy_from_slice(&st[4..6]);
    npc[..4].copy_from_slice(&st[6..]);
    let lens = [
        lengths::drawn(h[12], 4),
        lengths::drawn(h[12] >> 4, 2),
        lengths::drawn(h[13], 4),
        lengths::drawn(h[13] >> 4, CONSIM_FEATURES),
    ];
    let right = lens == [4, 2, 4, CONSIM_FEATURES];
    let eptr = if null & 2 != 0 { std::ptr::null() } else { ego.as_ptr() };
    let step = |out: &mut [f32; CONSIM_FEATURES + 1], road: Option<*mut consim_road_t>| {
        let optr = if null & 4 != 0 { std::ptr::null_mut() } else { out.as_mut_ptr() };
        let (a, n) = (act.as_ptr(), npc.as_ptr());
        let [el, al, nl, ol] = lens;
        // SAFETY: real buffers of 5, 3, 5 and 6 floats (or NULL), every length at most that.
        let s = unsafe {
            match road {
                None => consim_features_step(cp, eptr, el, a, al, n, nl, optr, ol),
                Some(r) => consim_road_features_step(r, eptr, el, a, al, n, nl, optr, ol),
            }
        };
        if s == CONSIM_STATUS_OK {
            assert!(right, "step OK with lengths {lens:?}");
            assert!(out[..CONSIM_FEATURES].iter().all(|v| v.is_finite()), "non-finite feature {out:?}");
            assert_eq!(out[CONSIM_FEATURES].to_bits(), SENTINEL.to_bits(), "step wrote past 5");
        } else {
            assert!(out.iter().all(|v| v.to_bits() == SENTINEL.to_bits()), "failed step wrote");
            if !right && null & 6 == 0 {
                assert_eq!(s, CONSIM_STATUS_DIMENSION_MISMATCH, "lengths {lens:?}");
            }
        }
        s
    };
    let mut out = [SENTINEL; CONSIM_FEATURES + 1];
    step(&mut out, None);
    let mut road_mem = RoadMem([0; CONSIM_ROAD_FOOTPRINT]);
    let mut road = std::ptr::null_mut();
    let rc = straight_road();
    // SAFETY: road_mem is aligned and CONSIM_ROAD_FOOTPRINT bytes; rc and &mut road are valid.
    let s = unsafe { consim_road_init(road_mem.0.as_mut_ptr().cast(), road_mem.0.len(), &rc, &mut road) };
    assert_eq!(s, CONSIM_STATUS_OK);
    let mut road_out = [SENTINEL; CONSIM_FEATURES + 1];
    // The road handle is checked after the arrays: NULL gives NULL_POINTER only with right lengths.
    let sr = step(&mut road_out, Some(if null & 16 != 0 { std::ptr::null_mut() } else { road }));
    if null & 16 != 0 && right && null & 6 == 0 {
        assert_eq!(sr, CONSIM_STATUS_NULL_POINTER);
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

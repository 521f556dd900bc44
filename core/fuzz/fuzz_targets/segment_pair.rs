//! Arbitrary trajectory pairs and criteria fed to the segmenter (core and C entry point):
//! never panic; on success the segmentation is a partition of the steps, respects the minimum
//! length and maximum count, and in joint mode is valid on both trajectories under the criterion
//! it reports; the C call agrees with the core (ends and the tolerances it reports through
//! `out_epsilon`) and writes nothing on error. `epsilon_len` (ABI 4) is drawn from the input
//! (mostly 3, sometimes one off or 0; `out_epsilon` sometimes NULL): a wrong one with a
//! non-NULL `out_epsilon` gives `CONSIM_STATUS_DIMENSION_MISMATCH`.
#![no_main]

#[path = "common/lengths.rs"]
mod lengths;

use consim::segment::{consim_segment_config_t, consim_segment_pair, consim_segment_work_len};
use consim::status::consim_status_t::*;
use consim_core::segment::{count_invalid, segment_pair, Criterion, PairMode, SegmentConfig, State};
use libfuzzer_sys::fuzz_target;

const UNSET: f32 = -12345.5;

fuzz_target!(|input: (u8, u8, u8, u8, [f32; 4], Vec<f32>)| {
    let (flags, l, m, e_len, eps, v) = input;
    let n = v.len() / 8;
    let a: Vec<State> = v[..4 * n].chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    let b: Vec<State> = v[4 * n..8 * n].chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    let dt = if flags & 8 != 0 { eps[3] } else { 0.1 };
    let mut criterion = Criterion::none();
    for (k, e) in eps[..3].iter().enumerate() {
        if flags & (1 << k) != 0 {
            criterion.epsilon[k] = Some(*e);
        }
    }
    let mode = if flags & 16 != 0 { PairMode::ThesisRule } else { PairMode::Joint };
    let min_length = (l % 6) as usize;
    let max_segments = (m % 40 != 0).then_some((m % 40) as usize);
    let cfg = SegmentConfig { criterion, min_length, max_segments, mode };
    let mut work = vec![0u32; consim_core::segment::work_len(n, min_length)];
    let got = segment_pair::<32>(&a, &b, dt, &cfg, &mut work);
    if let Ok(s) = &got {
        assert_eq!(s.ends().last().copied(), Some(n as u32));
        assert!(s.ends().windows(2).all(|w| w[0] < w[1]));
        assert!(s.iter().all(|r| r.len() >= min_length.max(1)));
        if let Some(m) = max_segments {
            assert!(s.len() <= m);
        }
        if mode == PairMode::Joint {
            assert_eq!(count_invalid(&a, dt, s.criterion(), s.ends()), Ok(0));
            assert_eq!(count_invalid(&b, dt, s.criterion(), s.ends()), Ok(0));
        }
    }
    // The same through the C ABI (capacity 256 instead of 32, so compare only when both work).
    let c = consim_segment_config_t {
        epsilon: [0, 1, 2].map(|k| if flags & (1 << k) != 0 { eps[k] } else { -1.0 }),
        curvature_min_speed: criterion.curvature_min_speed,
        min_length: min_length as u32,
        max_segments: max_segments.map_or(0, |m| m as u32),
        mode: u32::from(flags & 16 != 0),
    };
    let mut ends = [0xFFFF_FFFFu32; 40];
    let mut out_n = usize::MAX;
    let mut work = vec![0u32; consim_segment_work_len(n, c.min_length)];
    let flat: Vec<f32> = v[..8 * n].to_vec();
    let mut out_eps = [UNSET; 4];
    let eps_null = e_len & 0x80 != 0;
    let eps_ptr = if eps_null { std::ptr::null_mut() } else { out_eps.as_mut_ptr() };
    let eps_len = lengths::drawn(e_len, 3);
    // SAFETY: all pointers are live buffers of the stated lengths (out_epsilon holds 4 floats).
    let st = unsafe {
        consim_segment_pair(flat.as_ptr(), flat[4 * n..].as_ptr(), n, dt, &c, work.as_mut_ptr(), work.len(),
            ends.as_mut_ptr(), ends.len(), &mut out_n, eps_ptr, eps_len)
    };
    if !eps_null && eps_len != 3 {
        assert_eq!(st, CONSIM_STATUS_DIMENSION_MISMATCH, "epsilon_len {eps_len}");
    }
    if st == CONSIM_STATUS_OK {
        if let Ok(s) = &got {
            assert_eq!(&ends[..out_n], s.ends());
            if !eps_null {
                let want = s.criterion().epsilon.map(|e| e.unwrap_or(-1.0));
                assert_eq!(out_eps[..3].iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "reported tolerances");
            }
        }
        assert_eq!(out_eps[3].to_bits(), UNSET.to_bits(), "out_epsilon written past 3");
    } else {
        assert_eq!(out_n, usize::MAX);
        assert!(ends.iter().all(|&e| e == 0xFFFF_FFFF));
        assert!(out_eps.iter().all(|v| v.to_bits() == UNSET.to_bits()), "failed call wrote out_epsilon");
    }
});

//! The C ABI of segmentation (`consim_segment_*`) exercised from Rust: results equal the core's,
//! every documented error status, and failed calls write nothing.

use consim::segment::*;
use consim::status::consim_status_t::{self, *};
use consim_core::segment::{
    self as seg, Attribute, Criterion, PairMode, SegmentConfig, Segmentation,
};
use std::ptr::{null, null_mut};

const N: usize = 40;

fn pair() -> (Vec<f32>, Vec<f32>) {
    let mut a = Vec::new();
    let mut b = Vec::new();
    for t in 0..N {
        let tf = t as f32;
        a.extend_from_slice(&[tf, 0.0, 0.0, 10.0 + 0.2 * tf]);
        let h = if (10..30).contains(&t) {
            0.1 * libm::sinf(tf * 0.3)
        } else {
            0.0
        };
        b.extend_from_slice(&[tf, 0.5 * h, h, 12.0]);
    }
    (a, b)
}

fn config() -> consim_segment_config_t {
    consim_segment_config_t {
        epsilon: [1.0, 0.03, -1.0],
        curvature_min_speed: CONSIM_SEGMENT_DEFAULT_CURVATURE_MIN_SPEED,
        min_length: 1,
        max_segments: 0,
        mode: CONSIM_SEGMENT_MODE_JOINT,
    }
}

struct Out {
    ends: [u32; 64],
    n: usize,
    eps: [f32; 3],
}

fn call(
    a: &[f32],
    b: &[f32],
    n: usize,
    dt: f32,
    cfg: &consim_segment_config_t,
    work: &mut [u32],
    out: &mut Out,
) -> consim_status_t {
    let wp = if work.is_empty() {
        null_mut()
    } else {
        work.as_mut_ptr()
    };
    // SAFETY: all pointers are live buffers of the stated lengths (a, b hold ≥ 4·n floats).
    unsafe {
        consim_segment_pair(
            a.as_ptr(),
            b.as_ptr(),
            n,
            dt,
            cfg,
            wp,
            work.len(),
            out.ends.as_mut_ptr(),
            out.ends.len(),
            &mut out.n,
            out.eps.as_mut_ptr(),
            3,
        )
    }
}

fn fresh() -> Out {
    Out {
        ends: [0xAAAA_AAAA; 64],
        n: 777,
        eps: [9.0; 3],
    }
}

fn states(v: &[f32]) -> Vec<[f32; 4]> {
    v.chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect()
}

#[test]
fn matches_the_core_in_both_modes() {
    let (a, b) = pair();
    for (mode, pm) in [
        (CONSIM_SEGMENT_MODE_JOINT, PairMode::Joint),
        (CONSIM_SEGMENT_MODE_THESIS_RULE, PairMode::ThesisRule),
    ] {
        for (l, m) in [(1u32, 0u32), (3, 64), (1, 2), (4, 3)] {
            let cfg = consim_segment_config_t {
                mode,
                min_length: l,
                max_segments: m,
                ..config()
            };
            let mut work = vec![0u32; consim_segment_work_len(N, l)];
            let mut out = fresh();
            assert_eq!(
                call(&a, &b, N, 0.1, &cfg, &mut work, &mut out),
                CONSIM_STATUS_OK
            );
            let core_cfg = SegmentConfig {
                criterion: Criterion::none()
                    .with(Attribute::Speed, 1.0)
                    .with(Attribute::Heading, 0.03),
                min_length: l as usize,
                max_segments: (m > 0).then_some(m as usize),
                mode: pm,
            };
            let s: Segmentation<256> =
                seg::segment_pair(&states(&a), &states(&b), 0.1, &core_cfg, &mut work).unwrap();
            assert_eq!(&out.ends[..out.n], s.ends());
            assert_eq!(out.ends[out.n], 0xAAAA_AAAA, "wrote past the segments");
            let e = s.criterion().epsilon;
            assert_eq!(out.eps, [e[0].unwrap(), e[1].unwrap(), -1.0]);
            if m > 0 {
                assert!(out.n <= m as usize);
            }
        }
    }
    assert_eq!(consim_segment_work_len(148, 1), 0);
    assert_eq!(consim_segment_work_len(148, 2), 21 * 148 + 3);
    assert_eq!(consim_segment_work_len(usize::MAX, 2), usize::MAX);
}

#[test]
fn errors_write_nothing() {
    let (a, b) = pair();
    let cfg = config();
    let check = |s: consim_segment_config_t,
                 a: &[f32],
                 n: usize,
                 dt: f32,
                 work: &mut [u32],
                 want: consim_status_t| {
        let mut out = fresh();
        assert_eq!(call(a, &b, n, dt, &s, work, &mut out), want);
        assert_eq!(out.n, 777);
        assert!(out.ends.iter().all(|&e| e == 0xAAAA_AAAA));
        assert_eq!(out.eps, [9.0; 3]);
    };
    let mut nan = a.clone();
    nan[13] = f32::NAN;
    check(cfg, &nan, N, 0.1, &mut [], CONSIM_STATUS_NON_FINITE);
    check(cfg, &a, 0, 0.1, &mut [], CONSIM_STATUS_EMPTY);
    check(cfg, &a, N, 0.0, &mut [], CONSIM_STATUS_INVALID_ARGUMENT);
    check(cfg, &a, N, f32::INFINITY, &mut [], CONSIM_STATUS_NON_FINITE);
    check(
        consim_segment_config_t {
            epsilon: [f32::NAN, 0.1, 0.1],
            ..cfg
        },
        &a,
        N,
        0.1,
        &mut [],
        CONSIM_STATUS_NON_FINITE,
    );
    check(
        consim_segment_config_t { mode: 2, ..cfg },
        &a,
        N,
        0.1,
        &mut [],
        CONSIM_STATUS_UNKNOWN_ENUM,
    );
    check(
        consim_segment_config_t {
            min_length: 0,
            ..cfg
        },
        &a,
        N,
        0.1,
        &mut [],
        CONSIM_STATUS_INVALID_ARGUMENT,
    );
    check(
        consim_segment_config_t {
            curvature_min_speed: 0.0,
            ..cfg
        },
        &a,
        N,
        0.1,
        &mut [],
        CONSIM_STATUS_INVALID_ARGUMENT,
    );
    check(
        consim_segment_config_t {
            max_segments: 257,
            ..cfg
        },
        &a,
        N,
        0.1,
        &mut [],
        CONSIM_STATUS_CAPACITY_EXCEEDED,
    );
    // ε = 0 on a varying speed needs 40 segments: an ends array of 5 is too small.
    let mut out = fresh();
    let zero = consim_segment_config_t {
        epsilon: [0.0, -1.0, -1.0],
        ..cfg
    };
    // SAFETY: live buffers; ends array shorter (5) than the 40 segments needed.
    let s = unsafe {
        consim_segment_pair(
            a.as_ptr(),
            b.as_ptr(),
            N,
            0.1,
            &zero,
            null_mut(),
            0,
            out.ends.as_mut_ptr(),
            5,
            &mut out.n,
            null_mut(),
            0,
        )
    };
    assert_eq!(s, CONSIM_STATUS_BUFFER_TOO_SMALL);
    assert_eq!(out.n, 777);
    assert!(out.ends.iter().all(|&e| e == 0xAAAA_AAAA));
    // Minimum length without workspace, with a short one, and infeasible.
    let ml = consim_segment_config_t {
        min_length: 3,
        ..cfg
    };
    check(ml, &a, N, 0.1, &mut [], CONSIM_STATUS_BUFFER_TOO_SMALL);
    let mut short = vec![0u32; consim_segment_work_len(N, 3) - 1];
    check(ml, &a, N, 0.1, &mut short, CONSIM_STATUS_BUFFER_TOO_SMALL);
    let mut work = vec![0u32; consim_segment_work_len(N, 50)];
    check(
        consim_segment_config_t {
            min_length: 50,
            max_segments: 4,
            ..cfg
        },
        &a,
        N,
        0.1,
        &mut work,
        CONSIM_STATUS_INVALID_ARGUMENT,
    );
    let mut work = vec![0u32; consim_segment_work_len(N, 3)];
    check(
        consim_segment_config_t {
            epsilon: [0.0, -1.0, -1.0],
            ..ml
        },
        &a,
        N,
        0.1,
        &mut work,
        CONSIM_STATUS_INVALID_ARGUMENT,
    );
    // NULL and misaligned pointers.
    let mut out = fresh();
    // SAFETY: NULL / misaligned pointers are rejected before any access.
    unsafe {
        assert_eq!(
            consim_segment_pair(
                null(),
                b.as_ptr(),
                N,
                0.1,
                &cfg,
                null_mut(),
                0,
                out.ends.as_mut_ptr(),
                64,
                &mut out.n,
                null_mut(),
                0
            ),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_segment_pair(
                a.as_ptr(),
                b.as_ptr(),
                N,
                0.1,
                null(),
                null_mut(),
                0,
                out.ends.as_mut_ptr(),
                64,
                &mut out.n,
                null_mut(),
                0
            ),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_segment_pair(
                a.as_ptr(),
                b.as_ptr(),
                N,
                0.1,
                &cfg,
                null_mut(),
                0,
                null_mut(),
                64,
                &mut out.n,
                null_mut(),
                0
            ),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_segment_pair(
                a.as_ptr(),
                b.as_ptr(),
                N,
                0.1,
                &cfg,
                null_mut(),
                0,
                out.ends.as_mut_ptr(),
                64,
                null_mut(),
                null_mut(),
                0
            ),
            CONSIM_STATUS_NULL_POINTER
        );
        let mis = (a.as_ptr() as *const u8).add(1) as *const f32;
        assert_eq!(
            consim_segment_pair(
                mis,
                b.as_ptr(),
                N - 1,
                0.1,
                &cfg,
                null_mut(),
                0,
                out.ends.as_mut_ptr(),
                64,
                &mut out.n,
                null_mut(),
                0
            ),
            CONSIM_STATUS_MISALIGNED
        );
        assert_eq!(
            consim_segment_pair(
                a.as_ptr(),
                b.as_ptr(),
                usize::MAX / 2,
                0.1,
                &cfg,
                null_mut(),
                0,
                out.ends.as_mut_ptr(),
                64,
                &mut out.n,
                null_mut(),
                0
            ),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
    }
    assert_eq!(out.n, 777);
}

#[test]
fn features_psi_and_validity_count() {
    let (a, b) = pair();
    let mut out = fresh();
    assert_eq!(
        call(&a, &b, N, 0.1, &config(), &mut [], &mut out),
        CONSIM_STATUS_OK
    );
    let k = out.n;
    let d = 2;
    let phi_a: Vec<f32> = (0..N * d).map(|i| (i % 7) as f32 * 0.5).collect();
    let phi_b: Vec<f32> = (0..N * d).map(|i| (i % 5) as f32 * 0.25).collect();
    let mut f = vec![-3.0f32; k * d + 2];
    let mut p = vec![-3.0f32; k * d + 2];
    // SAFETY: live buffers of the given lengths.
    unsafe {
        assert_eq!(
            consim_segment_features(
                out.ends.as_ptr(),
                k,
                phi_a.as_ptr(),
                N,
                d,
                f.as_mut_ptr(),
                f.len()
            ),
            CONSIM_STATUS_OK
        );
        assert_eq!(
            consim_segment_psi(
                out.ends.as_ptr(),
                k,
                phi_a.as_ptr(),
                phi_b.as_ptr(),
                N,
                d,
                p.as_mut_ptr(),
                p.len()
            ),
            CONSIM_STATUS_OK
        );
    }
    assert_eq!(&f[k * d..], &[-3.0, -3.0]);
    let mut start = 0;
    for s in 0..k {
        let end = out.ends[s] as usize;
        for j in 0..d {
            let fa: f32 = (start..end).map(|t| phi_a[t * d + j]).sum();
            let fb: f32 = (start..end).map(|t| phi_b[t * d + j]).sum();
            assert!((f[s * d + j] - fa).abs() < 1e-4);
            assert!((p[s * d + j] - (fa - fb)).abs() < 1e-4);
        }
        start = end;
    }
    let before = f.clone();
    let bad_ends = [3u32, 2, N as u32];
    let mut nanphi = phi_a.clone();
    nanphi[5] = f32::NAN;
    // SAFETY: live buffers of the given lengths.
    unsafe {
        assert_eq!(
            consim_segment_features(
                bad_ends.as_ptr(),
                3,
                phi_a.as_ptr(),
                N,
                d,
                f.as_mut_ptr(),
                f.len()
            ),
            CONSIM_STATUS_DIMENSION_MISMATCH
        );
        assert_eq!(
            consim_segment_features(
                out.ends.as_ptr(),
                k,
                phi_a.as_ptr(),
                N,
                d,
                f.as_mut_ptr(),
                k * d - 1
            ),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert_eq!(
            consim_segment_features(
                out.ends.as_ptr(),
                k,
                phi_a.as_ptr(),
                N,
                0,
                f.as_mut_ptr(),
                f.len()
            ),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            consim_segment_features(
                out.ends.as_ptr(),
                k,
                nanphi.as_ptr(),
                N,
                d,
                f.as_mut_ptr(),
                f.len()
            ),
            CONSIM_STATUS_NON_FINITE
        );
        assert_eq!(
            consim_segment_features(
                out.ends.as_ptr(),
                0,
                phi_a.as_ptr(),
                N,
                d,
                f.as_mut_ptr(),
                f.len()
            ),
            CONSIM_STATUS_EMPTY
        );
        assert_eq!(
            consim_segment_psi(
                out.ends.as_ptr(),
                k,
                phi_a.as_ptr(),
                null(),
                N,
                d,
                f.as_mut_ptr(),
                f.len()
            ),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_segment_psi(
                out.ends.as_ptr(),
                k,
                phi_a.as_ptr(),
                nanphi.as_ptr(),
                N,
                d,
                f.as_mut_ptr(),
                f.len()
            ),
            CONSIM_STATUS_NON_FINITE
        );
    }
    assert_eq!(f, before);
    // Validity: joint segments valid on both; a single whole segment is not.
    let cfg = config();
    let mut bad = 99usize;
    let whole = [N as u32];
    // SAFETY: live buffers of the given lengths.
    unsafe {
        assert_eq!(
            consim_segment_count_invalid(a.as_ptr(), N, 0.1, &cfg, out.ends.as_ptr(), k, &mut bad),
            CONSIM_STATUS_OK
        );
        assert_eq!(bad, 0);
        assert_eq!(
            consim_segment_count_invalid(b.as_ptr(), N, 0.1, &cfg, whole.as_ptr(), 1, &mut bad),
            CONSIM_STATUS_OK
        );
        assert_eq!(bad, 1);
        bad = 99;
        assert_eq!(
            consim_segment_count_invalid(b.as_ptr(), N, 0.1, &cfg, bad_ends.as_ptr(), 3, &mut bad),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            consim_segment_count_invalid(b.as_ptr(), N, 0.1, &cfg, whole.as_ptr(), 0, &mut bad),
            CONSIM_STATUS_EMPTY
        );
    }
    assert_eq!(bad, 99);
}

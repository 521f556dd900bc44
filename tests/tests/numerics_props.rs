//! Property tests of the core numerics (proptest; regressions are committed under
//! `tests/proptest-regressions/`).

use consim_core::math::{kernel, linalg, special};
use consim_core::rng::{Rng, StreamId};
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f32> {
    -1.0e3f32..1.0e3f32
}

proptest! {
    #[test]
    fn dot_is_symmetric_bitwise(v in prop::collection::vec((finite(), finite()), 0..64)) {
        let (a, b): (Vec<f32>, Vec<f32>) = v.into_iter().unzip();
        prop_assert_eq!(kernel::dot(&a, &b).to_bits(), kernel::dot(&b, &a).to_bits());
        // Close to the f64 sum (error bound of recursive summation).
        let exact: f64 = a.iter().zip(&b).map(|(x, y)| *x as f64 * *y as f64).sum();
        let mag: f64 = a.iter().zip(&b).map(|(x, y)| (*x as f64 * *y as f64).abs()).sum();
        prop_assert!((kernel::dot(&a, &b) as f64 - exact).abs() <= 1e-5 * mag + 1e-30);
    }

    #[test]
    fn sigmoid_is_monotone_and_bounded(x in -100.0f32..100.0, dx in 0.0f32..10.0) {
        let (s0, s1) = (special::sigmoid(x), special::sigmoid(x + dx));
        prop_assert!((0.0..=1.0).contains(&s0));
        prop_assert!(s1 >= s0);
        prop_assert!((special::log_sigmoid(x) - libm::logf(s0)).abs() <= 1e-5 * (1.0 + x.abs()) || s0 < f32::MIN_POSITIVE);
    }

    #[test]
    fn logsumexp_bounds(v in prop::collection::vec(finite(), 1..50)) {
        let m = v.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        let l = special::logsumexp(&v);
        prop_assert!(l >= m - 1e-4);
        prop_assert!(l <= m + (v.len() as f32).ln() + 1e-4);
    }

    #[test]
    fn binary_entropy_is_in_range(z in -50.0f32..50.0) {
        let h = special::binary_entropy_logit(z);
        prop_assert!((0.0..=core::f32::consts::LN_2 + 1e-7).contains(&h));
    }

    #[test]
    fn unit_ball_samples_stay_inside(seed in any::<u64>(), d in 1usize..12) {
        let mut r = Rng::stream(seed, StreamId::PRIOR);
        let mut w = vec![0.0f32; d];
        for _ in 0..20 {
            r.unit_ball(&mut w).unwrap();
            prop_assert!(kernel::dot(&w, &w) <= 1.0 + 1e-5);
        }
    }

    #[test]
    fn cholesky_reconstructs_spd(n in 1usize..7, v in prop::collection::vec(-2.0f32..2.0, 49)) {
        // A = B Bᵀ + I is SPD.
        let mut a = vec![0.0f32; n * n];
        for i in 0..n {
            for j in 0..n {
                let s: f32 = (0..n).map(|k| v[i * 7 + k] * v[j * 7 + k]).sum();
                a[i * n + j] = s + if i == j { 1.0 } else { 0.0 };
            }
        }
        let mut l = vec![0.0f32; n * n];
        linalg::cholesky(&a, n, &mut l).unwrap();
        for i in 0..n {
            for j in 0..n {
                let s: f32 = (0..n).map(|k| l[i * n + k] * l[j * n + k]).sum();
                prop_assert!((s - a[i * n + j]).abs() <= 1e-4 * (1.0 + a[i * n + j].abs()));
            }
        }
    }
}

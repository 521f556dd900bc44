//! Acquisition functions and query choice against independent f64 computations.

#![allow(clippy::needless_range_loop)]

use consim_core::query::{self, Acquisition};
use consim_core::rng::{Rng, StreamId};
use consim_core::Error;

/// A random weighted sample set in the unit ball.
fn sample_set(m: usize, d: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut r = Rng::stream(seed, StreamId(50));
    let mut s = vec![0.0f32; m * d];
    for w in s.chunks_mut(d) {
        r.unit_ball(w).unwrap();
        // Skew the cloud so that the posterior is not symmetric.
        w[0] = 0.5 * w[0] + 0.4;
    }
    let mut w: Vec<f32> = (0..m).map(|_| 0.2 + r.uniform()).collect();
    let t: f32 = w.iter().sum();
    w.iter_mut().for_each(|x| *x /= t);
    (s, w)
}

fn sig(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

fn h(p: f64) -> f64 {
    if p <= 0.0 || p >= 1.0 {
        0.0
    } else {
        -p * p.ln() - (1.0 - p) * (1.0 - p).ln()
    }
}

fn ig64(s: &[f32], w: &[f32], d: usize, psi: &[f32], beta: f64) -> f64 {
    let (mut pbar, mut cond) = (0.0, 0.0);
    for (x, &p) in s.chunks(d).zip(w) {
        let z: f64 = x
            .iter()
            .zip(psi)
            .map(|(a, &b)| *a as f64 * b as f64)
            .sum::<f64>()
            * beta;
        pbar += p as f64 * sig(z);
        cond += p as f64 * h(sig(z));
    }
    h(pbar) - cond
}

/// Brute-force joint information in f64 over all answer patterns.
fn joint64(s: &[f32], w: &[f32], d: usize, psis: &[f32], subset: &[usize], beta: f64) -> f64 {
    let k = subset.len();
    let mut hj = 0.0;
    for a in 0..(1usize << k) {
        let mut pa = 0.0;
        for (x, &p) in s.chunks(d).zip(w) {
            let mut prod = p as f64;
            for (j, &seg) in subset.iter().enumerate() {
                let psi = &psis[seg * d..(seg + 1) * d];
                let z: f64 = x
                    .iter()
                    .zip(psi)
                    .map(|(u, &v)| *u as f64 * v as f64)
                    .sum::<f64>()
                    * beta;
                prod *= if (a >> j) & 1 == 1 { sig(z) } else { sig(-z) };
            }
            pa += prod;
        }
        if pa > 0.0 {
            hj -= pa * pa.ln();
        }
    }
    let mut cond = 0.0;
    for &seg in subset {
        let psi = &psis[seg * d..(seg + 1) * d];
        for (x, &p) in s.chunks(d).zip(w) {
            let z: f64 = x
                .iter()
                .zip(psi)
                .map(|(u, &v)| *u as f64 * v as f64)
                .sum::<f64>()
                * beta;
            cond += p as f64 * h(sig(z));
        }
    }
    hj - cond
}

#[test]
fn information_gain_forms_bounds_and_zero_query() {
    let d = 4;
    let (s, w) = sample_set(300, d, 1);
    let mut r = Rng::stream(2, StreamId(51));
    let ln2 = std::f32::consts::LN_2;
    for i in 0..200 {
        let scale = [0.1f32, 1.0, 5.0, 50.0][i % 4];
        let psi: Vec<f32> = (0..d).map(|_| r.uniform_in(-scale, scale)).collect();
        for beta in [0.5f32, 1.0, 4.0] {
            let a = query::information_gain(&view(&s, &w, d, beta), &psi).unwrap();
            let b = query::information_gain_kl_form(&view(&s, &w, d, beta), &psi).unwrap();
            let want = ig64(&s, &w, d, &psi, beta as f64);
            assert!((a - b).abs() < 2e-5, "forms differ: {a} {b}");
            assert!((a as f64 - want).abs() < 2e-5, "{a} vs f64 {want}");
            assert!((0.0..=ln2).contains(&a));
            // Swapping τ_A and τ_B does not change the information.
            let neg: Vec<f32> = psi.iter().map(|x| -x).collect();
            let c = query::information_gain(&view(&s, &w, d, beta), &neg).unwrap();
            assert!((a - c).abs() < 2e-6);
        }
    }
    assert_eq!(
        query::information_gain(&view(&s, &w, d, 1.0), &[0.0; 4]).unwrap(),
        0.0
    );
    assert_eq!(
        query::volume_removal(&view(&s, &w, d, 1.0), &[0.0; 4]).unwrap(),
        0.0
    );
}

#[test]
fn information_gain_gradient_matches_finite_differences() {
    let d = 3;
    let (s, w) = sample_set(200, d, 3);
    let mut r = Rng::stream(4, StreamId(52));
    for _ in 0..20 {
        let psi: Vec<f32> = (0..d).map(|_| r.uniform_in(-3.0, 3.0)).collect();
        let mut g = vec![0.0f32; d];
        let v = query::information_gain_gradient(&view(&s, &w, d, 1.5), &psi, &mut g).unwrap();
        assert!((v as f64 - ig64(&s, &w, d, &psi, 1.5)).abs() < 2e-5);
        for j in 0..d {
            let eps = 1e-4f32;
            let mut p = psi.clone();
            p[j] += eps;
            let up = ig64(&s, &w, d, &p, 1.5);
            p[j] -= 2.0 * eps;
            let dn = ig64(&s, &w, d, &p, 1.5);
            let fd = (up - dn) / (2.0 * eps as f64);
            assert!(
                (g[j] as f64 - fd).abs() < 1e-3 * (1.0 + fd.abs()),
                "∂{j}: {} vs {fd}",
                g[j]
            );
        }
    }
}

#[test]
fn volume_removal_is_sadigh_min_form_and_logistic_form_is_maximal_at_zero() {
    let d = 3;
    let (s, w) = sample_set(400, d, 5);
    let mut r = Rng::stream(6, StreamId(53));
    let logistic_vr = |psi: &[f32]| {
        let (mut a, mut b) = (0.0f64, 0.0f64);
        for (x, &p) in s.chunks(d).zip(&w) {
            let z: f64 = x.iter().zip(psi).map(|(u, &v)| *u as f64 * v as f64).sum();
            a += p as f64 * (1.0 - sig(z));
            b += p as f64 * (1.0 - sig(-z));
        }
        a.min(b)
    };
    for _ in 0..100 {
        let psi: Vec<f32> = (0..d).map(|_| r.uniform_in(-2.0, 2.0)).collect();
        let (mut a, mut b) = (0.0f64, 0.0f64);
        for (x, &p) in s.chunks(d).zip(&w) {
            let z: f64 = x.iter().zip(&psi).map(|(u, &v)| *u as f64 * v as f64).sum();
            a += p as f64 * (1.0 - z.exp().min(1.0));
            b += p as f64 * (1.0 - (-z).exp().min(1.0));
        }
        let got = query::volume_removal(&view(&s, &w, d, 1.0), &psi).unwrap() as f64;
        assert!((got - a.min(b)).abs() < 1e-5);
        // The reason the logistic form is not offered: ψ = 0 beats every real query.
        assert!(logistic_vr(&psi) < logistic_vr(&[0.0; 3]));
    }
    assert!((logistic_vr(&[0.0; 3]) - 0.5).abs() < 1e-6);
}

#[test]
fn joint_information_bounds_and_brute_force() {
    let d = 3;
    for (m, seed) in [(50usize, 7u64), (400, 8)] {
        let (s, w) = sample_set(m, d, seed);
        let mut r = Rng::stream(seed, StreamId(54));
        for k in 1..=8usize {
            let psis: Vec<f32> = (0..k * d).map(|_| r.uniform_in(-3.0, 3.0)).collect();
            let joint = query::joint_information(&view(&s, &w, d, 1.0), &psis).unwrap();
            let all: Vec<usize> = (0..k).collect();
            let want = joint64(&s, &w, d, &psis, &all, 1.0);
            assert!(
                (joint as f64 - want).abs() < 1e-4,
                "K={k}: {joint} vs {want}"
            );
            let mut ik = vec![0.0f32; k];
            query::segment_information(&view(&s, &w, d, 1.0), &psis, &mut ik).unwrap();
            let max = ik.iter().cloned().fold(0.0f32, f32::max);
            let sum: f32 = ik.iter().sum();
            let upper = sum
                .min(k as f32 * std::f32::consts::LN_2)
                .min((m as f32).ln());
            assert!(max <= joint + 1e-4, "K={k}: max I_k {max} > joint {joint}");
            assert!(joint <= upper + 1e-4, "K={k}: joint {joint} > {upper}");
            if k == 1 {
                let i = query::information_gain(&view(&s, &w, d, 1.0), &psis).unwrap();
                assert!((i - joint).abs() < 1e-5);
            }
            // Best segment = argmax of the per-segment gains.
            let (bk, bv) = query::best_segment(&view(&s, &w, d, 1.0), &psis).unwrap();
            assert_eq!(bv, max);
            assert_eq!(ik[bk], max);
        }
    }
}

#[test]
fn greedy_segments_against_brute_force_subsets() {
    let d = 2;
    let (s, w) = sample_set(200, d, 9);
    let mut r = Rng::stream(10, StreamId(55));
    let k = 6;
    let psis: Vec<f32> = (0..k * d).map(|_| r.uniform_in(-3.0, 3.0)).collect();
    for rr in 1..=4usize {
        let mut chosen = vec![0usize; rr];
        let v = query::greedy_segments(&view(&s, &w, d, 1.0), &psis, &mut chosen).unwrap();
        let check = query::joint_information_of(&view(&s, &w, d, 1.0), &psis, &chosen).unwrap();
        assert!((v - check).abs() < 1e-6);
        // Best subset of size rr by brute force.
        let mut best = 0.0f64;
        for mask in 0..(1usize << k) {
            if mask.count_ones() as usize == rr {
                let sub: Vec<usize> = (0..k).filter(|i| mask >> i & 1 == 1).collect();
                best = best.max(joint64(&s, &w, d, &psis, &sub, 1.0));
            }
        }
        assert!(v as f64 >= (1.0 - 1.0 / std::f64::consts::E) * best - 1e-5);
        assert!(v as f64 <= best + 1e-4);
        if rr == 1 {
            assert_eq!(
                chosen[0],
                query::best_segment(&view(&s, &w, d, 1.0), &psis).unwrap().0
            );
        }
    }
    // Bad subsets and sizes.
    assert_eq!(
        query::joint_information_of(&view(&s, &w, d, 1.0), &psis, &[0, 0]),
        Err(Error::InvalidArgument)
    );
    assert_eq!(
        query::joint_information_of(&view(&s, &w, d, 1.0), &psis, &[6]),
        Err(Error::InvalidArgument)
    );
    let nine: Vec<f32> = vec![1.0; 9 * d];
    assert_eq!(
        query::joint_information(&view(&s, &w, d, 1.0), &nine),
        Err(Error::CapacityExceeded)
    );
    let mut seven = vec![0usize; 7];
    assert_eq!(
        query::greedy_segments(&view(&s, &w, d, 1.0), &psis, &mut seven),
        Err(Error::InvalidArgument)
    );
}

#[test]
fn best_pair_is_the_exhaustive_maximum() {
    let d = 5;
    let (s, w) = sample_set(100, d, 11);
    let mut r = Rng::stream(12, StreamId(56));
    let n = 40;
    let feats: Vec<f32> = (0..n * d).map(|_| r.normal()).collect();
    let mut rng = Rng::stream(1, StreamId::QUERY);
    for acq in [Acquisition::InformationGain, Acquisition::VolumeRemoval] {
        let before = rng.clone();
        let c = query::best_pair(&view(&s, &w, d, 1.0), &feats, acq, &mut rng).unwrap();
        assert_eq!(rng, before, "deterministic acquisitions do not draw");
        let mut best = (0, 0, f64::NEG_INFINITY);
        for i in 0..n {
            for j in i + 1..n {
                let psi: Vec<f32> = (0..d)
                    .map(|k| feats[i * d + k] - feats[j * d + k])
                    .collect();
                let v = match acq {
                    Acquisition::InformationGain => ig64(&s, &w, d, &psi, 1.0),
                    _ => query::volume_removal(&view(&s, &w, d, 1.0), &psi).unwrap() as f64,
                };
                if v > best.2 {
                    best = (i, j, v);
                }
            }
        }
        assert_eq!((c.first, c.second), (best.0, best.1), "{acq:?}");
        assert!((c.score as f64 - best.2).abs() < 1e-5);
    }
    // Random: every pair about equally often.
    let n = 5;
    let mut counts = vec![0usize; n * n];
    for _ in 0..5000 {
        let c = query::best_pair(
            &view(&s, &w, d, 1.0),
            &feats[..n * d],
            Acquisition::Random,
            &mut rng,
        )
        .unwrap();
        assert!(c.first < c.second && c.second < n);
        counts[c.first * n + c.second] += 1;
    }
    let e = 500.0;
    let chi2: f64 = counts
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| (c as f64 - e).powi(2) / e)
        .sum();
    assert_eq!(counts.iter().filter(|&&c| c > 0).count(), 10);
    assert!(chi2 < 27.9, "χ²(9) = {chi2}");
    // Bad input.
    let mut bad = feats.clone();
    bad[7] = f32::NAN;
    let before = rng.clone();
    assert_eq!(
        query::best_pair(&view(&s, &w, d, 1.0), &bad, Acquisition::Random, &mut rng),
        Err(Error::NonFinite)
    );
    assert_eq!(
        query::best_pair(
            &view(&s, &w, d, 1.0),
            &feats[..d],
            Acquisition::InformationGain,
            &mut rng
        ),
        Err(Error::InvalidArgument)
    );
    assert_eq!(
        query::best_pair(
            &view(&s, &w, d, 1.0),
            &feats[..d + 1],
            Acquisition::InformationGain,
            &mut rng
        ),
        Err(Error::DimensionMismatch)
    );
    assert_eq!(rng, before);
    assert_eq!(
        query::information_gain(&view(&s, &w, d, 1.0), &[1.0, f32::INFINITY, 0.0, 0.0, 0.0]),
        Err(Error::NonFinite)
    );
    assert_eq!(
        query::information_gain(&view(&s, &w, d, 1.0), &[1.0; 4]),
        Err(Error::DimensionMismatch)
    );
    assert_eq!(
        consim_core::reward::SampleSet::new(&s, &w, d, 0.0).err(),
        Some(Error::InvalidArgument)
    );
}

/// Issue 14, item 8: the caller bounds the candidate-set search. With a cap below the
/// `P = N(N−1)/2` pairs exactly `cap` pairs are scored (the random acquisition draws one
/// uniform per scored pair), they are the evenly spread `⌊k·P/cap⌋`, and the choice is the
/// maximum over them (brute force); with a cap of `P` or more it is `best_pair`.
#[test]
fn best_pair_within_scores_at_most_max_pairs_and_takes_their_maximum() {
    let d = 5;
    let (s, w) = sample_set(64, d, 21);
    let mut r = Rng::stream(22, StreamId(57));
    let n = 30;
    let feats: Vec<f32> = (0..n * d).map(|_| r.normal()).collect();
    let p = n * (n - 1) / 2;
    assert_eq!(query::pair_count(n), p);
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .collect();
    let vr = Acquisition::VolumeRemoval;
    for cap in [1, 7, 100, p - 1] {
        let picks: Vec<usize> = (0..cap).map(|k| k * p / cap).collect();
        let mut best = (0, 0, f32::NEG_INFINITY);
        for &ix in &picks {
            let (i, j) = pairs[ix];
            let psi: Vec<f32> = (0..d)
                .map(|k| feats[i * d + k] - feats[j * d + k])
                .collect();
            let v = query::volume_removal(&view(&s, &w, d, 1.0), &psi).unwrap();
            if v > best.2 {
                best = (i, j, v);
            }
        }
        let mut rng = Rng::stream(3, StreamId::QUERY);
        let c = query::best_pair_within(&view(&s, &w, d, 1.0), &feats, vr, cap, &mut rng).unwrap();
        assert_eq!((c.first, c.second, c.score), best, "cap {cap}");
        // Work bound: the random acquisition draws exactly one uniform per scored pair.
        let mut drawn = Rng::stream(4, StreamId::QUERY);
        let mut expect = drawn.clone();
        let ra = Acquisition::Random;
        query::best_pair_within(&view(&s, &w, d, 1.0), &feats, ra, cap, &mut drawn).unwrap();
        for _ in 0..cap {
            expect.uniform();
        }
        assert_eq!(drawn, expect, "cap {cap}: not exactly {cap} pairs scored");
    }
    let mut a = Rng::stream(5, StreamId::QUERY);
    let mut b = a.clone();
    let full = query::best_pair(&view(&s, &w, d, 1.0), &feats, vr, &mut a).unwrap();
    for cap in [p, p + 1, usize::MAX] {
        let c = query::best_pair_within(&view(&s, &w, d, 1.0), &feats, vr, cap, &mut b).unwrap();
        assert_eq!(c, full);
    }
    assert_eq!(
        query::best_pair_within(&view(&s, &w, d, 1.0), &feats, vr, 0, &mut b),
        Err(Error::InvalidArgument)
    );
}

/// The validated posterior view of `(samples, weights, dim, beta)` (panics on bad input).
fn view<'a>(s: &'a [f32], w: &'a [f32], d: usize, beta: f32) -> consim_core::reward::SampleSet<'a> {
    consim_core::reward::SampleSet::new(s, w, d, beta).unwrap()
}

/// Issue 20 item 4: a batch of `b` pairs chosen greedily by joint information, against brute
/// force over every `b`-set of the `N(N−1)/2` pairs (f64 joint information).
#[test]
fn batch_pairs_against_brute_force() {
    let d = 3;
    let (s, w) = sample_set(120, d, 31);
    let set = view(&s, &w, d, 1.0);
    let mut r = Rng::stream(32, StreamId(58));
    let n = 6;
    let feats: Vec<f32> = (0..n * d).map(|_| r.normal()).collect();
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .collect();
    let psi_of = |&(i, j): &(usize, usize)| -> Vec<f32> {
        (0..d)
            .map(|k| feats[i * d + k] - feats[j * d + k])
            .collect()
    };
    for b in 1..=3usize {
        let (mut f, mut g) = (vec![0usize; b], vec![0usize; b]);
        let v = query::batch_pairs(&set, &feats, usize::MAX, &mut f, &mut g).unwrap();
        let chosen: Vec<(usize, usize)> = f.iter().copied().zip(g.iter().copied()).collect();
        assert!(chosen.iter().all(|&(i, j)| i < j && j < n));
        let psis: Vec<f32> = chosen.iter().flat_map(psi_of).collect();
        let all: Vec<usize> = (0..b).collect();
        let exact = joint64(&s, &w, d, &psis, &all, 1.0);
        assert!((v as f64 - exact).abs() < 1e-4, "b={b}: {v} vs {exact}");
        let mut best = 0.0f64;
        let p = pairs.len();
        for mask in 0u32..(1 << p) {
            if mask.count_ones() as usize == b {
                let q: Vec<f32> = (0..p)
                    .filter(|i| mask >> i & 1 == 1)
                    .flat_map(|i| psi_of(&pairs[i]))
                    .collect();
                best = best.max(joint64(&s, &w, d, &q, &all, 1.0));
            }
        }
        println!("batch of {b}: greedy {v:.4}, best {best:.4}");
        assert!(v as f64 <= best + 1e-4);
        assert!(v as f64 >= (1.0 - 1.0 / std::f64::consts::E) * best - 1e-5);
        if b == 1 {
            let ig = query::information_gain(&set, &psis).unwrap();
            assert!((v - ig).abs() < 1e-5);
        }
    }
    // Bad sizes: nothing written.
    let (mut f, mut g) = (vec![7usize; 9], vec![7usize; 9]);
    assert_eq!(
        query::batch_pairs(&set, &feats, usize::MAX, &mut f, &mut g),
        Err(Error::CapacityExceeded)
    );
    let (mut f, mut g) = (vec![7usize; 3], vec![7usize; 2]);
    assert_eq!(
        query::batch_pairs(&set, &feats, usize::MAX, &mut f, &mut g),
        Err(Error::InvalidArgument)
    );
    let (mut f, mut g) = (vec![7usize; 3], vec![7usize; 3]);
    assert_eq!(
        query::batch_pairs(&set, &feats, 2, &mut f, &mut g),
        Err(Error::InvalidArgument)
    );
    assert!(f.iter().chain(&g).all(|&v| v == 7));
}

//! K-way answers (best-of-K and Plackett–Luce rankings, issue 20 item 1): the posterior
//! against an exact grid posterior in 2-D and 3-D, the K-way information gain against
//! brute-force enumeration in f64, `K = 2` against today's pairwise update bit for bit, the
//! greedy K-tuple choice against brute force, and bad input.

#![allow(clippy::needless_range_loop)]

mod reward_common;
use consim_core::query::{self, ChoiceKind};
use consim_core::reward::{Answer, Posterior, PosteriorConfig, SampleSet};
use consim_core::rng::{Rng, StreamId};
use consim_core::Error;
use reward_common::*;

/// A random cloud of `m` samples in the unit ball with random weights.
fn cloud(m: usize, d: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let mut r = Rng::stream(seed, StreamId(61));
    let mut s = Vec::new();
    while s.len() < m * d {
        let w: Vec<f32> = (0..d).map(|_| r.uniform_in(-1.0, 1.0)).collect();
        if w.iter().map(|x| x * x).sum::<f32>() <= 1.0 {
            s.extend(w);
        }
    }
    let wt = (0..m).map(|_| r.uniform_in(0.1, 1.0)).collect();
    (s, wt)
}

#[test]
fn k_way_information_equals_brute_force_enumeration() {
    for d in [2usize, 3, 5] {
        let (s, wt) = cloud(200, d, d as u64);
        let mut r = Rng::stream(7, StreamId(62));
        for beta in [0.5f32, 1.0, 3.0] {
            let set = SampleSet::new(&s, &wt, d, beta).unwrap();
            for k in 2..=8usize {
                let feats: Vec<f32> = (0..k * d).map(|_| 2.0 * r.normal()).collect();
                let got = query::choice_information(&set, &feats, ChoiceKind::BestOf).unwrap();
                let want = info64(&s, &wt, d, &feats, ChoiceKind::BestOf, beta as f64);
                assert!(
                    (got as f64 - want).abs() < 3e-5,
                    "best-of-{k}: {got} vs {want}"
                );
                assert!(got as f64 <= (k as f64).ln() + 1e-6);
                if k <= query::MAX_RANKING_OPTIONS {
                    let got = query::choice_information(&set, &feats, ChoiceKind::Ranking).unwrap();
                    let want = info64(&s, &wt, d, &feats, ChoiceKind::Ranking, beta as f64);
                    assert!(
                        (got as f64 - want).abs() < 1e-4,
                        "ranking {k}: {got} vs {want}"
                    );
                } else {
                    assert_eq!(
                        query::choice_information(&set, &feats, ChoiceKind::Ranking),
                        Err(Error::CapacityExceeded)
                    );
                }
                if k == 2 {
                    let psi: Vec<f32> = (0..d).map(|j| feats[j] - feats[d + j]).collect();
                    let ig = query::information_gain(&set, &psi).unwrap();
                    assert!((got - ig).abs() < 2e-5, "K = 2 is pairwise: {got} vs {ig}");
                }
            }
        }
    }
}

/// What the grid check feeds the posterior: 3-way best-of / ranking answers, or
/// demonstrations (the user's pick of 4 options with β_D = 3, the posterior's β = 1).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    BestOf3,
    Ranking3,
    Demonstration,
}

fn grid_check(d: usize, n_cells: usize, mode: Mode, seed: u64) {
    let ranked = mode == Mode::Ranking3;
    let w_true: Vec<f32> = if d == 2 {
        vec![0.6, -0.8]
    } else {
        vec![0.5, -0.7, 0.5]
    };
    let ev = match mode {
        Mode::Demonstration => k_way_evidence(&w_true, 4, 6, false, 3.0, seed),
        _ => k_way_evidence(&w_true, 3, 8, ranked, 1.0, seed),
    };
    let (pts, probs) = grid(d, n_cells, &ev);
    let mut gm = vec![0.0f64; d];
    let mut g2 = vec![0.0f64; d];
    for (w, p) in pts.chunks(d).zip(&probs) {
        for j in 0..d {
            gm[j] += p * w[j];
            g2[j] += p * w[j] * w[j];
        }
    }
    let m = 2000;
    let cfg = PosteriorConfig::particles(d, m, 64);
    let mut arena = arena_for(&cfg);
    let mut post = Posterior::new(cfg, &mut arena, seed).unwrap();
    for (f, o, beta) in &ev {
        if mode == Mode::Demonstration {
            let c = o[0];
            let demo = &f[c * d..(c + 1) * d];
            let alts: Vec<f32> = (0..4)
                .filter(|&j| j != c)
                .flat_map(|j| f[j * d..(j + 1) * d].to_vec())
                .collect();
            post.update_demonstration(demo, &alts, *beta as f32, None)
                .unwrap();
        } else {
            post.update_choice(f, o, None).unwrap();
        }
    }
    let rows: usize = if ranked || mode == Mode::Demonstration {
        3
    } else {
        2
    };
    assert_eq!(post.evidence().len(), rows * ev.len());
    let mut mean = vec![0.0f32; d];
    post.mean(&mut mean).unwrap();
    let kind = if ranked {
        ChoiceKind::Ranking
    } else {
        ChoiceKind::BestOf
    };
    let mut worst: f64 = 0.0;
    for j in 0..d {
        let sd = (g2[j] - gm[j] * gm[j]).sqrt();
        worst = worst.max((mean[j] as f64 - gm[j]).abs() / sd);
    }
    // Information of fresh 3-way queries: particles against the grid posterior.
    let set = post.sample_set().unwrap();
    let gw: Vec<f32> = probs.iter().map(|&p| p as f32).collect();
    let gp: Vec<f32> = pts.iter().map(|&v| v as f32).collect();
    let mut r = Rng::stream(seed, StreamId(64));
    let mut info: f64 = 0.0;
    for _ in 0..10 {
        let f: Vec<f32> = (0..3 * d).map(|_| r.uniform_in(-2.0, 2.0)).collect();
        let got = query::choice_information(&set, &f, kind).unwrap() as f64;
        info = info.max((got - info64(&gp, &gw, d, &f, kind, 1.0)).abs());
    }
    println!(
        "{d}-D {mode:?}: mean |err|/sd {worst:.3}, info err {info:.4}, ess {:.0}",
        post.ess()
    );
    assert!(
        worst < 4.0 / ((m as f64) / 4.0).sqrt(),
        "mean error {worst}"
    );
    assert!(info < 0.01, "information error {info}");
}

#[test]
fn best_of_3_ranking_of_3_and_demonstrations_match_the_grid_posterior_2d() {
    grid_check(2, 300, Mode::BestOf3, 1);
    grid_check(2, 300, Mode::Ranking3, 2);
    grid_check(2, 300, Mode::Demonstration, 5);
}

#[test]
fn best_of_3_ranking_of_3_and_demonstrations_match_the_grid_posterior_3d() {
    grid_check(3, 50, Mode::BestOf3, 3);
    grid_check(3, 50, Mode::Ranking3, 4);
    grid_check(3, 50, Mode::Demonstration, 6);
}

#[test]
fn two_way_ranking_is_the_pairwise_update_bit_for_bit() {
    let d = 4;
    let cfg = PosteriorConfig::particles(d, 256, 64);
    let (mut a1, mut a2) = (arena_for(&cfg), arena_for(&cfg));
    let mut p1 = Posterior::new(cfg, &mut a1, 9).unwrap();
    let mut p2 = Posterior::new(cfg, &mut a2, 9).unwrap();
    let mut r = Rng::stream(10, StreamId(65));
    for i in 0..40 {
        let f: Vec<f32> = (0..2 * d).map(|_| r.uniform_in(-2.0, 2.0)).collect();
        let first = r.uniform() < 0.6;
        let order: &[usize] = match (first, i % 2) {
            (true, 0) => &[0],
            (true, _) => &[0, 1],
            (false, 0) => &[1],
            (false, _) => &[1, 0],
        };
        p1.update_choice(&f, order, None).unwrap();
        let psi: Vec<f32> = (0..d).map(|j| f[j] - f[d + j]).collect();
        p2.update(
            &psi,
            if first {
                Answer::PreferA
            } else {
                Answer::PreferB
            },
        )
        .unwrap();
    }
    assert!(
        p1.state().resamples() > 0,
        "the run resampled and rejuvenated"
    );
    assert_eq!(p1.state(), p2.state());
    assert!(a1.iter().zip(&a2).all(|(x, y)| x.to_bits() == y.to_bits()));
}

#[test]
fn greedy_k_tuple_against_brute_force() {
    let d = 3;
    let (s, wt) = cloud(150, d, 21);
    let set = SampleSet::new(&s, &wt, d, 1.0).unwrap();
    let mut r = Rng::stream(22, StreamId(66));
    let n = 9;
    let feats: Vec<f32> = (0..n * d).map(|_| r.normal()).collect();
    for (k, kind) in [
        (2, ChoiceKind::BestOf),
        (3, ChoiceKind::BestOf),
        (4, ChoiceKind::BestOf),
        (3, ChoiceKind::Ranking),
    ] {
        let mut chosen = vec![0usize; k];
        let v = query::greedy_choice(&set, &feats, kind, &mut chosen).unwrap();
        let tuple: Vec<f32> = chosen
            .iter()
            .flat_map(|&c| feats[c * d..(c + 1) * d].to_vec())
            .collect();
        assert_eq!(v, query::choice_information(&set, &tuple, kind).unwrap());
        // Brute force over every k-subset (the information does not depend on the order).
        let mut best = 0.0f64;
        for mask in 0u32..(1 << n) {
            if mask.count_ones() as usize == k {
                let f: Vec<f32> = (0..n)
                    .filter(|i| mask >> i & 1 == 1)
                    .flat_map(|c| feats[c * d..(c + 1) * d].to_vec())
                    .collect();
                best = best.max(info64(&s, &wt, d, &f, kind, 1.0));
            }
        }
        println!("K={k} {kind:?}: greedy {v:.4}, best {best:.4}");
        assert!(v as f64 <= best + 1e-4);
        assert!(
            v as f64 >= 0.9 * best,
            "greedy {v} far below the best {best}"
        );
        if k == 2 {
            let mut rng = Rng::stream(0, StreamId::QUERY);
            let p = query::best_pair(&set, &feats, query::Acquisition::InformationGain, &mut rng)
                .unwrap();
            assert_eq!((chosen[0], chosen[1]), (p.first, p.second));
        }
    }
    let mut nine = vec![0usize; 9];
    assert_eq!(
        query::greedy_choice(&set, &feats, ChoiceKind::BestOf, &mut nine),
        Err(Error::CapacityExceeded)
    );
    let mut one = vec![7usize; 1];
    assert_eq!(
        query::greedy_choice(&set, &feats, ChoiceKind::BestOf, &mut one),
        Err(Error::InvalidArgument)
    );
    assert_eq!(one, vec![7]);
}

#[test]
fn bad_k_way_answers_change_nothing() {
    let d = 2;
    let cfg = PosteriorConfig::particles(d, 64, 8);
    let mut arena = arena_for(&cfg);
    {
        let mut p = Posterior::new(cfg, &mut arena, 1).unwrap();
        let st = p.state().clone();
        let snap: Vec<u32> = p
            .samples()
            .iter()
            .chain(p.weights())
            .map(|v| v.to_bits())
            .collect();
        let f3 = [1.0f32, 0.0, 0.0, 1.0, -1.0, 0.5];
        let cases: Vec<(Vec<f32>, Vec<usize>, Error)> = vec![
            (vec![1.0; 18], vec![0], Error::CapacityExceeded), // K = 9
            (f3.to_vec(), vec![0, 0], Error::InvalidArgument), // repeated index
            (f3.to_vec(), vec![3], Error::InvalidArgument),    // index ≥ K
            (f3[..5].to_vec(), vec![0], Error::DimensionMismatch), // wrong length
            (vec![1.0, f32::NAN, 0.0, 1.0], vec![0], Error::NonFinite), // NaN
            (f3.to_vec(), vec![], Error::InvalidArgument),     // no answer
            (vec![1.0, 2.0, 1.0, 2.0], vec![0], Error::InvalidArgument), // equal options
            (
                (0..16).map(|i| (i * i) as f32 * 0.1).collect(),
                vec![0, 1, 2, 3, 4, 5, 6, 7],
                Error::CapacityExceeded,
            ), // 28 rows > 8
        ];
        for (f, o, e) in cases {
            assert_eq!(p.update_choice(&f, &o, None), Err(e), "{f:?} {o:?}");
        }
        assert_eq!(p.state(), &st);
        let now: Vec<u32> = p
            .samples()
            .iter()
            .chain(p.weights())
            .map(|v| v.to_bits())
            .collect();
        assert_eq!(now, snap);
    }
    // Demonstrations: wrong length, β_D out of range, NaN, too many alternatives.
    {
        let mut p = Posterior::new(cfg, &mut arena, 1).unwrap();
        let st = p.state().clone();
        let alts = [0.0f32, 1.0, -1.0, 0.5];
        assert_eq!(
            p.update_demonstration(&[1.0], &alts, 2.0, None),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            p.update_demonstration(&[1.0, 0.0], &alts[..3], 2.0, None),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            p.update_demonstration(&[1.0, 0.0], &[], 2.0, None),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            p.update_demonstration(&[1.0, 0.0], &alts, 0.0, None),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            p.update_demonstration(&[1.0, 0.0], &alts, f32::NAN, None),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            p.update_demonstration(&[1.0, f32::NAN], &alts, 2.0, None),
            Err(Error::NonFinite)
        );
        assert_eq!(
            p.update_demonstration(&[1.0, 0.0], &[0.5; 16], 2.0, None),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(
            p.update_demonstration(&[1.0, 0.0], &[1.0, 0.0], 2.0, None),
            Err(Error::InvalidArgument)
        );
        assert_eq!(p.state(), &st);
    }
    // The weak model takes K = 2 only.
    let mut weak = cfg;
    weak.delta = 1.0;
    let mut wa = arena_for(&weak);
    let mut p = Posterior::new(weak, &mut wa, 1).unwrap();
    assert_eq!(
        p.update_choice(&[1.0, 0.0, 0.0, 1.0, -1.0, 0.5], &[0], None),
        Err(Error::InvalidArgument)
    );
    assert!(p.update_choice(&[1.0, 0.0, 0.0, 1.0], &[1], None).is_ok());
}

/// The best-of-K information's gradient with respect to the options' features (the objective
/// gradient a K-trajectory synthesis needs) against central finite differences of the f64
/// brute-force information, K = 2..8, and for K = 2 against ±∂I/∂ψ of the pairwise gain.
#[test]
fn best_of_k_gradient_matches_finite_differences() {
    for d in [2usize, 3, 5] {
        let (s, wt) = cloud(150, d, 10 + d as u64);
        let mut r = Rng::stream(9, StreamId(63));
        for beta in [0.5f32, 2.0] {
            let set = SampleSet::new(&s, &wt, d, beta).unwrap();
            for k in 2..=8usize {
                let feats: Vec<f32> = (0..k * d).map(|_| 1.5 * r.normal()).collect();
                let mut g = vec![0.0f32; k * d];
                let v = query::choice_information_gradient(&set, &feats, &mut g).unwrap();
                let want = info64(&s, &wt, d, &feats, ChoiceKind::BestOf, beta as f64);
                assert!((v as f64 - want).abs() < 1e-4, "value {v} vs {want}");
                let h = 5e-3f32;
                for i in 0..k * d {
                    let (mut fp, mut fm) = (feats.clone(), feats.clone());
                    fp[i] += h;
                    fm[i] -= h;
                    let fd = (info64(&s, &wt, d, &fp, ChoiceKind::BestOf, beta as f64)
                        - info64(&s, &wt, d, &fm, ChoiceKind::BestOf, beta as f64))
                        / (fp[i] as f64 - fm[i] as f64);
                    assert!(
                        (g[i] as f64 - fd).abs() < 1e-3 + 1e-2 * fd.abs(),
                        "d {d} β {beta} K {k} entry {i}: {} vs finite difference {fd}",
                        g[i]
                    );
                }
                if k == 2 {
                    let psi: Vec<f32> = (0..d).map(|j| feats[j] - feats[d + j]).collect();
                    let mut gp = vec![0.0f32; d];
                    query::information_gain_gradient(&set, &psi, &mut gp).unwrap();
                    for j in 0..d {
                        assert!((g[j] - gp[j]).abs() < 1e-4 && (g[d + j] + gp[j]).abs() < 1e-4);
                    }
                }
            }
        }
    }
    // Bad input: nothing written.
    let (s, wt) = cloud(10, 2, 1);
    let set = SampleSet::new(&s, &wt, 2, 1.0).unwrap();
    let mut g = vec![7.0f32; 6];
    assert_eq!(
        query::choice_information_gradient(&set, &[1.0, 0.0, f32::NAN, 1.0, 0.0, 0.0], &mut g),
        Err(Error::NonFinite)
    );
    assert_eq!(
        query::choice_information_gradient(&set, &[1.0, 0.0, 0.0, 1.0], &mut g),
        Err(Error::DimensionMismatch)
    );
    assert!(g.iter().all(|&x| x == 7.0));
}

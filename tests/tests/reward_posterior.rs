//! Posterior properties: prior moments, simulation-based calibration, invariances,
//! determinism, K-answer updates, and bad input leaving the posterior bit-identical.

#![allow(clippy::needless_range_loop)]

mod reward_common;
use consim_core::reward::{Answer, Posterior, PosteriorConfig, PosteriorState, Sampler};
use consim_core::Error;
use reward_common::*;

fn bits(p: &Posterior<'_>) -> (Vec<u32>, Vec<u32>, PosteriorState) {
    (
        p.samples().iter().map(|x| x.to_bits()).collect(),
        p.weights().iter().map(|x| x.to_bits()).collect(),
        p.state().clone(),
    )
}

#[test]
fn prior_radius_law_and_second_moment() {
    // Posterior before any answer = the prior: P(|w| ≤ r) = r^d, E[w wᵀ] = I/(d+2).
    let d = 3;
    let m = 20_000;
    let cfg = PosteriorConfig::particles(d, m, 4);
    let mut arena = arena_for(&cfg);
    let post = Posterior::new(cfg, &mut arena, 5).unwrap();
    let s = post.samples();
    // Kolmogorov–Smirnov distance of the radius against r^d.
    let mut r: Vec<f64> = s
        .chunks(d)
        .map(|w| w.iter().map(|&x| (x as f64).powi(2)).sum::<f64>().sqrt())
        .collect();
    r.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let ks = r
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = x.powi(d as i32);
            (f - i as f64 / m as f64)
                .abs()
                .max((f - (i + 1) as f64 / m as f64).abs())
        })
        .fold(0.0, f64::max);
    // 1.63/sqrt(n) is the 1 % critical value.
    assert!(ks < 1.63 / (m as f64).sqrt(), "KS {ks}");
    assert!(r.last().unwrap() <= &1.0);
    let mut cov = vec![0.0f32; d * d];
    post.covariance(&mut cov).unwrap();
    let mut mean = vec![0.0f32; d];
    post.mean(&mut mean).unwrap();
    for i in 0..d {
        assert!(mean[i].abs() < 4.0 * (0.2f32 / m as f32).sqrt());
        for j in 0..d {
            let want = if i == j { 1.0 / (d as f32 + 2.0) } else { 0.0 };
            assert!(
                (cov[i * d + j] - want).abs() < 0.006,
                "({i},{j}) {}",
                cov[i * d + j]
            );
        }
    }
    assert!((post.ess() - m as f32).abs() < 1e-3 * m as f32);
    // Goodness under the symmetric prior is about 0.
    assert!(post.goodness(&[1.0, 0.0, 0.0]).unwrap().abs() < 0.02);
}

/// Simulation-based calibration (Talts et al. 2018), small: w̃ ~ prior, answers ~ the model
/// given w̃, posterior; the posterior CDF at w̃ (per coordinate and along a test direction)
/// must be uniform (χ² over 10 bins).
fn sbc(sampler: Sampler) {
    let d = 2;
    let reps = 300;
    let bins = 10;
    let mut hist = vec![vec![0usize; bins]; 3];
    let mut r = consim_core::rng::Rng::stream(99, consim_core::rng::StreamId(43));
    for rep in 0..reps {
        let mut wt = [0.0f32; 2];
        r.unit_ball(&mut wt).unwrap();
        let cfg = match sampler {
            Sampler::Particles => PosteriorConfig::particles(d, 400, 8),
            Sampler::Metropolis => PosteriorConfig {
                burn_in: 200,
                thinning: 10,
                ..PosteriorConfig::metropolis(d, 200, 8)
            },
        };
        let mut arena = arena_for(&cfg);
        let mut post = Posterior::new(cfg, &mut arena, rep as u64).unwrap();
        for _ in 0..5 {
            let psi = [r.uniform_in(-4.0, 4.0), r.uniform_in(-4.0, 4.0)];
            let z = wt[0] * psi[0] + wt[1] * psi[1];
            let a = if r.uniform() < consim_core::math::special::sigmoid(z) {
                Answer::PreferA
            } else {
                Answer::PreferB
            };
            post.update(&psi, a).unwrap();
        }
        let dir = [0.8f32, 0.6];
        let stat = |w: &[f32], k: usize| {
            if k < 2 {
                w[k]
            } else {
                w[0] * dir[0] + w[1] * dir[1]
            }
        };
        for k in 0..3 {
            let t = stat(&wt, k);
            let mut f = 0.0f64;
            for (w, &p) in post.samples().chunks(d).zip(post.weights()) {
                if stat(w, k) < t {
                    f += p as f64;
                }
            }
            hist[k][((f * bins as f64) as usize).min(bins - 1)] += 1;
        }
    }
    for h in &hist {
        let e = reps as f64 / bins as f64;
        let chi2: f64 = h.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
        // χ²(9) 0.999 quantile = 27.9.
        assert!(chi2 < 27.9, "{sampler:?}: χ² = {chi2}, histogram {h:?}");
    }
}

#[test]
fn sbc_particles() {
    sbc(Sampler::Particles);
}

#[test]
fn sbc_metropolis() {
    sbc(Sampler::Metropolis);
}

#[test]
fn same_seed_same_bits_and_flip_invariance() {
    let ev = make_evidence(&[0.2, 0.9, -0.4], 10, 2.0, 3);
    for cfg in [
        PosteriorConfig::particles(3, 300, 16),
        PosteriorConfig::metropolis(3, 100, 16),
    ] {
        let run = |flip: bool, seed: u64| {
            let mut arena = arena_for(&cfg);
            let mut p = Posterior::new(cfg, &mut arena, seed).unwrap();
            for (psi, a) in &ev {
                if flip {
                    let neg: Vec<f32> = psi.iter().map(|x| -x).collect();
                    p.update(&neg, a.flipped()).unwrap();
                } else {
                    p.update(psi, *a).unwrap();
                }
            }
            let (s, w, st) = bits(&p);
            (s, w, st.resamples(), st.acceptance().to_bits())
        };
        let a = run(false, 8);
        assert_eq!(a, run(false, 8), "same seed, same bits");
        // Swapping τ_A and τ_B in every query and flipping every answer is the same evidence:
        // bit-identical posterior.
        assert_eq!(a, run(true, 8));
        assert_ne!(a.0, run(false, 9).0, "another seed gives other samples");
    }
}

#[test]
fn k_answer_update_equals_k_single_reweights() {
    // Before resampling triggers, the log-likelihood bookkeeping of one K-answer update must
    // equal K single updates (eq. 5.12), and the weights must agree.
    let ev = make_evidence(&[0.5, 0.5], 3, 0.3, 4); // weak evidence: ESS stays above M/2
    let cfg = PosteriorConfig::particles(2, 500, 8);
    let psis: Vec<f32> = ev.iter().flat_map(|(p, _)| p.clone()).collect();
    let answers: Vec<Answer> = ev.iter().map(|(_, a)| *a).collect();
    let mut a1 = arena_for(&cfg);
    let mut many = Posterior::new(cfg, &mut a1, 1).unwrap();
    many.update_many(&psis, &answers).unwrap();
    let mut a2 = arena_for(&cfg);
    let mut single = Posterior::new(cfg, &mut a2, 1).unwrap();
    for (p, a) in &ev {
        single.update(p, *a).unwrap();
    }
    assert_eq!(many.state().resamples(), 0);
    assert_eq!(single.state().resamples(), 0);
    assert_eq!(many.samples(), single.samples());
    for (x, y) in many.log_likelihoods().iter().zip(single.log_likelihoods()) {
        assert!((x - y).abs() < 1e-5);
    }
    for (x, y) in many.weights().iter().zip(single.weights()) {
        assert!((x - y).abs() < 1e-6);
    }
    // And against the direct f64 likelihood of each sample.
    for (w, l) in many.samples().chunks(2).zip(many.log_likelihoods()) {
        let want: f64 = ev
            .iter()
            .map(|(p, a)| {
                ll64(
                    *a,
                    w[0] as f64 * p[0] as f64 + w[1] as f64 * p[1] as f64,
                    1.0,
                )
            })
            .sum();
        assert!((*l as f64 - want).abs() < 1e-5);
    }
    assert_eq!(many.evidence().len(), 3);
    assert_eq!(many.state().updates(), 1);
    assert_eq!(single.state().updates(), 3);
}

#[test]
fn bad_input_leaves_posterior_bit_identical() {
    for cfg in [
        PosteriorConfig::particles(3, 64, 4),
        PosteriorConfig::metropolis(3, 16, 4),
    ] {
        let mut arena = arena_for(&cfg);
        let mut p = Posterior::new(cfg, &mut arena, 2).unwrap();
        p.update(&[1.0, 0.0, 0.0], Answer::PreferA).unwrap();
        let st = p.into_state();
        let arena_bits = |a: &[f32]| a.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
        let before = arena_bits(&arena);
        let cases: Vec<(Vec<f32>, Vec<Answer>, Error)> = vec![
            (
                vec![f32::NAN, 0.0, 1.0],
                vec![Answer::PreferA],
                Error::NonFinite,
            ),
            (
                vec![f32::INFINITY, 0.0, 1.0],
                vec![Answer::PreferA],
                Error::NonFinite,
            ),
            (
                vec![0.0, 0.0, 0.0],
                vec![Answer::PreferA],
                Error::InvalidArgument,
            ),
            (
                vec![1.0, 0.0],
                vec![Answer::PreferA],
                Error::DimensionMismatch,
            ),
            (
                vec![1.0, 0.0, 0.0],
                vec![Answer::AboutEqual],
                Error::InvalidArgument,
            ),
            (vec![], vec![], Error::InvalidArgument),
            (
                vec![2.0e6, 0.0, 0.0],
                vec![Answer::PreferB],
                Error::InvalidArgument,
            ),
            // One bad segment spoils the whole K-answer update.
            (
                vec![1.0, 0.0, 0.0, 0.0, f32::NAN, 0.0],
                vec![Answer::PreferA, Answer::PreferB],
                Error::NonFinite,
            ),
            // 1 stored + 4 > capacity 4.
            (
                [1.0f32, 2.0, 3.0].repeat(4),
                vec![Answer::PreferA; 4],
                Error::CapacityExceeded,
            ),
        ];
        for (psis, answers, err) in cases {
            let mut p = Posterior::attach(st.clone(), &mut arena).unwrap();
            assert_eq!(p.update_many(&psis, &answers), Err(err), "{psis:?}");
            assert_eq!(p.into_state(), st, "state unchanged");
            assert_eq!(arena_bits(&arena), before, "arena bit-identical");
        }
        assert_eq!(Answer::from_code(2), Err(Error::InvalidArgument));
        // Fill the store, then the next answer is refused and nothing changes.
        let mut p = Posterior::attach(st, &mut arena).unwrap();
        for _ in 0..3 {
            p.update(&[0.0, 1.0, 0.0], Answer::PreferB).unwrap();
        }
        let full_state = p.into_state();
        let full = arena_bits(&arena);
        let mut p = Posterior::attach(full_state.clone(), &mut arena).unwrap();
        assert_eq!(
            p.update(&[0.0, 0.0, 1.0], Answer::PreferA),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(p.into_state(), full_state);
        assert_eq!(arena_bits(&arena), full);
    }
    // Bad configurations.
    let good = PosteriorConfig::particles(3, 64, 4);
    let mut arena = vec![0.0f32; good.floats_needed()];
    for bad in [
        PosteriorConfig { dim: 0, ..good },
        PosteriorConfig { dim: 17, ..good },
        PosteriorConfig { samples: 1, ..good },
        PosteriorConfig {
            samples: 70_000,
            ..good
        },
        PosteriorConfig {
            evidence_capacity: 0,
            ..good
        },
        PosteriorConfig { beta: 0.0, ..good },
        PosteriorConfig {
            beta: f32::NAN,
            ..good
        },
        PosteriorConfig {
            delta: -1.0,
            ..good
        },
        PosteriorConfig { step: 0.0, ..good },
        PosteriorConfig {
            thinning: 0,
            ..good
        },
    ] {
        assert_eq!(
            Posterior::new(bad, &mut arena, 0).map(|_| ()),
            Err(Error::InvalidArgument),
            "{bad:?}"
        );
    }
    assert!(
        arena.iter().all(|&x| x == 0.0),
        "rejected configs do not touch the arena"
    );
    let mut short = vec![0.0f32; good.floats_needed() - 1];
    assert_eq!(
        Posterior::new(good, &mut short, 0).map(|_| ()),
        Err(Error::BufferTooSmall)
    );
}

#[test]
fn attach_resumes_exactly() {
    // Detaching and re-attaching (what the C layer does on every call) changes nothing.
    let ev = make_evidence(&[0.1, -0.7, 0.7], 8, 2.0, 6);
    let cfg = PosteriorConfig::particles(3, 200, 16);
    let mut a1 = arena_for(&cfg);
    let mut p = Posterior::new(cfg, &mut a1, 3).unwrap();
    for (psi, a) in &ev {
        p.update(psi, *a).unwrap();
    }
    let want = bits(&p);
    let mut a2 = arena_for(&cfg);
    let mut st = Posterior::new(cfg, &mut a2, 3).unwrap().into_state();
    for (psi, a) in &ev {
        let mut q = Posterior::attach(st, &mut a2).unwrap();
        q.update(psi, *a).unwrap();
        st = q.into_state();
    }
    let q = Posterior::attach(st, &mut a2).unwrap();
    assert_eq!(bits(&q), want);
}

#[test]
fn weak_preference_posterior_matches_grid() {
    // δ > 0: "about equal" answers pull w towards w·ψ ≈ 0. Compare the particle posterior with
    // a grid using the weak likelihood written out in f64.
    let delta = 1.0f64;
    let ev: Vec<(Vec<f32>, Answer)> = vec![
        (vec![2.0, 0.0], Answer::AboutEqual),
        (vec![0.0, 2.0], Answer::PreferA),
        (vec![1.5, 1.5], Answer::AboutEqual),
        (vec![-1.0, 2.0], Answer::PreferA),
    ];
    let lw = |w: &[f64]| -> f64 {
        ev.iter()
            .map(|(p, a)| {
                let z = w[0] * p[0] as f64 + w[1] * p[1] as f64;
                let pa = 1.0 / (1.0 + (delta - z).exp());
                let pb = 1.0 / (1.0 + (delta + z).exp());
                match a {
                    Answer::PreferA => pa.ln(),
                    Answer::PreferB => pb.ln(),
                    Answer::AboutEqual => (1.0 - pa - pb).ln(),
                }
            })
            .sum()
    };
    let n = 300;
    let (mut mean, mut tot) = ([0.0f64; 2], 0.0);
    for i in 0..n {
        for j in 0..n {
            let w = [
                -1.0 + (i as f64 + 0.5) * 2.0 / n as f64,
                -1.0 + (j as f64 + 0.5) * 2.0 / n as f64,
            ];
            if w[0] * w[0] + w[1] * w[1] <= 1.0 {
                let p = lw(&w).exp();
                mean[0] += p * w[0];
                mean[1] += p * w[1];
                tot += p;
            }
        }
    }
    let cfg = PosteriorConfig {
        delta: delta as f32,
        ..PosteriorConfig::particles(2, 3000, 8)
    };
    let mut arena = arena_for(&cfg);
    let mut post = Posterior::new(cfg, &mut arena, 4).unwrap();
    for (p, a) in &ev {
        post.update(p, *a).unwrap();
    }
    let mut m = [0.0f32; 2];
    post.mean(&mut m).unwrap();
    for k in 0..2 {
        assert!(
            (m[k] as f64 - mean[k] / tot).abs() < 0.03,
            "{k}: {} vs {}",
            m[k],
            mean[k] / tot
        );
    }
    // Predictive of "about equal" for a new query, against the grid.
    let psi = [1.0f32, -1.0];
    let mut pe = 0.0;
    for i in 0..n {
        for j in 0..n {
            let w = [
                -1.0 + (i as f64 + 0.5) * 2.0 / n as f64,
                -1.0 + (j as f64 + 0.5) * 2.0 / n as f64,
            ];
            if w[0] * w[0] + w[1] * w[1] <= 1.0 {
                let z = w[0] - w[1];
                let pa = 1.0 / (1.0 + (delta - z).exp());
                let pb = 1.0 / (1.0 + (delta + z).exp());
                pe += lw(&w).exp() * (1.0 - pa - pb);
            }
        }
    }
    let got = post.predictive(&psi, Answer::AboutEqual).unwrap() as f64;
    assert!((got - pe / tot).abs() < 0.02, "{got} vs {}", pe / tot);
}

#[test]
fn goodness_rises_with_answers() {
    // Eq. 6.1 on a simulated user: m starts near 0 and ends high.
    let wt = [0.3f32, -0.5, 0.8, 0.1, -0.2];
    let ev = make_evidence(&wt, 40, 3.0, 21);
    let cfg = PosteriorConfig::particles(5, 512, 64);
    let mut arena = arena_for(&cfg);
    let mut post = Posterior::new(cfg, &mut arena, 1).unwrap();
    let m0 = post.goodness(&wt).unwrap();
    for (p, a) in &ev {
        post.update(p, *a).unwrap();
    }
    let m1 = post.goodness(&wt).unwrap();
    let al = post.alignment(&wt).unwrap();
    // Independent reference: m of the exact posterior by self-normalised importance sampling
    // from the prior (200 000 unit-ball draws, likelihood σ(I β w·ψ) in f64).
    let mut r = consim_core::rng::Rng::from_seed(77);
    let norm_t = wt.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>().sqrt();
    let (mut num, mut den) = (0.0f64, 0.0f64);
    let mut w = [0.0f32; 5];
    for _ in 0..200_000 {
        r.unit_ball(&mut w).unwrap();
        let ll: f64 = ev
            .iter()
            .map(|(psi, a)| {
                let z: f64 = w
                    .iter()
                    .zip(psi)
                    .map(|(x, y)| f64::from(*x) * f64::from(*y))
                    .sum();
                -(1.0 + (-f64::from(a.sign()) * f64::from(cfg.beta) * z).exp()).ln()
            })
            .sum();
        let lw = ll.exp();
        let nw = w.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>().sqrt();
        let cos = w
            .iter()
            .zip(&wt)
            .map(|(x, y)| f64::from(*x) * f64::from(*y))
            .sum::<f64>()
            / (nw * norm_t);
        num += lw * cos;
        den += lw;
    }
    let m_exact = num / den;
    assert!(m0.abs() < 0.1, "{m0}");
    assert!(m1 > 0.6, "{m1}");
    assert!(
        (f64::from(m1) - m_exact).abs() < 0.05,
        "m {m1} vs exact {m_exact}"
    );
    assert!(
        al >= m1 - 1e-4,
        "alignment of the mean ≥ mean of cosines: {al} {m1}"
    );
}

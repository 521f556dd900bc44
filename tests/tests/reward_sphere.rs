//! The unit-sphere prior (APReL's) against an exact posterior on the circle (2-D, a fine grid
//! of angles) and on the sphere (3-D, a grid of polar angles weighted by the surface element
//! sin θ), for both samplers: every sample on the sphere, mean and goodness m within Monte
//! Carlo error of the exact values, the identity m = ‖E[w]‖·alignment, and the sphere's
//! exact posterior mean clearly different from the ball's (so the check can tell the priors
//! apart).

#![allow(clippy::needless_range_loop)]

mod reward_common;
use consim_core::reward::{Answer, Posterior, PosteriorConfig, Prior};
use reward_common::*;

/// An exact posterior on the unit sphere of dimension 2 or 3: points and probabilities.
struct SphereGrid {
    dim: usize,
    points: Vec<f64>,
    probs: Vec<f64>,
}

impl SphereGrid {
    fn new(dim: usize, evidence: &[(Vec<f32>, Answer)], beta: f64) -> SphereGrid {
        let mut points = Vec::new();
        let mut logp = Vec::new();
        let mut push = |w: Vec<f64>, area: f64| {
            let mut l = area.ln();
            for (psi, a) in evidence {
                let z: f64 = w.iter().zip(psi).map(|(x, &p)| x * p as f64).sum();
                l += ll64(*a, z, beta);
            }
            points.extend_from_slice(&w);
            logp.push(l);
        };
        let pi = std::f64::consts::PI;
        if dim == 2 {
            let n = 20_000;
            for i in 0..n {
                let t = 2.0 * pi * (i as f64 + 0.5) / n as f64;
                push(vec![t.cos(), t.sin()], 1.0);
            }
        } else {
            let (nt, np) = (600, 1200);
            for i in 0..nt {
                let th = pi * (i as f64 + 0.5) / nt as f64;
                for j in 0..np {
                    let ph = 2.0 * pi * (j as f64 + 0.5) / np as f64;
                    push(
                        vec![th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()],
                        th.sin(),
                    );
                }
            }
        }
        let mx = logp.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mut probs: Vec<f64> = logp.iter().map(|l| (l - mx).exp()).collect();
        let s: f64 = probs.iter().sum();
        probs.iter_mut().for_each(|p| *p /= s);
        SphereGrid { dim, points, probs }
    }

    fn mean(&self) -> Vec<f64> {
        let mut m = vec![0.0; self.dim];
        for (w, p) in self.points.chunks(self.dim).zip(&self.probs) {
            for j in 0..self.dim {
                m[j] += p * w[j];
            }
        }
        m
    }

    fn sd(&self) -> Vec<f64> {
        let m = self.mean();
        let mut v = vec![0.0; self.dim];
        for (w, p) in self.points.chunks(self.dim).zip(&self.probs) {
            for j in 0..self.dim {
                v[j] += p * (w[j] - m[j]).powi(2);
            }
        }
        v.iter().map(|x| x.sqrt()).collect()
    }

    /// Exact goodness E[cos(w, w_true)] (= E[w]·ŵ_true on the sphere).
    fn goodness(&self, w_true: &[f32]) -> f64 {
        let n: f64 = w_true
            .iter()
            .map(|&x| (x as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        self.mean()
            .iter()
            .zip(w_true)
            .map(|(m, &t)| m * t as f64 / n)
            .sum()
    }
}

fn run(cfg: PosteriorConfig, evidence: &[(Vec<f32>, Answer)], seed: u64) -> (Vec<f32>, f32, f32) {
    let mut arena = arena_for(&cfg);
    let mut post = Posterior::new(cfg, &mut arena, seed).unwrap();
    for (psi, a) in evidence {
        post.update(psi, *a).unwrap();
    }
    for w in post.samples().chunks(cfg.dim) {
        let n2: f32 = w.iter().map(|x| x * x).sum();
        assert!(
            (n2 - 1.0).abs() < 1e-5,
            "a sample off the sphere: ‖w‖² = {n2}"
        );
    }
    let mut mean = vec![0.0f32; cfg.dim];
    post.mean(&mut mean).unwrap();
    let w_true = &evidence_truth(cfg.dim);
    let m = post.goodness(w_true).unwrap();
    let a = post.alignment(w_true).unwrap();
    let norm = mean.iter().map(|x| x * x).sum::<f32>().sqrt();
    assert!(
        (m - norm * a).abs() < 1e-4,
        "on the sphere m = ‖E[w]‖·alignment: {m} vs {}",
        norm * a
    );
    (mean, m, post.state().acceptance())
}

fn evidence_truth(dim: usize) -> Vec<f32> {
    if dim == 2 {
        vec![0.6, -0.8]
    } else {
        vec![0.48, -0.64, 0.6]
    }
}

fn compare(dim: usize, sampler_cfg: PosteriorConfig, answers: usize, seed: u64) {
    let w_true = evidence_truth(dim);
    let evidence = make_evidence(&w_true, answers, 5.0, seed);
    let cfg = PosteriorConfig {
        prior: Prior::UnitSphere,
        ..sampler_cfg
    };
    let grid = SphereGrid::new(dim, &evidence, cfg.beta as f64);
    let gm = grid.mean();
    let sd = grid.sd();
    let (mean, m, acc) = run(cfg, &evidence, seed);
    let z = (0..dim)
        .map(|j| (mean[j] as f64 - gm[j]).abs() / sd[j])
        .fold(0.0, f64::max);
    let gm_exact = grid.goodness(&w_true);
    // The ball's exact posterior mean from the shared ball grid: the priors must differ.
    let ball = Grid::new(
        dim,
        if dim == 2 { 400 } else { 60 },
        &evidence,
        cfg.beta as f64,
    );
    let bm = ball.mean();
    let apart = (0..dim)
        .map(|j| (bm[j] - gm[j]).abs() / sd[j])
        .fold(0.0, f64::max);
    println!(
        "{dim}-D {:?}: mean |err|/sd {z:.3}, m {m:.4} vs exact {gm_exact:.4}, ball mean {apart:.2} sd away, acceptance {acc:.2}",
        cfg.sampler
    );
    let tol = 4.0 / ((cfg.samples as f64) / 4.0).sqrt();
    assert!(z < tol, "mean error {z} sd ≥ {tol}");
    assert!((m as f64 - gm_exact).abs() < 0.03, "m {m} vs {gm_exact}");
    assert!(
        apart > 3.0 * tol,
        "ball and sphere posteriors too close ({apart} sd)"
    );
}

#[test]
fn particles_on_circle_and_sphere_match_the_exact_posterior() {
    compare(2, PosteriorConfig::particles(2, 2000, 16), 8, 3);
    compare(3, PosteriorConfig::particles(3, 2000, 16), 10, 5);
}

#[test]
fn metropolis_on_circle_and_sphere_match_the_exact_posterior() {
    let c = |d| PosteriorConfig {
        burn_in: 300,
        thinning: 20,
        step: 0.3,
        ..PosteriorConfig::metropolis(d, 1000, 16)
    };
    compare(2, c(2), 8, 4);
    compare(3, c(3), 10, 6);
}

#[test]
fn ball_prior_is_unchanged_and_unknown_prior_codes_are_refused() {
    // Default is the ball: samples inside, not all on the sphere.
    let cfg = PosteriorConfig::particles(3, 200, 4);
    assert_eq!(cfg.prior, Prior::UnitBall);
    let mut arena = arena_for(&cfg);
    let post = Posterior::new(cfg, &mut arena, 1).unwrap();
    let inside = post
        .samples()
        .chunks(3)
        .filter(|w| w.iter().map(|x| x * x).sum::<f32>() < 0.99)
        .count();
    assert!(
        inside > 150,
        "{inside} of 200 ball samples inside radius 0.995"
    );
    assert_eq!(Prior::from_code(2), None);
}

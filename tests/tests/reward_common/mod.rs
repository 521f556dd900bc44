//! Shared helpers of the reward tests: an exact grid posterior (f64) as the independent oracle.
#![allow(dead_code, clippy::needless_range_loop)]

use consim_core::query::ChoiceKind;
use consim_core::reward::{Answer, Posterior, PosteriorConfig, SimulatedUser, UserConfig};
use consim_core::rng::{Rng, StreamId};

/// Log-likelihood of one answer in f64 (strict model, eq. 5.7).
pub fn ll64(a: Answer, z: f64, beta: f64) -> f64 {
    let x = a.sign() as f64 * beta * z;
    // log σ(x) = −softplus(−x)
    -((-x).max(0.0) + (-(x.abs())).exp().ln_1p())
}

/// An exact posterior on a regular grid of cell centres over [−1, 1]^d restricted to the
/// unit ball: points (row-major, d per point) and normalised probabilities.
pub struct Grid {
    pub dim: usize,
    pub points: Vec<f64>,
    pub probs: Vec<f64>,
}

impl Grid {
    pub fn new(dim: usize, n: usize, evidence: &[(Vec<f32>, Answer)], beta: f64) -> Grid {
        Grid::with_log_likelihood(dim, n, |w| {
            evidence
                .iter()
                .map(|(psi, a)| {
                    let z: f64 = w.iter().zip(psi).map(|(x, &p)| x * p as f64).sum();
                    ll64(*a, z, beta)
                })
                .sum()
        })
    }

    /// The exact posterior of any likelihood: `log_lik(w)` at every cell centre inside the
    /// unit ball, `n` cells per axis, normalised (uniform prior).
    pub fn with_log_likelihood(dim: usize, n: usize, log_lik: impl Fn(&[f64]) -> f64) -> Grid {
        let h = 2.0 / n as f64;
        let total = n.pow(dim as u32);
        let mut points = Vec::new();
        let mut logp = Vec::new();
        let mut idx = vec![0usize; dim];
        for _ in 0..total {
            let w: Vec<f64> = idx.iter().map(|&i| -1.0 + h * (i as f64 + 0.5)).collect();
            if w.iter().map(|x| x * x).sum::<f64>() <= 1.0 {
                logp.push(log_lik(&w));
                points.extend_from_slice(&w);
            }
            for k in 0..dim {
                idx[k] += 1;
                if idx[k] < n {
                    break;
                }
                idx[k] = 0;
            }
        }
        let mx = logp.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mut probs: Vec<f64> = logp.iter().map(|l| (l - mx).exp()).collect();
        let s: f64 = probs.iter().sum();
        probs.iter_mut().for_each(|p| *p /= s);
        Grid { dim, points, probs }
    }

    pub fn mean(&self) -> Vec<f64> {
        let mut m = vec![0.0; self.dim];
        for (w, p) in self.points.chunks(self.dim).zip(&self.probs) {
            for j in 0..self.dim {
                m[j] += p * w[j];
            }
        }
        m
    }

    pub fn sd(&self) -> Vec<f64> {
        let m = self.mean();
        let mut v = vec![0.0; self.dim];
        for (w, p) in self.points.chunks(self.dim).zip(&self.probs) {
            for j in 0..self.dim {
                v[j] += p * (w[j] - m[j]).powi(2);
            }
        }
        v.iter().map(|x| x.sqrt()).collect()
    }

    /// P(PreferA | ψ, D).
    pub fn predictive(&self, psi: &[f32], beta: f64) -> f64 {
        let mut s = 0.0;
        for (w, p) in self.points.chunks(self.dim).zip(&self.probs) {
            let z: f64 = w.iter().zip(psi).map(|(x, &q)| x * q as f64).sum();
            s += p * (ll64(Answer::PreferA, z, beta)).exp();
        }
        s
    }

    /// Mutual information between w and the answer to ψ (exact on the grid).
    pub fn information(&self, psi: &[f32], beta: f64) -> f64 {
        let h = |p: f64| {
            if p <= 0.0 || p >= 1.0 {
                0.0
            } else {
                -p * p.ln() - (1.0 - p) * (1.0 - p).ln()
            }
        };
        let mut pbar = 0.0;
        let mut cond = 0.0;
        for (w, p) in self.points.chunks(self.dim).zip(&self.probs) {
            let z: f64 = w.iter().zip(psi).map(|(x, &q)| x * q as f64).sum();
            let pm = 1.0 / (1.0 + (-beta * z).exp());
            pbar += p * pm;
            cond += p * h(pm);
        }
        h(pbar) - cond
    }

    /// Histogram over `bins^d` cells of [−1,1]^d.
    pub fn histogram(&self, bins: usize) -> Vec<f64> {
        histogram(&self.points, &self.probs, self.dim, bins)
    }
}

pub fn bin_of(w: &[f64], bins: usize) -> usize {
    let mut b = 0;
    for &x in w.iter().rev() {
        let i = (((x + 1.0) / 2.0 * bins as f64).floor() as isize).clamp(0, bins as isize - 1);
        b = b * bins + i as usize;
    }
    b
}

pub fn histogram(points: &[f64], probs: &[f64], dim: usize, bins: usize) -> Vec<f64> {
    let mut h = vec![0.0; bins.pow(dim as u32)];
    for (w, p) in points.chunks(dim).zip(probs) {
        h[bin_of(w, bins)] += p;
    }
    h
}

pub fn tv(a: &[f64], b: &[f64]) -> f64 {
    0.5 * a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f64>()
}

/// Posterior samples and weights as f64 (weights normalised).
pub fn sample_set(p: &Posterior<'_>) -> (Vec<f64>, Vec<f64>) {
    let s = p.samples().iter().map(|&x| x as f64).collect();
    let w: Vec<f64> = p.weights().iter().map(|&x| x as f64).collect();
    let t: f64 = w.iter().sum();
    (s, w.iter().map(|x| x / t).collect())
}

/// Reproducible evidence: `n` random ψ (entries uniform in [−s, s]) answered by a noisy
/// user with hidden `w_true`.
pub fn make_evidence(w_true: &[f32], n: usize, scale: f32, seed: u64) -> Vec<(Vec<f32>, Answer)> {
    let d = w_true.len();
    let mut user = SimulatedUser::new(w_true, UserConfig::noisy(1.0), seed).unwrap();
    let mut r = consim_core::rng::Rng::stream(seed, consim_core::rng::StreamId(40));
    (0..n)
        .map(|_| {
            let psi: Vec<f32> = (0..d).map(|_| r.uniform_in(-scale, scale)).collect();
            let a = user.answer(&psi).unwrap();
            (psi, a)
        })
        .collect()
}

pub fn arena_for(cfg: &PosteriorConfig) -> Vec<f32> {
    vec![0.0f32; cfg.floats_needed()]
}

/// Plackett–Luce log-probability of the ranked prefix `order` of options with scores `s`.
pub fn pl64(s: &[f64], order: &[usize]) -> f64 {
    let mut left: Vec<usize> = (0..s.len()).collect();
    let mut lp = 0.0;
    for &c in order.iter().take(s.len() - 1) {
        let z: f64 = left.iter().map(|&j| s[j].exp()).sum();
        lp += s[c] - z.ln();
        left.retain(|&j| j != c);
    }
    lp
}

pub fn scores(w: &[f64], feats: &[f32], d: usize, beta: f64) -> Vec<f64> {
    feats
        .chunks(d)
        .map(|f| beta * w.iter().zip(f).map(|(a, &b)| a * b as f64).sum::<f64>())
        .collect()
}

/// Exact grid posterior of K-way evidence (strict PL likelihood), `n` cells per axis.
pub fn grid(d: usize, n: usize, ev: &[(Vec<f32>, Vec<usize>, f64)]) -> (Vec<f64>, Vec<f64>) {
    let h = 2.0 / n as f64;
    let mut pts = Vec::new();
    let mut logp = Vec::new();
    let mut idx = vec![0usize; d];
    for _ in 0..n.pow(d as u32) {
        let w: Vec<f64> = idx.iter().map(|&i| -1.0 + h * (i as f64 + 0.5)).collect();
        if w.iter().map(|x| x * x).sum::<f64>() <= 1.0 {
            logp.push(
                ev.iter()
                    .map(|(f, o, beta)| pl64(&scores(&w, f, d, *beta), o))
                    .sum::<f64>(),
            );
            pts.extend(w);
        }
        for k in 0..d {
            idx[k] += 1;
            if idx[k] < n {
                break;
            }
            idx[k] = 0;
        }
    }
    let mx = logp.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let mut p: Vec<f64> = logp.iter().map(|l| (l - mx).exp()).collect();
    let t: f64 = p.iter().sum();
    p.iter_mut().for_each(|v| *v /= t);
    (pts, p)
}

/// K-way evidence answered by a Plackett–Luce user with hidden `w_true` (β = 1).
pub fn k_way_evidence(
    w_true: &[f32],
    k: usize,
    n: usize,
    ranked: bool,
    beta: f64,
    seed: u64,
) -> Vec<(Vec<f32>, Vec<usize>, f64)> {
    let d = w_true.len();
    let mut r = Rng::stream(seed, StreamId(63));
    let wt: Vec<f64> = w_true.iter().map(|&v| v as f64).collect();
    (0..n)
        .map(|_| {
            let f: Vec<f32> = (0..k * d).map(|_| r.uniform_in(-2.0, 2.0)).collect();
            let sc = scores(&wt, &f, d, beta);
            let mut left: Vec<usize> = (0..k).collect();
            let mut order = Vec::new();
            let stages = if ranked { k - 1 } else { 1 };
            for _ in 0..stages {
                let z: f64 = left.iter().map(|&j| sc[j].exp()).sum();
                let mut u = r.uniform() as f64 * z;
                let mut c = left[left.len() - 1];
                for &j in &left {
                    u -= sc[j].exp();
                    if u <= 0.0 {
                        c = j;
                        break;
                    }
                }
                order.push(c);
                left.retain(|&j| j != c);
            }
            (f, order, beta)
        })
        .collect()
}

/// All orders of `0..k` (f64 oracle side).
pub fn permutations(k: usize) -> Vec<Vec<usize>> {
    if k == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for p in permutations(k - 1) {
        for i in 0..=p.len() {
            let mut q = p.clone();
            q.insert(i, k - 1);
            out.push(q);
        }
    }
    out
}

/// Brute-force information gain: every sample, every answer, in f64.
pub fn info64(s: &[f32], wt: &[f32], d: usize, feats: &[f32], kind: ChoiceKind, beta: f64) -> f64 {
    let k = feats.len() / d;
    let answers: Vec<Vec<usize>> = match kind {
        ChoiceKind::BestOf => (0..k).map(|c| vec![c]).collect(),
        ChoiceKind::Ranking => permutations(k),
    };
    let total: f64 = wt.iter().map(|&v| v as f64).sum();
    let mut pbar = vec![0.0; answers.len()];
    let mut cond = 0.0;
    for (w, &p) in s.chunks(d).zip(wt) {
        let w: Vec<f64> = w.iter().map(|&v| v as f64).collect();
        let sc = scores(&w, feats, d, beta);
        for (a, o) in answers.iter().enumerate() {
            let q = pl64(&sc, o).exp();
            pbar[a] += p as f64 / total * q;
            if q > 0.0 {
                cond -= p as f64 / total * q * q.ln();
            }
        }
    }
    let h: f64 = pbar.iter().filter(|&&q| q > 0.0).map(|q| -q * q.ln()).sum();
    h - cond
}

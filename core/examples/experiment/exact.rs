//! The goodness `m` (thesis eq. 6.1) of a grid posterior's *exact* target, by importance
//! sampling, to check the particle estimate the learner reports (issue 17 item 6: is a gap in
//! m the estimator's or the information's?).
//!
//! The target is the same extended model the particles approximate,
//! `p(w | D) ∝ 1_{‖w‖≤1} Σ_c Π_i σ(I_i β_c w·ψ_{γ_c,i})` (`GridPosterior::log_likelihood` of
//! the stored answers), and the estimate is self-normalised importance sampling
//! `m̂ = Σ_j v_j cos(w_j, w_true) / Σ_j v_j` with `v_j = 1_{‖w_j‖≤1} L(w_j) / q(w_j)` over `N`
//! draws of the *defensive* proposal `q = ½·U(ball) + ½·N(μ, 2Σ)` (`μ`, `Σ` the particles'
//! weighted mean and covariance, plus 10⁻⁴·I): the uniform half covers every region of the
//! ball, so a mode the particles missed is still found, and the Gaussian half puts most draws
//! where the particles say the mass is. Its reliability is the effective sample size
//! `(Σ v)² / Σ v²`, reported with the estimate. Everything but the likelihood is `f64`.
//!
//! With `known = Some(c)` the same draws also estimate m of the posterior that knows the
//! cell `c` (one of the model's cells, e.g. the user's γ),
//! `∝ 1_{‖w‖≤1} Π_i σ(I_i β_c w·ψ_{γ_c,i})` over the *same* stored answers: what the oracle
//! would conclude from the γ model's queries and answers (the price of not knowing γ in the
//! estimate alone, the queries held fixed).
//! Draws: `Rng::stream(seed, StreamId(EXACT_STREAM))`, so the check never touches the
//! learners' streams and changes none of their bits.

use consim_core::reward::misspecified::{GridPosterior, CELLS};
use consim_core::reward::MAX_DIM;
use consim_core::rng::{Rng, StreamId};

/// Stream of the importance draws (user-defined range; the candidates use 40).
pub const EXACT_STREAM: u32 = 41;

/// One importance-sampling estimate: m and the effective sample size of its weights.
#[derive(Clone, Copy, Debug)]
pub struct Estimate {
    pub m: f64,
    pub ess: f64,
}

/// The importance-sampling estimate of `m` of `grid`'s exact target (module documentation),
/// with `n` draws seeded by `seed`, and with `known = Some(c)` that of the posterior that
/// knows the cell `c` (`γ`-major index of `CELLS`; a cell of the model) on the same answers.
pub fn goodness(
    grid: &GridPosterior<'_>,
    w_true: &[f32],
    n: usize,
    seed: u64,
    known: Option<usize>,
) -> Result<(Estimate, Option<Estimate>), String> {
    let d = grid.state().config().dim;
    let bad_cell = known.is_some_and(|c| c >= CELLS);
    if d == 0 || d > MAX_DIM || w_true.len() != d || n == 0 || bad_cell {
        return Err("exact m: bad sizes".into());
    }
    let (mut mu, mut cov) = (vec![0.0f32; d], vec![0.0f32; d * d]);
    grid.mean(&mut mu)
        .map_err(|e| format!("exact m: mean {e:?}"))?;
    grid.covariance(&mut cov)
        .map_err(|e| format!("exact m: covariance {e:?}"))?;
    // S = 2Σ + 1e-4·I, its Cholesky factor L and ln det S.
    let mut l = vec![0.0f64; d * d];
    for i in 0..d {
        for j in 0..=i {
            let mut s = 2.0 * f64::from(cov[i * d + j]) + if i == j { 1e-4 } else { 0.0 };
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            l[i * d + j] = if i == j {
                if s <= 0.0 {
                    return Err("exact m: proposal covariance not positive".into());
                }
                s.sqrt()
            } else {
                s / l[j * d + j]
            };
        }
    }
    let log_det: f64 = (0..d).map(|i| 2.0 * l[i * d + i].ln()).sum();
    let half_d = d as f64 / 2.0;
    // ln V_d, the volume of the unit d-ball: π^{d/2} / Γ(d/2 + 1).
    let log_ball = half_d * std::f64::consts::PI.ln() - ln_gamma_half_integer(d + 2);
    let log_gauss_norm = -half_d * (2.0 * std::f64::consts::PI).ln() - 0.5 * log_det;
    let nt = w_true
        .iter()
        .map(|&x| f64::from(x).powi(2))
        .sum::<f64>()
        .sqrt();
    let mut rng = Rng::stream(seed, StreamId(EXACT_STREAM));
    let (mut z, mut w, mut y) = (vec![0.0f32; d], vec![0.0f32; d], vec![0.0f64; d]);
    let mut cells = [0.0f32; CELLS];
    // Per draw inside the ball: ln L(w) − ln q(w) of the model and of the known cell, cos.
    let mut draws: Vec<(f64, f64, f64)> = Vec::with_capacity(n);
    for j in 0..n {
        if j & 1 == 0 {
            rng.unit_ball(&mut w)
                .map_err(|e| format!("exact m: {e:?}"))?;
        } else {
            rng.fill_normal(&mut z);
            for i in 0..d {
                let s: f64 = (0..=i).map(|k| l[i * d + k] * f64::from(z[k])).sum();
                w[i] = (f64::from(mu[i]) + s) as f32;
            }
        }
        let r2: f64 = w.iter().map(|&x| f64::from(x).powi(2)).sum();
        if r2 > 1.0 || r2 == 0.0 {
            continue;
        }
        // Mahalanobis distance of w under S: solve L y = w − μ.
        for i in 0..d {
            let s: f64 = (0..i).map(|k| l[i * d + k] * y[k]).sum();
            y[i] = (f64::from(w[i]) - f64::from(mu[i]) - s) / l[i * d + i];
        }
        let maha: f64 = y.iter().map(|v| v * v).sum();
        let (lu, lg) = (-log_ball, log_gauss_norm - 0.5 * maha);
        let lq = lu.max(lg) + ((lu - lu.max(lg)).exp() + (lg - lu.max(lg)).exp()).ln()
            - std::f64::consts::LN_2;
        grid.cell_log_likelihoods(&w, &mut cells);
        let top = cells.iter().fold(f32::NEG_INFINITY, |a, &c| a.max(c));
        let mixture = f64::from(top)
            + cells
                .iter()
                .map(|&c| f64::from(c - top).exp())
                .sum::<f64>()
                .ln();
        let lk = known.map_or(f64::NEG_INFINITY, |c| f64::from(cells[c]));
        let cos = w
            .iter()
            .zip(w_true)
            .map(|(&a, &b)| f64::from(a) * f64::from(b))
            .sum::<f64>()
            / (r2.sqrt() * nt);
        draws.push((mixture - lq, lk - lq, cos));
    }
    let model = weighted(draws.iter().map(|v| (v.0, v.2)))?;
    let cell = match known {
        Some(_) => Some(weighted(draws.iter().map(|v| (v.1, v.2)))?),
        None => None,
    };
    Ok((model, cell))
}

/// The self-normalised average of `cos` over `(ln v, cos)` pairs and its effective sample
/// size.
fn weighted(draws: impl Iterator<Item = (f64, f64)> + Clone) -> Result<Estimate, String> {
    let top = draws.clone().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max);
    if !top.is_finite() {
        return Err("exact m: no draw inside the ball has a finite likelihood".into());
    }
    let (mut sv, mut sv2, mut svc) = (0.0f64, 0.0f64, 0.0f64);
    for (lv, cos) in draws {
        let v = (lv - top).exp();
        sv += v;
        sv2 += v * v;
        svc += v * cos;
    }
    Ok(Estimate {
        m: svc / sv,
        ess: sv * sv / sv2,
    })
}

/// `ln Γ(k/2)` for an integer `k ≥ 1` (`Γ(1/2) = √π`, `Γ(1) = 1`, `Γ(x + 1) = x·Γ(x)`).
fn ln_gamma_half_integer(k: usize) -> f64 {
    let even = k & 1 == 0;
    let mut x = if even { 1.0 } else { 0.5 };
    let mut acc = if even {
        0.0
    } else {
        0.5 * std::f64::consts::PI.ln()
    };
    while x + 0.5 < k as f64 / 2.0 {
        acc += x.ln();
        x += 1.0;
    }
    acc
}

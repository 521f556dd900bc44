//! Query choice under the grid user model (issue 17; beyond the thesis): the acquisitions
//! of section 5.4 (eq. 5.8–5.11) and the smart segment query of section 5.10 with the
//! answer probabilities of the misspecified model of [`crate::reward::misspecified`], the
//! unknown discount `γ` and rationality multiplier `s` marginalised.
//!
//! The grid posterior is `p(w, c | D) ≈ Σ_m π_m δ(w − w_m) q_mc` with `q_mc = P(c | w_m, D)`
//! ([`AnswerModel`]). A query is given by its `G` discounted feature differences `ψ_γ`
//! (row-major `G × d`, in the order of [`crate::reward::misspecified::GAMMAS`]: the user
//! judges the discounted features, so each cell sees its own `ψ_γ`). Its answer `I = ±1`
//! is predicted per particle as the cell mixture
//!
//! `p_m = P(I = +1 | w_m, D) = Σ_c q_mc σ(s_c β w_m·ψ_{γ_c})`,
//!
//! and with `p̄ = Σ_m π_m p_m / Σ_m π_m`:
//! - **information gain about `w`** (eq. 5.9–5.10 with the cells marginalised):
//!   `I(w; I) = H(p̄) − Σ_m π_m H(p_m) / Σ_m π_m` (nats, `0 ≤ I ≤ ln 2`; the uncertainty
//!   about the cell given `w` is not counted as information, because `γ` and `β` are
//!   nuisance parameters). With one cell (`γ = 1`, `s = 1`) this is eq. 5.10's information
//!   gain of the summing model ([`super::information_gain`]);
//! - **volume removal** (eq. 5.8/5.11, Sadigh's `f_ψ(w) = min(1, exp(β w·ψ))`, module
//!   documentation of [`super::acquisition`]) over the joint posterior:
//!   `min(Σ_m π_m Σ_c q_mc (1 − f(z_mc)), Σ_m π_m Σ_c q_mc (1 − f(−z_mc))) / Σ_m π_m`,
//!   `z_mc = s_c β w_m·ψ_{γ_c}`;
//! - **random**: a uniform score, as [`super::Acquisition::Random`].
//!
//! [`best_pair`] is the exhaustive pair choice of [`super::best_pair`] over candidates given
//! by their discounted feature totals `Φ_γ` (`G × d` per candidate, `ψ_γ = Φ_γ(i) − Φ_γ(j)`).
//!
//! **Cost** of one evaluation: `M·G` dot products of length `d`, `M·K` logistic functions
//! and `M` binary entropies (`K` the model's cells); no allocation, stack < 0.2 KB.

use super::acquisition::Acquisition;
use super::candidates::{PairChoice, MAX_CANDIDATES};
use crate::math::exp::exp;
use crate::math::log::log;
use crate::math::special::{binary_entropy, sigmoid};
use crate::reward::misspecified::{AnswerModel, GAMMA_CELLS};
use crate::reward::{check_psi, MAX_DIM, MAX_PSI_NORM};
use crate::rng::Rng;
use crate::{Error, Result};

/// The dot products `w·ψ_γ` of the `G` rows of `psis`, each summed in index order.
fn dots(w: &[f32], psis: &[f32], d: usize) -> [f32; GAMMA_CELLS] {
    let mut out = [0.0f32; GAMMA_CELLS];
    for (o, row) in out.iter_mut().zip(psis.chunks_exact(d.max(1))) {
        let mut acc = 0.0f32;
        for (&a, &b) in w.iter().zip(row) {
            acc += a * b;
        }
        *o = acc;
    }
    out
}

/// Checks `G` rows of `d` floats, each a valid query (finite, norm ≤ `MAX_PSI_NORM`).
fn check_rows(model: &AnswerModel<'_>, psis: &[f32]) -> Result<()> {
    let d = model.set().dim();
    if psis.len() != GAMMA_CELLS * d {
        return Err(Error::DimensionMismatch);
    }
    for row in psis.chunks_exact(d.max(1)) {
        check_psi(row, d, true)?;
    }
    Ok(())
}

/// Folds `f(p_m, Σ_c q_mc h(z_mc))` over the particles: calls `visit(π_m, p_m, v_m)` with
/// `p_m` the predicted probability of `I = +1` and `v_m = Σ_c q_mc h(z_mc)`.
fn for_each_particle(
    model: &AnswerModel<'_>,
    psis: &[f32],
    h: impl Fn(f32) -> f32,
    mut visit: impl FnMut(f32, f32, f32),
) {
    let set = model.set();
    let (d, beta, cells) = (set.dim(), set.beta(), model.cells());
    let k = cells.len().max(1);
    for ((w, pi), q) in set.iter().zip(model.cell_posteriors().chunks_exact(k)) {
        let u = dots(w, psis, d);
        let (mut p, mut v) = (0.0f32, 0.0f32);
        for (&qc, &(g, s)) in q.iter().zip(cells) {
            let z = s * beta * u.get(g).copied().unwrap_or(0.0);
            p += qc * sigmoid(z);
            v += qc * h(z);
        }
        visit(pi, p.clamp(0.0, 1.0), v);
    }
}

/// Information gain about `w` of the query with discounted differences `psis` (`G × d`)
/// under the grid model (module documentation): `H(p̄) − Σ_m π_m H(p_m)/Σ π`, clamped at 0
/// (rounding of `Σ_c q_mc ≈ 1`).
///
/// # Errors
/// [`Error::DimensionMismatch`] unless `psis.len() == G·d`; as [`crate::reward::check_psi`]
/// for each row.
pub fn information_gain(model: &AnswerModel<'_>, psis: &[f32]) -> Result<f32> {
    check_rows(model, psis)?;
    Ok(ig(model, psis))
}

fn ig(model: &AnswerModel<'_>, psis: &[f32]) -> f32 {
    ig_parts(model, psis).1
}

/// `(p̄, I)` of [`information_gain`] (one pass over the particles; `p̄ = Σ π_m p_m / Σ π`
/// clamped to `[0, 1]`).
fn ig_parts(model: &AnswerModel<'_>, psis: &[f32]) -> (f32, f32) {
    let (mut pbar, mut hbar) = (0.0f32, 0.0f32);
    for_each_particle(
        model,
        psis,
        |_| 0.0,
        |pi, p, _| {
            pbar += pi * p;
            hbar += pi * binary_entropy(p);
        },
    );
    let total = model.set().total();
    let pbar = (pbar / total).clamp(0.0, 1.0);
    (pbar, (binary_entropy(pbar) - hbar / total).max(0.0))
}

/// `H'(p) = ln(1 − p) − ln p` from `p` and `1 − p` computed separately (each a sum of
/// logistic functions, accurate near 0 and 1); `None` at `p ∈ {0, 1}` (where the particle's
/// `σ'` factors vanish: it contributes nothing to the gradient).
fn entropy_slope(p: f32, q: f32) -> Option<f32> {
    if p > 0.0 && q > 0.0 {
        Some(log(q) - log(p))
    } else {
        None
    }
}

/// [`information_gain`] (same bits) and its gradient with respect to the `G` discounted
/// differences `psis` (`G × d`, written to `grad`, the same layout), the outer factor of the
/// grid-aware query synthesis ([`crate::query::synthesis`], *Objectives*). With
/// `u_mg = w_m·ψ_{γ_g}`, `z_mc = s_c β u_{m g_c}`, `p_m = Σ_c q_mc σ(z_mc)`:
///
/// `∂I/∂ψ_g = Σ_m (π_m/Σπ) (H'(p̄) − H'(p_m)) Σ_{c: g_c = g} q_mc s_c β σ(z_mc) σ(−z_mc) w_m`,
///
/// `H'(p) = ln(1 − p) − ln p` (the derivative of the binary entropy; the clamp of the value
/// at 0 is not differentiated). Two passes over the particles; cost twice
/// [`information_gain`]'s plus `M·G·d` multiply-adds and `2M` logarithms.
///
/// # Errors
/// As [`information_gain`]; [`Error::DimensionMismatch`] unless `grad.len() == psis.len()`.
/// `grad` is written only on success.
pub fn information_gain_gradient(
    model: &AnswerModel<'_>,
    psis: &[f32],
    grad: &mut [f32],
) -> Result<f32> {
    check_rows(model, psis)?;
    if grad.len() != psis.len() {
        return Err(Error::DimensionMismatch);
    }
    let (pbar, value) = ig_parts(model, psis);
    let set = model.set();
    let (d, beta, cells, total) = (set.dim(), set.beta(), model.cells(), set.total());
    let mut g = [0.0f32; GAMMA_CELLS * MAX_DIM];
    if let Some(top) = entropy_slope(pbar, 1.0 - pbar) {
        let k = cells.len().max(1);
        for ((w, pi), q) in set.iter().zip(model.cell_posteriors().chunks_exact(k)) {
            let u = dots(w, psis, d);
            // p_m, 1 − p_m and ∂p_m/∂u_mg.
            let (mut p, mut pm) = (0.0f32, 0.0f32);
            let mut dp = [0.0f32; GAMMA_CELLS];
            for (&qc, &(gi, s)) in q.iter().zip(cells) {
                let z = s * beta * u.get(gi).copied().unwrap_or(0.0);
                let (sp, sm) = (sigmoid(z), sigmoid(-z));
                p += qc * sp;
                pm += qc * sm;
                if let Some(v) = dp.get_mut(gi) {
                    *v += qc * s * beta * sp * sm;
                }
            }
            let Some(own) = entropy_slope(p, pm) else {
                continue;
            };
            let a = pi / total * (top - own);
            for (row, &dpg) in g.chunks_exact_mut(d.max(1)).zip(dp.iter()) {
                for (o, &wi) in row.iter_mut().zip(w) {
                    *o += a * dpg * wi;
                }
            }
        }
    }
    for (o, &v) in grad.iter_mut().zip(g.iter()) {
        *o = v;
    }
    Ok(value)
}

/// `1 − min(1, exp(z))`.
fn removed(z: f32) -> f32 {
    if z >= 0.0 {
        0.0
    } else {
        1.0 - exp(z)
    }
}

/// Volume removal of the query `psis` (`G × d`) under the grid model (module
/// documentation).
///
/// # Errors
/// As [`information_gain`].
pub fn volume_removal(model: &AnswerModel<'_>, psis: &[f32]) -> Result<f32> {
    check_rows(model, psis)?;
    Ok(vr(model, psis))
}

fn vr(model: &AnswerModel<'_>, psis: &[f32]) -> f32 {
    let (mut plus, mut minus) = (0.0f32, 0.0f32);
    for_each_particle(model, psis, removed, |pi, _, v| {
        plus += pi * v;
    });
    for_each_particle(
        model,
        psis,
        |z| removed(-z),
        |pi, _, v| {
            minus += pi * v;
        },
    );
    plus.min(minus) / model.set().total()
}

/// The score of a checked query under `acquisition`.
fn score(model: &AnswerModel<'_>, acquisition: Acquisition, psis: &[f32], rng: &mut Rng) -> f32 {
    match acquisition {
        Acquisition::VolumeRemoval => vr(model, psis),
        Acquisition::Random => rng.uniform(),
        _ => ig(model, psis),
    }
}

/// The best pair of `N = totals.len()/(G·d)` candidates given by their discounted feature
/// totals `Φ_γ` (row-major `N × G × d`, `2 ≤ N ≤ MAX_CANDIDATES`) under `acquisition` and
/// the grid model: exhaustive over the `N(N−1)/2` pairs in lexicographic order (first
/// maximum wins), `ψ_γ = Φ_γ(first) − Φ_γ(second)`. With [`Acquisition::Random`] each pair
/// gets one uniform from `rng`, as [`super::best_pair`] (the same pair for the same
/// stream); other acquisitions do not touch `rng`.
///
/// Cost: `N(N−1)/2` evaluations (module documentation).
///
/// # Errors
/// [`Error::DimensionMismatch`] unless `totals.len()` is a positive multiple of `G·d`;
/// [`Error::InvalidArgument`] for `N < 2`, [`Acquisition::JointInformation`] or a total of
/// norm above `MAX_PSI_NORM/2`; [`Error::CapacityExceeded`] for `N > MAX_CANDIDATES`;
/// [`Error::NonFinite`]. `rng` is untouched on error.
pub fn best_pair(
    model: &AnswerModel<'_>,
    totals: &[f32],
    acquisition: Acquisition,
    rng: &mut Rng,
) -> Result<PairChoice> {
    let d = model.set().dim();
    let per = GAMMA_CELLS * d;
    if totals.is_empty() || totals.len() % per != 0 {
        return Err(Error::DimensionMismatch);
    }
    let n = totals.len() / per;
    if n < 2 || acquisition == Acquisition::JointInformation {
        return Err(Error::InvalidArgument);
    }
    if n > MAX_CANDIDATES {
        return Err(Error::CapacityExceeded);
    }
    crate::error::ensure_finite(totals)?;
    let half = 0.5 * MAX_PSI_NORM;
    for phi in totals.chunks_exact(d) {
        let n2: f32 = phi.iter().map(|v| (v / half) * (v / half)).sum();
        if n2.is_nan() || n2 > 1.0 {
            return Err(Error::InvalidArgument);
        }
    }
    let mut best = PairChoice {
        first: 0,
        second: 1,
        score: f32::NEG_INFINITY,
    };
    let mut psis = [0.0f32; GAMMA_CELLS * MAX_DIM];
    let psis = psis.get_mut(..per).ok_or(Error::InvalidArgument)?;
    for (i, a) in totals.chunks_exact(per).enumerate() {
        for (j, b) in totals.chunks_exact(per).enumerate().skip(i + 1) {
            for ((p, &x), &y) in psis.iter_mut().zip(a).zip(b) {
                *p = x - y;
            }
            let v = score(model, acquisition, psis, rng);
            if v > best.score {
                best = PairChoice {
                    first: i,
                    second: j,
                    score: v,
                };
            }
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::query::information_gain as summing_information_gain;
    use crate::reward::misspecified::{
        discounted_difference, GridConfig, GridPosterior, UserModel, BETA_CELLS, BETA_SCALES,
        CELLS, GAMMAS,
    };
    use crate::reward::Answer;
    use std::vec;
    use std::vec::Vec;

    const T: usize = 30;

    /// Two trajectories of `T` steps of 2-D per-step features.
    fn pair(rng: &mut Rng, scale: f32) -> (Vec<f32>, Vec<f32>) {
        let a = (0..2 * T).map(|_| scale * rng.normal()).collect();
        let b = (0..2 * T).map(|_| scale * rng.normal()).collect();
        (a, b)
    }

    fn rows(a: &[f32], b: &[f32]) -> [f32; GAMMA_CELLS * 2] {
        let mut out = [0.0f32; GAMMA_CELLS * 2];
        for (g, row) in GAMMAS.iter().zip(out.chunks_exact_mut(2)) {
            discounted_difference(a, b, 2, *g, row).unwrap();
        }
        out
    }

    /// `n` answers of a myopic user (γ = 0.9, β = 1) with `w_true = (0.6, −0.8)`.
    fn answers(n: usize, seed: u64) -> Vec<([f32; GAMMA_CELLS * 2], Answer)> {
        let mut rng = Rng::from_seed(seed);
        (0..n)
            .map(|_| {
                let (a, b) = pair(&mut rng, 0.5);
                let psi = rows(&a, &b);
                let z = 0.6 * psi[0] - 0.8 * psi[1];
                let p = 1.0 / (1.0 + (-z).exp());
                let ans = if rng.uniform() < p {
                    Answer::PreferA
                } else {
                    Answer::PreferB
                };
                (psi, ans)
            })
            .collect()
    }

    fn h(p: f64) -> f64 {
        if p <= 0.0 || p >= 1.0 {
            0.0
        } else {
            -p * p.ln() - (1.0 - p) * (1.0 - p).ln()
        }
    }

    fn sig(x: f64) -> f64 {
        1.0 / (1.0 + (-x).exp())
    }

    /// Cell log-likelihoods `ln Π_i σ(I_i s_c w·ψ_{γ_c,i})` of `w` in f64 (`−∞` off-model).
    fn cell_ll(data: &[([f32; 10], Answer)], on: &[bool; CELLS], w: [f64; 2]) -> [f64; CELLS] {
        let mut l = [0.0f64; CELLS];
        for (psi, a) in data {
            for g in 0..GAMMA_CELLS {
                let u = a.sign() as f64 * (w[0] * psi[2 * g] as f64 + w[1] * psi[2 * g + 1] as f64);
                for (b, &s) in BETA_SCALES.iter().enumerate() {
                    l[g * BETA_CELLS + b] -= (1.0 + (-(s as f64) * u).exp()).ln();
                }
            }
        }
        for (x, &c) in l.iter_mut().zip(on) {
            if !c {
                *x = f64::NEG_INFINITY;
            }
        }
        l
    }

    /// The predicted `P(I = +1 | w)` of the query `q` (f64), cells marginalised given `w`,
    /// and the mixture likelihood `Σ_c L_c(w)`.
    fn predicted(l: &[f64; CELLS], q: &[f32; 10], w: [f64; 2]) -> (f64, f64) {
        let top = l.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let (mut tot, mut p) = (0.0f64, 0.0f64);
        for (c, &lc) in l.iter().enumerate() {
            let e = (lc - top).exp();
            let (g, s) = (c / BETA_CELLS, BETA_SCALES[c % BETA_CELLS] as f64);
            let u = w[0] * q[2 * g] as f64 + w[1] * q[2 * g + 1] as f64;
            tot += e;
            p += e * sig(s * u);
        }
        (p / tot, tot * top.exp())
    }

    /// The exact information gain of query `q` under the grid model, with the posterior
    /// enumerated on a square grid of the unit disc (spacing 1/k) × every cell, in f64.
    fn exact_information_gain(
        data: &[([f32; 10], Answer)],
        on: &[bool; CELLS],
        q: &[f32; 10],
        k: i32,
    ) -> f64 {
        let hstep = 1.0 / k as f64;
        let (mut z, mut pbar, mut hbar) = (0.0f64, 0.0f64, 0.0f64);
        for i in -k..=k {
            for j in -k..=k {
                let w = [i as f64 * hstep, j as f64 * hstep];
                if w[0] * w[0] + w[1] * w[1] > 1.0 {
                    continue;
                }
                let (p, lik) = predicted(&cell_ll(data, on, w), q, w);
                z += lik;
                pbar += lik * p;
                hbar += lik * h(p);
            }
        }
        h(pbar / z) - hbar / z
    }

    fn posterior<'a>(
        model: UserModel,
        m: usize,
        data: &[([f32; 10], Answer)],
        arena: &'a mut Vec<f32>,
    ) -> GridPosterior<'a> {
        let cfg = GridConfig {
            model,
            dim: 2,
            samples: m,
            capacity: data.len().max(1),
            beta: 1.0,
        };
        arena.resize(cfg.floats_needed(), 0.0);
        let mut p = GridPosterior::new(cfg, arena, 3).unwrap();
        for (psi, a) in data {
            p.update(psi, *a).unwrap();
        }
        p
    }

    /// Brute force: the exact information gain on a grid of the unit disc × the cells
    /// against the 4096-particle estimate, for several queries and both grid models with γ
    /// unknown; the summing model's information gain of the same queries differs by more
    /// than the tolerance (the check discriminates).
    #[test]
    fn matches_the_exact_information_gain_on_a_grid() {
        let data = answers(12, 21);
        let mut rng = Rng::from_seed(99);
        let queries: Vec<[f32; 10]> = (0..4)
            .map(|_| {
                let (a, b) = pair(&mut rng, 1.0);
                rows(&a, &b)
            })
            .collect();
        let mut discriminated = 0;
        for model in [UserModel::Gamma, UserModel::GammaBeta] {
            let on = model.cells().unwrap();
            let mut arena = vec![];
            let mut p = posterior(model, 4096, &data, &mut arena);
            let am = p.answer_model().unwrap();
            for q in &queries {
                let got = information_gain(&am, q).unwrap() as f64;
                let want = exact_information_gain(&data, &on, q, 150);
                assert!(
                    (got - want).abs() < 0.003 + 0.03 * want,
                    "{model:?}: particles {got} exact {want}"
                );
                // The summing model's gain of the same query (γ = 1, s = 1 only).
                let mut one = [false; CELLS];
                one[CELLS - BETA_CELLS + 1] = true;
                let summing = exact_information_gain(&data, &one, q, 150);
                if (summing - want).abs() > 3.0 * (0.003 + 0.03 * want) {
                    discriminated += 1;
                }
            }
        }
        assert!(discriminated >= 2, "{discriminated} queries discriminate");
    }

    /// The estimator itself against an f64 evaluation of the formula on the same particles
    /// (the cell posteriors recomputed independently from the stored answers).
    #[test]
    fn equals_the_formula_on_the_particles() {
        let data = answers(8, 5);
        for model in [UserModel::Gamma, UserModel::Beta, UserModel::GammaBeta] {
            let on = model.cells().unwrap();
            let mut arena = vec![];
            let mut p = posterior(model, 300, &data, &mut arena);
            let am = p.answer_model().unwrap();
            let mut rng = Rng::from_seed(7);
            for _ in 0..3 {
                let (a, b) = pair(&mut rng, 0.5);
                let q = rows(&a, &b);
                let (mut pbar, mut hbar, mut vp, mut vm, mut tot) = (0.0, 0.0, 0.0, 0.0, 0.0);
                for (w, pi) in am.set().iter() {
                    let w = [w[0] as f64, w[1] as f64];
                    let l = cell_ll(&data, &on, w);
                    let (pr, _) = predicted(&l, &q, w);
                    let pi = pi as f64;
                    tot += pi;
                    pbar += pi * pr;
                    hbar += pi * h(pr);
                    let top = l.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                    let norm: f64 = l.iter().map(|x| (x - top).exp()).sum();
                    for (c, &lc) in l.iter().enumerate() {
                        let qc = (lc - top).exp() / norm;
                        let (g, s) = (c / BETA_CELLS, BETA_SCALES[c % BETA_CELLS] as f64);
                        let z = s * (w[0] * q[2 * g] as f64 + w[1] * q[2 * g + 1] as f64);
                        vp += pi * qc * (1.0 - z.exp().min(1.0));
                        vm += pi * qc * (1.0 - (-z).exp().min(1.0));
                    }
                }
                let want_ig = h(pbar / tot) - hbar / tot;
                let got_ig = information_gain(&am, &q).unwrap() as f64;
                assert!((got_ig - want_ig).abs() < 1e-4, "{got_ig} vs {want_ig}");
                let want_vr = vp.min(vm) / tot;
                let got_vr = volume_removal(&am, &q).unwrap() as f64;
                assert!((got_vr - want_vr).abs() < 1e-4, "{got_vr} vs {want_vr}");
            }
        }
    }

    /// The gradient of the grid information gain with respect to the `G` discounted
    /// differences against central finite differences, for the three grid models; its value
    /// is [`information_gain`]'s bits.
    #[test]
    fn information_gain_gradient_matches_finite_differences() {
        use crate::optim::{check_gradient, Stencil};
        let data = answers(8, 13);
        for model in [UserModel::Gamma, UserModel::Beta, UserModel::GammaBeta] {
            let mut arena = vec![];
            let mut p = posterior(model, 300, &data, &mut arena);
            let am = p.answer_model().unwrap();
            let mut rng = Rng::from_seed(17);
            for _ in 0..4 {
                let (a, b) = pair(&mut rng, 0.4);
                let q = rows(&a, &b);
                let mut g = [0.0f32; 10];
                let v = information_gain_gradient(&am, &q, &mut g).unwrap();
                assert_eq!(v.to_bits(), information_gain(&am, &q).unwrap().to_bits());
                assert!(
                    g.iter().any(|x| x.abs() > 1e-4),
                    "{model:?}: zero gradient {g:?}"
                );
                let mut f = |x: &[f32], g: &mut [f32]| information_gain_gradient(&am, x, g);
                let c = check_gradient::<10, _>(&mut f, &q, 1e-2, Stencil::Central2).unwrap();
                assert!(c.norm_rel_error < 2e-2, "{model:?}: {c:?}");
            }
            let mut short = [7.0f32; 9];
            let q = rows(&pair(&mut rng, 0.4).0, &pair(&mut rng, 0.4).1);
            assert_eq!(
                information_gain_gradient(&am, &q, &mut short),
                Err(Error::DimensionMismatch)
            );
            assert_eq!(short, [7.0; 9]);
        }
    }

    /// With the single cell γ = 1, s = 1 the grid's information gain is the summing
    /// model's (eq. 5.10, [`crate::query::information_gain`]) of the same particles.
    #[test]
    fn one_cell_is_the_summing_information_gain() {
        let data = answers(6, 8);
        let cfg = GridConfig {
            model: UserModel::Gamma,
            dim: 2,
            samples: 200,
            capacity: 6,
            beta: 1.5,
        };
        let mut arena = vec![0.0f32; cfg.floats_needed()];
        let mut one = [false; CELLS];
        one[CELLS - BETA_CELLS + 1] = true;
        let mut p = GridPosterior::new(cfg, &mut arena, 3)
            .unwrap()
            .with_cells(one);
        for (psi, a) in &data {
            p.update(psi, *a).unwrap();
        }
        let am = p.answer_model().unwrap();
        assert_eq!(am.cells(), &[(GAMMA_CELLS - 1, 1.0)]);
        assert!(am.cell_posteriors().iter().all(|&q| q == 1.0));
        let mut rng = Rng::from_seed(4);
        for _ in 0..3 {
            let (a, b) = pair(&mut rng, 0.5);
            let q = rows(&a, &b);
            let summing = summing_information_gain(am.set(), &q[2 * (GAMMA_CELLS - 1)..]).unwrap();
            let got = information_gain(&am, &q).unwrap();
            assert!((got - summing).abs() < 1e-5, "{got} vs {summing}");
        }
    }

    /// The pair choice is the argmax of the scores (brute force over the pairs); bad input
    /// is refused and leaves the stream untouched; random is the summing choice's stream.
    #[test]
    fn best_pair_is_the_exhaustive_argmax() {
        let data = answers(10, 2);
        let mut arena = vec![];
        let mut p = posterior(UserModel::Gamma, 256, &data, &mut arena);
        let am = p.answer_model().unwrap();
        let mut rng = Rng::from_seed(1);
        let n = 7;
        let totals: Vec<f32> = (0..n)
            .flat_map(|_| {
                let (a, _) = pair(&mut rng, 0.5);
                let mut out = [0.0f32; 10];
                for (g, row) in GAMMAS.iter().zip(out.chunks_exact_mut(2)) {
                    crate::reward::misspecified::discounted_features(&a, 2, *g, row).unwrap();
                }
                out
            })
            .collect();
        for acq in [Acquisition::InformationGain, Acquisition::VolumeRemoval] {
            let mut r = Rng::from_seed(0);
            let got = best_pair(&am, &totals, acq, &mut r).unwrap();
            assert_eq!(r.state(), Rng::from_seed(0).state());
            let mut want = (0, 0, f32::NEG_INFINITY);
            for i in 0..n {
                for j in i + 1..n {
                    let q: Vec<f32> = (0..10)
                        .map(|k| totals[i * 10 + k] - totals[j * 10 + k])
                        .collect();
                    let v = match acq {
                        Acquisition::VolumeRemoval => volume_removal(&am, &q).unwrap(),
                        _ => information_gain(&am, &q).unwrap(),
                    };
                    if v > want.2 {
                        want = (i, j, v);
                    }
                }
            }
            assert_eq!((got.first, got.second, got.score), want);
        }
        let (mut r1, mut r2) = (Rng::from_seed(3), Rng::from_seed(3));
        let rand = best_pair(&am, &totals, Acquisition::Random, &mut r1).unwrap();
        let whole: Vec<f32> = totals
            .chunks_exact(10)
            .flat_map(|t| t[8..].to_vec())
            .collect();
        let summing =
            crate::query::best_pair(am.set(), &whole, Acquisition::Random, &mut r2).unwrap();
        assert_eq!((rand.first, rand.second), (summing.first, summing.second));
        assert_eq!(r1.state(), r2.state());
        let mut r = Rng::from_seed(0);
        let before = r.state();
        assert_eq!(
            best_pair(&am, &totals[..10], Acquisition::InformationGain, &mut r).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            best_pair(&am, &totals[..15], Acquisition::InformationGain, &mut r).err(),
            Some(Error::DimensionMismatch)
        );
        let mut bad = totals.clone();
        bad[3] = f32::NAN;
        assert_eq!(
            best_pair(&am, &bad, Acquisition::Random, &mut r).err(),
            Some(Error::NonFinite)
        );
        bad[3] = MAX_PSI_NORM;
        assert_eq!(
            best_pair(&am, &bad, Acquisition::Random, &mut r).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            best_pair(&am, &totals, Acquisition::JointInformation, &mut r).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(r.state(), before);
        assert_eq!(
            information_gain(&am, &totals[..9]).err(),
            Some(Error::DimensionMismatch)
        );
    }
}

//! The imitation cost of thesis eq. 4.9: `J(θ) = Σ_{t=0..H} λ_t · KL(N(μ_t^exp, Σ_t^exp) ‖
//! N(μ_t^π, Σ_t^π))` — the KL divergence **from the expert's** state distribution (eq. 4.7)
//! **to the policy's** predicted one (the fitted moments of the particle rollout), the
//! direction eq. 4.1 argues for (kusanagi's `KLPQ`).
//!
//! The Gaussian KL is, with `N0` the expert and `N1` the policy, `d` the dimension,
//! `KL(N0‖N1) = ½[tr(Σ1⁻¹Σ0) + (μ1 − μ0)ᵀΣ1⁻¹(μ1 − μ0) − d + ln|Σ1| − ln|Σ0|]`.
//! Eq. 4.5 as printed drops the `−d` (so identical Gaussians would cost `d/2`, not 0); it
//! does not change the gradient, but it does change every reported value.
//!
//! Gradients (for the adjoint of the rollout, [`crate::rollout::tape`]), with
//! `v = Σ1⁻¹(μ1 − μ0)`: `∂KL/∂μ1 = v`, `∂KL/∂Σ1 = ½(Σ1⁻¹ − Σ1⁻¹Σ0Σ1⁻¹ − v vᵀ)` (symmetric).
//!
//! Optional weights: per step `λ_t ≥ 0` (default 1), and a selection of state dimensions —
//! the KL of the marginal over the selected dimensions only (e.g. leave out a coordinate
//! the policy cannot influence).

use crate::bnn::model::carve;
use crate::bnn::model::MAX_STATE;
use crate::error::ensure_finite;
use crate::math::linalg;
use crate::{Error, Result};

/// Work floats [`gaussian_kl`] needs for dimension `d`: `4 d²`.
pub const fn kl_work_floats(d: usize) -> usize {
    4 * d * d
}

/// `KL(N(mu0, s0) ‖ N(mu1, s1))` for `d`-dimensional Gaussians (module docs; covariances
/// row-major `d × d`, symmetric positive definite, only their lower triangles are factored).
/// If `grad` is given, writes `∂KL/∂μ1` (`d`) and `∂KL/∂Σ1` (`d²`, symmetric) to it.
/// `work` holds at least [`kl_work_floats`] floats. Work: `O(d³)`.
///
/// # Errors
/// [`Error::InvalidArgument`] for `d == 0`; [`Error::CapacityExceeded`] for
/// `d > MAX_STATE`; [`Error::DimensionMismatch`] / [`Error::BufferTooSmall`] for wrong
/// lengths; [`Error::NonFinite`] for NaN/∞ inputs or a non-finite result;
/// [`Error::NotPositiveDefinite`] if a covariance does not factor; [`Error::NonFinite`] also
/// if the gradient overflows (a nearly singular `s1`), `grad` is then unspecified.
pub fn gaussian_kl(
    mu0: &[f32],
    s0: &[f32],
    mu1: &[f32],
    s1: &[f32],
    d: usize,
    grad: Option<(&mut [f32], &mut [f32])>,
    work: &mut [f32],
) -> Result<f32> {
    if d == 0 {
        return Err(Error::InvalidArgument);
    }
    if d > MAX_STATE {
        return Err(Error::CapacityExceeded);
    }
    let dd = d * d;
    if mu0.len() != d || mu1.len() != d || s0.len() != dd || s1.len() != dd {
        return Err(Error::DimensionMismatch);
    }
    if let Some((gm, gs)) = grad.as_ref() {
        if gm.len() != d || gs.len() != dd {
            return Err(Error::DimensionMismatch);
        }
    }
    for v in [mu0, s0, mu1, s1] {
        ensure_finite(v)?;
    }
    let w = work.get_mut(..4 * dd).ok_or(Error::BufferTooSmall)?;
    let (l1, r) = carve(w, dd)?;
    let (l0, r) = carve(r, dd)?;
    let (inv, m) = carve(r, dd)?;
    linalg::cholesky(s1, d, l1)?;
    linalg::cholesky(s0, d, l0)?;
    // Σ1⁻¹ column by column: L1 L1ᵀ c = e_j.
    let mut col = [0.0f32; MAX_STATE];
    let cv = col.get_mut(..d).ok_or(Error::DimensionMismatch)?;
    for j in 0..d {
        for (i, v) in cv.iter_mut().enumerate() {
            *v = if i == j { 1.0 } else { 0.0 };
        }
        linalg::solve_lower(l1, d, cv)?;
        linalg::solve_lower_transpose(l1, d, cv)?;
        for (i, v) in cv.iter().enumerate() {
            if let Some(o) = inv.get_mut(i * d + j) {
                *o = *v;
            }
        }
    }
    let at = |a: &[f32], i: usize, j: usize| a.get(i * d + j).copied().unwrap_or(0.0);
    // v = Σ1⁻¹ δ, δ = μ1 − μ0.
    let mut vv = [0.0f32; MAX_STATE];
    let mut maha = 0.0f32;
    for i in 0..d {
        let mut s = 0.0f32;
        for (j, (a, b)) in mu1.iter().zip(mu0).enumerate() {
            s += at(inv, i, j) * (a - b);
        }
        if let Some(o) = vv.get_mut(i) {
            *o = s;
        }
        maha += s * (mu1.get(i).copied().unwrap_or(0.0) - mu0.get(i).copied().unwrap_or(0.0));
    }
    let mut tr = 0.0f32;
    for (a, b) in inv.iter().zip(s0) {
        tr += a * b;
    }
    let ld1 = linalg::log_det_cholesky(l1, d)?;
    let ld0 = linalg::log_det_cholesky(l0, d)?;
    let kl = 0.5 * (tr + maha - d as f32 + ld1 - ld0);
    if !kl.is_finite() {
        return Err(Error::NonFinite);
    }
    if let Some((gm, gs)) = grad {
        // M = Σ1⁻¹ Σ0 (into m), then ∂Σ1 = ½(Σ1⁻¹ − M Σ1⁻¹ − v vᵀ).
        for i in 0..d {
            for j in 0..d {
                let mut s = 0.0f32;
                for k in 0..d {
                    s += at(inv, i, k) * at(s0, k, j);
                }
                if let Some(o) = m.get_mut(i * d + j) {
                    *o = s;
                }
            }
        }
        for i in 0..d {
            for j in 0..d {
                let mut s = 0.0f32;
                for k in 0..d {
                    s += at(m, i, k) * at(inv, k, j);
                }
                let (vi, vj) = (
                    vv.get(i).copied().unwrap_or(0.0),
                    vv.get(j).copied().unwrap_or(0.0),
                );
                if let Some(o) = gs.get_mut(i * d + j) {
                    *o = 0.5 * (at(inv, i, j) - s - vi * vj);
                }
            }
        }
        for (o, v) in gm.iter_mut().zip(vv.iter()) {
            *o = *v;
        }
        ensure_finite(gm)?;
        ensure_finite(gs)?;
    }
    Ok(kl)
}

/// Optional weights of the trajectory cost.
#[derive(Clone, Copy, Debug, Default)]
pub struct CostWeights<'w> {
    /// Per-step weights `λ_t ≥ 0`, `H + 1` values (`None`: all 1).
    pub steps: Option<&'w [f32]>,
    /// Selected state dimensions, `D` flags with at least one set (`None`: all).
    pub dims: Option<&'w [bool]>,
}

/// The imitation cost eq. 4.9 against a fixed expert distribution (borrowed).
#[derive(Clone, Copy, Debug)]
pub struct TrajectoryCost<'e> {
    means: &'e [f32],
    covs: &'e [f32],
    steps: usize,
    d: usize,
    weights: CostWeights<'e>,
}

impl<'e> TrajectoryCost<'e> {
    /// The cost against the expert moments `means` (`steps × d`) and `covs`
    /// (`steps × d²`), e.g. from [`super::expert_moments`]; `steps = H + 1`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `steps == 0`, `d == 0`, a negative or non-finite step
    /// weight, or a selection with no dimension; [`Error::CapacityExceeded`] for
    /// `d > MAX_STATE`; [`Error::DimensionMismatch`] for wrong lengths; [`Error::NonFinite`]
    /// for NaN/∞ moments.
    pub fn new(
        means: &'e [f32],
        covs: &'e [f32],
        steps: usize,
        d: usize,
        weights: CostWeights<'e>,
    ) -> Result<Self> {
        if steps == 0 || d == 0 {
            return Err(Error::InvalidArgument);
        }
        if d > MAX_STATE {
            return Err(Error::CapacityExceeded);
        }
        if means.len() != steps * d || covs.len() != steps * d * d {
            return Err(Error::DimensionMismatch);
        }
        ensure_finite(means)?;
        ensure_finite(covs)?;
        if let Some(w) = weights.steps {
            if w.len() != steps {
                return Err(Error::DimensionMismatch);
            }
            if w.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(Error::InvalidArgument);
            }
        }
        if let Some(s) = weights.dims {
            if s.len() != d {
                return Err(Error::DimensionMismatch);
            }
            if !s.iter().any(|b| *b) {
                return Err(Error::InvalidArgument);
            }
        }
        Ok(TrajectoryCost {
            means,
            covs,
            steps,
            d,
            weights,
        })
    }

    /// Work floats of [`TrajectoryCost::evaluate`]: `7 D² + 3 D`.
    pub const fn work_floats(d: usize) -> usize {
        kl_work_floats(d) + 3 * d * d + 3 * d
    }

    /// `J = Σ_t λ_t KL_t` for the policy's moments `means` (`steps × D`) and `covs`
    /// (`steps × D²`); with `grad`, also `∂J/∂μ_t`, `∂J/∂Σ_t` in the same layouts
    /// (zero outside the selected dimensions). Steps are summed in order.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] / [`Error::BufferTooSmall`] for wrong lengths;
    /// [`Error::NonFinite`] for NaN/∞ in `means`/`covs` (selected or not);
    /// [`gaussian_kl`]'s errors (e.g. [`Error::NotPositiveDefinite`] for a singular expert
    /// covariance without a floor). `grad` is unspecified after an error.
    pub fn evaluate(
        &self,
        means: &[f32],
        covs: &[f32],
        mut grad: Option<(&mut [f32], &mut [f32])>,
        work: &mut [f32],
    ) -> Result<f32> {
        let (n, d) = (self.steps, self.d);
        let dd = d * d;
        if means.len() != n * d || covs.len() != n * dd {
            return Err(Error::DimensionMismatch);
        }
        if let Some((gm, gs)) = grad.as_ref() {
            if gm.len() != n * d || gs.len() != n * dd {
                return Err(Error::DimensionMismatch);
            }
        }
        ensure_finite(means)?;
        ensure_finite(covs)?;
        let w = work
            .get_mut(..Self::work_floats(d))
            .ok_or(Error::BufferTooSmall)?;
        let (kw, r) = carve(w, kl_work_floats(d))?;
        let (s0, r) = carve(r, dd)?;
        let (s1, r) = carve(r, dd)?;
        let (gsub, r) = carve(r, dd)?;
        let (m0, r) = carve(r, d)?;
        let (m1, gmu) = carve(r, d)?;
        // The selected dimensions, in order.
        let mut idx = [0usize; MAX_STATE];
        let mut m = 0usize;
        for i in 0..d {
            let on = self
                .weights
                .dims
                .is_none_or(|s| s.get(i).copied().unwrap_or(false));
            if on {
                if let Some(o) = idx.get_mut(m) {
                    *o = i;
                }
                m += 1;
            }
        }
        let sel = idx.get(..m).unwrap_or(&[]);
        let mm = m * m;
        let mut total = 0.0f32;
        for t in 0..n {
            let lam = self
                .weights
                .steps
                .map_or(1.0, |w| w.get(t).copied().unwrap_or(0.0));
            let (em, ec) = (row(self.means, t, d), row(self.covs, t, dd));
            let (pm, pc) = (row(means, t, d), row(covs, t, dd));
            for (a, &i) in sel.iter().enumerate() {
                set(m0, a, em.get(i));
                set(m1, a, pm.get(i));
                for (b, &j) in sel.iter().enumerate() {
                    set(s0, a * m + b, ec.get(i * d + j));
                    set(s1, a * m + b, pc.get(i * d + j));
                }
            }
            let (m0s, m1s) = (sub(m0, m), sub(m1, m));
            let (s0s, s1s) = (sub(s0, mm), sub(s1, mm));
            let g = grad.is_some().then(|| {
                (
                    gmu.get_mut(..m).unwrap_or(&mut []),
                    gsub.get_mut(..mm).unwrap_or(&mut []),
                )
            });
            let kl = gaussian_kl(m0s, s0s, m1s, s1s, m, g, kw)?;
            total += lam * kl;
            if let Some((gm, gs)) = grad.as_mut() {
                let (gmt, gst) = (row_mut(gm, t, d), row_mut(gs, t, dd));
                gmt.iter_mut().for_each(|v| *v = 0.0);
                gst.iter_mut().for_each(|v| *v = 0.0);
                for (a, &i) in sel.iter().enumerate() {
                    if let Some(o) = gmt.get_mut(i) {
                        *o = lam * gmu.get(a).copied().unwrap_or(0.0);
                    }
                    for (b, &j) in sel.iter().enumerate() {
                        if let Some(o) = gst.get_mut(i * d + j) {
                            *o = lam * gsub.get(a * m + b).copied().unwrap_or(0.0);
                        }
                    }
                }
            }
        }
        if !total.is_finite() {
            return Err(Error::NonFinite);
        }
        Ok(total)
    }
}

fn set(dst: &mut [f32], i: usize, v: Option<&f32>) {
    if let Some(o) = dst.get_mut(i) {
        *o = v.copied().unwrap_or(0.0);
    }
}

fn sub(s: &[f32], n: usize) -> &[f32] {
    s.get(..n).unwrap_or(&[])
}

fn row(s: &[f32], k: usize, w: usize) -> &[f32] {
    s.get(k * w..(k + 1) * w).unwrap_or(&[])
}

fn row_mut(s: &mut [f32], k: usize, w: usize) -> &mut [f32] {
    s.get_mut(k * w..(k + 1) * w).unwrap_or(&mut [])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::{DMatrix, DVector};

    fn spd(d: usize, seed: u64, scale: f32) -> Vec<f32> {
        let mut b = vec![0.0f32; d * d];
        Rng::from_seed(seed).fill_normal(&mut b);
        let mut a = vec![0.0f32; d * d];
        for i in 0..d {
            for j in 0..d {
                let mut s = 0.0;
                for k in 0..d {
                    s += b[i * d + k] * b[j * d + k];
                }
                a[i * d + j] = scale * (s / d as f32 + if i == j { 0.3 } else { 0.0 });
            }
        }
        a
    }

    /// The KL in f64 through nalgebra (an independent reference).
    fn kl64(mu0: &[f32], s0: &[f32], mu1: &[f32], s1: &[f32], d: usize) -> f64 {
        let m = |v: &[f32]| {
            DMatrix::from_row_slice(d, d, &v.iter().map(|x| *x as f64).collect::<Vec<_>>())
        };
        let (a0, a1) = (m(s0), m(s1));
        let inv1 = a1.clone().try_inverse().unwrap();
        let dl = DVector::from_iterator(d, mu1.iter().zip(mu0).map(|(a, b)| (*a - *b) as f64));
        let tr = (&inv1 * &a0).trace();
        let maha = (dl.transpose() * &inv1 * &dl)[(0, 0)];
        0.5 * (tr + maha - d as f64 + a1.determinant().ln() - a0.determinant().ln())
    }

    #[test]
    fn identical_gaussians_have_zero_kl_and_zero_gradient() {
        let d = 5;
        let s = spd(d, 1, 2.0);
        let mu = [1.0f32, -2.0, 300.0, 0.1, 4.0];
        let mut work = vec![0.0; kl_work_floats(d)];
        let (mut gm, mut gs) = (vec![9.0; d], vec![9.0; d * d]);
        let kl = gaussian_kl(&mu, &s, &mu, &s, d, Some((&mut gm, &mut gs)), &mut work).unwrap();
        assert!(kl.abs() < 1e-5, "{kl}");
        assert!(gm.iter().all(|v| *v == 0.0));
        assert!(gs.iter().all(|v| v.abs() < 1e-5), "{gs:?}");
    }

    #[test]
    fn one_dimensional_case_by_hand() {
        // KL(N(0, 1) ‖ N(1, 4)) = ½[1/4 + 1/4 − 1 + ln 4] = ½ ln 4 − ¼.
        let mut work = vec![0.0; 4];
        let (mut gm, mut gs) = ([0.0], [0.0]);
        let kl = gaussian_kl(
            &[0.0],
            &[1.0],
            &[1.0],
            &[4.0],
            1,
            Some((&mut gm, &mut gs)),
            &mut work,
        )
        .unwrap();
        let want = 0.5 * 4.0f32.ln() - 0.25;
        assert!((kl - want).abs() < 1e-6, "{kl} vs {want}");
        // ∂/∂μ1 = δ/σ1² = 1/4; ∂/∂σ1² = ½(1/σ1² − (σ0² + δ²)/σ1⁴) = ½(1/4 − 2/16) = 1/16.
        assert!((gm[0] - 0.25).abs() < 1e-6);
        assert!((gs[0] - 0.0625).abs() < 1e-6);
        // The direction matters: KL(N(1, 4) ‖ N(0, 1)) = ½[4 + 1 − 1 − ln 4].
        let rev = gaussian_kl(&[1.0], &[4.0], &[0.0], &[1.0], 1, None, &mut work).unwrap();
        assert!((rev - 0.5 * (4.0 - 4.0f32.ln())).abs() < 1e-6);
    }

    #[test]
    fn random_spd_matches_f64_and_the_gradient_matches_finite_differences() {
        let mut work = vec![0.0; kl_work_floats(6)];
        for (d, seed) in [(2usize, 3u64), (5, 4), (6, 5)] {
            let (s0, s1) = (spd(d, seed, 1.0), spd(d, seed + 100, 1.5));
            let mut mu0 = vec![0.0f32; d];
            let mut mu1 = vec![0.0f32; d];
            Rng::from_seed(seed).fill_normal(&mut mu0);
            Rng::from_seed(seed + 7).fill_normal(&mut mu1);
            let (mut gm, mut gs) = (vec![0.0; d], vec![0.0; d * d]);
            let kl =
                gaussian_kl(&mu0, &s0, &mu1, &s1, d, Some((&mut gm, &mut gs)), &mut work).unwrap();
            let want = kl64(&mu0, &s0, &mu1, &s1, d);
            assert!(
                (kl as f64 - want).abs() < 1e-4 * (1.0 + want),
                "{kl} vs {want}"
            );
            let h = 1e-4f64;
            for i in 0..d {
                let (mut a, mut b) = (mu1.clone(), mu1.clone());
                a[i] += h as f32;
                b[i] -= h as f32;
                let fd = (kl64(&mu0, &s0, &a, &s1, d) - kl64(&mu0, &s0, &b, &s1, d))
                    / ((a[i] - b[i]) as f64);
                assert!((gm[i] as f64 - fd).abs() < 1e-3 * (1.0 + fd.abs()), "μ{i}");
            }
            // A symmetric perturbation E_ij + E_ji: derivative = 2·∂Σ_ij (i ≠ j).
            for i in 0..d {
                for j in 0..=i {
                    let (mut a, mut b) = (s1.clone(), s1.clone());
                    let e = 1e-3f32;
                    a[i * d + j] += e;
                    b[i * d + j] -= e;
                    if i != j {
                        a[j * d + i] += e;
                        b[j * d + i] -= e;
                    }
                    let fd = (kl64(&mu0, &s0, &mu1, &a, d) - kl64(&mu0, &s0, &mu1, &b, d))
                        / (2.0 * e as f64);
                    let g = if i == j {
                        gs[i * d + i]
                    } else {
                        gs[i * d + j] + gs[j * d + i]
                    };
                    assert!(
                        (g as f64 - fd).abs() < 2e-3 * (1.0 + fd.abs()),
                        "Σ{i}{j} {g} {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn trajectory_cost_weights_steps_and_selects_dimensions() {
        let (n, d) = (3usize, 3usize);
        let mut em = vec![0.0f32; n * d];
        let mut pm = vec![0.0f32; n * d];
        Rng::from_seed(1).fill_normal(&mut em);
        Rng::from_seed(2).fill_normal(&mut pm);
        let mut ec = Vec::new();
        let mut pc = Vec::new();
        for t in 0..n {
            ec.extend(spd(d, 10 + t as u64, 1.0));
            pc.extend(spd(d, 20 + t as u64, 2.0));
        }
        let lam = [0.5f32, 0.0, 2.0];
        let dims = [true, false, true];
        let cost = TrajectoryCost::new(
            &em,
            &ec,
            n,
            d,
            CostWeights {
                steps: Some(&lam),
                dims: Some(&dims),
            },
        )
        .unwrap();
        let mut work = vec![0.0; TrajectoryCost::work_floats(d)];
        let (mut gm, mut gs) = (vec![0.0; n * d], vec![0.0; n * d * d]);
        let j = cost
            .evaluate(&pm, &pc, Some((&mut gm, &mut gs)), &mut work)
            .unwrap();
        // By hand: the 2-D marginals over dimensions 0 and 2.
        let mut want = 0.0f64;
        for t in 0..n {
            let pick = |m: &[f32]| vec![m[t * d], m[t * d + 2]];
            let pickc = |c: &[f32]| {
                let b = t * d * d;
                vec![c[b], c[b + 2], c[b + 6], c[b + 8]]
            };
            want += lam[t] as f64 * kl64(&pick(&em), &pickc(&ec), &pick(&pm), &pickc(&pc), 2);
        }
        assert!(
            (j as f64 - want).abs() < 1e-4 * (1.0 + want),
            "{j} vs {want}"
        );
        // Nothing flows to the unselected dimension or the zero-weight step.
        assert!((0..n).all(|t| gm[t * d + 1] == 0.0));
        assert!(gm[d..2 * d].iter().all(|v| *v == 0.0));
        assert!(gm.iter().any(|v| *v != 0.0));
        // Bad weights.
        let neg = [1.0f32, -1.0, 1.0];
        let none = [false; 3];
        for w in [
            CostWeights {
                steps: Some(&neg),
                dims: None,
            },
            CostWeights {
                steps: None,
                dims: Some(&none),
            },
        ] {
            assert_eq!(
                TrajectoryCost::new(&em, &ec, n, d, w).err(),
                Some(Error::InvalidArgument)
            );
        }
        let mut bad = pm.clone();
        bad[4] = f32::NAN;
        assert_eq!(
            cost.evaluate(&bad, &pc, None, &mut work),
            Err(Error::NonFinite)
        );
    }
}

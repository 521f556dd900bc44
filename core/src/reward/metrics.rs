//! Summaries of a weighted sample set `{(w_m, π_m)}`: posterior mean and its direction,
//! covariance, effective sample size, and the thesis' goodness metric (eq. 6.1).
//!
//! Every function takes the samples row-major (`M × dim`) with their weights (`M`, non-negative,
//! normalised internally by their sum) and sums in sample order (deterministic).
//!
//! Note on the goodness `m = E[w·w_true/(|w||w_true|)]` (eq. 6.1): it rewards an
//! overconfident posterior (a chain that has not mixed concentrates and scores higher), so
//! posterior quality is judged by agreement with an exact posterior, not by `m` alone.
//!
//! Both priors ([`super::Prior`]): `m` and the alignment are defined on the unit ball and on
//! the unit sphere alike (only directions enter). On the sphere every `‖w_m‖ = 1`, so
//! `m = E[w]·ŵ_true = ‖E[w]‖ · alignment` exactly (`‖E[w]‖ ≤ 1` measures how concentrated the
//! posterior is); on the ball `m` weighs each sample's direction whatever its norm, and the
//! alignment uses the mean, to which samples of larger norm contribute more.

use super::{check_samples, MAX_DIM};
use crate::math::kernel::dot;
use crate::{Error, Result};
use libm::sqrtf;

/// Weighted mean `E[w] = Σ_m π_m w_m` (normalised weights), written to `out` (`dim` floats).
///
/// # Errors
/// As [`super::check_samples`]; [`Error::DimensionMismatch`] unless `out.len() == dim`.
/// `out` is written only on success.
pub fn weighted_mean(samples: &[f32], weights: &[f32], dim: usize, out: &mut [f32]) -> Result<()> {
    let (_, total) = check_samples(samples, weights, dim)?;
    if out.len() != dim {
        return Err(Error::DimensionMismatch);
    }
    let mut acc = [0.0f32; MAX_DIM];
    for (w, &p) in samples.chunks_exact(dim.max(1)).zip(weights) {
        for (a, &x) in acc.iter_mut().zip(w) {
            *a += p * x;
        }
    }
    let inv = 1.0 / total;
    for (o, a) in out.iter_mut().zip(&acc) {
        *o = a * inv;
    }
    Ok(())
}

/// The posterior mean normalised to unit length, `E[w]/‖E[w]‖` (APReL's `mean`), written to
/// `out`; returns `‖E[w]‖`. If the mean is exactly zero (e.g. the symmetric prior) `out` gets
/// zeros and the return value is 0.
///
/// # Errors
/// As [`weighted_mean`].
pub fn mean_direction(
    samples: &[f32],
    weights: &[f32],
    dim: usize,
    out: &mut [f32],
) -> Result<f32> {
    let mut mean = [0.0f32; MAX_DIM];
    let mean = mean.get_mut(..dim).ok_or(Error::InvalidArgument)?;
    weighted_mean(samples, weights, dim, mean)?;
    if out.len() != dim {
        return Err(Error::DimensionMismatch);
    }
    let n = sqrtf(dot(mean, mean));
    for (o, &m) in out.iter_mut().zip(mean.iter()) {
        *o = if n > 0.0 { m / n } else { 0.0 };
    }
    Ok(n)
}

/// Weighted covariance `Σ_m π_m (w_m − μ)(w_m − μ)ᵀ` (centred two-pass, normalised weights,
/// no small-sample correction), written row-major to `out` (`dim²` floats, symmetric).
///
/// # Errors
/// As [`weighted_mean`]; [`Error::DimensionMismatch`] unless `out.len() == dim²`.
pub fn covariance(samples: &[f32], weights: &[f32], dim: usize, out: &mut [f32]) -> Result<()> {
    let mut mean = [0.0f32; MAX_DIM];
    let mean = mean.get_mut(..dim).ok_or(Error::InvalidArgument)?;
    weighted_mean(samples, weights, dim, mean)?;
    if Some(out.len()) != dim.checked_mul(dim) {
        return Err(Error::DimensionMismatch);
    }
    let total: f32 = weights.iter().sum();
    let inv = 1.0 / total;
    out.iter_mut().for_each(|v| *v = 0.0);
    let mut c = [0.0f32; MAX_DIM];
    let c = &mut c[..dim.min(MAX_DIM)];
    for (w, &p) in samples.chunks_exact(dim.max(1)).zip(weights) {
        for ((cj, &wj), &mj) in c.iter_mut().zip(w).zip(mean.iter()) {
            *cj = wj - mj;
        }
        for (row, &ci) in out.chunks_exact_mut(dim.max(1)).zip(c.iter()) {
            for (o, &cj) in row.iter_mut().zip(c.iter()) {
                *o += p * ci * cj;
            }
        }
    }
    // Scale, then copy the lower triangle over the upper one (exact symmetry).
    out.iter_mut().for_each(|v| *v *= inv);
    for i in 0..dim {
        for j in 0..i {
            let v = out.get(i * dim + j).copied().unwrap_or(0.0);
            if let Some(u) = out.get_mut(j * dim + i) {
                *u = v;
            }
        }
    }
    Ok(())
}

/// Effective sample size `(Σ π_m)² / Σ π_m²` (Kish), in `[1, M]`; `M` for equal weights.
///
/// # Errors
/// [`Error::InvalidArgument`] if `weights` is empty, has a negative entry or zero sum;
/// [`Error::NonFinite`] for NaN/±∞.
pub fn effective_sample_size(weights: &[f32]) -> Result<f32> {
    if weights.is_empty() {
        return Err(Error::InvalidArgument);
    }
    crate::error::ensure_finite(weights)?;
    if weights.iter().any(|&p| p < 0.0) {
        return Err(Error::InvalidArgument);
    }
    // Index-order sums (a plain loop: no lane remainder indexing).
    let (mut s, mut s2) = (0.0f32, 0.0f32);
    for &p in weights {
        s += p;
        s2 += p * p;
    }
    if !(s > 0.0 && s2 > 0.0) {
        return Err(Error::InvalidArgument);
    }
    Ok((s / s2) * s)
}

fn check_true(w_true: &[f32], dim: usize) -> Result<f32> {
    if w_true.len() != dim {
        return Err(Error::DimensionMismatch);
    }
    crate::error::ensure_finite(w_true)?;
    let n = sqrtf(dot(w_true, w_true));
    if !(n > 0.0 && n.is_finite()) {
        return Err(Error::InvalidArgument);
    }
    Ok(n)
}

/// Goodness `m = E[w·w_true / (|w| |w_true|)] = Σ_m π_m cos(w_m, w_true)` (thesis eq. 6.1),
/// in `[−1, 1]`; 0 in expectation under the symmetric prior. Samples with `w_m = 0`
/// contribute 0.
///
/// # Errors
/// As [`weighted_mean`]; [`Error::DimensionMismatch`] unless `w_true.len() == dim`;
/// [`Error::InvalidArgument`] if `w_true` is zero; [`Error::NonFinite`] if it is not finite.
pub fn goodness(samples: &[f32], weights: &[f32], dim: usize, w_true: &[f32]) -> Result<f32> {
    let (_, total) = check_samples(samples, weights, dim)?;
    let nt = check_true(w_true, dim)?;
    let mut acc = 0.0f32;
    for (w, &p) in samples.chunks_exact(dim.max(1)).zip(weights) {
        let nw = sqrtf(dot(w, w));
        if nw > 0.0 {
            acc += p * (dot(w, w_true) / (nw * nt));
        }
    }
    Ok((acc / total).clamp(-1.0, 1.0))
}

/// Alignment `cos(E[w], w_true)` (the "Alignment" of Bıyık et al.'s DPP code), in `[−1, 1]`;
/// 0 if the mean is exactly zero.
///
/// # Errors
/// As [`goodness`].
pub fn alignment(samples: &[f32], weights: &[f32], dim: usize, w_true: &[f32]) -> Result<f32> {
    let nt = check_true(w_true, dim)?;
    let mut dir = [0.0f32; MAX_DIM];
    let dir = dir.get_mut(..dim).ok_or(Error::InvalidArgument)?;
    mean_direction(samples, weights, dim, dir)?;
    Ok((dot(dir, w_true) / nt).clamp(-1.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn against_direct_f64_formulas() {
        let s = [1.0f32, 0.0, 0.0, 2.0, -1.0, 1.0];
        let w = [0.5f32, 0.25, 0.25];
        let mut m = [0.0f32; 2];
        weighted_mean(&s, &w, 2, &mut m).unwrap();
        assert_eq!(m, [0.25, 0.75]);
        let mut c = [0.0f32; 4];
        covariance(&s, &w, 2, &mut c).unwrap();
        // Direct: E[xxᵀ] − μμᵀ
        let exx = 0.5 * 1.0 + 0.25 * 0.0 + 0.25 * 1.0;
        let exy = -0.25;
        let eyy = 0.0 + 0.25 * 4.0 + 0.25 * 1.0;
        let want = [exx - 0.0625, exy - 0.1875, exy - 0.1875, eyy - 0.5625];
        for (a, b) in c.iter().zip(want) {
            assert!((a - b).abs() < 1e-6);
        }
        assert!((effective_sample_size(&w).unwrap() - 1.0 / 0.375).abs() < 1e-5);
        assert!((effective_sample_size(&[0.2; 5]).unwrap() - 5.0).abs() < 1e-5);
        let wt = [0.0f32, 3.0];
        let g = goodness(&s, &w, 2, &wt).unwrap();
        let want_g = 0.5 * 0.0 + 0.25 * 1.0 + 0.25 * (1.0 / 2f32.sqrt());
        assert!((g - want_g).abs() < 1e-6);
        let a = alignment(&s, &w, 2, &wt).unwrap();
        assert!((a - 0.75 / (0.25f32 * 0.25 + 0.75 * 0.75).sqrt()).abs() < 1e-6);
        let mut d = [9.0f32; 2];
        let n = mean_direction(&s, &w, 2, &mut d).unwrap();
        assert!((n - (0.625f32).sqrt()).abs() < 1e-6);
        assert!((d[0] * d[0] + d[1] * d[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bad_inputs_rejected() {
        let s = [1.0f32, 0.0];
        let mut out = [7.0f32; 2];
        assert_eq!(
            weighted_mean(&s, &[1.0], 3, &mut out),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            weighted_mean(&s, &[-1.0], 2, &mut out),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            weighted_mean(&s, &[f32::NAN], 2, &mut out),
            Err(Error::NonFinite)
        );
        assert_eq!(out, [7.0; 2]);
        assert_eq!(
            goodness(&s, &[1.0], 2, &[0.0, 0.0]),
            Err(Error::InvalidArgument)
        );
        assert_eq!(effective_sample_size(&[]), Err(Error::InvalidArgument));
        assert_eq!(
            effective_sample_size(&[0.0, 0.0]),
            Err(Error::InvalidArgument)
        );
    }
}

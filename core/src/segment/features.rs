//! Segment features (thesis §5.8, eq. 5.3 restricted to a segment).
//!
//! With per-step features `φ_t ∈ R^d` (row `t` of a caller array, `n × d` row-major), the
//! feature of segment `k = [s_k, e_k)` is `Φ_k = Σ_{t=s_k}^{e_k−1} φ_t` (summed in step order),
//! so `Σ_k Φ_k = Φ` (the whole-trajectory feature of eq. 5.3), and the segment query feature of
//! a pair is `ψ_k = Φ_{A,k} − Φ_{B,k}` (eq. 5.7 per segment, so `Σ_k ψ_k = ψ`). ψ_k is not
//! normalised: its magnitude is what makes a segment question easy or hard.

use super::segmentation::validate_ends;
use crate::{Error, Result};

/// Checks the shapes shared by [`segment_features`] and [`segment_psi`]; returns `n_steps`.
fn check(ends: &[u32], phi: &[f32], n_features: usize, out: &[f32]) -> Result<usize> {
    if n_features == 0 {
        return Err(Error::InvalidArgument);
    }
    if phi.len() % n_features != 0 {
        return Err(Error::DimensionMismatch);
    }
    let n = phi.len() / n_features;
    if n == 0 {
        return Err(Error::Empty);
    }
    validate_ends(ends, n).map_err(|e| {
        if e == Error::InvalidArgument {
            Error::DimensionMismatch
        } else {
            e
        }
    })?;
    if out.len() != ends.len() * n_features {
        return Err(Error::DimensionMismatch);
    }
    crate::error::ensure_finite(phi)?;
    Ok(n)
}

/// `Φ_k[f]` for feature column `f` of segment `k` (validated input; bounded by the segment).
fn segment_sum(phi: &[f32], n_features: usize, start: usize, end: usize, f: usize) -> f32 {
    let mut s = 0.0f32;
    for t in start..end {
        s += phi.get(t * n_features + f).copied().unwrap_or(0.0);
    }
    s
}

/// Calls `g(k, f, value)` for every segment `k` and feature `f` with `value = h(start, end, f)`.
fn for_each_segment(
    ends: &[u32],
    n_features: usize,
    mut g: impl FnMut(usize, f32),
    h: impl Fn(usize, usize, usize) -> f32,
) {
    let mut start = 0usize;
    for (k, &e) in ends.iter().enumerate() {
        let end = e as usize;
        for f in 0..n_features {
            g(k * n_features + f, h(start, end, f));
        }
        start = end;
    }
}

/// Segment features `Φ_k = Σ_{t∈seg k} φ_t` of one trajectory, written row-major to `out`
/// (`ends.len() × n_features`).
///
/// `ends` are the segment ends (e.g. [`Segmentation::ends`](super::Segmentation::ends)),
/// `phi` the per-step features (`n_steps × n_features`, row-major).
///
/// # Errors
/// [`Error::InvalidArgument`] if `n_features == 0`; [`Error::Empty`] for no step or no
/// segment; [`Error::DimensionMismatch`] if `phi.len()` is not a multiple of `n_features`,
/// `ends` is not a segmentation of `phi.len() / n_features` steps, or
/// `out.len() != ends.len()·n_features`; [`Error::NonFinite`] if `phi` holds NaN/±∞ or a sum
/// overflows. `out` is unchanged on error.
pub fn segment_features(
    ends: &[u32],
    phi: &[f32],
    n_features: usize,
    out: &mut [f32],
) -> Result<()> {
    check(ends, phi, n_features, out)?;
    let sum = |s, e, f| segment_sum(phi, n_features, s, e, f);
    let mut finite = true;
    for_each_segment(ends, n_features, |_, v| finite &= v.is_finite(), sum);
    if !finite {
        return Err(Error::NonFinite);
    }
    for_each_segment(
        ends,
        n_features,
        |i, v| {
            if let Some(o) = out.get_mut(i) {
                *o = v;
            }
        },
        sum,
    );
    Ok(())
}

/// Segment query features `ψ_k = Φ_{A,k} − Φ_{B,k}` of a pair (thesis eq. 5.7 per segment),
/// written row-major to `out` (`ends.len() × n_features`). `phi_a` and `phi_b` are the
/// per-step features of A and B (`n_steps × n_features` each).
///
/// # Errors
/// As [`segment_features`], plus [`Error::DimensionMismatch`] if
/// `phi_a.len() != phi_b.len()`. `out` is unchanged on error.
pub fn segment_psi(
    ends: &[u32],
    phi_a: &[f32],
    phi_b: &[f32],
    n_features: usize,
    out: &mut [f32],
) -> Result<()> {
    check(ends, phi_a, n_features, out)?;
    if phi_b.len() != phi_a.len() {
        return Err(Error::DimensionMismatch);
    }
    crate::error::ensure_finite(phi_b)?;
    let psi =
        |s, e, f| segment_sum(phi_a, n_features, s, e, f) - segment_sum(phi_b, n_features, s, e, f);
    let mut finite = true;
    for_each_segment(ends, n_features, |_, v| finite &= v.is_finite(), psi);
    if !finite {
        return Err(Error::NonFinite);
    }
    for_each_segment(
        ends,
        n_features,
        |i, v| {
            if let Some(o) = out.get_mut(i) {
                *o = v;
            }
        },
        psi,
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_features_add_up_and_match_direct_sums() {
        let n = 10;
        let d = 3;
        let phi: Vec<f32> = (0..n * d)
            .map(|i| ((i * 7) % 11) as f32 * 0.25 - 1.0)
            .collect();
        let phib: Vec<f32> = (0..n * d).map(|i| ((i * 5) % 13) as f32 * 0.5).collect();
        let ends = [2u32, 3, 7, 10];
        let mut out = vec![0.0; ends.len() * d];
        segment_features(&ends, &phi, d, &mut out).unwrap();
        let mut psi = vec![0.0; ends.len() * d];
        segment_psi(&ends, &phi, &phib, d, &mut psi).unwrap();
        let starts = [0usize, 2, 3, 7];
        for k in 0..ends.len() {
            for f in 0..d {
                let direct: f64 = (starts[k]..ends[k] as usize)
                    .map(|t| phi[t * d + f] as f64)
                    .sum();
                let db: f64 = (starts[k]..ends[k] as usize)
                    .map(|t| phib[t * d + f] as f64)
                    .sum();
                assert!((out[k * d + f] as f64 - direct).abs() < 1e-5);
                assert!((psi[k * d + f] as f64 - (direct - db)).abs() < 1e-5);
            }
        }
        for f in 0..d {
            let total: f64 = (0..n).map(|t| phi[t * d + f] as f64).sum();
            let by_seg: f64 = (0..ends.len()).map(|k| out[k * d + f] as f64).sum();
            assert!((total - by_seg).abs() < 1e-5);
        }
    }

    #[test]
    fn bad_input_leaves_output_unchanged() {
        let phi = [1.0f32; 8];
        let mut out = [9.0f32; 4];
        let before = out;
        assert_eq!(
            segment_features(&[2, 4], &phi, 0, &mut out),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            segment_features(&[2, 4], &phi, 3, &mut out),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            segment_features(&[2, 5], &phi, 2, &mut out),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            segment_features(&[2, 2, 4], &phi, 2, &mut out),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            segment_features(&[], &phi, 2, &mut out[..0]),
            Err(Error::Empty)
        );
        assert_eq!(
            segment_features(&[2, 4], &phi, 2, &mut out[..3]),
            Err(Error::DimensionMismatch)
        );
        let mut nan = phi;
        nan[3] = f32::NAN;
        assert_eq!(
            segment_features(&[2, 4], &nan, 2, &mut out),
            Err(Error::NonFinite)
        );
        let big = [3e38f32; 8];
        assert_eq!(
            segment_features(&[2, 4], &big, 2, &mut out),
            Err(Error::NonFinite)
        );
        assert_eq!(
            segment_psi(&[2, 4], &phi, &phi[..6], 2, &mut out),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            segment_psi(&[2, 4], &phi, &nan, 2, &mut out),
            Err(Error::NonFinite)
        );
        assert_eq!(out, before);
    }
}

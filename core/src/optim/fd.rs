//! Central finite-difference gradient checker.
//!
//! Query synthesis (thesis section 5.4) needs the gradient of the acquisition with respect to
//! the controls; it is computed by an adjoint (backpropagation through the car dynamics and
//! the features, research notes section 4.2) and must be checked against finite differences.
//! [`check_gradient`] compares an [`Objective`]'s gradient with central differences
//!
//! - [`Stencil::Central2`]: `(f(x + h eᵢ) − f(x − h eᵢ)) / 2h`, error `O(h²)`;
//! - [`Stencil::Central4`]: `(8[f(x+h) − f(x−h)] − [f(x+2h) − f(x−2h)]) / 12h`, error
//!   `O(h⁴)`,
//!
//! with `h = step · max(1, |xᵢ|)` rounded so that `x ± h` are the points actually evaluated.
//! In `f32` the rounding error of a difference is about `ε·|f| / h` (ε ≈ 1.2e-7), so good
//! steps are about `1e-3` (Central2) and `1e-2` (Central4); expect relative errors of
//! `1e-3`–`1e-4`, not `1e-7`.

use super::lbfgs::Objective;
use crate::{Error, Result};

/// Finite-difference formula of [`check_gradient`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stencil {
    /// Two-point central difference (`2n` evaluations).
    Central2,
    /// Four-point central difference (`4n` evaluations).
    Central4,
}

/// Result of [`check_gradient`]: both gradients and their discrepancy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GradientCheck<const N: usize> {
    analytic: [f32; N],
    numeric: [f32; N],
    n: usize,
    /// `f(x)`.
    pub value: f32,
    /// `maxᵢ |aᵢ − nᵢ|` (units of `f` per unit of `x`).
    pub max_abs_error: f32,
    /// `maxᵢ |aᵢ − nᵢ| / max(|aᵢ|, |nᵢ|, s)` with `s = 1e-2 · maxⱼ max(|aⱼ|, |nⱼ|)`:
    /// components a hundred times smaller than the largest are judged against 1 % of it.
    /// Zero when both gradients are zero.
    pub max_rel_error: f32,
    /// Index of the component with the largest relative error.
    pub worst: usize,
    /// `‖a − n‖₂ / max(‖a‖₂, ‖n‖₂)` (zero when both are zero).
    pub norm_rel_error: f32,
    /// Objective evaluations used (`1 + 2n` or `1 + 4n`).
    pub evaluations: u32,
}

impl<const N: usize> GradientCheck<N> {
    /// The objective's own gradient `a = ∇f(x)`.
    pub fn analytic(&self) -> &[f32] {
        self.analytic.get(..self.n).unwrap_or(&[])
    }
    /// The finite-difference gradient `n`.
    pub fn numeric(&self) -> &[f32] {
        self.numeric.get(..self.n).unwrap_or(&[])
    }
}

/// Compares `objective`'s gradient at `x` with central finite differences (see the module
/// doc). Bounds are ignored: choose `x` at least `2·step·max(1,|xᵢ|)` inside any domain limit.
///
/// # Errors
/// - [`Error::InvalidArgument`]: `x` empty, or `step` not finite and positive;
/// - [`Error::CapacityExceeded`]: `x.len() > N`;
/// - [`Error::NonFinite`]: `x` not finite, or a value or the gradient not finite;
/// - any error the objective returns.
pub fn check_gradient<const N: usize, O: Objective + ?Sized>(
    objective: &mut O,
    x: &[f32],
    step: f32,
    stencil: Stencil,
) -> Result<GradientCheck<N>> {
    let n = x.len();
    if n == 0 || !(step.is_finite() && step > 0.0) {
        return Err(Error::InvalidArgument);
    }
    if n > N {
        return Err(Error::CapacityExceeded);
    }
    crate::error::ensure_finite(x)?;
    let mut analytic_buf = [0.0f32; N];
    let mut numeric_buf = [0.0f32; N];
    let mut scratch_buf = [0.0f32; N];
    let mut xp_buf = [0.0f32; N];
    let (Some(analytic), Some(numeric), Some(scratch), Some(xp)) = (
        analytic_buf.get_mut(..n),
        numeric_buf.get_mut(..n),
        scratch_buf.get_mut(..n),
        xp_buf.get_mut(..n),
    ) else {
        return Err(Error::CapacityExceeded);
    };
    super::lbfgs::copy(xp, x);
    let value = objective.eval(x, analytic)?;
    if !value.is_finite() {
        return Err(Error::NonFinite);
    }
    crate::error::ensure_finite(analytic)?;
    let mut evals = 1u32;
    // f at x with component i replaced by v.
    let mut at = |xp: &mut [f32], i: usize, v: f32, objective: &mut O| -> Result<f32> {
        if let Some(slot) = xp.get_mut(i) {
            *slot = v;
        }
        let f = objective.eval(xp, scratch)?;
        evals += 1;
        if f.is_finite() {
            Ok(f)
        } else {
            Err(Error::NonFinite)
        }
    };
    for (i, (&xi, ni)) in x.iter().zip(numeric.iter_mut()).enumerate() {
        let h_nominal = step * xi.abs().max(1.0);
        // The half-width actually realised by the rounded points.
        let h = ((xi + h_nominal) - (xi - h_nominal)) * 0.5;
        let d1 = at(xp, i, xi + h, objective)? - at(xp, i, xi - h, objective)?;
        *ni = match stencil {
            Stencil::Central2 => d1 / (2.0 * h),
            Stencil::Central4 => {
                let d2 = at(xp, i, xi + 2.0 * h, objective)? - at(xp, i, xi - 2.0 * h, objective)?;
                (8.0 * d1 - d2) / (12.0 * h)
            }
        };
        if let Some(slot) = xp.get_mut(i) {
            *slot = xi;
        }
    }
    let (mut scale, mut max_abs, mut diff2, mut a2, mut n2) =
        (0.0f32, 0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for (&a, &b) in analytic.iter().zip(numeric.iter()) {
        scale = scale.max(a.abs()).max(b.abs());
        let e = (a - b).abs();
        max_abs = max_abs.max(e);
        diff2 += e * e;
        a2 += a * a;
        n2 += b * b;
    }
    let floor = (1e-2 * scale).max(f32::MIN_POSITIVE);
    let (mut max_rel, mut worst) = (0.0f32, 0usize);
    for (i, (&a, &b)) in analytic.iter().zip(numeric.iter()).enumerate() {
        let r = (a - b).abs() / a.abs().max(b.abs()).max(floor);
        if r > max_rel {
            max_rel = r;
            worst = i;
        }
    }
    let denom = libm::sqrtf(a2.max(n2));
    let norm_rel = if denom > 0.0 {
        libm::sqrtf(diff2) / denom
    } else {
        0.0
    };
    Ok(GradientCheck {
        analytic: analytic_buf,
        numeric: numeric_buf,
        n,
        value,
        max_abs_error: max_abs,
        max_rel_error: max_rel,
        worst,
        norm_rel_error: norm_rel,
        evaluations: evals,
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_problems::{rosenbrock, Quadratic};
    use super::*;

    /// `f(x) = Σ sin(x_i) e^{x_{i+1}/2} + x_i²` with its exact gradient.
    fn smooth(x: &[f32], g: &mut [f32]) -> Result<f32> {
        let n = x.len();
        let mut gd = vec![0.0f64; n];
        let mut f = 0.0f64;
        for i in 0..n {
            let a = x[i] as f64;
            f += a * a;
            gd[i] += 2.0 * a;
            if i + 1 < n {
                let b = x[i + 1] as f64;
                f += a.sin() * (b / 2.0).exp();
                gd[i] += a.cos() * (b / 2.0).exp();
                gd[i + 1] += a.sin() * (b / 2.0).exp() / 2.0;
            }
        }
        for (gi, v) in g.iter_mut().zip(&gd) {
            *gi = *v as f32;
        }
        Ok(f as f32)
    }

    #[test]
    fn correct_gradients_pass_with_both_stencils() {
        let x = [0.3f32, -1.1, 2.0, 0.7, -0.4, 1.5];
        let c2 = check_gradient::<8, _>(&mut smooth, &x, 1e-3, Stencil::Central2).unwrap();
        let c4 = check_gradient::<8, _>(&mut smooth, &x, 1e-2, Stencil::Central4).unwrap();
        assert!(c2.max_rel_error < 2e-3, "{c2:?}");
        assert!(c4.max_rel_error < 1e-3, "{c4:?}");
        assert!(c2.norm_rel_error < 1e-3 && c4.norm_rel_error < 5e-4);
        assert_eq!(c2.evaluations, 1 + 2 * 6);
        assert_eq!(c4.evaluations, 1 + 4 * 6);
        assert_eq!(c2.analytic().len(), 6);
        assert_eq!(c2.numeric().len(), 6);
        let mut g = [0.0f32; 6];
        assert_eq!(c2.value, smooth(&x, &mut g).unwrap());
        assert_eq!(c2.analytic(), &g);
        // Rosenbrock and a quadratic: central differences of a quadratic are exact up to
        // rounding.
        let c = check_gradient::<4, _>(
            &mut rosenbrock,
            &[-1.2, 1.0, 0.5, 2.0],
            1e-3,
            Stencil::Central4,
        )
        .unwrap();
        assert!(c.max_rel_error < 1e-3, "{c:?}");
        let mut q = Quadratic::rotated(5, 10.0, 1);
        let c = check_gradient::<5, _>(&mut q, &[0.1, 0.2, 0.3, 0.4, 0.5], 1e-2, Stencil::Central2)
            .unwrap();
        assert!(c.max_rel_error < 1e-3, "{c:?}");
    }

    #[test]
    fn a_wrong_component_is_found() {
        // A plausible adjoint bug: one component with the wrong sign, another scaled by 1.1.
        let mut buggy = |x: &[f32], g: &mut [f32]| {
            let f = smooth(x, g)?;
            g[2] = -g[2];
            g[4] *= 1.1;
            Ok(f)
        };
        let x = [0.3f32, -1.1, 2.0, 0.7, -0.4, 1.5];
        let c = check_gradient::<8, _>(&mut buggy, &x, 1e-3, Stencil::Central2).unwrap();
        assert_eq!(c.worst, 2);
        assert!(c.max_rel_error > 1.5, "{c:?}");
        let mut only_scaled = |x: &[f32], g: &mut [f32]| {
            let f = smooth(x, g)?;
            g[4] *= 1.1;
            Ok(f)
        };
        let c = check_gradient::<8, _>(&mut only_scaled, &x, 1e-3, Stencil::Central2).unwrap();
        assert_eq!(c.worst, 4);
        assert!((c.max_rel_error - 0.1 / 1.1).abs() < 5e-3, "{c:?}");
    }

    #[test]
    fn zero_gradient_reports_zero_error() {
        let mut flat = |_: &[f32], g: &mut [f32]| {
            g.fill(0.0);
            Ok(3.0)
        };
        let c =
            check_gradient::<3, _>(&mut flat, &[1.0, 2.0, 3.0], 1e-3, Stencil::Central4).unwrap();
        assert_eq!(
            (c.max_abs_error, c.max_rel_error, c.norm_rel_error),
            (0.0, 0.0, 0.0)
        );
    }

    #[test]
    fn bad_input_is_rejected() {
        let mut f = smooth;
        assert_eq!(
            check_gradient::<4, _>(&mut f, &[], 1e-3, Stencil::Central2),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            check_gradient::<4, _>(&mut f, &[1.0], 0.0, Stencil::Central2),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            check_gradient::<4, _>(&mut f, &[1.0], f32::NAN, Stencil::Central2),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            check_gradient::<2, _>(&mut f, &[1.0; 3], 1e-3, Stencil::Central2),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(
            check_gradient::<4, _>(&mut f, &[f32::NAN], 1e-3, Stencil::Central2),
            Err(Error::NonFinite)
        );
        let mut nan_near = |x: &[f32], g: &mut [f32]| {
            g.fill(0.0);
            Ok(if x[0] > 1.0 { f32::NAN } else { 0.0 })
        };
        assert_eq!(
            check_gradient::<4, _>(&mut nan_near, &[1.0], 1e-3, Stencil::Central2),
            Err(Error::NonFinite)
        );
    }
}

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
        &self.analytic[..self.n]
    }
    /// The finite-difference gradient `n`.
    pub fn numeric(&self) -> &[f32] {
        &self.numeric[..self.n]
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
    let mut analytic = [0.0f32; N];
    let mut numeric = [0.0f32; N];
    let mut scratch = [0.0f32; N];
    let mut xp = [0.0f32; N];
    xp[..n].copy_from_slice(x);
    let value = objective.eval(x, &mut analytic[..n])?;
    if !value.is_finite() {
        return Err(Error::NonFinite);
    }
    crate::error::ensure_finite(&analytic[..n])?;
    let mut evals = 1u32;
    let mut at = |xp: &mut [f32; N], i: usize, xi: f32, objective: &mut O| -> Result<f32> {
        xp[i] = xi;
        let f = objective.eval(&xp[..n], &mut scratch[..n])?;
        evals += 1;
        if f.is_finite() {
            Ok(f)
        } else {
            Err(Error::NonFinite)
        }
    };
    for i in 0..n {
        let xi = x[i];
        let h_nominal = step * xi.abs().max(1.0);
        // The half-width actually realised by the rounded points.
        let h = ((xi + h_nominal) - (xi - h_nominal)) * 0.5;
        let d1 = at(&mut xp, i, xi + h, objective)? - at(&mut xp, i, xi - h, objective)?;
        numeric[i] = match stencil {
            Stencil::Central2 => d1 / (2.0 * h),
            Stencil::Central4 => {
                let d2 = at(&mut xp, i, xi + 2.0 * h, objective)?
                    - at(&mut xp, i, xi - 2.0 * h, objective)?;
                (8.0 * d1 - d2) / (12.0 * h)
            }
        };
        xp[i] = xi;
    }
    let (mut scale, mut max_abs, mut diff2, mut a2, mut n2) =
        (0.0f32, 0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for i in 0..n {
        scale = scale.max(analytic[i].abs()).max(numeric[i].abs());
        let e = (analytic[i] - numeric[i]).abs();
        max_abs = max_abs.max(e);
        diff2 += e * e;
        a2 += analytic[i] * analytic[i];
        n2 += numeric[i] * numeric[i];
    }
    let floor = (1e-2 * scale).max(f32::MIN_POSITIVE);
    let (mut max_rel, mut worst) = (0.0f32, 0usize);
    for i in 0..n {
        let e = (analytic[i] - numeric[i]).abs();
        let r = e / analytic[i].abs().max(numeric[i].abs()).max(floor);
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
        analytic,
        numeric,
        n,
        value,
        max_abs_error: max_abs,
        max_rel_error: max_rel,
        worst,
        norm_rel_error: norm_rel,
        evaluations: evals,
    })
}

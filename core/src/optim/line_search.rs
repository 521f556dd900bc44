//! Moré–Thuente line search for the strong Wolfe conditions, as a state machine.
//!
//! Written from J. J. Moré and D. J. Thuente, "Line search algorithms with guaranteed
//! sufficient decrease", ACM TOMS 20 (1994) 286–307 (the algorithm of MINPACK-2's
//! `dcsrch`/`dcstep`, which scipy's L-BFGS-B runs). It looks for a step `α > 0` along a
//! descent direction with
//!
//! - sufficient decrease (Armijo): `φ(α) ≤ φ(0) + c₁ α φ'(0)`, and
//! - strong curvature: `|φ'(α)| ≤ c₂ |φ'(0)|`,
//!
//! where `φ(α) = f(x + α d)`. The caller evaluates `φ` and `φ'` ([`MoreThuente::feed`]); the
//! search keeps an interval of uncertainty `[stx, sty]` and proposes the next trial by
//! safeguarded cubic / quadratic interpolation ([`step`]). It is used by
//! [`Lbfgs`](super::Lbfgs) (research notes "segmentation-infogain" section 4.1; thesis section
//! 5.4 synthesises queries with L-BFGS).
//!
//! All work is O(1) per trial; the number of trials is bounded by the caller.

use libm::sqrtf;

/// Relative width of the interval of uncertainty below which the search stops
/// (MINPACK-2's `xtol`). `f32` resolves steps to about 6e-8 relative, so 1e-4 is safe.
pub(crate) const XTOL: f32 = 1e-4;

/// Lower extrapolation factor while no minimiser is bracketed (MINPACK-2 `xtrapl`).
const XTRAPL: f32 = 1.1;
/// Upper extrapolation factor while no minimiser is bracketed (MINPACK-2 `xtrapu`).
const XTRAPU: f32 = 4.0;

/// What the search wants after a trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Next {
    /// Evaluate `φ` at this step next.
    Evaluate(f32),
    /// The trial just fed satisfies the strong Wolfe conditions.
    Converged,
    /// The trial just fed is at the largest allowed step with sufficient decrease and a
    /// still negative slope: accept it (a bound of the box or another step limit is reached).
    AtMaxStep,
    /// The search cannot make progress (rounding, interval narrower than [`XTOL`], or the
    /// smallest step without decrease). The best step so far is [`MoreThuente::best`].
    Stalled,
}

/// State of one Moré–Thuente search.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MoreThuente {
    c1: f32,
    c2: f32,
    stpmin: f32,
    stpmax: f32,
    finit: f32,
    ginit: f32,
    gtest: f32,
    brackt: bool,
    stage1: bool,
    iv: Interval,
    stmin: f32,
    stmax: f32,
    width: f32,
    width1: f32,
}

/// The interval of uncertainty: end points with function values and slopes. `stx` is the
/// best step so far.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Interval {
    stx: f32,
    fx: f32,
    dx: f32,
    sty: f32,
    fy: f32,
    dy: f32,
}

impl MoreThuente {
    /// Starts a search from `φ(0) = f0`, `φ'(0) = g0 < 0`, first trial `stp` in
    /// `[stpmin, stpmax]`, with `0 < c1 < c2 < 1`. The caller guarantees these (checked in
    /// [`Lbfgs::minimize`](super::Lbfgs::minimize)).
    pub(crate) fn new(
        f0: f32,
        g0: f32,
        stp: f32,
        c1: f32,
        c2: f32,
        stpmin: f32,
        stpmax: f32,
    ) -> Self {
        let width = stpmax - stpmin;
        MoreThuente {
            c1,
            c2,
            stpmin,
            stpmax,
            finit: f0,
            ginit: g0,
            gtest: c1 * g0,
            brackt: false,
            stage1: true,
            iv: Interval {
                stx: 0.0,
                fx: f0,
                dx: g0,
                sty: 0.0,
                fy: f0,
                dy: g0,
            },
            stmin: 0.0,
            stmax: stp + XTRAPU * stp,
            width,
            width1: 2.0 * width,
        }
    }

    /// The best step so far and its `φ` value (`0` and `φ(0)` before any decrease).
    pub(crate) fn best(&self) -> (f32, f32) {
        (self.iv.stx, self.iv.fx)
    }

    /// `φ(0) + c₁ α φ'(0)`: the sufficient-decrease threshold at step `α`.
    pub(crate) fn armijo_threshold(&self, stp: f32) -> f32 {
        self.finit + stp * self.gtest
    }

    /// A trial at `stp` gave a non-finite value or slope: treat it as a failed trial. The
    /// largest allowed step becomes the midpoint between the best step and `stp`, which is
    /// the next trial (halving towards the best step; bounded by the caller's trial cap).
    pub(crate) fn reject(&mut self, stp: f32) -> Next {
        let next = self.iv.stx + 0.5 * (stp - self.iv.stx);
        if next.is_nan() || next <= self.stpmin || next >= stp {
            return Next::Stalled;
        }
        self.stpmax = next;
        if self.stmax > next {
            self.stmax = next;
        }
        Next::Evaluate(next)
    }

    /// Feeds `φ(stp) = f` and `φ'(stp) = g` (both finite) and returns what to do next, plus
    /// whether `stp` became the best step ([`MoreThuente::best`]; the caller then keeps that
    /// trial's gradient).
    pub(crate) fn feed(&mut self, stp: f32, f: f32, g: f32) -> (Next, bool) {
        let ftest = self.finit + stp * self.gtest;
        if self.stage1 && f <= ftest && g >= self.c1.min(self.c2) * self.ginit {
            self.stage1 = false;
        }
        // Termination tests, in MINPACK-2's order.
        if f <= ftest && g.abs() <= self.c2 * (-self.ginit) {
            return (Next::Converged, false);
        }
        if stp == self.stpmax && f <= ftest && g <= self.gtest {
            return (Next::AtMaxStep, false);
        }
        if self.brackt && (stp <= self.stmin || stp >= self.stmax) {
            return (Next::Stalled, false);
        }
        if self.brackt && self.stmax - self.stmin <= XTOL * self.stmax {
            return (Next::Stalled, false);
        }
        if stp == self.stpmin && (f > ftest || g >= self.gtest) {
            return (Next::Stalled, false);
        }

        let old_stx = self.iv.stx;
        let mut next;
        if self.stage1 && f <= self.iv.fx && f > ftest {
            // Stage 1 on the modified function ψ(α) = φ(α) − φ(0) − c₁ α φ'(0).
            let gt = self.gtest;
            let mut m = Interval {
                stx: self.iv.stx,
                fx: self.iv.fx - self.iv.stx * gt,
                dx: self.iv.dx - gt,
                sty: self.iv.sty,
                fy: self.iv.fy - self.iv.sty * gt,
                dy: self.iv.dy - gt,
            };
            next = step(
                &mut m,
                stp,
                f - stp * gt,
                g - gt,
                &mut self.brackt,
                self.stmin,
                self.stmax,
            );
            self.iv = Interval {
                stx: m.stx,
                fx: m.fx + m.stx * gt,
                dx: m.dx + gt,
                sty: m.sty,
                fy: m.fy + m.sty * gt,
                dy: m.dy + gt,
            };
        } else {
            next = step(
                &mut self.iv,
                stp,
                f,
                g,
                &mut self.brackt,
                self.stmin,
                self.stmax,
            );
        }
        let moved = self.iv.stx == stp && (old_stx != stp);

        if self.brackt {
            // Bisect if the interval did not shrink enough over two trials.
            if (self.iv.sty - self.iv.stx).abs() >= 0.66 * self.width1 {
                next = self.iv.stx + 0.5 * (self.iv.sty - self.iv.stx);
            }
            self.width1 = self.width;
            self.width = (self.iv.sty - self.iv.stx).abs();
            self.stmin = self.iv.stx.min(self.iv.sty);
            self.stmax = self.iv.stx.max(self.iv.sty);
        } else {
            self.stmin = next + XTRAPL * (next - self.iv.stx);
            self.stmax = next + XTRAPU * (next - self.iv.stx);
        }
        if !next.is_finite() {
            // Interpolation broke down (0/0 in the cubic): bisect or extrapolate plainly.
            next = if self.brackt {
                self.iv.stx + 0.5 * (self.iv.sty - self.iv.stx)
            } else {
                self.iv.stx + XTRAPU * (stp - self.iv.stx)
            };
        }
        next = next.max(self.stpmin).min(self.stpmax);
        if self.brackt
            && (next <= self.stmin
                || next >= self.stmax
                || self.stmax - self.stmin <= XTOL * self.stmax)
        {
            // MINPACK-2 would re-evaluate at stx and stop; the caller keeps stx's gradient.
            return (Next::Stalled, moved);
        }
        if !next.is_finite() || next <= 0.0 {
            return (Next::Stalled, moved);
        }
        (Next::Evaluate(next), moved)
    }
}

/// `√max(0, (θ/s)² − (a/s)(b/s))·s`: the discriminant root of the cubic interpolant, clamped
/// at zero against rounding.
#[inline]
fn cubic_gamma(theta: f32, a: f32, b: f32) -> (f32, f32) {
    let s = theta.abs().max(a.abs()).max(b.abs());
    if s.is_nan() || s <= 0.0 {
        return (0.0, s);
    }
    let disc = (theta / s) * (theta / s) - (a / s) * (b / s);
    (s * sqrtf(disc.max(0.0)), s)
}

/// One safeguarded step of Moré–Thuente (MINPACK-2 `dcstep`): updates the interval `iv` with
/// the trial `(stp, fp, dp)` and returns the next trial step. Four cases by whether the
/// trial value is higher, the slope changes sign, or the slope decreases in magnitude.
fn step(
    iv: &mut Interval,
    stp: f32,
    fp: f32,
    dp: f32,
    brackt: &mut bool,
    stpmin: f32,
    stpmax: f32,
) -> f32 {
    let Interval {
        stx,
        fx,
        dx,
        sty,
        fy,
        dy,
    } = *iv;
    let sgnd = dp * (dx / dx.abs());
    let stpf;
    if fp > fx {
        // Case 1: higher value — the minimiser is bracketed.
        let theta = 3.0 * (fx - fp) / (stp - stx) + dx + dp;
        let (mut gamma, _) = cubic_gamma(theta, dx, dp);
        if stp < stx {
            gamma = -gamma;
        }
        let p = (gamma - dx) + theta;
        let q = ((gamma - dx) + gamma) + dp;
        let stpc = stx + (p / q) * (stp - stx);
        let stpq = stx + ((dx / ((fx - fp) / (stp - stx) + dx)) / 2.0) * (stp - stx);
        stpf = if (stpc - stx).abs() < (stpq - stx).abs() {
            stpc
        } else {
            stpc + (stpq - stpc) / 2.0
        };
        *brackt = true;
    } else if sgnd < 0.0 {
        // Case 2: lower value, slopes of opposite sign — bracketed.
        let theta = 3.0 * (fx - fp) / (stp - stx) + dx + dp;
        let (mut gamma, _) = cubic_gamma(theta, dx, dp);
        if stp > stx {
            gamma = -gamma;
        }
        let p = (gamma - dp) + theta;
        let q = ((gamma - dp) + gamma) + dx;
        let stpc = stp + (p / q) * (stx - stp);
        let stpq = stp + (dp / (dp - dx)) * (stx - stp);
        stpf = if (stpc - stp).abs() > (stpq - stp).abs() {
            stpc
        } else {
            stpq
        };
        *brackt = true;
    } else if dp.abs() < dx.abs() {
        // Case 3: lower value, same slope sign, slope decreasing in magnitude.
        let theta = 3.0 * (fx - fp) / (stp - stx) + dx + dp;
        let (mut gamma, _) = cubic_gamma(theta, dx, dp);
        if stp > stx {
            gamma = -gamma;
        }
        let p = (gamma - dp) + theta;
        let q = (gamma + (dx - dp)) + gamma;
        let r = p / q;
        let stpc = if r < 0.0 && gamma != 0.0 {
            stp + r * (stx - stp)
        } else if stp > stx {
            stpmax
        } else {
            stpmin
        };
        let stpq = stp + (dp / (dp - dx)) * (stx - stp);
        if *brackt {
            let mut s = if (stpc - stp).abs() < (stpq - stp).abs() {
                stpc
            } else {
                stpq
            };
            s = if stp > stx {
                s.min(stp + 0.66 * (sty - stp))
            } else {
                s.max(stp + 0.66 * (sty - stp))
            };
            stpf = s;
        } else {
            let s = if (stpc - stp).abs() > (stpq - stp).abs() {
                stpc
            } else {
                stpq
            };
            stpf = s.min(stpmax).max(stpmin);
        }
    } else {
        // Case 4: lower value, same slope sign, slope not decreasing.
        stpf = if *brackt {
            let theta = 3.0 * (fp - fy) / (sty - stp) + dy + dp;
            let (mut gamma, _) = cubic_gamma(theta, dy, dp);
            if stp > sty {
                gamma = -gamma;
            }
            let p = (gamma - dp) + theta;
            let q = ((gamma - dp) + gamma) + dy;
            stp + (p / q) * (sty - stp)
        } else if stp > stx {
            stpmax
        } else {
            stpmin
        };
    }
    // Update the interval of uncertainty.
    if fp > fx {
        iv.sty = stp;
        iv.fy = fp;
        iv.dy = dp;
    } else {
        if sgnd < 0.0 {
            iv.sty = stx;
            iv.fy = fx;
            iv.dy = dx;
        }
        iv.stx = stp;
        iv.fx = fp;
        iv.dx = dp;
    }
    stpf
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs a search on a scalar function and returns the accepted step, if any.
    fn search(
        phi: impl Fn(f32) -> (f32, f32),
        stp0: f32,
        stpmax: f32,
    ) -> Option<(f32, Next, usize)> {
        let (f0, g0) = phi(0.0);
        let mut mt = MoreThuente::new(f0, g0, stp0, 1e-4, 0.9, 0.0, stpmax);
        let mut stp = stp0;
        for k in 0..40 {
            let (f, g) = phi(stp);
            match mt.feed(stp, f, g).0 {
                Next::Evaluate(s) => stp = s,
                n @ (Next::Converged | Next::AtMaxStep) => return Some((stp, n, k + 1)),
                Next::Stalled => return None,
            }
        }
        None
    }

    #[test]
    fn finds_strong_wolfe_step_on_quadratic_and_quartic() {
        // φ(α) = (α − 3)²: the exact minimiser 3 satisfies the curvature condition; any
        // accepted step must satisfy both conditions, checked here independently.
        for (phi, stp0) in [
            (
                Box::new(|a: f32| ((a - 3.0) * (a - 3.0), 2.0 * (a - 3.0)))
                    as Box<dyn Fn(f32) -> (f32, f32)>,
                1.0,
            ),
            (
                Box::new(|a: f32| ((a - 3.0) * (a - 3.0), 2.0 * (a - 3.0))),
                100.0,
            ),
            (
                Box::new(|a: f32| {
                    (
                        (a - 0.01).powi(4) - a * 1e-3,
                        4.0 * (a - 0.01).powi(3) - 1e-3,
                    )
                }),
                1.0,
            ),
            (
                Box::new(|a: f32| {
                    (
                        -a / (a * a + 2.0),
                        (a * a - 2.0) / ((a * a + 2.0) * (a * a + 2.0)),
                    )
                }),
                1e-3,
            ),
        ] {
            let (f0, g0) = phi(0.0);
            let (stp, kind, trials) = search(&phi, stp0, 1e10).expect("search converges");
            assert_eq!(kind, Next::Converged);
            let (f, g) = phi(stp);
            assert!(f <= f0 + 1e-4 * stp * g0, "Armijo at {stp}");
            assert!(g.abs() <= 0.9 * g0.abs(), "curvature at {stp}");
            assert!(trials < 20);
        }
    }

    #[test]
    fn stops_at_max_step_while_descending() {
        // φ(α) = −α: always descending, the step limit 2 is accepted as AtMaxStep.
        let (stp, kind, _) = search(|a| (-a, -1.0), 1.0, 2.0).expect("accepted");
        assert_eq!(kind, Next::AtMaxStep);
        assert_eq!(stp, 2.0);
    }

    #[test]
    fn reject_halves_towards_best_step() {
        let mut mt = MoreThuente::new(1.0, -1.0, 1.0, 1e-4, 0.9, 0.0, 10.0);
        assert_eq!(mt.reject(1.0), Next::Evaluate(0.5));
        assert_eq!(mt.best(), (0.0, 1.0));
        // A step that cannot shrink further stalls.
        let mut mt = MoreThuente::new(1.0, -1.0, 0.0, 1e-4, 0.9, 0.0, 10.0);
        assert_eq!(mt.reject(0.0), Next::Stalled);
    }

    #[test]
    fn step_cases_follow_the_paper() {
        // Case 1 (higher value): the new step lies strictly inside (stx, stp), bracketed.
        let mut iv = Interval {
            stx: 0.0,
            fx: 0.0,
            dx: -1.0,
            sty: 0.0,
            fy: 0.0,
            dy: -1.0,
        };
        let mut br = false;
        let s = step(&mut iv, 2.0, 1.0, 2.0, &mut br, 0.0, 100.0);
        assert!(br && s > 0.0 && s < 2.0, "{s}");
        assert_eq!((iv.stx, iv.sty), (0.0, 2.0));
        // Case 2 (lower value, slope sign change): minimiser of the cubic through
        // φ = (α−1)² data is exactly 1.
        let mut iv = Interval {
            stx: 0.0,
            fx: 1.0,
            dx: -2.0,
            sty: 0.0,
            fy: 1.0,
            dy: -2.0,
        };
        let mut br = false;
        let s = step(&mut iv, 1.5, 0.25, 1.0, &mut br, 0.0, 100.0);
        assert!(br);
        assert!((s - 1.0).abs() < 1e-5, "{s}");
        // Case 4 unbracketed, still descending steeply: extrapolate to stpmax.
        let mut iv = Interval {
            stx: 0.0,
            fx: 0.0,
            dx: -1.0,
            sty: 0.0,
            fy: 0.0,
            dy: -1.0,
        };
        let mut br = false;
        let s = step(&mut iv, 1.0, -2.0, -3.0, &mut br, 0.0, 7.0);
        assert!(!br);
        assert_eq!(s, 7.0);
        assert_eq!(iv.stx, 1.0);
    }
}

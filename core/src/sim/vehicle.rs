//! The kinematic bicycle of ConSim's cars (thesis section 3.1; highway-env's `Vehicle.step`).
//!
//! State `x = [x, y, θ, v]` (m, m, rad, m/s), action `u = [δ, a]` (steering angle in rad,
//! acceleration in m/s²). The reference point is the centre of the car and the rear and front
//! axles are each `L/2` from it, so the slip angle is `β = atan(½ tan δ)`.
//!
//! One step of length `dt`, **update order** (explicit Euler, as highway-env):
//! 1. clamp the action: `δ ∈ [−δ_max, δ_max]`, `a ∈ [−a_max, a_max]`;
//! 2. position with the old heading and speed: `x += v cos(θ+β) dt`, `y += v sin(θ+β) dt`;
//! 3. heading with the old speed: `θ += v sin(β) / (L/2) · dt` (never wrapped, so the heading
//!    is a continuous function of time; every consumer uses `cos`/`sin` of it);
//! 4. speed: `v = clamp(v + a dt, 0, v_max)` (cars do not reverse).
//!
//! [`step`] and its Jacobian [`step_jacobian`] are small pure functions so that an adjoint
//! (query synthesis, DESIGN.md section 5, `query/`) can be written through them.

use crate::math::trig::{cos, sincos};
use crate::{Error, Result};
use libm::{atanf, sqrtf, tanf};

/// Number of state components `[x, y, θ, v]`.
pub const STATE_DIM: usize = 4;
/// Number of action components `[δ, a]`.
pub const ACTION_DIM: usize = 2;

/// The state of a car: centre position (m), heading (rad, counter-clockwise from +x, not
/// wrapped) and speed along the heading (m/s).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct State {
    /// Centre position along the world x axis (m).
    pub x: f32,
    /// Centre position along the world y axis (m).
    pub y: f32,
    /// Heading (rad), counter-clockwise from +x. Not wrapped.
    pub heading: f32,
    /// Speed (m/s), ≥ 0 after any [`step`].
    pub speed: f32,
}

impl State {
    /// A state from its four components (m, m, rad, m/s).
    pub const fn new(x: f32, y: f32, heading: f32, speed: f32) -> State {
        State {
            x,
            y,
            heading,
            speed,
        }
    }

    /// `[x, y, θ, v]`.
    pub const fn to_array(self) -> [f32; STATE_DIM] {
        [self.x, self.y, self.heading, self.speed]
    }

    /// From `[x, y, θ, v]`.
    pub const fn from_array(a: [f32; STATE_DIM]) -> State {
        State::new(a[0], a[1], a[2], a[3])
    }

    /// From the first four values of `s`.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `s` has fewer than 4 values, [`Error::NonFinite`] if one
    /// of them is NaN or infinite.
    pub fn from_slice(s: &[f32]) -> Result<State> {
        match s {
            [x, y, h, v, ..] => {
                let st = State::new(*x, *y, *h, *v);
                st.validate()?;
                Ok(st)
            }
            _ => Err(Error::BufferTooSmall),
        }
    }

    /// [`Error::NonFinite`] unless every component is finite.
    pub fn validate(&self) -> Result<()> {
        crate::error::ensure_finite(&self.to_array())
    }

    /// Centre position `[x, y]` (m).
    pub const fn position(&self) -> [f32; 2] {
        [self.x, self.y]
    }
}

/// A control input: steering angle `δ` (rad, positive turns left) and acceleration `a`
/// (m/s²). Out-of-range values are clamped by [`step`]; NaN and infinities are rejected by
/// [`Action::validate`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Action {
    /// Steering angle δ (rad), clamped to `[−δ_max, δ_max]`.
    pub steer: f32,
    /// Longitudinal acceleration a (m/s²), clamped to `[−a_max, a_max]`.
    pub accel: f32,
}

impl Action {
    /// An action from steering angle (rad) and acceleration (m/s²).
    pub const fn new(steer: f32, accel: f32) -> Action {
        Action { steer, accel }
    }

    /// `[δ, a]`.
    pub const fn to_array(self) -> [f32; ACTION_DIM] {
        [self.steer, self.accel]
    }

    /// From the first two values of `s`.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `s` has fewer than 2 values, [`Error::NonFinite`] if one
    /// of them is NaN or infinite.
    pub fn from_slice(s: &[f32]) -> Result<Action> {
        match s {
            [d, a, ..] => {
                let u = Action::new(*d, *a);
                u.validate()?;
                Ok(u)
            }
            _ => Err(Error::BufferTooSmall),
        }
    }

    /// [`Error::NonFinite`] unless both components are finite.
    pub fn validate(&self) -> Result<()> {
        crate::error::ensure_finite(&self.to_array())
    }
}

/// Physical constants of a car and of the time step (highway-env's values by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleParams {
    /// Car length L (m); the axles are L/2 from the centre. Default 5 m.
    pub length: f32,
    /// Car width (m), used by collision boxes. Default 2 m.
    pub width: f32,
    /// Time step dt (s). Default 0.1 s (10 Hz, the thesis' control rate).
    pub dt: f32,
    /// Steering bound δ_max (rad). Default π/4.
    pub max_steer: f32,
    /// Acceleration bound a_max (m/s²). Default 5 m/s².
    pub max_accel: f32,
    /// Speed bound v_max (m/s). Default 40 m/s (highway-env's clamp).
    pub max_speed: f32,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams::DEFAULT
    }
}

impl VehicleParams {
    /// highway-env's car: 5 m × 2 m, δ ∈ [−π/4, π/4], a ∈ [−5, 5] m/s², v ≤ 40 m/s, dt 0.1 s.
    pub const DEFAULT: VehicleParams = VehicleParams {
        length: 5.0,
        width: 2.0,
        dt: 0.1,
        max_steer: core::f32::consts::FRAC_PI_4,
        max_accel: 5.0,
        max_speed: 40.0,
    };

    /// [`Error::InvalidArgument`] unless length, width, dt, bounds are finite and positive,
    /// `dt ≤ 1 s` and `max_steer < π/2`.
    pub fn validate(&self) -> Result<()> {
        let all = [
            self.length,
            self.width,
            self.dt,
            self.max_steer,
            self.max_accel,
            self.max_speed,
        ];
        if all.iter().all(|v| v.is_finite() && *v > 0.0)
            && self.dt <= 1.0
            && self.max_steer < core::f32::consts::FRAC_PI_2
        {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }

    /// The action clamped to the bounds (step 1 of the update order).
    #[inline]
    pub fn clamp(&self, u: &Action) -> Action {
        Action::new(
            crate::math::clamp_to(u.steer, -self.max_steer, self.max_steer),
            crate::math::clamp_to(u.accel, -self.max_accel, self.max_accel),
        )
    }
}

/// Slip angle `β = atan(½ tan δ)` (rad) of a steering angle `δ` (rad), |δ| < π/2.
#[inline]
pub fn slip_angle(steer: f32) -> f32 {
    atanf(0.5 * tanf(steer))
}

/// One step of the kinematic bicycle, in the update order of the module documentation
/// (`cos(θ+β)` and `sin(θ+β)` by the angle-sum formulas). Pure: the result depends only on the arguments. Inputs are not checked (the caller
/// validates; NaN in gives NaN out).
#[inline]
pub fn step(p: &VehicleParams, s: &State, u: &Action) -> State {
    step_with(p, s, &SlipTerms::new(p, u))
}

/// The action-only part of [`step`]: the clamped action and the slip angle's `cos β`,
/// `sin β` (computed without trigonometry of β). Constant while the action is, so a caller
/// stepping many times with one action (piecewise-constant controls) computes it once;
/// [`step_with`] then gives bit-for-bit the result of [`step`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlipTerms {
    /// The action clamped to the bounds (step 1 of the update order).
    pub action: Action,
    /// `t = ½ tan δ` of the clamped steering angle (`β = atan t`).
    pub half_tan: f32,
    /// `cos β = 1/√(1+t²)`.
    pub cos_slip: f32,
    /// `sin β = t cos β`.
    pub sin_slip: f32,
}

impl SlipTerms {
    /// The terms of action `u` under the bounds of `p`.
    #[inline]
    pub fn new(p: &VehicleParams, u: &Action) -> SlipTerms {
        let u = p.clamp(u);
        // β = atan(t) with t = ½ tan δ: cos β = 1/√(1+t²), sin β = t cos β (no atan/sin/cos of β).
        let t = 0.5 * tanf(u.steer);
        let cb = 1.0 / sqrtf(1.0 + t * t);
        SlipTerms {
            action: u,
            half_tan: t,
            cos_slip: cb,
            sin_slip: t * cb,
        }
    }
}

/// [`step`] with the action's [`SlipTerms`] precomputed (bit-identical to [`step`] with the
/// action the terms were made from).
#[inline]
pub fn step_with(p: &VehicleParams, s: &State, terms: &SlipTerms) -> State {
    step_parts(p, s, terms, sincos(s.heading)).0
}

/// [`step`] given its heading's `(sin θ, cos θ)` (the same operations as [`step`]).
#[inline]
fn step_parts(
    p: &VehicleParams,
    s: &State,
    terms: &SlipTerms,
    (sh, ch): (f32, f32),
) -> (State, f32, f32) {
    let (cb, sb) = (terms.cos_slip, terms.sin_slip);
    let vdt = s.speed * p.dt;
    let next = State {
        x: s.x + vdt * (ch * cb - sh * sb),
        y: s.y + vdt * (sh * cb + ch * sb),
        heading: s.heading + vdt * sb / (0.5 * p.length),
        speed: crate::math::clamp_to(s.speed + terms.action.accel * p.dt, 0.0, p.max_speed),
    };
    (next, sh, ch)
}

/// The non-trivial entries of the Jacobians of [`step`] at `(x_t, u_t)` as the step is
/// evaluated (angle-sum form, `s_d = sin θ cos β + cos θ sin β`, `c_d = cos θ cos β − sin θ
/// sin β`): `∂x'/∂x = [[1, 0, dx_dheading, dx_dspeed], [0, 1, dy_dheading, dy_dspeed],
/// [0, 0, 1, dheading_dspeed], [0, 0, 0, dspeed_dspeed]]` and `∂x'/∂u = [[dx_dheading·
/// dslip, 0], [dy_dheading·dslip, 0], [dheading_dsteer, 0], [0, dspeed_daccel]]` with
/// `dslip = dβ/dδ = ½(1+4t²) cos²β` (0 where δ is clamped). The same values as
/// [`step_jacobian`] up to rounding, without its trigonometry.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StepJacobian {
    /// `∂x'/∂θ = −v dt s_d` (m/rad).
    pub dx_dheading: f32,
    /// `∂x'/∂v = dt c_d` (s).
    pub dx_dspeed: f32,
    /// `∂y'/∂θ = v dt c_d` (m/rad).
    pub dy_dheading: f32,
    /// `∂y'/∂v = dt s_d` (s).
    pub dy_dspeed: f32,
    /// `∂θ'/∂v = dt sin β / (L/2)` (rad·s/m).
    pub dheading_dspeed: f32,
    /// `∂v'/∂v`: 1 inside the speed bounds, else 0.
    pub dspeed_dspeed: f32,
    /// `dβ/dδ` (0 where the steering is clamped).
    pub dslip: f32,
    /// `∂θ'/∂δ = v dt cos β dβ/dδ / (L/2)` (1/m·m = rad/rad).
    pub dheading_dsteer: f32,
    /// `∂v'/∂a = dt` inside the speed and acceleration bounds, else 0 (s).
    pub dspeed_daccel: f32,
}

/// [`step_with`] (bit-identical next state) and the [`StepJacobian`] at `(s, u)`, where `u`
/// is the action `terms` were made from (`u` itself is needed for the clamping tests).
#[inline]
pub fn step_with_jacobian(
    p: &VehicleParams,
    s: &State,
    u: &Action,
    terms: &SlipTerms,
) -> (State, StepJacobian) {
    step_with_jacobian_at(p, s, u, terms, sincos(s.heading))
}

/// [`step_with_jacobian`] given `heading = sincos(s.heading)` (bit-identical when it is; a
/// rollout has it from the features of the state it steps from, and saves one of its three
/// `sincos` per step).
#[inline]
pub fn step_with_jacobian_at(
    p: &VehicleParams,
    s: &State,
    u: &Action,
    terms: &SlipTerms,
    heading: (f32, f32),
) -> (State, StepJacobian) {
    let (next, sh, ch) = step_parts(p, s, terms, heading);
    let (cb, sb, t) = (terms.cos_slip, terms.sin_slip, terms.half_tan);
    let steer_free = u.steer.abs() <= p.max_steer;
    let accel_free = u.accel.abs() <= p.max_accel;
    let dt = p.dt;
    let vdt = s.speed * dt;
    let half = 0.5 * p.length;
    let sd = sh * cb + ch * sb;
    let cd = ch * cb - sh * sb;
    let v_new = s.speed + terms.action.accel * dt;
    let speed_free = v_new > 0.0 && v_new < p.max_speed;
    let dslip = if steer_free {
        0.5 * (1.0 + 4.0 * t * t) * cb * cb
    } else {
        0.0
    };
    let jac = StepJacobian {
        dx_dheading: -vdt * sd,
        dx_dspeed: dt * cd,
        dy_dheading: vdt * cd,
        dy_dspeed: dt * sd,
        dheading_dspeed: dt * sb / half,
        dspeed_dspeed: if speed_free { 1.0 } else { 0.0 },
        dslip,
        dheading_dsteer: vdt * cb * dslip / half,
        dspeed_daccel: if speed_free && accel_free { dt } else { 0.0 },
    };
    (next, jac)
}

/// Jacobians of [`step`]: `∂x'/∂x` (4 × 4, row-major, row = output component) and `∂x'/∂u`
/// (4 × 2, columns δ then a). Where the action or the speed is clamped the derivative of the
/// clamped quantity is 0 (the one-sided derivative inside the bound is used at the bound
/// itself). Checked against central finite differences in the tests.
pub fn step_jacobian(
    p: &VehicleParams,
    s: &State,
    u: &Action,
) -> (
    [[f32; STATE_DIM]; STATE_DIM],
    [[f32; ACTION_DIM]; STATE_DIM],
) {
    let steer_free = u.steer.abs() <= p.max_steer;
    let accel_free = u.accel.abs() <= p.max_accel;
    let uc = p.clamp(u);
    let beta = slip_angle(uc.steer);
    let (sb, cb) = sincos(beta);
    let cd = cos(uc.steer);
    // dβ/dδ = ½ sec²δ / (1 + ¼ tan²δ) = 2 / (1 + 3 cos²δ).
    let dbeta = if steer_free {
        2.0 / (1.0 + 3.0 * cd * cd)
    } else {
        0.0
    };
    let dir = s.heading + beta;
    let (sd, cdir) = sincos(dir);
    let dt = p.dt;
    let v = s.speed;
    let half = 0.5 * p.length;
    let v_new = s.speed + uc.accel * dt;
    let speed_free = v_new > 0.0 && v_new < p.max_speed;
    let dv_dv = if speed_free { 1.0 } else { 0.0 };
    let dv_da = if speed_free && accel_free { dt } else { 0.0 };
    let jx = [
        [1.0, 0.0, -v * sd * dt, cdir * dt],
        [0.0, 1.0, v * cdir * dt, sd * dt],
        [0.0, 0.0, 1.0, sb / half * dt],
        [0.0, 0.0, 0.0, dv_dv],
    ];
    let ju = [
        [-v * sd * dt * dbeta, 0.0],
        [v * cdir * dt * dbeta, 0.0],
        [v * cb * dbeta / half * dt, 0.0],
        [0.0, dv_da],
    ];
    (jx, ju)
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: VehicleParams = VehicleParams::DEFAULT;

    #[test]
    fn straight_line_is_exact() {
        let mut s = State::new(1.0, 2.0, 0.0, 10.0);
        for _ in 0..100 {
            s = step(&P, &s, &Action::new(0.0, 0.0));
        }
        assert!((s.x - 101.0).abs() < 1e-3, "{s:?}");
        assert_eq!(s.y, 2.0);
        assert_eq!(s.heading, 0.0);
        assert_eq!(s.speed, 10.0);
    }

    #[test]
    fn braking_distance_matches_discrete_closed_form() {
        // v_k = 20 − 0.5 k; the car moves v_k·dt before each speed update, 40 steps to stop:
        // Σ_{k<40} 0.1 (20 − 0.5 k) = 41 m (continuous v²/2a = 40 m).
        let mut s = State::new(0.0, 0.0, 0.0, 20.0);
        for _ in 0..60 {
            s = step(&P, &s, &Action::new(0.0, -5.0));
        }
        assert_eq!(s.speed, 0.0);
        assert!((s.x - 41.0).abs() < 1e-3, "{}", s.x);
        let cont = 20.0f32 * 20.0 / (2.0 * 5.0);
        assert!((s.x - cont).abs() <= 20.0 * P.dt / 2.0 + 1e-3);
    }

    #[test]
    fn constant_steering_traces_a_circle() {
        // The Euler polygon has equal sides v·dt and equal turns ω·dt: its vertices lie on a
        // circle of radius v dt / (2 sin(ω dt / 2)); continuous radius (L/2)/sin β.
        let delta = 0.3f32;
        let v = 8.0f32;
        let beta = (0.5 * (delta as f64).tan()).atan();
        let omega = v as f64 * beta.sin() / 2.5;
        let r_disc = v as f64 * 0.1 / (2.0 * (omega * 0.1 / 2.0).sin());
        let r_cont = 2.5 / beta.sin();
        assert!((r_disc - r_cont).abs() / r_cont < 0.01);
        let mut s = State::new(0.0, 0.0, 0.0, v);
        let mut pts = vec![(0.0f64, 0.0f64)];
        for _ in 0..200 {
            s = step(&P, &s, &Action::new(delta, 0.0));
            pts.push((s.x as f64, s.y as f64));
        }
        // Centre: the first chord's direction is β; the centre is at distance r_disc,
        // perpendicular to the first chord's midpoint.
        let half_chord = v as f64 * 0.1 / 2.0;
        let h = (r_disc * r_disc - half_chord * half_chord).sqrt();
        let (mx, my) = (half_chord * beta.cos(), half_chord * beta.sin());
        let (cx, cy) = (mx - h * beta.sin(), my + h * beta.cos());
        for (x, y) in pts {
            let r = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
            assert!((r - r_disc).abs() < 2e-3, "r {r} vs {r_disc}");
        }
        assert!((s.heading as f64 - 200.0 * omega * 0.1).abs() < 1e-3);
    }

    #[test]
    fn bounds_hold() {
        let mut s = State::new(0.0, 0.0, 0.0, 39.0);
        let big = Action::new(10.0, 100.0);
        let n = step(&P, &s, &big);
        assert_eq!(n, step(&P, &s, &Action::new(P.max_steer, P.max_accel)));
        assert_eq!(n.speed, 39.5);
        for _ in 0..20 {
            s = step(&P, &s, &big);
            assert!(s.speed <= P.max_speed);
        }
        assert_eq!(s.speed, P.max_speed);
        for _ in 0..200 {
            s = step(&P, &s, &Action::new(-10.0, -100.0));
            assert!(s.speed >= 0.0);
        }
        assert_eq!(s.speed, 0.0);
        // Heading rate bound: |θ̇| ≤ v sin(β_max)/(L/2).
        let s0 = State::new(0.0, 0.0, 0.0, 10.0);
        let s1 = step(&P, &s0, &Action::new(5.0, 0.0));
        let bmax = (0.5f32 * P.max_steer.tan()).atan();
        assert!((s1.heading - 10.0 * bmax.sin() / 2.5 * 0.1).abs() < 1e-6);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let states = [
            State::new(1.0, -2.0, 0.4, 7.0),
            State::new(-3.0, 5.0, -2.9, 15.0),
            State::new(0.0, 0.0, 3.5, 1.0),
        ];
        let actions = [
            Action::new(0.2, 1.0),
            Action::new(-0.5, -2.0),
            Action::new(0.7, 3.0),
        ];
        for s in &states {
            for u in &actions {
                let (jx, ju) = step_jacobian(&P, s, u);
                let h = 1e-3f64;
                // f64 reference of the same map, independent of the f32 code path.
                let f = |x: [f64; 4], d: f64, a: f64| -> [f64; 4] {
                    let b = (0.5 * d.tan()).atan();
                    let v = x[3];
                    [
                        x[0] + v * (x[2] + b).cos() * 0.1,
                        x[1] + v * (x[2] + b).sin() * 0.1,
                        x[2] + v * b.sin() / 2.5 * 0.1,
                        (v + a * 0.1).clamp(0.0, 40.0),
                    ]
                };
                let x0 = s.to_array().map(|v| v as f64);
                let (d0, a0) = (u.steer as f64, u.accel as f64);
                let base = f(x0, d0, a0);
                let n32 = step(&P, s, u).to_array();
                for i in 0..4 {
                    assert!((base[i] - n32[i] as f64).abs() < 1e-4);
                }
                for j in 0..4 {
                    let (mut xp, mut xm) = (x0, x0);
                    xp[j] += h;
                    xm[j] -= h;
                    let (fp, fm) = (f(xp, d0, a0), f(xm, d0, a0));
                    for i in 0..4 {
                        let fd = (fp[i] - fm[i]) / (2.0 * h);
                        assert!(
                            (fd - jx[i][j] as f64).abs() < 1e-4,
                            "dx {i}{j} {fd} {}",
                            jx[i][j]
                        );
                    }
                }
                for (j, (dd, da)) in [(h, 0.0), (0.0, h)].iter().enumerate() {
                    let (fp, fm) = (f(x0, d0 + dd, a0 + da), f(x0, d0 - dd, a0 - da));
                    for i in 0..4 {
                        let fd = (fp[i] - fm[i]) / (2.0 * h);
                        assert!(
                            (fd - ju[i][j] as f64).abs() < 1e-4,
                            "du {i}{j} {fd} {}",
                            ju[i][j]
                        );
                    }
                }
            }
        }
        // Clamped inputs have zero derivative.
        let (_, ju) = step_jacobian(&P, &states[0], &Action::new(2.0, 9.0));
        for row in ju {
            assert_eq!(row, [0.0, 0.0]);
        }
    }

    #[test]
    fn step_with_jacobian_is_step_and_matches_step_jacobian() {
        let mut rng = crate::rng::Rng::stream(5, crate::rng::StreamId::USER_DEFINED);
        for i in 0..2000 {
            let s = State::new(
                rng.uniform_in(-50.0, 50.0),
                rng.uniform_in(-10.0, 10.0),
                rng.uniform_in(-7.0, 7.0),
                // Includes the speed bounds (0 and v_max reached or left by the step).
                rng.uniform_in(-0.2, 40.2).clamp(0.0, 40.0),
            );
            // Includes clamped actions.
            let u = Action::new(rng.uniform_in(-1.0, 1.0), rng.uniform_in(-6.0, 6.0));
            let terms = SlipTerms::new(&P, &u);
            let (next, j) = step_with_jacobian(&P, &s, &u, &terms);
            let want = step(&P, &s, &u);
            assert_eq!(
                next.to_array().map(f32::to_bits),
                want.to_array().map(f32::to_bits)
            );
            assert_eq!(step_with(&P, &s, &terms), want, "{i}");
            let (jx, ju) = step_jacobian(&P, &s, &u);
            let got_x = [
                [1.0, 0.0, j.dx_dheading, j.dx_dspeed],
                [0.0, 1.0, j.dy_dheading, j.dy_dspeed],
                [0.0, 0.0, 1.0, j.dheading_dspeed],
                [0.0, 0.0, 0.0, j.dspeed_dspeed],
            ];
            let got_u = [
                [j.dx_dheading * j.dslip, 0.0],
                [j.dy_dheading * j.dslip, 0.0],
                [j.dheading_dsteer, 0.0],
                [0.0, j.dspeed_daccel],
            ];
            for (a, b) in got_x.iter().flatten().zip(jx.iter().flatten()) {
                assert!(
                    (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                    "{i}: {got_x:?} {jx:?}"
                );
            }
            for (a, b) in got_u.iter().flatten().zip(ju.iter().flatten()) {
                assert!(
                    (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                    "{i}: {got_u:?} {ju:?}"
                );
            }
        }
    }

    #[test]
    fn slices_are_checked() {
        assert_eq!(
            State::from_slice(&[1.0, 2.0, 3.0]),
            Err(Error::BufferTooSmall)
        );
        assert_eq!(
            State::from_slice(&[1.0, 2.0, f32::NAN, 0.0]),
            Err(Error::NonFinite)
        );
        assert_eq!(
            Action::from_slice(&[f32::INFINITY, 0.0]),
            Err(Error::NonFinite)
        );
        assert_eq!(Action::from_slice(&[0.1]), Err(Error::BufferTooSmall));
        assert_eq!(Action::from_slice(&[0.1, 2.0]), Ok(Action::new(0.1, 2.0)));
        assert!(VehicleParams::DEFAULT.validate().is_ok());
        let mut p = P;
        p.dt = 0.0;
        assert_eq!(p.validate(), Err(Error::InvalidArgument));
    }
}

//! Forward rollout and reverse-mode (adjoint) pass of one synthesised trajectory (thesis
//! section 5.4; research notes section 4.2): piecewise-constant controls drive the kinematic
//! bicycle ([`crate::sim::vehicle::step`]) from a start state, the per-step features are
//! `φ_t = φ(x_{t+1}, npc_{t+1})` (the trajectory convention of [`crate::sim::trajectory`]),
//! and the gradient of an objective `J` that depends on the trajectory through `Σ_t c_t·φ_t`
//! (per-step feature weights `c_t = ∂J/∂φ_t`, e.g. `±∂J/∂ψ`) is propagated back:
//!
//! `λ_H = 0`; for `t = H−1 … 0`: `λ ← λ + (∂φ_t/∂x_{t+1})ᵀ c_t`,
//! `∂J/∂u_{k(t)} += (∂x_{t+1}/∂u_t)ᵀ λ`, `λ ← (∂x_{t+1}/∂x_t)ᵀ λ`; finally `∂J/∂x_0 = λ`,
//!
//! with the Jacobians of [`crate::sim::vehicle::step_jacobian`] and
//! [`crate::features::Features::gradient`]. Step `t` uses control interval
//! `k(t) = ⌊t·K/H⌋` of `K` intervals. Bounded: `H` steps each way.

use crate::features::{Features, FEATURES};
use crate::sim::vehicle::{step, step_jacobian, Action, State, ACTION_DIM, STATE_DIM};
use crate::sim::VehicleParams;
use crate::{Error, Result};

/// Floats of per-step storage of one trajectory: state after the step (4), φ (5) and
/// `∂φ/∂x` (20).
pub const STEP_FLOATS: usize = STATE_DIM + FEATURES + FEATURES * STATE_DIM;

/// Control interval `⌊t·K/H⌋` of step `t` (`K ≥ 1` intervals over `H ≥ K` steps).
#[inline]
pub fn interval_of(t: usize, horizon: usize, intervals: usize) -> usize {
    (t * intervals) / horizon.max(1)
}

/// The control of interval `k` from the `2K` control values `[δ_0, a_0, δ_1, a_1, …]`.
#[inline]
pub(crate) fn control(controls: &[f32], k: usize) -> Action {
    match controls.get(ACTION_DIM * k..ACTION_DIM * k + ACTION_DIM) {
        Some([d, a]) => Action::new(*d, *a),
        _ => Action::default(),
    }
}

/// Forward pass: simulates `horizon = steps.len() / STEP_FLOATS` steps from `start` with the
/// piecewise-constant `controls` (`2K` values) against the fixed NPC states `npc` (`4H`,
/// the NPC after each step), writing per step `[x_{t+1} (4), φ_t (5), ∂φ_t/∂x_{t+1} (20)]`
/// to `steps`, and returns `Φ = Σ_t φ_t` (eq. 5.3).
///
/// # Errors
/// [`Error::NonFinite`] if a state or feature becomes non-finite; [`Error::BufferTooSmall`]
/// if `npc` is shorter than `4H`.
pub fn rollout(
    p: &VehicleParams,
    features: &Features,
    start: &State,
    controls: &[f32],
    intervals: usize,
    npc: &[f32],
    steps: &mut [f32],
) -> Result<[f32; FEATURES]> {
    let h = steps.len() / STEP_FLOATS;
    if npc.len() < STATE_DIM * h {
        return Err(Error::BufferTooSmall);
    }
    let mut s = *start;
    let mut total = [0.0f32; FEATURES];
    for (t, (out, q)) in steps
        .chunks_exact_mut(STEP_FLOATS)
        .zip(npc.chunks_exact(STATE_DIM))
        .enumerate()
    {
        let u = control(controls, interval_of(t, h, intervals));
        s = step(p, &s, &u);
        let npc_s = State::from_slice(q)?;
        let (phi, jac) = features.gradient(&s, &u, &npc_s)?;
        let (xs, rest) = out
            .split_at_mut_checked(STATE_DIM)
            .ok_or(Error::BufferTooSmall)?;
        let (ph, jc) = rest
            .split_at_mut_checked(FEATURES)
            .ok_or(Error::BufferTooSmall)?;
        for (o, v) in xs.iter_mut().zip(s.to_array()) {
            *o = v;
        }
        for ((o, v), tot) in ph.iter_mut().zip(phi).zip(total.iter_mut()) {
            *o = v;
            *tot += v;
        }
        for (o, v) in jc.iter_mut().zip(jac.iter().flatten()) {
            *o = *v;
        }
    }
    if total.iter().all(|v| v.is_finite()) {
        Ok(total)
    } else {
        Err(Error::NonFinite)
    }
}

/// Reverse pass (module documentation) over the `steps` written by [`rollout`] from `start`
/// with `controls`: with per-step feature weights `weight(t) = ∂J/∂φ_t`, **adds**
/// `∂J/∂controls` to `grad_controls` (`2K` values) and returns `∂J/∂x_0`.
pub fn backpropagate<F: Fn(usize) -> [f32; FEATURES]>(
    p: &VehicleParams,
    start: &State,
    controls: &[f32],
    intervals: usize,
    steps: &[f32],
    weight: F,
    grad_controls: &mut [f32],
) -> [f32; STATE_DIM] {
    let h = steps.len() / STEP_FLOATS;
    let mut lam = [0.0f32; STATE_DIM];
    let state_at = |t: usize| -> State {
        // State x_t: the start for t = 0, else the state after step t − 1.
        if t == 0 {
            return *start;
        }
        match steps.get((t - 1) * STEP_FLOATS..(t - 1) * STEP_FLOATS + STATE_DIM) {
            Some(s) => State::new(
                s.first().copied().unwrap_or(0.0),
                s.get(1).copied().unwrap_or(0.0),
                s.get(2).copied().unwrap_or(0.0),
                s.get(3).copied().unwrap_or(0.0),
            ),
            None => *start,
        }
    };
    for (t, rec) in steps.chunks_exact(STEP_FLOATS).enumerate().rev() {
        let c = weight(t);
        let jac = rec.get(STATE_DIM + FEATURES..).unwrap_or(&[]);
        // λ += (∂φ/∂x)ᵀ c.
        for (row, &ci) in jac.chunks_exact(STATE_DIM).zip(c.iter()) {
            for (l, &j) in lam.iter_mut().zip(row) {
                *l += ci * j;
            }
        }
        let k = interval_of(t, h, intervals);
        let u = control(controls, k);
        let (jx, ju) = step_jacobian(p, &state_at(t), &u);
        if let Some(g) = grad_controls.get_mut(ACTION_DIM * k..ACTION_DIM * k + ACTION_DIM) {
            for (row, &l) in ju.iter().zip(lam.iter()) {
                for (gj, &v) in g.iter_mut().zip(row) {
                    *gj += v * l;
                }
            }
        }
        let mut next = [0.0f32; STATE_DIM];
        for (row, &l) in jx.iter().zip(lam.iter()) {
            for (nj, &v) in next.iter_mut().zip(row) {
                *nj += v * l;
            }
        }
        lam = next;
    }
    lam
}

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
//! with the Jacobians of [`crate::sim::vehicle::step_with_jacobian`] and
//! [`crate::features::Features::gradient`]. Step `t` uses control interval
//! `k(t) = ⌊t·K/H⌋` of `K` intervals. Bounded: `H` steps each way.
//!
//! **Cost.** The forward pass computes the step's slip terms once per control interval
//! ([`crate::sim::vehicle::SlipTerms`], bit-identical states) and the heading's `sincos` once
//! per step (the features of `x_{t+1}` and the step from it share it) and records the step and
//! feature Jacobians in compact form, so the reverse pass is about 25 multiply-adds per step
//! and evaluates no function.

use crate::features::{FeatureMap, FEATURES};
use crate::features::{BORDER, COLLISION, HEADING, LANE, SPEED};
use crate::math::trig::sincos;
use crate::road::Road;
use crate::sim::vehicle::{step_with_jacobian_at, Action, SlipTerms, State, ACTION_DIM, STATE_DIM};
use crate::sim::VehicleParams;
use crate::{Error, Result};

/// Floats of per-step storage of one trajectory: state after the step (4), φ (5), the
/// [`PHI_JACOBIAN_FLOATS`] structurally non-zero entries of `∂φ/∂x` and the
/// [`STEP_JACOBIAN_FLOATS`] entries of the step's Jacobian (29 in all).
pub const STEP_FLOATS: usize = STATE_DIM + FEATURES + PHI_JACOBIAN_FLOATS + STEP_JACOBIAN_FLOATS;

/// Structurally non-zero entries of `∂φ/∂x` ([`crate::features`] module table): border and
/// lane depend on `(x, y)`, speed on `v`, heading and collision on `(x, y, θ)`; stored as
/// `[∂border/∂x, ∂border/∂y, ∂lane/∂x, ∂lane/∂y, ∂speed/∂v, ∂heading/∂(x, y, θ),
/// ∂collision/∂(x, y, θ)]`.
pub const PHI_JACOBIAN_FLOATS: usize = 11;

/// Entries of [`crate::sim::vehicle::StepJacobian`] stored per step (all nine).
pub const STEP_JACOBIAN_FLOATS: usize = 9;

/// The compact `∂φ/∂x` ([`PHI_JACOBIAN_FLOATS`]) of a full `5 × 4` Jacobian.
fn compact_phi_jacobian(j: &[[f32; STATE_DIM]; FEATURES]) -> [f32; PHI_JACOBIAN_FLOATS] {
    let (b, l, v, h, c) = (j[BORDER], j[LANE], j[SPEED], j[HEADING], j[COLLISION]);
    [
        b[0], b[1], l[0], l[1], v[3], h[0], h[1], h[2], c[0], c[1], c[2],
    ]
}

/// Control interval `⌊t·K/H⌋` of step `t` (`K ≥ 1` intervals over `H ≥ K` steps).
#[inline]
pub fn interval_of(t: usize, horizon: usize, intervals: usize) -> usize {
    (t * intervals) / horizon.max(1)
}

/// First step `⌈k·H/K⌉` of interval `k`: the smallest `t` with `interval_of(t, H, K) ≥ k`
/// (`⌊tK/H⌋ ≥ k ⇔ tK ≥ kH`); for `K = 0` every step is in interval 0 (`0` for `k = 0`,
/// `usize::MAX` for later ones). The passes below divide once per interval with it instead
/// of once per step.
#[inline]
fn first_step(k: usize, horizon: usize, intervals: usize) -> usize {
    if intervals == 0 {
        if k == 0 {
            0
        } else {
            usize::MAX
        }
    } else {
        k.saturating_mul(horizon.max(1)).div_ceil(intervals)
    }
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
/// [`Error::NonFinite`] if a control is not finite or a state or feature becomes
/// non-finite; [`Error::BufferTooSmall`] if `npc` is shorter than `4H`.
#[allow(clippy::too_many_arguments)]
pub fn rollout(
    p: &VehicleParams,
    road: &Road,
    features: &FeatureMap,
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
    // sincos(s.heading), computed once per step: by the features of the new state, then
    // reused by the next step.
    let mut heading = sincos(s.heading);
    let mut total = [0.0f32; FEATURES];
    // The control and slip terms of the current interval, and the first step of the next.
    let mut current: Option<(Action, SlipTerms)> = None;
    let mut next_interval = 0;
    for (t, (out, q)) in steps
        .chunks_exact_mut(STEP_FLOATS)
        .zip(npc.chunks_exact(STATE_DIM))
        .enumerate()
    {
        let (u, terms) = match current {
            Some(c) if t < next_interval => c,
            _ => {
                let k = interval_of(t, h, intervals);
                next_interval = first_step(k + 1, h, intervals);
                let u = control(controls, k);
                // Checked once per interval (the features' check of the same action).
                u.validate()?;
                let c = (u, SlipTerms::new(p, &u));
                current = Some(c);
                c
            }
        };
        let (next, sj) = step_with_jacobian_at(p, &s, &u, &terms, heading);
        s = next;
        heading = sincos(s.heading);
        let npc_s = State::from_slice(q)?;
        let (phi, jac) = features.gradient_at_checked(road, &s, &npc_s, heading)?;
        let out: &mut [f32; STEP_FLOATS] = out.try_into().map_err(|_| Error::BufferTooSmall)?;
        for (tot, v) in total.iter_mut().zip(phi) {
            *tot += v;
        }
        let [x, y, th, v] = s.to_array();
        let [p0, p1, p2, p3, p4] = phi;
        let [db_x, db_y, dl_x, dl_y, ds_v, dh_x, dh_y, dh_h, dc_x, dc_y, dc_h] =
            compact_phi_jacobian(&jac);
        *out = [
            x,
            y,
            th,
            v,
            p0,
            p1,
            p2,
            p3,
            p4,
            db_x,
            db_y,
            dl_x,
            dl_y,
            ds_v,
            dh_x,
            dh_y,
            dh_h,
            dc_x,
            dc_y,
            dc_h,
            sj.dx_dheading,
            sj.dx_dspeed,
            sj.dy_dheading,
            sj.dy_dspeed,
            sj.dheading_dspeed,
            sj.dspeed_dspeed,
            sj.dslip,
            sj.dheading_dsteer,
            sj.dspeed_daccel,
        ];
    }
    if total.iter().all(|v| v.is_finite()) {
        Ok(total)
    } else {
        Err(Error::NonFinite)
    }
}

/// Reverse pass (module documentation) over the `steps` written by [`rollout`] with `2K`
/// controls of `intervals` intervals: with per-step feature weights `weight(t) = ∂J/∂φ_t`,
/// **adds** `∂J/∂controls` to `grad_controls` (`2K` values) and returns `∂J/∂x_0`.
pub fn backpropagate<F: Fn(usize) -> [f32; FEATURES]>(
    intervals: usize,
    steps: &[f32],
    weight: F,
    grad_controls: &mut [f32],
) -> [f32; STATE_DIM] {
    let h = steps.len() / STEP_FLOATS;
    // λ = (λ_x, λ_y, λ_θ, λ_v).
    let (mut lx, mut ly, mut lh, mut lv) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    // The interval of the steps being summed and its first step (`usize::MAX`: none yet).
    let (mut k_cur, mut k_start) = (usize::MAX, usize::MAX);
    let (mut g_steer, mut g_accel) = (0.0f32, 0.0f32);
    let mut flush = |k: usize, gs: f32, ga: f32| {
        if let Some([d, a]) = grad_controls.get_mut(ACTION_DIM * k..ACTION_DIM * k + ACTION_DIM) {
            *d += gs;
            *a += ga;
        }
    };
    for (t, rec) in steps.chunks_exact(STEP_FLOATS).enumerate().rev() {
        let c = weight(t);
        let Ok(rec) = <&[f32; STEP_FLOATS]>::try_from(rec) else {
            continue;
        };
        // The record: x_{t+1} (4), φ_t (5), the compact ∂φ/∂x, the step Jacobian.
        let [_, _, _, _, _, _, _, _, _, dphi @ .., _, _, _, _, _, _, _, _, _] = *rec;
        let [.., jx_h, jx_v, jy_h, jy_v, jh_v, jv_v, dslip, jh_d, jv_a] = *rec;
        let [db_x, db_y, dl_x, dl_y, ds_v, dh_x, dh_y, dh_h, dc_x, dc_y, dc_h] = dphi;
        let [cb, cl, cs, ch, cc] = c;
        // λ += (∂φ/∂x)ᵀ c.
        lx += cb * db_x + cl * dl_x + ch * dh_x + cc * dc_x;
        ly += cb * db_y + cl * dl_y + ch * dh_y + cc * dc_y;
        lh += ch * dh_h + cc * dc_h;
        lv += cs * ds_v;
        // ∂J/∂u_k += (∂x'/∂u)ᵀ λ, summed per interval and added when the interval changes
        // (steps run backwards: below the interval's first step).
        if t < k_start {
            if k_cur != usize::MAX {
                flush(k_cur, g_steer, g_accel);
            }
            k_cur = interval_of(t, h, intervals);
            k_start = first_step(k_cur, h, intervals);
            g_steer = 0.0;
            g_accel = 0.0;
        }
        g_steer += (lx * jx_h + ly * jy_h) * dslip + lh * jh_d;
        g_accel += lv * jv_a;
        // λ ← (∂x'/∂x)ᵀ λ.
        let lh_new = lh + lx * jx_h + ly * jy_h;
        let lv_new = lx * jx_v + ly * jy_v + lh * jh_v + lv * jv_v;
        lh = lh_new;
        lv = lv_new;
    }
    if k_cur != usize::MAX {
        flush(k_cur, g_steer, g_accel);
    }
    [lx, ly, lh, lv]
}

/// Discounted feature totals `Φ_γ = Σ_t γ^{H−1−t} φ_t` of the `steps` written by [`rollout`],
/// one row per discount of `gammas` (Horner in time order, `u ← γ·u + φ_t`, as
/// [`crate::reward::misspecified::discounted_features`]: the same bits for the same per-step
/// features), for the grid-aware synthesis objective ([`super::synthesis`]).
pub fn discounted_totals<const N: usize>(steps: &[f32], gammas: &[f32; N]) -> [[f32; FEATURES]; N] {
    let mut out = [[0.0f32; FEATURES]; N];
    for rec in steps.chunks_exact(STEP_FLOATS) {
        // φ_t follows x_{t+1} in the record.
        let phi = rec.get(STATE_DIM..STATE_DIM + FEATURES).unwrap_or(&[]);
        for (row, &g) in out.iter_mut().zip(gammas) {
            for (u, &p) in row.iter_mut().zip(phi) {
                *u = g * *u + p;
            }
        }
    }
    out
}

/// [`backpropagate`] of an objective of the discounted totals `Φ_γ` ([`discounted_totals`])
/// of one trajectory: with `dpsi[g] = ∂J/∂Φ_{γ_g}` (times `sign`: `+1` for A, `−1` for B of
/// `ψ_γ = Φ_γ(A) − Φ_γ(B)`), the per-step feature weights are
/// `∂J/∂φ_t = sign · Σ_g γ_g^{H−1−t} dpsi[g]`. The powers are carried from step to step of
/// the reverse pass (`γ^0` at `t = H − 1`, one multiplication per step and discount; any
/// other order of calls recomputes them with `powf`). Bounded as [`backpropagate`].
pub fn backpropagate_discounted<const N: usize>(
    intervals: usize,
    steps: &[f32],
    gammas: &[f32; N],
    dpsi: &[[f32; FEATURES]; N],
    sign: f32,
    grad_controls: &mut [f32],
) -> [f32; STATE_DIM] {
    let h = steps.len() / STEP_FLOATS;
    // (the step t the powers are for, γ_g^{H−1−t}).
    let powers = core::cell::Cell::new((h.wrapping_sub(1), [1.0f32; N]));
    let weight = |t: usize| {
        let (next, mut pw) = powers.get();
        if t != next {
            let e = h.saturating_sub(1).saturating_sub(t) as f32;
            for (p, &g) in pw.iter_mut().zip(gammas) {
                *p = libm::powf(g, e);
            }
        }
        let mut c = [0.0f32; FEATURES];
        for (row, &p) in dpsi.iter().zip(pw.iter()) {
            for (ci, &di) in c.iter_mut().zip(row) {
                *ci += sign * p * di;
            }
        }
        for (p, &g) in pw.iter_mut().zip(gammas) {
            *p *= g;
        }
        powers.set((t.wrapping_sub(1), pw));
        c
    };
    backpropagate(intervals, steps, weight, grad_controls)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::Features;
    use crate::rng::{Rng, StreamId};
    use crate::scenario::Scenario;

    /// `first_step(j)` is where `interval_of` reaches `j`: for every step `t`,
    /// `t ≥ first_step(j) ⇔ interval_of(t) ≥ j` (brute force over horizons, interval counts
    /// including more intervals than steps and none, and every `j` up to `K + 1`).
    #[test]
    fn first_step_is_where_each_interval_begins() {
        for h in 1..=160 {
            for k in 0..=24 {
                for j in 0..=k + 1 {
                    let first = first_step(j, h, k);
                    for t in 0..h {
                        assert_eq!(
                            t >= first,
                            interval_of(t, h, k) >= j,
                            "H {h} K {k} j {j} t {t}"
                        );
                    }
                }
            }
        }
    }

    /// The compact `∂φ/∂x` keeps every entry that can be non-zero: over random states of
    /// every scenario the dropped entries of [`Features::gradient`] are exactly 0.
    #[test]
    fn compact_phi_jacobian_keeps_every_non_zero_entry() {
        let mut rng = Rng::stream(9, StreamId::USER_DEFINED);
        let kept = |i: usize, j: usize| {
            matches!(
                (i, j),
                (BORDER | LANE, 0 | 1) | (SPEED, 3) | (HEADING | COLLISION, 0..=2)
            )
        };
        for sc in Scenario::ALL {
            let f = Features::new(&sc.config()).unwrap();
            let mut nonzero = 0;
            for _ in 0..300 {
                let ego = State::new(
                    rng.uniform_in(-60.0, 60.0),
                    rng.uniform_in(-60.0, 60.0),
                    rng.uniform_in(-4.0, 4.0),
                    rng.uniform_in(0.0, 40.0),
                );
                let npc = State::new(
                    ego.x + rng.uniform_in(-6.0, 6.0),
                    ego.y + rng.uniform_in(-3.0, 3.0),
                    0.0,
                    8.0,
                );
                let (_, jac) = f.gradient(&ego, &Action::default(), &npc).unwrap();
                let c = compact_phi_jacobian(&jac);
                for (i, row) in jac.iter().enumerate() {
                    for (j, &v) in row.iter().enumerate() {
                        if !kept(i, j) {
                            assert_eq!(v, 0.0, "{sc:?} d{i}/dx{j}");
                        }
                    }
                }
                let sum_full: f32 = jac.iter().flatten().map(|v| v.abs()).sum();
                let sum_kept: f32 = c.iter().map(|v| v.abs()).sum();
                assert_eq!(sum_full, sum_kept);
                nonzero += usize::from(c.iter().all(|v| *v != 0.0));
            }
            std::println!("{sc:?}: {nonzero} of 300 states with all 11 entries non-zero");
        }
    }
}

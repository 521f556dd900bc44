//! Query synthesis by trajectory optimisation (thesis section 5.4, after Sadigh et al.): the
//! two trajectories of a query are found by maximising an acquisition over a shared start
//! state and their controls, under the car's dynamics, with bounded L-BFGS.
//!
//! # Parameterisation
//! The decision vector is `x = [x_0 (4), u^A (2K), u^B (2K)]`: the start state
//! `[x, y, θ, v]` shared by both trajectories (fixed at the world's ego state unless
//! [`SynthesisConfig::optimize_start`], then within `[start_lower, start_upper]`; a fixed
//! start is a degenerate box) and `K` piecewise-constant controls `[δ, a]` per trajectory,
//! control `k` acting on steps `t` with `⌊tK/H⌋ = k` ([`super::adjoint::interval_of`]), inside
//! `[control_lower, control_upper]` (default the vehicle's `±δ_max`, `±a_max`). Both
//! trajectories run `H` steps ([`SynthesisConfig::horizon`], default the scenario's).
//!
//! **NPC (approximation).** The NPC's IDM reacts to the ego. It is simulated **once per
//! query**, from the world's current NPC state, with the ego as possible leader driving the
//! *nominal* trajectory (the first start's state with zero controls), and that NPC trajectory
//! is then held fixed for both trajectories and every evaluation. So `∂npc/∂x = 0` in the
//! gradient and the objective is exactly the one optimised (gradients are exact for it).
//!
//! # Objectives (maximised; L-BFGS minimises `−J`)
//! With `Φ = Σ_t φ_t` (eq. 5.3) and `ψ = Φ_A − Φ_B` (eq. 5.6):
//! - [`Acquisition::InformationGain`] (default): [`super::information_gain`] of `ψ`;
//! - [`Acquisition::VolumeRemoval`]: Sadigh's [`super::volume_removal`] of `ψ`;
//! - [`Acquisition::JointInformation`]: [`super::joint_information`] of the segment
//!   queries `ψ_k = Σ_{t∈[e_{k−1}, e_k)} (φ^A_t − φ^B_t)` with the segment cuts `e_k`
//!   ([`SynthesisConfig::segment_ends`], step indices, last = H) frozen during the run.
//!
//! **Under the grid user model** ([`synthesize_grid_into_with`]; issue 17, beyond the
//! thesis) the information gain is the grid model's ([`super::misspecified`]): the user
//! judges the discounted totals `Φ_γ = Σ_t γ^{H−1−t} φ_t`, so the objective is
//! `I(w; I)` of the `G` discounted differences `ψ_γ = Φ_γ(A) − Φ_γ(B)`, `γ ∈`
//! [`GAMMAS`], with the grid posterior's particles and cell posteriors; its gradient weights
//! step `t` by `∂J/∂φ_t = ±Σ_g γ_g^{H−1−t} ∂J/∂ψ_{γ_g}`
//! ([`super::adjoint::backpropagate_discounted`]). With the single cell `γ = 1, s = 1` it is
//! the information gain above. The other objectives keep the summed `ψ` on the grid's
//! particles.
//!
//! # Gradient
//! Analytic adjoint: `∂J/∂ψ` ([`super::information_gain_gradient`],
//! [`super::volume_removal_gradient`], [`super::joint_information_gradient`]) weights the
//! per-step features (`+` for A, `−` for B) and [`super::adjoint::backpropagate`] carries it
//! through the features and the bicycle to the controls and the start state. The posterior
//! is checked once per synthesis (it is borrowed unchanged), and the information gain and
//! its gradient come from one pass over the samples (one `exp` and one `log1p` each).
//!
//! **Cost** (docs/bench-synthesis.md): one evaluation is two rollouts of `H` steps and their
//! reverse passes plus `O(M)` for the acquisition; about 70 % of it are the features' road
//! queries and transcendental functions, which are shared with ConSim and kept bit-identical.
//!
//! # Search
//! [`crate::optim::multistart()`] with `starts` random starts drawn uniformly in the box from
//! the seed's `QUERY` stream, within `evaluations` objective evaluations in total (the
//! zero-control query is a stationary point, `ψ = 0`, so no start is placed there). The
//! result is never worse than the best start. Deterministic: same inputs, same bits.
//!
//! The optimiser works on **normalised variables** `t ∈ [0, 1]` per free decision variable,
//! `x = l + (u − l)·t` ([`to_decision`]; fixed variables stay at their bound), so that the
//! steering angles (±0.79 rad) and accelerations (±5 m/s²) are on one scale: the problem and
//! its maximiser are the same, only L-BFGS's metric changes. Measured (docs/bench-synthesis.md,
//! 12–24 seeds, overtaking and merge, M = 100 and 1000), normalised L-BFGS with 150
//! evaluations reaches on average at least the objective that the unnormalised one reached
//! with 300, hence the default budget of 150 (three starts of 50).
//!
//! Memory: the caller's [`SynthesisWork`] arena (`H·(2·29 + 4) + 96` floats,
//! [`SynthesisWork::floats_needed`]) and about 4 KiB of stack for the optimiser.

use super::acquisition::{ig_with_gradient, Acquisition};
use super::adjoint::{
    backpropagate, backpropagate_discounted, discounted_totals, interval_of, rollout, STEP_FLOATS,
};
use super::misspecified::information_gain_gradient as grid_information_gain_gradient;
use super::psi_gradient::{
    joint_information_gradient, joint_information_gradient_in, volume_removal_gradient,
    JointScratch,
};
use super::MAX_JOINT_SEGMENTS;
use crate::features::{FeatureMap, TrajectoryView, FEATURES};
use crate::optim::{
    multistart_in, Lbfgs, LbfgsConfig, MultiStartConfig, MultiStartReport, Objective,
};
use crate::reward::misspecified::{AnswerModel, GAMMAS, GAMMA_CELLS};
use crate::reward::{Posterior, SampleSet};
use crate::rng::{Rng, StreamId};
use crate::road::Road;
use crate::sim::vehicle::{step, Action, State, ACTION_DIM, STATE_DIM};
use crate::sim::{VehicleParams, World};
use crate::{Error, Result};

/// Largest number of control intervals per trajectory `K`.
pub const MAX_INTERVALS: usize = 10;
/// Largest synthesis horizon `H` (steps).
pub const MAX_HORIZON: usize = 200;
/// Largest decision-vector length `4 + 4K`.
pub const MAX_VARIABLES: usize = STATE_DIM + 2 * ACTION_DIM * MAX_INTERVALS;
/// L-BFGS history length used by [`synthesize`].
pub const HISTORY: usize = 6;
/// Floats of one evaluation's `ψ_k` and `∂J/∂ψ_k` (`FEATURES · MAX_JOINT_SEGMENTS` each), in
/// the [`SynthesisWork`] arena.
const PSI_FLOATS: usize = 2 * FEATURES * MAX_JOINT_SEGMENTS;

/// Floats of a [`SynthesisWork`] arena for [`MAX_HORIZON`].
pub const MAX_WORK_FLOATS: usize = SynthesisWork::floats_needed(MAX_HORIZON);

/// Settings of one synthesis (module documentation). `Copy`; [`SynthesisConfig::validate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SynthesisConfig {
    /// Control intervals per trajectory `K`, `1..=MAX_INTERVALS`, `≤ H`. Default 5.
    pub intervals: u32,
    /// Horizon `H` in steps, `1..=MAX_HORIZON`; 0 = the scenario's horizon (148). Default 0.
    pub horizon: u32,
    /// Number of L-BFGS starts, ≥ 1. Default 3.
    pub starts: u32,
    /// Total objective evaluations over all starts, ≥ `starts`. Default 150 (module
    /// documentation, *Search*).
    pub evaluations: u32,
    /// The acquisition maximised (module documentation): information gain (default), volume
    /// removal or joint information; [`Acquisition::Random`] has no gradient and is rejected.
    pub objective: Acquisition,
    /// Number of segments for [`Acquisition::JointInformation`],
    /// `1..=MAX_JOINT_SEGMENTS` (ignored otherwise).
    pub segments: u32,
    /// Segment ends `e_1 < … < e_K = H` (steps) of the first `segments` entries.
    pub segment_ends: [u32; MAX_JOINT_SEGMENTS],
    /// Optimise the shared start state within `[start_lower, start_upper]`. Default false
    /// (the world's ego state).
    pub optimize_start: bool,
    /// Lower start bound `[x, y, θ, v]` (m, m, rad, m/s), used if `optimize_start`.
    pub start_lower: State,
    /// Upper start bound, `≥ start_lower`, speed `≤ v_max`, used if `optimize_start`.
    pub start_upper: State,
    /// Lower control bound `[δ, a]` (rad, m/s²), within the vehicle's bounds.
    pub control_lower: Action,
    /// Upper control bound `[δ, a]`, `≥ control_lower`, within the vehicle's bounds.
    pub control_upper: Action,
    /// Seed of the random starts (stream `QUERY`).
    pub seed: u64,
    /// Optimiser settings (its `max_evaluations` also caps each start).
    pub lbfgs: LbfgsConfig,
}

impl Default for SynthesisConfig {
    fn default() -> Self {
        SynthesisConfig::for_vehicle(&VehicleParams::DEFAULT)
    }
}

impl SynthesisConfig {
    /// The defaults with control bounds `±δ_max`, `±a_max` of `p`.
    pub fn for_vehicle(p: &VehicleParams) -> SynthesisConfig {
        SynthesisConfig {
            intervals: 5,
            horizon: 0,
            starts: 3,
            evaluations: 150,
            objective: Acquisition::InformationGain,
            segments: 1,
            segment_ends: [0; MAX_JOINT_SEGMENTS],
            optimize_start: false,
            start_lower: State::default(),
            start_upper: State::default(),
            control_lower: Action::new(-p.max_steer, -p.max_accel),
            control_upper: Action::new(p.max_steer, p.max_accel),
            seed: 0,
            lbfgs: LbfgsConfig::DEFAULT,
        }
    }

    /// The horizon used with a scenario horizon `scenario_horizon` (steps).
    pub fn effective_horizon(&self, scenario_horizon: u32) -> usize {
        if self.horizon == 0 {
            scenario_horizon as usize
        } else {
            self.horizon as usize
        }
    }

    /// Checks every documented range against the vehicle `p` and a scenario horizon.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a range violation (the random objective, zero budget or starts, empty or
    /// inverted bounds, bad segment ends, too few steps per interval, invalid L-BFGS
    /// settings); [`Error::NonFinite`] for a NaN bound; [`Error::CapacityExceeded`] for
    /// `K > MAX_INTERVALS`, `H > MAX_HORIZON` or too many segments.
    pub fn validate(&self, p: &VehicleParams, scenario_horizon: u32) -> Result<()> {
        self.lbfgs.validate()?;
        let h = self.effective_horizon(scenario_horizon);
        let k = self.intervals as usize;
        if k > MAX_INTERVALS || h > MAX_HORIZON {
            return Err(Error::CapacityExceeded);
        }
        if k == 0 || h == 0 || k > h || self.starts == 0 || self.evaluations < self.starts {
            return Err(Error::InvalidArgument);
        }
        let cl = self.control_lower.to_array();
        let cu = self.control_upper.to_array();
        let cmax = [p.max_steer, p.max_accel];
        crate::error::ensure_finite(&cl)?;
        crate::error::ensure_finite(&cu)?;
        for ((l, u), m) in cl.iter().zip(&cu).zip(&cmax) {
            if !(l <= u && *l >= -m && *u <= *m) {
                return Err(Error::InvalidArgument);
            }
        }
        if self.optimize_start {
            let sl = self.start_lower.to_array();
            let su = self.start_upper.to_array();
            crate::error::ensure_finite(&sl)?;
            crate::error::ensure_finite(&su)?;
            if sl.iter().zip(&su).any(|(l, u)| l > u)
                || self.start_lower.speed < 0.0
                || self.start_upper.speed > p.max_speed
            {
                return Err(Error::InvalidArgument);
            }
        }
        if self.objective == Acquisition::Random {
            return Err(Error::InvalidArgument);
        }
        if self.objective == Acquisition::JointInformation {
            let ks = self.segments as usize;
            if ks > MAX_JOINT_SEGMENTS {
                return Err(Error::CapacityExceeded);
            }
            let ends = self.segment_ends.get(..ks).ok_or(Error::CapacityExceeded)?;
            let mut prev = 0u32;
            for &e in ends {
                if e <= prev {
                    return Err(Error::InvalidArgument);
                }
                prev = e;
            }
            if ks == 0 || prev as usize != h {
                return Err(Error::InvalidArgument);
            }
        }
        Ok(())
    }
}

/// Scratch storage of [`synthesize`] over a caller arena of
/// [`SynthesisWork::floats_needed`]`(H)` floats: per-step records of both trajectories and
/// the fixed NPC trajectory. Its content after a call is scratch.
#[derive(Debug)]
pub struct SynthesisWork<'a> {
    arena: &'a mut [f32],
}

impl<'a> SynthesisWork<'a> {
    /// Floats needed for horizon `h`: `h·(2·29 + 4) + 96` (the last 80: ψ_k and ∂J/∂ψ_k of
    /// one evaluation, kept off the stack: issue 14, item 1).
    pub const fn floats_needed(h: usize) -> usize {
        h * (2 * STEP_FLOATS + STATE_DIM) + 16 + PSI_FLOATS
    }

    /// A workspace over `arena`.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `arena` is shorter than `floats_needed(1)`.
    pub fn new(arena: &'a mut [f32]) -> Result<Self> {
        if arena.len() < Self::floats_needed(1) {
            return Err(Error::BufferTooSmall);
        }
        Ok(SynthesisWork { arena })
    }

    /// Largest horizon this arena supports.
    pub fn max_horizon(&self) -> usize {
        self.arena.len().saturating_sub(16 + PSI_FLOATS) / (2 * STEP_FLOATS + STATE_DIM)
    }

    /// `(steps A, steps B, npc, ψ buffers)` for horizon `h`.
    #[allow(clippy::type_complexity)]
    fn split(&mut self, h: usize) -> Result<(&mut [f32], &mut [f32], &mut [f32], &mut [f32])> {
        let n = h * STEP_FLOATS;
        let buf = self
            .arena
            .get_mut(..Self::floats_needed(h))
            .ok_or(Error::BufferTooSmall)?;
        let (a, rest) = buf.split_at_mut_checked(n).ok_or(Error::BufferTooSmall)?;
        let (b, rest) = rest.split_at_mut_checked(n).ok_or(Error::BufferTooSmall)?;
        let (npc, rest) = rest
            .split_at_mut_checked(STATE_DIM * h)
            .ok_or(Error::BufferTooSmall)?;
        let psi = rest.get_mut(..PSI_FLOATS).ok_or(Error::BufferTooSmall)?;
        Ok((a, b, npc, psi))
    }
}

/// A synthesised query (output of [`synthesize`]): for trajectories A (index 0) and B (1),
/// the states `x_0..x_H` (`[x, y, θ, v]`), the controls per step `u_0..u_{H−1}` (`[δ, a]`,
/// the piecewise-constant values), the per-step features `φ_t = φ(x_{t+1}, npc_{t+1})`, the
/// shared NPC states after each step, and the totals. Flat row-major `f32` arrays; only the
/// first `horizon` steps are meaningful.
#[derive(Clone, Debug, PartialEq)]
pub struct QueryPair {
    /// Horizon `H` (steps).
    pub horizon: usize,
    /// States `(H+1)·4` per trajectory.
    pub states: [[[f32; STATE_DIM]; MAX_HORIZON + 1]; 2],
    /// Controls `H·2` per trajectory.
    pub controls: [[[f32; ACTION_DIM]; MAX_HORIZON]; 2],
    /// Per-step features `H·5` per trajectory.
    pub phi: [[[f32; FEATURES]; MAX_HORIZON]; 2],
    /// NPC states after each step, `H·4`.
    pub npc: [[f32; STATE_DIM]; MAX_HORIZON],
    /// `Φ_A`, `Φ_B` (eq. 5.3).
    pub totals: [[f32; FEATURES]; 2],
    /// `ψ = Φ_A − Φ_B` (eq. 5.6).
    pub psi: [f32; FEATURES],
    /// Objective value `J` (maximised).
    pub value: f32,
}

impl Default for QueryPair {
    fn default() -> Self {
        QueryPair::new()
    }
}

impl QueryPair {
    /// All zeros.
    pub const fn new() -> QueryPair {
        QueryPair {
            horizon: 0,
            states: [[[0.0; STATE_DIM]; MAX_HORIZON + 1]; 2],
            controls: [[[0.0; ACTION_DIM]; MAX_HORIZON]; 2],
            phi: [[[0.0; FEATURES]; MAX_HORIZON]; 2],
            npc: [[0.0; STATE_DIM]; MAX_HORIZON],
            totals: [[0.0; FEATURES]; 2],
            psi: [0.0; FEATURES],
            value: 0.0,
        }
    }

    /// State `x_t` of trajectory `traj` (0 = A, 1 = B), `t ≤ H`.
    pub fn state(&self, traj: usize, t: usize) -> Option<State> {
        if t > self.horizon {
            return None;
        }
        let s = self.states.get(traj)?.get(t)?;
        State::from_slice(s).ok()
    }

    /// Control `u_t` of trajectory `traj`, `t < H`.
    pub fn control(&self, traj: usize, t: usize) -> Option<Action> {
        if t >= self.horizon {
            return None;
        }
        let u = self.controls.get(traj)?.get(t)?;
        Action::from_slice(u).ok()
    }

    /// Per-step features `φ_t` of trajectory `traj` (`H·5` values).
    pub fn step_features(&self, traj: usize) -> &[f32] {
        self.phi
            .get(traj)
            .and_then(|p| p.as_flattened().get(..self.horizon * FEATURES))
            .unwrap_or(&[])
    }

    /// Trajectory `traj` (0 = A, 1 = B) as a [`TrajectoryView`] on `road` (the road of the
    /// world it was synthesised in): states `x_1..x_H`, controls, the shared NPC states and the
    /// per-step features, borrowed from this pair.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for `traj > 1`, [`Error::Empty`] for an empty pair.
    pub fn view<'a>(&'a self, traj: usize, road: &'a Road) -> Result<TrajectoryView<'a>> {
        let h = self.horizon;
        let (s, u, f) = match (
            self.states.get(traj),
            self.controls.get(traj),
            self.phi.get(traj),
        ) {
            (Some(s), Some(u), Some(f)) => (s, u, f),
            _ => return Err(Error::InvalidArgument),
        };
        let after = s.get(1..).ok_or(Error::BufferTooSmall)?;
        TrajectoryView::new(road, after, u, &self.npc, h)?.with_phi(f.as_flattened(), FEATURES)
    }

    /// Writes trajectory `traj` as simulator steps ([`crate::sim::Step`]: state and NPC
    /// after each step, the control) into `out`; returns `H`.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `out` has fewer than `H` entries; [`Error::InvalidArgument`]
    /// for `traj > 1`.
    pub fn to_steps(&self, traj: usize, out: &mut [crate::sim::Step]) -> Result<usize> {
        if traj > 1 {
            return Err(Error::InvalidArgument);
        }
        let out = out.get_mut(..self.horizon).ok_or(Error::BufferTooSmall)?;
        for (t, o) in out.iter_mut().enumerate() {
            let ego = self.state(traj, t + 1).ok_or(Error::NonFinite)?;
            let action = self.control(traj, t).ok_or(Error::NonFinite)?;
            let npc = self.npc.get(t).ok_or(Error::BufferTooSmall)?;
            *o = crate::sim::Step {
                ego,
                action,
                npc: State::from_slice(npc)?,
            };
        }
        Ok(self.horizon)
    }
}

/// What [`synthesize`] reports besides the [`QueryPair`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SynthesisReport {
    /// Objective value `J` of the synthesised query (maximised).
    pub value: f32,
    /// The shared start state used (optimised if requested).
    pub start: State,
    /// Horizon `H` (steps) and intervals `K`.
    pub horizon: u32,
    /// Control intervals per trajectory.
    pub intervals: u32,
    /// `Φ_A`, `Φ_B` (eq. 5.3).
    pub totals: [[f32; FEATURES]; 2],
    /// `ψ = Φ_A − Φ_B` (eq. 5.6).
    pub psi: [f32; FEATURES],
    /// The multi-start L-BFGS report (its values are `−J`).
    pub optimizer: MultiStartReport,
}

/// The optimisation problem: `−J(x)` and `−∇J(x)` (module documentation).
pub struct SynthesisProblem<'w, 's> {
    params: VehicleParams,
    /// The world's road, borrowed (no ~1.5 KB copy on the stack: issue 14, item 1).
    road: &'w Road,
    features: FeatureMap,
    objective: Acquisition,
    segments: usize,
    segment_ends: [u32; MAX_JOINT_SEGMENTS],
    intervals: usize,
    /// The posterior's particles (checked once, borrowed unchanged).
    set: SampleSet<'s>,
    steps_a: &'w mut [f32],
    steps_b: &'w mut [f32],
    npc: &'w [f32],
    /// `ψ_k` then `∂J/∂ψ_k` of one evaluation ([`PSI_FLOATS`], scratch).
    psi_buf: &'w mut [f32],
    /// The joint-information objective's arrays, if the caller keeps them (else on the
    /// stack of each evaluation).
    joint: Option<&'w mut JointScratch>,
    /// The grid user model's answer model (issue 17): the information gain objective is
    /// then the grid's, of the discounted differences `ψ_γ` (module documentation,
    /// *Objectives*); `None` for every other synthesis.
    grid: Option<&'s AnswerModel<'s>>,
}

/// Segment of step `t` under frozen cuts `ends` (0 for single-query objectives).
fn segment_of(
    objective: Acquisition,
    ends: &[u32; MAX_JOINT_SEGMENTS],
    segments: usize,
    t: usize,
) -> usize {
    if objective != Acquisition::JointInformation {
        return 0;
    }
    ends.iter()
        .take(segments)
        .position(|&e| t < e as usize)
        .unwrap_or(0)
}

/// Decision-vector layout `(start, controls A, controls B)` of `x` (`4 + 4K` values).
fn split_x(x: &[f32], k: usize) -> Result<(State, &[f32], &[f32])> {
    let (s, rest) = x
        .split_at_checked(STATE_DIM)
        .ok_or(Error::DimensionMismatch)?;
    let (a, b) = rest
        .split_at_checked(ACTION_DIM * k)
        .ok_or(Error::DimensionMismatch)?;
    if b.len() != ACTION_DIM * k {
        return Err(Error::DimensionMismatch);
    }
    Ok((State::from_slice(s)?, a, b))
}

impl SynthesisProblem<'_, '_> {
    /// Decision-vector length `4 + 4K`.
    pub fn dimension(&self) -> usize {
        STATE_DIM + 2 * ACTION_DIM * self.intervals
    }

    /// `J(x)`; if `grad` is given, also `∇J(x)` into it.
    pub fn value(&mut self, x: &[f32], grad: Option<&mut [f32]>) -> Result<f32> {
        let k = self.intervals;
        let (start, ua, ub) = split_x(x, k)?;
        let phi_a = rollout(
            &self.params,
            self.road,
            &self.features,
            &start,
            ua,
            k,
            self.npc,
            self.steps_a,
        )?;
        let phi_b = rollout(
            &self.params,
            self.road,
            &self.features,
            &start,
            ub,
            k,
            self.npc,
            self.steps_b,
        )?;
        if let (Some(model), Acquisition::InformationGain) = (self.grid, self.objective) {
            return self.grid_value(model, x, grad);
        }
        let dim = FEATURES;
        // ψ or the segment ψ_k, and ∂J/∂ψ_k.
        let (psis, dpsi) = self
            .psi_buf
            .split_at_mut_checked(FEATURES * MAX_JOINT_SEGMENTS)
            .ok_or(Error::BufferTooSmall)?;
        psis.fill(0.0);
        dpsi.fill(0.0);
        let ks = if self.objective == Acquisition::JointInformation {
            self.segments
        } else {
            1
        };
        if ks == 1 {
            for ((p, a), b) in psis.iter_mut().zip(phi_a).zip(phi_b) {
                *p = a - b;
            }
        } else {
            // Rows by index (no zip of chunk iterators: its length division is a panic path
            // the firmware's no-panic link proof rejects).
            let rows = self.steps_a.len().min(self.steps_b.len()) / STEP_FLOATS;
            for t in 0..rows {
                let row = t * STEP_FLOATS..(t + 1) * STEP_FLOATS;
                let ra = self.steps_a.get(row.clone()).unwrap_or(&[]);
                let rb = self.steps_b.get(row).unwrap_or(&[]);
                let seg = segment_of(self.objective, &self.segment_ends, self.segments, t);
                if let Some(p) = psis.get_mut(seg * dim..(seg + 1) * dim) {
                    let fa = ra.get(STATE_DIM..STATE_DIM + dim).unwrap_or(&[]);
                    let fb = rb.get(STATE_DIM..STATE_DIM + dim).unwrap_or(&[]);
                    for ((pi, a), b) in p.iter_mut().zip(fa).zip(fb) {
                        *pi += a - b;
                    }
                }
            }
        }
        let psis = psis.get(..ks * dim).ok_or(Error::CapacityExceeded)?;
        let j = match self.objective {
            // One pass, straight into ∂J/∂ψ (a shallower stack than the dispatch: the M4F
            // synthesis budget, examples_c/embedded/budget.txt); its first `dim` floats are
            // the gradient of the single query (`ks = 1`).
            Acquisition::InformationGain => {
                crate::reward::check_psi(psis, dim, true)?;
                let full: &mut [f32; crate::reward::MAX_DIM] = dpsi
                    .get_mut(..crate::reward::MAX_DIM)
                    .and_then(|b| b.try_into().ok())
                    .ok_or(Error::CapacityExceeded)?;
                ig_with_gradient(&self.set, psis, full)
            }
            // Each objective's own call (no dispatch frame holding every objective's arrays).
            Acquisition::VolumeRemoval => {
                let g = dpsi.get_mut(..dim).ok_or(Error::CapacityExceeded)?;
                volume_removal_gradient(&self.set, psis, g)?
            }
            Acquisition::JointInformation => {
                let g = dpsi.get_mut(..ks * dim).ok_or(Error::CapacityExceeded)?;
                match self.joint.as_deref_mut() {
                    Some(s) => joint_information_gradient_in(&self.set, psis, g, s)?,
                    None => joint_information_gradient(&self.set, psis, g)?,
                }
            }
            Acquisition::Random => return Err(Error::InvalidArgument),
        };
        if let Some(grad) = grad {
            if grad.len() != x.len() {
                return Err(Error::DimensionMismatch);
            }
            for v in grad.iter_mut() {
                *v = 0.0;
            }
            let (gs, rest) = grad
                .split_at_mut_checked(STATE_DIM)
                .ok_or(Error::DimensionMismatch)?;
            let (ga, gb) = rest
                .split_at_mut_checked(ACTION_DIM * k)
                .ok_or(Error::DimensionMismatch)?;
            let dpsi = &*dpsi;
            let (obj, ends, nseg) = (self.objective, self.segment_ends, self.segments);
            let weight = |sign: f32| {
                move |t: usize| {
                    let seg = segment_of(obj, &ends, nseg, t);
                    let mut c = [0.0f32; FEATURES];
                    if let Some(d) = dpsi.get(seg * dim..(seg + 1) * dim) {
                        for (ci, &di) in c.iter_mut().zip(d) {
                            *ci = sign * di;
                        }
                    }
                    c
                }
            };
            let la = backpropagate(k, self.steps_a, weight(1.0), ga);
            let lb = backpropagate(k, self.steps_b, weight(-1.0), gb);
            for ((o, a), b) in gs.iter_mut().zip(la).zip(lb) {
                *o = a + b;
            }
        }
        Ok(j)
    }
}

impl SynthesisProblem<'_, '_> {
    /// The grid-aware objective of [`SynthesisProblem::value`] after the two rollouts
    /// (module documentation, *Objectives*): `J` = the grid information gain of
    /// `ψ_γ = Φ_γ(A) − Φ_γ(B)` for every discount of [`GAMMAS`], and, if `grad` is given,
    /// `∇J` through [`backpropagate_discounted`]. Its own frame (the summing objectives'
    /// stack does not grow); `ψ_γ` and `∂J/∂ψ_γ` live in the work arena's ψ buffers.
    #[inline(never)]
    fn grid_value(
        &mut self,
        model: &AnswerModel<'_>,
        x: &[f32],
        grad: Option<&mut [f32]>,
    ) -> Result<f32> {
        const ROWS: usize = GAMMA_CELLS * FEATURES;
        let ta = discounted_totals(self.steps_a, &GAMMAS);
        let tb = discounted_totals(self.steps_b, &GAMMAS);
        let (psis, dpsi) = self
            .psi_buf
            .split_at_mut_checked(FEATURES * MAX_JOINT_SEGMENTS)
            .ok_or(Error::BufferTooSmall)?;
        let (psis, dpsi) = (
            psis.get_mut(..ROWS).ok_or(Error::BufferTooSmall)?,
            dpsi.get_mut(..ROWS).ok_or(Error::BufferTooSmall)?,
        );
        for ((p, a), b) in psis
            .iter_mut()
            .zip(ta.as_flattened())
            .zip(tb.as_flattened())
        {
            *p = a - b;
        }
        let j = grid_information_gain_gradient(model, psis, dpsi)?;
        if let Some(grad) = grad {
            let k = self.intervals;
            if grad.len() != x.len() {
                return Err(Error::DimensionMismatch);
            }
            grad.fill(0.0);
            let (gs, rest) = grad
                .split_at_mut_checked(STATE_DIM)
                .ok_or(Error::DimensionMismatch)?;
            let (ga, gb) = rest
                .split_at_mut_checked(ACTION_DIM * k)
                .ok_or(Error::DimensionMismatch)?;
            let mut rows = [[0.0f32; FEATURES]; GAMMA_CELLS];
            for (r, d) in rows.iter_mut().zip(dpsi.chunks_exact(FEATURES)) {
                r.iter_mut().zip(d).for_each(|(o, v)| *o = *v);
            }
            let la = backpropagate_discounted(k, self.steps_a, &GAMMAS, &rows, 1.0, ga);
            let lb = backpropagate_discounted(k, self.steps_b, &GAMMAS, &rows, -1.0, gb);
            for ((o, a), b) in gs.iter_mut().zip(la).zip(lb) {
                *o = a + b;
            }
        }
        Ok(j)
    }
}

impl Objective for SynthesisProblem<'_, '_> {
    /// `−J(x)` and `−∇J(x)` (L-BFGS minimises).
    fn eval(&mut self, x: &[f32], grad: &mut [f32]) -> Result<f32> {
        let j = self.value(x, Some(&mut *grad))?;
        for g in grad.iter_mut() {
            *g = -*g;
        }
        Ok(-j)
    }
}

/// The search variable `t ∈ [0, 1]` of decision variable `i` (module documentation,
/// *Search*): `x_i = clamp(l_i + (u_i − l_i)·t_i, l_i, u_i)`, written into `x` for the first
/// `min(t.len(), x.len())` variables. A fixed variable (`l_i = u_i`) is `l_i` for every `t_i`.
pub fn to_decision(lower: &[f32], upper: &[f32], t: &[f32], x: &mut [f32]) {
    for (((xi, &ti), &l), &u) in x.iter_mut().zip(t).zip(lower).zip(upper) {
        *xi = (l + (u - l) * ti).max(l).min(u);
    }
}

/// The box of the search variables: `[0, 1]` for a free decision variable, `[0, 0]` for a
/// fixed one (`lower = upper`); `n` values each.
pub(crate) fn unit_box(lower: &[f32], upper: &[f32], lo: &mut [f32], hi: &mut [f32]) {
    for (((a, b), &l), &u) in lo.iter_mut().zip(hi.iter_mut()).zip(lower).zip(upper) {
        *a = 0.0;
        *b = if u > l { 1.0 } else { 0.0 };
    }
}

/// `−J` and `−∇J` over the search variables `t` ([`to_decision`]; `∂/∂t_i = (u_i − l_i)
/// ∂/∂x_i`) of a problem `P` (`−J`, `−∇J` over the decision vector), the objective
/// [`search`] hands to the optimiser.
struct Normalised<'p, P: Objective> {
    /// The problem over the decision vector.
    problem: &'p mut P,
    /// Lower bounds of the decision vector.
    lower: &'p [f32],
    /// Upper bounds of the decision vector.
    upper: &'p [f32],
    /// Storage of the decision vector of one evaluation (at least `t.len()` floats).
    x: &'p mut [f32],
}

impl<P: Objective> Objective for Normalised<'_, P> {
    fn eval(&mut self, t: &[f32], grad: &mut [f32]) -> Result<f32> {
        let x = self.x.get_mut(..t.len()).ok_or(Error::CapacityExceeded)?;
        to_decision(self.lower, self.upper, t, x);
        let f = self.problem.eval(x, grad)?;
        for ((g, &l), &u) in grad.iter_mut().zip(self.lower).zip(self.upper) {
            *g *= u - l;
        }
        Ok(f)
    }
}

/// The problem of one synthesis and its box, built by [`prepare`]: everything [`synthesize`]
/// optimises, exposed for gradient checks and baselines.
pub struct Prepared<'w, 's> {
    /// The objective over the decision vector.
    pub problem: SynthesisProblem<'w, 's>,
    /// Lower bounds (`problem.dimension()` values).
    pub lower: [f32; MAX_VARIABLES],
    /// Upper bounds.
    pub upper: [f32; MAX_VARIABLES],
    /// The first start's state (world ego projected into the start box).
    pub start: State,
    /// Horizon `H`.
    pub horizon: usize,
}

/// Validates the inputs, simulates the NPC once (module documentation) and builds the
/// problem of [`synthesize`] without optimising.
///
/// # Errors
/// As [`synthesize`].
pub fn prepare<'w, 's>(
    world: &'w World,
    set: &SampleSet<'s>,
    cfg: &SynthesisConfig,
    work: &'w mut SynthesisWork<'_>,
) -> Result<Prepared<'w, 's>> {
    let (mut lower, mut upper) = ([0.0f32; MAX_VARIABLES], [0.0f32; MAX_VARIABLES]);
    let (problem, start, horizon) =
        prepare_in(world, set, cfg, work, &mut lower, &mut upper, None)?;
    Ok(Prepared {
        problem,
        lower,
        upper,
        start,
        horizon,
    })
}

/// [`prepare`] writing the box to `lower` and `upper` (caller storage, e.g. a
/// [`SynthesisScratch`]) and returning the problem, the first start and the horizon; the
/// problem keeps the joint-information arrays in `joint` if given.
#[allow(clippy::too_many_arguments)]
fn prepare_in<'w, 's>(
    world: &'w World,
    set: &SampleSet<'s>,
    cfg: &SynthesisConfig,
    work: &'w mut SynthesisWork<'_>,
    lower: &mut [f32; MAX_VARIABLES],
    upper: &mut [f32; MAX_VARIABLES],
    joint: Option<&'w mut JointScratch>,
) -> Result<(SynthesisProblem<'w, 's>, State, usize)> {
    let wc = world.config();
    let p = wc.vehicle;
    cfg.validate(&p, wc.horizon)?;
    let h = cfg.effective_horizon(wc.horizon);
    if h > work.max_horizon() {
        return Err(Error::BufferTooSmall);
    }
    // The posterior (checked by `SampleSet::new`) must be over the features.
    if set.dim() != FEATURES {
        return Err(Error::DimensionMismatch);
    }
    let ego = *world.ego();
    ego.validate()?;
    let k = cfg.intervals as usize;
    let n = STATE_DIM + 2 * ACTION_DIM * k;
    let start = decision_box(cfg, &ego, n, lower, upper);
    let features = FeatureMap::for_speed_limit(wc.speed_limit)?;
    let (steps_a, steps_b, npc, psi_buf) = work.split(h)?;
    simulate_npc(world, &start, npc)?;
    Ok((
        SynthesisProblem {
            params: p,
            road: world.road(),
            features,
            objective: cfg.objective,
            segments: cfg.segments as usize,
            segment_ends: cfg.segment_ends,
            intervals: k,
            set: *set,
            steps_a,
            steps_b,
            npc,
            psi_buf,
            joint,
            grid: None,
        },
        start,
        h,
    ))
}

/// The box of a decision vector `[x_0 (4), controls (n − 4)]` (module documentation,
/// *Parameterisation*) into the first `n` entries of `lower`/`upper` (the rest zero): the
/// start box of `cfg` (or the ego state `ego`, fixed) and the control bounds `[δ, a]`
/// repeated; returns the first start's state (`ego` projected into the start box).
pub(crate) fn decision_box(
    cfg: &SynthesisConfig,
    ego: &State,
    n: usize,
    lower: &mut [f32],
    upper: &mut [f32],
) -> State {
    let ego = *ego;
    lower.fill(0.0);
    upper.fill(0.0);
    let start = if cfg.optimize_start {
        let (l, u) = (cfg.start_lower.to_array(), cfg.start_upper.to_array());
        let e = ego.to_array();
        let mut s = [0.0f32; STATE_DIM];
        for (((si, ei), li), ui) in s.iter_mut().zip(e).zip(l).zip(u) {
            *si = ei.max(li).min(ui);
        }
        lower.iter_mut().zip(l).for_each(|(o, v)| *o = v);
        upper.iter_mut().zip(u).for_each(|(o, v)| *o = v);
        State::from_array(s)
    } else {
        lower
            .iter_mut()
            .zip(ego.to_array())
            .for_each(|(o, v)| *o = v);
        upper
            .iter_mut()
            .zip(ego.to_array())
            .for_each(|(o, v)| *o = v);
        ego
    };
    let (cl, cu) = (cfg.control_lower.to_array(), cfg.control_upper.to_array());
    for (i, (l, u)) in lower
        .iter_mut()
        .zip(upper.iter_mut())
        .enumerate()
        .take(n)
        .skip(STATE_DIM)
    {
        let c = (i - STATE_DIM) % ACTION_DIM;
        *l = cl.get(c).copied().unwrap_or(0.0);
        *u = cu.get(c).copied().unwrap_or(0.0);
    }
    start
}

/// The NPC of a query, simulated once from the world's NPC against the nominal ego (`start`,
/// zero controls; module documentation, *NPC*): its states after each step into `npc`
/// (`4` floats per step, `npc.len() / 4` steps).
///
/// # Errors
/// [`Error::NonFinite`] for a non-finite NPC state.
pub(crate) fn simulate_npc(world: &World, start: &State, npc: &mut [f32]) -> Result<()> {
    let mut track = NominalNpc::new(world, start);
    for q in npc.chunks_exact_mut(STATE_DIM) {
        let s = track.next_state()?;
        q.iter_mut().zip(s.to_array()).for_each(|(o, v)| *o = v);
    }
    Ok(())
}

/// The NPC of a query step by step ([`simulate_npc`]): the world's NPC driving against the
/// nominal ego (the start state under zero controls).
pub(crate) struct NominalNpc<'w> {
    /// The world (NPC route, IDM, vehicle).
    world: &'w World,
    /// The NPC car.
    car: crate::sim::npc::Npc,
    /// The nominal ego.
    nominal: State,
}

impl<'w> NominalNpc<'w> {
    /// The world's NPC at the start, against the nominal ego from `start`.
    pub(crate) fn new(world: &'w World, start: &State) -> NominalNpc<'w> {
        NominalNpc {
            world,
            car: *world.npc(),
            nominal: *start,
        }
    }

    /// The NPC state after the next step.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite NPC state.
    pub(crate) fn next_state(&mut self) -> Result<State> {
        let (wc, p) = (self.world.config(), self.world.config().vehicle);
        let route = self.world.npc_route();
        self.car = self
            .car
            .step(route, &wc.idm, p.dt, &self.nominal, p.length, p.width);
        self.nominal = step(&p, &self.nominal, &Action::default());
        let s = self.car.state(route);
        s.validate()?;
        Ok(s)
    }
}

/// Caller buffers receiving a synthesised pair (see [`QueryPair`] for the layout): per
/// trajectory (0 = A, 1 = B) states `(H+1)·4`, controls `H·2`, per-step features `H·5`, and
/// the NPC states `H·4`. Longer buffers are fine (only the first values are written).
#[derive(Debug)]
pub struct PairBuffers<'o> {
    /// States `x_0..x_H` of A and B.
    pub states: [&'o mut [f32]; 2],
    /// Controls `u_0..u_{H−1}` of A and B.
    pub controls: [&'o mut [f32]; 2],
    /// Per-step features `φ_0..φ_{H−1}` of A and B.
    pub phi: [&'o mut [f32]; 2],
    /// NPC states after each step (may be empty: then not written).
    pub npc: &'o mut [f32],
}

impl PairBuffers<'_> {
    /// [`Error::BufferTooSmall`] unless every buffer holds horizon `h`.
    fn check(&self, h: usize) -> Result<()> {
        let ok = self.states.iter().all(|b| b.len() >= (h + 1) * STATE_DIM)
            && self.controls.iter().all(|b| b.len() >= h * ACTION_DIM)
            && self.phi.iter().all(|b| b.len() >= h * FEATURES)
            && (self.npc.is_empty() || self.npc.len() >= h * STATE_DIM);
        if ok {
            Ok(())
        } else {
            Err(Error::BufferTooSmall)
        }
    }
}

/// Synthesises a query for the scenario world `world` (its current ego and NPC states are
/// the start) and the posterior's particles `set` (dimension 5, the features; rationality β
/// of eq. 5.7): multi-start bounded L-BFGS with the adjoint gradient
/// (module documentation), writing the best pair to `out`.
///
/// # Errors
/// Checked before anything is written (`out` unchanged on every error):
/// - [`Error::InvalidArgument`], [`Error::CapacityExceeded`], [`Error::NonFinite`]: as
///   [`SynthesisConfig::validate`];
/// - [`Error::DimensionMismatch`]: the posterior's dimension is not 5 (features);
/// - [`Error::NonFinite`]: a non-finite ego/NPC state, or every start failed;
/// - [`Error::BufferTooSmall`]: `work` is too small for the horizon.
pub fn synthesize(
    world: &World,
    set: &SampleSet<'_>,
    cfg: &SynthesisConfig,
    work: &mut SynthesisWork<'_>,
    out: &mut QueryPair,
) -> Result<SynthesisReport> {
    let [sa, sb] = &mut out.states;
    let [ca, cb] = &mut out.controls;
    let [pa, pb] = &mut out.phi;
    let bufs = PairBuffers {
        states: [sa.as_flattened_mut(), sb.as_flattened_mut()],
        controls: [ca.as_flattened_mut(), cb.as_flattened_mut()],
        phi: [pa.as_flattened_mut(), pb.as_flattened_mut()],
        npc: out.npc.as_flattened_mut(),
    };
    let r = synthesize_into(world, set, cfg, work, bufs)?;
    out.horizon = r.horizon as usize;
    out.totals = r.totals;
    out.psi = r.psi;
    out.value = r.value;
    Ok(r)
}

/// [`synthesize`] writing into caller buffers (for the C ABI and for callers with their own
/// storage); `Φ_A`, `Φ_B` and `ψ` are in the report.
///
/// # Errors
/// As [`synthesize`], plus [`Error::BufferTooSmall`] if a buffer of `out` is too short for
/// the horizon. Nothing is written on error.
pub fn synthesize_into(
    world: &World,
    set: &SampleSet<'_>,
    cfg: &SynthesisConfig,
    work: &mut SynthesisWork<'_>,
    out: PairBuffers<'_>,
) -> Result<SynthesisReport> {
    let mut scratch = SynthesisScratch::BLANK;
    synthesize_into_with(world, set, cfg, work, out, &mut scratch)
}

/// The L-BFGS workspace of a synthesis (`(2·6 + 7)·44` floats, about 3.5 KiB).
pub type SynthesisLbfgs = Lbfgs<MAX_VARIABLES, HISTORY>;

/// The state of one search over at most `N` decision variables ([`search`]): the L-BFGS
/// workspace, the box of the decision vector and the unit box, the optimiser's point and
/// decision vectors (`(2·6 + 7 + 7)·N` floats and `N` flags). Content between calls is
/// scratch.
#[derive(Clone, Debug)]
pub struct SearchScratch<const N: usize> {
    lbfgs: Lbfgs<N, HISTORY>,
    lower: [f32; N],
    upper: [f32; N],
    eval_x: [f32; N],
    unit_lower: [f32; N],
    unit_upper: [f32; N],
    t: [f32; N],
    x: [f32; N],
}

impl<const N: usize> SearchScratch<N> {
    /// An all-zero scratch (all zero bits, so writing it is a memset).
    pub const BLANK: SearchScratch<N> = SearchScratch {
        lbfgs: Lbfgs::BLANK,
        lower: [0.0; N],
        upper: [0.0; N],
        eval_x: [0.0; N],
        unit_lower: [0.0; N],
        unit_upper: [0.0; N],
        t: [0.0; N],
        x: [0.0; N],
    };

    /// The box of the decision vector, to be filled before [`search`].
    pub(crate) fn decision_box(&mut self) -> (&mut [f32; N], &mut [f32; N]) {
        (&mut self.lower, &mut self.upper)
    }
}

/// The optimiser's state of one synthesis (about 10.2 KB: the [`SearchScratch`] of
/// [`MAX_VARIABLES`] and the joint-information objective's arrays), which
/// [`synthesize_into_with`] takes from its caller so that it need not be on the stack. Its
/// content between calls is scratch.
#[derive(Clone, Debug)]
pub struct SynthesisScratch {
    search: SearchScratch<MAX_VARIABLES>,
    joint: JointScratch,
}

impl SynthesisScratch {
    /// An all-zero scratch (place it where it is needed, e.g. in caller memory; all zero
    /// bits, so writing it is a memset).
    pub const BLANK: SynthesisScratch = SynthesisScratch {
        search: SearchScratch::BLANK,
        joint: JointScratch::BLANK,
    };
}

/// [`synthesize_into`] with the optimiser's state in `scratch`, given by the caller (reset
/// here; its content after the call is scratch), so that it need not live on the stack:
/// the C ABI keeps it, with the world, in the caller's synthesis workspace.
///
/// # Errors
/// As [`synthesize_into`].
#[allow(clippy::too_many_arguments)]
pub fn synthesize_into_with(
    world: &World,
    set: &SampleSet<'_>,
    cfg: &SynthesisConfig,
    work: &mut SynthesisWork<'_>,
    out: PairBuffers<'_>,
    scratch: &mut SynthesisScratch,
) -> Result<SynthesisReport> {
    synthesize_under(world, set, None, cfg, work, out, scratch)
}

/// [`synthesize_into_with`] under the grid user model of [`crate::reward::misspecified`]
/// (issue 17; beyond the thesis): with [`Acquisition::InformationGain`] the objective is the
/// grid information gain ([`crate::query::misspecified::information_gain`]) of the
/// discounted differences `ψ_γ` (module documentation, *Objectives*) over `model`'s
/// particles and cell posteriors; the other objectives are those of [`synthesize_into_with`]
/// on `model`'s particles (the summed `ψ`). The report's `value` is the objective's.
///
/// # Errors
/// As [`synthesize_into_with`].
pub fn synthesize_grid_into_with(
    world: &World,
    model: &AnswerModel<'_>,
    cfg: &SynthesisConfig,
    work: &mut SynthesisWork<'_>,
    out: PairBuffers<'_>,
    scratch: &mut SynthesisScratch,
) -> Result<SynthesisReport> {
    synthesize_under(world, model.set(), Some(model), cfg, work, out, scratch)
}

/// The synthesis of [`synthesize_into_with`] (`grid = None`) and
/// [`synthesize_grid_into_with`] (`set` = the grid model's particles).
#[allow(clippy::too_many_arguments)]
fn synthesize_under<'s>(
    world: &World,
    set: &SampleSet<'s>,
    grid: Option<&'s AnswerModel<'s>>,
    cfg: &SynthesisConfig,
    work: &mut SynthesisWork<'_>,
    out: PairBuffers<'_>,
    scratch: &mut SynthesisScratch,
) -> Result<SynthesisReport> {
    let SynthesisScratch {
        search: state,
        joint,
    } = scratch;
    let (lower_buf, upper_buf) = state.decision_box();
    let (mut problem, _first_start, h) =
        prepare_in(world, set, cfg, work, lower_buf, upper_buf, Some(joint))?;
    problem.grid = grid;
    let n = problem.dimension();
    out.check(h)?;
    // The multistart's two vectors, on the stack as in `multistart` (no room in the scratch:
    // CONSIM_LEARNER_SYNTHESIS_SCRATCH_FLOATS).
    let (mut start, mut best) = ([0.0f32; MAX_VARIABLES], [0.0f32; MAX_VARIABLES]);
    let (report, x) = search(&mut problem, state, cfg, n, [&mut start, &mut best])?;
    // Re-run the best point to fill the per-step records.
    let value = problem.value(x, None)?;
    let k = cfg.intervals as usize;
    let (start, ua, ub) = split_x(x, k)?;
    let mut totals = [[0.0f32; FEATURES]; 2];
    let PairBuffers {
        states,
        controls,
        phi,
        npc,
    } = out;
    let records = [&*problem.steps_a, &*problem.steps_b];
    let us = [ua, ub];
    for (((((steps, u), st), co), ph), total) in records
        .into_iter()
        .zip(us)
        .zip(states)
        .zip(controls)
        .zip(phi)
        .zip(totals.iter_mut())
    {
        *total = write_trajectory(steps, &start, u, k, st, co, ph)?;
    }
    npc.iter_mut()
        .zip(problem.npc.iter())
        .for_each(|(o, v)| *o = *v);
    let [ta, tb] = totals;
    let mut psi = [0.0f32; FEATURES];
    for ((p, a), b) in psi.iter_mut().zip(ta).zip(tb) {
        *p = a - b;
    }
    Ok(SynthesisReport {
        value,
        start,
        horizon: h as u32,
        intervals: cfg.intervals,
        totals,
        psi,
        optimizer: report,
    })
}

/// Writes one synthesised trajectory from its step records `steps` (`H` records of
/// [`STEP_FLOATS`]; [`rollout`]) and its `2K` controls `u`: the states `x_0 = start,
/// x_1..x_H` to `states` (`(H+1)·4`), the piecewise-constant control of each step to
/// `controls` (`H·2`) and the per-step features to `phi` (`H·5`); returns `Φ = Σ_t φ_t`
/// summed in step order.
///
/// # Errors
/// [`Error::BufferTooSmall`] if `states` has fewer than 4 floats (shorter buffers are
/// written as far as they go: the callers check them first).
pub(crate) fn write_trajectory(
    steps: &[f32],
    start: &State,
    u: &[f32],
    k: usize,
    states: &mut [f32],
    controls: &mut [f32],
    phi: &mut [f32],
) -> Result<[f32; FEATURES]> {
    let h = steps.len() / STEP_FLOATS;
    let mut total = [0.0f32; FEATURES];
    let (s0, rest) = states
        .split_at_mut_checked(STATE_DIM)
        .ok_or(Error::BufferTooSmall)?;
    s0.iter_mut()
        .zip(start.to_array())
        .for_each(|(o, v)| *o = v);
    let rows = steps
        .chunks_exact(STEP_FLOATS)
        .zip(rest.chunks_exact_mut(STATE_DIM))
        .zip(controls.chunks_exact_mut(ACTION_DIM))
        .zip(phi.chunks_exact_mut(FEATURES))
        .enumerate();
    for (t, (((rec, so), uo), po)) in rows {
        so.iter_mut().zip(rec).for_each(|(o, v)| *o = *v);
        let uk = super::adjoint::control(u, interval_of(t, h, k)).to_array();
        uo.iter_mut().zip(uk).for_each(|(o, v)| *o = v);
        let f = rec.get(STATE_DIM..STATE_DIM + FEATURES).unwrap_or(&[]);
        for ((o, v), tot) in po.iter_mut().zip(f).zip(total.iter_mut()) {
            *o = *v;
            *tot += *v;
        }
    }
    Ok(total)
}

/// The search of a synthesis (module documentation, *Search*): multi-start L-BFGS of
/// `problem` (`−J`, `−∇J` over the decision vector of `n` values) over the normalised
/// variables of the box in `state` ([`SearchScratch::decision_box`]), with `cfg`'s starts,
/// budget, seed and L-BFGS settings; returns the report and the best decision vector (in
/// `state`). The rest of `state` is reset here. The multistart's two vectors are `buffers`
/// ([`multistart_in`]; one call site, so that L-BFGS's run is inlined as before: M3 flash).
///
/// # Errors
/// As [`crate::optim::multistart()`]; [`Error::CapacityExceeded`] for `n > N`.
#[inline(always)] // one frame, as before it served two callers (M4F stack budget)
pub(crate) fn search<'s, P: Objective, const N: usize>(
    problem: &mut P,
    state: &'s mut SearchScratch<N>,
    cfg: &SynthesisConfig,
    n: usize,
    buffers: [&mut [f32]; 2],
) -> Result<(MultiStartReport, &'s [f32])> {
    let SearchScratch {
        lbfgs,
        lower: lower_buf,
        upper: upper_buf,
        eval_x,
        unit_lower,
        unit_upper,
        t: tbuf,
        x: xbuf,
    } = state;
    let lower = lower_buf.get(..n).ok_or(Error::CapacityExceeded)?;
    let upper = upper_buf.get(..n).ok_or(Error::CapacityExceeded)?;
    lbfgs.reset(cfg.lbfgs)?;
    let mut rng = Rng::stream(cfg.seed, StreamId::QUERY);
    let ms = MultiStartConfig {
        starts: cfg.starts,
        total_evaluations: cfg.evaluations,
    };
    for b in [&mut *unit_lower, &mut *unit_upper, &mut *tbuf, &mut *xbuf] {
        b.fill(0.0);
    }
    let t_lower = unit_lower.get_mut(..n).ok_or(Error::CapacityExceeded)?;
    let t_upper = unit_upper.get_mut(..n).ok_or(Error::CapacityExceeded)?;
    unit_box(lower, upper, t_lower, t_upper);
    let t = tbuf.get_mut(..n).ok_or(Error::CapacityExceeded)?;
    let mut normalised = Normalised {
        problem,
        lower,
        upper,
        x: eval_x,
    };
    let report = multistart_in(
        lbfgs,
        &mut normalised,
        &mut rng,
        &ms,
        None,
        t_lower,
        t_upper,
        t,
        buffers,
    )?;
    let x = xbuf.get_mut(..n).ok_or(Error::CapacityExceeded)?;
    to_decision(lower, upper, t, x);
    Ok((report, x))
}

/// [`synthesize`] with the samples, weights and β of a [`Posterior`].
///
/// # Errors
/// As [`synthesize`].
pub fn synthesize_for(
    world: &World,
    posterior: &Posterior<'_>,
    cfg: &SynthesisConfig,
    work: &mut SynthesisWork<'_>,
    out: &mut QueryPair,
) -> Result<SynthesisReport> {
    synthesize(world, &posterior.sample_set()?, cfg, work, out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::features::Features;
    use crate::optim::{check_gradient, draw_start, Stencil};
    use crate::scenario::Scenario;
    use std::vec;
    use std::vec::Vec;

    /// `m` samples uniform in the unit ball's cube, normalised, equal weights.
    pub(crate) fn posterior(m: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let mut rng = Rng::stream(seed, StreamId::USER_DEFINED);
        let mut s = Vec::new();
        for _ in 0..m {
            let w: Vec<f32> = (0..FEATURES).map(|_| rng.uniform_in(-1.0, 1.0)).collect();
            let n = w.iter().map(|v| v * v).sum::<f32>().sqrt();
            s.extend(w.iter().map(|v| v / n));
        }
        (s, vec![1.0; m])
    }

    fn set_of<'a>(s: &'a [f32], wt: &'a [f32]) -> SampleSet<'a> {
        SampleSet::new(s, wt, FEATURES, 1.0).unwrap()
    }

    pub(crate) fn world(sc: Scenario) -> World {
        let mut w = World::new(&sc.config()).unwrap();
        w.reset(3);
        w
    }

    pub(crate) fn start_box(cfg: &mut SynthesisConfig, w: &World) {
        let e = *w.ego();
        cfg.optimize_start = true;
        cfg.start_lower = State::new(
            e.x - 1.0,
            e.y - 0.5,
            e.heading - 0.1,
            (e.speed - 2.0).max(0.0),
        );
        cfg.start_upper = State::new(e.x + 1.0, e.y + 0.5, e.heading + 0.1, e.speed + 2.0);
    }

    #[test]
    fn adjoint_matches_finite_differences_every_scenario_and_objective() {
        let (s, wt) = posterior(40, 1);
        let mut arena = vec![0.0f32; SynthesisWork::floats_needed(60)];
        let mut errors = Vec::new();
        for sc in Scenario::ALL {
            let w = world(sc);
            for obj in [
                Acquisition::InformationGain,
                Acquisition::VolumeRemoval,
                Acquisition::JointInformation,
            ] {
                let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
                cfg.horizon = 60;
                cfg.objective = obj;
                cfg.segments = 3;
                cfg.segment_ends[..3].copy_from_slice(&[20, 35, 60]);
                start_box(&mut cfg, &w);
                // Moderate controls: clamping kinks stay away from the test points.
                cfg.control_lower = Action::new(-0.2, -2.0);
                cfg.control_upper = Action::new(0.2, 2.0);
                let mut work = SynthesisWork::new(&mut arena).unwrap();
                let mut prep = prepare(&w, &set_of(&s, &wt), &cfg, &mut work).unwrap();
                let n = prep.problem.dimension();
                let mut rng = Rng::stream(sc as u64 * 7 + obj as u64, StreamId::USER_DEFINED);
                // ConSim's features have kinks (nearest lane / border switches, the on-road
                // test) and volume removal one at every z_m = 0, so a stencil straddling one
                // disagrees; per point the best of three step sizes is taken, and 2 of 3
                // random points must agree to 3e-2, the median to 3e-3 (a wrong adjoint fails
                // everywhere).
                let mut good = 0;
                for _ in 0..3 {
                    let mut x = vec![0.0f32; n];
                    draw_start(&mut rng, &prep.lower[..n], &prep.upper[..n], &mut x);
                    let mut best = f32::INFINITY;
                    for h in [1e-3f32, 3e-4, 1e-4] {
                        let c = check_gradient::<MAX_VARIABLES, _>(
                            &mut prep.problem,
                            &x,
                            h,
                            Stencil::Central2,
                        )
                        .unwrap();
                        assert!(
                            c.analytic().iter().any(|v| v.abs() > 1e-6),
                            "{sc:?} {obj:?}"
                        );
                        best = best.min(c.norm_rel_error);
                    }
                    errors.push(best);
                    good += usize::from(best < 3e-2);
                }
                assert!(good >= 2, "{sc:?} {obj:?} {errors:?}");
            }
        }
        errors.sort_by(f32::total_cmp);
        let median = errors[errors.len() / 2];
        std::println!("relative errors: median {median}, max {:?}", errors.last());
        assert!(median < 3e-3, "{errors:?}");
    }

    /// A `γ`-model grid posterior (`d = 5`, 300 particles) after 8 answers of random
    /// 30-step pairs (only `cells` if given).
    fn grid_posterior(
        arena: &mut Vec<f32>,
        cells: Option<[bool; crate::reward::misspecified::CELLS]>,
    ) -> crate::reward::misspecified::GridPosterior<'_> {
        use crate::reward::misspecified::{discounted_difference, GridConfig, UserModel};
        let cfg = GridConfig {
            model: UserModel::Gamma,
            dim: FEATURES,
            samples: 300,
            capacity: 8,
            beta: 1.0,
        };
        arena.resize(cfg.floats_needed(), 0.0);
        let mut p = crate::reward::misspecified::GridPosterior::new(cfg, arena, 5).unwrap();
        if let Some(c) = cells {
            p = p.with_cells(c);
        }
        let mut rng = Rng::stream(21, StreamId::USER_DEFINED);
        for i in 0..8 {
            let a: Vec<f32> = (0..30 * FEATURES).map(|_| 0.1 * rng.normal()).collect();
            let b: Vec<f32> = (0..30 * FEATURES).map(|_| 0.1 * rng.normal()).collect();
            let mut rows = [0.0f32; GAMMA_CELLS * FEATURES];
            for (g, r) in GAMMAS.iter().zip(rows.chunks_exact_mut(FEATURES)) {
                discounted_difference(&a, &b, FEATURES, *g, r).unwrap();
            }
            let ans = if i % 3 == 0 {
                crate::reward::Answer::PreferB
            } else {
                crate::reward::Answer::PreferA
            };
            p.update(&rows, ans).unwrap();
        }
        p
    }

    /// The grid-aware objective's adjoint (discounted per-step seeds) against central finite
    /// differences on every scenario, as the summing objectives' test.
    #[test]
    fn grid_objective_adjoint_matches_finite_differences() {
        let mut garena = vec![];
        let mut gp = grid_posterior(&mut garena, None);
        let am = gp.answer_model().unwrap();
        let mut arena = vec![0.0f32; SynthesisWork::floats_needed(60)];
        let mut errors = Vec::new();
        for sc in Scenario::ALL {
            let w = world(sc);
            let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
            cfg.horizon = 60;
            start_box(&mut cfg, &w);
            cfg.control_lower = Action::new(-0.2, -2.0);
            cfg.control_upper = Action::new(0.2, 2.0);
            let mut work = SynthesisWork::new(&mut arena).unwrap();
            let mut prep = prepare(&w, am.set(), &cfg, &mut work).unwrap();
            prep.problem.grid = Some(&am);
            let n = prep.problem.dimension();
            let mut rng = Rng::stream(sc as u64 * 11 + 3, StreamId::USER_DEFINED);
            let mut good = 0;
            for _ in 0..3 {
                let mut x = vec![0.0f32; n];
                draw_start(&mut rng, &prep.lower[..n], &prep.upper[..n], &mut x);
                let mut best = f32::INFINITY;
                for h in [1e-3f32, 3e-4, 1e-4] {
                    let c = check_gradient::<MAX_VARIABLES, _>(
                        &mut prep.problem,
                        &x,
                        h,
                        Stencil::Central2,
                    )
                    .unwrap();
                    assert!(c.analytic().iter().any(|v| v.abs() > 1e-6), "{sc:?}");
                    best = best.min(c.norm_rel_error);
                }
                errors.push(best);
                good += usize::from(best < 3e-2);
            }
            assert!(good >= 2, "{sc:?} {errors:?}");
        }
        errors.sort_by(f32::total_cmp);
        let median = errors[errors.len() / 2];
        std::println!(
            "grid objective relative errors: median {median}, max {:?}",
            errors.last()
        );
        assert!(median < 3e-3, "{errors:?}");
    }

    /// With the single cell `γ = 1, s = 1` the grid-aware objective is today's information
    /// gain of the summed `ψ` on the same particles: value and gradient.
    #[test]
    fn one_cell_grid_objective_is_the_summing_objective() {
        let mut one = [false; crate::reward::misspecified::CELLS];
        one[crate::reward::misspecified::CELLS - crate::reward::misspecified::BETA_CELLS + 1] =
            true;
        let mut garena = vec![];
        let mut gp = grid_posterior(&mut garena, Some(one));
        let am = gp.answer_model().unwrap();
        for sc in [Scenario::Overtaking, Scenario::Merge, Scenario::Roundabout] {
            let w = world(sc);
            let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
            cfg.horizon = 80;
            let mut rng = Rng::stream(sc as u64 + 40, StreamId::USER_DEFINED);
            for _ in 0..3 {
                let mut arena = vec![0.0f32; SynthesisWork::floats_needed(80)];
                let mut work = SynthesisWork::new(&mut arena).unwrap();
                let mut prep = prepare(&w, am.set(), &cfg, &mut work).unwrap();
                let n = prep.problem.dimension();
                let mut x = vec![0.0f32; n];
                draw_start(&mut rng, &prep.lower[..n], &prep.upper[..n], &mut x);
                let (mut g1, mut g2) = (vec![0.0f32; n], vec![0.0f32; n]);
                let v1 = prep.problem.value(&x, Some(&mut g1)).unwrap();
                prep.problem.grid = Some(&am);
                let v2 = prep.problem.value(&x, Some(&mut g2)).unwrap();
                assert!(v1 > 1e-3, "{sc:?}: uninformative query {v1}");
                assert!((v1 - v2).abs() < 1e-5 * (1.0 + v1), "{sc:?}: {v1} vs {v2}");
                let norm: f32 = g1.iter().map(|v| v * v).sum::<f32>().sqrt();
                let diff: f32 = g1
                    .iter()
                    .zip(&g2)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f32>();
                assert!(
                    norm > 0.0 && diff.sqrt() < 1e-3 * norm,
                    "{sc:?}: {g1:?} {g2:?}"
                );
            }
        }
    }

    /// The grid-aware synthesis: never worse than its starts under the grid objective; its
    /// report's value is the grid information gain of the written pair's discounted
    /// differences (bits; as a learner stores them); and, on average over the runs, its
    /// pair's grid information exceeds that of the pair synthesised for the summed `ψ` on
    /// the same particles.
    #[test]
    fn grid_synthesis_is_never_worse_than_its_starts_and_beats_the_summed_objective() {
        use crate::reward::misspecified::discounted_difference;
        let mut garena = vec![];
        let mut gp = grid_posterior(&mut garena, None);
        let am = gp.answer_model().unwrap();
        let grid_ig = |q: &QueryPair| {
            let h = q.horizon;
            let (a, b) = (
                &q.step_features(0)[..h * FEATURES],
                &q.step_features(1)[..h * FEATURES],
            );
            let mut rows = [0.0f32; GAMMA_CELLS * FEATURES];
            for (g, r) in GAMMAS.iter().zip(rows.chunks_exact_mut(FEATURES)) {
                discounted_difference(a, b, FEATURES, *g, r).unwrap();
            }
            crate::query::misspecified::information_gain(&am, &rows).unwrap()
        };
        let (mut gain, mut runs) = (0.0f32, 0);
        for sc in [Scenario::Overtaking, Scenario::Merge, Scenario::Roundabout] {
            for seed in 0..3u64 {
                let w = world(sc);
                let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
                cfg.horizon = 100;
                cfg.seed = seed + 7 * sc as u64;
                let mut arena = vec![0.0f32; MAX_WORK_FLOATS];
                let mut out = std::boxed::Box::new(QueryPair::new());
                let mut scratch = std::boxed::Box::new(SynthesisScratch::BLANK);
                let r = {
                    let mut work = SynthesisWork::new(&mut arena).unwrap();
                    let [sa, sb] = &mut out.states;
                    let [ca, cb] = &mut out.controls;
                    let [pa, pb] = &mut out.phi;
                    let bufs = PairBuffers {
                        states: [sa.as_flattened_mut(), sb.as_flattened_mut()],
                        controls: [ca.as_flattened_mut(), cb.as_flattened_mut()],
                        phi: [pa.as_flattened_mut(), pb.as_flattened_mut()],
                        npc: out.npc.as_flattened_mut(),
                    };
                    synthesize_grid_into_with(&w, &am, &cfg, &mut work, bufs, &mut scratch).unwrap()
                };
                out.horizon = r.horizon as usize;
                assert_eq!(r.value.to_bits(), grid_ig(&out).to_bits(), "{sc:?} {seed}");
                // The multistart's own starts under the grid objective.
                let mut work = SynthesisWork::new(&mut arena).unwrap();
                let mut prep = prepare(&w, am.set(), &cfg, &mut work).unwrap();
                prep.problem.grid = Some(&am);
                let n = prep.problem.dimension();
                let (lo, hi) = (prep.lower, prep.upper);
                let mut own = Rng::stream(cfg.seed, StreamId::QUERY);
                let (mut x, mut t) = (vec![0.0f32; n], vec![0.0f32; n]);
                let (mut tl, mut tu) = (vec![0.0f32; n], vec![0.0f32; n]);
                unit_box(&lo[..n], &hi[..n], &mut tl, &mut tu);
                for _ in 0..cfg.starts {
                    draw_start(&mut own, &tl, &tu, &mut t);
                    to_decision(&lo[..n], &hi[..n], &t, &mut x);
                    let v = prep.problem.value(&x, None).unwrap();
                    assert!(
                        r.value >= v,
                        "{sc:?} {seed}: worse than a start {} < {v}",
                        r.value
                    );
                }
                // The summed-ψ objective on the same particles, judged by the grid.
                let (s2, out2) = {
                    let samples = gp_samples(&am);
                    run(sc, &cfg, &samples.0, &samples.1)
                };
                s2.unwrap();
                gain += r.value - grid_ig(&out2);
                runs += 1;
            }
        }
        std::println!(
            "mean grid information over the summed objective's pair: {}",
            gain / runs as f32
        );
        assert!(gain > 0.0, "{gain}");
    }

    /// `backpropagate_discounted` with the one discount `γ = 1` is `backpropagate` with the
    /// constant weights, bit for bit; with `G` discounts it is `backpropagate` with the
    /// weights `Σ_g γ_g^{H−1−t} dpsi_g` computed with `powf` (within rounding).
    #[test]
    fn discounted_reverse_pass_is_the_weighted_reverse_pass() {
        let (s, wt) = posterior(20, 2);
        let w = world(Scenario::Merge);
        let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
        cfg.horizon = 90;
        let mut arena = vec![0.0f32; SynthesisWork::floats_needed(90)];
        let mut work = SynthesisWork::new(&mut arena).unwrap();
        let mut prep = prepare(&w, &set_of(&s, &wt), &cfg, &mut work).unwrap();
        let n = prep.problem.dimension();
        let mut x = vec![0.0f32; n];
        draw_start(
            &mut Rng::stream(3, StreamId::USER_DEFINED),
            &prep.lower[..n],
            &prep.upper[..n],
            &mut x,
        );
        prep.problem.value(&x, None).unwrap();
        let (k, steps) = (cfg.intervals as usize, &*prep.problem.steps_a);
        let d = [0.3f32, -1.2, 0.7, 2.0, -0.4];
        let (mut g1, mut g2) = (vec![0.0f32; 2 * k], vec![0.0f32; 2 * k]);
        let l1 = backpropagate(k, steps, |_| d.map(|v| -v), &mut g1);
        let l2 = backpropagate_discounted(k, steps, &[1.0], &[d], -1.0, &mut g2);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&g1), bits(&g2));
        assert_eq!(bits(&l1), bits(&l2));
        let rows = [
            d,
            d.map(|v| 0.5 * v),
            d.map(|v| -v),
            [1.0; FEATURES],
            [0.0; FEATURES],
        ];
        let h = steps.len() / STEP_FLOATS;
        let weight = |t: usize| {
            let mut c = [0.0f32; FEATURES];
            for (r, &g) in rows.iter().zip(&GAMMAS) {
                let p = (g as f64).powi((h - 1 - t) as i32) as f32;
                for (ci, &ri) in c.iter_mut().zip(r) {
                    *ci += p * ri;
                }
            }
            c
        };
        let (mut g3, mut g4) = (vec![0.0f32; 2 * k], vec![0.0f32; 2 * k]);
        let l3 = backpropagate(k, steps, weight, &mut g3);
        let l4 = backpropagate_discounted(k, steps, &GAMMAS, &rows, 1.0, &mut g4);
        for (a, b) in g3.iter().chain(&l3).zip(g4.iter().chain(&l4)) {
            assert!(
                (a - b).abs() <= 1e-4 * (1.0 + a.abs()),
                "{g3:?} {l3:?} vs {g4:?} {l4:?}"
            );
        }
        assert!(g4.iter().any(|v| v.abs() > 1e-3));
    }

    /// The particles and weights of an answer model (β = 1).
    fn gp_samples(am: &AnswerModel<'_>) -> (Vec<f32>, Vec<f32>) {
        let (mut s, mut w) = (Vec::new(), Vec::new());
        for (x, p) in am.set().iter() {
            s.extend_from_slice(x);
            w.push(p);
        }
        (s, w)
    }

    #[test]
    fn normalised_objective_is_the_problem_in_unit_variables() {
        let (s, wt) = posterior(30, 5);
        let sc = Scenario::Merge;
        let w = world(sc);
        let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
        cfg.horizon = 60;
        start_box(&mut cfg, &w);
        cfg.control_lower = Action::new(-0.2, -2.0);
        cfg.control_upper = Action::new(0.2, 3.0);
        let mut arena = vec![0.0f32; SynthesisWork::floats_needed(60)];
        let mut work = SynthesisWork::new(&mut arena).unwrap();
        let mut prep = prepare(&w, &set_of(&s, &wt), &cfg, &mut work).unwrap();
        let n = prep.problem.dimension();
        let (lo, hi) = (prep.lower, prep.upper);
        let (mut tl, mut tu) = (vec![0.0f32; n], vec![0.0f32; n]);
        unit_box(&lo[..n], &hi[..n], &mut tl, &mut tu);
        assert!(tu.iter().all(|&u| u == 1.0), "every variable is free here");
        let mut rng = Rng::stream(11, StreamId::USER_DEFINED);
        let mut t = vec![0.0f32; n];
        draw_start(&mut rng, &tl, &tu, &mut t);
        // The ends of the unit box map onto the bounds exactly.
        let mut x = vec![0.0f32; n];
        to_decision(&lo[..n], &hi[..n], &tu, &mut x);
        assert_eq!(&x[..], &hi[..n]);
        to_decision(&lo[..n], &hi[..n], &tl, &mut x);
        assert_eq!(&x[..], &lo[..n]);
        // Same value as the problem at the mapped point; gradient = (u − l) ∂/∂x, and it
        // agrees with central differences in t.
        to_decision(&lo[..n], &hi[..n], &t, &mut x);
        let mut gx = vec![0.0f32; n];
        let fx = prep.problem.eval(&x, &mut gx).unwrap();
        let mut eval_x = [0.0f32; MAX_VARIABLES];
        let mut norm = Normalised {
            problem: &mut prep.problem,
            lower: &lo[..n],
            upper: &hi[..n],
            x: &mut eval_x,
        };
        let mut gt = vec![0.0f32; n];
        assert_eq!(norm.eval(&t, &mut gt).unwrap(), fx);
        for i in 0..n {
            assert_eq!(gt[i], gx[i] * (hi[i] - lo[i]));
        }
        let c = check_gradient::<MAX_VARIABLES, _>(&mut norm, &t, 1e-3, Stencil::Central2).unwrap();
        assert!(c.norm_rel_error < 3e-2, "{c:?}");
    }

    fn run(
        sc: Scenario,
        cfg: &SynthesisConfig,
        s: &[f32],
        wt: &[f32],
    ) -> (Result<SynthesisReport>, std::boxed::Box<QueryPair>) {
        let w = world(sc);
        let mut arena = vec![0.0f32; MAX_WORK_FLOATS];
        let mut work = SynthesisWork::new(&mut arena).unwrap();
        let mut out = std::boxed::Box::new(QueryPair::new());
        let r = SampleSet::new(s, wt, FEATURES, 1.0)
            .and_then(|set| synthesize(&w, &set, cfg, &mut work, &mut out));
        (r, out)
    }

    #[test]
    fn output_is_consistent_with_an_independent_simulation() {
        let (s, wt) = posterior(50, 2);
        let sc = Scenario::Overtaking;
        let w = world(sc);
        let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
        cfg.evaluations = 60;
        let (r, out) = run(sc, &cfg, &s, &wt);
        let r = r.unwrap();
        let p = w.config().vehicle;
        let f = Features::new(w.config()).unwrap();
        assert_eq!(out.horizon, 148);
        let mut steps = vec![crate::sim::Step::ZERO; 148];
        for traj in 0..2 {
            let mut x = *w.ego();
            assert_eq!(out.state(traj, 0).unwrap(), x);
            for t in 0..148 {
                let u = out.control(traj, t).unwrap();
                assert!(u.steer.abs() <= p.max_steer && u.accel.abs() <= p.max_accel);
                x = step(&p, &x, &u);
                assert_eq!(out.state(traj, t + 1).unwrap(), x);
                assert!(x.speed >= 0.0 && x.speed <= p.max_speed);
            }
            out.to_steps(traj, &mut steps).unwrap();
            let phi = f.sum(&steps, 0, 148).unwrap();
            // The pair's view: the same steps and features, on the world's road.
            let v = out.view(traj, w.road()).unwrap();
            assert_eq!(v.len(), 148);
            assert_eq!(f.map().sum_view(&v, 0, 148).unwrap(), phi);
            assert_eq!(v.phi(), out.step_features(traj));
            for (t, st) in steps.iter().enumerate() {
                assert_eq!(v.step(t), Some((st.ego, st.action, st.npc)));
            }
            for (a, b) in phi.iter().zip(&out.totals[traj]) {
                assert!(
                    (a - b).abs() <= 1e-3 * (1.0 + a.abs()),
                    "{phi:?} {:?}",
                    out.totals
                );
            }
        }
        // Segmenting the views is segmenting the states x_1..x_H of A and B.
        let (va, vb) = (
            out.view(0, w.road()).unwrap(),
            out.view(1, w.road()).unwrap(),
        );
        let states = |traj: usize| -> Vec<[f32; 4]> {
            (1..=148)
                .map(|t| out.state(traj, t).unwrap().to_array())
                .collect()
        };
        let sc_cfg = crate::segment::SegmentConfig::new(
            crate::segment::Criterion::none().with(crate::segment::Attribute::Heading, 0.2),
        );
        let by_view: crate::segment::Segmentation<256> =
            crate::segment::segment_views(&va, &vb, 0.1, &sc_cfg, &mut []).unwrap();
        let by_states: crate::segment::Segmentation<256> =
            crate::segment::segment_pair(&states(0), &states(1), 0.1, &sc_cfg, &mut []).unwrap();
        assert_eq!(by_view, by_states);
        assert_eq!(out.view(2, w.road()), Err(Error::InvalidArgument));
        let ig = super::super::information_gain(&set_of(&s, &wt), &out.psi).unwrap();
        assert!((ig - r.value).abs() < 1e-5 && out.value == r.value);
        assert!(r.optimizer.evaluations <= 60);
        // Deterministic.
        let (r2, out2) = run(sc, &cfg, &s, &wt);
        assert_eq!(r2.unwrap(), r);
        assert!(*out2 == *out);
    }

    #[test]
    fn never_worse_than_its_starts_and_beats_random_controls_on_average() {
        let (s, wt) = posterior(100, 3);
        let mut gain = 0.0f32;
        let seeds = 3u64;
        for (i, sc) in [Scenario::Overtaking, Scenario::Merge, Scenario::Roundabout]
            .into_iter()
            .enumerate()
        {
            for obj in [Acquisition::InformationGain, Acquisition::VolumeRemoval] {
                for seed in 0..seeds {
                    let w = world(sc);
                    let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
                    cfg.horizon = 100;
                    cfg.objective = obj;
                    cfg.seed = seed + 10 * i as u64;
                    cfg.evaluations = 150;
                    let (r, _) = run(sc, &cfg, &s, &wt);
                    let r = r.unwrap();
                    // Random search with the same budget, and the multistart's own starts.
                    let mut arena = vec![0.0f32; MAX_WORK_FLOATS];
                    let mut work = SynthesisWork::new(&mut arena).unwrap();
                    let mut prep = prepare(&w, &set_of(&s, &wt), &cfg, &mut work).unwrap();
                    let n = prep.problem.dimension();
                    let (lo, hi) = (prep.lower, prep.upper);
                    let mut own = Rng::stream(cfg.seed, StreamId::QUERY);
                    let mut x = vec![0.0f32; n];
                    let (mut tl, mut tu, mut t) = (vec![0.0f32; n], vec![0.0f32; n], vec![0.0; n]);
                    unit_box(&lo[..n], &hi[..n], &mut tl, &mut tu);
                    for _ in 0..cfg.starts {
                        draw_start(&mut own, &tl, &tu, &mut t);
                        to_decision(&lo[..n], &hi[..n], &t, &mut x);
                        let v = prep.problem.value(&x, None).unwrap();
                        assert!(r.value >= v, "worse than a start: {} < {v}", r.value);
                    }
                    let mut rng = Rng::stream(cfg.seed + 1000, StreamId::USER_DEFINED);
                    let mut best = f32::NEG_INFINITY;
                    for _ in 0..cfg.evaluations {
                        draw_start(&mut rng, &lo[..n], &hi[..n], &mut x);
                        best = best.max(prep.problem.value(&x, None).unwrap());
                    }
                    gain += r.value - best;
                }
            }
        }
        std::println!("summed gain over random search: {gain}");
        assert!(gain > 0.0, "average gain over random search {gain}");
    }

    #[test]
    fn bad_input_is_rejected_and_changes_nothing() {
        let (s, wt) = posterior(20, 4);
        let sc = Scenario::Intersection;
        let w = world(sc);
        let base = SynthesisConfig::for_vehicle(&w.config().vehicle);
        let mut cases: Vec<(SynthesisConfig, Error)> = Vec::new();
        let mut c = base;
        start_box(&mut c, &w);
        let good_box = c;
        c.start_lower.x = f32::NAN;
        cases.push((c, Error::NonFinite));
        let mut c = good_box;
        c.start_upper.speed = f32::INFINITY;
        cases.push((c, Error::NonFinite));
        let mut c = good_box;
        c.start_lower.y = c.start_upper.y + 1.0;
        cases.push((c, Error::InvalidArgument));
        let mut c = base;
        c.control_lower.accel = 1.0;
        c.control_upper.accel = -1.0;
        cases.push((c, Error::InvalidArgument));
        let mut c = base;
        c.control_upper.steer = 2.0;
        cases.push((c, Error::InvalidArgument));
        let mut c = base;
        c.evaluations = 0;
        cases.push((c, Error::InvalidArgument));
        let mut c = base;
        c.starts = 0;
        cases.push((c, Error::InvalidArgument));
        let mut c = base;
        c.intervals = 0;
        cases.push((c, Error::InvalidArgument));
        let mut c = base;
        c.horizon = MAX_HORIZON as u32 + 1;
        cases.push((c, Error::CapacityExceeded));
        let mut c = base;
        c.objective = Acquisition::JointInformation;
        c.segments = 2;
        c.segment_ends[..2].copy_from_slice(&[100, 90]);
        cases.push((c, Error::InvalidArgument));
        for (cfg, err) in cases {
            let (r, out) = run(sc, &cfg, &s, &wt);
            assert_eq!(r.err(), Some(err), "{cfg:?}");
            assert!(*out == QueryPair::new());
        }
        // Posterior of the wrong dimension (4 features per sample), NaN sample, zero β.
        let s4: Vec<f32> = s.iter().take(4 * 20).copied().collect();
        let (r, out) = run(sc, &base, &s4, &wt);
        assert_eq!(r.err(), Some(Error::DimensionMismatch));
        assert!(*out == QueryPair::new());
        let mut sn = s.clone();
        sn[3] = f32::NAN;
        assert_eq!(run(sc, &base, &sn, &wt).0.err(), Some(Error::NonFinite));
        let w2 = world(sc);
        let mut arena = vec![0.0f32; SynthesisWork::floats_needed(100)];
        let mut work = SynthesisWork::new(&mut arena).unwrap();
        let mut out = QueryPair::new();
        assert_eq!(
            synthesize(&w2, &set_of(&s, &wt), &base, &mut work, &mut out).err(),
            Some(Error::BufferTooSmall)
        );
    }
}

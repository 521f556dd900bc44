//! Synthesis of a K-way query (thesis section 5.4 with `K` options instead of two; APReL's
//! best-of-K query): the `K` trajectories of a best-of-K query are found by maximising its
//! information gain over a shared start state and their controls, under the car's dynamics,
//! with bounded L-BFGS — the pair synthesis of [`super::synthesis`] with `K ≥ 2` options.
//!
//! # Parameterisation
//! The decision vector is `x = [x_0 (4), u^1 (2I), …, u^K (2I)]`: the start state shared by
//! the `K` trajectories (fixed at the world's ego state or optimised in the start box, as
//! [`super::synthesis`]) and `I` piecewise-constant controls `[δ, a]` per trajectory
//! ([`SynthesisConfig::intervals`]), `4 + 2IK ≤` [`MAX_CHOICE_VARIABLES`]` = 164` values. The
//! NPC is simulated once per query against the nominal ego and held fixed, as for a pair.
//!
//! # Objective (maximised; L-BFGS minimises `−J`)
//! With `Φ_k = Σ_t φ^k_t` (eq. 5.3), `J` is the best-of-K information gain
//! [`super::choice_information`] of `Φ_1..Φ_K` (nats, `0 ≤ J ≤ ln K`), and its gradient
//! `∂J/∂Φ_k` ([`super::choice_information_gradient`]) weights trajectory `k`'s per-step
//! features in [`super::adjoint::backpropagate`]; the start state's gradient is the sum over
//! the `K` trajectories (in index order). For `K = 2` the best-of-2 answer is the pairwise
//! answer `σ(β w·ψ)` with `ψ = Φ_1 − Φ_2` (eq. 5.6–5.7), and `J`, `∂J/∂ψ` are computed by
//! the pair's own arithmetic ([`super::information_gain_gradient`]'s one-pass form, weights
//! `±∂J/∂ψ`), so that a `K = 2` synthesis is the pair synthesis
//! ([`super::synthesize_into`] with [`Acquisition::InformationGain`]) **bit for bit**. Only
//! the information gain is offered (volume removal and the joint information of segments
//! are pairwise objectives: [`super::synthesis`]).
//!
//! # Search
//! As [`super::synthesis`]: [`crate::optim::multistart()`] over the normalised variables
//! with `starts` random starts from the seed's `QUERY` stream within `evaluations`
//! evaluations in total; deterministic. One evaluation is `K` rollouts of `H` steps, their
//! reverse passes and `2·M·K·6` multiply-adds for the objective.
//!
//! Memory: the caller's [`ChoiceWork`] arena (`K·29·H + 4H + 10K` floats,
//! [`ChoiceWork::floats_needed`]), the optimiser's state in a [`ChoiceSynthesisScratch`]
//! (about 17 KB, caller storage) and the output buffers ([`ChoiceBuffers`]); nothing on the
//! stack beyond the optimiser's frames.

use super::acquisition::{ig_with_gradient, Acquisition};
use super::adjoint::{backpropagate, rollout, STEP_FLOATS};
use super::choice::choice_information_gradient;
use super::synthesis::{
    decision_box, search, simulate_npc, write_trajectory, SearchScratch, SynthesisConfig,
    MAX_INTERVALS,
};
use crate::features::{FeatureMap, FEATURES};
use crate::optim::{MultiStartReport, Objective};
use crate::reward::{SampleSet, MAX_CHOICE, MAX_DIM};
use crate::road::Road;
use crate::sim::vehicle::{State, ACTION_DIM, STATE_DIM};
use crate::sim::{VehicleParams, World};
use crate::{Error, Result};

/// Largest decision-vector length `4 + 2·I·K` (`I ≤ MAX_INTERVALS`, `K ≤ MAX_CHOICE`).
pub const MAX_CHOICE_VARIABLES: usize = STATE_DIM + MAX_CHOICE * ACTION_DIM * MAX_INTERVALS;

/// Scratch storage of [`synthesize_choice`] over a caller arena of
/// [`ChoiceWork::floats_needed`]`(K, H)` floats: the per-step records of the `K`
/// trajectories, the fixed NPC trajectory and the options' `Φ_k` and `∂J/∂Φ_k`. Its content
/// after a call is scratch.
#[derive(Debug)]
pub struct ChoiceWork<'a> {
    arena: &'a mut [f32],
}

impl<'a> ChoiceWork<'a> {
    /// Floats needed for `k` options and horizon `h`: `k·29·h + 4·h + 10·k`.
    pub const fn floats_needed(k: usize, h: usize) -> usize {
        k * h * STEP_FLOATS + h * STATE_DIM + 2 * k * FEATURES
    }

    /// A workspace over `arena` (any length; [`synthesize_choice`] checks it for its `K` and
    /// `H`).
    pub fn new(arena: &'a mut [f32]) -> Self {
        ChoiceWork { arena }
    }

    /// `(steps of the K trajectories, npc, Φ then ∂J/∂Φ)` for `k` options and horizon `h`.
    fn split(&mut self, k: usize, h: usize) -> Result<(&mut [f32], &mut [f32], &mut [f32])> {
        let buf = self
            .arena
            .get_mut(..Self::floats_needed(k, h))
            .ok_or(Error::BufferTooSmall)?;
        let (steps, rest) = buf
            .split_at_mut_checked(k * h * STEP_FLOATS)
            .ok_or(Error::BufferTooSmall)?;
        let (npc, phis) = rest
            .split_at_mut_checked(h * STATE_DIM)
            .ok_or(Error::BufferTooSmall)?;
        Ok((steps, npc, phis))
    }
}

/// Caller buffers receiving a synthesised K-way query, option-major: option `k`'s states
/// `x_0..x_H` at `states[k·(H+1)·4 ..]`, its controls at `controls[k·H·2 ..]`, its per-step
/// features at `phi[k·H·5 ..]`, and the shared NPC states after each step (`H·4`, may be
/// empty: then not written). Longer buffers are fine (only the first values are written).
#[derive(Debug)]
pub struct ChoiceBuffers<'o> {
    /// States, `K·(H+1)·4` floats.
    pub states: &'o mut [f32],
    /// Controls, `K·H·2` floats.
    pub controls: &'o mut [f32],
    /// Per-step features, `K·H·5` floats.
    pub phi: &'o mut [f32],
    /// NPC states after each step, `H·4` floats or empty.
    pub npc: &'o mut [f32],
}

impl ChoiceBuffers<'_> {
    /// [`Error::BufferTooSmall`] unless every buffer holds `k` options of horizon `h`.
    fn check(&self, k: usize, h: usize) -> Result<()> {
        let ok = self.states.len() >= k * (h + 1) * STATE_DIM
            && self.controls.len() >= k * h * ACTION_DIM
            && self.phi.len() >= k * h * FEATURES
            && (self.npc.is_empty() || self.npc.len() >= h * STATE_DIM);
        if ok {
            Ok(())
        } else {
            Err(Error::BufferTooSmall)
        }
    }
}

/// What [`synthesize_choice`] reports besides the trajectories.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChoiceSynthesisReport {
    /// Best-of-K information gain `J` of the synthesised query (nats).
    pub value: f32,
    /// The shared start state used (optimised if requested).
    pub start: State,
    /// Horizon `H` (steps).
    pub horizon: u32,
    /// Control intervals per trajectory.
    pub intervals: u32,
    /// Number of options `K`.
    pub options: u32,
    /// `Φ_1..Φ_K` (eq. 5.3) in the first `K` rows.
    pub totals: [[f32; FEATURES]; MAX_CHOICE],
    /// The multi-start L-BFGS report (its values are `−J`).
    pub optimizer: MultiStartReport,
}

/// The optimisation problem of a K-way synthesis: `J(x)` and `∇J(x)` (module
/// documentation).
pub struct ChoiceProblem<'w, 's> {
    params: VehicleParams,
    road: &'w Road,
    features: FeatureMap,
    intervals: usize,
    options: usize,
    /// The posterior's particles (checked once, borrowed unchanged).
    set: SampleSet<'s>,
    /// `K` blocks of `H` step records.
    steps: &'w mut [f32],
    npc: &'w [f32],
    /// `Φ_k` (`5K`) then `∂J/∂Φ_k` (`5K`) of one evaluation.
    phis: &'w mut [f32],
}

/// Block `o` of `n` floats of `s` (option `o`'s part of an option-major array).
fn block(s: &[f32], o: usize, n: usize) -> Result<&[f32]> {
    s.get(o * n..(o + 1) * n).ok_or(Error::BufferTooSmall)
}

/// [`block`], mutable.
fn block_mut(s: &mut [f32], o: usize, n: usize) -> Result<&mut [f32]> {
    s.get_mut(o * n..(o + 1) * n).ok_or(Error::BufferTooSmall)
}

impl ChoiceProblem<'_, '_> {
    /// Decision-vector length `4 + 2IK`.
    pub fn dimension(&self) -> usize {
        STATE_DIM + ACTION_DIM * self.intervals * self.options
    }

    /// `J(x)`; if `grad` is given, also `∇J(x)` into it.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a wrong length of `x` or `grad`; [`Error::NonFinite`]
    /// for a non-finite trajectory or feature; as [`super::choice_information`] for
    /// options of too large a norm.
    pub fn value(&mut self, x: &[f32], grad: Option<&mut [f32]>) -> Result<f32> {
        let (i, k) = (self.intervals, self.options);
        if x.len() != self.dimension() {
            return Err(Error::DimensionMismatch);
        }
        let (s, controls) = x
            .split_at_checked(STATE_DIM)
            .ok_or(Error::DimensionMismatch)?;
        let start = State::from_slice(s)?;
        let h = self.npc.len() / STATE_DIM;
        let per = ACTION_DIM * i;
        let (phis, dphis) = self
            .phis
            .split_at_mut_checked(FEATURES * k)
            .ok_or(Error::BufferTooSmall)?;
        // Options by index (no zip of chunk iterators of variable size: their length division
        // is a panic path the firmware's no-panic link proof rejects).
        let n = h * STEP_FLOATS;
        for o in 0..k {
            let steps = block_mut(self.steps, o, n)?;
            let u = block(controls, o, per)?;
            let phi = block_mut(phis, o, FEATURES)?;
            let total = rollout(
                &self.params,
                self.road,
                &self.features,
                &start,
                u,
                i,
                self.npc,
                steps,
            )?;
            phi.iter_mut().zip(total).for_each(|(o, v)| *o = v);
        }
        let j = if k == 2 {
            // The pair's arithmetic (module documentation): ψ = Φ_1 − Φ_2, ∂J/∂Φ = ±∂J/∂ψ.
            let mut psi = [0.0f32; FEATURES];
            let (a, b) = (block(phis, 0, FEATURES)?, block(phis, 1, FEATURES)?);
            for ((p, a), b) in psi.iter_mut().zip(a).zip(b) {
                *p = a - b;
            }
            crate::reward::check_psi(&psi, FEATURES, true)?;
            let mut full = [0.0f32; MAX_DIM];
            let j = ig_with_gradient(&self.set, &psi, &mut full);
            let (da, db) = dphis
                .split_at_mut_checked(FEATURES)
                .ok_or(Error::BufferTooSmall)?;
            for ((a, b), &d) in da.iter_mut().zip(db.iter_mut()).zip(&full) {
                *a = d;
                *b = -d;
            }
            j
        } else {
            choice_information_gradient(&self.set, phis, dphis)?
        };
        if let Some(grad) = grad {
            if grad.len() != x.len() {
                return Err(Error::DimensionMismatch);
            }
            grad.iter_mut().for_each(|v| *v = 0.0);
            let (gs, gu) = grad
                .split_at_mut_checked(STATE_DIM)
                .ok_or(Error::DimensionMismatch)?;
            for o in 0..k {
                let steps = block(self.steps, o, n)?;
                let g = block_mut(gu, o, per)?;
                let mut c = [0.0f32; FEATURES];
                c.iter_mut()
                    .zip(block(dphis, o, FEATURES)?)
                    .for_each(|(ci, &v)| *ci = v);
                let l = backpropagate(i, steps, |_| c, g);
                // Σ_k λ_k in index order (the first assigned: the pair's `λ_A + λ_B`).
                for (s, v) in gs.iter_mut().zip(l) {
                    *s = if o == 0 { v } else { *s + v };
                }
            }
        }
        Ok(j)
    }
}

impl Objective for ChoiceProblem<'_, '_> {
    /// `−J(x)` and `−∇J(x)` (L-BFGS minimises).
    fn eval(&mut self, x: &[f32], grad: &mut [f32]) -> Result<f32> {
        let j = self.value(x, Some(&mut *grad))?;
        grad.iter_mut().for_each(|g| *g = -*g);
        Ok(-j)
    }
}

/// The optimiser's state of one K-way synthesis (about 18 KB: a [`SearchScratch`] of
/// [`MAX_CHOICE_VARIABLES`] and the multistart's two vectors), taken from the caller so that
/// none of it is on the stack. Content between calls is scratch.
#[derive(Clone, Debug)]
pub struct ChoiceSynthesisScratch {
    search: SearchScratch<MAX_CHOICE_VARIABLES>,
    start: [f32; MAX_CHOICE_VARIABLES],
    best: [f32; MAX_CHOICE_VARIABLES],
}

impl ChoiceSynthesisScratch {
    /// An all-zero scratch (all zero bits: writing it is a memset).
    pub const BLANK: ChoiceSynthesisScratch = ChoiceSynthesisScratch {
        search: SearchScratch::BLANK,
        start: [0.0; MAX_CHOICE_VARIABLES],
        best: [0.0; MAX_CHOICE_VARIABLES],
    };
}

/// The problem of one K-way synthesis and its box (built by [`prepare_choice`]), for
/// gradient checks and baselines.
pub struct PreparedChoice<'w, 's> {
    /// The objective over the decision vector.
    pub problem: ChoiceProblem<'w, 's>,
    /// Lower bounds (`problem.dimension()` values, the rest zero).
    pub lower: [f32; MAX_CHOICE_VARIABLES],
    /// Upper bounds.
    pub upper: [f32; MAX_CHOICE_VARIABLES],
    /// Horizon `H`.
    pub horizon: usize,
}

/// Checks the inputs of a K-way synthesis with `options` trajectories, simulates the NPC
/// once and builds the problem of [`synthesize_choice`] without optimising.
///
/// # Errors
/// As [`synthesize_choice`].
pub fn prepare_choice<'w, 's>(
    world: &'w World,
    set: &SampleSet<'s>,
    cfg: &SynthesisConfig,
    options: usize,
    work: &'w mut ChoiceWork<'_>,
) -> Result<PreparedChoice<'w, 's>> {
    let mut lower = [0.0f32; MAX_CHOICE_VARIABLES];
    let mut upper = [0.0f32; MAX_CHOICE_VARIABLES];
    let (problem, horizon) = prepare_in(world, set, cfg, options, work, &mut lower, &mut upper)?;
    Ok(PreparedChoice {
        problem,
        lower,
        upper,
        horizon,
    })
}

/// [`prepare_choice`] writing the box into caller storage.
fn prepare_in<'w, 's>(
    world: &'w World,
    set: &SampleSet<'s>,
    cfg: &SynthesisConfig,
    options: usize,
    work: &'w mut ChoiceWork<'_>,
    lower: &mut [f32; MAX_CHOICE_VARIABLES],
    upper: &mut [f32; MAX_CHOICE_VARIABLES],
) -> Result<(ChoiceProblem<'w, 's>, usize)> {
    let wc = world.config();
    let p = wc.vehicle;
    cfg.validate(&p, wc.horizon)?;
    if options > MAX_CHOICE {
        return Err(Error::CapacityExceeded);
    }
    if options < 2 || cfg.objective != Acquisition::InformationGain {
        return Err(Error::InvalidArgument);
    }
    let h = cfg.effective_horizon(wc.horizon);
    if set.dim() != FEATURES {
        return Err(Error::DimensionMismatch);
    }
    let ego = *world.ego();
    ego.validate()?;
    let i = cfg.intervals as usize;
    let n = STATE_DIM + ACTION_DIM * i * options;
    let features = FeatureMap::for_speed_limit(wc.speed_limit)?;
    let (steps, npc, phis) = work.split(options, h)?;
    let start = decision_box(cfg, &ego, n, lower, upper);
    simulate_npc(world, &start, npc)?;
    Ok((
        ChoiceProblem {
            params: p,
            road: world.road(),
            features,
            intervals: i,
            options,
            set: *set,
            steps,
            npc,
            phis,
        },
        h,
    ))
}

/// Synthesises a best-of-K query of `options = K` trajectories (`2 ≤ K ≤ MAX_CHOICE`) for
/// the world `world` (its current ego and NPC states are the start) and the posterior's
/// particles `set` (dimension 5; rationality β): multi-start bounded L-BFGS with the adjoint
/// gradient of the best-of-K information (module documentation), writing the best `K`
/// trajectories to `out`. `cfg` as for [`super::synthesize`], its objective the information
/// gain. The optimiser's state lives in `scratch` (reset here).
///
/// # Errors
/// Checked before anything is written (`out` unchanged on every error):
/// - as [`SynthesisConfig::validate`] ([`Error::InvalidArgument`],
///   [`Error::CapacityExceeded`], [`Error::NonFinite`]);
/// - [`Error::CapacityExceeded`]: `K > MAX_CHOICE`;
/// - [`Error::InvalidArgument`]: `K < 2`, an objective other than the information gain;
/// - [`Error::DimensionMismatch`]: the posterior's dimension is not 5;
/// - [`Error::NonFinite`]: a non-finite ego/NPC state, or every start failed;
/// - [`Error::BufferTooSmall`]: `work` or a buffer of `out` too small for `K` and `H`.
pub fn synthesize_choice(
    world: &World,
    set: &SampleSet<'_>,
    cfg: &SynthesisConfig,
    options: usize,
    work: &mut ChoiceWork<'_>,
    out: ChoiceBuffers<'_>,
    scratch: &mut ChoiceSynthesisScratch,
) -> Result<ChoiceSynthesisReport> {
    let ChoiceSynthesisScratch {
        search: state,
        start: start_buf,
        best: best_buf,
    } = scratch;
    let (lower, upper) = state.decision_box();
    let (mut problem, h) = prepare_in(world, set, cfg, options, work, lower, upper)?;
    let n = problem.dimension();
    out.check(options, h)?;
    let buffers = [start_buf.as_mut_slice(), best_buf.as_mut_slice()];
    let (report, x) = search(&mut problem, state, cfg, n, buffers)?;
    // Re-run the best point to fill the per-step records.
    let value = problem.value(x, None)?;
    let (s, controls) = x
        .split_at_checked(STATE_DIM)
        .ok_or(Error::DimensionMismatch)?;
    let start = State::from_slice(s)?;
    let i = cfg.intervals as usize;
    let mut totals = [[0.0f32; FEATURES]; MAX_CHOICE];
    let ChoiceBuffers {
        states,
        controls: controls_out,
        phi,
        npc,
    } = out;
    for (o, total) in totals.iter_mut().enumerate().take(options) {
        *total = write_trajectory(
            block(problem.steps, o, h * STEP_FLOATS)?,
            &start,
            block(controls, o, ACTION_DIM * i)?,
            i,
            block_mut(states, o, (h + 1) * STATE_DIM)?,
            block_mut(controls_out, o, h * ACTION_DIM)?,
            block_mut(phi, o, h * FEATURES)?,
        )?;
    }
    npc.iter_mut()
        .zip(problem.npc.iter())
        .for_each(|(o, v)| *o = *v);
    Ok(ChoiceSynthesisReport {
        value,
        start,
        horizon: h as u32,
        intervals: cfg.intervals,
        options: options as u32,
        totals,
        optimizer: report,
    })
}

#[cfg(test)]
mod tests {
    use super::super::choice::{choice_information, ChoiceKind};
    use super::super::synthesis::tests::{posterior, start_box, world};
    use super::super::synthesis::{synthesize_into_with, PairBuffers, SynthesisScratch};
    use super::super::synthesis::{to_decision, unit_box};
    use super::super::SynthesisWork;
    use super::*;
    use crate::optim::{check_gradient, draw_start, Stencil};
    use crate::rng::{Rng, StreamId};
    use crate::scenario::Scenario;
    use crate::sim::vehicle::{step, Action};
    use std::boxed::Box;
    use std::vec;
    use std::vec::Vec;

    /// The outputs of one K-way synthesis.
    struct Out {
        states: Vec<f32>,
        controls: Vec<f32>,
        phi: Vec<f32>,
        npc: Vec<f32>,
    }

    impl Out {
        fn new(k: usize, h: usize) -> Out {
            Out {
                states: vec![0.0; k * (h + 1) * 4],
                controls: vec![0.0; k * h * 2],
                phi: vec![0.0; k * h * 5],
                npc: vec![0.0; h * 4],
            }
        }
        fn bufs(&mut self) -> ChoiceBuffers<'_> {
            ChoiceBuffers {
                states: &mut self.states,
                controls: &mut self.controls,
                phi: &mut self.phi,
                npc: &mut self.npc,
            }
        }
    }

    fn run(
        w: &World,
        cfg: &SynthesisConfig,
        k: usize,
        s: &[f32],
        wt: &[f32],
        out: &mut Out,
    ) -> Result<ChoiceSynthesisReport> {
        let h = cfg.effective_horizon(w.config().horizon);
        let mut arena = vec![0.0f32; ChoiceWork::floats_needed(k.clamp(2, MAX_CHOICE), h)];
        let mut scratch = Box::new(ChoiceSynthesisScratch::BLANK);
        let set = SampleSet::new(s, wt, FEATURES, 1.0)?;
        synthesize_choice(
            w,
            &set,
            cfg,
            k,
            &mut ChoiceWork::new(&mut arena),
            out.bufs(),
            &mut scratch,
        )
    }

    #[test]
    fn two_options_are_the_pair_synthesis_bit_for_bit() {
        let (s, wt) = posterior(60, 1);
        let set = SampleSet::new(&s, &wt, FEATURES, 1.0).unwrap();
        for (i, sc) in Scenario::ALL.into_iter().enumerate() {
            for optimize_start in [false, true] {
                let w = world(sc);
                let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
                cfg.horizon = 80;
                cfg.evaluations = 60;
                cfg.seed = 5 + i as u64;
                if optimize_start {
                    start_box(&mut cfg, &w);
                }
                let h = 80;
                // The pair synthesis.
                let mut arena = vec![0.0f32; SynthesisWork::floats_needed(h)];
                let mut work = SynthesisWork::new(&mut arena).unwrap();
                let mut pair = Out::new(2, h);
                let (sa, sb) = pair.states.split_at_mut((h + 1) * 4);
                let (ca, cb) = pair.controls.split_at_mut(h * 2);
                let (pa, pb) = pair.phi.split_at_mut(h * 5);
                let bufs = PairBuffers {
                    states: [sa, sb],
                    controls: [ca, cb],
                    phi: [pa, pb],
                    npc: &mut pair.npc,
                };
                let mut ps = Box::new(SynthesisScratch::BLANK);
                let rp = synthesize_into_with(&w, &set, &cfg, &mut work, bufs, &mut ps).unwrap();
                // The K-way synthesis with K = 2.
                let mut kway = Out::new(2, h);
                let rk = run(&w, &cfg, 2, &s, &wt, &mut kway).unwrap();
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&kway.states), bits(&pair.states), "{sc:?}");
                assert_eq!(bits(&kway.controls), bits(&pair.controls), "{sc:?}");
                assert_eq!(bits(&kway.phi), bits(&pair.phi), "{sc:?}");
                assert_eq!(bits(&kway.npc), bits(&pair.npc), "{sc:?}");
                assert_eq!(rk.value.to_bits(), rp.value.to_bits(), "{sc:?}");
                assert_eq!(rk.optimizer, rp.optimizer, "{sc:?}");
                assert_eq!(rk.start, rp.start);
                assert_eq!(&rk.totals[..2], &rp.totals[..]);
                assert!(rk.value > 0.0);
            }
        }
    }

    #[test]
    fn gradient_matches_finite_differences_for_k_options() {
        let (s, wt) = posterior(40, 2);
        let set = SampleSet::new(&s, &wt, FEATURES, 1.0).unwrap();
        let mut errors = Vec::new();
        for (sc, k) in [
            (Scenario::Overtaking, 3),
            (Scenario::Merge, 4),
            (Scenario::Intersection, 8),
            (Scenario::Roundabout, 5),
        ] {
            let w = world(sc);
            let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
            cfg.horizon = 50;
            cfg.intervals = 4;
            start_box(&mut cfg, &w);
            // Moderate controls: the clamping kinks stay away from the test points.
            cfg.control_lower = Action::new(-0.2, -2.0);
            cfg.control_upper = Action::new(0.2, 2.0);
            let mut arena = vec![0.0f32; ChoiceWork::floats_needed(k, 50)];
            let mut work = ChoiceWork::new(&mut arena);
            let mut prep = prepare_choice(&w, &set, &cfg, k, &mut work).unwrap();
            let n = prep.problem.dimension();
            assert_eq!(n, 4 + 2 * 4 * k);
            let mut rng = Rng::stream(k as u64, StreamId::USER_DEFINED);
            // As the pair's test: ConSim's features have kinks, so per point the best of
            // three step sizes, and 2 of 3 random points must agree to 3e-2 (a wrong
            // adjoint or objective gradient fails everywhere), the median to 3e-3.
            let mut good = 0;
            for _ in 0..3 {
                let mut x = vec![0.0f32; n];
                draw_start(&mut rng, &prep.lower[..n], &prep.upper[..n], &mut x);
                let mut best = f32::INFINITY;
                for h in [1e-3f32, 3e-4, 1e-4] {
                    let c = check_gradient::<MAX_CHOICE_VARIABLES, _>(
                        &mut prep.problem,
                        &x,
                        h,
                        Stencil::Central2,
                    )
                    .unwrap();
                    // Every option's controls carry gradient.
                    for o in 0..k {
                        let g = &c.analytic()[4 + 8 * o..4 + 8 * (o + 1)];
                        assert!(g.iter().any(|v| v.abs() > 1e-7), "{sc:?} option {o}");
                    }
                    best = best.min(c.norm_rel_error);
                }
                errors.push(best);
                good += usize::from(best < 3e-2);
            }
            assert!(good >= 2, "{sc:?} K = {k}: {errors:?}");
        }
        errors.sort_by(f32::total_cmp);
        let median = errors[errors.len() / 2];
        std::println!("relative errors: median {median}, max {:?}", errors.last());
        assert!(median < 3e-3, "{errors:?}");
    }

    /// Simulates option `o`'s controls from its start state with the car's `step` and
    /// compares with the returned states; returns `Φ` of the returned features.
    fn check_option(w: &World, out: &Out, o: usize, h: usize) -> [f32; FEATURES] {
        let p = w.config().vehicle;
        let st = &out.states[o * (h + 1) * 4..(o + 1) * (h + 1) * 4];
        let mut x = State::from_slice(&st[..4]).unwrap();
        let mut phi = [0.0f32; FEATURES];
        for t in 0..h {
            let u = &out.controls[(o * h + t) * 2..(o * h + t) * 2 + 2];
            let u = Action::new(u[0], u[1]);
            assert!(u.steer.abs() <= p.max_steer && u.accel.abs() <= p.max_accel);
            x = step(&p, &x, &u);
            assert_eq!(State::from_slice(&st[(t + 1) * 4..(t + 2) * 4]).unwrap(), x);
            for (f, v) in phi
                .iter_mut()
                .zip(&out.phi[(o * h + t) * 5..(o * h + t + 1) * 5])
            {
                *f += v;
            }
        }
        phi
    }

    #[test]
    fn three_options_beat_random_tuples_on_average_and_their_starts_always() {
        let (s, wt) = posterior(100, 3);
        let set = SampleSet::new(&s, &wt, FEATURES, 1.0).unwrap();
        // Summed over the worlds: the synthesis minus the best of as many random tuples as it
        // has evaluations (near the ceiling ln 3 a lucky random tuple can win in one world,
        // as for pairs: synthesis.rs's test of the same name).
        let mut gain = 0.0f32;
        for (i, sc) in [
            Scenario::Overtaking,
            Scenario::Merge,
            Scenario::Roundabout,
            Scenario::Intersection,
        ]
        .into_iter()
        .enumerate()
        {
            let k = 3;
            let w = world(sc);
            let mut cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
            cfg.horizon = 80;
            cfg.seed = 20 + i as u64;
            let h = 80;
            let mut out = Out::new(k, h);
            let r = run(&w, &cfg, k, &s, &wt, &mut out).unwrap();
            // Independent: the states follow the car's dynamics from the ego state, and the
            // best-of-3 information of the returned features is the reported value.
            let mut totals = Vec::new();
            for o in 0..k {
                let x0 = State::from_slice(&out.states[o * (h + 1) * 4..][..4]).unwrap();
                assert_eq!(x0, *w.ego());
                let phi = check_option(&w, &out, o, h);
                for (a, b) in phi.iter().zip(&r.totals[o]) {
                    assert!(
                        (a - b).abs() <= 1e-3 * (1.0 + a.abs()),
                        "{phi:?} {:?}",
                        r.totals
                    );
                }
                totals.extend_from_slice(&r.totals[o]);
            }
            let ig = choice_information(&set, &totals, ChoiceKind::BestOf).unwrap();
            assert!((ig - r.value).abs() < 1e-5, "{ig} {}", r.value);
            assert!(r.value <= libm::logf(3.0) + 1e-6);
            // Its own starts, and 150 random control tuples of the same world (the same
            // budget of evaluations as the synthesis).
            let mut arena = vec![0.0f32; ChoiceWork::floats_needed(k, h)];
            let mut work = ChoiceWork::new(&mut arena);
            let mut prep = prepare_choice(&w, &set, &cfg, k, &mut work).unwrap();
            let n = prep.problem.dimension();
            let (lo, hi) = (prep.lower, prep.upper);
            let (mut tl, mut tu, mut t) = (vec![0.0f32; n], vec![0.0f32; n], vec![0.0; n]);
            unit_box(&lo[..n], &hi[..n], &mut tl, &mut tu);
            let mut x = vec![0.0f32; n];
            let mut own = Rng::stream(cfg.seed, StreamId::QUERY);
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
            std::println!("{sc:?}: synthesised {} random best {best}", r.value);
            gain += r.value - best;
            // Deterministic.
            let mut again = Out::new(k, h);
            assert_eq!(run(&w, &cfg, k, &s, &wt, &mut again).unwrap(), r);
            assert_eq!(again.states, out.states);
        }
        std::println!("summed gain over random search: {gain}");
        assert!(gain > 0.0, "summed gain over random search {gain}");
    }

    #[test]
    fn bad_input_is_rejected_and_writes_nothing() {
        let (s, wt) = posterior(20, 4);
        let sc = Scenario::Intersection;
        let w = world(sc);
        let mut base = SynthesisConfig::for_vehicle(&w.config().vehicle);
        base.horizon = 40;
        base.evaluations = 10;
        let h = 40;
        let mut cases: Vec<(SynthesisConfig, usize, Error)> = Vec::new();
        cases.push((base, 1, Error::InvalidArgument));
        cases.push((base, 0, Error::InvalidArgument));
        cases.push((base, MAX_CHOICE + 1, Error::CapacityExceeded));
        let mut c = base;
        c.objective = Acquisition::VolumeRemoval;
        cases.push((c, 3, Error::InvalidArgument));
        let mut c = base;
        c.intervals = 0;
        cases.push((c, 3, Error::InvalidArgument));
        let mut c = base;
        c.control_lower.steer = f32::NAN;
        cases.push((c, 3, Error::NonFinite));
        let mut c = base;
        c.horizon = 500;
        cases.push((c, 3, Error::CapacityExceeded));
        for (cfg, k, err) in cases {
            let mut out = Out::new(MAX_CHOICE + 1, h);
            out.states.fill(7.0);
            let r = run(&w, &cfg, k, &s, &wt, &mut out);
            assert_eq!(r.err(), Some(err), "{cfg:?} K = {k}");
            assert!(out.states.iter().all(|&v| v == 7.0));
            assert!(out.phi.iter().all(|&v| v == 0.0));
        }
        // A too short output buffer or workspace; a posterior of dimension 4; NaN samples.
        let mut out = Out::new(3, h);
        out.phi.truncate(3 * h * 5 - 1);
        assert_eq!(
            run(&w, &base, 3, &s, &wt, &mut out).err(),
            Some(Error::BufferTooSmall)
        );
        assert!(out.states.iter().all(|&v| v == 0.0));
        let mut arena = vec![0.0f32; ChoiceWork::floats_needed(3, h) - 1];
        let set = SampleSet::new(&s, &wt, FEATURES, 1.0).unwrap();
        let mut out = Out::new(3, h);
        let mut scratch = Box::new(ChoiceSynthesisScratch::BLANK);
        let r = synthesize_choice(
            &w,
            &set,
            &base,
            3,
            &mut ChoiceWork::new(&mut arena),
            out.bufs(),
            &mut scratch,
        );
        assert_eq!(r.err(), Some(Error::BufferTooSmall));
        let s4: Vec<f32> = s.iter().take(4 * 20).copied().collect();
        let set4 = SampleSet::new(&s4, &wt, 4, 1.0).unwrap();
        let mut arena = vec![0.0f32; ChoiceWork::floats_needed(3, h)];
        let r = synthesize_choice(
            &w,
            &set4,
            &base,
            3,
            &mut ChoiceWork::new(&mut arena),
            out.bufs(),
            &mut scratch,
        );
        assert_eq!(r.err(), Some(Error::DimensionMismatch));
        assert!(out.states.iter().all(|&v| v == 0.0));
    }
}

//! Sampled alternatives of a demonstration (issue 20; APReL's `Demonstration` against
//! sampled trajectories): `n` random trajectories of a world from its current state, the
//! trajectories a demonstrated one is preferred to. Each alternative is a control sequence
//! in the synthesis' parameterisation (thesis section 5.4: `K` piecewise-constant controls
//! `[δ, a]`, step `t` using interval `⌊t·K/H⌋`), every control drawn uniformly in the
//! synthesis' control box from the stream `Rng::stream(seed, StreamId::ALTERNATIVES)`
//! (alternative 0's `2K` values first), driven through the kinematic bicycle
//! ([`crate::sim::vehicle::step`]) from the world's ego state, against the world's NPC
//! simulated once against the nominal ego (the synthesis' NPC convention), with
//! `φ_t = φ(x_{t+1}, npc_{t+1})` (the trajectory convention) and `Φ = Σ_t φ_t` summed in step
//! order (eq. 5.3, as [`crate::features::TrajectoryView::phi_total`]). Bounded: `n·H` steps
//! of the ego and of the NPC. Deterministic from the seed.

use super::adjoint::{control, interval_of};
use super::synthesis::{NominalNpc, SynthesisConfig, MAX_VARIABLES};
use crate::features::{FeatureMap, FEATURES};
use crate::math::copy_prefix;
use crate::rng::{Rng, StreamId};
use crate::sim::vehicle::{step, ACTION_DIM, STATE_DIM};
use crate::sim::World;
use crate::{Error, Result};

/// Where [`sample_alternatives`] writes the alternatives, in the packed form of the
/// learner's trajectories (each of `H` steps, alternative `c` first at `c·H·4`, `c·H·2`,
/// `c·H·5`): post-step states `x_1..x_H` (`n·H·4` floats), controls (`n·H·2`), per-step
/// features (`n·H·5`) and the shared NPC states after each step (`H·4`, or empty: then not
/// written). Longer buffers are fine.
#[derive(Debug)]
pub struct AlternativeBuffers<'o> {
    /// Post-step states.
    pub states: &'o mut [f32],
    /// Controls.
    pub controls: &'o mut [f32],
    /// Per-step features.
    pub phi: &'o mut [f32],
    /// NPC states after each step (may be empty).
    pub npc: &'o mut [f32],
}

impl AlternativeBuffers<'_> {
    /// [`Error::BufferTooSmall`] unless every buffer holds `n` alternatives of `h` steps.
    pub fn check(&self, n: usize, h: usize) -> Result<()> {
        let ok = self.states.len() >= n * h * STATE_DIM
            && self.controls.len() >= n * h * ACTION_DIM
            && self.phi.len() >= n * h * FEATURES
            && (self.npc.is_empty() || self.npc.len() >= h * STATE_DIM);
        if ok {
            Ok(())
        } else {
            Err(Error::BufferTooSmall)
        }
    }
}

/// The feature totals `Φ_c` of `n = totals.len() / 5` alternatives of `h` steps (module
/// documentation) from `world`'s current state, with the control box and intervals of
/// `cfg` and the stream of `seed`, into `totals` (row-major `n × 5`); the trajectories
/// themselves into `out` if given (checked first). The same arguments give the same bits
/// with and without `out`.
///
/// # Errors
/// Checked before anything is written: as [`SynthesisConfig::validate`] for `world`'s car
/// (the control box, `1 ≤ K ≤ MAX_INTERVALS`; the horizon is `h` here, not `cfg`'s, and
/// `K` is taken as `min(K, h)`; the objective is not used);
/// [`Error::InvalidArgument`] for `h == 0` or `totals.len()` not a multiple of 5;
/// [`Error::BufferTooSmall`] for short `out` buffers; [`Error::NonFinite`] for a
/// non-finite ego or NPC state on the way (then `totals` and `out` may hold partial values,
/// the caller discards them).
pub fn sample_alternatives(
    world: &World,
    cfg: &SynthesisConfig,
    h: usize,
    seed: u64,
    totals: &mut [f32],
    mut out: Option<AlternativeBuffers<'_>>,
) -> Result<()> {
    let wc = world.config();
    let p = wc.vehicle;
    if h == 0 || totals.len() % FEATURES != 0 {
        return Err(Error::InvalidArgument);
    }
    // The control box and intervals of `cfg` (its objective and horizon do not matter here).
    let mut c = *cfg;
    c.horizon = u32::try_from(h).map_err(|_| Error::CapacityExceeded)?;
    c.intervals = c.intervals.min(c.horizon);
    c.objective = super::Acquisition::InformationGain;
    c.validate(&p, wc.horizon)?;
    let n = totals.len() / FEATURES;
    if let Some(o) = out.as_ref() {
        o.check(n, h)?;
    }
    let start = *world.ego();
    start.validate()?;
    let features = FeatureMap::for_speed_limit(wc.speed_limit)?;
    let k = c.intervals as usize;
    let (lo, hi) = (c.control_lower.to_array(), c.control_upper.to_array());
    let mut rng = Rng::stream(seed, StreamId::ALTERNATIVES);
    for (a, total) in totals.chunks_exact_mut(FEATURES).enumerate() {
        // The alternative's 2K controls, interval-major, each uniform in its box.
        let mut u = [0.0f32; MAX_VARIABLES];
        for (i, v) in u.iter_mut().take(ACTION_DIM * k).enumerate() {
            let j = i % ACTION_DIM;
            *v = rng.uniform_in(
                lo.get(j).copied().unwrap_or(0.0),
                hi.get(j).copied().unwrap_or(0.0),
            );
        }
        total.fill(0.0);
        let (mut ego, mut npc) = (start, NominalNpc::new(world, &start));
        for t in 0..h {
            let action = control(&u, interval_of(t, h, k));
            let other = npc.next_state()?;
            ego = step(&p, &ego, &action);
            ego.validate()?;
            let phi = features.phi_on(world.road(), &ego, &other);
            total.iter_mut().zip(phi).for_each(|(o, v)| *o += v);
            if let Some(o) = out.as_mut() {
                let row = a * h + t;
                let put = |dst: &mut [f32], at: usize, src: &[f32]| {
                    copy_prefix(dst.get_mut(at..).unwrap_or(&mut []), src);
                };
                put(o.states, row * STATE_DIM, &ego.to_array());
                put(o.controls, row * ACTION_DIM, &action.to_array());
                put(o.phi, row * FEATURES, &phi);
                if a == 0 {
                    put(o.npc, t * STATE_DIM, &other.to_array());
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn world() -> World {
        crate::query::synthesis::tests::world(Scenario::Overtaking)
    }

    /// The totals are the step-order sums of the written features, the same with and without
    /// the buffers, the features are φ of the written states and NPC states, the controls
    /// piecewise constant in the box, and the states the bicycle driven by them.
    #[test]
    fn alternatives_are_rollouts_of_boxed_piecewise_constant_controls() {
        let w = world();
        let cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
        let (n, h) = (3, 20);
        let mut totals = vec![0.0f32; n * FEATURES];
        let mut again = totals.clone();
        let (mut s, mut u, mut f, mut q) = (
            vec![0.0; n * h * 4],
            vec![0.0; n * h * 2],
            vec![0.0; n * h * 5],
            vec![0.0; h * 4],
        );
        let out = AlternativeBuffers {
            states: &mut s,
            controls: &mut u,
            phi: &mut f,
            npc: &mut q,
        };
        sample_alternatives(&w, &cfg, h, 7, &mut totals, Some(out)).unwrap();
        sample_alternatives(&w, &cfg, h, 7, &mut again, None).unwrap();
        assert_eq!(totals, again);
        let fm = FeatureMap::for_speed_limit(w.config().speed_limit).unwrap();
        let p = w.config().vehicle;
        let (lo, hi) = (cfg.control_lower.to_array(), cfg.control_upper.to_array());
        let k = cfg.intervals as usize;
        for a in 0..n {
            let mut sum = [0.0f32; FEATURES];
            let mut ego = *w.ego();
            for t in 0..h {
                let r = a * h + t;
                let act = crate::sim::vehicle::Action::new(u[2 * r], u[2 * r + 1]);
                for j in 0..2 {
                    assert!(u[2 * r + j] >= lo[j] && u[2 * r + j] <= hi[j]);
                }
                if t > 0 && interval_of(t, h, k) == interval_of(t - 1, h, k) {
                    assert_eq!(&u[2 * r..2 * r + 2], &u[2 * r - 2..2 * r]);
                }
                ego = step(&p, &ego, &act);
                assert_eq!(&s[4 * r..4 * r + 4], &ego.to_array());
                let other = crate::sim::vehicle::State::from_slice(&q[4 * t..4 * t + 4]).unwrap();
                let phi = fm.phi(w.road(), &ego, &act, &other).unwrap();
                assert_eq!(&f[5 * r..5 * r + 5], &phi);
                (0..5).for_each(|i| sum[i] += phi[i]);
            }
            assert_eq!(&totals[5 * a..5 * a + 5], &sum);
        }
        // Distinct alternatives, and another seed gives others.
        assert_ne!(&totals[..5], &totals[5..10]);
        sample_alternatives(&w, &cfg, h, 8, &mut again, None).unwrap();
        assert_ne!(totals, again);
    }

    #[test]
    fn bad_arguments_are_refused_before_anything_is_written() {
        let w = world();
        let cfg = SynthesisConfig::for_vehicle(&w.config().vehicle);
        let mut totals = [9.0f32; 10];
        assert_eq!(
            sample_alternatives(&w, &cfg, 0, 1, &mut totals, None),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            sample_alternatives(&w, &cfg, 5, 1, &mut totals[..7], None),
            Err(Error::InvalidArgument)
        );
        let mut bad = cfg;
        bad.control_upper.steer = f32::NAN;
        assert!(sample_alternatives(&w, &bad, 5, 1, &mut totals, None).is_err());
        let (mut s, mut u, mut f) = (vec![0.0; 2 * 5 * 4 - 1], vec![0.0; 20], vec![0.0; 50]);
        let out = AlternativeBuffers {
            states: &mut s,
            controls: &mut u,
            phi: &mut f,
            npc: &mut [],
        };
        assert_eq!(
            sample_alternatives(&w, &cfg, 5, 1, &mut totals, Some(out)),
            Err(Error::BufferTooSmall)
        );
        assert_eq!(totals, [9.0; 10]);
    }
}

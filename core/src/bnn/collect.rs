//! Training data from ConSim (issue 8, item 5): transitions `(x, u, x')` of the ego car —
//! state `x = [x, y, heading, speed]` (m, m, rad, m/s), action `u = [steer, accel]` (rad,
//! m/s²) — gathered by driving a [`World`] with random actions, with a scripted [`Expert`]
//! (thesis section 3.3), or with the expert perturbed by random actions, into a [`Dataset`]
//! (thesis section 4.2: the dynamics model is learnt from observed transitions).

use super::dataset::Dataset;
use crate::rng::{Rng, StreamId};
use crate::sim::vehicle::{Action, ACTION_DIM, STATE_DIM};
use crate::sim::{Expert, World};
use crate::{Error, Result};

/// Most episodes one [`collect`] call may run.
pub const MAX_EPISODES: usize = 1 << 16;

/// How [`collect`] chooses each action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Collection {
    /// Episodes to run (`1..=MAX_EPISODES`); episode `e` starts with `World::reset(seed + e)`.
    pub episodes: usize,
    /// Probability in `[0, 1]` of a random action instead of the expert's (1 = random only;
    /// without an expert every action is random).
    pub random_prob: f32,
    /// Random actions are uniform in `±fraction ·` the vehicle's bounds (`(0, 1]`).
    pub random_fraction: f32,
    /// Seed of the resets and of the random actions (stream `BNN_COLLECT`).
    pub seed: u64,
}

/// Drives `world` for `how.episodes` episodes (each until [`World::done`], at most the
/// scenario horizon) and appends every ego transition to `data` until it is full. Returns
/// the number of transitions appended. With `expert = None` all actions are random.
///
/// Bounded work: `episodes × horizon` steps.
///
/// # Errors
/// [`Error::DimensionMismatch`] unless `data` holds `D = 4`, `U = 2` transitions;
/// [`Error::InvalidArgument`] for `episodes` outside `1..=MAX_EPISODES`, `random_prob`
/// outside `[0, 1]` or `random_fraction` outside `(0, 1]`. Nothing is changed then. Errors of
/// [`World::step`] / [`Dataset::push_transition`] (not expected for finite states) stop the
/// collection; the transitions stored before stay.
pub fn collect(
    world: &mut World,
    mut expert: Option<&mut Expert>,
    how: &Collection,
    data: &mut Dataset,
) -> Result<usize> {
    let l = data.layout();
    if l.state_dim != STATE_DIM || l.action_dim != ACTION_DIM {
        return Err(Error::DimensionMismatch);
    }
    if how.episodes == 0
        || how.episodes > MAX_EPISODES
        || !(0.0..=1.0).contains(&how.random_prob)
        || !(how.random_fraction > 0.0 && how.random_fraction <= 1.0)
    {
        return Err(Error::InvalidArgument);
    }
    let mut rng = Rng::stream(how.seed, StreamId::BNN_COLLECT);
    let p = world.config().vehicle;
    let (ms, ma) = (
        how.random_fraction * p.max_steer,
        how.random_fraction * p.max_accel,
    );
    let horizon = world.config().horizon;
    let mut added = 0usize;
    for e in 0..how.episodes {
        world.reset(how.seed.wrapping_add(e as u64));
        for _ in 0..horizon {
            if world.done() || data.len() >= l.capacity {
                break;
            }
            // One uniform draw decides, so the random stream advances the same way whatever
            // the expert does.
            let random = rng.uniform() < how.random_prob;
            let a = match expert.as_deref_mut() {
                Some(ex) if !random => ex.act(world),
                _ => Action::new(rng.uniform_in(-ms, ms), rng.uniform_in(-ma, ma)),
            };
            let x = world.ego().to_array();
            world.step(&a)?;
            data.push_transition(&x, &a.to_array(), &world.ego().to_array())?;
            added += 1;
        }
    }
    Ok(added)
}

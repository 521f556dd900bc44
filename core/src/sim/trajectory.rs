//! A fixed-capacity trajectory τ = (x_t, u_t, npc_t) of ConSim (thesis sections 4.1, 5.1),
//! in caller-chosen storage: `Trajectory<[Step; N]>` owns `N` steps (heapless style, see
//! [`Trajectory::new`]), `Trajectory<&mut [Step]>` borrows a caller buffer
//! ([`Trajectory::over`]).
//!
//! Step `t` holds the action `u_t` taken at time `t` together with the ego and NPC states it
//! led to, `x_{t+1}` and `npc_{t+1}` (the states reached after the step); the states at time
//! 0 are kept separately ([`Trajectory::start`]). So every action influences the features of
//! its own step (Sadigh's convention: features of the states after each control), and
//! `Φ = Σ_t φ(x_{t+1}, u_t, npc_{t+1})` (eq. 5.3, computed by the `features` module).
//!
//! Recording ([`Trajectory::record_actions`], [`Trajectory::record_expert`]) checks the
//! capacity and inputs first and works on a copy of the world, which is written back only on
//! success: a failed call leaves both the world and the trajectory unchanged.

use super::expert::Expert;
use super::vehicle::{Action, State};
use super::world::World;
use crate::{Error, Result};

/// One recorded step: the action and the ego and NPC states it led to.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C)]
pub struct Step {
    /// Ego state after the step.
    pub ego: State,
    /// Action taken (as given, before clamping; the world clamps it).
    pub action: Action,
    /// NPC state after the step.
    pub npc: State,
}

impl Step {
    /// All zeros.
    pub const ZERO: Step = Step {
        ego: State::new(0.0, 0.0, 0.0, 0.0),
        action: Action::new(0.0, 0.0),
        npc: State::new(0.0, 0.0, 0.0, 0.0),
    };
}

/// A trajectory over storage `S` (`[Step; N]` or `&mut [Step]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trajectory<S> {
    start_ego: State,
    start_npc: State,
    len: usize,
    steps: S,
}

impl<const N: usize> Trajectory<[Step; N]> {
    /// An empty trajectory with room for `N` steps.
    pub const fn new() -> Self {
        Trajectory {
            start_ego: State::new(0.0, 0.0, 0.0, 0.0),
            start_npc: State::new(0.0, 0.0, 0.0, 0.0),
            len: 0,
            steps: [Step::ZERO; N],
        }
    }
}

impl<const N: usize> Default for Trajectory<[Step; N]> {
    fn default() -> Self {
        Self::new()
    }
}

impl<'a> Trajectory<&'a mut [Step]> {
    /// An empty trajectory recording into the caller's buffer (capacity `buf.len()`).
    pub fn over(buf: &'a mut [Step]) -> Self {
        Trajectory {
            start_ego: State::default(),
            start_npc: State::default(),
            len: 0,
            steps: buf,
        }
    }
}

impl<S: AsRef<[Step]> + AsMut<[Step]>> Trajectory<S> {
    /// Maximum number of steps.
    pub fn capacity(&self) -> usize {
        self.steps.as_ref().len()
    }

    /// Number of recorded steps.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no step is recorded.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The recorded steps.
    pub fn steps(&self) -> &[Step] {
        let s = self.steps.as_ref();
        &s[..self.len.min(s.len())]
    }

    /// Ego and NPC states at time 0.
    pub fn start(&self) -> (State, State) {
        (self.start_ego, self.start_npc)
    }

    /// Empties the trajectory and sets its time-0 states.
    pub fn clear(&mut self, start_ego: State, start_npc: State) {
        self.start_ego = start_ego;
        self.start_npc = start_npc;
        self.len = 0;
    }

    /// Appends a step.
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] when full; [`Error::NonFinite`] for a non-finite value.
    /// Nothing changes on error.
    pub fn push(&mut self, step: Step) -> Result<()> {
        step.ego.validate()?;
        step.action.validate()?;
        step.npc.validate()?;
        let len = self.len;
        let slot = self
            .steps
            .as_mut()
            .get_mut(len)
            .ok_or(Error::CapacityExceeded)?;
        *slot = step;
        self.len = len + 1;
        Ok(())
    }

    /// Steps `world` with `actions` in order, from its current state, recording every step
    /// (the trajectory is cleared first and starts at the world's current states). Stops
    /// early when the episode ends; returns the number of steps taken.
    ///
    /// # Errors
    /// [`Error::Empty`] for no actions, [`Error::BufferTooSmall`] if `actions.len()` exceeds
    /// the capacity, [`Error::NonFinite`] for a non-finite action, [`Error::InvalidArgument`]
    /// if the episode is already over. World and trajectory are unchanged on error.
    pub fn record_actions(&mut self, world: &mut World, actions: &[Action]) -> Result<usize> {
        if actions.is_empty() {
            return Err(Error::Empty);
        }
        if actions.len() > self.capacity() {
            return Err(Error::BufferTooSmall);
        }
        for u in actions {
            u.validate()?;
        }
        if world.done() {
            return Err(Error::InvalidArgument);
        }
        let mut w = *world;
        let buf = self.steps.as_mut();
        let mut n = 0;
        for (u, slot) in actions.iter().zip(buf.iter_mut()) {
            let info = w.step(u)?;
            *slot = Step {
                ego: *w.ego(),
                action: *u,
                npc: w.npc_state(),
            };
            n += 1;
            if info.done {
                break;
            }
        }
        self.start_ego = *world.ego();
        self.start_npc = world.npc_state();
        self.len = n;
        *world = w;
        Ok(n)
    }

    /// Lets `expert` drive `world` from its current state until the episode ends (horizon or
    /// collision), recording every step (the trajectory is cleared first). Returns the number
    /// of steps.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if the steps left in the episode exceed the capacity,
    /// [`Error::InvalidArgument`] if the episode is already over. World, expert and trajectory
    /// are unchanged on error.
    pub fn record_expert(&mut self, world: &mut World, expert: &mut Expert) -> Result<usize> {
        if world.done() {
            return Err(Error::InvalidArgument);
        }
        let left = world.steps_left() as usize;
        if left > self.capacity() {
            return Err(Error::BufferTooSmall);
        }
        let mut w = *world;
        let mut e = expert.clone();
        let buf = self.steps.as_mut();
        let mut n = 0;
        for slot in buf.iter_mut().take(left) {
            let u = e.act(&w);
            let info = w.step(&u)?;
            *slot = Step {
                ego: *w.ego(),
                action: u,
                npc: w.npc_state(),
            };
            n += 1;
            if info.done {
                break;
            }
        }
        self.start_ego = *world.ego();
        self.start_npc = world.npc_state();
        self.len = n;
        *world = w;
        *expert = e;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn push_and_capacity() {
        let mut t: Trajectory<[Step; 2]> = Trajectory::new();
        assert!(t.is_empty());
        t.push(Step::ZERO).unwrap();
        t.push(Step::ZERO).unwrap();
        let before = t;
        assert_eq!(t.push(Step::ZERO), Err(Error::CapacityExceeded));
        assert_eq!(t, before);
        let mut bad = Step::ZERO;
        bad.action.accel = f32::NAN;
        let mut u: Trajectory<[Step; 4]> = Trajectory::new();
        assert_eq!(u.push(bad), Err(Error::NonFinite));
        assert!(u.is_empty());
    }

    #[test]
    fn record_actions_matches_manual_stepping_and_fails_cleanly() {
        let cfg = Scenario::Overtaking.config();
        let mut w = World::new(&cfg).unwrap();
        w.reset(3);
        let actions: Vec<Action> = (0..20).map(|k| Action::new(0.01 * k as f32, 0.5)).collect();
        let mut manual = w;
        let mut want = Vec::new();
        for u in &actions {
            manual.step(u).unwrap();
            want.push(Step {
                ego: *manual.ego(),
                action: *u,
                npc: manual.npc_state(),
            });
        }
        let mut buf = [Step::ZERO; 32];
        let mut t = Trajectory::over(&mut buf);
        let mut w2 = w;
        assert_eq!(t.record_actions(&mut w2, &actions), Ok(20));
        assert_eq!(t.steps(), &want[..]);
        assert_eq!(w2, manual);
        assert_eq!(t.start().0, *w.ego());

        // Errors: nothing changes.
        let (wb, tb) = (w2, t.steps().to_vec());
        let mut bad = actions.clone();
        bad[7].steer = f32::NAN;
        assert_eq!(t.record_actions(&mut w2, &bad), Err(Error::NonFinite));
        assert_eq!(t.record_actions(&mut w2, &[]), Err(Error::Empty));
        let long = vec![Action::default(); 33];
        assert_eq!(t.record_actions(&mut w2, &long), Err(Error::BufferTooSmall));
        assert_eq!(w2, wb);
        assert_eq!(t.steps(), &tb[..]);
    }
}

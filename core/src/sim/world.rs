//! The Gym-like ConSim world (thesis section 3.1: "the same interface as OpenAI Gym"):
//! [`World::reset`]`(seed)` and [`World::step`]`(action) -> (observation, done, info)`.
//!
//! One step, in order: (1) check the action (finite), (2) the ego car moves by the kinematic
//! bicycle ([`super::vehicle::step`], action clamped), (3) the NPC moves by the IDM with the
//! ego's *pre-step* state as possible leader ([`Npc::step`]), (4) collision of the two boxes
//! at their new states ([`super::collision`]), (5) `t += 1`. The episode is done after
//! `horizon` steps or at the first collision. A `World` is a small `Copy` value (no arena).

use super::collision::cars_collide;
use super::config::{ExpertRule, Goal, Observation, WorldConfig, WorldSource};
use super::npc::{IdmParams, Npc};
use super::vehicle::{self, Action, State, VehicleParams};
use crate::rng::{Rng, StreamId};
use crate::road::{Path, Road};
use crate::{Error, Result};
use libm::sqrtf;

/// What one step reports besides the observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct StepInfo {
    /// Steps taken since the reset (after this one).
    pub t: u32,
    /// The episode is over (horizon reached or collision).
    pub done: bool,
    /// The two cars' boxes overlap.
    pub collided: bool,
    /// The ego's centre is on the road.
    pub on_road: bool,
    /// The ego has reached its scenario's goal ([`World::completed`]).
    pub completed: bool,
}

/// A world: its description (road, routes, goal, constants) and the current ego and NPC
/// states.
///
/// No byte of a world is padding (explicit `pad` fields down to the pieces of its paths,
/// checked at compile time below), so equal worlds are byte-equal in caller memory and their
/// bytes can be saved or checksummed (issue 14, item 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct World {
    cfg: WorldConfig,
    ego: State,
    npc: Npc,
    t: u32,
    collided: bool,
    /// Always zero: the three bytes that would otherwise be padding.
    pad: [u8; 3],
}

// No padding byte: each size is the sum of its fields' sizes (the road's and paths' own
// checks are in `crate::road`).
const _: () = assert!(
    size_of::<World>()
        == size_of::<WorldConfig>()
            + size_of::<State>()
            + size_of::<Npc>()
            + size_of::<u32>()
            + size_of::<bool>()
            + 3
);
const _: () = assert!(
    size_of::<WorldConfig>()
        == size_of::<Road>()
            + 2 * size_of::<Path>()
            + size_of::<Goal>()
            + size_of::<ExpertRule>()
            + size_of::<f32>()
            + size_of::<VehicleParams>()
            + size_of::<IdmParams>()
            + size_of::<u32>()
            + size_of::<State>()
            + 5 * size_of::<f32>()
            + size_of::<Observation>()
);
const _: () = assert!(size_of::<Goal>() == size_of::<u32>() + 4 * size_of::<f32>());
const _: () = assert!(size_of::<ExpertRule>() == size_of::<u32>() + 3 * size_of::<f32>());
const _: () = assert!(size_of::<Observation>() == size_of::<u32>());
const _: () = assert!(size_of::<State>() == 4 * size_of::<f32>());
const _: () = assert!(size_of::<Npc>() == 3 * size_of::<f32>());
const _: () = assert!(size_of::<VehicleParams>() == 6 * size_of::<f32>());
const _: () = assert!(size_of::<IdmParams>() == 8 * size_of::<f32>());

impl World {
    /// A world with a blank description ([`WorldConfig::BLANK`]): what a world in caller
    /// memory is built over in place by [`World::init`]. Not a usable world.
    pub const BLANK: World = World {
        cfg: WorldConfig::BLANK,
        ego: State::new(0.0, 0.0, 0.0, 0.0),
        npc: Npc {
            s: 0.0,
            speed: 0.0,
            desired_speed: 0.0,
        },
        t: 0,
        collided: false,
        pad: [0; 3],
    };

    /// The world `source` describes (a [`WorldConfig`], or a scenario preset:
    /// [`crate::scenario::ScenarioConfig`], [`crate::scenario::Scenario`]), reset with seed 0.
    ///
    /// # Errors
    /// As [`WorldSource::world_config`] and [`WorldConfig::validate`].
    pub fn new(source: &impl WorldSource) -> Result<World> {
        let mut w = World::BLANK;
        w.init(source)?;
        Ok(w)
    }

    /// Makes this the world `source` describes, reset with seed 0, building the ~1.9 KB
    /// description in place ([`WorldSource::world_config_into`]): a world inside an object in
    /// caller memory is made without a copy of it on the stack (issue 14, item 1). On error
    /// the world is left [`World::BLANK`].
    ///
    /// # Errors
    /// As [`World::new`].
    pub fn init(&mut self, source: &impl WorldSource) -> Result<()> {
        let built = source
            .world_config_into(&mut self.cfg)
            .and_then(|()| self.cfg.validate());
        if let Err(e) = built {
            *self = World::BLANK;
            return Err(e);
        }
        self.reset(0);
        Ok(())
    }

    /// Starts a new episode: start states from the configuration with the seed's jitter
    /// (stream `SIM`; module [`super::scenario`]). The same seed gives the same bits.
    pub fn reset(&mut self, seed: u64) {
        let c = &self.cfg;
        let mut rng = Rng::stream(seed, StreamId::SIM);
        let mut sym = |h: f32| h * (2.0 * rng.uniform() - 1.0);
        let ds = sym(c.npc_position_jitter);
        let dv = sym(c.npc_speed_jitter);
        let de = sym(c.ego_speed_jitter);
        let v_npc = c.npc_speed + dv;
        self.npc = Npc {
            s: c.npc_start + ds,
            speed: v_npc,
            desired_speed: v_npc,
        };
        self.ego = c.ego_start;
        self.ego.speed = crate::math::clamp_to(c.ego_start.speed + de, 0.0, c.vehicle.max_speed);
        self.t = 0;
        self.collided = false;
    }

    /// One step with `action` (module documentation), writing nothing on error.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN/inf action; [`Error::InvalidArgument`] if the episode
    /// is over ([`World::done`]; call [`World::reset`]). The world is unchanged on error.
    pub fn step(&mut self, action: &Action) -> Result<StepInfo> {
        action.validate()?;
        if self.done() {
            return Err(Error::InvalidArgument);
        }
        let p = &self.cfg.vehicle;
        let ego = vehicle::step(p, &self.ego, action);
        let npc = self.npc.step(
            &self.cfg.npc_route,
            &self.cfg.idm,
            p.dt,
            &self.ego,
            p.length,
            p.width,
        );
        self.ego = ego;
        self.npc = npc;
        self.collided = cars_collide(&self.ego, &self.npc_state(), p.length, p.width);
        self.t += 1;
        Ok(self.info())
    }

    /// As [`World::step`], also writing the observation to `obs` (see
    /// [`World::observation`]) — the Gym `step(action) -> (observation, done, info)`.
    ///
    /// # Errors
    /// As [`World::step`], plus [`Error::BufferTooSmall`] if `obs` is shorter than the
    /// observation (checked first). Nothing changes on error.
    pub fn step_observe(&mut self, action: &Action, obs: &mut [f32]) -> Result<StepInfo> {
        if obs.len() < self.cfg.observation.len() {
            return Err(Error::BufferTooSmall);
        }
        let info = self.step(action)?;
        self.observation(obs)?;
        Ok(info)
    }

    /// The current step report.
    pub fn info(&self) -> StepInfo {
        StepInfo {
            t: self.t,
            done: self.done(),
            collided: self.collided,
            on_road: self.cfg.road.query(self.ego.position()).on_road,
            completed: self.completed(),
        }
    }

    /// Whether the episode is over: `t ≥ horizon` or a collision happened.
    pub fn done(&self) -> bool {
        self.collided || self.t >= self.cfg.horizon
    }

    /// Steps left before the horizon.
    pub fn steps_left(&self) -> u32 {
        self.cfg.horizon.saturating_sub(self.t)
    }

    /// Whether the ego has reached its goal ([`WorldConfig::goal`]) and not collided.
    pub fn completed(&self) -> bool {
        if self.collided {
            return false;
        }
        let (e, n) = (&self.ego, self.npc_state());
        let on_road = || self.cfg.road.query(e.position()).on_road;
        self.cfg
            .goal
            .reached(e, &n, self.cfg.vehicle.length, on_road)
    }

    /// Writes the configured observation to `out` and returns its length: `[x, y, θ, v,
    /// y_npc]`, `[x, y, θ, v, d_npc]` or `[x, y, θ, v, x_npc, y_npc]` (m, rad, m/s).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `out` is shorter than the observation; `out` is then
    /// untouched.
    pub fn observation(&self, out: &mut [f32]) -> Result<usize> {
        let (obs, n) = self.observe();
        let dst = out.get_mut(..n).ok_or(Error::BufferTooSmall)?;
        for (d, v) in dst.iter_mut().zip(obs) {
            *d = v;
        }
        Ok(n)
    }

    /// The observation as a fixed array and its length.
    pub fn observe(&self) -> ([f32; Observation::MAX_LEN], usize) {
        let e = &self.ego;
        let n = self.npc_state();
        let mut o = [e.x, e.y, e.heading, e.speed, 0.0, 0.0];
        match self.cfg.observation {
            Observation::NpcY => o[4] = n.y,
            Observation::NpcDistance => {
                let (dx, dy) = (n.x - e.x, n.y - e.y);
                o[4] = sqrtf(dx * dx + dy * dy);
            }
            Observation::NpcXY => {
                o[4] = n.x;
                o[5] = n.y;
            }
        }
        (o, self.cfg.observation.len())
    }

    /// Replaces the ego state (for replays or custom starts); the NPC and time stay.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite state, [`Error::InvalidArgument`] for a speed
    /// outside `[0, v_max]`. Nothing changes on error.
    pub fn set_ego(&mut self, s: &State) -> Result<()> {
        s.validate()?;
        if !(0.0..=self.cfg.vehicle.max_speed).contains(&s.speed) {
            return Err(Error::InvalidArgument);
        }
        self.ego = *s;
        Ok(())
    }

    /// The ego state.
    pub const fn ego(&self) -> &State {
        &self.ego
    }

    /// The NPC's route state (arc length, speed).
    pub const fn npc(&self) -> &Npc {
        &self.npc
    }

    /// The NPC's car state `[x, y, θ, v]`.
    pub fn npc_state(&self) -> State {
        self.npc.state(&self.cfg.npc_route)
    }

    /// Steps since the reset.
    pub const fn t(&self) -> u32 {
        self.t
    }

    /// Whether a collision has happened in this episode.
    pub const fn collided(&self) -> bool {
        self.collided
    }

    /// The configuration.
    pub const fn config(&self) -> &WorldConfig {
        &self.cfg
    }

    /// The road.
    pub const fn road(&self) -> &Road {
        &self.cfg.road
    }

    /// The ego's base route ([`WorldConfig::ego_route`]).
    pub const fn ego_route(&self) -> &Path {
        &self.cfg.ego_route
    }

    /// The NPC's route ([`WorldConfig::npc_route`]).
    pub const fn npc_route(&self) -> &Path {
        &self.cfg.npc_route
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn reset_is_deterministic_and_seeds_differ() {
        let cfg = Scenario::Merge.config();
        let mut a = World::new(&cfg).unwrap();
        let mut b = a;
        a.reset(11);
        b.reset(11);
        assert_eq!(a, b);
        b.reset(12);
        assert_ne!(a.npc(), b.npc());
        let mut c = cfg;
        c.npc_position_jitter = 0.0;
        c.npc_speed_jitter = 0.0;
        c.ego_speed_jitter = 0.0;
        let mut w = World::new(&c).unwrap();
        w.reset(99);
        assert_eq!(*w.ego(), c.ego_start);
        assert_eq!(w.npc().s, c.npc_start);
    }

    #[test]
    fn step_follows_vehicle_and_rejects_bad_actions() {
        let cfg = Scenario::Overtaking.config();
        let mut w = World::new(&cfg).unwrap();
        w.reset(5);
        let before = w;
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            assert_eq!(w.step(&Action::new(bad, 0.0)), Err(Error::NonFinite));
            assert_eq!(w.step(&Action::new(0.0, bad)), Err(Error::NonFinite));
        }
        assert_eq!(w, before);
        let u = Action::new(0.05, 1.0);
        let info = w.step(&u).unwrap();
        assert_eq!(*w.ego(), vehicle::step(&cfg.vehicle, before.ego(), &u));
        assert_eq!(info.t, 1);
        assert!(!info.done && !info.collided && info.on_road);
        let mut short = [0.0f32; 4];
        assert_eq!(w.observation(&mut short), Err(Error::BufferTooSmall));
        assert_eq!(short, [0.0; 4]);
        let mut o = [0.0f32; 6];
        assert_eq!(w.observation(&mut o), Ok(5));
        assert_eq!(o[..4], w.ego().to_array());
        assert_eq!(o[4], w.npc_state().y);
        let snap = w;
        assert_eq!(w.step_observe(&u, &mut short), Err(Error::BufferTooSmall));
        assert_eq!(w, snap);
    }

    #[test]
    fn horizon_and_collision_end_the_episode() {
        let mut cfg = Scenario::Overtaking.config();
        cfg.horizon = 3;
        let mut w = World::new(&cfg).unwrap();
        for _ in 0..3 {
            w.step(&Action::default()).unwrap();
        }
        assert!(w.done());
        let snap = w;
        assert_eq!(w.step(&Action::default()), Err(Error::InvalidArgument));
        assert_eq!(w, snap);
        // Full throttle into the slower car ahead: collision, done.
        let cfg = Scenario::Overtaking.config();
        let mut w = World::new(&cfg).unwrap();
        let mut hit = false;
        for _ in 0..cfg.horizon {
            let info = w.step(&Action::new(0.0, 5.0)).unwrap();
            if info.collided {
                hit = true;
                assert!(info.done && !info.completed);
                break;
            }
        }
        assert!(hit);
    }

    #[test]
    fn observations_by_kind() {
        let mut cfg = Scenario::Roundabout.config();
        let w = World::new(&cfg).unwrap();
        let (o, n) = w.observe();
        assert_eq!(n, 5);
        let npc = w.npc_state();
        let d = ((npc.x - w.ego().x).powi(2) + (npc.y - w.ego().y).powi(2)).sqrt();
        assert!((o[4] - d).abs() < 1e-4);
        cfg.observation = Observation::NpcXY;
        let w = World::new(&cfg).unwrap();
        let (o, n) = w.observe();
        assert_eq!((n, o[4], o[5]), (6, npc.x, npc.y));
    }
}

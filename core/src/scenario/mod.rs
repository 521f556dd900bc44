//! The five driving scenarios of ConSim as **presets** of a world's description (thesis
//! chapter 3, figures 3.1–3.6; sections 4.5 and 6.2–6.3): each scenario is one file giving its
//! road (lanes and borders as [`crate::road`] paths), the NPC's route, the ego's start,
//! route and goal, its speed limit and observation, and its scripted expert's rule. Adding a
//! scenario is one new file plus a line in the registry ([`Scenario`], [`Scenario::preset`]).
//!
//! | scenario | ego start | NPC (route, start, speed) | v_max |
//! |---|---|---|---|
//! | Overtaking | (0, 0), 0 rad, 12 m/s, right lane | slower car ahead in the right lane, x = 30 m, 8 m/s | 15 m/s |
//! | FourLanes | (0, 0), 0 rad, 12 m/s, lane 0 | slower car ahead in lane 0, x = 30 m, 8 m/s | 15 m/s |
//! | Merge | (0, −4), 0 rad, 12 m/s, merging lane | car on the main lane, x = 8 m, 11 m/s | 13 m/s |
//! | Intersection | (−50, −2), 0 rad, 10 m/s, eastbound | crossing car northbound, y = −40 m, 8 m/s | 10 m/s |
//! | Roundabout | (−22, −20), 0 rad, 9 m/s, entry lane | car on the ring's outer lane, 35 m before the entry point, 8 m/s | 10 m/s |
//!
//! Roads (dimensions from [`Geometry`]), x to the east, y to the north, right-hand traffic:
//! - **Overtaking**: two lanes along +x at y = 0 (right) and y = w; borders y = −w/2, 3w/2.
//! - **FourLanes**: four lanes along +x at y = 0, w, 2w, 3w; borders y = −w/2, 7w/2.
//! - **Merge**: a main lane at y = 0 and a merging lane at y = −w that ends: it runs
//!   straight up to `merge_start`, then tapers linearly into the main lane, meeting it at
//!   `merge_end`. The lower border follows the taper.
//! - **Intersection**: an east–west road (lanes y = −w/2 eastbound, y = +w/2 westbound)
//!   crossing a north–south road (x = +w/2 northbound, x = −w/2 southbound) in a w·2 × w·2
//!   box at the origin; the four corner kerbs are the borders. Inside the box only the
//!   east–west lanes count as lanes (the ego's road direction stays defined).
//! - **Roundabout**: a two-lane ring turning counter-clockwise around the origin (lane
//!   centres at radius R and R − w, island border at R − 3w/2, outer border at R + w/2), an
//!   entry lane from the west at y = −R meeting the ring tangentially at (0, −R), and an exit
//!   lane leaving it tangentially at (0, R) towards the west.
//!
//! Every reset draws, from the seed's `SIM` stream, uniform offsets of at most
//! `npc_position_jitter` (default 3 m) on the NPC start, `npc_speed_jitter` (0.5 m/s) on its
//! speed and `ego_speed_jitter` (0.5 m/s) on the ego's start speed. Horizon H = 148 steps of
//! dt = 0.1 s (section 4.5.1).
//!
//! ```
//! use consim_core::scenario::Scenario;
//! use consim_core::sim::{Expert, ExpertStyle, Step, Trajectory, World};
//! use consim_core::features::Features;
//! let cfg = Scenario::Overtaking.config();
//! let mut world = World::new(&cfg).unwrap();
//! world.reset(7);
//! let mut expert = Expert::new(&ExpertStyle::default_for(Scenario::Overtaking), 7).unwrap();
//! let mut traj: Trajectory<[Step; 148]> = Trajectory::new();
//! let n = traj.record_expert(&mut world, &mut expert).unwrap();
//! assert_eq!(n, 148);
//! assert!(world.completed() && !world.collided());
//! let phi = Features::new(&cfg).unwrap().sum(traj.steps(), 0, n).unwrap();
//! assert!(phi.iter().all(|v| v.is_finite()));
//! ```

mod four_lanes;
mod intersection;
mod merge;
mod overtaking;
mod preset;
mod roundabout;

pub use preset::{Defaults, Geometry, Preset};

use crate::features::FeatureConfig;
use crate::road::{Path, Road};
use crate::sim::config::{validate_constants, Constants};
use crate::sim::{Observation, State, VehicleParams, WorldConfig, WorldSource};
use crate::Result;

/// The five driving scenarios of ConSim (thesis figures 3.1–3.6): the registry of presets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Scenario {
    /// Two-lane overtaking of a slower car (sections 4.5.1, 6.2; figure 3.3).
    Overtaking = 0,
    /// Four lanes: pass a slower car by moving two lanes over (figure 3.1b).
    FourLanes = 1,
    /// Lane merge: the ego's lane ends; merge next to a car on the main lane (4.5.2, 3.4).
    Merge = 2,
    /// Intersection with a crossing car (figure 3.5).
    Intersection = 3,
    /// Roundabout with a car on the ring (sections 4.5.3, 6.3; figure 3.6).
    Roundabout = 4,
}

impl Scenario {
    /// All scenarios in id order.
    pub const ALL: [Scenario; 5] = [
        Scenario::Overtaking,
        Scenario::FourLanes,
        Scenario::Merge,
        Scenario::Intersection,
        Scenario::Roundabout,
    ];

    /// The scenario with id `id` (0..=4, the discriminants), `None` otherwise.
    pub const fn from_u32(id: u32) -> Option<Scenario> {
        match id {
            0 => Some(Scenario::Overtaking),
            1 => Some(Scenario::FourLanes),
            2 => Some(Scenario::Merge),
            3 => Some(Scenario::Intersection),
            4 => Some(Scenario::Roundabout),
            _ => None,
        }
    }

    /// The preset of this scenario (the registry: one line per scenario file).
    pub const fn preset(self) -> &'static Preset {
        match self {
            Scenario::Overtaking => &overtaking::PRESET,
            Scenario::FourLanes => &four_lanes::PRESET,
            Scenario::Merge => &merge::PRESET,
            Scenario::Intersection => &intersection::PRESET,
            Scenario::Roundabout => &roundabout::PRESET,
        }
    }

    /// A short lower-case name (`"overtaking"`, `"four_lanes"`, ...).
    pub const fn name(self) -> &'static str {
        self.preset().name
    }

    /// The default configuration of this scenario (module table).
    pub fn config(self) -> ScenarioConfig {
        ScenarioConfig::default_for(self)
    }

    /// Per-step features φ(x, u) of section 6.2 with this scenario's default configuration
    /// (see [`crate::features::Features::phi`]). Builds the road on every call: for loops,
    /// build [`crate::features::Features`] once.
    ///
    /// # Errors
    /// As [`crate::features::Features::phi`] (non-finite inputs).
    pub fn features(
        self,
        ego: &State,
        action: &crate::sim::Action,
        npc: &State,
    ) -> Result<[f32; crate::features::FEATURES]> {
        crate::features::Features::new(&self.config())?.phi(ego, action, npc)
    }
}

/// Everything that defines one scenario world: the preset, its dimensions, and the constants
/// a caller may change. `Copy`; [`ScenarioConfig::validate`] checks it;
/// [`WorldSource::world_config`] turns it into the simulator's [`WorldConfig`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioConfig {
    /// Which scenario.
    pub scenario: Scenario,
    /// Road dimensions.
    pub geometry: Geometry,
    /// Car and time-step constants (shared by ego and NPC).
    pub vehicle: VehicleParams,
    /// IDM constants of the NPC.
    pub idm: crate::sim::npc::IdmParams,
    /// Speed limit v_max (m/s): the speed feature's reference (section 6.2) and the expert's
    /// default cruise speed.
    pub speed_limit: f32,
    /// Episode length H in steps (default 148).
    pub horizon: u32,
    /// Ego start state before jitter.
    pub ego_start: State,
    /// NPC start: arc length along its route (m) before jitter.
    pub npc_start: f32,
    /// NPC start speed and IDM desired speed (m/s), > 0, before jitter.
    pub npc_speed: f32,
    /// Half range of the uniform NPC start offset drawn at reset (m).
    pub npc_position_jitter: f32,
    /// Half range of the uniform NPC speed offset drawn at reset (m/s).
    pub npc_speed_jitter: f32,
    /// Half range of the uniform ego start-speed offset drawn at reset (m/s).
    pub ego_speed_jitter: f32,
    /// Observation vector reported by the world.
    pub observation: Observation,
}

impl ScenarioConfig {
    /// Largest accepted horizon (steps).
    pub const MAX_HORIZON: u32 = WorldConfig::MAX_HORIZON;

    /// The documented defaults of `scenario` (module table).
    pub fn default_for(scenario: Scenario) -> ScenarioConfig {
        let g = Geometry::DEFAULT;
        let d = (scenario.preset().defaults)(&g);
        ScenarioConfig {
            scenario,
            geometry: g,
            vehicle: VehicleParams::DEFAULT,
            idm: crate::sim::npc::IdmParams::DEFAULT,
            speed_limit: d.speed_limit,
            horizon: 148,
            ego_start: d.ego_start,
            npc_start: d.npc_start,
            npc_speed: d.npc_speed,
            npc_position_jitter: 3.0,
            npc_speed_jitter: 0.5,
            ego_speed_jitter: 0.5,
            observation: d.observation,
        }
    }

    /// The feature constants of section 6.2 with this configuration's speed limit.
    pub const fn feature_config(&self) -> FeatureConfig {
        FeatureConfig::with_speed_limit(self.speed_limit)
    }

    /// Checks every part.
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] for an invalid geometry or speed limit; otherwise as
    /// [`WorldConfig::validate`] ([`crate::Error::NonFinite`] for a non-finite start state).
    pub fn validate(&self) -> Result<()> {
        self.geometry.validate()?;
        validate_constants(&Constants {
            vehicle: &self.vehicle,
            idm: &self.idm,
            horizon: self.horizon,
            ego_start: &self.ego_start,
            npc_start: self.npc_start,
            npc_speed: self.npc_speed,
            jitters: [
                self.npc_position_jitter,
                self.npc_speed_jitter,
                self.ego_speed_jitter,
            ],
            speed_limit: self.speed_limit,
        })?;
        self.feature_config().validate()
    }

    /// The road of this scenario.
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] if the geometry fails [`Geometry::validate`].
    pub fn road(&self) -> Result<Road> {
        let mut road = Road::BLANK;
        self.build_road(&mut road)?;
        Ok(road)
    }

    /// Builds the road of this scenario in place over `road` (no copy of the ~1.5 KB road on
    /// the stack; [`Road::build_with`]); on error `road` is unchanged.
    ///
    /// # Errors
    /// As [`ScenarioConfig::road`].
    pub fn build_road(&self, road: &mut Road) -> Result<()> {
        self.geometry.validate()?;
        (self.scenario.preset().road)(&self.geometry, road)
    }

    /// The route the NPC drives (its arc length is [`crate::sim::npc::Npc::s`]): the right
    /// lane (overtaking, four lanes), the main lane (merge), the northbound lane through the
    /// intersection, the ring's outer lane starting at the entry point (0, −R).
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] for an invalid geometry.
    pub fn npc_route(&self) -> Result<Path> {
        self.geometry.validate()?;
        (self.scenario.preset().npc_route)(&self.geometry)
    }

    /// The route of the ego's scripted expert before lane choices: the start lane
    /// (overtaking, four lanes), the merging lane, the eastbound lane, or entry lane → half
    /// of the ring (counter-clockwise from (0, −R) to (0, R)) → exit lane (roundabout).
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] for an invalid geometry.
    pub fn ego_route(&self) -> Result<Path> {
        self.geometry.validate()?;
        (self.scenario.preset().ego_route)(&self.geometry)
    }
}

impl WorldSource for ScenarioConfig {
    /// The simulator's description of this scenario world (road, routes, goal and expert rule
    /// from the preset, constants from `self`). Not validated: see [`WorldConfig::validate`].
    ///
    /// # Errors
    /// [`crate::Error::InvalidArgument`] for an invalid geometry.
    fn world_config(&self) -> Result<WorldConfig> {
        let mut w = WorldConfig::BLANK;
        self.world_config_into(&mut w)?;
        Ok(w)
    }

    /// [`WorldSource::world_config`] field by field in place: the road by
    /// [`ScenarioConfig::build_road`], the routes and constants by assignment (no ~1.9 KB
    /// description on the stack).
    fn world_config_into(&self, out: &mut WorldConfig) -> Result<()> {
        let p = self.scenario.preset();
        let g = &self.geometry;
        self.build_road(&mut out.road)?;
        out.ego_route = self.ego_route()?;
        out.npc_route = self.npc_route()?;
        out.goal = (p.goal)(g, &self.vehicle);
        out.expert = (p.expert)(g);
        out.speed_limit = self.speed_limit;
        out.vehicle = self.vehicle;
        out.idm = self.idm;
        out.horizon = self.horizon;
        out.ego_start = self.ego_start;
        out.npc_start = self.npc_start;
        out.npc_speed = self.npc_speed;
        out.npc_position_jitter = self.npc_position_jitter;
        out.npc_speed_jitter = self.npc_speed_jitter;
        out.ego_speed_jitter = self.ego_speed_jitter;
        out.observation = self.observation;
        Ok(())
    }

    fn speed_limit(&self) -> f32 {
        self.speed_limit
    }

    /// The road alone (after [`ScenarioConfig::validate`]): no routes, no world.
    fn road(&self) -> Result<Road> {
        self.validate()?;
        ScenarioConfig::road(self)
    }

    /// [`WorldSource::road`] built in place ([`ScenarioConfig::build_road`]).
    fn road_into(&self, out: &mut Road) -> Result<()> {
        self.validate()?;
        self.build_road(out)
    }
}

impl WorldSource for Scenario {
    /// The world of this scenario's default configuration.
    fn world_config(&self) -> Result<WorldConfig> {
        self.config().world_config()
    }

    fn world_config_into(&self, out: &mut WorldConfig) -> Result<()> {
        self.config().world_config_into(out)
    }

    fn road_into(&self, out: &mut Road) -> Result<()> {
        self.config().road_into(out)
    }

    fn speed_limit(&self) -> f32 {
        (self.preset().defaults)(&Geometry::DEFAULT).speed_limit
    }
}

#[cfg(test)]
mod tests;

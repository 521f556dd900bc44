//! Scenarios of ConSim and their configuration with documented defaults (thesis chapter 3,
//! figures 3.1–3.6; sections 4.5 and 6.2–6.3).
//!
//! | scenario | ego start | NPC (route, start, speed) | v_max |
//! |---|---|---|---|
//! | Overtaking | (0, 0), 0 rad, 12 m/s, right lane | slower car ahead in the right lane, x = 30 m, 8 m/s | 15 m/s |
//! | FourLanes | (0, 0), 0 rad, 12 m/s, lane 0 | slower car ahead in lane 0, x = 30 m, 8 m/s | 15 m/s |
//! | Merge | (0, −4), 0 rad, 12 m/s, merging lane | car on the main lane, x = 8 m, 11 m/s | 13 m/s |
//! | Intersection | (−50, −2), 0 rad, 10 m/s, eastbound | crossing car northbound, y = −40 m, 8 m/s | 10 m/s |
//! | Roundabout | (−22, −20), 0 rad, 9 m/s, entry lane | car on the ring's outer lane, 35 m before the entry point, 8 m/s | 10 m/s |
//!
//! Every reset draws, from the seed's `SIM` stream, uniform offsets of at most
//! `npc_position_jitter` (default 3 m) on the NPC start, `npc_speed_jitter` (0.5 m/s) on its
//! speed and `ego_speed_jitter` (0.5 m/s) on the ego's start speed. Horizon H = 148 steps of
//! dt = 0.1 s (section 4.5.1).

use super::npc::IdmParams;
use super::road::{Geometry, Path, Piece, Road};
use super::vehicle::{State, VehicleParams};
use crate::features::FeatureConfig;
use crate::{Error, Result};
use core::f32::consts::{FRAC_PI_2, PI};

/// The five driving scenarios of ConSim (thesis figures 3.1–3.6).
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

    /// A short lower-case name (`"overtaking"`, `"four_lanes"`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            Scenario::Overtaking => "overtaking",
            Scenario::FourLanes => "four_lanes",
            Scenario::Merge => "merge",
            Scenario::Intersection => "intersection",
            Scenario::Roundabout => "roundabout",
        }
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
        action: &super::vehicle::Action,
        npc: &State,
    ) -> Result<[f32; crate::features::FEATURES]> {
        crate::features::Features::new(&self.config())?.phi(ego, action, npc)
    }
}

/// Which observation vector [`World`](super::world::World) reports (thesis sections 4.5, 6.2,
/// 6.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Observation {
    /// `[x, y, θ, v, y_npc]` (overtaking and merge, sections 4.5.1, 6.2).
    NpcY = 0,
    /// `[x, y, θ, v, d_npc]`, d the centre distance (roundabout, section 4.5.3).
    NpcDistance = 1,
    /// `[x, y, θ, v, x_npc, y_npc]` (roundabout, section 6.3).
    NpcXY = 2,
}

impl Observation {
    /// Largest observation length.
    pub const MAX_LEN: usize = 6;

    /// The observation with id `id` (0..=2), `None` otherwise.
    pub const fn from_u32(id: u32) -> Option<Observation> {
        match id {
            0 => Some(Observation::NpcY),
            1 => Some(Observation::NpcDistance),
            2 => Some(Observation::NpcXY),
            _ => None,
        }
    }

    /// Number of values.
    pub const fn len(self) -> usize {
        match self {
            Observation::NpcY | Observation::NpcDistance => 5,
            Observation::NpcXY => 6,
        }
    }

    /// Never empty (always false; for clippy's `len_without_is_empty`).
    pub const fn is_empty(self) -> bool {
        false
    }
}

/// Everything that defines one scenario world. `Copy`; [`ScenarioConfig::validate`] checks it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioConfig {
    /// Which scenario.
    pub scenario: Scenario,
    /// Road dimensions.
    pub geometry: Geometry,
    /// Car and time-step constants (shared by ego and NPC).
    pub vehicle: VehicleParams,
    /// IDM constants of the NPC.
    pub idm: IdmParams,
    /// Reward-feature constants (section 6.2).
    pub features: FeatureConfig,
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
    pub const MAX_HORIZON: u32 = 100_000;

    /// The documented defaults of `scenario` (module table).
    pub fn default_for(scenario: Scenario) -> ScenarioConfig {
        let g = Geometry::DEFAULT;
        let (ego_start, npc_start, npc_speed, v_max, observation) = match scenario {
            Scenario::Overtaking => (
                State::new(0.0, 0.0, 0.0, 12.0),
                30.0 - g.road_start,
                8.0,
                15.0,
                Observation::NpcY,
            ),
            Scenario::FourLanes => (
                State::new(0.0, 0.0, 0.0, 12.0),
                30.0 - g.road_start,
                8.0,
                15.0,
                Observation::NpcY,
            ),
            Scenario::Merge => (
                State::new(0.0, -g.lane_width, 0.0, 12.0),
                8.0 - g.road_start,
                11.0,
                13.0,
                Observation::NpcY,
            ),
            Scenario::Intersection => (
                State::new(-50.0, -0.5 * g.lane_width, 0.0, 10.0),
                g.arm_length + g.lane_width - 40.0,
                8.0,
                10.0,
                Observation::NpcXY,
            ),
            Scenario::Roundabout => (
                State::new(-22.0, -g.ring_radius, 0.0, 9.0),
                2.0 * PI * g.ring_radius - 35.0,
                8.0,
                10.0,
                Observation::NpcDistance,
            ),
        };
        ScenarioConfig {
            scenario,
            geometry: g,
            vehicle: VehicleParams::DEFAULT,
            idm: IdmParams::DEFAULT,
            features: FeatureConfig::with_speed_limit(v_max),
            horizon: 148,
            ego_start,
            npc_start,
            npc_speed,
            npc_position_jitter: 3.0,
            npc_speed_jitter: 0.5,
            ego_speed_jitter: 0.5,
            observation,
        }
    }

    /// Checks every part.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite start state; [`Error::InvalidArgument`] for a
    /// horizon of 0 or above [`ScenarioConfig::MAX_HORIZON`], a non-positive NPC speed,
    /// negative or non-finite jitters, a start speed outside `[0, v_max]`, or an invalid
    /// geometry, vehicle, IDM or feature part.
    pub fn validate(&self) -> Result<()> {
        self.geometry.validate()?;
        self.vehicle.validate()?;
        self.idm.validate()?;
        self.features.validate()?;
        self.ego_start.validate()?;
        let jit = [
            self.npc_position_jitter,
            self.npc_speed_jitter,
            self.ego_speed_jitter,
        ];
        let ok = self.horizon > 0
            && self.horizon <= Self::MAX_HORIZON
            && self.npc_start.is_finite()
            && self.npc_speed.is_finite()
            && self.npc_speed > 0.0
            && jit.iter().all(|j| j.is_finite() && *j >= 0.0)
            && self.npc_speed > self.npc_speed_jitter
            && (0.0..=self.vehicle.max_speed).contains(&self.ego_start.speed);
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }

    /// The road of this scenario.
    ///
    /// # Errors
    /// As [`Road::build`].
    pub fn road(&self) -> Result<Road> {
        Road::build(self.scenario, &self.geometry)
    }

    /// The route the NPC drives (its arc length is [`super::npc::Npc::s`]): the right lane
    /// (overtaking, four lanes), the main lane (merge), the northbound lane through the
    /// intersection, the ring's outer lane starting at the entry point (0, −R).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for an invalid geometry.
    pub fn npc_route(&self) -> Result<Path> {
        let g = &self.geometry;
        g.validate()?;
        let w = g.lane_width;
        match self.scenario {
            Scenario::Overtaking | Scenario::FourLanes | Scenario::Merge => {
                Path::new(&[Piece::line([g.road_start, 0.0], [g.road_end, 0.0])])
            }
            Scenario::Intersection => {
                let e = w + g.arm_length;
                Path::new(&[Piece::line([0.5 * w, -e], [0.5 * w, e])])
            }
            Scenario::Roundabout => Path::circle([0.0, 0.0], g.ring_radius, -FRAC_PI_2),
        }
    }

    /// The route of the ego's scripted expert before lane choices: the start lane
    /// (overtaking, four lanes), the merging lane, the eastbound lane, or entry lane → half
    /// of the ring (counter-clockwise from (0, −R) to (0, R)) → exit lane (roundabout).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for an invalid geometry.
    pub fn ego_route(&self) -> Result<Path> {
        let g = &self.geometry;
        g.validate()?;
        let w = g.lane_width;
        match self.scenario {
            Scenario::Overtaking | Scenario::FourLanes => {
                Path::new(&[Piece::line([g.road_start, 0.0], [g.road_end, 0.0])])
            }
            Scenario::Merge => Path::new(&[
                Piece::line([g.road_start, -w], [g.merge_start, -w]),
                Piece::line([g.merge_start, -w], [g.merge_end, 0.0]),
                Piece::line([g.merge_end, 0.0], [g.road_end, 0.0]),
            ]),
            Scenario::Intersection => {
                let e = w + g.arm_length;
                Path::new(&[Piece::line([-e, -0.5 * w], [e, -0.5 * w])])
            }
            Scenario::Roundabout => {
                let r = g.ring_radius;
                Path::new(&[
                    Piece::line([-g.arm_length, -r], [0.0, -r]),
                    Piece::arc([0.0, 0.0], r, -FRAC_PI_2, PI),
                    Piece::line([0.0, r], [-g.arm_length, r]),
                ])
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip() {
        for s in Scenario::ALL {
            assert_eq!(Scenario::from_u32(s as u32), Some(s));
            assert!(s.config().validate().is_ok(), "{s:?}");
            assert_eq!(s.config().horizon, 148);
        }
        assert_eq!(Scenario::from_u32(5), None);
        assert_eq!(Scenario::from_u32(u32::MAX), None);
        for o in [
            Observation::NpcY,
            Observation::NpcDistance,
            Observation::NpcXY,
        ] {
            assert_eq!(Observation::from_u32(o as u32), Some(o));
        }
        assert_eq!(Observation::from_u32(3), None);
    }

    #[test]
    fn starts_are_on_their_routes_and_roads() {
        for s in Scenario::ALL {
            let c = s.config();
            let road = c.road().unwrap();
            let ego = c.ego_route().unwrap().project(c.ego_start.position());
            assert!(ego.distance < 1e-4, "{s:?}");
            assert!(road.query(c.ego_start.position()).on_road);
            let (p, _) = c.npc_route().unwrap().point_at(c.npc_start);
            assert!(road.query(p).on_road, "{s:?} {p:?}");
        }
    }

    #[test]
    fn invalid_configs_rejected() {
        let base = Scenario::Merge.config();
        let mut c = base;
        c.horizon = 0;
        assert_eq!(c.validate(), Err(Error::InvalidArgument));
        let mut c = base;
        c.npc_speed = -1.0;
        assert_eq!(c.validate(), Err(Error::InvalidArgument));
        let mut c = base;
        c.ego_start.x = f32::NAN;
        assert_eq!(c.validate(), Err(Error::NonFinite));
        let mut c = base;
        c.npc_position_jitter = f32::INFINITY;
        assert_eq!(c.validate(), Err(Error::InvalidArgument));
    }
}

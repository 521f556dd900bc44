//! What defines one ConSim world (thesis chapter 3): the road and the two routes, the goal,
//! the scripted expert's rule, the car and IDM constants, the horizon, the start states and
//! their random jitter, and the observation vector. The five thesis scenarios are presets of
//! this description ([`crate::scenario`]); a caller may also fill it from its own road
//! ([`crate::road::description`]).

use super::npc::IdmParams;
use super::vehicle::{State, VehicleParams};
use crate::road::{Path, Road};
use crate::{Error, Result};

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

/// The goal of the ego car ([`World::completed`](super::world::World::completed)); reached
/// only without a collision.
///
/// Laid out without padding bytes (`repr(u32)`: a 4-byte tag, then 16 bytes in both
/// variants), so that a world in caller memory has reproducible bytes (issue 14, item 4).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(u32)]
pub enum Goal {
    /// Ahead of the NPC by more than a car length, on the road (overtaking, four lanes).
    PassNpc {
        /// Always zero: makes this goal as long as [`Goal::Reach`] (no padding byte).
        pad: [u32; 4],
    },
    /// Beyond `x` (m) — east of it, or west if `westward` — within `half_width` (m) of the
    /// line `y` (merge: past the taper on the main lane; intersection: past the crossing;
    /// roundabout: on the exit road).
    Reach {
        /// The line to cross (m).
        x: f32,
        /// Centre of the band to be in (m).
        y: f32,
        /// Half width of the band (m), > 0.
        half_width: f32,
        /// Cross it towards −x instead of +x.
        westward: bool,
        /// Always zero: the three bytes that would otherwise be padding.
        pad: [u8; 3],
    },
}

impl Goal {
    /// [`Goal::PassNpc`].
    pub const PASS_NPC: Goal = Goal::PassNpc { pad: [0; 4] };
}

impl Goal {
    /// Whether `ego` has reached the goal, with the NPC at `npc`, car length `length` (m) and
    /// `on_road` the road's verdict on the ego's centre.
    pub fn reached(
        &self,
        ego: &State,
        npc: &State,
        length: f32,
        on_road: impl Fn() -> bool,
    ) -> bool {
        match *self {
            Goal::PassNpc { .. } => ego.x > npc.x + length && on_road(),
            Goal::Reach {
                x,
                westward,
                y,
                half_width,
                ..
            } => {
                let past = if westward { ego.x < x } else { ego.x > x };
                past && (ego.y - y).abs() < half_width
            }
        }
    }

    fn validate(&self) -> Result<()> {
        match *self {
            Goal::PassNpc { .. } => Ok(()),
            Goal::Reach {
                x, y, half_width, ..
            } => {
                if x.is_finite() && y.is_finite() && half_width.is_finite() && half_width > 0.0 {
                    Ok(())
                } else {
                    Err(Error::InvalidArgument)
                }
            }
        }
    }
}

/// Which scenario rule a scripted expert follows (module documentation), with the dimensions
/// of the road it needs ([`WorldConfig::expert`]; the rules are in [`super::expert`]).
///
/// Laid out without padding bytes (`repr(u32)`: a 4-byte tag, then 12 bytes in every
/// variant; the rules without dimensions carry `pad`, always zero; the constants
/// [`ExpertRule::OVERTAKE`], ... make them), so that a world in caller memory has
/// reproducible bytes (issue 14, item 4).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(u32)]
pub enum ExpertRule {
    /// Overtaking: over to the left lane (lane 1) and back to the right lane (lane 0); the
    /// lanes are the road's lanes `0, 1, …` at `y = i·w`.
    Overtake {
        /// Always zero.
        pad: [u32; 3],
    },
    /// Four lanes: lane by lane to the style's `target_lane`, and stay.
    ChangeLanes {
        /// Always zero.
        pad: [u32; 3],
    },
    /// Merge: the road's first lane is the main lane; merged once `y > −w/2`.
    Merge {
        /// Always zero.
        pad: [u32; 3],
    },
    /// Intersection: the ego route runs east along `y = −w/2`, the NPC north along
    /// `x = w/2`; the stop line is before the crossing box `x = −w`.
    Cross {
        /// Always zero.
        pad: [u32; 3],
    },
    /// Roundabout: gap acceptance at the ring's entry.
    Roundabout {
        /// Arc length of the ego route at the entry point onto the ring (m).
        entry_s: f32,
        /// x where the entry road's kerb meets the outer border (m, negative): the yield
        /// line is a car half length and 1 m before it.
        kerb_x: f32,
        /// Radius of the ring lane R (m): the NPC approaches the entry on the western half.
        ring_radius: f32,
    },
}

impl ExpertRule {
    /// [`ExpertRule::Overtake`].
    pub const OVERTAKE: ExpertRule = ExpertRule::Overtake { pad: [0; 3] };
    /// [`ExpertRule::ChangeLanes`].
    pub const CHANGE_LANES: ExpertRule = ExpertRule::ChangeLanes { pad: [0; 3] };
    /// [`ExpertRule::Merge`].
    pub const MERGE: ExpertRule = ExpertRule::Merge { pad: [0; 3] };
    /// [`ExpertRule::Cross`].
    pub const CROSS: ExpertRule = ExpertRule::Cross { pad: [0; 3] };

    /// [`Error::InvalidArgument`] unless the roundabout's dimensions are finite and its
    /// radius positive.
    pub fn validate(&self) -> Result<()> {
        match *self {
            ExpertRule::Roundabout {
                entry_s,
                kerb_x,
                ring_radius,
            } if !(entry_s.is_finite()
                && kerb_x.is_finite()
                && ring_radius.is_finite()
                && ring_radius > 0.0) =>
            {
                Err(Error::InvalidArgument)
            }
            _ => Ok(()),
        }
    }
}

/// Everything that defines one world. `Copy` (about 1.9 KB, most of it the road);
/// [`WorldConfig::validate`] checks it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldConfig {
    /// The road (lanes and borders).
    pub road: Road,
    /// The ego's base route (the scripted expert's route before lane choices).
    pub ego_route: Path,
    /// The route the NPC drives (its arc length is [`super::npc::Npc::s`]).
    pub npc_route: Path,
    /// The ego's goal.
    pub goal: Goal,
    /// The rule of the scripted expert ([`super::expert`]).
    pub expert: ExpertRule,
    /// Speed limit v_max (m/s) of the road: the expert's default cruise speed and the
    /// speed feature's reference (section 6.2).
    pub speed_limit: f32,
    /// Car and time-step constants (shared by ego and NPC).
    pub vehicle: VehicleParams,
    /// IDM constants of the NPC.
    pub idm: IdmParams,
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

impl WorldConfig {
    /// A description with no road and no routes ([`Road::BLANK`], [`Path::BLANK`]), the
    /// default constants and zero starts: the blank a world is built over in place
    /// ([`crate::sim::World::init`]). Not a valid description.
    pub const BLANK: WorldConfig = WorldConfig {
        road: Road::BLANK,
        ego_route: Path::BLANK,
        npc_route: Path::BLANK,
        goal: Goal::PASS_NPC,
        expert: ExpertRule::OVERTAKE,
        speed_limit: 0.0,
        vehicle: VehicleParams::DEFAULT,
        idm: IdmParams::DEFAULT,
        horizon: 0,
        ego_start: State::new(0.0, 0.0, 0.0, 0.0),
        npc_start: 0.0,
        npc_speed: 0.0,
        npc_position_jitter: 0.0,
        npc_speed_jitter: 0.0,
        ego_speed_jitter: 0.0,
        observation: Observation::NpcY,
    };

    /// Largest accepted horizon (steps).
    pub const MAX_HORIZON: u32 = 100_000;

    /// Checks every part.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a non-finite start state; [`Error::InvalidArgument`] for a
    /// horizon of 0 or above [`WorldConfig::MAX_HORIZON`], a non-positive NPC speed or speed
    /// limit, negative or non-finite jitters, a start speed outside `[0, v_max]`, a bad goal,
    /// or an invalid vehicle or IDM part.
    pub fn validate(&self) -> Result<()> {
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
        self.goal.validate()?;
        self.expert.validate()
    }
}

/// The constants of a world (everything but its road, routes, goal and expert rule), as
/// [`validate_constants`] checks them; borrowed from a [`WorldConfig`] or from a description
/// that builds one (a scenario preset), so both are checked by the same code without
/// building a road.
#[derive(Clone, Copy, Debug)]
pub struct Constants<'a> {
    /// Car and time-step constants.
    pub vehicle: &'a VehicleParams,
    /// IDM constants.
    pub idm: &'a IdmParams,
    /// Horizon H (steps).
    pub horizon: u32,
    /// Ego start state.
    pub ego_start: &'a State,
    /// NPC start arc length (m).
    pub npc_start: f32,
    /// NPC speed (m/s).
    pub npc_speed: f32,
    /// Jitters: NPC position (m), NPC speed (m/s), ego speed (m/s).
    pub jitters: [f32; 3],
    /// Speed limit (m/s).
    pub speed_limit: f32,
}

/// The checks of [`WorldConfig::validate`] on the constants `c`.
///
/// # Errors
/// As [`WorldConfig::validate`], without the goal and rule checks.
pub fn validate_constants(c: &Constants<'_>) -> Result<()> {
    c.vehicle.validate()?;
    c.idm.validate()?;
    c.ego_start.validate()?;
    let [npc_position_jitter, npc_speed_jitter, ego_speed_jitter] = c.jitters;
    let ok = c.horizon > 0
        && c.horizon <= WorldConfig::MAX_HORIZON
        && c.npc_start.is_finite()
        && c.npc_speed.is_finite()
        && c.npc_speed > 0.0
        && c.speed_limit.is_finite()
        && c.speed_limit > 0.0
        && [npc_position_jitter, npc_speed_jitter, ego_speed_jitter]
            .iter()
            .all(|j| j.is_finite() && *j >= 0.0)
        && c.npc_speed > npc_speed_jitter
        && (0.0..=c.vehicle.max_speed).contains(&c.ego_start.speed);
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidArgument)
    }
}

/// Anything that describes a world: a [`WorldConfig`] itself, or a scenario preset (the
/// `scenario` module's `ScenarioConfig` and `Scenario`, which build one). Lets
/// [`World::new`](super::world::World::new) and
/// [`ExpertStyle::default_for`](super::expert::ExpertStyle::default_for) take either.
pub trait WorldSource {
    /// The description of the world.
    ///
    /// # Errors
    /// As the source's own checks (e.g. an invalid road geometry).
    fn world_config(&self) -> Result<WorldConfig>;

    /// Speed limit v_max (m/s) of the world's road.
    fn speed_limit(&self) -> f32;

    /// The world's road alone, after the checks [`WorldSource::world_config`] and
    /// [`WorldConfig::validate`] would make (a source may override this to build the road
    /// without the rest of the world: less work and stack).
    ///
    /// # Errors
    /// As those two.
    fn road(&self) -> Result<Road> {
        let w = self.world_config()?;
        w.validate()?;
        Ok(w.road)
    }

    /// [`WorldSource::world_config`] written over `out` (the scenario presets build it there
    /// in place, so no ~1.9 KB description passes through the stack; this default copies).
    /// On error `out` holds a partly written description: callers start over or discard it.
    ///
    /// # Errors
    /// As [`WorldSource::world_config`].
    fn world_config_into(&self, out: &mut WorldConfig) -> Result<()> {
        *out = self.world_config()?;
        Ok(())
    }

    /// [`WorldSource::road`] written over `out` (in place for the scenario presets; this
    /// default copies). On error `out` may be partly written.
    ///
    /// # Errors
    /// As [`WorldSource::road`].
    fn road_into(&self, out: &mut Road) -> Result<()> {
        *out = self.road()?;
        Ok(())
    }
}

impl WorldSource for WorldConfig {
    fn world_config(&self) -> Result<WorldConfig> {
        Ok(*self)
    }

    fn speed_limit(&self) -> f32 {
        self.speed_limit
    }
}

impl<T: WorldSource> WorldSource for &T {
    fn world_config(&self) -> Result<WorldConfig> {
        (**self).world_config()
    }

    fn speed_limit(&self) -> f32 {
        (**self).speed_limit()
    }

    fn road(&self) -> Result<Road> {
        (**self).road()
    }

    fn world_config_into(&self, out: &mut WorldConfig) -> Result<()> {
        (**self).world_config_into(out)
    }

    fn road_into(&self, out: &mut Road) -> Result<()> {
        (**self).road_into(out)
    }
}

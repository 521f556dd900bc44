//! What a scenario file gives ([`Preset`]), the road dimensions the presets share
//! ([`Geometry`]) and the pieces of road they share (straight roads, the right lane).

use crate::road::{Path, Piece, Road};
use crate::sim::{ExpertRule, Goal, Observation, State, VehicleParams};
use crate::{Error, Result};

/// One scenario preset: what its file defines (module documentation).
#[derive(Clone, Copy, Debug)]
pub struct Preset {
    /// A short lower-case name (`"overtaking"`, ...).
    pub name: &'static str,
    /// Start states, NPC start and speed, speed limit and observation for dimensions `g`.
    pub defaults: fn(g: &Geometry) -> Defaults,
    /// Builds the road (lanes and borders) in place ([`Road::build_with`]; on error the road
    /// is unchanged).
    pub road: fn(g: &Geometry, road: &mut Road) -> Result<()>,
    /// The ego's base route (the expert's route before lane choices).
    pub ego_route: fn(g: &Geometry) -> Result<Path>,
    /// The NPC's route.
    pub npc_route: fn(g: &Geometry) -> Result<Path>,
    /// The ego's goal for car constants `v`.
    pub goal: fn(g: &Geometry, v: &VehicleParams) -> Goal,
    /// The scripted expert's rule.
    pub expert: fn(g: &Geometry) -> ExpertRule,
}

/// The per-scenario defaults of a [`ScenarioConfig`] (module table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Defaults {
    /// Ego start state before jitter.
    pub ego_start: State,
    /// NPC start arc length along its route (m).
    pub npc_start: f32,
    /// NPC speed (m/s).
    pub npc_speed: f32,
    /// Speed limit v_max (m/s).
    pub speed_limit: f32,
    /// Observation vector.
    pub observation: Observation,
}

/// Dimensions of the road of a scenario (m). Part of
/// [`super::ScenarioConfig`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Lane width w (m). Default 4 m (highway-env).
    pub lane_width: f32,
    /// Start of the straight roads (x, m). Default −50 m.
    pub road_start: f32,
    /// End of the straight roads (x, m). Default 500 m.
    pub road_end: f32,
    /// Merge: x where the merging lane starts to taper (m). Default 60 m.
    pub merge_start: f32,
    /// Merge: x where the merging lane has joined the main lane (m). Default 120 m.
    pub merge_end: f32,
    /// Intersection: length of each arm beyond the central box (m). Default 100 m.
    pub arm_length: f32,
    /// Roundabout: radius of the outer ring lane's centre R (m). Default 20 m.
    pub ring_radius: f32,
}

impl Default for Geometry {
    fn default() -> Self {
        Geometry::DEFAULT
    }
}

impl Geometry {
    /// The documented defaults.
    pub const DEFAULT: Geometry = Geometry {
        lane_width: 4.0,
        road_start: -50.0,
        road_end: 500.0,
        merge_start: 60.0,
        merge_end: 120.0,
        arm_length: 100.0,
        ring_radius: 20.0,
    };

    /// [`Error::InvalidArgument`] unless all values are finite, `lane_width` ∈ [2, 10],
    /// `road_start + 10 < road_end`, `road_start < merge_start < merge_end < road_end`,
    /// `arm_length > 0` and `ring_radius ≥ 2·lane_width`.
    pub fn validate(&self) -> Result<()> {
        let v = [
            self.lane_width,
            self.road_start,
            self.road_end,
            self.merge_start,
            self.merge_end,
            self.arm_length,
            self.ring_radius,
        ];
        let ok = v.iter().all(|x| x.is_finite())
            && (2.0..=10.0).contains(&self.lane_width)
            && self.road_start + 10.0 < self.road_end
            && self.road_start < self.merge_start
            && self.merge_start < self.merge_end
            && self.merge_end < self.road_end
            && self.arm_length > 0.0
            && self.ring_radius >= 2.0 * self.lane_width;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }

    /// Centre of lane `i` of the straight multi-lane roads: y = i·w (m).
    pub fn lane_y(&self, i: usize) -> f32 {
        i as f32 * self.lane_width
    }

    /// Roundabout: x where the entry road's upper kerb (y = −R + w/2) meets the outer border
    /// circle (radius R + w/2), negative (m).
    pub fn roundabout_kerb_x(&self) -> f32 {
        let ro = self.ring_radius + 0.5 * self.lane_width;
        let yk = self.ring_radius - 0.5 * self.lane_width;
        -libm::sqrtf((ro * ro - yk * yk).max(0.0))
    }
}

/// A path of one line piece from `a` to `b` (the straight lanes and borders of the presets).
pub(super) fn line(a: [f32; 2], b: [f32; 2]) -> Result<Path> {
    Path::new(&[Piece::line(a, b)])
}

/// The right lane `y = 0` from `road_start` to `road_end`: the straight roads' start lane and
/// the NPC's route on the straight roads and the merge.
pub(super) fn right_lane(g: &Geometry) -> Result<Path> {
    line([g.road_start, 0.0], [g.road_end, 0.0])
}

/// A straight road of `n` lanes along +x at `y = 0, w, …` with borders half a lane outside
/// (overtaking: 2, four lanes: 4).
pub(super) fn straight_road(g: &Geometry, n: usize, road: &mut Road) -> Result<()> {
    let w = g.lane_width;
    let h = 0.5 * w;
    let (x0, x1) = (g.road_start, g.road_end);
    let top = g.lane_y(n.saturating_sub(1)) + h;
    road.build_with(
        w,
        2,
        n,
        |i| match i {
            0 => line([x0, -h], [x1, -h]),
            _ => line([x1, top], [x0, top]),
        },
        |i| line([x0, g.lane_y(i)], [x1, g.lane_y(i)]),
    )
}

//! Intersection (thesis figure 3.5): an east–west road crossing a north–south road in a
//! 2w × 2w box at the origin; the ego drives east, a car crosses northbound.

use super::preset::{line, Defaults, Geometry, Preset};
use crate::road::{Path, Piece, Road};
use crate::sim::{ExpertRule, Goal, Observation, State};
use crate::Result;

/// The preset.
pub(super) const PRESET: Preset = Preset {
    name: "intersection",
    defaults,
    road,
    ego_route: |g| {
        let e = g.lane_width + g.arm_length;
        line([-e, -0.5 * g.lane_width], [e, -0.5 * g.lane_width])
    },
    npc_route: |g| {
        let e = g.lane_width + g.arm_length;
        line([0.5 * g.lane_width, -e], [0.5 * g.lane_width, e])
    },
    // Beyond the crossing box by a car length, in the eastbound lane.
    goal: |g, v| Goal::Reach {
        x: g.lane_width + v.length,
        westward: false,
        y: -(0.5 * g.lane_width),
        half_width: 0.5 * g.lane_width,
        pad: [0; 3],
    },
    expert: |_| ExpertRule::CROSS,
};

/// Ego at (−50, −w/2), 10 m/s eastbound; NPC northbound 40 m before the centre at 8 m/s;
/// v_max 10 m/s.
fn defaults(g: &Geometry) -> Defaults {
    Defaults {
        ego_start: State::new(-50.0, -0.5 * g.lane_width, 0.0, 10.0),
        npc_start: g.arm_length + g.lane_width - 40.0,
        npc_speed: 8.0,
        speed_limit: 10.0,
        observation: Observation::NpcXY,
    }
}

/// Six lanes (the east–west pair through the box, the four arms of the north–south road)
/// and the four corner kerbs.
fn road(g: &Geometry, road: &mut Road) -> Result<()> {
    let w = g.lane_width;
    let h = 0.5 * w;
    let e = w + g.arm_length;
    let corner = |sx: f32, sy: f32| {
        Path::new(&[
            Piece::line([sx * e, sy * w], [sx * w, sy * w]),
            Piece::line([sx * w, sy * w], [sx * w, sy * e]),
        ])
    };
    road.build_with(
        w,
        4,
        6,
        |i| match i {
            0 => corner(-1.0, -1.0),
            1 => corner(1.0, -1.0),
            2 => corner(1.0, 1.0),
            _ => corner(-1.0, 1.0),
        },
        |i| match i {
            0 => line([-e, -h], [e, -h]),
            1 => line([e, h], [-e, h]),
            2 => line([h, -e], [h, -w]),
            3 => line([h, w], [h, e]),
            4 => line([-h, e], [-h, w]),
            _ => line([-h, -w], [-h, -e]),
        },
    )
}

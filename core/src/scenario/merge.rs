//! Lane merge (thesis sections 4.5.2; figure 3.4): the ego's lane at y = −w runs straight up
//! to `merge_start`, then tapers into the main lane at y = 0, meeting it at `merge_end`; a
//! car drives on the main lane.

use super::preset::{line, right_lane, Defaults, Geometry, Preset};
use crate::road::{Path, Piece, Road};
use crate::sim::{ExpertRule, Goal, Observation, State};
use crate::Result;

/// The preset.
pub(super) const PRESET: Preset = Preset {
    name: "merge",
    defaults,
    road,
    ego_route,
    npc_route: right_lane,
    goal: |g, _| Goal::Reach {
        x: g.merge_end,
        westward: false,
        y: 0.0,
        half_width: 0.5 * g.lane_width,
        pad: [0; 3],
    },
    expert: |_| ExpertRule::MERGE,
};

/// Ego at (0, −w), 12 m/s on the merging lane; NPC on the main lane 8 m ahead at 11 m/s;
/// v_max 13 m/s.
fn defaults(g: &Geometry) -> Defaults {
    Defaults {
        ego_start: State::new(0.0, -g.lane_width, 0.0, 12.0),
        npc_start: 8.0 - g.road_start,
        npc_speed: 11.0,
        speed_limit: 13.0,
        observation: Observation::NpcY,
    }
}

/// Main lane and merging lane; the lower border follows the taper.
fn road(g: &Geometry, road: &mut Road) -> Result<()> {
    let w = g.lane_width;
    let h = 0.5 * w;
    let (x0, x1) = (g.road_start, g.road_end);
    let (ms, me) = (g.merge_start, g.merge_end);
    road.build_with(
        w,
        2,
        2,
        |i| match i {
            0 => line([x1, h], [x0, h]),
            _ => Path::new(&[
                Piece::line([x0, -w - h], [ms, -w - h]),
                Piece::line([ms, -w - h], [me, -h]),
                Piece::line([me, -h], [x1, -h]),
            ]),
        },
        |i| match i {
            0 => line([x0, 0.0], [x1, 0.0]),
            _ => Path::new(&[
                Piece::line([x0, -w], [ms, -w]),
                Piece::line([ms, -w], [me, 0.0]),
            ]),
        },
    )
}

/// The merging lane, its taper, then the main lane.
fn ego_route(g: &Geometry) -> Result<Path> {
    let w = g.lane_width;
    Path::new(&[
        Piece::line([g.road_start, -w], [g.merge_start, -w]),
        Piece::line([g.merge_start, -w], [g.merge_end, 0.0]),
        Piece::line([g.merge_end, 0.0], [g.road_end, 0.0]),
    ])
}

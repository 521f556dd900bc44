//! Roundabout (thesis sections 4.5.3, 6.3; figure 3.6): a two-lane ring turning
//! counter-clockwise around the origin, an entry lane from the west meeting it at (0, −R)
//! and an exit lane leaving it at (0, R); a car circles the ring's outer lane.

use super::preset::{line, Defaults, Geometry, Preset};
use crate::road::{Path, Piece, Road};
use crate::sim::{ExpertRule, Goal, Observation, State};
use crate::Result;
use core::f32::consts::{FRAC_PI_2, PI, TAU};
use libm::atan2f;

/// The preset.
pub(super) const PRESET: Preset = Preset {
    name: "roundabout",
    defaults,
    road,
    ego_route,
    npc_route: |g| Path::circle([0.0, 0.0], g.ring_radius, -FRAC_PI_2),
    // On the exit road, 5 m past the ring's exit point.
    goal: |g, _| Goal::Reach {
        x: -5.0,
        westward: true,
        y: g.ring_radius,
        half_width: 0.5 * g.lane_width,
        pad: [0; 3],
    },
    expert: |g| ExpertRule::Roundabout {
        entry_s: g.arm_length,
        kerb_x: g.roundabout_kerb_x(),
        ring_radius: g.ring_radius,
    },
};

/// Ego at (−22, −R), 9 m/s on the entry lane; NPC on the ring 35 m before the entry point at
/// 8 m/s; v_max 10 m/s.
fn defaults(g: &Geometry) -> Defaults {
    Defaults {
        ego_start: State::new(-22.0, -g.ring_radius, 0.0, 9.0),
        npc_start: 2.0 * PI * g.ring_radius - 35.0,
        npc_speed: 8.0,
        speed_limit: 10.0,
        observation: Observation::NpcDistance,
    }
}

/// Entry lane, the two ring lanes, exit lane; the island, the outer border south and north
/// of the entry/exit gap, and the kerb between entry and exit roads.
fn road(g: &Geometry, road: &mut Road) -> Result<()> {
    let w = g.lane_width;
    let h = 0.5 * w;
    let r = g.ring_radius;
    let ro = r + h;
    let xk = g.roundabout_kerb_x();
    let far = -g.arm_length;
    let ak = atan2f(-(r - h), xk); // lower kerb meeting point, in (−π, −π/2)
    road.build_with(
        w,
        3,
        4,
        |i| match i {
            0 => Path::circle([0.0, 0.0], r - w - h, 0.0),
            1 => Path::new(&[
                Piece::line([far, -ro], [0.0, -ro]),
                Piece::arc([0.0, 0.0], ro, -FRAC_PI_2, PI),
                Piece::line([0.0, ro], [far, ro]),
            ]),
            _ => Path::new(&[
                Piece::line([far, r - h], [xk, r - h]),
                Piece::arc([0.0, 0.0], ro, -ak, 2.0 * ak + TAU),
                Piece::line([xk, -(r - h)], [far, -(r - h)]),
            ]),
        },
        |i| match i {
            0 => line([far, -r], [0.0, -r]),
            1 => Path::circle([0.0, 0.0], r, -FRAC_PI_2),
            2 => Path::circle([0.0, 0.0], r - w, -FRAC_PI_2),
            _ => line([0.0, r], [far, r]),
        },
    )
}

/// Entry lane → half of the ring (counter-clockwise from (0, −R) to (0, R)) → exit lane.
fn ego_route(g: &Geometry) -> Result<Path> {
    let r = g.ring_radius;
    Path::new(&[
        Piece::line([-g.arm_length, -r], [0.0, -r]),
        Piece::arc([0.0, 0.0], r, -FRAC_PI_2, PI),
        Piece::line([0.0, r], [-g.arm_length, r]),
    ])
}

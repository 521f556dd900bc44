//! Overtaking (thesis sections 4.5.1, 6.2; figure 3.3): two lanes along +x; a slower car
//! ahead in the right lane; the ego passes it on the left lane and returns.

use super::preset::{right_lane, straight_road, Defaults, Geometry, Preset};
use crate::sim::{ExpertRule, Goal, Observation, State};

/// The preset.
pub(super) const PRESET: Preset = Preset {
    name: "overtaking",
    defaults,
    road: |g, road| straight_road(g, 2, road),
    ego_route: right_lane,
    npc_route: right_lane,
    goal: |_, _| Goal::PASS_NPC,
    expert: |_| ExpertRule::OVERTAKE,
};

/// Ego at (0, 0), 12 m/s in the right lane; NPC 30 m ahead at 8 m/s; v_max 15 m/s.
fn defaults(g: &Geometry) -> Defaults {
    Defaults {
        ego_start: State::new(0.0, 0.0, 0.0, 12.0),
        npc_start: 30.0 - g.road_start,
        npc_speed: 8.0,
        speed_limit: 15.0,
        observation: Observation::NpcY,
    }
}

//! Four lanes (thesis figure 3.1b): four lanes along +x; a slower car ahead in lane 0; the
//! ego passes it by moving two lanes over.

use super::preset::{right_lane, straight_road, Defaults, Geometry, Preset};
use crate::sim::{ExpertRule, Goal, Observation, State};

/// The preset.
pub(super) const PRESET: Preset = Preset {
    name: "four_lanes",
    defaults,
    road: |g, road| straight_road(g, 4, road),
    ego_route: right_lane,
    npc_route: right_lane,
    goal: |_, _| Goal::PASS_NPC,
    expert: |_| ExpertRule::CHANGE_LANES,
};

/// Ego at (0, 0), 12 m/s in lane 0; NPC 30 m ahead at 8 m/s; v_max 15 m/s.
fn defaults(g: &Geometry) -> Defaults {
    Defaults {
        ego_start: State::new(0.0, 0.0, 0.0, 12.0),
        npc_start: 30.0 - g.road_start,
        npc_speed: 8.0,
        speed_limit: 15.0,
        observation: Observation::NpcY,
    }
}

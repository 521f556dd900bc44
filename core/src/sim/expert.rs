//! Scripted experts of ConSim (thesis section 3.2: "preprogrammed experts for different
//! scenarios"; section 4.5.1: variability by injecting noise in the acceleration).
//!
//! Every expert is highway-env's cascade controller (`ControlledVehicle`) on a route chosen by
//! the scenario's rules, plus an IDM-style longitudinal law:
//! - lateral: `v_lat = −lateral/τ_lat`, `θ_ref = θ_route(s + v τ_pursuit) + clip(asin(v_lat/v),
//!   ±π/4)`, `θ̇ = wrap(θ_ref − θ)/τ_heading`, `δ = atan(2 tan(asin(clip(θ̇ (L/2)/v, ±1))))`;
//! - longitudinal: `a = min((v_target − v)/τ_acc, a_IDM(leader))` with the world's IDM
//!   constants and the style's time headway; a virtual stopped leader makes the car wait at
//!   a stop or yield line.
//!
//! Scenario rules (all stateless functions of the current world, so the expert is a policy):
//! - **Overtaking**: move to the left lane when the NPC is less than `lane_change_distance`
//!   ahead, return to the right lane once `return_gap` ahead of it.
//! - **FourLanes**: move lane by lane to `target_lane` (1..=3) when the NPC is less than
//!   `lane_change_distance` ahead, and stay.
//! - **Merge**: follow the merging lane; go over to the main lane once the NPC is at least
//!   `merge_gap` ahead or behind; follow the NPC with the IDM while it is ahead.
//! - **Intersection**: go if the ego can clear the crossing `time_margin` before the NPC
//!   reaches it (or the NPC has passed, or the ego is past the stop line), else wait at the
//!   stop line.
//! - **Roundabout**: the same gap acceptance at the ring's entry (yield line where the entry
//!   road meets the ring), then follow the ring and leave by the exit; follow the NPC with the
//!   IDM when it is ahead on the route.
//!
//! Noise: `accel_noise` (m/s², standard deviation) of Gaussian noise added to the
//! acceleration before clamping, from the seed's `EXPERT` stream.

use super::config::{ExpertRule, WorldSource};
use super::npc::leader_on_path;
use super::vehicle::{Action, State};
use super::world::World;
use crate::rng::{Rng, StreamId};
use crate::road::{wrap_angle, Path};
use crate::{Error, Result};
use core::f32::consts::{FRAC_PI_4, PI};
use libm::{asinf, atanf, roundf, tanf};

/// Style parameters of a scripted expert (thesis section 3.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpertStyle {
    /// Cruise speed (m/s).
    pub target_speed: f32,
    /// Desired time headway behind a leader (s).
    pub time_headway: f32,
    /// Overtaking/four lanes: start changing lanes when the NPC is this close ahead (m).
    pub lane_change_distance: f32,
    /// Overtaking: return to the right lane once this far ahead of the NPC (m, centres).
    pub return_gap: f32,
    /// Four lanes: the lane to end in (1..=3).
    pub target_lane: u32,
    /// Merge: centre distance to the NPC needed to merge (m).
    pub merge_gap: f32,
    /// Intersection/roundabout: time margin of gap acceptance (s).
    pub time_margin: f32,
    /// Standard deviation of the acceleration noise (m/s²); 0 = deterministic.
    pub accel_noise: f32,
    /// Speed time constant τ_acc (s). Default 0.6 (highway-env).
    pub tau_accel: f32,
    /// Lateral time constant τ_lat (s). Default 0.6 (highway-env).
    pub tau_lateral: f32,
    /// Heading time constant τ_heading (s). Default 0.2 (highway-env).
    pub tau_heading: f32,
    /// Look-ahead time of the route heading τ_pursuit (s). Default 0.1 (highway-env).
    pub tau_pursuit: f32,
}

impl ExpertStyle {
    /// The default style for the world `source` describes (a scenario, its configuration or
    /// a [`super::config::WorldConfig`]): [`ExpertStyle::with_target_speed`] of its speed
    /// limit.
    pub fn default_for(source: impl WorldSource) -> ExpertStyle {
        ExpertStyle::with_target_speed(source.speed_limit())
    }

    /// The default style with cruise speed `target_speed` (m/s): 1 s headway, lane change at
    /// 25 m, return at 12 m ahead, four lanes to lane 2, merge gap 15 m, time margin 1.5 s,
    /// acceleration noise 0.3 m/s², highway-env's time constants.
    pub const fn with_target_speed(target_speed: f32) -> ExpertStyle {
        ExpertStyle {
            target_speed,
            time_headway: 1.0,
            lane_change_distance: 25.0,
            return_gap: 12.0,
            target_lane: 2,
            merge_gap: 15.0,
            time_margin: 1.5,
            accel_noise: 0.3,
            tau_accel: 0.6,
            tau_lateral: 0.6,
            tau_heading: 0.2,
            tau_pursuit: 0.1,
        }
    }

    /// [`Error::InvalidArgument`] unless all values are finite, speeds and time constants
    /// positive, distances, headway, margin and noise non-negative, `target_lane ∈ 1..=3`.
    pub fn validate(&self) -> Result<()> {
        let pos = [
            self.target_speed,
            self.tau_accel,
            self.tau_lateral,
            self.tau_heading,
            self.tau_pursuit,
        ];
        let nonneg = [
            self.time_headway,
            self.lane_change_distance,
            self.return_gap,
            self.merge_gap,
            self.time_margin,
            self.accel_noise,
        ];
        let ok = pos.iter().all(|v| v.is_finite() && *v > 0.0)
            && nonneg.iter().all(|v| v.is_finite() && *v >= 0.0)
            && (1..=3).contains(&self.target_lane);
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }
}

/// A scripted expert: a style and its noise stream.
#[derive(Clone, Debug, PartialEq)]
pub struct Expert {
    style: ExpertStyle,
    rng: Rng,
}

/// Lane-keeping steering of the cascade controller on `route` (module documentation), rad.
pub fn steer_to_route(route: &Path, ego: &State, st: &ExpertStyle, length: f32) -> f32 {
    let pr = route.project(ego.position());
    let v = ego.speed.max(1.0);
    let (_, ahead) = route.point_at(pr.s + v * st.tau_pursuit);
    let lat_cmd = -pr.lateral / st.tau_lateral;
    let heading_ref = ahead + asinf((lat_cmd / v).clamp(-1.0, 1.0)).clamp(-FRAC_PI_4, FRAC_PI_4);
    let rate = wrap_angle(heading_ref - ego.heading) / st.tau_heading;
    let sb = ((0.5 * length) / v * rate).clamp(-0.99, 0.99);
    atanf(2.0 * tanf(asinf(sb)))
}

impl Expert {
    /// An expert of `style` with noise stream `EXPERT` of `seed`.
    ///
    /// # Errors
    /// As [`ExpertStyle::validate`].
    pub fn new(style: &ExpertStyle, seed: u64) -> Result<Expert> {
        style.validate()?;
        Ok(Expert {
            style: *style,
            rng: Rng::stream(seed, StreamId::EXPERT),
        })
    }

    /// The style.
    pub const fn style(&self) -> &ExpertStyle {
        &self.style
    }

    /// The action for the current state of `world` (always finite, within the bounds).
    /// Draws one normal number when `accel_noise > 0`.
    pub fn act(&mut self, world: &World) -> Action {
        let cfg = world.config();
        let st = &self.style;
        let p = &cfg.vehicle;
        let ego = world.ego();
        let npc = world.npc_state();
        let road = world.road();
        let w = road.lane_width();
        let idm = {
            let mut i = cfg.idm;
            i.time_headway = st.time_headway;
            i
        };
        // The nearest leader (gap m, speed m/s) over all candidates; then the route to follow.
        let mut leader: Option<(f32, f32)> = None;
        let mut take = |l: Option<(f32, f32)>| {
            if let Some((g, v)) = l {
                match leader {
                    Some((g0, _)) if g0 <= g => {}
                    _ => leader = Some((g, v)),
                }
            }
        };
        let lanes = road.lanes();
        let route: Path = match cfg.expert {
            ExpertRule::Overtake { .. } | ExpertRule::ChangeLanes { .. } => {
                let gap = npc.x - ego.x;
                let n_lanes = lanes.len().max(1);
                let desired = if matches!(cfg.expert, ExpertRule::Overtake { .. }) {
                    usize::from(gap < st.lane_change_distance && gap > -st.return_gap)
                } else if gap < st.lane_change_distance {
                    (st.target_lane as usize).min(n_lanes - 1)
                } else {
                    0
                };
                let current = (roundf(ego.y / w).max(0.0) as usize).min(n_lanes - 1);
                let target = match desired.cmp(&current) {
                    core::cmp::Ordering::Greater => current + 1,
                    core::cmp::Ordering::Less => current - 1,
                    core::cmp::Ordering::Equal => current,
                };
                for i in [current, target] {
                    if let Some(l) = lanes.get(i) {
                        let s = l.project(ego.position()).s;
                        take(leader_on_path(
                            l,
                            s,
                            &npc,
                            p.length,
                            p.width,
                            idm.lateral_margin,
                            idm.lookahead,
                        ));
                    }
                }
                lanes.get(target).copied().unwrap_or(*world.ego_route())
            }
            ExpertRule::Merge { .. } => {
                let dx = npc.x - ego.x;
                if dx > 0.0 {
                    take(Some((dx, npc.speed)));
                }
                let merged = ego.y > -0.5 * w;
                let safe = dx.abs() >= st.merge_gap;
                if merged || safe {
                    lanes.first().copied().unwrap_or(*world.ego_route())
                } else {
                    *world.ego_route()
                }
            }
            ExpertRule::Cross { .. } => {
                let route = *world.ego_route();
                let h = 0.5 * w;
                let reach = 0.5 * p.width + 0.5 * p.length + 1.0;
                let x_out = h + reach;
                let y_in = -h - reach;
                let y_out = -h + reach;
                let stop = -w - 0.5 * p.length - 1.0;
                let npc_past = npc.y > y_out;
                let committed = ego.x > stop + 0.5;
                let go = npc_past || committed || {
                    let t_ego = (x_out - ego.x) / ego.speed.max(0.5);
                    let t_npc = (y_in - npc.y).max(0.0) / npc.speed.max(0.1);
                    t_ego + st.time_margin < t_npc
                };
                if !go {
                    take(Some((stop - ego.x + idm.min_gap, 0.0)));
                }
                let s = route.project(ego.position()).s;
                take(leader_on_path(
                    &route,
                    s,
                    &npc,
                    p.length,
                    p.width,
                    idm.lateral_margin,
                    idm.lookahead,
                ));
                route
            }
            ExpertRule::Roundabout {
                entry_s,
                kerb_x,
                ring_radius,
            } => {
                let route = *world.ego_route();
                let s_e = route.project(ego.position()).s;
                let s_merge = entry_s;
                let s_yield = s_merge + kerb_x - 0.5 * p.length - 1.0;
                let ring = world.npc_route();
                let c = ring.length();
                let pos = {
                    let s = world.npc().s;
                    s - c * libm::floorf(s / c)
                };
                // NPC on the western half: approaching the entry point.
                let approaching = pos > PI * ring_radius;
                let committed = s_e > s_yield + 0.5;
                let go = !approaching || committed || {
                    let clear = s_merge + p.length + 1.0 - s_e;
                    let t_ego = clear / ego.speed.max(0.5);
                    let t_npc = (c - pos) / npc.speed.max(0.1);
                    t_ego + st.time_margin < t_npc
                };
                if !go {
                    take(Some((s_yield - s_e + idm.min_gap, 0.0)));
                }
                take(leader_on_path(
                    &route,
                    s_e,
                    &npc,
                    p.length,
                    p.width,
                    idm.lateral_margin,
                    idm.lookahead,
                ));
                route
            }
        };
        let steer = steer_to_route(&route, ego, st, p.length);
        let cruise = (st.target_speed - ego.speed) / st.tau_accel;
        let follow = match leader {
            Some(l) => idm.accel(ego.speed, st.target_speed, Some(l)),
            None => cruise,
        };
        let mut accel = cruise.min(follow);
        if st.accel_noise > 0.0 {
            accel += st.accel_noise * self.rng.normal();
        }
        let fin = |x: f32| if x.is_finite() { x } else { 0.0 };
        p.clamp(&Action::new(fin(steer), fin(accel)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn lane_keeping_converges_to_the_lane() {
        let cfg = Scenario::Overtaking.config();
        let road = cfg.road().unwrap();
        let lane = road.lanes()[1];
        let st = ExpertStyle::default_for(Scenario::Overtaking);
        let mut s = State::new(0.0, 0.0, 0.0, 12.0);
        for _ in 0..60 {
            let d = steer_to_route(&lane, &s, &st, 5.0);
            s = super::super::vehicle::step(&cfg.vehicle, &s, &Action::new(d, 0.0));
        }
        assert!((s.y - 4.0).abs() < 0.05, "{s:?}");
        assert!(wrap_angle(s.heading).abs() < 0.01);
    }

    #[test]
    fn style_validation() {
        for s in Scenario::ALL {
            assert!(ExpertStyle::default_for(s).validate().is_ok());
        }
        let mut st = ExpertStyle::default_for(Scenario::FourLanes);
        st.target_lane = 4;
        assert_eq!(Expert::new(&st, 0), Err(Error::InvalidArgument));
        st.target_lane = 2;
        st.accel_noise = f32::NAN;
        assert_eq!(st.validate(), Err(Error::InvalidArgument));
    }
}

//! Non-player cars (NPC) of ConSim (thesis section 3.1): a car that follows a fixed route
//! (a [`Path`]: the slower car's lane, the main lane of a merge, the crossing road, the ring)
//! and chooses its acceleration by the Intelligent Driver Model with highway-env's constants
//! (`IDMVehicle`): `a = a_max [1 − (v/v₀)^δ − (s*/s)²]`, `s* = s₀ + vT + v Δv / (2√(a_max b))`,
//! clipped to ±`acc_limit`; `s` is the centre-to-centre gap along the route (so `s₀` includes
//! a car length) and `Δv = v − v_leader` with the leader's velocity projected on the route.
//!
//! The scripted behaviour of each scenario is the route plus the start offset and desired
//! speed set in the world's description ([`super::config::WorldConfig`]): a slower car ahead
//! (overtaking, four lanes), a car on the main lane (merge), a crossing car (intersection), a
//! car circling the ring (roundabout). The only possible leader is the ego car, taken as the
//! leader when its footprint intrudes on the route's corridor ahead ([`leader_on_path`]).

use super::vehicle::State;
use crate::road::Path;
use crate::{Error, Result};
use libm::{cosf, powf, sinf, sqrtf};

/// Constants of the Intelligent Driver Model (highway-env `IDMVehicle` defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdmParams {
    /// Maximum acceleration a_max (m/s²). Default 3.
    pub max_accel: f32,
    /// Comfortable deceleration b (m/s², positive). Default 5.
    pub comfort_decel: f32,
    /// Jam distance s₀, centre to centre (m). Default 10 (5 m + one car length).
    pub min_gap: f32,
    /// Desired time headway T (s). Default 1.5.
    pub time_headway: f32,
    /// Velocity exponent δ. Default 4.
    pub delta: f32,
    /// Clip of the resulting acceleration (m/s²). Default 6.
    pub acc_limit: f32,
    /// How far ahead a leader is looked for (m). Default 100.
    pub lookahead: f32,
    /// Extra lateral margin of the route corridor when looking for a leader (m). Default 0.5.
    pub lateral_margin: f32,
}

impl Default for IdmParams {
    fn default() -> Self {
        IdmParams::DEFAULT
    }
}

impl IdmParams {
    /// highway-env's constants.
    pub const DEFAULT: IdmParams = IdmParams {
        max_accel: 3.0,
        comfort_decel: 5.0,
        min_gap: 10.0,
        time_headway: 1.5,
        delta: 4.0,
        acc_limit: 6.0,
        lookahead: 100.0,
        lateral_margin: 0.5,
    };

    /// [`Error::InvalidArgument`] unless every value is finite, all but `lateral_margin` and
    /// `time_headway` positive and those two non-negative.
    pub fn validate(&self) -> Result<()> {
        let pos = [
            self.max_accel,
            self.comfort_decel,
            self.min_gap,
            self.delta,
            self.acc_limit,
            self.lookahead,
        ];
        let ok = pos.iter().all(|v| v.is_finite() && *v > 0.0)
            && self.time_headway.is_finite()
            && self.time_headway >= 0.0
            && self.lateral_margin.is_finite()
            && self.lateral_margin >= 0.0;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }

    /// IDM acceleration (m/s²) at speed `v` with desired speed `v0 > 0` (m/s) and an optional
    /// leader `(gap m, leader speed along the route m/s)`.
    pub fn accel(&self, v: f32, v0: f32, leader: Option<(f32, f32)>) -> f32 {
        let v = v.max(0.0);
        let free = 1.0 - powf(v / v0.max(1e-3), self.delta);
        let interaction = match leader {
            Some((gap, vl)) => {
                let dv = v - vl;
                let s_star = self.min_gap
                    + (v * self.time_headway
                        + v * dv / (2.0 * sqrtf(self.max_accel * self.comfort_decel)))
                    .max(0.0);
                let r = s_star / gap.max(0.1);
                r * r
            }
            None => 0.0,
        };
        crate::math::clamp_to(
            self.max_accel * (free - interaction),
            -self.acc_limit,
            self.acc_limit,
        )
    }
}

/// The other car as a leader on `path`, seen from arc length `s_self`: `(gap along the path
/// m, its speed along the path m/s)` if its footprint (`length` × `width`) intrudes on the
/// corridor of half width `width/2 + margin` around the path and it is ahead by at most
/// `lookahead` (on a closed path the gap wraps around the ring).
pub fn leader_on_path(
    path: &Path,
    s_self: f32,
    other: &State,
    length: f32,
    width: f32,
    margin: f32,
    lookahead: f32,
) -> Option<(f32, f32)> {
    let pr = path.project(other.position());
    let rel = other.heading - pr.heading;
    let (sr, cr) = (sinf(rel), cosf(rel));
    let half_extent = 0.5 * length * sr.abs() + 0.5 * width * cr.abs();
    if pr.lateral.abs() > half_extent + 0.5 * width + margin {
        return None;
    }
    let mut gap = pr.s - s_self;
    if path.is_closed() {
        let total = path.length();
        if total > 0.0 {
            gap -= total * libm::floorf(gap / total);
        }
    }
    if gap > 0.0 && gap <= lookahead {
        Some((gap, other.speed * cr))
    } else {
        None
    }
}

/// State of an NPC: arc length along its route (m), speed (m/s) and desired speed (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Npc {
    /// Arc length along the route (m).
    pub s: f32,
    /// Speed along the route (m/s), ≥ 0.
    pub speed: f32,
    /// Desired speed v₀ of the IDM (m/s), > 0.
    pub desired_speed: f32,
}

impl Npc {
    /// The NPC's car state `[x, y, θ, v]` on `route`.
    pub fn state(&self, route: &Path) -> State {
        let (p, h) = route.point_at(self.s);
        State::new(p[0], p[1], h, self.speed)
    }

    /// One step of `dt` s: the IDM acceleration from the current states (the ego car `ego`
    /// as possible leader), then `s += v dt`, then `v = max(v + a dt, 0)` (the vehicle
    /// module's update order). Pure.
    pub fn step(
        &self,
        route: &Path,
        idm: &IdmParams,
        dt: f32,
        ego: &State,
        length: f32,
        width: f32,
    ) -> Npc {
        let leader = leader_on_path(
            route,
            self.s,
            ego,
            length,
            width,
            idm.lateral_margin,
            idm.lookahead,
        );
        let a = idm.accel(self.speed, self.desired_speed, leader);
        Npc {
            s: self.s + self.speed * dt,
            speed: (self.speed + a * dt).max(0.0),
            desired_speed: self.desired_speed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::Piece;

    const IDM: IdmParams = IdmParams::DEFAULT;

    #[test]
    fn idm_free_road_and_equilibrium() {
        // Free road: a_max (1 − (v/v0)^4).
        assert!((IDM.accel(0.0, 10.0, None) - 3.0).abs() < 1e-6);
        assert!((IDM.accel(5.0, 10.0, None) - 3.0 * (1.0 - 0.0625)).abs() < 1e-5);
        assert!(IDM.accel(10.0, 10.0, None).abs() < 1e-5);
        // Following at equal speed: a = a_max[1 − (v/v0)^4 − ((s0 + vT)/s)^2].
        let (v, v0, s) = (8.0f32, 12.0f32, 30.0f32);
        let want = 3.0 * (1.0 - (v / v0).powi(4) - ((10.0 + v * 1.5) / s).powi(2));
        assert!((IDM.accel(v, v0, Some((s, v))) - want).abs() < 1e-5);
        // Closing in fast is clipped at −6.
        assert_eq!(IDM.accel(20.0, 20.0, Some((5.0, 0.0))), -6.0);
        // Equilibrium gap (v = v_l, a = 0): s_e = (s0 + vT) / sqrt(1 − (v/v0)^4).
        let se = (10.0 + v * 1.5) / (1.0 - (v / v0).powi(4)).sqrt();
        assert!(IDM.accel(v, v0, Some((se, v))).abs() < 1e-4);
    }

    #[test]
    fn follower_never_hits_a_braking_leader() {
        // Leader brakes to a stop at 5 m/s²; the IDM follower keeps ≥ 5 m centre distance.
        let route = Path::new(&[Piece::line([0.0, 0.0], [1000.0, 0.0])]).unwrap();
        let mut f = Npc {
            s: 0.0,
            speed: 15.0,
            desired_speed: 15.0,
        };
        let mut lead = State::new(40.0, 0.0, 0.0, 15.0);
        for _ in 0..300 {
            f = f.step(&route, &IDM, 0.1, &lead, 5.0, 2.0);
            lead.x += lead.speed * 0.1;
            lead.speed = (lead.speed - 0.5).max(0.0);
            assert!(lead.x - f.s > 5.0, "gap {}", lead.x - f.s);
        }
        assert!(f.speed < 0.1);
    }

    #[test]
    fn leader_detection() {
        let route = Path::new(&[Piece::line([0.0, 0.0], [1000.0, 0.0])]).unwrap();
        let ahead = State::new(50.0, 0.5, 0.0, 7.0);
        assert_eq!(
            leader_on_path(&route, 20.0, &ahead, 5.0, 2.0, 0.5, 100.0),
            Some((30.0, 7.0))
        );
        // Behind, too far, next lane: no leader.
        assert_eq!(
            leader_on_path(&route, 60.0, &ahead, 5.0, 2.0, 0.5, 100.0),
            None
        );
        assert_eq!(
            leader_on_path(&route, 20.0, &ahead, 5.0, 2.0, 0.5, 10.0),
            None
        );
        let next = State::new(50.0, 4.0, 0.0, 7.0);
        assert_eq!(
            leader_on_path(&route, 20.0, &next, 5.0, 2.0, 0.5, 100.0),
            None
        );
        // Crossing car 3 m off the path: its length reaches in.
        let crossing = State::new(50.0, 3.0, core::f32::consts::FRAC_PI_2, 7.0);
        let l = leader_on_path(&route, 20.0, &crossing, 5.0, 2.0, 0.5, 100.0).unwrap();
        assert!((l.0 - 30.0).abs() < 1e-4 && l.1.abs() < 1e-5);
        // Ring: gap wraps.
        let ring = Path::circle([0.0, 0.0], 20.0, 0.0).unwrap();
        let total = ring.length();
        let (p, h) = ring.point_at(5.0);
        let other = State::new(p[0], p[1], h, 3.0);
        let l = leader_on_path(&ring, total - 5.0, &other, 5.0, 2.0, 0.5, 100.0).unwrap();
        assert!((l.0 - 10.0).abs() < 1e-3, "{l:?}");
    }

    #[test]
    fn npc_state_follows_route() {
        let ring = Path::circle([0.0, 0.0], 20.0, -core::f32::consts::FRAC_PI_2).unwrap();
        let n = Npc {
            s: 0.0,
            speed: 5.0,
            desired_speed: 5.0,
        };
        let st = n.state(&ring);
        assert!((st.x).abs() < 1e-4 && (st.y + 20.0).abs() < 1e-4 && st.heading.abs() < 1e-5);
        let far = State::new(1000.0, 1000.0, 0.0, 0.0);
        let mut m = n;
        for _ in 0..10 {
            m = m.step(&ring, &IDM, 0.1, &far, 5.0, 2.0);
        }
        // At v0 the IDM keeps the speed; s advanced 10 · 0.5 m.
        assert!((m.s - 5.0).abs() < 1e-4 && (m.speed - 5.0).abs() < 1e-5);
    }
}

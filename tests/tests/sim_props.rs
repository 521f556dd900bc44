//! Properties of the simulator: bounds of the dynamics under arbitrary actions, finite
//! features everywhere reached, projections onto every road path equal a brute-force minimum
//! over densely sampled path points, and symmetric collision.

use consim_core::features::Features;
use consim_core::scenario::Scenario;
use consim_core::sim::collision::cars_collide;
use consim_core::sim::vehicle::{slip_angle, VehicleParams};
use consim_core::sim::{Action, State, World};
use proptest::prelude::*;

fn scenario() -> impl Strategy<Value = Scenario> {
    (0u32..5).prop_map(|i| Scenario::from_u32(i).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn arbitrary_actions_keep_the_world_bounded(
        s in scenario(),
        seed in any::<u64>(),
        acts in prop::collection::vec((-1e6f32..1e6, -1e6f32..1e6), 1..148),
    ) {
        let cfg = s.config();
        let p = VehicleParams::DEFAULT;
        let f = Features::new(&cfg).unwrap();
        let mut w = World::new(&cfg).unwrap();
        w.reset(seed);
        let bmax = slip_angle(p.max_steer).sin();
        for (d, a) in acts {
            let before = *w.ego();
            let Ok(_) = w.step(&Action::new(d, a)) else { break };
            let e = *w.ego();
            prop_assert!(e.to_array().iter().all(|v| v.is_finite()));
            prop_assert!(e.speed >= 0.0 && e.speed <= p.max_speed);
            prop_assert!((e.speed - before.speed).abs() <= p.max_accel * p.dt + 1e-4);
            let rate = (e.heading - before.heading).abs();
            prop_assert!(rate <= before.speed * bmax / (0.5 * p.length) * p.dt + 1e-5);
            let moved = ((e.x - before.x).powi(2) + (e.y - before.y).powi(2)).sqrt();
            prop_assert!((moved - before.speed * p.dt).abs() < 1e-3 * (1.0 + before.speed));
            let phi = f.phi(&e, &Action::new(d, a), &w.npc_state()).unwrap();
            prop_assert!(phi.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn projections_are_the_nearest_sampled_point(s in scenario(), x in -120f32..120.0, y in -60f32..60.0) {
        let road = s.config().road().unwrap();
        for path in road.lanes().iter().chain(road.borders()) {
            let pr = path.project([x, y]);
            let mut best = f32::INFINITY;
            for piece in path.pieces() {
                let len = piece.length();
                let n = (len / 0.05).ceil() as usize;
                for k in 0..=n {
                    let (q, _) = piece.point_at(len * k as f32 / n as f32);
                    best = best.min(((q[0] - x).powi(2) + (q[1] - y).powi(2)).sqrt());
                }
            }
            // The projection is never farther than a sample, and at most half a sample
            // spacing nearer than the best sample.
            prop_assert!(pr.distance <= best + 1e-3 * (1.0 + best), "{s:?}: {} vs {best}", pr.distance);
            prop_assert!(pr.distance >= best - 0.03 - 1e-3 * best, "{s:?}: {} vs {best}", pr.distance);
        }
        // The road's nearest lane is the minimum over its lanes.
        let q = road.query([x, y]);
        let min = road.lanes().iter().map(|l| l.project([x, y]).distance).fold(f32::INFINITY, f32::min);
        prop_assert_eq!(q.lane.distance, min);
        prop_assert_eq!(q.on_road, min <= 0.5 * road.lane_width());
    }

    #[test]
    fn collision_is_symmetric(ax in -8f32..8.0, ay in -4f32..4.0, ah in -4f32..4.0, bh in -4f32..4.0) {
        let a = State::new(ax, ay, ah, 0.0);
        let b = State::new(0.0, 0.0, bh, 0.0);
        prop_assert_eq!(cars_collide(&a, &b, 5.0, 2.0), cars_collide(&b, &a, 5.0, 2.0));
        // Centres closer than the half width always collide; farther than the half diagonal
        // sum never.
        let d = (ax * ax + ay * ay).sqrt();
        if d < 2.0 { prop_assert!(cars_collide(&a, &b, 5.0, 2.0)); }
        if d > 2.0 * (2.5f32.hypot(1.0)) { prop_assert!(!cars_collide(&a, &b, 5.0, 2.0)); }
    }
}

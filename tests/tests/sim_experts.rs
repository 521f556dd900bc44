//! Scripted experts complete every scenario without collision over many seeds (thesis
//! section 3.2), stay on the road, are bit-identical for equal seeds and differ between seeds
//! when the acceleration noise is on.

use consim_core::features::Features;
use consim_core::scenario::Scenario;
use consim_core::sim::{Expert, ExpertStyle, Step, Trajectory, World};

const SEEDS: u64 = 100;

fn run(s: Scenario, seed: u64, style: &ExpertStyle) -> (Trajectory<[Step; 148]>, World) {
    let cfg = s.config();
    let mut w = World::new(&cfg).unwrap();
    w.reset(seed);
    let mut e = Expert::new(style, seed).unwrap();
    let mut t: Trajectory<[Step; 148]> = Trajectory::new();
    t.record_expert(&mut w, &mut e).unwrap();
    (t, w)
}

#[test]
fn experts_complete_every_scenario_without_collision() {
    for s in Scenario::ALL {
        let style = ExpertStyle::default_for(s);
        let mut fails = Vec::new();
        for seed in 0..SEEDS {
            let (t, w) = run(s, seed, &style);
            let off = t
                .steps()
                .iter()
                .position(|st| !w.road().query(st.ego.position()).on_road);
            if w.collided() || !w.completed() || t.len() != 148 || off.is_some() {
                fails.push((
                    seed,
                    w.collided(),
                    w.completed(),
                    off,
                    *w.ego(),
                    w.npc_state(),
                ));
            }
        }
        assert!(
            fails.is_empty(),
            "{s:?}: {} failures, first {:?}",
            fails.len(),
            fails.first()
        );
    }
}

#[test]
fn experts_are_deterministic_and_noise_varies_them() {
    for s in Scenario::ALL {
        let style = ExpertStyle::default_for(s);
        let (a, _) = run(s, 42, &style);
        let (b, _) = run(s, 42, &style);
        let bits = |t: &Trajectory<[Step; 148]>| -> Vec<u32> {
            t.steps()
                .iter()
                .flat_map(|x| {
                    x.ego
                        .to_array()
                        .into_iter()
                        .chain(x.action.to_array())
                        .chain(x.npc.to_array())
                })
                .map(f32::to_bits)
                .collect()
        };
        assert_eq!(bits(&a), bits(&b), "{s:?}");
        let (c, _) = run(s, 43, &style);
        assert_ne!(bits(&a), bits(&c), "{s:?}");
        // Noise alone (same start: jitter off) changes the actions.
        let mut cfg = s.config();
        cfg.npc_position_jitter = 0.0;
        cfg.npc_speed_jitter = 0.0;
        cfg.ego_speed_jitter = 0.0;
        let roll = |seed: u64| {
            let mut w = World::new(&cfg).unwrap();
            w.reset(seed);
            let mut e = Expert::new(&style, seed).unwrap();
            let mut t: Trajectory<[Step; 148]> = Trajectory::new();
            t.record_expert(&mut w, &mut e).unwrap();
            bits(&t)
        };
        assert_ne!(roll(1), roll(2), "{s:?}");
        let mut quiet = style;
        quiet.accel_noise = 0.0;
        let mut w = World::new(&cfg).unwrap();
        let mut e1 = Expert::new(&quiet, 1).unwrap();
        let mut e2 = Expert::new(&quiet, 2).unwrap();
        let mut w2 = w;
        let (mut t1, mut t2): (Trajectory<[Step; 148]>, Trajectory<[Step; 148]>) =
            (Trajectory::new(), Trajectory::new());
        t1.record_expert(&mut w, &mut e1).unwrap();
        t2.record_expert(&mut w2, &mut e2).unwrap();
        assert_eq!(
            bits(&t1),
            bits(&t2),
            "{s:?}: without noise and jitter the seed must not matter"
        );
    }
}

#[test]
fn expert_features_are_well_scaled() {
    for s in Scenario::ALL {
        let f = Features::new(&s.config()).unwrap();
        let (t, _) = run(s, 7, &ExpertStyle::default_for(s));
        let phi = f.sum(t.steps(), 0, t.len()).unwrap();
        // Lane and heading near H when driving well; all components O(H) at most.
        assert!(
            phi.iter().all(|v| v.is_finite() && v.abs() <= 148.0 * 4.0),
            "{s:?} {phi:?}"
        );
        assert!(phi[3] > 0.8 * 148.0, "{s:?} heading {phi:?}");
        assert!(phi[1] > 0.5 * 148.0, "{s:?} lane {phi:?}");
    }
}

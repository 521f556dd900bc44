//! The BNN dynamics model on ConSim transitions (issue 8, item 5): data collected from the
//! overtaking scenario with the scripted expert perturbed by random actions; a trained model
//! beats the constant-velocity baseline on held-out transitions from other episodes.

use consim_core::bnn::collect::{collect, Collection};
use consim_core::bnn::{Bnn, BnnConfig, BnnState, Dataset, DatasetLayout};
use consim_core::rng::Rng;
use consim_core::scenario::Scenario;
use consim_core::sim::vehicle::{self, Action, State};
use consim_core::sim::{Expert, ExpertStyle, World};
use consim_core::Error;

fn layout(capacity: usize) -> DatasetLayout {
    DatasetLayout {
        state_dim: 4,
        action_dim: 2,
        capacity,
    }
}

fn gather(world: &mut World, expert: &mut Expert, episodes: usize, seed: u64, ds: &mut Dataset) {
    let how = Collection {
        episodes,
        random_prob: 0.3,
        random_fraction: 0.5,
        seed,
    };
    let n = collect(world, Some(expert), &how, ds).unwrap();
    assert_eq!(n, ds.len());
}

#[test]
fn model_trained_on_consim_overtaking_beats_constant_velocity_on_held_out_transitions() {
    let sc = Scenario::Overtaking;
    let cfg = sc.config();
    let mut world = World::new(&cfg).unwrap();
    let mut expert = Expert::new(&ExpertStyle::default_for(sc), 3).unwrap();
    let mut buf = vec![0.0; layout(1200).floats_needed()];
    let mut train = Dataset::new(layout(1200), &mut buf).unwrap();
    gather(&mut world, &mut expert, 10, 1, &mut train);
    assert_eq!(train.len(), 1200);
    let mut hbuf = vec![0.0; layout(300).floats_needed()];
    let mut held = Dataset::new(layout(300), &mut hbuf).unwrap();
    gather(&mut world, &mut expert, 3, 1000, &mut held);
    assert_eq!(held.len(), 300);

    let mcfg = BnnConfig {
        batch: 64,
        max_samples: 16,
        learning_rate: 3e-3,
        ..BnnConfig::with_hidden(4, 2, 48, 2)
    };
    let mut st = BnnState::new(mcfg, 2).unwrap();
    let mut arena = vec![0.0; mcfg.floats_needed()];
    let mut model = Bnn::init(&mut st, &mut arena).unwrap();
    model.train(&train, 1500).unwrap();
    // Errors per dimension in units of the training targets' standard deviation, so that the
    // position, heading and speed changes weigh alike.
    let out_std = model.normalisation().3.to_vec();
    let dt = cfg.vehicle.dt;
    let mut pr = Rng::from_seed(5);
    let (mut e_model, mut e_cv) = (0.0f64, 0.0f64);
    for i in 0..held.len() {
        let (x, u, dx) = held.get(i).unwrap();
        let (mut m, mut v) = ([0.0f32; 4], [0.0f32; 4]);
        model.predict(x, u, 16, &mut pr, &mut m, &mut v).unwrap();
        // Constant velocity: the car keeps heading and speed.
        let cv = [x[3] * x[2].cos() * dt, x[3] * x[2].sin() * dt, 0.0, 0.0];
        for d in 0..4 {
            let s = out_std[d] as f64;
            e_model += ((m[d] - dx[d]) as f64 / s).powi(2);
            e_cv += ((cv[d] - dx[d]) as f64 / s).powi(2);
        }
    }
    let n = held.len() as f64;
    let (rm, rc) = ((e_model / n).sqrt(), (e_cv / n).sqrt());
    println!("held-out one-step RMSE (target std units): model {rm:.4}, constant velocity {rc:.4}");
    assert!(rm < 0.5 * rc, "model {rm} vs constant velocity {rc}");
}

#[test]
fn collection_is_reproducible_and_bad_arguments_change_nothing() {
    let sc = Scenario::Overtaking;
    let mut world = World::new(&sc.config()).unwrap();
    let how = Collection {
        episodes: 2,
        random_prob: 1.0,
        random_fraction: 1.0,
        seed: 9,
    };
    let mut b1 = vec![0.0; layout(200).floats_needed()];
    let mut b2 = vec![0.0; layout(200).floats_needed()];
    {
        let mut d1 = Dataset::new(layout(200), &mut b1).unwrap();
        let mut d2 = Dataset::new(layout(200), &mut b2).unwrap();
        assert_eq!(collect(&mut world, None, &how, &mut d1).unwrap(), 200);
        assert_eq!(collect(&mut world, None, &how, &mut d2).unwrap(), 200);
        // Every stored δx is the vehicle model's step from the stored state and action, and
        // consecutive rows of an episode chain (x' of row i is x of row i + 1).
        let p = world.config().vehicle;
        for i in 0..150 {
            let (x, u, dx) = d1.get(i).unwrap();
            let next = vehicle::step(
                &p,
                &State::from_slice(x).unwrap(),
                &Action::from_slice(u).unwrap(),
            );
            let want = next.to_array();
            for d in 0..4 {
                assert_eq!(dx[d], want[d] - x[d], "row {i} dim {d}");
            }
            assert!(u[0].abs() <= p.max_steer && u[1].abs() <= p.max_accel);
            if i + 1 < 148 {
                assert_eq!(d1.get(i + 1).unwrap().0, &want[..]);
            }
        }
        let bad = Collection {
            random_prob: 1.5,
            ..how
        };
        let before = world;
        assert_eq!(
            collect(&mut world, None, &bad, &mut d1),
            Err(Error::InvalidArgument)
        );
        assert_eq!(world, before);
        assert_eq!(d1.len(), 200);
    }
    assert_eq!(
        b1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b2.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let mut b3 = vec![
        0.0;
        DatasetLayout {
            state_dim: 3,
            ..layout(10)
        }
        .floats_needed()
    ];
    let mut d3 = Dataset::new(
        DatasetLayout {
            state_dim: 3,
            ..layout(10)
        },
        &mut b3,
    )
    .unwrap();
    assert_eq!(
        collect(&mut world, None, &how, &mut d3),
        Err(Error::DimensionMismatch)
    );
}

/// The constant-input finding of docs/results.md ("Driving from a learned reward", From C) as
/// a check: on overtaking's observation `[x, y, θ, v, y_npc]` the NPC's y is exactly 0 in every
/// transition. The imitation loop's model (7-64-64-10, 1000 steps on 10 random-action
/// episodes) must predict the same constant-action rollout whether the start's y_npc variance
/// is the covariance floor 1e-3 or 1e-9 (before the normaliser left that input unscaled, the
/// step-40 mean position was (−10 727, 7 274) m against (44.1, 4.0) m), and close to where
/// ConSim drives that action.
#[test]
fn a_constant_npc_input_does_not_change_the_rollout_of_the_imitation_model() {
    use consim_core::bnn::mlp::MlpShape;
    use consim_core::rollout::{Policy, Rollout, RolloutConfig, RolloutState};
    const H: usize = 40;
    let cfg = Scenario::Overtaking.config();
    let d = cfg.observation.len();
    assert_eq!(d, 5);
    let layout = DatasetLayout {
        state_dim: d,
        action_dim: 2,
        capacity: 2000,
    };
    let mut buf = vec![0.0; layout.floats_needed()];
    let mut data = Dataset::new(layout, &mut buf).unwrap();
    // The loop's random-action episodes (imitation::learn: half the action box, uniform).
    let mut world = World::new(&cfg).unwrap();
    let vp = cfg.vehicle;
    let mut rng = Rng::from_seed(3);
    for ep in 0..10 {
        world.reset(1_000_000 + ep);
        for _ in 0..cfg.horizon {
            if world.done() {
                break;
            }
            let a = Action::new(
                rng.uniform_in(-0.5 * vp.max_steer, 0.5 * vp.max_steer),
                rng.uniform_in(-0.5 * vp.max_accel, 0.5 * vp.max_accel),
            );
            let x = world.observe().0;
            world.step(&a).unwrap();
            let x1 = world.observe().0;
            data.push_transition(&x[..d], &a.to_array(), &x1[..d])
                .unwrap();
        }
    }
    assert!((0..data.len()).all(|i| data.get(i).unwrap().0[4] == 0.0));
    let mcfg = BnnConfig {
        batch: 100,
        max_samples: 8,
        learning_rate: 1e-3,
        ..BnnConfig::with_hidden(d, 2, 64, 2)
    };
    let mut st = BnnState::new(mcfg, 1).unwrap();
    let mut arena = vec![0.0; mcfg.floats_needed()];
    let mut model = Bnn::init(&mut st, &mut arena).unwrap();
    model.train(&data, 1000).unwrap();
    // A constant-action policy (zero weights: the middle of the action box, u = 0).
    let shape = MlpShape::new(d, &[4], 2);
    let params = vec![0.0; shape.param_count()];
    let (low, high) = ([-vp.max_steer, -vp.max_accel], [vp.max_steer, vp.max_accel]);
    let policy = Policy::new(shape, &params, &low, &high).unwrap();
    let mut rcfg = RolloutConfig::new(&mcfg, shape, 20, H);
    rcfg.policy_dropout = 0.0;
    world.reset(0);
    let x0 = world.observe().0;
    let mut end = Vec::new();
    for var_npc in [1e-3f32, 1e-9] {
        let mut cov = vec![0.0; d * d];
        for i in 0..d {
            cov[i * d + i] = if i == 4 { var_npc } else { 1e-3 };
        }
        let mut rst = RolloutState::new(rcfg).unwrap();
        let mut rarena = vec![0.0; rcfg.floats_needed()];
        let mut ro = Rollout::init(&mut rst, &mut rarena, 7).unwrap();
        ro.run(&model, &policy, &x0[..d], &cov).unwrap();
        let m = ro.means().unwrap();
        end.push([m[H * d], m[H * d + 1]]);
    }
    for _ in 0..H {
        world.step(&Action::new(0.0, 0.0)).unwrap();
    }
    let truth = world.observe().0;
    println!(
        "step-{H} mean position: {:?} (y_npc variance 1e-3), {:?} (1e-9), ConSim {:?}",
        end[0],
        end[1],
        &truth[..2]
    );
    for k in 0..2 {
        assert!((end[0][k] - end[1][k]).abs() < 0.5, "{end:?}");
        assert!(
            (end[0][k] - truth[k]).abs() < 10.0,
            "{end:?} vs {:?}",
            &truth[..2]
        );
    }
    assert_eq!(&model.normalisation().1[4..5], &[1.0]);
}

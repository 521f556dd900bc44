//! The BNN dynamics model on a synthetic kinematic car (the highway-env bicycle, written out
//! here independently of the simulator): training lowers the one-step error far below a
//! constant-velocity baseline, the predictive variance grows away from the data, training is
//! bit-reproducible, and bad input leaves the model unchanged.

use consim_core::bnn::{Bnn, BnnConfig, BnnState, Dataset, DatasetLayout};
use consim_core::rng::Rng;
use consim_core::Error;

const DT: f32 = 0.1;
const HALF_L: f32 = 2.5;

/// Kinematic bicycle, state `[x, y, θ, v]`, action `[a, δ]` (m/s², rad).
fn car_step(s: &[f32; 4], u: &[f32; 2]) -> [f32; 4] {
    let beta = (0.5 * u[1].tan()).atan();
    [
        s[0] + s[3] * (s[2] + beta).cos() * DT,
        s[1] + s[3] * (s[2] + beta).sin() * DT,
        s[2] + s[3] * beta.sin() / HALF_L * DT,
        s[3] + u[0] * DT,
    ]
}

fn random_transition(r: &mut Rng, wide: bool) -> ([f32; 4], [f32; 2]) {
    let k = if wide { 4.0 } else { 1.0 };
    let s = [
        r.uniform_in(-20.0, 20.0),
        r.uniform_in(-6.0, 6.0),
        r.uniform_in(-0.5, 0.5) * k,
        if wide {
            r.uniform_in(30.0, 45.0)
        } else {
            r.uniform_in(2.0, 15.0)
        },
    ];
    let u = [r.uniform_in(-3.0, 3.0) * k, r.uniform_in(-0.3, 0.3) * k];
    (s, u)
}

fn config() -> BnnConfig {
    BnnConfig {
        batch: 64,
        max_samples: 32,
        learning_rate: 3e-3,
        ..BnnConfig::with_hidden(4, 2, 48, 2)
    }
}

fn fill(ds: &mut Dataset, n: usize, seed: u64) {
    let mut r = Rng::from_seed(seed);
    for _ in 0..n {
        let (s, u) = random_transition(&mut r, false);
        ds.push_transition(&s, &u, &car_step(&s, &u)).unwrap();
    }
}

const LAYOUT: DatasetLayout = DatasetLayout {
    state_dim: 4,
    action_dim: 2,
    capacity: 1500,
};

#[test]
fn trained_model_beats_constant_velocity_and_knows_where_it_has_no_data() {
    let cfg = config();
    let mut buf = vec![0.0; LAYOUT.floats_needed()];
    let mut ds = Dataset::new(LAYOUT, &mut buf).unwrap();
    fill(&mut ds, 1500, 1);
    let mut st = BnnState::new(cfg, 2).unwrap();
    let mut arena = vec![0.0; cfg.floats_needed()];
    let mut model = Bnn::init(&mut st, &mut arena).unwrap();
    let first = model.train(&ds, 1).unwrap();
    let last = model.train(&ds, 1500).unwrap();
    assert!(last < first, "objective {first} -> {last}");

    let mut r = Rng::from_seed(99); // fresh test points from the training distribution
    let mut pr = Rng::from_seed(5);
    let (mut err_model, mut err_cv, mut var_in) = (0.0f64, 0.0f64, 0.0f64);
    let n = 200;
    for _ in 0..n {
        let (s, u) = random_transition(&mut r, false);
        let next = car_step(&s, &u);
        let (mut m, mut v) = ([0.0f32; 4], [0.0f32; 4]);
        model.predict(&s, &u, 32, &mut pr, &mut m, &mut v).unwrap();
        let cv = [s[3] * s[2].cos() * DT, s[3] * s[2].sin() * DT, 0.0, 0.0];
        for i in 0..4 {
            let truth = (next[i] - s[i]) as f64;
            err_model += (m[i] as f64 - truth).powi(2);
            err_cv += (cv[i] as f64 - truth).powi(2);
            var_in += v[i] as f64;
        }
    }
    let (rmse_model, rmse_cv) = ((err_model / n as f64).sqrt(), (err_cv / n as f64).sqrt());
    println!("one-step RMSE: model {rmse_model:.4}, constant velocity {rmse_cv:.4}");
    assert!(
        rmse_model < 0.4 * rmse_cv,
        "model {rmse_model} vs cv {rmse_cv}"
    );

    let mut var_out = 0.0f64;
    for _ in 0..n {
        let (s, u) = random_transition(&mut r, true);
        let (mut m, mut v) = ([0.0f32; 4], [0.0f32; 4]);
        model.predict(&s, &u, 32, &mut pr, &mut m, &mut v).unwrap();
        var_out += v.iter().map(|x| *x as f64).sum::<f64>();
    }
    println!(
        "mean predictive variance: on data {:.3e}, away {:.3e}",
        var_in / n as f64,
        var_out / n as f64
    );
    assert!(var_out > 5.0 * var_in, "in {var_in} out {var_out}");
}

#[test]
fn same_seed_same_bits_and_bad_input_leaves_the_model_unchanged() {
    let mut cfg = config();
    cfg.hidden = [16; 4];
    let mut buf = vec![0.0; LAYOUT.floats_needed()];
    let mut ds = Dataset::new(LAYOUT, &mut buf).unwrap();
    fill(&mut ds, 200, 3);
    let train = |seed: u64| {
        let mut st = BnnState::new(cfg, seed).unwrap();
        let mut arena = vec![0.0; cfg.floats_needed()];
        let mut model = Bnn::init(&mut st, &mut arena).unwrap();
        let loss = model.train(&ds, 20).unwrap();
        let mut bits: Vec<u32> = model.params().iter().map(|v| v.to_bits()).collect();
        bits.push(loss.to_bits());
        bits
    };
    assert_eq!(train(7), train(7));
    assert_ne!(train(7), train(8));

    let mut st = BnnState::new(cfg, 7).unwrap();
    let mut arena = vec![0.0; cfg.floats_needed()];
    let mut model = Bnn::init(&mut st, &mut arena).unwrap();
    model.train(&ds, 3).unwrap();
    let (st0, arena0) = (st.clone(), arena.clone());
    let mut model = Bnn::attach(&mut st, &mut arena).unwrap();
    // Empty data, wrong dimensions, zero or too many steps.
    let mut ebuf = vec![0.0; LAYOUT.floats_needed()];
    let empty = Dataset::new(LAYOUT, &mut ebuf).unwrap();
    assert_eq!(model.train(&empty, 5), Err(Error::Empty));
    let other = DatasetLayout {
        state_dim: 3,
        ..LAYOUT
    };
    let mut obuf = vec![0.0; other.floats_needed()];
    let mut od = Dataset::new(other, &mut obuf).unwrap();
    od.push(&[0.0; 3], &[0.0; 2], &[0.0; 3]).unwrap();
    assert_eq!(model.train(&od, 5), Err(Error::DimensionMismatch));
    assert_eq!(model.train(&ds, 0), Err(Error::InvalidArgument));
    // Bad predictions.
    let mut r = Rng::from_seed(1);
    let r0 = r.clone();
    let (mut m, mut v) = ([7.0f32; 4], [7.0f32; 4]);
    assert_eq!(
        model.predict(
            &[f32::NAN, 0.0, 0.0, 1.0],
            &[0.0, 0.0],
            4,
            &mut r,
            &mut m,
            &mut v
        ),
        Err(Error::NonFinite)
    );
    assert_eq!(
        model.predict(
            &[0.0; 4],
            &[0.0, 0.0],
            cfg.max_samples + 1,
            &mut r,
            &mut m,
            &mut v
        ),
        Err(Error::CapacityExceeded)
    );
    assert_eq!(
        model.load(&[f32::NAN], &[], &[], &[], &[]),
        Err(Error::DimensionMismatch)
    );
    assert_eq!((m, v, r), ([7.0; 4], [7.0; 4], r0));
    assert_eq!(st, st0);
    assert_eq!(
        arena.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        arena0.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    // NaN data never enters the buffer.
    let len = ds.len();
    assert_eq!(
        ds.push_transition(&[0.0, f32::NAN, 0.0, 1.0], &[0.0, 0.0], &[0.0; 4]),
        Err(Error::NonFinite)
    );
    assert_eq!(ds.len(), len);
    // Widths beyond capacity.
    let mut wide = cfg;
    wide.hidden[0] = consim_core::bnn::mlp::MAX_WIDTH + 1;
    assert_eq!(BnnState::new(wide, 1).err(), Some(Error::CapacityExceeded));
}

//! Regression tests of issue 14 (every promise of the C surface holds): corrupted headers,
//! reproducible bytes, atomic failure, finite outputs. Each test failed on the code before
//! the fix it names.

use consim::bnn::*;
use consim::posterior::*;
use consim::rng::*;
use consim::status::consim_status_t::{self, *};
use consim::user::*;
use consim::world::*;
use std::ptr::null_mut;

mod ffi_objects;
use ffi_objects::*;

/// Calls on a posterior: an answer, then the mean (the answer is undone by restoring the
/// bytes before the next corruption).
fn exercise_posterior(h: *mut consim_posterior_t) -> consim_status_t {
    let psi = [0.3f32, -0.2, 0.1];
    let mut mean = [0.0f32; 3];
    // SAFETY: arrays of the stated lengths.
    let s = unsafe { consim_posterior_add_answer(h, psi.as_ptr(), 3, CONSIM_ANSWER_PREFER_A) };
    // SAFETY: as above.
    let m = unsafe { consim_posterior_mean(h, 0, mean.as_mut_ptr(), 3) };
    if s != CONSIM_STATUS_OK {
        s
    } else {
        m
    }
}

fn exercise_bnn(h: *mut consim_bnn_t, rng: *mut consim_rng_t) -> consim_status_t {
    let s = add_data(h);
    let mut loss = 0.0f32;
    // SAFETY: valid out pointer.
    let t = unsafe { consim_bnn_train(h, 2, &mut loss) };
    let (mut m, mut v) = ([0.0f32; 2], [0.0f32; 2]);
    // SAFETY: arrays of the stated lengths.
    let p = unsafe {
        consim_bnn_predict(
            h,
            X.as_ptr(),
            2,
            U.as_ptr(),
            1,
            2,
            rng,
            m.as_mut_ptr(),
            2,
            v.as_mut_ptr(),
            2,
        )
    };
    [s, t, p]
        .into_iter()
        .find(|x| *x != CONSIM_STATUS_OK)
        .unwrap_or(CONSIM_STATUS_OK)
}

/// Flips every byte of the header in turn (xor 0xFF, and xor 0x01) and calls methods: no call
/// may write past the footprint (guard zone intact), and a change of the tag, seal or recorded
/// length — the bytes every bound derives from — must give INVALID_HANDLE or CORRUPT.
fn corrupt_every_header_byte(
    b: &mut Block,
    header: usize,
    mut call: impl FnMut(&mut Block) -> consim_status_t,
) -> [usize; 2] {
    let clean = b.object().to_vec();
    let mut rejected = [0usize; 2];
    for i in 0..header {
        for flip in [0xFFu8, 0x01] {
            b.bytes_mut()[i] ^= flip;
            let s = call(b);
            assert!(
                b.guard_intact(),
                "byte {i} ^ {flip:#x}: write past the object"
            );
            if i < consim::handle::SLOT_PREFIX_BYTES {
                assert!(
                    s == CONSIM_STATUS_INVALID_HANDLE || s == CONSIM_STATUS_CORRUPT,
                    "byte {i} ^ {flip:#x}: {s:?}"
                );
            }
            match s {
                CONSIM_STATUS_INVALID_HANDLE => rejected[0] += 1,
                CONSIM_STATUS_CORRUPT => rejected[1] += 1,
                _ => {}
            }
            let l = b.len;
            b.bytes_mut()[..l].copy_from_slice(&clean);
        }
    }
    rejected
}

#[test]
fn corrupted_posterior_header_never_reaches_outside_its_memory() {
    let (mut b, h) = new_posterior(0);
    assert_eq!(exercise_posterior(h), CONSIM_STATUS_OK);
    let r = corrupt_every_header_byte(&mut b, CONSIM_POSTERIOR_HEADER_BYTES, |_| {
        exercise_posterior(h)
    });
    // The size fields (dim, samples, capacity) are caught through the recorded length.
    assert!(r[1] >= 2 * 8, "{r:?}");
}

#[test]
fn corrupted_bnn_header_never_reaches_outside_its_memory() {
    let (mut b, h) = new_bnn(0);
    let mut rm = [0u64; 4];
    let rng = new_rng(&mut rm);
    assert_eq!(exercise_bnn(h, rng), CONSIM_STATUS_OK);
    let r = corrupt_every_header_byte(&mut b, CONSIM_BNN_HEADER_BYTES, |_| exercise_bnn(h, rng));
    assert!(r[1] >= 2 * 8, "{r:?}");
}

#[test]
fn equal_objects_are_byte_equal_whatever_the_memory_held() {
    // Two inits with the same arguments over memory pre-filled with different bytes.
    let (a, _) = new_posterior(0x00);
    let (b, _) = new_posterior(0xFF);
    assert_eq!(a.object(), b.object(), "posterior");
    let (a, _) = new_bnn(0x00);
    let (b, _) = new_bnn(0xFF);
    assert_eq!(a.object(), b.object(), "bnn");

    let ucfg = consim_user_config_t {
        beta: 2.0,
        deterministic: 0,
        mistake_rate: 0.1,
        equal_threshold: 0.0,
        myopic_gamma: 1.0,
        skip: 0,
        skip_threshold: 0.0,
    };
    let w = [0.5f32, -0.5, 0.25];
    let user = |fill| {
        let mut b = Block::new(CONSIM_USER_FOOTPRINT, fill);
        let mut h = null_mut();
        // SAFETY: b holds the footprint, 8-aligned; arrays of the stated lengths.
        let s = unsafe { consim_user_init(b.ptr(), b.len, &ucfg, w.as_ptr(), 3, 9, &mut h) };
        assert_eq!(s, CONSIM_STATUS_OK);
        b
    };
    assert_eq!(user(0x00).object(), user(0xFF).object(), "user");

    let world = |fill| {
        let mut b = Block::new(CONSIM_WORLD_FOOTPRINT, fill);
        let c = consim_world_config_t {
            scenario: CONSIM_SCENARIO_OVERTAKING,
            horizon: 0,
            observation: CONSIM_OBSERVATION_DEFAULT,
            flags: 0,
            dt: 0.0,
        };
        let mut h = null_mut();
        // SAFETY: b holds the footprint, 8-aligned.
        let s = unsafe { consim_world_init(b.ptr(), b.len, &c, 3, &mut h) };
        assert_eq!(s, CONSIM_STATUS_OK);
        b
    };
    assert_eq!(world(0x00).object(), world(0xFF).object(), "world");
}

#[test]
fn failed_rollout_runs_leave_the_rollout_byte_identical() {
    let (_bb, bnn) = new_bnn(0);
    assert_eq!(add_data(bnn), CONSIM_STATUS_OK);
    let mut loss = 0.0;
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_bnn_train(bnn, 5, &mut loss) },
        CONSIM_STATUS_OK
    );
    let (b, ro) = new_rollout();
    let eye = [1.0, 0.0, 0.0, 1.0];
    let (s, good) = run(ro, bnn, [0.0, 0.5], eye);
    assert_eq!(s, CONSIM_STATUS_OK);
    let (s, parts) = particles(ro);
    assert_eq!(s, CONSIM_STATUS_OK);
    let before = b.object().to_vec();
    // Rejected up front: x0_cov not positive definite (it used to leave its factor behind).
    let (s, out) = run(ro, bnn, [0.0, 0.5], [1.0, 2.0, 2.0, 1.0]);
    assert_eq!(s, CONSIM_STATUS_NOT_POSITIVE_DEFINITE);
    assert!(out.iter().all(|v| *v == 0.0), "outputs written on failure");
    assert!(
        b.object() == before.as_slice(),
        "x0_cov rejection changed the rollout"
    );
    // Fails during the run: particles near FLT_MAX overflow after the first step.
    let (s, _) = run(ro, bnn, [3.0e38, 3.0e38], eye);
    assert!(
        s == CONSIM_STATUS_NON_FINITE || s == CONSIM_STATUS_NOT_POSITIVE_DEFINITE,
        "{s:?}"
    );
    let changed = b
        .object()
        .iter()
        .zip(&before)
        .filter(|(x, y)| x != y)
        .count();
    assert_eq!(changed, 0, "a failed run changed {changed} bytes");
    // The last successful run is still there, and runs again to the same bits.
    assert_eq!(particles(ro), (CONSIM_STATUS_OK, parts));
    assert_eq!(run(ro, bnn, [0.0, 0.5], eye), (CONSIM_STATUS_OK, good));
}

#[test]
fn failed_training_leaves_the_model_byte_identical() {
    let mut c = bnn_config();
    c.learning_rate = 1e30; // finite, and the first update overflows the weights
    let mut n = 0;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_bnn_footprint(&c, &mut n) },
        CONSIM_STATUS_OK
    );
    let mut b = Block::new(n, 0);
    let mut h = null_mut();
    // SAFETY: b holds the footprint, 8-aligned.
    assert_eq!(
        unsafe { consim_bnn_init(b.ptr(), n, &c, &mut h) },
        CONSIM_STATUS_OK
    );
    assert_eq!(add_data(h), CONSIM_STATUS_OK);
    let before = b.object().to_vec();
    let mut loss = -7.0f32;
    // SAFETY: valid out pointer.
    let s = unsafe { consim_bnn_train(h, 3, &mut loss) };
    assert_eq!(s, CONSIM_STATUS_NON_FINITE);
    assert_eq!(loss, -7.0);
    let changed = b
        .object()
        .iter()
        .zip(&before)
        .filter(|(x, y)| x != y)
        .count();
    assert_eq!(changed, 0, "a failed training changed {changed} bytes");
}

#[test]
fn overflowing_finite_inputs_are_rejected_not_answered_with_infinities() {
    // A state change of FLT_MAX: rejected (it used to be stored, and training then gave OK
    // with a finite loss and predictions with a mean of -inf and a NaN variance).
    let (b, h) = new_bnn(0);
    let before = b.object().to_vec();
    let x = [0.0f32, 0.0];
    let xn = [f32::MAX, 0.0];
    // SAFETY: arrays of the stated lengths.
    let s = unsafe { consim_bnn_add_transitions(h, x.as_ptr(), 2, U.as_ptr(), 1, xn.as_ptr(), 2) };
    assert_eq!(s, CONSIM_STATUS_INVALID_ARGUMENT);
    let xn = [f32::MAX, 0.0];
    let x = [-f32::MAX, 0.0];
    // SAFETY: as above.
    let s = unsafe { consim_bnn_add_transitions(h, x.as_ptr(), 2, U.as_ptr(), 1, xn.as_ptr(), 2) };
    assert_eq!(s, CONSIM_STATUS_INVALID_ARGUMENT);
    assert!(b.object() == before.as_slice());

    // A prediction far outside the data: either finite or NON_FINITE, never OK with inf.
    assert_eq!(add_data(h), CONSIM_STATUS_OK);
    let mut loss = 0.0;
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_bnn_train(h, 5, &mut loss) },
        CONSIM_STATUS_OK
    );
    let mut rm = [0u64; 4];
    let rng = new_rng(&mut rm);
    let rng_before = rm;
    let x = [f32::MAX, -f32::MAX];
    let u = [f32::MAX];
    let (mut m, mut v) = ([1.0f32; 2], [1.0f32; 2]);
    // SAFETY: arrays of the stated lengths.
    let s = unsafe {
        consim_bnn_predict(
            h,
            x.as_ptr(),
            2,
            u.as_ptr(),
            1,
            2,
            rng,
            m.as_mut_ptr(),
            2,
            v.as_mut_ptr(),
            2,
        )
    };
    if s == CONSIM_STATUS_OK {
        assert!(m.iter().chain(&v).all(|x| x.is_finite()), "{m:?} {v:?}");
    } else {
        assert_eq!(s, CONSIM_STATUS_NON_FINITE);
        assert_eq!((m, v), ([1.0; 2], [1.0; 2]));
        assert_eq!(rm, rng_before, "the stream advanced on failure");
    }

    // consim_math_dot of finite inputs whose products overflow.
    let a = [f32::MAX, f32::MAX];
    let mut out = 3.0f32;
    // SAFETY: arrays of the stated lengths.
    let s = unsafe { consim::math::consim_math_dot(a.as_ptr(), a.as_ptr(), 2, &mut out) };
    assert_eq!((s, out), (CONSIM_STATUS_NON_FINITE, 3.0));
    let (a, b2) = ([f32::MAX, f32::MAX], [1.0f32, 1.0]);
    // SAFETY: as above.
    let s = unsafe { consim::math::consim_math_dot(a.as_ptr(), b2.as_ptr(), 2, &mut out) };
    assert_eq!((s, out), (CONSIM_STATUS_NON_FINITE, 3.0));
}

#[test]
fn nan_or_inf_in_a_config_field_gives_non_finite() {
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut n = 0usize;
        for field in 0..4 {
            let mut c = posterior_config();
            *[
                &mut c.beta,
                &mut c.delta,
                &mut c.step,
                &mut c.rejuvenation_scale,
            ][field] = bad;
            // SAFETY: valid pointers.
            let s = unsafe { consim_posterior_footprint(&c, &mut n) };
            assert_eq!(s, CONSIM_STATUS_NON_FINITE, "posterior field {field}");
        }
        for field in 0..5 {
            let mut c = bnn_config();
            let f = [
                &mut c.dropout,
                &mut c.log_std_min,
                &mut c.log_std_max,
                &mut c.learning_rate,
                &mut c.weight_decay,
            ];
            *f.into_iter().nth(field).unwrap() = bad;
            // SAFETY: valid pointers.
            let s = unsafe { consim_bnn_footprint(&c, &mut n) };
            assert_eq!(s, CONSIM_STATUS_NON_FINITE, "bnn field {field}");
        }
        for field in 0..2 {
            let mut r = rollout_config();
            *[&mut r.policy_dropout, &mut r.jitter][field] = bad;
            // SAFETY: valid pointers.
            let s = unsafe { consim_rollout_footprint(&bnn_config(), &r, &mut n) };
            assert_eq!(s, CONSIM_STATUS_NON_FINITE, "rollout field {field}");
        }
        for field in 0..4 {
            let mut c = consim_user_config_t {
                beta: 2.0,
                deterministic: 0,
                mistake_rate: 0.1,
                equal_threshold: 0.0,
                myopic_gamma: 1.0,
                skip: 0,
                skip_threshold: 0.0,
            };
            *[
                &mut c.beta,
                &mut c.mistake_rate,
                &mut c.equal_threshold,
                &mut c.myopic_gamma,
            ][field] = bad;
            let mut b = Block::new(CONSIM_USER_FOOTPRINT, 0);
            let w = [1.0f32, 0.0];
            let mut h = null_mut();
            // SAFETY: b holds the footprint; arrays of the stated lengths.
            let s = unsafe { consim_user_init(b.ptr(), b.len, &c, w.as_ptr(), 2, 1, &mut h) };
            assert_eq!(s, CONSIM_STATUS_NON_FINITE, "user field {field}");
            assert!(h.is_null());
        }
    }
}

/// A road of `n` straight lanes along +x (one piece each) and its two borders.
fn straight_road(n: u32) -> consim::road::consim_road_config_t {
    use consim::road::*;
    let line = |y: f32, westward: bool| {
        let (x0, x1) = if westward {
            (400.0, -50.0)
        } else {
            (-50.0, 400.0)
        };
        let piece = consim_road_piece_t {
            kind: CONSIM_ROAD_PIECE_LINE,
            x0,
            y0: y,
            x1,
            y1: y,
            radius: 0.0,
            start: 0.0,
            sweep: 0.0,
        };
        consim_road_path_t {
            n_pieces: 1,
            pieces: [piece; CONSIM_ROAD_MAX_PIECES],
        }
    };
    let mut c = consim_road_config_t {
        lane_width: 4.0,
        speed_limit: 15.0,
        n_lanes: n,
        n_borders: 2,
        lanes: [line(0.0, false); CONSIM_ROAD_MAX_LANES],
        borders: [line(-2.0, false); CONSIM_ROAD_MAX_BORDERS],
    };
    for (i, l) in c.lanes.iter_mut().enumerate() {
        *l = line(4.0 * i as f32, false);
    }
    c.borders[1] = line(4.0 * n as f32 - 2.0, true);
    c
}

#[test]
fn equal_objects_stay_byte_equal_after_the_same_calls() {
    // Issue 14 item 4: objects built over memory pre-filled with 0x00 and with 0xA5 are
    // byte-equal after init and after the same calls (no padding byte keeps what the memory
    // held, and none is written from the stack).
    // Posterior after answers.
    let post = |fill| {
        let (b, h) = new_posterior(fill);
        for _ in 0..3 {
            assert_eq!(exercise_posterior(h), CONSIM_STATUS_OK);
        }
        b
    };
    assert_eq!(post(0x00).object(), post(0xA5).object(), "posterior");
    // Model after data and training.
    let bnn = |fill| {
        let (b, h) = new_bnn(fill);
        let mut rm = [0u64; 4];
        let rng = new_rng(&mut rm);
        assert_eq!(exercise_bnn(h, rng), CONSIM_STATUS_OK);
        b
    };
    assert_eq!(bnn(0x00).object(), bnn(0xA5).object(), "bnn");
    // World after a reset and steps, for every scenario.
    for scenario in 0..5 {
        let world = |fill| {
            let mut b = Block::new(CONSIM_WORLD_FOOTPRINT, fill);
            let c = consim_world_config_t {
                scenario,
                horizon: 0,
                observation: CONSIM_OBSERVATION_DEFAULT,
                flags: 0,
                dt: 0.0,
            };
            let mut h = null_mut();
            let (mut obs, mut n, mut done) = ([0.0f32; CONSIM_OBSERVATION_MAX], 0usize, 0u32);
            // SAFETY: b holds the footprint, 8-aligned; arrays of the stated lengths.
            unsafe {
                assert_eq!(
                    consim_world_init(b.ptr(), b.len, &c, 3, &mut h),
                    CONSIM_STATUS_OK
                );
                assert_eq!(consim_world_reset(h, 11), CONSIM_STATUS_OK);
                for _ in 0..5 {
                    let a = [0.01f32, 0.5];
                    let s = consim_world_step(
                        h,
                        a.as_ptr(),
                        2,
                        obs.as_mut_ptr(),
                        obs.len(),
                        &mut n,
                        &mut done,
                    );
                    assert_eq!(s, CONSIM_STATUS_OK);
                }
            }
            b
        };
        assert_eq!(
            world(0x00).object(),
            world(0xA5).object(),
            "world {scenario}"
        );
    }
    // Road object (every lane count).
    for lanes in 1..=consim::road::CONSIM_ROAD_MAX_LANES as u32 {
        let rc = straight_road(lanes);
        let road = |fill| {
            let mut b = Block::new(consim::road::CONSIM_ROAD_FOOTPRINT, fill);
            let mut h = null_mut();
            // SAFETY: b holds the footprint, 8-aligned.
            let s = unsafe { consim::road::consim_road_init(b.ptr(), b.len, &rc, &mut h) };
            assert_eq!(s, CONSIM_STATUS_OK);
            b
        };
        assert_eq!(
            road(0x00).object(),
            road(0xA5).object(),
            "road of {lanes} lanes"
        );
    }
    // Simulated user after answers.
    let ucfg = consim_user_config_t {
        beta: 2.0,
        deterministic: 0,
        mistake_rate: 0.1,
        equal_threshold: 0.0,
        myopic_gamma: 1.0,
        skip: 0,
        skip_threshold: 0.0,
    };
    let w = [0.5f32, -0.5, 0.25];
    let user = |fill| {
        let mut b = Block::new(CONSIM_USER_FOOTPRINT, fill);
        let mut h = null_mut();
        // SAFETY: b holds the footprint, 8-aligned; arrays of the stated lengths.
        unsafe {
            assert_eq!(
                consim_user_init(b.ptr(), b.len, &ucfg, w.as_ptr(), 3, 9, &mut h),
                CONSIM_STATUS_OK
            );
            for k in 0..4 {
                let psi = [0.1 * k as f32, -0.2, 0.3];
                let mut a = 0i32;
                assert_eq!(
                    consim_user_answer(h, psi.as_ptr(), 3, &mut a),
                    CONSIM_STATUS_OK
                );
            }
        }
        b
    };
    assert_eq!(user(0x00).object(), user(0xA5).object(), "user");
}

//! The posterior and simulated-user C ABI exercised from Rust: footprints, the handle rules,
//! bit-identity with the Rust API, and failed calls writing nothing.

use consim::posterior::*;
use consim::status::consim_status_t::*;
use consim::user::*;
use consim_core::reward::{Answer, Posterior, PosteriorConfig};
use std::ptr::{null, null_mut};

#[repr(C, align(8))]
struct Aligned<const N: usize>([u8; N]);

fn config(dim: u32, m: u32, cap: u32) -> consim_posterior_config_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_posterior_config_default(dim, m, cap, c.as_mut_ptr()) },
        CONSIM_STATUS_OK
    );
    // SAFETY: written on success.
    unsafe { c.assume_init() }
}

#[test]
fn footprints_match_the_formula_and_reference_fits_64k() {
    for (d, m, c) in [
        (1u32, 2u32, 1u32),
        (5, 512, 256),
        (16, 1000, 64),
        (3, 65_536, 65_536),
    ] {
        let cfg = config(d, m, c);
        let mut bytes = 0usize;
        // SAFETY: valid pointers.
        assert_eq!(
            unsafe { consim_posterior_footprint(&cfg, &mut bytes) },
            CONSIM_STATUS_OK
        );
        let (d, m, c) = (d as usize, m as usize, c as usize);
        let want = (CONSIM_POSTERIOR_HEADER_BYTES + 4 * (m * (d + 3) + c * (d + 1) + 2 * d * d))
            .div_ceil(8)
            * 8;
        assert_eq!(bytes, want);
    }
    let mut bytes = 0usize;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_posterior_footprint(&config(5, 512, 256), &mut bytes) },
        CONSIM_STATUS_OK
    );
    assert_eq!(bytes, CONSIM_POSTERIOR_REFERENCE_FOOTPRINT);
    assert!(bytes <= 64 * 1024);
    let mut bad = config(5, 512, 256);
    bad.sampler = 7;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_posterior_footprint(&bad, &mut bytes) },
        CONSIM_STATUS_UNKNOWN_ENUM
    );
    bad = config(0, 512, 256);
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_posterior_footprint(&bad, &mut bytes) },
        CONSIM_STATUS_INVALID_ARGUMENT
    );
    bad = config(5, 1, 256);
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_posterior_footprint(&bad, &mut bytes) },
        CONSIM_STATUS_INVALID_ARGUMENT
    );
    let mut ub = 0usize;
    // SAFETY: valid pointer.
    assert_eq!(unsafe { consim_user_footprint(&mut ub) }, CONSIM_STATUS_OK);
    assert_eq!(ub, CONSIM_USER_FOOTPRINT);
}

#[test]
fn c_api_gives_the_rust_api_bits_and_refuses_bad_input() {
    const FOOT: usize = 256 + 4 * (64 * 6 + 8 * 4 + 18) + 8;
    let mut mem = Box::new(Aligned::<FOOT>([0; FOOT]));
    let cfg = config(3, 64, 8);
    let mut h: *mut consim_posterior_t = null_mut();
    let base = mem.0.as_mut_ptr().cast();
    // Too small, misaligned, NULL: nothing written.
    // SAFETY: pointers valid for the given lengths.
    unsafe {
        assert_eq!(
            consim_posterior_init(base, 100, &cfg, 1, &mut h),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert_eq!(
            consim_posterior_init(mem.0.as_mut_ptr().add(4).cast(), FOOT - 4, &cfg, 1, &mut h),
            CONSIM_STATUS_MISALIGNED
        );
        assert_eq!(
            consim_posterior_init(base, FOOT, null(), 1, &mut h),
            CONSIM_STATUS_NULL_POINTER
        );
        assert!(h.is_null());
        assert_eq!(
            consim_posterior_init(base, FOOT, &cfg, 1, &mut h),
            CONSIM_STATUS_OK
        );
    }
    assert!(!h.is_null());
    // The same sequence through the Rust API.
    let rcfg = PosteriorConfig::particles(3, 64, 8);
    let mut arena = vec![0.0f32; rcfg.floats_needed()];
    let mut rp = Posterior::new(rcfg, &mut arena, 1).unwrap();
    let psis = [1.0f32, 0.5, -0.2, 0.0, 2.0, 1.0];
    let codes = [1i32, -1];
    // SAFETY: valid handle and arrays.
    unsafe {
        assert_eq!(
            consim_posterior_add_answer(h, psis.as_ptr(), 3, 1),
            CONSIM_STATUS_OK
        );
        assert_eq!(
            consim_posterior_add_answers(h, psis.as_ptr(), 6, codes.as_ptr(), 2),
            CONSIM_STATUS_OK
        );
    }
    rp.update(&psis[..3], Answer::PreferA).unwrap();
    rp.update_many(&psis, &[Answer::PreferA, Answer::PreferB])
        .unwrap();
    let mut s = vec![0.0f32; 64 * 3];
    let mut w = vec![0.0f32; 64];
    // SAFETY: valid handle and arrays.
    unsafe {
        assert_eq!(
            consim_posterior_samples(h, s.as_mut_ptr(), s.len()),
            CONSIM_STATUS_OK
        );
        assert_eq!(
            consim_posterior_weights(h, w.as_mut_ptr(), w.len()),
            CONSIM_STATUS_OK
        );
    }
    assert_eq!(s, rp.samples());
    assert_eq!(w, rp.weights());
    // Acquisition and best pair agree with the pure functions.
    let feats = [
        0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.3, -0.2, 0.9,
    ];
    let (mut i, mut j, mut sc, mut ig) = (0u32, 0u32, 0.0f32, 0.0f32);
    // SAFETY: valid handle and arrays.
    unsafe {
        assert_eq!(
            consim_posterior_best_pair(
                h,
                feats.as_ptr(),
                12,
                4,
                CONSIM_ACQUISITION_INFORMATION_GAIN,
                &mut i,
                &mut j,
                &mut sc
            ),
            CONSIM_STATUS_OK
        );
        assert_eq!(
            consim_posterior_acquisition(
                h,
                CONSIM_ACQUISITION_INFORMATION_GAIN,
                psis.as_ptr(),
                3,
                &mut ig
            ),
            CONSIM_STATUS_OK
        );
    }
    let mut rng = consim_core::rng::Rng::from_seed(0);
    let c = consim_core::query::best_pair(
        &view(rp.samples(), rp.weights(), 3, 1.0),
        &feats,
        consim_core::query::Acquisition::InformationGain,
        &mut rng,
    )
    .unwrap();
    assert_eq!((i as usize, j as usize, sc), (c.first, c.second, c.score));
    assert_eq!(
        ig,
        consim_core::query::information_gain(&view(rp.samples(), rp.weights(), 3, 1.0), &psis[..3])
            .unwrap()
    );
    let (mut ess, mut n) = (0.0f32, 0usize);
    let (mut g, mut a) = (9.0f32, 9.0f32);
    // SAFETY: valid handle and pointers.
    unsafe {
        assert_eq!(
            consim_posterior_stats(h, &mut ess, &mut n),
            CONSIM_STATUS_OK
        );
        assert_eq!(
            consim_posterior_goodness(h, psis.as_ptr(), 3, &mut g, &mut a),
            CONSIM_STATUS_OK
        );
    }
    assert_eq!(n, 3);
    assert_eq!(ess, rp.ess());
    assert_eq!(g, rp.goodness(&psis[..3]).unwrap());
    assert_eq!(a, rp.alignment(&psis[..3]).unwrap());

    // Bad input: status, and the object memory is bit-identical.
    let snapshot = mem.0.to_vec();
    let nan = [f32::NAN, 0.0, 0.0];
    let zero = [0.0f32; 3];
    let mut out = [7.0f32; 3];
    // SAFETY: valid handle and arrays (lengths as passed).
    unsafe {
        assert_eq!(
            consim_posterior_add_answer(h, nan.as_ptr(), 3, 1),
            CONSIM_STATUS_NON_FINITE
        );
        assert_eq!(
            consim_posterior_add_answer(h, zero.as_ptr(), 3, 1),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            consim_posterior_add_answer(h, psis.as_ptr(), 3, 5),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            consim_posterior_add_answer(h, psis.as_ptr(), 3, 0),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            consim_posterior_add_answer(h, psis.as_ptr(), 2, 1),
            CONSIM_STATUS_DIMENSION_MISMATCH
        );
        assert_eq!(
            consim_posterior_add_answer(h, null(), 3, 1),
            CONSIM_STATUS_NULL_POINTER
        );
        let many = [1.0f32; 3 * 6];
        let ones = [1i32; 6];
        assert_eq!(
            consim_posterior_add_answers(h, many.as_ptr(), 18, ones.as_ptr(), 6),
            CONSIM_STATUS_CAPACITY_EXCEEDED
        );
        assert_eq!(
            consim_posterior_acquisition(h, 4, psis.as_ptr(), 3, &mut out[0]),
            CONSIM_STATUS_UNKNOWN_ENUM
        );
        assert_eq!(
            consim_posterior_mean(h, 0, out.as_mut_ptr(), 2),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert_eq!(
            consim_posterior_best_pair(h, feats.as_ptr(), 12, 3, 0, &mut i, &mut j, null_mut()),
            CONSIM_STATUS_DIMENSION_MISMATCH
        );
    }
    assert_eq!(out, [7.0; 3], "outputs untouched on error");
    assert_eq!(
        mem.0.to_vec(),
        snapshot,
        "object memory bit-identical after failed calls"
    );
    // Fill to capacity (3 + 5 = 8), then refuse.
    let five = [0.5f32, 1.0, 0.0].repeat(5);
    let m1 = [-1i32; 5];
    // SAFETY: valid handle and arrays.
    unsafe {
        assert_eq!(
            consim_posterior_add_answers(h, five.as_ptr(), 15, m1.as_ptr(), 5),
            CONSIM_STATUS_OK
        );
        let full = mem.0.to_vec();
        assert_eq!(
            consim_posterior_add_answer(h, psis.as_ptr(), 3, 1),
            CONSIM_STATUS_CAPACITY_EXCEEDED
        );
        assert_eq!(mem.0.to_vec(), full);
        assert_eq!(consim_posterior_deinit(h), CONSIM_STATUS_OK);
        assert_eq!(consim_posterior_deinit(h), CONSIM_STATUS_INVALID_HANDLE);
        assert_eq!(
            consim_posterior_samples(h, s.as_mut_ptr(), s.len()),
            CONSIM_STATUS_INVALID_HANDLE
        );
    }
}

#[test]
fn user_answers_like_the_core_user() {
    let mut mem = Box::new(Aligned::<{ CONSIM_USER_FOOTPRINT }>(
        [0; CONSIM_USER_FOOTPRINT],
    ));
    let w = [0.3f32, -0.4];
    let ucfg = consim_user_config_t {
        beta: 2.0,
        deterministic: 0,
        mistake_rate: 0.1,
        equal_threshold: 0.0,
        myopic_gamma: 1.0,
        skip: 0,
        skip_threshold: 0.0,
    };
    let mut u: *mut consim_user_t = null_mut();
    // SAFETY: valid memory and pointers.
    unsafe {
        let mut bad = ucfg;
        bad.deterministic = 2;
        assert_eq!(
            consim_user_init(
                mem.0.as_mut_ptr().cast(),
                CONSIM_USER_FOOTPRINT,
                &bad,
                w.as_ptr(),
                2,
                5,
                &mut u
            ),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            consim_user_init(
                mem.0.as_mut_ptr().cast(),
                CONSIM_USER_FOOTPRINT,
                &ucfg,
                w.as_ptr(),
                2,
                5,
                &mut u
            ),
            CONSIM_STATUS_OK
        );
    }
    let mut core = consim_core::reward::SimulatedUser::new(
        &w,
        consim_core::reward::UserConfig {
            mistake_rate: 0.1,
            ..consim_core::reward::UserConfig::noisy(2.0)
        },
        5,
    )
    .unwrap();
    for k in 0..200 {
        let psi = [(k as f32 * 0.37).sin() * 3.0, (k as f32 * 0.11).cos() * 3.0];
        let mut a = 9i32;
        // SAFETY: valid handle and pointers.
        assert_eq!(
            unsafe { consim_user_answer(u, psi.as_ptr(), 2, &mut a) },
            CONSIM_STATUS_OK
        );
        assert_eq!(a, core.answer(&psi).unwrap().code());
    }
    let mut a = 9i32;
    let nan = [f32::NAN, 0.0];
    // SAFETY: valid handle and pointers.
    unsafe {
        assert_eq!(
            consim_user_answer(u, nan.as_ptr(), 2, &mut a),
            CONSIM_STATUS_NON_FINITE
        );
        assert_eq!(a, 9);
        assert_eq!(consim_user_deinit(u), CONSIM_STATUS_OK);
        assert_eq!(
            consim_user_answer(u, nan.as_ptr(), 2, &mut a),
            CONSIM_STATUS_INVALID_HANDLE
        );
    }
}

/// The validated posterior view of `(samples, weights, dim, beta)` (panics on bad input).
fn view<'a>(s: &'a [f32], w: &'a [f32], d: usize, beta: f32) -> consim_core::reward::SampleSet<'a> {
    consim_core::reward::SampleSet::new(s, w, d, beta).unwrap()
}

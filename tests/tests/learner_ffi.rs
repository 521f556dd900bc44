//! The learner's C ABI (`consim_learner_t`) exercised from Rust: the footprint formula,
//! bit-identity with the core `Learner`, save/restore through C, and bad input (NULL,
//! lengths, unknown enums, NaN, calls out of order) giving a status with the object's bytes
//! unchanged.

use consim::learner::*;
use consim::posterior::{CONSIM_ACQUISITION_INFORMATION_GAIN, CONSIM_ANSWER_PREFER_A};
use consim::status::consim_status_t::{self, *};
use consim_core::features::TrajectoryView;
use consim_core::learn::Learner;
use consim_core::reward::Answer;
use consim_core::rng::{Rng, StreamId};
use std::ptr::{null, null_mut};

const D: usize = 5;

fn config(method: u32) -> consim_learner_config_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_learner_config_default(method, 0, c.as_mut_ptr()) },
        CONSIM_STATUS_OK
    );
    // SAFETY: written on success.
    let mut c = unsafe { c.assume_init() };
    c.posterior.samples = 64;
    c.posterior.evidence_capacity = 128;
    c.max_steps = 40;
    c.max_candidates = 6;
    c.synthesis.horizon = 0;
    c.segmentation.min_length = 3;
    c.seed = 11;
    c
}

struct Obj {
    mem: Vec<u64>,
    h: *mut consim_learner_t,
}

impl Obj {
    fn new(c: &consim_learner_config_t) -> Obj {
        let mut bytes = 0usize;
        // SAFETY: valid pointers.
        assert_eq!(
            unsafe { consim_learner_footprint(c, &mut bytes) },
            CONSIM_STATUS_OK
        );
        let mut mem = vec![0u64; bytes.div_ceil(8)];
        let mut h = null_mut();
        // SAFETY: mem holds `bytes` aligned bytes.
        let s = unsafe { consim_learner_init(mem.as_mut_ptr().cast(), bytes, c, &mut h) };
        assert_eq!(s, CONSIM_STATUS_OK);
        Obj { mem, h }
    }
    fn bytes(&self) -> Vec<u64> {
        self.mem.clone()
    }
}

type Traj = (Vec<[f32; 4]>, Vec<f32>, Vec<f32>);

fn candidates(i: u64, n: usize) -> Vec<Traj> {
    let mut r = Rng::stream(i, StreamId::USER_DEFINED);
    (0..n)
        .map(|_| {
            let (mut s, mut u, mut f) = (vec![], vec![], vec![]);
            let turn = r.uniform_in(-0.3, 0.3);
            for t in 0..30 {
                let h = if (8..20).contains(&t) { turn } else { 0.0 };
                s.push([t as f32, 0.0, h, 8.0]);
                u.extend([0.0, 0.1]);
                f.extend((0..D).map(|_| r.uniform_in(-0.5, 0.5)));
            }
            (s, u, f)
        })
        .collect()
}

fn packed(c: &[Traj]) -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<u32>) {
    let mut p = (vec![], vec![], vec![], vec![]);
    for t in c {
        p.0.extend(t.0.as_flattened());
        p.1.extend(&t.1);
        p.2.extend(&t.2);
        p.3.push(t.0.len() as u32);
    }
    p
}

fn next(o: &Obj, c: &[Traj]) -> consim_status_t {
    let (s, a, f, l) = packed(c);
    let (mut i, mut j) = (0, 0);
    // SAFETY: valid arrays and out pointers.
    unsafe {
        consim_learner_next_query_from_candidates(
            o.h,
            s.as_ptr(),
            s.len(),
            a.as_ptr(),
            a.len(),
            f.as_ptr(),
            f.len(),
            l.as_ptr(),
            l.len(),
            &mut i,
            &mut j,
        )
    }
}

fn query(o: &Obj) -> consim_learner_query_t {
    let mut q = consim_learner_query_t::default();
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_query(o.h, &mut q) },
        CONSIM_STATUS_OK
    );
    q
}

/// Answers every question by the sign of w·ψ with w = (0.5, −0.5, 0.3, 0.2, −0.1).
fn answer(o: &Obj) -> Vec<i32> {
    let q = query(o);
    let w = [0.5f32, -0.5, 0.3, 0.2, -0.1];
    let mut ans = vec![];
    for i in 0..q.questions {
        let (mut s, mut e) = (0, 0);
        let mut psi = [0.0f32; D];
        // SAFETY: valid pointers.
        let st = unsafe { consim_learner_question(o.h, i, &mut s, &mut e, psi.as_mut_ptr(), D) };
        assert_eq!(st, CONSIM_STATUS_OK);
        let z: f32 = psi.iter().zip(w).map(|(a, b)| a * b).sum();
        ans.push(if z >= 0.0 { 1 } else { -1 });
    }
    // SAFETY: valid array.
    assert_eq!(
        unsafe { consim_learner_answer(o.h, ans.as_ptr(), ans.len()) },
        CONSIM_STATUS_OK
    );
    ans
}

fn samples_bits_of_mean(o: &Obj) -> Vec<u32> {
    let mut m = [0.0f32; D];
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_mean(o.h, m.as_mut_ptr(), D) },
        CONSIM_STATUS_OK
    );
    m.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn default_footprint_is_the_readme_figure() {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_learner_config_default(1, 0, c.as_mut_ptr()) },
        CONSIM_STATUS_OK
    );
    // SAFETY: written on success.
    let c = unsafe { c.assume_init() };
    let mut bytes = 0usize;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_footprint(&c, &mut bytes) },
        CONSIM_STATUS_OK
    );
    assert_eq!(bytes, 188_128, "README.md, section The learner");
}

#[test]
fn footprint_is_the_documented_formula() {
    for method in 0..3 {
        let c = config(method);
        let mut bytes = 0usize;
        // SAFETY: valid pointers.
        assert_eq!(
            unsafe { consim_learner_footprint(&c, &mut bytes) },
            CONSIM_STATUS_OK
        );
        let (d, m, cap, s, n, h, l) = (5usize, 64usize, 128usize, 40usize, 6usize, 0usize, 3usize);
        let floats = m * (d + 3)
            + cap * (d + 1)
            + 2 * d * d
            + 2 * s * (d + 2)
            + 64 * d
            + n * d
            + if h == 0 { 0 } else { 62 * h + 96 }
            + d * d
            + d;
        let words = 128 + if l <= 1 { 0 } else { 21 * s + 3 };
        // The optimiser's state of a synthesised query, with synthesis only.
        let scratch = if h == 0 { 0 } else { 2340 };
        let want = (CONSIM_LEARNER_HEADER_BYTES
            + 16 * (3 * s + 2 + floats.div_ceil(4))
            + 4 * words
            + 4 * scratch)
            .div_ceil(8)
            * 8;
        assert_eq!(bytes, want);
    }
}

#[test]
fn c_learner_equals_the_core_learner_bit_for_bit_and_restores() {
    let c = config(CONSIM_LEARNER_METHOD_EVERY);
    let o = Obj::new(&c);
    // The same configuration in Rust: the C default is the core's with the same edits.
    let mut rc = consim_core::learn::LearnerConfig::experiment(
        consim_core::learn::Method::Every,
        consim_core::segment::SegmentConfig {
            criterion: consim_core::segment::Criterion::none()
                .with(consim_core::segment::Attribute::Speed, 1.0)
                .with(consim_core::segment::Attribute::Heading, 0.1),
            min_length: 3,
            max_segments: Some(8),
            mode: consim_core::segment::PairMode::Joint,
        },
        0.1,
        D,
    );
    rc.posterior = consim_core::reward::PosteriorConfig::particles(D, 64, 128);
    rc.max_steps = 40;
    rc.max_candidates = 6;
    rc.synthesis.horizon = 0;
    rc.seed = 11;
    let mut rows = vec![[0.0f32; 4]; rc.rows_needed()];
    let mut words = vec![0u32; Learner::words_for(&rc)];
    let mut l = Learner::new(rc, &mut rows, &mut words).unwrap();
    let mut saved = vec![];
    for it in 0..12u64 {
        let cs = candidates(it, 6);
        assert_eq!(next(&o, &cs), CONSIM_STATUS_OK);
        let views: Vec<TrajectoryView<'_>> = cs
            .iter()
            .map(|t| TrajectoryView::from_features(&t.0, &t.1, &t.2, rc.dim()).unwrap())
            .collect();
        l.next_query_from_candidates(&views).unwrap();
        assert_eq!(query(&o).questions as usize, l.questions());
        let mut size = 0usize;
        // SAFETY: valid pointers.
        assert_eq!(
            unsafe { consim_learner_save_size(o.h, &mut size) },
            CONSIM_STATUS_OK
        );
        let mut buf = vec![0u8; size];
        let mut written = 0usize;
        // SAFETY: valid pointers.
        assert_eq!(
            unsafe { consim_learner_save(o.h, buf.as_mut_ptr(), size, &mut written) },
            CONSIM_STATUS_OK
        );
        assert_eq!(written, size);
        let mut rbuf = vec![0u8; l.save_len()];
        l.save(&mut rbuf).unwrap();
        assert_eq!(buf, rbuf, "C and Rust save the same bytes");
        saved.push(buf);
        let ans = answer(&o);
        let ra: Vec<Answer> = ans.iter().map(|&c| Answer::from_code(c).unwrap()).collect();
        l.answer(&ra).unwrap();
        let mut mean = [0.0f32; D];
        l.mean(&mut mean).unwrap();
        assert_eq!(
            samples_bits_of_mean(&o),
            mean.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    // Restore the save of iteration 5 (an open query) into fresh memory and continue.
    let o2 = Obj::new(&c);
    // SAFETY: valid buffer.
    assert_eq!(
        unsafe { consim_learner_restore(o2.h, saved[5].as_ptr(), saved[5].len()) },
        CONSIM_STATUS_OK
    );
    let o3 = Obj::new(&c);
    // SAFETY: valid buffer.
    assert_eq!(
        unsafe { consim_learner_restore(o3.h, saved[5].as_ptr(), saved[5].len()) },
        CONSIM_STATUS_OK
    );
    answer(&o2);
    answer(&o3);
    for it in 6..12u64 {
        let cs = candidates(it, 6);
        assert_eq!(next(&o2, &cs), CONSIM_STATUS_OK);
        answer(&o2);
    }
    assert_eq!(samples_bits_of_mean(&o2), samples_bits_of_mean(&o));
}

#[test]
fn bad_input_gives_a_status_and_changes_no_byte() {
    let c = config(CONSIM_LEARNER_METHOD_SELECTIVE);
    let o = Obj::new(&c);
    let check = |o: &Obj, s: consim_status_t, want: consim_status_t, before: &[u64]| {
        assert_eq!(s, want);
        assert_eq!(
            o.bytes(),
            before,
            "object changed by a failed call ({want:?})"
        );
    };
    // Calls out of order: no open query.
    let before = o.bytes();
    let a = [CONSIM_ANSWER_PREFER_A];
    // SAFETY: valid pointers below unless the test says otherwise.
    unsafe {
        check(
            &o,
            consim_learner_answer(o.h, a.as_ptr(), 1),
            CONSIM_STATUS_EMPTY,
            &before,
        );
        let mut v = 0.0f32;
        check(
            &o,
            consim_learner_information(o.h, &mut v),
            CONSIM_STATUS_EMPTY,
            &before,
        );
        let (mut s, mut e) = (0, 0);
        let mut psi = [0.0f32; D];
        check(
            &o,
            consim_learner_question(o.h, 0, &mut s, &mut e, psi.as_mut_ptr(), D),
            CONSIM_STATUS_EMPTY,
            &before,
        );
        let mut n = 0usize;
        check(
            &o,
            consim_learner_trajectory(o.h, 0, null_mut(), 0, null_mut(), 0, null_mut(), 0, &mut n),
            CONSIM_STATUS_EMPTY,
            &before,
        );
    }
    // Open a query, then bad answers and bad queries leave it as it was.
    let cs = candidates(1, 4);
    assert_eq!(next(&o, &cs), CONSIM_STATUS_OK);
    let before = o.bytes();
    // SAFETY: as above.
    unsafe {
        let two = [1, -1];
        check(
            &o,
            consim_learner_answer(o.h, two.as_ptr(), 2),
            CONSIM_STATUS_DIMENSION_MISMATCH,
            &before,
        );
        let eq = [0];
        check(
            &o,
            consim_learner_answer(o.h, eq.as_ptr(), 1),
            CONSIM_STATUS_INVALID_ARGUMENT,
            &before,
        );
        let junk = [7];
        check(
            &o,
            consim_learner_answer(o.h, junk.as_ptr(), 1),
            CONSIM_STATUS_INVALID_ARGUMENT,
            &before,
        );
        check(
            &o,
            consim_learner_answer(o.h, null(), 1),
            CONSIM_STATUS_NULL_POINTER,
            &before,
        );
        check(
            &o,
            consim_learner_answer(null_mut(), a.as_ptr(), 1),
            CONSIM_STATUS_NULL_POINTER,
            &before,
        );
        let mut q = consim_learner_query_t::default();
        check(
            &o,
            consim_learner_query(o.h.cast::<u8>().add(4).cast(), &mut q),
            CONSIM_STATUS_MISALIGNED,
            &before,
        );
        let (mut s, mut e) = (0, 0);
        let mut psi = [0.0f32; D];
        check(
            &o,
            consim_learner_question(o.h, 1, &mut s, &mut e, psi.as_mut_ptr(), D),
            CONSIM_STATUS_INVALID_ARGUMENT,
            &before,
        );
        check(
            &o,
            consim_learner_question(o.h, 0, &mut s, &mut e, psi.as_mut_ptr(), 4),
            CONSIM_STATUS_DIMENSION_MISMATCH,
            &before,
        );
        let mut m = [0.0f32; 4];
        check(
            &o,
            consim_learner_mean(o.h, m.as_mut_ptr(), 4),
            CONSIM_STATUS_DIMENSION_MISMATCH,
            &before,
        );
        let w = [f32::NAN, 0.0, 0.0, 0.0, 1.0];
        let mut g = 0.0f32;
        check(
            &o,
            consim_learner_goodness(o.h, w.as_ptr(), D, &mut g, null_mut()),
            CONSIM_STATUS_NON_FINITE,
            &before,
        );
        let mut n = 0usize;
        let mut small = [0.0f32; 4];
        check(
            &o,
            consim_learner_trajectory(
                o.h,
                0,
                small.as_mut_ptr(),
                4,
                null_mut(),
                0,
                null_mut(),
                0,
                &mut n,
            ),
            CONSIM_STATUS_BUFFER_TOO_SMALL,
            &before,
        );
        check(
            &o,
            consim_learner_trajectory(o.h, 2, null_mut(), 0, null_mut(), 0, null_mut(), 0, &mut n),
            CONSIM_STATUS_INVALID_ARGUMENT,
            &before,
        );
    }
    // Bad candidate sets: NaN, wrong lengths, one candidate, too many.
    let mut nan = candidates(2, 4);
    nan[2].2[17] = f32::NAN;
    let before = o.bytes();
    check(&o, next(&o, &nan), CONSIM_STATUS_NON_FINITE, &before);
    check(
        &o,
        next(&o, &candidates(2, 1)),
        CONSIM_STATUS_INVALID_ARGUMENT,
        &before,
    );
    check(
        &o,
        next(&o, &candidates(2, 7)),
        CONSIM_STATUS_CAPACITY_EXCEEDED,
        &before,
    );
    let (s, a2, f, mut l) = packed(&candidates(2, 3));
    l[1] += 1;
    let (mut i, mut j) = (0, 0);
    // SAFETY: valid arrays (the lengths disagree with them: that is the test).
    let st = unsafe {
        consim_learner_next_query_from_candidates(
            o.h,
            s.as_ptr(),
            s.len(),
            a2.as_ptr(),
            a2.len(),
            f.as_ptr(),
            f.len(),
            l.as_ptr(),
            3,
            &mut i,
            &mut j,
        )
    };
    check(&o, st, CONSIM_STATUS_DIMENSION_MISMATCH, &before);
    // Synthesis is disabled in this configuration.
    let mut wmem = vec![0u64; consim::world::CONSIM_WORLD_FOOTPRINT.div_ceil(8)];
    let mut wc: consim::world::consim_world_config_t = unsafe { std::mem::zeroed() };
    wc.scenario = 0;
    wc.dt = 0.1;
    let mut w = null_mut();
    // SAFETY: valid memory and pointers.
    assert_eq!(
        unsafe {
            consim::world::consim_world_init(
                wmem.as_mut_ptr().cast(),
                consim::world::CONSIM_WORLD_FOOTPRINT,
                &wc,
                0,
                &mut w,
            )
        },
        CONSIM_STATUS_OK
    );
    // SAFETY: valid handles.
    check(
        &o,
        unsafe { consim_learner_next_query_synthesized(o.h, w, 1) },
        CONSIM_STATUS_INVALID_ARGUMENT,
        &before,
    );
    // SAFETY: a world handle is not a learner.
    check(
        &o,
        unsafe { consim_learner_next_query_synthesized(w.cast(), w, 1) },
        CONSIM_STATUS_INVALID_HANDLE,
        &before,
    );
    // Restore: corrupt, truncated.
    let mut size = 0usize;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_save_size(o.h, &mut size) },
        CONSIM_STATUS_OK
    );
    let mut buf = vec![0u8; size];
    let mut n = 0usize;
    // SAFETY: too small a buffer first (nothing written), then the right one.
    unsafe {
        check(
            &o,
            consim_learner_save(o.h, buf.as_mut_ptr(), size - 1, &mut n),
            CONSIM_STATUS_BUFFER_TOO_SMALL,
            &before,
        );
        assert!(buf.iter().all(|&b| b == 0));
        assert_eq!(
            consim_learner_save(o.h, buf.as_mut_ptr(), size, &mut n),
            CONSIM_STATUS_OK
        );
    }
    let other = Obj::new(&c);
    let ob = other.bytes();
    let mut bad = buf.clone();
    bad[100] ^= 4;
    // SAFETY: valid buffers.
    unsafe {
        check(
            &other,
            consim_learner_restore(other.h, bad.as_ptr(), bad.len()),
            CONSIM_STATUS_INVALID_ARGUMENT,
            &ob,
        );
        check(
            &other,
            consim_learner_restore(other.h, buf.as_ptr(), buf.len() - 8),
            CONSIM_STATUS_DIMENSION_MISMATCH,
            &ob,
        );
        check(
            &other,
            consim_learner_restore(other.h, null(), 8),
            CONSIM_STATUS_NULL_POINTER,
            &ob,
        );
    }
    // Configurations: unknown enums, NaN, out of range.
    let mut bytes = 0usize;
    for (edit, want) in [
        (
            Box::new(|c: &mut consim_learner_config_t| c.method = 3) as Box<dyn Fn(&mut _)>,
            CONSIM_STATUS_UNKNOWN_ENUM,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.acquisition = 9),
            CONSIM_STATUS_UNKNOWN_ENUM,
        ),
        (
            // Joint information is not a pair acquisition (the selective pair's objective).
            Box::new(|c: &mut consim_learner_config_t| c.acquisition = 3),
            CONSIM_STATUS_INVALID_ARGUMENT,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.selective_pair = 2),
            CONSIM_STATUS_UNKNOWN_ENUM,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.segmentation.mode = 5),
            CONSIM_STATUS_UNKNOWN_ENUM,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.dt = f32::NAN),
            CONSIM_STATUS_NON_FINITE,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.max_steps = 0),
            CONSIM_STATUS_INVALID_ARGUMENT,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.max_steps = 5000),
            CONSIM_STATUS_CAPACITY_EXCEEDED,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.segmentation.max_segments = 65),
            CONSIM_STATUS_CAPACITY_EXCEEDED,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.synthesis.horizon = 41),
            CONSIM_STATUS_INVALID_ARGUMENT,
        ),
        (
            Box::new(|c: &mut consim_learner_config_t| c.posterior.samples = 1),
            CONSIM_STATUS_INVALID_ARGUMENT,
        ),
    ] {
        let mut b = c;
        edit(&mut b);
        // SAFETY: valid pointers.
        assert_eq!(unsafe { consim_learner_footprint(&b, &mut bytes) }, want);
        let mut mem = vec![0u64; 1 << 16];
        let mut h = null_mut();
        // SAFETY: valid memory; nothing is written on error.
        assert_eq!(
            unsafe { consim_learner_init(mem.as_mut_ptr().cast(), 8 << 16, &b, &mut h) },
            want
        );
        assert!(h.is_null() && mem.iter().all(|&v| v == 0));
    }
    // SAFETY: NULL pointers.
    unsafe {
        assert_eq!(
            consim_learner_footprint(null(), &mut bytes),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_learner_config_default(0, 9, &mut config(0)),
            CONSIM_STATUS_UNKNOWN_ENUM
        );
        assert_eq!(
            consim_learner_config_default(4, 0, &mut config(0)),
            CONSIM_STATUS_UNKNOWN_ENUM
        );
    }
    let _ = CONSIM_ACQUISITION_INFORMATION_GAIN;
    // De-initialised handles are rejected.
    // SAFETY: a live handle, then a dead one.
    unsafe {
        assert_eq!(consim_learner_deinit(o.h), CONSIM_STATUS_OK);
        let mut q = consim_learner_query_t::default();
        assert_eq!(
            consim_learner_query(o.h, &mut q),
            CONSIM_STATUS_INVALID_HANDLE
        );
    }
}

//! `consim_policy_*` through the C ABI: the initial weights are the learning loop's (the
//! imitation stream), actions equal the core policy's bit for bit, a corrupted header is
//! caught, and every failed call leaves the object's memory (and a guard zone after it)
//! byte-for-byte unchanged.

mod ffi_objects;

use consim::policy::*;
use consim::status::consim_status_t::{self, *};
use consim_core::bnn::mlp::{self, MlpShape};
use consim_core::imitation::saved;
use consim_core::rng::{Rng, StreamId};
use consim_core::rollout::{InputScale, Policy};
use ffi_objects::Block;

fn config(d: u32, u: u32, w: u32, l: u32, seed: u64) -> consim_policy_config_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_policy_config_default(d, u, w, l, c.as_mut_ptr()) },
        CONSIM_STATUS_OK
    );
    // SAFETY: written on success.
    let mut c = unsafe { c.assume_init() };
    c.seed = seed;
    c.action_low[0] = -0.5;
    c.action_high[0] = 0.5;
    c
}

fn make(c: &consim_policy_config_t) -> (Block, *mut consim_policy_t) {
    let mut n = 0;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_policy_footprint(c, &mut n) },
        CONSIM_STATUS_OK
    );
    let mut b = Block::new(n, 0x5A);
    let mut h = std::ptr::null_mut();
    // SAFETY: the block holds n bytes, 8-aligned.
    assert_eq!(
        unsafe { consim_policy_init(b.ptr(), n, c, &mut h) },
        CONSIM_STATUS_OK
    );
    (b, h)
}

fn save(h: *mut consim_policy_t) -> Vec<u8> {
    let mut n = 0;
    // SAFETY: valid handle and pointers.
    unsafe { assert_eq!(consim_policy_save_size(h, &mut n), CONSIM_STATUS_OK) };
    let mut v = vec![0u8; n];
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            consim_policy_save(h, v.as_mut_ptr(), n, &mut n),
            CONSIM_STATUS_OK
        )
    };
    v
}

fn act(h: *mut consim_policy_t, x: &[f32], u: &mut [f32]) -> consim_status_t {
    // SAFETY: valid arrays of the given lengths.
    unsafe { consim_policy_act(h, x.as_ptr(), x.len(), u.as_mut_ptr(), u.len()) }
}

#[test]
fn actions_are_the_core_policys_with_the_learning_loops_initial_weights() {
    let c = config(5, 2, 32, 2, 11);
    let (_b, h) = make(&c);
    let shape = MlpShape::new(5, &[32, 32], 2);
    let mut p = vec![0.0; shape.param_count()];
    mlp::init_params(&shape, &mut Rng::stream(11, StreamId::IMITATION), &mut p).unwrap();
    let (lo, hi) = ([-0.5f32, -1.0], [0.5f32, 1.0]);
    let pol = Policy::new(shape, &p, &lo, &hi).unwrap();
    let mut acts = vec![0.0; shape.act_total()];
    for k in 0..20 {
        let x: Vec<f32> = (0..5)
            .map(|j| ((k * 5 + j) % 7) as f32 * 0.8 - 2.4)
            .collect();
        let (mut want, mut got) = ([0.0f32; 2], [0.0f32; 2]);
        pol.act(&x, 1, None, &mut acts, &mut want).unwrap();
        assert_eq!(act(h, &x, &mut got), CONSIM_STATUS_OK);
        assert_eq!(want.map(f32::to_bits), got.map(f32::to_bits), "state {k}");
    }
    // The saved bytes are the core's.
    let (m, sd) = ([0.0f32; 5], [1.0f32; 5]);
    let scale = InputScale { mean: &m, std: &sd };
    let mut v = vec![0u8; saved::saved_len(&shape)];
    saved::save(&pol, &scale, &mut v).unwrap();
    assert_eq!(save(h), v);
}

#[test]
fn failed_calls_change_no_byte_and_a_corrupt_header_is_caught() {
    let c = config(4, 3, 8, 1, 2);
    let (mut b, h) = make(&c);
    let (_ob, other) = make(&config(4, 3, 8, 1, 3));
    let good = save(other);
    let before = b.bytes().to_vec();
    let mut bad_version = good.clone();
    bad_version[4] = 9;
    let n = bad_version.len();
    let crc = consim_core::learn::crc32(&bad_version[..n - 4]);
    bad_version[n - 4..].copy_from_slice(&crc.to_le_bytes());
    let wrong_shape = save(make(&config(4, 3, 9, 1, 3)).1);
    let cases: [(&[u8], consim_status_t); 4] = [
        (&good[..n - 1], CONSIM_STATUS_DIMENSION_MISMATCH),
        (&bad_version, CONSIM_STATUS_INVALID_ARGUMENT),
        (&wrong_shape, CONSIM_STATUS_DIMENSION_MISMATCH),
        (&good[..8], CONSIM_STATUS_BUFFER_TOO_SMALL),
    ];
    for (i, (buf, want)) in cases.iter().enumerate() {
        // SAFETY: valid handle and buffer.
        let s = unsafe { consim_policy_load(h, buf.as_ptr(), buf.len()) };
        assert_eq!(s, *want, "case {i}");
        assert!(b.bytes() == &before[..], "case {i} changed the policy");
    }
    let mut u = [7.0f32; 3];
    assert_eq!(
        act(h, &[0.0, f32::NAN, 0.0, 0.0], &mut u),
        CONSIM_STATUS_NON_FINITE
    );
    assert_eq!(act(h, &[0.0; 5], &mut u), CONSIM_STATUS_DIMENSION_MISMATCH);
    // Finite but huge states overflow the network: an error, never a non-finite action.
    assert_eq!(
        act(h, &[3e38, -3e38, 3e38, 3e38], &mut u),
        CONSIM_STATUS_NON_FINITE
    );
    assert_eq!(u, [7.0; 3]);
    assert!(b.bytes() == &before[..], "a failed act changed the policy");
    // A successful load: the other policy's actions, bit for bit.
    // SAFETY: valid handle and buffer.
    assert_eq!(
        unsafe { consim_policy_load(h, good.as_ptr(), good.len()) },
        CONSIM_STATUS_OK
    );
    let (mut a, mut o) = ([0.0f32; 3], [0.0f32; 3]);
    assert_eq!(act(h, &[0.1, 0.2, -0.3, 1.0], &mut a), CONSIM_STATUS_OK);
    assert_eq!(act(other, &[0.1, 0.2, -0.3, 1.0], &mut o), CONSIM_STATUS_OK);
    assert_eq!(a.map(f32::to_bits), o.map(f32::to_bits));
    assert!(b.guard_intact());
    // Corrupt the header, either the recorded arena length (under the seal) or the state
    // after the 16-byte prefix (shape and bounds): every call gives CORRUPT, touches nothing.
    let clean = b.bytes().to_vec();
    for (at, len) in [(8, 1), (16, CONSIM_POLICY_HEADER_BYTES - 16)] {
        b.bytes_mut().copy_from_slice(&clean);
        b.bytes_mut()[at..at + len].fill(0xFF);
        let snapshot = b.bytes().to_vec();
        assert_eq!(act(h, &[0.0; 4], &mut u), CONSIM_STATUS_CORRUPT);
        // SAFETY: valid handle and buffer.
        let s = unsafe { consim_policy_load(h, good.as_ptr(), good.len()) };
        assert_eq!(s, CONSIM_STATUS_CORRUPT);
        let mut n = 0;
        // SAFETY: valid handle and pointer.
        assert_eq!(
            unsafe { consim_policy_save_size(h, &mut n) },
            CONSIM_STATUS_CORRUPT
        );
        assert!(
            b.bytes() == &snapshot[..],
            "a call on a corrupt policy wrote"
        );
    }
}

/// `consim_imitation_learn` with bad settings or sizes: an error, and not one byte of the
/// world, the model, the rollout or the policy changes (C programs cannot compare these under
/// valgrind: the handles' padding bytes are undefined).
#[test]
fn imitation_learn_bad_input_changes_no_object_byte() {
    use consim::bnn::*;
    use consim::imitation::*;
    use consim::world::*;
    let (h, d) = (6u32, 5usize);
    let mut wc: consim_world_config_t = unsafe { std::mem::zeroed() };
    wc.scenario = 0; // overtaking
    wc.horizon = h;
    let mut wb = Block::new(CONSIM_WORLD_FOOTPRINT, 0);
    let mut w = std::ptr::null_mut();
    // SAFETY: the block holds the footprint, 8-aligned.
    let s = unsafe { consim_world_init(wb.ptr(), CONSIM_WORLD_FOOTPRINT, &wc, 1, &mut w) };
    assert_eq!(s, CONSIM_STATUS_OK);
    let mut bc = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_bnn_config_default(5, 2, 8, 1, 100, bc.as_mut_ptr()) },
        CONSIM_STATUS_OK
    );
    // SAFETY: written on success.
    let mut bc = unsafe { bc.assume_init() };
    bc.batch = 8;
    bc.max_samples = 4;
    let mut n = 0;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_bnn_footprint(&bc, &mut n) },
        CONSIM_STATUS_OK
    );
    let mut bb = Block::new(n, 0);
    let mut bnn = std::ptr::null_mut();
    // SAFETY: as above.
    assert_eq!(
        unsafe { consim_bnn_init(bb.ptr(), n, &bc, &mut bnn) },
        CONSIM_STATUS_OK
    );
    let rc = consim_rollout_config_t {
        particles: 7,
        horizon: h,
        policy_depth: 1,
        policy_hidden: [4; 4],
        policy_dropout: 0.0,
        jitter: 1e-6,
        jitter_tries: 6,
        seed: 2,
    };
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_rollout_footprint(&bc, &rc, &mut n) },
        CONSIM_STATUS_OK
    );
    let mut rb = Block::new(n, 0);
    let mut ro = std::ptr::null_mut();
    // SAFETY: as above.
    assert_eq!(
        unsafe { consim_rollout_init(rb.ptr(), n, &bc, &rc, &mut ro) },
        CONSIM_STATUS_OK
    );
    let (mut pb, pol) = make(&config(5, 2, 4, 1, 3));
    let mut ic = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_imitation_config_default(2, ic.as_mut_ptr()) },
        CONSIM_STATUS_OK
    );
    // SAFETY: written on success.
    let ic = unsafe { ic.assume_init() };
    let mut floats = 0;
    // SAFETY: valid handles and pointers.
    let s = unsafe { consim_imitation_work_floats(ro, pol, &ic, &mut floats) };
    assert_eq!(s, CONSIM_STATUS_OK);
    let steps = h as usize + 1;
    let em = vec![0.0f32; steps * d];
    let mut ec = vec![0.0f32; steps * d * d];
    for t in 0..steps {
        for i in 0..d {
            ec[t * d * d + i * d + i] = 1.0;
        }
    }
    let mut work = vec![0.0f32; floats];
    let mut reports = vec![consim_imitation_report_t::default(); 3];
    let snapshot = |b: &[&Block]| b.iter().map(|x| x.bytes().to_vec()).collect::<Vec<_>>();
    let before = snapshot(&[&wb, &bb, &rb, &pb]);
    let mut bad_nan = ic;
    bad_nan.floor = f32::NAN;
    let mut bad_range = ic;
    bad_range.eval_episodes = 1;
    let mut nan_em = em.clone();
    nan_em[3] = f32::INFINITY;
    let cases: [(
        consim_imitation_config_t,
        &[f32],
        usize,
        usize,
        consim_status_t,
    ); 6] = [
        (bad_nan, &em, floats, 3, CONSIM_STATUS_NON_FINITE),
        (bad_range, &em, floats, 3, CONSIM_STATUS_INVALID_ARGUMENT),
        (ic, &em[1..], floats, 3, CONSIM_STATUS_DIMENSION_MISMATCH),
        (ic, &em, floats, 2, CONSIM_STATUS_DIMENSION_MISMATCH),
        (ic, &em, floats - 1, 3, CONSIM_STATUS_BUFFER_TOO_SMALL),
        (ic, &nan_em, floats, 3, CONSIM_STATUS_NON_FINITE),
    ];
    for (i, (c, m, wl, rl, want)) in cases.iter().enumerate() {
        // SAFETY: valid handles; arrays of the given lengths (wl ≤ work.len(), rl ≤ 3).
        let s = unsafe {
            consim_imitation_learn(
                w,
                bnn,
                ro,
                pol,
                m.as_ptr(),
                m.len(),
                ec.as_ptr(),
                ec.len(),
                c,
                work.as_mut_ptr(),
                *wl,
                reports.as_mut_ptr(),
                *rl,
            )
        };
        assert_eq!(s, *want, "case {i}");
        assert!(
            snapshot(&[&wb, &bb, &rb, &pb]) == before,
            "case {i} changed an object"
        );
        assert!(
            reports.iter().all(|r| r.transitions == 0),
            "case {i} wrote a report"
        );
    }
    // The policy of another shape than the rollout's: a mismatch, nothing changed.
    let (_ob, other) = make(&config(5, 2, 5, 1, 3));
    // SAFETY: as above.
    let s = unsafe {
        consim_imitation_learn(
            w,
            bnn,
            ro,
            other,
            em.as_ptr(),
            em.len(),
            ec.as_ptr(),
            ec.len(),
            &ic,
            work.as_mut_ptr(),
            floats,
            reports.as_mut_ptr(),
            3,
        )
    };
    assert_eq!(s, CONSIM_STATUS_DIMENSION_MISMATCH);
    assert!(snapshot(&[&wb, &bb, &rb, &pb]) == before);
    let _ = (&mut wb, &mut bb, &mut rb, &mut pb);
}

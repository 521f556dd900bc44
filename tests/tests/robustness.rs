//! One table-driven test of the C surface's promises on bad input (issue 14): for every row —
//! an entry point, a class of bad input, the status it must return — the call is made on live
//! objects in every state (a posterior after answers, a trained model, a rollout after a
//! successful run, a world mid-episode), and afterwards every object's memory and every output
//! buffer must be byte-identical to before. The table is also the documentation:
//! `docs/robustness.md` is generated from it (`CONSIM_BLESS=1` rewrites it; the test fails when
//! the committed file differs), so every row of the document is exercised here.

// Rows whose call is a safe helper share the macro's unsafe block.
#![allow(unused_unsafe)]

use consim::bnn::*;
use consim::choice::*;
use consim::features::*;
use consim::imitation::*;
use consim::learner::*;
use consim::math::*;
use consim::posterior::*;
use consim::query::*;
use consim::rng::*;
use consim::segment::*;
use consim::status::consim_status_t::{self, *};
use consim::user::*;
use consim::world::*;
use std::ptr::null_mut;

mod ffi_objects;
use ffi_objects::*;

/// Live objects and output buffers every row works on.
struct Fx {
    rng_mem: Block,
    rng: *mut consim_rng_t,
    post_mem: Block,
    post: *mut consim_posterior_t,
    /// A de-initialised posterior (stale handle).
    stale_mem: Block,
    stale: *mut consim_posterior_t,
    /// A copy of the live posterior with a corrupted size field (handle of the copy).
    bad_post_mem: Block,
    bad_post: *mut consim_posterior_t,
    bad_bnn_mem: Block,
    bad_bnn: *mut consim_bnn_t,
    user_mem: Block,
    user: *mut consim_user_t,
    world_mem: Block,
    world: *mut consim_world_t,
    bnn_mem: Block,
    bnn: *mut consim_bnn_t,
    ro_mem: Block,
    ro: *mut consim_rollout_t,
    /// A learner (dim 3) after one K-way answer.
    learner_mem: Block,
    learner: *mut consim_learner_t,
    /// Memory for init rows (must stay untouched on failure).
    fresh: Block,
    out: Vec<f32>,
    out_u32: [u32; 4],
    out_usize: [usize; 4],
    out_i32: [i32; 4],
}

const SENTINEL: f32 = -12345.5;
const PSI: [f32; 3] = [0.3, -0.2, 0.1];

fn world_config() -> consim_world_config_t {
    consim_world_config_t {
        scenario: CONSIM_SCENARIO_OVERTAKING,
        horizon: 0,
        observation: CONSIM_OBSERVATION_DEFAULT,
        flags: 0,
        dt: 0.0,
    }
}

fn user_config() -> consim_user_config_t {
    consim_user_config_t {
        beta: 2.0,
        deterministic: 0,
        mistake_rate: 0.1,
        equal_threshold: 0.0,
        myopic_gamma: 1.0,
        skip: 0,
        skip_threshold: 0.0,
    }
}

/// A copy of `src` (objects may be moved with memcpy) with byte `at` changed.
fn corrupted_copy(src: &Block, at: usize) -> Block {
    let mut b = Block::new(src.len, 0);
    let l = src.len;
    b.bytes_mut()[..l].copy_from_slice(src.object());
    b.bytes_mut()[at] ^= 0x40;
    b
}

/// Three packed 2-step trajectories for the learner's K-way rows: states, actions, features
/// (dim 3), lengths.
struct Packed3 {
    s: [f32; 24],
    u: [f32; 12],
    f: [f32; 18],
    n: [u32; 3],
}

const K3: Packed3 = Packed3 {
    s: [0.0; 24],
    u: [0.0; 12],
    f: [
        0.1, 0.2, 0.3, 0.0, 0.1, 0.0, -0.2, 0.1, 0.0, 0.3, 0.0, -0.1, 0.0, 0.0, 0.4, 0.2, -0.3, 0.1,
    ],
    n: [2; 3],
};

fn new_learner() -> (Block, *mut consim_learner_t) {
    let mut c = std::mem::MaybeUninit::<consim_learner_config_t>::zeroed();
    let mut n = 0;
    let mut h = null_mut();
    // SAFETY: valid pointers to live memory of the stated sizes.
    unsafe {
        assert_eq!(
            consim_learner_config_default(CONSIM_LEARNER_METHOD_WHOLE, 0, c.as_mut_ptr()),
            CONSIM_STATUS_OK
        );
        let mut c = c.assume_init();
        c.posterior.dim = 3;
        c.posterior.samples = 64;
        c.posterior.evidence_capacity = 32;
        c.synthesis.horizon = 0;
        c.max_steps = 8;
        c.max_candidates = 4;
        c.segmentation.min_length = 1;
        assert_eq!(consim_learner_footprint(&c, &mut n), CONSIM_STATUS_OK);
        let mut b = Block::new(n, 0);
        assert_eq!(
            consim_learner_init(b.ptr(), n, &c, &mut h),
            CONSIM_STATUS_OK
        );
        let k = &K3;
        assert_eq!(
            consim_learner_answer_choice(
                h,
                k.s.as_ptr(),
                24,
                k.u.as_ptr(),
                12,
                k.f.as_ptr(),
                18,
                k.n.as_ptr(),
                3,
                [2u32].as_ptr(),
                1
            ),
            CONSIM_STATUS_OK
        );
        (b, h)
    }
}

/// `consim_learner_answer_choice` on the fixture's learner with `K3`'s arrays, `k` options,
/// `order`, and the features' length changed by `df`.
unsafe fn choice(f: &mut Fx, k: usize, order: &[u32], df: usize) -> consim_status_t {
    let p = &K3;
    // SAFETY: live arrays of the stated lengths (`df` only shortens).
    unsafe {
        consim_learner_answer_choice(
            f.learner,
            p.s.as_ptr(),
            24,
            p.u.as_ptr(),
            12,
            p.f.as_ptr(),
            18 - df,
            p.n.as_ptr(),
            k,
            order.as_ptr(),
            order.len(),
        )
    }
}

/// `consim_learner_demonstrate` on the fixture's learner with `K3`'s arrays (`features` as
/// given), `n` trajectories and `beta_d`.
unsafe fn demonstrate(f: &mut Fx, features: &[f32], n: usize, beta_d: f32) -> consim_status_t {
    let p = &K3;
    // SAFETY: live arrays of the stated lengths.
    unsafe {
        consim_learner_demonstrate(
            f.learner,
            p.s.as_ptr(),
            8 * n,
            p.u.as_ptr(),
            4 * n,
            features.as_ptr(),
            features.len(),
            p.n.as_ptr(),
            n,
            beta_d,
        )
    }
}

fn fixture() -> Fx {
    let mut rng_mem = Block::new(CONSIM_RNG_FOOTPRINT, 0);
    let mut rng = null_mut();
    let (post_mem, post) = new_posterior(0);
    let (mut stale_mem, stale) = new_posterior(0);
    let mut user_mem = Block::new(CONSIM_USER_FOOTPRINT, 0);
    let mut user = null_mut();
    let mut world_mem = Block::new(CONSIM_WORLD_FOOTPRINT, 0);
    let mut world = null_mut();
    let (bnn_mem, bnn) = new_bnn(0);
    let (ro_mem, ro) = new_rollout();
    let (learner_mem, learner) = new_learner();
    let w = [0.5f32, -0.5, 0.25];
    let (mut obs, mut n, mut done, mut loss) = ([0.0f32; 8], 0usize, 0u32, 0.0f32);
    // SAFETY: every pointer is to live memory of the stated size.
    unsafe {
        assert_eq!(
            consim_rng_init(rng_mem.ptr(), CONSIM_RNG_FOOTPRINT, 1, 0, &mut rng),
            CONSIM_STATUS_OK
        );
        for a in [CONSIM_ANSWER_PREFER_A, CONSIM_ANSWER_PREFER_B] {
            assert_eq!(
                consim_posterior_add_answer(post, PSI.as_ptr(), 3, a),
                CONSIM_STATUS_OK
            );
        }
        assert_eq!(consim_posterior_deinit(stale), CONSIM_STATUS_OK);
        let _ = &mut stale_mem;
        let uc = user_config();
        assert_eq!(
            consim_user_init(
                user_mem.ptr(),
                user_mem.len,
                &uc,
                w.as_ptr(),
                3,
                2,
                &mut user
            ),
            CONSIM_STATUS_OK
        );
        let wc = world_config();
        assert_eq!(
            consim_world_init(world_mem.ptr(), world_mem.len, &wc, 3, &mut world),
            CONSIM_STATUS_OK
        );
        let act = [0.0f32, 0.5];
        assert_eq!(
            consim_world_step(
                world,
                act.as_ptr(),
                2,
                obs.as_mut_ptr(),
                8,
                &mut n,
                &mut done
            ),
            CONSIM_STATUS_OK
        );
        assert_eq!(add_data(bnn), CONSIM_STATUS_OK);
        assert_eq!(consim_bnn_train(bnn, 4, &mut loss), CONSIM_STATUS_OK);
    }
    let eye = [1.0, 0.0, 0.0, 1.0];
    assert_eq!(run(ro, bnn, [0.0, 0.5], eye).0, CONSIM_STATUS_OK);
    // Byte 8 is the arena length recorded (under seal) at init.
    let mut bad_post_mem = corrupted_copy(&post_mem, 8);
    let bad_post = bad_post_mem.ptr().cast();
    let mut bad_bnn_mem = corrupted_copy(&bnn_mem, 8);
    let bad_bnn = bad_bnn_mem.ptr().cast();
    Fx {
        rng_mem,
        rng,
        post_mem,
        post,
        stale_mem,
        stale,
        bad_post_mem,
        bad_post,
        bad_bnn_mem,
        bad_bnn,
        user_mem,
        user,
        world_mem,
        world,
        bnn_mem,
        bnn,
        ro_mem,
        ro,
        learner_mem,
        learner,
        fresh: Block::new(1 << 16, 0x77),
        out: vec![SENTINEL; 4096],
        out_u32: [7; 4],
        out_usize: [7; 4],
        out_i32: [7; 4],
    }
}

impl Fx {
    /// Every byte the library may touch: objects, fresh memory, outputs.
    fn snapshot(&self) -> Vec<u8> {
        let mut v = Vec::new();
        for b in [
            &self.rng_mem,
            &self.post_mem,
            &self.stale_mem,
            &self.bad_post_mem,
            &self.bad_bnn_mem,
            &self.user_mem,
            &self.world_mem,
            &self.bnn_mem,
            &self.ro_mem,
            &self.learner_mem,
            &self.fresh,
        ] {
            v.extend_from_slice(b.bytes());
        }
        for f in &self.out {
            v.extend_from_slice(&f.to_ne_bytes());
        }
        for x in self.out_u32 {
            v.extend_from_slice(&x.to_ne_bytes());
        }
        for x in self.out_usize {
            v.extend_from_slice(&x.to_ne_bytes());
        }
        for x in self.out_i32 {
            v.extend_from_slice(&x.to_ne_bytes());
        }
        v
    }
    fn o(&mut self) -> *mut f32 {
        self.out.as_mut_ptr()
    }
    /// An `f32` output pointer that is not 4-aligned.
    fn odd(&mut self) -> *mut f32 {
        // SAFETY: one byte into a live buffer of 16 KiB (never dereferenced: rejected first).
        unsafe { self.out.as_mut_ptr().cast::<u8>().add(1).cast() }
    }
    fn fresh(&mut self) -> *mut std::ffi::c_void {
        self.fresh.ptr()
    }
    fn fresh_odd(&mut self) -> *mut std::ffi::c_void {
        // SAFETY: 4 bytes into the fresh block (rejected before any access).
        unsafe { self.fresh.ptr().cast::<u8>().add(4).cast() }
    }
}

/// One row: entry point, class of bad input, the status it must give, and the call.
struct Row {
    entry: &'static str,
    class: &'static str,
    expect: consim_status_t,
    call: fn(&mut Fx) -> consim_status_t,
}

macro_rules! rows {
    ($( $entry:literal, $class:literal => $expect:ident : |$f:ident| $body:expr ;)*) => {
        vec![$( Row {
            entry: $entry,
            class: $class,
            expect: $expect,
            // SAFETY: each call passes live pointers of the stated sizes, NULL, or pointers
            // the library rejects before any access (misaligned, stale, corrupted, wrong type).
            call: |$f: &mut Fx| {
                let _ = &$f;
                unsafe { $body }
            },
        } ),*]
    };
}

const NAN3: [f32; 3] = [f32::NAN, 0.0, 0.0];
const BIG3: [f32; 3] = [f32::MAX, f32::MAX, 0.0];

fn table() -> Vec<Row> {
    rows![
        "consim_rng_init", "NULL (mem, out)" => CONSIM_STATUS_NULL_POINTER:
            |f| consim_rng_init(null_mut(), 32, 1, 0, &mut null_mut());
        "consim_rng_init", "misaligned memory" => CONSIM_STATUS_MISALIGNED:
            |f| { let m = f.fresh_odd(); consim_rng_init(m, 64, 1, 0, &mut null_mut()) };
        "consim_rng_init", "memory too small" => CONSIM_STATUS_BUFFER_TOO_SMALL:
            |f| { let m = f.fresh(); consim_rng_init(m, 8, 1, 0, &mut null_mut()) };
        "consim_rng_init", "argument out of range (stream)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let m = f.fresh(); consim_rng_init(m, 32, 1, u32::MAX, &mut null_mut()) };
        "consim_rng_fill_uniform", "NULL output" => CONSIM_STATUS_NULL_POINTER:
            |f| consim_rng_fill_uniform(f.rng, null_mut(), 4);
        "consim_rng_fill_uniform", "misaligned output" => CONSIM_STATUS_MISALIGNED:
            |f| { let o = f.odd(); consim_rng_fill_uniform(f.rng, o, 4) };
        "consim_rng_fill_uniform", "wrong handle type" => CONSIM_STATUS_INVALID_HANDLE:
            |f| { let o = f.o(); consim_rng_fill_uniform(f.post.cast(), o, 4) };
        "consim_rng_fill_uniform", "length overflow" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let o = f.o(); consim_rng_fill_uniform(f.rng, o, usize::MAX / 2) };

        "consim_posterior_init", "memory too small" => CONSIM_STATUS_BUFFER_TOO_SMALL:
            |f| { let m = f.fresh(); consim_posterior_init(m, 100, &posterior_config(), 1, &mut null_mut()) };
        "consim_posterior_init", "misaligned memory" => CONSIM_STATUS_MISALIGNED:
            |f| { let m = f.fresh_odd(); consim_posterior_init(m, 60000, &posterior_config(), 1, &mut null_mut()) };
        "consim_posterior_init", "unknown enum (sampler)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| { let mut c = posterior_config(); c.sampler = 9; let m = f.fresh(); consim_posterior_init(m, 60000, &c, 1, &mut null_mut()) };
        "consim_posterior_init", "unknown enum (prior)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| { let mut c = posterior_config(); c.prior = 2; let m = f.fresh(); consim_posterior_init(m, 60000, &c, 1, &mut null_mut()) };
        "consim_posterior_init", "NaN/inf in config (beta)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut c = posterior_config(); c.beta = f32::INFINITY; let m = f.fresh(); consim_posterior_init(m, 60000, &c, 1, &mut null_mut()) };
        "consim_posterior_init", "config out of range (dim 0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let mut c = posterior_config(); c.dim = 0; let m = f.fresh(); consim_posterior_init(m, 60000, &c, 1, &mut null_mut()) };
        "consim_posterior_add_answers", "NULL handle" => CONSIM_STATUS_NULL_POINTER:
            |f| consim_posterior_add_answers(null_mut(), PSI.as_ptr(), 3, [1].as_ptr(), 1);
        "consim_posterior_add_answers", "stale handle (after deinit)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| consim_posterior_add_answers(f.stale, PSI.as_ptr(), 3, [1].as_ptr(), 1);
        "consim_posterior_add_answers", "corrupted object (recorded size)" => CONSIM_STATUS_CORRUPT:
            |f| consim_posterior_add_answers(f.bad_post, PSI.as_ptr(), 3, [1].as_ptr(), 1);
        "consim_posterior_add_answers", "length mismatch (psis_len != k·dim)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| consim_posterior_add_answers(f.post, PSI.as_ptr(), 2, [1].as_ptr(), 1);
        "consim_posterior_add_answers", "NaN in array (psi)" => CONSIM_STATUS_NON_FINITE:
            |f| consim_posterior_add_answers(f.post, NAN3.as_ptr(), 3, [1].as_ptr(), 1);
        "consim_posterior_add_answers", "overflowing finite values (norm of psi)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| consim_posterior_add_answers(f.post, BIG3.as_ptr(), 3, [1].as_ptr(), 1);
        "consim_posterior_add_answers", "unknown answer code" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| consim_posterior_add_answers(f.post, PSI.as_ptr(), 3, [5].as_ptr(), 1);
        "consim_posterior_add_answers", "capacity (k above the batch cap)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let p = vec![0.1f32; 3 * 65]; let a = vec![1i32; 65]; consim_posterior_add_answers(f.post, p.as_ptr(), p.len(), a.as_ptr(), 65) };
        "consim_learner_answer_choice", "NULL array (states)" => CONSIM_STATUS_NULL_POINTER:
            |f| consim_learner_answer_choice(f.learner, std::ptr::null(), 24, K3.u.as_ptr(), 12, K3.f.as_ptr(), 18, K3.n.as_ptr(), 3, [0u32].as_ptr(), 1);
        "consim_learner_answer_choice", "wrong handle type" => CONSIM_STATUS_INVALID_HANDLE:
            |f| consim_learner_answer_choice(f.post.cast(), K3.s.as_ptr(), 24, K3.u.as_ptr(), 12, K3.f.as_ptr(), 18, K3.n.as_ptr(), 3, [0u32].as_ptr(), 1);
        "consim_learner_answer_choice", "K beyond the maximum (9 options)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let n = [0u32; 9]; consim_learner_answer_choice(f.learner, K3.s.as_ptr(), 0, K3.u.as_ptr(), 0, K3.f.as_ptr(), 0, n.as_ptr(), 9, [0u32].as_ptr(), 1) };
        "consim_learner_answer_choice", "repeated index in a ranking" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| choice(f, 3, &[1, 1], 0);
        "consim_learner_answer_choice", "index out of range" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| choice(f, 3, &[3], 0);
        "consim_learner_answer_choice", "one option (k = 1)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| choice(f, 1, &[0], 0);
        "consim_learner_answer_choice", "length mismatch (features_len)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| choice(f, 3, &[0], 1);
        "consim_learner_answer_choice", "NaN in array (features)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut x = K3.f; x[4] = f32::NAN; consim_learner_answer_choice(f.learner, K3.s.as_ptr(), 24, K3.u.as_ptr(), 12, x.as_ptr(), 18, K3.n.as_ptr(), 3, [0u32].as_ptr(), 1) };
        "consim_learner_answer_choice", "trajectory of 0 steps" => CONSIM_STATUS_EMPTY:
            |f| { let n = [2u32, 0, 2]; consim_learner_answer_choice(f.learner, K3.s.as_ptr(), 16, K3.u.as_ptr(), 8, K3.f.as_ptr(), 12, n.as_ptr(), 3, [0u32].as_ptr(), 1) };
        "consim_learner_demonstrate", "NaN beta_d" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| demonstrate(f, &K3.f, 3, f32::NAN);
        "consim_learner_demonstrate", "beta_d out of range (0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| demonstrate(f, &K3.f, 3, 0.0);
        "consim_learner_demonstrate", "no alternative (n = 1)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| demonstrate(f, &K3.f[..6], 1, 1.0);
        "consim_learner_demonstrate", "demonstration of the wrong length" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| demonstrate(f, &K3.f[..17], 3, 1.0);
        "consim_learner_demonstrate", "NaN in array (features)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut x = K3.f; x[0] = f32::NAN; demonstrate(f, &x, 3, 1.0) };
        "consim_learner_demonstrate", "K beyond the maximum (9)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let n = [0u32; 9]; consim_learner_demonstrate(f.learner, K3.s.as_ptr(), 0, K3.u.as_ptr(), 0, K3.f.as_ptr(), 0, n.as_ptr(), 9, 1.0) };
        "consim_posterior_add_choice", "K beyond the maximum (9 options)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let x: Vec<f32> = (0..27).map(|i| i as f32 * 0.1).collect(); consim_posterior_add_choice(f.post, x.as_ptr(), 27, 9, [0u32].as_ptr(), 1) };
        "consim_posterior_add_choice", "repeated index in a ranking" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let x: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect(); consim_posterior_add_choice(f.post, x.as_ptr(), 9, 3, [1u32, 1].as_ptr(), 2) };
        "consim_posterior_add_choice", "index out of range" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let x: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect(); consim_posterior_add_choice(f.post, x.as_ptr(), 9, 3, [3u32].as_ptr(), 1) };
        "consim_posterior_add_choice", "length mismatch (features_len != k·dim)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let x: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect(); consim_posterior_add_choice(f.post, x.as_ptr(), 8, 3, [0u32].as_ptr(), 1) };
        "consim_posterior_add_choice", "NaN in array (features)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut x: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect(); x[4] = f32::NAN; consim_posterior_add_choice(f.post, x.as_ptr(), 9, 3, [0u32].as_ptr(), 1) };
        "consim_posterior_add_choice", "NULL order" => CONSIM_STATUS_NULL_POINTER:
            |f| { let x: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect(); consim_posterior_add_choice(f.post, x.as_ptr(), 9, 3, std::ptr::null(), 1) };
        "consim_posterior_add_demonstration", "demonstration of the wrong length" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| consim_posterior_add_demonstration(f.post, PSI.as_ptr(), 2, NAN3.as_ptr(), 3, 2.0);
        "consim_posterior_add_demonstration", "NaN in array (alternatives)" => CONSIM_STATUS_NON_FINITE:
            |f| consim_posterior_add_demonstration(f.post, PSI.as_ptr(), 3, NAN3.as_ptr(), 3, 2.0);
        "consim_posterior_add_demonstration", "NaN rationality (beta_d)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| consim_posterior_add_demonstration(f.post, PSI.as_ptr(), 3, BIG3.as_ptr(), 3, f32::NAN);
        "consim_posterior_choice_information", "unknown enum (kind)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| { let o = f.o(); let x: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect(); consim_posterior_choice_information(f.post, x.as_ptr(), 9, 3, 7, o) };
        "consim_posterior_choice_information", "K beyond the ranking maximum (6 options)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let o = f.o(); let x: Vec<f32> = (0..18).map(|i| i as f32 * 0.1).collect(); consim_posterior_choice_information(f.post, x.as_ptr(), 18, 6, CONSIM_CHOICE_RANKING, o) };
        "consim_posterior_greedy_choice", "K above the candidates" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let x: Vec<f32> = (0..9).map(|i| i as f32 * 0.1).collect(); let mut i = [0u32; 4]; consim_posterior_greedy_choice(f.post, x.as_ptr(), 9, 3, CONSIM_CHOICE_BEST_OF, i.as_mut_ptr(), 4, null_mut()) };
        "consim_posterior_batch_pairs", "batch beyond the maximum (9 pairs)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let x: Vec<f32> = (0..30).map(|i| i as f32 * 0.1).collect(); let (mut a, mut b) = ([0u32; 9], [0u32; 9]); consim_posterior_batch_pairs(f.post, x.as_ptr(), 30, 10, 100, a.as_mut_ptr(), b.as_mut_ptr(), 9, null_mut()) };
        "consim_posterior_batch_pairs", "NaN in array (features)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut x: Vec<f32> = (0..30).map(|i| i as f32 * 0.1).collect(); x[7] = f32::NAN; let (mut a, mut b) = ([0u32; 2], [0u32; 2]); consim_posterior_batch_pairs(f.post, x.as_ptr(), 30, 10, 100, a.as_mut_ptr(), b.as_mut_ptr(), 2, null_mut()) };
        "consim_posterior_dpp_pairs", "batch beyond the maximum (9 pairs)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let x: Vec<f32> = (0..30).map(|i| i as f32 * 0.1).collect(); let (mut a, mut b) = ([0u32; 9], [0u32; 9]); consim_posterior_dpp_pairs(f.post, x.as_ptr(), 30, 10, 100, 16, 1.0, 0.0, a.as_mut_ptr(), b.as_mut_ptr(), 9, null_mut()) };
        "consim_posterior_dpp_pairs", "argument out of range (pool 0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let x: Vec<f32> = (0..30).map(|i| i as f32 * 0.1).collect(); let (mut a, mut b) = ([0u32; 2], [0u32; 2]); consim_posterior_dpp_pairs(f.post, x.as_ptr(), 30, 10, 100, 0, 1.0, 0.0, a.as_mut_ptr(), b.as_mut_ptr(), 2, null_mut()) };
        "consim_posterior_dpp_pairs", "NaN argument (gamma)" => CONSIM_STATUS_NON_FINITE:
            |f| { let x: Vec<f32> = (0..30).map(|i| i as f32 * 0.1).collect(); let (mut a, mut b) = ([0u32; 2], [0u32; 2]); consim_posterior_dpp_pairs(f.post, x.as_ptr(), 30, 10, 100, 16, f32::NAN, 0.0, a.as_mut_ptr(), b.as_mut_ptr(), 2, null_mut()) };
        "consim_posterior_dpp_pairs", "NaN in array (features)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut x: Vec<f32> = (0..30).map(|i| i as f32 * 0.1).collect(); x[7] = f32::NAN; let (mut a, mut b) = ([0u32; 2], [0u32; 2]); consim_posterior_dpp_pairs(f.post, x.as_ptr(), 30, 10, 100, 16, 1.0, 0.0, a.as_mut_ptr(), b.as_mut_ptr(), 2, null_mut()) };
        "consim_posterior_mean", "output too short" => CONSIM_STATUS_BUFFER_TOO_SMALL:
            |f| { let o = f.o(); consim_posterior_mean(f.post, 0, o, 2) };
        "consim_posterior_mean", "misaligned output" => CONSIM_STATUS_MISALIGNED:
            |f| { let o = f.odd(); consim_posterior_mean(f.post, 0, o, 3) };
        "consim_posterior_mean", "corrupted object (recorded size)" => CONSIM_STATUS_CORRUPT:
            |f| { let o = f.o(); consim_posterior_mean(f.bad_post, 0, o, 3) };
        "consim_posterior_best_pair_capped", "unknown enum (acquisition)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| { let x = [0.1f32; 6]; let (a, b) = f.out_u32.split_at_mut(1); consim_posterior_best_pair_capped(f.post, x.as_ptr(), 6, 2, 77, 1, a.as_mut_ptr(), b.as_mut_ptr(), null_mut()) };
        "consim_posterior_best_pair_capped", "argument out of range (max_pairs 0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let x = [0.1f32, 0.2, 0.3, 0.0, 0.0, 0.0]; let (a, b) = f.out_u32.split_at_mut(1); consim_posterior_best_pair_capped(f.post, x.as_ptr(), 6, 2, 0, 0, a.as_mut_ptr(), b.as_mut_ptr(), null_mut()) };
        "consim_posterior_best_pair_capped", "capacity (n above 1024)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let x = vec![0.01f32; 3 * 1025]; let (a, b) = f.out_u32.split_at_mut(1); consim_posterior_best_pair_capped(f.post, x.as_ptr(), x.len(), 1025, 0, 10, a.as_mut_ptr(), b.as_mut_ptr(), null_mut()) };
        "consim_posterior_best_pair_capped", "NaN in array (features)" => CONSIM_STATUS_NON_FINITE:
            |f| { let x = [f32::NAN, 0.2, 0.3, 0.0, 0.0, 0.0]; let (a, b) = f.out_u32.split_at_mut(1); consim_posterior_best_pair_capped(f.post, x.as_ptr(), 6, 2, 0, 1, a.as_mut_ptr(), b.as_mut_ptr(), null_mut()) };

        "consim_user_init", "NaN/inf in config (myopic_gamma)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut c = user_config(); c.myopic_gamma = f32::NAN; let m = f.fresh(); consim_user_init(m, 128, &c, PSI.as_ptr(), 3, 1, &mut null_mut()) };
        "consim_user_init", "length out of range (dim 0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let m = f.fresh(); consim_user_init(m, 128, &user_config(), PSI.as_ptr(), 0, 1, &mut null_mut()) };
        "consim_user_answer", "length mismatch" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| consim_user_answer(f.user, PSI.as_ptr(), 2, f.out_i32.as_mut_ptr());
        "consim_user_answer", "NaN in array (psi)" => CONSIM_STATUS_NON_FINITE:
            |f| consim_user_answer(f.user, NAN3.as_ptr(), 3, f.out_i32.as_mut_ptr());
        "consim_user_answer", "wrong handle type" => CONSIM_STATUS_INVALID_HANDLE:
            |f| consim_user_answer(f.world.cast(), PSI.as_ptr(), 3, f.out_i32.as_mut_ptr());
        "consim_user_init", "unknown enum (skip 2)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let mut c = user_config(); c.skip = 2; let m = f.fresh(); consim_user_init(m, 128, &c, PSI.as_ptr(), 3, 1, &mut null_mut()) };
        "consim_user_init", "NaN/inf in config (skip_threshold)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut c = user_config(); c.skip = 1; c.skip_threshold = f32::INFINITY; let m = f.fresh(); consim_user_init(m, 128, &c, PSI.as_ptr(), 3, 1, &mut null_mut()) };
        "consim_user_respond", "length mismatch (b_len)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| consim_user_respond(f.user, PSI.as_ptr(), 3, PSI.as_ptr(), 2, f.out_i32.as_mut_ptr());
        "consim_user_respond", "NaN in array (phi_a)" => CONSIM_STATUS_NON_FINITE:
            |f| consim_user_respond(f.user, NAN3.as_ptr(), 3, PSI.as_ptr(), 3, f.out_i32.as_mut_ptr());
        "consim_user_respond", "NULL pointer (out_answer)" => CONSIM_STATUS_NULL_POINTER:
            |f| consim_user_respond(f.user, PSI.as_ptr(), 3, PSI.as_ptr(), 3, null_mut());
        "consim_user_respond", "wrong handle type" => CONSIM_STATUS_INVALID_HANDLE:
            |f| consim_user_respond(f.world.cast(), PSI.as_ptr(), 3, PSI.as_ptr(), 3, f.out_i32.as_mut_ptr());

        "consim_world_init", "unknown enum (scenario)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| { let mut c = world_config(); c.scenario = 40; let m = f.fresh(); consim_world_init(m, 4096, &c, 1, &mut null_mut()) };
        "consim_world_init", "NaN/inf in config (dt)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut c = world_config(); c.dt = f32::NAN; let m = f.fresh(); consim_world_init(m, 4096, &c, 1, &mut null_mut()) };
        "consim_world_init", "memory too small" => CONSIM_STATUS_BUFFER_TOO_SMALL:
            |f| { let m = f.fresh(); consim_world_init(m, 100, &world_config(), 1, &mut null_mut()) };
        "consim_world_step", "NaN in array (action)" => CONSIM_STATUS_NON_FINITE:
            |f| { let a = [f32::NAN, 0.0]; let (o, n) = (f.out.as_mut_ptr(), f.out_usize.as_mut_ptr()); consim_world_step(f.world, a.as_ptr(), 2, o, 8, n, f.out_u32.as_mut_ptr()) };
        "consim_world_step", "output too short (obs)" => CONSIM_STATUS_BUFFER_TOO_SMALL:
            |f| { let a = [0.0f32, 0.0]; let (o, n) = (f.out.as_mut_ptr(), f.out_usize.as_mut_ptr()); consim_world_step(f.world, a.as_ptr(), 2, o, 1, n, f.out_u32.as_mut_ptr()) };
        "consim_world_step", "length mismatch (action_len != 2)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let a = [0.0f32, 0.0, 0.0]; let (o, n) = (f.out.as_mut_ptr(), f.out_usize.as_mut_ptr()); consim_world_step(f.world, a.as_ptr(), 3, o, 8, n, f.out_u32.as_mut_ptr()) };
        "consim_world_state", "length mismatch (out_len != 4)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let o = f.o(); consim_world_state(f.world, o, 3, null_mut(), 0) };
        "consim_world_state", "length mismatch (npc_out_len != 4)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let o = f.o(); consim_world_state(f.world, o, 4, o.add(4), 5) };
        "consim_world_state", "misaligned output (npc_out)" => CONSIM_STATUS_MISALIGNED:
            |f| { let (o, odd) = (f.o(), f.odd()); consim_world_state(f.world, o.add(8), 4, odd, 4) };
        "consim_features_step", "length mismatch (ego_len != 4)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let x = [0.0f32; 10]; let o = f.o(); consim_features_step(&world_config(), x.as_ptr(), 3, x[4..].as_ptr(), 2, x[6..].as_ptr(), 4, o, 5) };
        "consim_features_step", "length mismatch (action_len != 2)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let x = [0.0f32; 10]; let o = f.o(); consim_features_step(&world_config(), x.as_ptr(), 4, x[4..].as_ptr(), 1, x[6..].as_ptr(), 4, o, 5) };
        "consim_features_step", "length mismatch (npc_len != 4)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let x = [0.0f32; 10]; let o = f.o(); consim_features_step(&world_config(), x.as_ptr(), 4, x[4..].as_ptr(), 2, x[6..].as_ptr(), 0, o, 5) };
        "consim_features_step", "length mismatch (out_len != 5)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let x = [0.0f32; 10]; let o = f.o(); consim_features_step(&world_config(), x.as_ptr(), 4, x[4..].as_ptr(), 2, x[6..].as_ptr(), 4, o, 4) };
        "consim_features_step", "NULL input (action)" => CONSIM_STATUS_NULL_POINTER:
            |f| { let x = [0.0f32; 10]; let o = f.o(); consim_features_step(&world_config(), x.as_ptr(), 4, std::ptr::null(), 2, x[6..].as_ptr(), 4, o, 5) };
        "consim_features_sum", "length mismatch (out_len != 5)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let x = [0.0f32; 10]; let o = f.o(); consim_features_sum(&world_config(), x.as_ptr(), 4, x[4..].as_ptr(), 2, x[6..].as_ptr(), 4, 1, 0, 1, o, 6) };
        "consim_world_step", "wrong handle type" => CONSIM_STATUS_INVALID_HANDLE:
            |f| { let a = [0.0f32, 0.0]; let (o, n) = (f.out.as_mut_ptr(), f.out_usize.as_mut_ptr()); consim_world_step(f.user.cast(), a.as_ptr(), 2, o, 8, n, f.out_u32.as_mut_ptr()) };

        "consim_bnn_init", "NaN/inf in config (learning_rate)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut c = bnn_config(); c.learning_rate = f32::NAN; let m = f.fresh(); consim_bnn_init(m, 60000, &c, &mut null_mut()) };
        "consim_bnn_init", "capacity (state_dim above 32)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let mut c = bnn_config(); c.state_dim = 33; let m = f.fresh(); consim_bnn_init(m, 60000, &c, &mut null_mut()) };
        "consim_bnn_init", "memory too small" => CONSIM_STATUS_BUFFER_TOO_SMALL:
            |f| { let m = f.fresh(); consim_bnn_init(m, 400, &bnn_config(), &mut null_mut()) };
        "consim_bnn_add_transitions", "length mismatch" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let xn = x_next(); consim_bnn_add_transitions(f.bnn, X.as_ptr(), 8, U.as_ptr(), 3, xn.as_ptr(), 8) };
        "consim_bnn_add_transitions", "NaN in array (x)" => CONSIM_STATUS_NON_FINITE:
            |f| { let x = [f32::NAN, 0.0]; consim_bnn_add_transitions(f.bnn, x.as_ptr(), 2, U.as_ptr(), 1, x.as_ptr(), 2) };
        "consim_bnn_add_transitions", "overflowing finite values (state change FLT_MAX)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let (x, xn) = ([0.0f32, 0.0], [f32::MAX, 0.0]); consim_bnn_add_transitions(f.bnn, x.as_ptr(), 2, U.as_ptr(), 1, xn.as_ptr(), 2) };
        "consim_bnn_add_transitions", "capacity (set full)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let x = [0.1f32; 2 * 20]; let u = [0.1f32; 20]; consim_bnn_add_transitions(f.bnn, x.as_ptr(), 40, u.as_ptr(), 20, x.as_ptr(), 40) };
        "consim_bnn_add_transitions", "corrupted object (recorded size)" => CONSIM_STATUS_CORRUPT:
            |f| { let xn = x_next(); consim_bnn_add_transitions(f.bad_bnn, X.as_ptr(), 8, U.as_ptr(), 4, xn.as_ptr(), 8) };
        "consim_bnn_train", "argument out of range (steps 0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| consim_bnn_train(f.bnn, 0, f.out.as_mut_ptr());
        "consim_bnn_train", "NULL output" => CONSIM_STATUS_NULL_POINTER:
            |f| consim_bnn_train(f.bnn, 1, null_mut());
        "consim_bnn_predict", "NaN in array (x)" => CONSIM_STATUS_NON_FINITE:
            |f| { let x = [f32::NAN, 0.0]; let (m, v) = f.out.split_at_mut(8); consim_bnn_predict(f.bnn, x.as_ptr(), 2, U.as_ptr(), 1, 2, f.rng, m.as_mut_ptr(), 2, v.as_mut_ptr(), 2) };
        "consim_bnn_predict", "capacity (samples above max_samples)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let (m, v) = f.out.split_at_mut(8); consim_bnn_predict(f.bnn, X.as_ptr(), 2, U.as_ptr(), 1, 99, f.rng, m.as_mut_ptr(), 2, v.as_mut_ptr(), 2) };
        "consim_bnn_predict", "wrong handle type (rng)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| { let (m, v) = f.out.split_at_mut(8); consim_bnn_predict(f.bnn, X.as_ptr(), 2, U.as_ptr(), 1, 2, f.user.cast(), m.as_mut_ptr(), 2, v.as_mut_ptr(), 2) };

        "consim_rollout_init", "NaN/inf in config (jitter)" => CONSIM_STATUS_NON_FINITE:
            |f| { let mut r = rollout_config(); r.jitter = f32::NAN; let m = f.fresh(); consim_rollout_init(m, 60000, &bnn_config(), &r, &mut null_mut()) };
        "consim_rollout_init", "config out of range (K ≤ D)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let mut r = rollout_config(); r.particles = 2; let m = f.fresh(); consim_rollout_init(m, 60000, &bnn_config(), &r, &mut null_mut()) };
        "consim_rollout_run", "x0_cov not positive definite" => CONSIM_STATUS_NOT_POSITIVE_DEFINITE:
            |f| run(f.ro, f.bnn, [0.0, 0.5], [1.0, 2.0, 2.0, 1.0]).0;
        "consim_rollout_run", "NaN in array (x0_mean)" => CONSIM_STATUS_NON_FINITE:
            |f| run(f.ro, f.bnn, [f32::NAN, 0.5], [1.0, 0.0, 0.0, 1.0]).0;
        "consim_rollout_run", "overflowing finite values (x0_mean near FLT_MAX)" => CONSIM_STATUS_NON_FINITE:
            |f| run(f.ro, f.bnn, [3.0e38, 3.0e38], [1.0, 0.0, 0.0, 1.0]).0;
        "consim_rollout_run", "wrong handle type (model)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| run(f.ro, f.post.cast(), [0.0, 0.5], [1.0, 0.0, 0.0, 1.0]).0;
        "consim_imitation_optimise_reward", "NULL (w)" => CONSIM_STATUS_NULL_POINTER:
            |f| { let (w, o) = (f.world, f.o()); optimise_reward(f, w, f.ro.cast(), std::ptr::null(), o) };
        "consim_imitation_optimise_reward", "misaligned output (work)" => CONSIM_STATUS_MISALIGNED:
            |f| { let (w, o) = (f.world, f.odd()); optimise_reward(f, w, f.ro.cast(), W5.as_ptr(), o) };
        "consim_imitation_optimise_reward", "wrong handle type (world)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| { let o = f.o(); optimise_reward(f, f.bnn.cast(), f.ro.cast(), W5.as_ptr(), o) };
        "consim_imitation_optimise_reward", "wrong handle type (policy)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| { let (w, o) = (f.world, f.o()); optimise_reward(f, w, f.ro.cast(), W5.as_ptr(), o) };
        "consim_imitation_optimise_reward_work_floats", "NULL output" => CONSIM_STATUS_NULL_POINTER:
            |f| {
                let c = imitation_config();
                consim_imitation_optimise_reward_work_floats(f.ro, f.ro.cast(), &c, null_mut())
            };
        "consim_rollout_particles", "output length mismatch" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| { let o = f.o(); consim_rollout_particles(f.ro, o, 3) };
        "consim_rollout_particles", "out of order (no successful run yet)" => CONSIM_STATUS_EMPTY:
            |f| {
                let (bc, rc) = (bnn_config(), rollout_config());
                let (m, mut h) = (f.fresh(), null_mut());
                assert_eq!(consim_rollout_init(m, 60000, &bc, &rc, &mut h), CONSIM_STATUS_OK);
                let s = consim_rollout_particles(h, f.out.as_mut_ptr(), 64);
                // Back to the untouched state the snapshot holds.
                std::ptr::write_bytes(m.cast::<u8>(), 0x77, 60000);
                s
            };

        "consim_math_dot", "overflowing finite values" => CONSIM_STATUS_NON_FINITE:
            |f| consim_math_dot(BIG3.as_ptr(), BIG3.as_ptr(), 3, f.out.as_mut_ptr());
        "consim_math_dot", "zero length" => CONSIM_STATUS_EMPTY:
            |f| consim_math_dot(PSI.as_ptr(), PSI.as_ptr(), 0, f.out.as_mut_ptr());
        "consim_math_cholesky", "capacity (n above 16)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| { let a = vec![1.0f32; 17 * 17]; let o = f.o(); consim_math_cholesky(a.as_ptr(), a.len(), 17, o, 17 * 17, null_mut()) };
        "consim_math_cholesky", "not positive definite" => CONSIM_STATUS_NOT_POSITIVE_DEFINITE:
            |f| { let a = [1.0f32, 2.0, 2.0, 1.0]; let o = f.o(); consim_math_cholesky(a.as_ptr(), 4, 2, o, 4, null_mut()) };

        "consim_segment_pair", "unknown enum (mode)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| segment(f, 3, |c| c.mode = 9);
        "consim_segment_pair", "NaN/inf in config (curvature_min_speed)" => CONSIM_STATUS_NON_FINITE:
            |f| segment(f, 3, |c| c.curvature_min_speed = f32::INFINITY);
        "consim_segment_pair", "capacity (max_segments above 256)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| segment(f, 3, |c| c.max_segments = 257);
        "consim_segment_pair", "length mismatch (epsilon_len != 3)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| segment(f, 1, |_| {});

        "consim_query_synthesize", "NaN/inf in config (start bound)" => CONSIM_STATUS_NON_FINITE:
            |f| synthesize(f, f.post, 5, |c| c.start_lower[0] = f32::NAN);
        "consim_query_synthesize", "unknown enum (objective)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| synthesize(f, f.post, 5, |c| c.objective = 9);
        "consim_query_synthesize", "random objective (no gradient)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| synthesize(f, f.post, 5, |c| c.objective = CONSIM_ACQUISITION_RANDOM);
        "consim_query_synthesize", "corrupted object (posterior)" => CONSIM_STATUS_CORRUPT:
            |f| synthesize(f, f.bad_post, 5, |_| {});
        "consim_query_synthesize", "length mismatch (psi_len != 5)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| synthesize(f, f.post, 4, |_| {});

        "consim_query_synthesize_choice", "argument out of range (k = 1)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| synthesize_choice(f, f.post, 1, 5, 2000, |_| {});
        "consim_query_synthesize_choice", "capacity (k = 9)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| synthesize_choice(f, f.post, 9, 45, 2000, |_| {});
        "consim_query_synthesize_choice", "length mismatch (totals_len != 5k)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| synthesize_choice(f, f.post, 3, 14, 2000, |_| {});
        "consim_query_synthesize_choice", "NaN/inf in config (control bound)" => CONSIM_STATUS_NON_FINITE:
            |f| synthesize_choice(f, f.post, 3, 15, 2000, |c| c.control_upper[1] = f32::INFINITY);
        "consim_query_synthesize_choice", "unknown enum (objective)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| synthesize_choice(f, f.post, 3, 15, 2000, |c| c.objective = 9);
        "consim_query_synthesize_choice", "corrupted object (posterior)" => CONSIM_STATUS_CORRUPT:
            |f| synthesize_choice(f, f.bad_post, 3, 15, 2000, |_| {});
        "consim_query_synthesize_choice", "posterior dimension not 5 (the features)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| synthesize_choice(f, f.post, 3, 15, 2000, |_| {});
        "consim_query_synthesize_choice", "NULL workspace" => CONSIM_STATUS_NULL_POINTER:
            |f| synthesize_choice(f, f.post, 3, 15, 0, |_| {});

        "consim_learner_next_choice_synthesized", "capacity (k = 9)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| learner_choice(f, f.learner, f.world, 9, 2000);
        "consim_learner_next_choice_synthesized", "argument out of range (k = 1)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| learner_choice(f, f.learner, f.world, 1, 2000);
        "consim_learner_next_choice_synthesized", "synthesis disabled (horizon 0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| learner_choice(f, f.learner, f.world, 3, 2000);
        "consim_learner_next_choice_synthesized", "NULL world" => CONSIM_STATUS_NULL_POINTER:
            |f| learner_choice(f, f.learner, null_mut(), 3, 2000);
        "consim_learner_next_choice_synthesized", "NULL workspace" => CONSIM_STATUS_NULL_POINTER:
            |f| learner_choice(f, f.learner, f.world, 3, 0);
        "consim_learner_next_choice_synthesized", "wrong handle type (learner)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| learner_choice(f, f.post.cast(), f.world, 3, 2000);
        "consim_learner_next_choice_synthesized", "wrong handle type (world)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| learner_choice(f, f.learner, f.post.cast(), 3, 2000);
        "consim_learner_demonstrate_sampled", "capacity (n = 8 alternatives)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| demonstrate_sampled(f, f.learner, f.world, 8, 0, false);
        "consim_learner_demonstrate_sampled", "no alternative (n = 0)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| demonstrate_sampled(f, f.learner, f.world, 0, 0, false);
        "consim_learner_demonstrate_sampled", "posterior dimension not 5 (the features)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| demonstrate_sampled(f, f.learner, f.world, 2, 0, false);
        "consim_learner_demonstrate_sampled", "length mismatch (features_len)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| demonstrate_sampled(f, f.learner, f.world, 2, 1, false);
        "consim_learner_demonstrate_sampled", "NULL world" => CONSIM_STATUS_NULL_POINTER:
            |f| demonstrate_sampled(f, f.learner, null_mut(), 2, 0, false);
        "consim_learner_demonstrate_sampled", "NULL output (out_phi)" => CONSIM_STATUS_NULL_POINTER:
            |f| demonstrate_sampled(f, f.learner, f.world, 2, 0, true);
        "consim_learner_demonstrate_sampled", "wrong handle type (learner)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| demonstrate_sampled(f, f.post.cast(), f.world, 2, 0, false);
        "consim_learner_demonstrate_sampled", "wrong handle type (world)" => CONSIM_STATUS_INVALID_HANDLE:
            |f| demonstrate_sampled(f, f.learner, f.post.cast(), 2, 0, false);
        "consim_learner_choice_from_candidates", "unknown enum (kind)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| choice_from_candidates(f, f.learner, 3, 7, 2, 0, false);
        "consim_learner_choice_from_candidates", "capacity (k = 9)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| choice_from_candidates(f, f.learner, 3, CONSIM_CHOICE_BEST_OF, 9, 0, false);
        "consim_learner_choice_from_candidates", "one candidate (n = 1)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| choice_from_candidates(f, f.learner, 1, CONSIM_CHOICE_BEST_OF, 2, 0, false);
        "consim_learner_choice_from_candidates", "more options than candidates (k = 4 > n = 3)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| choice_from_candidates(f, f.learner, 3, CONSIM_CHOICE_BEST_OF, 4, 0, false);
        "consim_learner_choice_from_candidates", "length mismatch (features_len)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| choice_from_candidates(f, f.learner, 3, CONSIM_CHOICE_BEST_OF, 2, 1, false);
        "consim_learner_choice_from_candidates", "NULL output (out_indices)" => CONSIM_STATUS_NULL_POINTER:
            |f| choice_from_candidates(f, f.learner, 3, CONSIM_CHOICE_BEST_OF, 2, 0, true);
        "consim_learner_choice_from_candidates", "wrong handle type" => CONSIM_STATUS_INVALID_HANDLE:
            |f| choice_from_candidates(f, f.post.cast(), 3, CONSIM_CHOICE_BEST_OF, 2, 0, false);
        "consim_learner_batch_from_candidates", "unknown enum (method)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| batch_from_candidates(f, f.learner, 3, 7, 2, 0, false);
        "consim_learner_batch_from_candidates", "capacity (b = 9)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| batch_from_candidates(f, f.learner, 3, CONSIM_BATCH_GREEDY, 9, 0, false);
        "consim_learner_batch_from_candidates", "empty batch (b = 0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| batch_from_candidates(f, f.learner, 3, CONSIM_BATCH_DPP, 0, 0, false);
        "consim_learner_batch_from_candidates", "one candidate (n = 1)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| batch_from_candidates(f, f.learner, 1, CONSIM_BATCH_GREEDY, 1, 0, false);
        "consim_learner_batch_from_candidates", "more pairs than the candidates have (b = 4 > 3)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| batch_from_candidates(f, f.learner, 3, CONSIM_BATCH_GREEDY, 4, 0, false);
        "consim_learner_batch_from_candidates", "length mismatch (features_len)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| batch_from_candidates(f, f.learner, 3, CONSIM_BATCH_DPP, 2, 1, false);
        "consim_learner_batch_from_candidates", "NULL output (out_first)" => CONSIM_STATUS_NULL_POINTER:
            |f| batch_from_candidates(f, f.learner, 3, CONSIM_BATCH_GREEDY, 2, 0, true);
        "consim_learner_batch_from_candidates", "wrong handle type" => CONSIM_STATUS_INVALID_HANDLE:
            |f| batch_from_candidates(f, f.post.cast(), 3, CONSIM_BATCH_GREEDY, 2, 0, false);
        "consim_learner_choice_segment", "capacity (k = 9)" => CONSIM_STATUS_CAPACITY_EXCEEDED:
            |f| choice_segment(f, f.learner, 9, 0, 64, false);
        "consim_learner_choice_segment", "one option (k = 1)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| choice_segment(f, f.learner, 1, 0, 64, false);
        "consim_learner_choice_segment", "length mismatch (features_len)" => CONSIM_STATUS_DIMENSION_MISMATCH:
            |f| choice_segment(f, f.learner, 3, 1, 64, false);
        "consim_learner_choice_segment", "ends too short (ends_len 0)" => CONSIM_STATUS_BUFFER_TOO_SMALL:
            |f| choice_segment(f, f.learner, 3, 0, 0, false);
        "consim_learner_choice_segment", "NULL output (out_chosen)" => CONSIM_STATUS_NULL_POINTER:
            |f| choice_segment(f, f.learner, 3, 0, 64, true);
        "consim_learner_choice_segment", "wrong handle type" => CONSIM_STATUS_INVALID_HANDLE:
            |f| choice_segment(f, f.post.cast(), 3, 0, 64, false);
        "consim_learner_choice_work_floats", "synthesis disabled (horizon 0)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| { let o = f.out_usize.as_mut_ptr(); consim::learner_choice::consim_learner_choice_work_floats(f.learner, 3, o) };
        "consim_learner_choice_work_floats", "NULL output" => CONSIM_STATUS_NULL_POINTER:
            |f| consim::learner_choice::consim_learner_choice_work_floats(f.learner, 3, null_mut());
        "consim_learner_footprint", "unknown enum (model)" => CONSIM_STATUS_UNKNOWN_ENUM:
            |f| learner_footprint(f, |c| c.model = 4);
        "consim_learner_footprint", "grid model with about-equal answers (delta 0.5)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| learner_footprint(f, |c| { c.model = CONSIM_LEARNER_MODEL_GAMMA; c.posterior.delta = 0.5 });
        "consim_learner_footprint", "config out of range (model_samples 1)" => CONSIM_STATUS_INVALID_ARGUMENT:
            |f| learner_footprint(f, |c| { c.model = CONSIM_LEARNER_MODEL_GAMMA_BETA; c.model_samples = 1 });
    ]
}

/// `consim_segment_pair` on two straight 10-step trajectories under a modified config, with
/// `epsilon_len` given for its tolerance output.
///
/// # Safety
/// `f`'s buffers are live.
unsafe fn segment(
    f: &mut Fx,
    epsilon_len: usize,
    change: fn(&mut consim_segment_config_t),
) -> consim_status_t {
    let mut states = [0.0f32; 40];
    for t in 0..10 {
        states[4 * t] = t as f32;
        states[4 * t + 3] = 10.0;
    }
    let mut c = consim_segment_config_t {
        epsilon: [1.0, 0.1, -1.0],
        curvature_min_speed: 1.0,
        min_length: 1,
        max_segments: 0,
        mode: CONSIM_SEGMENT_MODE_JOINT,
    };
    change(&mut c);
    let (ends, eps) = f.out.split_at_mut(64);
    // SAFETY: forwarded from this function's contract.
    unsafe {
        consim_segment_pair(
            states.as_ptr(),
            states.as_ptr(),
            10,
            0.1,
            &c,
            null_mut(),
            0,
            ends.as_mut_ptr().cast(),
            16,
            f.out_usize.as_mut_ptr(),
            eps.as_mut_ptr(),
            epsilon_len,
        )
    }
}

/// `consim_learner_footprint` of the overtaking defaults under a modified config.
///
/// # Safety
/// `f`'s buffers are live.
unsafe fn learner_footprint(
    f: &mut Fx,
    change: fn(&mut consim_learner_config_t),
) -> consim_status_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    let s = unsafe {
        consim_learner_config_default(
            CONSIM_LEARNER_METHOD_WHOLE,
            CONSIM_SCENARIO_OVERTAKING,
            c.as_mut_ptr(),
        )
    };
    assert_eq!(s, CONSIM_STATUS_OK);
    // SAFETY: written on OK.
    let mut c = unsafe { c.assume_init() };
    change(&mut c);
    // SAFETY: valid pointers.
    unsafe { consim_learner_footprint(&c, f.out_usize.as_mut_ptr()) }
}

/// `consim_query_synthesize` (horizon 10) with a modified config on posterior `p`, with
/// `psi_len` given for its ψ output.
///
/// # Safety
/// `f`'s buffers are live; `p` one of its posterior handles.
unsafe fn synthesize(
    f: &mut Fx,
    p: *mut consim_posterior_t,
    psi_len: usize,
    change: fn(&mut consim_synthesis_config_t),
) -> consim_status_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    let s = unsafe { consim_synthesis_config_default(CONSIM_SCENARIO_OVERTAKING, c.as_mut_ptr()) };
    assert_eq!(s, CONSIM_STATUS_OK);
    // SAFETY: written on OK.
    let mut c = unsafe { c.assume_init() };
    c.horizon = 10;
    change(&mut c);
    let o = f.out.as_mut_ptr();
    // SAFETY: the parts below are disjoint ranges of the 4096-float output buffer.
    unsafe {
        consim_query_synthesize(
            &c,
            p,
            o,
            1000,
            o.add(1000),
            o.add(1100),
            44,
            o.add(1200),
            o.add(1300),
            20,
            o.add(1400),
            o.add(1500),
            50,
            o.add(1600),
            psi_len,
            o.add(1700),
        )
    }
}

/// `consim_query_synthesize_choice` (horizon 10, `k` options) with a modified config on
/// posterior `p`, `totals_len` floats for the totals and a workspace of `work_len` floats
/// (0: NULL) — always too small for a synthesis (and the fixture's posterior is not over the
/// five features), so a row's status comes from the checks.
///
/// # Safety
/// `f`'s buffers are live; `p` one of its posterior handles.
unsafe fn synthesize_choice(
    f: &mut Fx,
    p: *mut consim_posterior_t,
    k: usize,
    totals_len: usize,
    work_len: usize,
    change: fn(&mut consim_synthesis_config_t),
) -> consim_status_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    let s = unsafe { consim_synthesis_config_default(CONSIM_SCENARIO_OVERTAKING, c.as_mut_ptr()) };
    assert_eq!(s, CONSIM_STATUS_OK);
    // SAFETY: written on OK.
    let mut c = unsafe { c.assume_init() };
    c.horizon = 10;
    change(&mut c);
    let o = f.out.as_mut_ptr();
    // SAFETY: the parts below are disjoint ranges of the 4096-float output buffer (the
    // workspace at its end, at most 2000 floats; the outputs, below 1101, hold k ≤ 9 options
    // of H = 10).
    unsafe {
        let work = if work_len == 0 {
            null_mut()
        } else {
            o.add(4096 - work_len)
        };
        consim::query_choice::consim_query_synthesize_choice(
            &c,
            p,
            k,
            work,
            work_len,
            o,
            k * 44,
            o.add(400),
            k * 20,
            o.add(600),
            k * 50,
            o.add(1050),
            totals_len,
            o.add(1100),
        )
    }
}

/// `consim_learner_next_choice_synthesized` on `learner` and `world` with `k` options, a
/// workspace of `work_len` floats (0: NULL) at the end of the output buffer and outputs for
/// `k ≤ 9` options of 10 steps below it (the fixture's learner has synthesis disabled, so a
/// row's status comes from the checks).
///
/// # Safety
/// `f`'s buffers are live; `learner` and `world` handles of the fixture (or NULL).
unsafe fn learner_choice(
    f: &mut Fx,
    learner: *mut consim_learner_t,
    world: *mut consim_world_t,
    k: usize,
    work_len: usize,
) -> consim_status_t {
    let o = f.out.as_mut_ptr();
    // SAFETY: disjoint ranges of the 4096-float output buffer (the workspace at its end, at
    // most 2000 floats; the outputs below 1300).
    unsafe {
        let work = if work_len == 0 {
            null_mut()
        } else {
            o.add(4096 - work_len)
        };
        consim::learner_choice::consim_learner_next_choice_synthesized(
            learner,
            world,
            1,
            k,
            work,
            work_len,
            o,
            k * 40,
            o.add(400),
            k * 20,
            o.add(600),
            k * 50,
            o.add(1100),
            40,
            o.add(1200),
        )
    }
}

/// `consim_learner_demonstrate_sampled` on `learner` and `world` with `K3`'s first
/// trajectory (2 steps; its features' length shortened by `df`) as the demonstration, `n`
/// alternatives, the outputs in the output buffer (`out_phi` NULL if `null_phi`).
///
/// # Safety
/// `f`'s buffers are live.
unsafe fn demonstrate_sampled(
    f: &mut Fx,
    learner: *mut consim_learner_t,
    world: *mut consim_world_t,
    n: usize,
    df: usize,
    null_phi: bool,
) -> consim_status_t {
    let (p, o) = (&K3, f.out.as_mut_ptr());
    // SAFETY: live arrays of the stated lengths; disjoint ranges of the 4096-float output
    // buffer (at most 8 alternatives of 2 steps: 64, 32, 80 and 8 floats).
    unsafe {
        let phi = if null_phi { null_mut() } else { o.add(200) };
        consim::learner_choice::consim_learner_demonstrate_sampled(
            learner,
            world,
            1,
            n,
            p.s.as_ptr(),
            8,
            p.u.as_ptr(),
            4,
            p.f.as_ptr(),
            6 - df,
            2,
            1.0,
            o,
            64,
            o.add(100),
            32,
            phi,
            80,
            o.add(300),
            8,
        )
    }
}

/// `consim_learner_choice_from_candidates` on `learner` with `K3`'s first `n` trajectories
/// (features shortened by `df`), `kind`, `k` indices into the output buffer (NULL if
/// `null_out`) and a value output.
///
/// # Safety
/// `f`'s buffers are live.
unsafe fn choice_from_candidates(
    f: &mut Fx,
    learner: *mut consim_learner_t,
    n: usize,
    kind: u32,
    k: usize,
    df: usize,
    null_out: bool,
) -> consim_status_t {
    let p = &K3;
    let v = f.out.as_mut_ptr();
    // SAFETY: live arrays of the stated lengths; the indices at floats 100.. of the
    // 4096-float output buffer (u32 and f32 share size and alignment), the value at 0.
    unsafe {
        let out = if null_out {
            null_mut()
        } else {
            v.add(100).cast::<u32>()
        };
        consim::learner_choice::consim_learner_choice_from_candidates(
            learner,
            p.s.as_ptr(),
            8 * n,
            p.u.as_ptr(),
            4 * n,
            p.f.as_ptr(),
            6 * n - df,
            p.n.as_ptr(),
            n,
            kind,
            out,
            k,
            v,
        )
    }
}

/// `consim_learner_batch_from_candidates` on `learner` with `K3`'s first `n` trajectories
/// (features shortened by `df`), `method`, `b` pairs into the output buffer (`out_first`
/// NULL if `null_out`) and a value output.
///
/// # Safety
/// `f`'s buffers are live.
unsafe fn batch_from_candidates(
    f: &mut Fx,
    learner: *mut consim_learner_t,
    n: usize,
    method: u32,
    b: usize,
    df: usize,
    null_out: bool,
) -> consim_status_t {
    let p = &K3;
    let v = f.out.as_mut_ptr();
    // SAFETY: live arrays of the stated lengths; the pairs at floats 100.. and 200.. of the
    // 4096-float output buffer (u32 and f32 share size and alignment), the value at 0.
    unsafe {
        let first = if null_out {
            null_mut()
        } else {
            v.add(100).cast::<u32>()
        };
        consim::learner_choice::consim_learner_batch_from_candidates(
            learner,
            p.s.as_ptr(),
            8 * n,
            p.u.as_ptr(),
            4 * n,
            p.f.as_ptr(),
            6 * n - df,
            p.n.as_ptr(),
            n,
            method,
            first,
            v.add(200).cast::<u32>(),
            b,
            v,
        )
    }
}

/// `consim_learner_choice_segment` on `learner` with `K3`'s arrays, `k` options, the
/// features' length shortened by `df`, `ends_len` ends in the output buffer and (if
/// `null_chosen`) no `out_chosen`.
///
/// # Safety
/// `f`'s buffers are live; `learner` a handle of the fixture.
unsafe fn choice_segment(
    f: &mut Fx,
    learner: *mut consim_learner_t,
    k: usize,
    df: usize,
    ends_len: usize,
    null_chosen: bool,
) -> consim_status_t {
    let p = &K3;
    let n = [2u32; 9];
    let (seg, chosen) = (
        f.out_u32.as_mut_ptr(),
        f.out_u32.as_mut_ptr().wrapping_add(1),
    );
    let chosen = if null_chosen { null_mut() } else { chosen };
    let info = f.out.as_mut_ptr().wrapping_add(3000);
    // SAFETY: live arrays of the stated lengths (`df` only shortens; the ends are the first
    // 64 floats of the output buffer as words).
    unsafe {
        consim::learner_choice::consim_learner_choice_segment(
            learner,
            p.s.as_ptr(),
            if k == 9 { 0 } else { 24 },
            p.u.as_ptr(),
            if k == 9 { 0 } else { 12 },
            p.f.as_ptr(),
            if k == 9 { 0 } else { 18 - df },
            if k == 9 { n.as_ptr() } else { p.n.as_ptr() },
            k,
            null_mut(),
            0,
            f.out.as_mut_ptr().cast::<u32>(),
            ends_len,
            seg,
            chosen,
            info,
        )
    }
}

/// Reward weights over the five features.
const W5: [f32; 5] = [-0.4, 0.6, -0.65, 0.15, -0.15];

fn imitation_config() -> consim_imitation_config_t {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_imitation_config_default(1, c.as_mut_ptr()) },
        CONSIM_STATUS_OK
    );
    // SAFETY: written on OK.
    unsafe { c.assume_init() }
}

/// `consim_imitation_optimise_reward` with `world`, `policy` and `w` as given, the fixture's
/// model and rollout, an overtaking NPC path and `work` (1024 floats) from the caller.
///
/// # Safety
/// `f`'s buffers are live; `work` NULL, misaligned or 1024 writable floats.
unsafe fn optimise_reward(
    f: &mut Fx,
    world: *mut consim_world_t,
    policy: *mut consim::policy::consim_policy_t,
    w: *const f32,
    work: *mut f32,
) -> consim_status_t {
    let npc = [0.0f32; 149 * 4];
    let (m0, c0) = ([0.0f32; 2], [1.0f32, 0.0, 0.0, 1.0]);
    let c = imitation_config();
    // SAFETY: forwarded from this function's contract; the cost output is f.out_i32 (4 bytes).
    unsafe {
        consim_imitation_optimise_reward(
            world,
            f.bnn,
            f.ro,
            policy,
            w,
            5,
            npc.as_ptr(),
            npc.len(),
            m0.as_ptr(),
            2,
            c0.as_ptr(),
            4,
            CONSIM_TERMINATION_COLLISION,
            &c,
            work,
            1024,
            null_mut(),
            0,
            f.out_i32.as_mut_ptr().cast(),
        )
    }
}

fn render(rows: &[Row]) -> String {
    let mut s = String::from(
        "# Robustness of the C surface: bad input and the status it gets\n\n\
         Generated by `tests/tests/robustness.rs` (`CONSIM_BLESS=1 cargo test -p consim-tests \
         --test robustness` rewrites it); that test makes every call below on live objects in \
         every state (a posterior after answers, a trained model, a rollout after a successful \
         run, a world mid-episode) and checks the status and that every object's memory and \
         every output buffer is byte-identical afterwards.\n\n\
         Rules that hold for every entry point (README, API conventions): NULL pointers give \
         `CONSIM_STATUS_NULL_POINTER`; a pointer not aligned for its type (`CONSIM_ALIGN` for \
         object memory) `CONSIM_STATUS_MISALIGNED`; object memory below the footprint \
         `CONSIM_STATUS_BUFFER_TOO_SMALL`; a handle of another type, never initialised or \
         de-initialised `CONSIM_STATUS_INVALID_HANDLE`; a live tag over a header changed \
         outside the library (seal, recorded size, configuration or counters) \
         `CONSIM_STATUS_CORRUPT`; an unknown enumeration value `CONSIM_STATUS_UNKNOWN_ENUM`; \
         NaN or ±inf in an array or a configuration field `CONSIM_STATUS_NON_FINITE`; finite \
         inputs whose result would overflow `CONSIM_STATUS_NON_FINITE` or a documented range \
         error; a fixed capacity `CONSIM_STATUS_CAPACITY_EXCEEDED`; a length argument other than \
         the size of a fixed-size array (a state, an action, ψ) \
         `CONSIM_STATUS_DIMENSION_MISMATCH`; a call out of order \
         (no data, no run yet) `CONSIM_STATUS_EMPTY`. A failed call writes no output and \
         leaves its objects byte-identical. Each function's header comment lists its \
         statuses.\n\n\
         | entry point | bad input | status |\n|---|---|---|\n",
    );
    for r in rows {
        s += &format!("| `{}` | {} | `{:?}` |\n", r.entry, r.class, r.expect);
    }
    s
}

#[test]
fn every_bad_input_gets_its_status_and_changes_nothing() {
    let mut f = fixture();
    let rows = table();
    let mut failures = Vec::new();
    for r in &rows {
        let before = f.snapshot();
        let got = (r.call)(&mut f);
        if got != r.expect {
            failures.push(format!(
                "{} / {}: {:?}, expected {:?}",
                r.entry, r.class, got, r.expect
            ));
        }
        let after = f.snapshot();
        let changed = before.iter().zip(&after).filter(|(a, b)| a != b).count();
        if changed != 0 {
            failures.push(format!(
                "{} / {}: {changed} bytes changed",
                r.entry, r.class
            ));
        }
    }
    // The objects still work after all the failures (and their states are the live ones).
    let mut o = [0.0f32; 3];
    // SAFETY: live handle and buffer.
    assert_eq!(
        unsafe { consim_posterior_mean(f.post, 0, o.as_mut_ptr(), 3) },
        CONSIM_STATUS_OK
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));

    let doc = render(&rows);
    let path = consim_tests::workspace_root().join("docs/robustness.md");
    if std::env::var_os("CONSIM_BLESS").is_some() {
        std::fs::write(&path, &doc).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == doc,
        "docs/robustness.md differs from the table (CONSIM_BLESS=1 regenerates it)"
    );
}

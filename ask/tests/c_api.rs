//! Same configuration and seed ⇒ the page asks what the C API asks: the first five queries
//! the running tool serves (over its socket) equal, bit for bit, the queries of a
//! `consim_learner_t` driven through `consim_learner_*` with
//! `consim_learner_config_default(method, scenario)`, the same seed, the same world seeds
//! and the same answers; so do the posterior means after them.

mod common;
use common::*;
use consim::learner::*;
use consim::status::consim_status_t::CONSIM_STATUS_OK;
use consim::world::{consim_world_config_t, consim_world_init, consim_world_reset};
use consim_core::rng::{Rng, StreamId};
use std::ptr::null_mut;

const D: usize = 5;

struct CLearner {
    _mem: Vec<u64>,
    _wmem: Vec<u64>,
    h: *mut consim_learner_t,
    w: *mut consim::world::consim_world_t,
}

fn c_learner(method: u32, scenario: u32, seed: u64) -> CLearner {
    let mut c = std::mem::MaybeUninit::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(
        unsafe { consim_learner_config_default(method, scenario, c.as_mut_ptr()) },
        CONSIM_STATUS_OK
    );
    // SAFETY: written on success.
    let mut c = unsafe { c.assume_init() };
    c.seed = seed;
    let mut bytes = 0usize;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_footprint(&c, &mut bytes) },
        CONSIM_STATUS_OK
    );
    let mut mem = vec![0u64; bytes.div_ceil(8)];
    let mut h = null_mut();
    // SAFETY: mem holds `bytes` aligned bytes.
    assert_eq!(
        unsafe { consim_learner_init(mem.as_mut_ptr().cast(), bytes, &c, &mut h) },
        CONSIM_STATUS_OK
    );
    let wc = consim_world_config_t {
        scenario,
        horizon: 0,
        observation: 0,
        flags: 0,
        dt: 0.0,
    };
    let mut wmem = vec![0u64; consim::world::CONSIM_WORLD_FOOTPRINT.div_ceil(8)];
    let mut w = null_mut();
    // SAFETY: valid memory and pointers.
    assert_eq!(
        unsafe {
            consim_world_init(
                wmem.as_mut_ptr().cast(),
                consim::world::CONSIM_WORLD_FOOTPRINT,
                &wc,
                0,
                &mut w,
            )
        },
        CONSIM_STATUS_OK
    );
    CLearner {
        _mem: mem,
        _wmem: wmem,
        h,
        w,
    }
}

/// What one C query shows: A and B states, segment ends, questions (start, end, ψ bits),
/// information bits.
#[derive(Debug, PartialEq)]
struct Shown {
    a: Vec<u32>,
    b: Vec<u32>,
    ends: Vec<u32>,
    questions: Vec<(u32, u32, Vec<u32>)>,
    information: u32,
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn c_query(l: &CLearner) -> (Shown, Vec<Vec<f32>>) {
    let traj = |which| {
        let mut s = vec![0.0f32; 4 * 512];
        let mut n = 0usize;
        // SAFETY: valid arrays; NULL actions and features are allowed.
        let st = unsafe {
            consim_learner_trajectory(
                l.h,
                which,
                s.as_mut_ptr(),
                s.len(),
                null_mut(),
                0,
                null_mut(),
                0,
                &mut n,
            )
        };
        assert_eq!(st, CONSIM_STATUS_OK);
        s.truncate(4 * n);
        s
    };
    let (a, b) = (traj(0), traj(1));
    let mut ends = vec![0u32; 64];
    let mut k = 0usize;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_segment_ends(l.h, ends.as_mut_ptr(), ends.len(), &mut k) },
        CONSIM_STATUS_OK
    );
    ends.truncate(k);
    let mut q = consim_learner_query_t::default();
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_query(l.h, &mut q) },
        CONSIM_STATUS_OK
    );
    let mut questions = vec![];
    let mut psis = vec![];
    for i in 0..q.questions {
        let (mut s, mut e) = (0, 0);
        let mut psi = [0.0f32; D];
        // SAFETY: valid pointers.
        let st = unsafe { consim_learner_question(l.h, i, &mut s, &mut e, psi.as_mut_ptr(), D) };
        assert_eq!(st, CONSIM_STATUS_OK);
        questions.push((s, e, bits(&psi)));
        psis.push(psi.to_vec());
    }
    let mut info = 0.0f32;
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_information(l.h, &mut info) },
        CONSIM_STATUS_OK
    );
    (
        Shown {
            a: bits(&a),
            b: bits(&b),
            ends,
            questions,
            information: info.to_bits(),
        },
        psis,
    )
}

fn served(state: &serde_json::Value) -> Shown {
    let q = &state["query"];
    let ends = q["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["end"].as_u64().unwrap() as u32)
        .collect();
    let questions = q["questions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| {
            (
                x["start"].as_u64().unwrap() as u32,
                x["end"].as_u64().unwrap() as u32,
                bits(&f32s(&x["psi"])),
            )
        })
        .collect();
    Shown {
        a: bits(&f32s(&q["a"])),
        b: bits(&f32s(&q["b"])),
        ends,
        questions,
        information: (q["information"].as_f64().unwrap() as f32).to_bits(),
    }
}

fn check_method(name: &str, method: u32) {
    let seed = 7u64;
    let dir = scratch(&format!("c_api_{name}"));
    let srv = spawn(
        &["--scenario", "overtaking", "--method", name, "--seed", "7"],
        &dir.join("j.jsonl"),
    );
    let l = c_learner(method, 0, seed);
    let mut seeds = Rng::stream(seed, StreamId::USER_DEFINED);
    for q in 1..=5u64 {
        // The C side opens queries until one has a question (as the tool does).
        let (shown, psis) = loop {
            let world_seed = u64::from(seeds.next_u32());
            // SAFETY: valid handles.
            unsafe {
                assert_eq!(consim_world_reset(l.w, world_seed), CONSIM_STATUS_OK);
                assert_eq!(
                    consim_learner_next_query_synthesized(
                        l.h,
                        l.w,
                        world_seed * 3 + u64::from(method)
                    ),
                    CONSIM_STATUS_OK
                );
            }
            let (s, p) = c_query(&l);
            if !p.is_empty() {
                break (s, p);
            }
            // SAFETY: k = 0 with NULL closes a query without questions.
            assert_eq!(
                unsafe { consim_learner_answer(l.h, std::ptr::null(), 0) },
                CONSIM_STATUS_OK
            );
        };
        let st = state(srv.port);
        assert_eq!(
            served(&st),
            shown,
            "{name}: query {q} differs from the C API's"
        );
        let ans: Vec<i32> = psis.iter().map(|p| scripted(&W_TRUE, p)).collect();
        assert_eq!(ans, answers_for(&W_TRUE, &st));
        // SAFETY: valid array.
        assert_eq!(
            unsafe { consim_learner_answer(l.h, ans.as_ptr(), ans.len()) },
            CONSIM_STATUS_OK
        );
        let id = st["query"]["id"].as_u64().unwrap();
        let (code, v) = post_answer(srv.port, id, &ans);
        assert_eq!(code, 200, "{v}");
    }
    let mut mean = [0.0f32; D];
    // SAFETY: valid pointers.
    assert_eq!(
        unsafe { consim_learner_mean(l.h, mean.as_mut_ptr(), D) },
        CONSIM_STATUS_OK
    );
    let st = state(srv.port);
    assert_eq!(
        bits(&f32s(&st["posterior"]["mean"])),
        bits(&mean),
        "{name}: means differ"
    );
}

#[test]
fn first_five_queries_equal_the_c_api_whole() {
    check_method("whole", CONSIM_LEARNER_METHOD_WHOLE);
}

#[test]
fn first_five_queries_equal_the_c_api_every() {
    check_method("every", CONSIM_LEARNER_METHOD_EVERY);
}

#[test]
fn first_five_queries_equal_the_c_api_selective() {
    check_method("selective", CONSIM_LEARNER_METHOD_SELECTIVE);
}

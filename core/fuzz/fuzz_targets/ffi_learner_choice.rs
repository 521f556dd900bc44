//! Drives `consim_learner_answer_choice` and `consim_learner_demonstrate` with arbitrary
//! options (counts, lengths, per-step features, orders, β_D) on a learner whose evidence store
//! is small (16 rows), so that answers past the capacity are folded. A failed call must leave
//! the learner's memory bit-identical; a successful one must leave finite read-outs and a
//! learner that saves and restores into fresh memory with the same bytes. The same options
//! go to `consim_learner_choice_from_candidates` as a candidate set (arbitrary option
//! counts and kinds): a failure leaves the learner's memory bit-identical and writes
//! nothing; a success leaves the saved bytes unchanged and writes distinct candidate indices
//! and an information in `[0, ln k]` (`[0, ln k!]` for a ranking). They also go to
//! `consim_learner_batch_from_candidates` (arbitrary batch sizes and methods, unknown ones
//! included): a failure leaves the learner's memory bit-identical and writes nothing; a
//! success leaves the saved bytes unchanged and writes distinct pairs `first < second < n`
//! and a joint information in `[0, b ln 2]`. The learner takes up to 6 candidates.
#![no_main]

use consim::choice::{CONSIM_BATCH_GREEDY, CONSIM_CHOICE_BEST_OF, CONSIM_CHOICE_RANKING};
use consim::learner::*;
use consim::learner_choice::{
    consim_learner_batch_from_candidates, consim_learner_choice_from_candidates,
};
use consim::status::consim_status_t::*;
use libfuzzer_sys::fuzz_target;

#[path = "common/learner.rs"]
mod common;
use common::save;

fn learner(mem: &mut [u64]) -> *mut consim_learner_t {
    common::learner(mem, 0, |c| {
        c.max_steps = 6;
        c.segmentation.min_length = 1;
        // Candidate sets of up to 6 (batches of up to 8 of their 15 pairs).
        c.max_candidates = 6;
    })
}

fuzz_target!(|data: &[u8]| {
    let mut mem = vec![0u64; 8192];
    let h = learner(&mut mem);
    let mut bytes = data.iter().copied();
    let mut next = || bytes.next().unwrap_or(0);
    // Up to 12 calls, each described by the bytes that follow.
    for _ in 0..12 {
        let op = next();
        let k = usize::from(next() % 11);
        let lengths: Vec<u32> = (0..k).map(|_| u32::from(next() % 8)).collect();
        let steps: usize = lengths.iter().map(|&n| n as usize).sum();
        let states = vec![0.5f32; 4 * steps];
        let actions = vec![0.0f32; 2 * steps];
        let features: Vec<f32> = (0..5 * steps)
            .map(|_| match next() {
                255 => f32::NAN,
                254 => 3.0e5,
                b => f32::from(b) * 0.02 - 2.5,
            })
            .collect();
        let order: Vec<u32> = (0..usize::from(next() % 10))
            .map(|_| u32::from(next() % 10))
            .collect();
        let beta_d = match next() {
            0 => f32::NAN,
            b => f32::from(b) * 0.1 - 1.0,
        };
        if op % 4 == 3 {
            let method = CONSIM_BATCH_GREEDY + u32::from(beta_d.is_nan()) + u32::from(op >= 128);
            let b = order.len();
            batch(
                h, &mut mem, &states, &actions, &features, &lengths, method, b,
            );
            continue;
        }
        if op % 3 == 2 {
            let kind = CONSIM_CHOICE_BEST_OF + u32::from(beta_d.is_nan()) + u32::from(op >= 128);
            choose(
                h,
                &mut mem,
                &states,
                &actions,
                &features,
                &lengths,
                kind,
                order.len(),
            );
            continue;
        }
        let before = mem.clone();
        // SAFETY: valid handle and arrays of the stated lengths.
        let s = unsafe {
            if op % 3 == 0 {
                consim_learner_answer_choice(
                    h,
                    states.as_ptr(),
                    states.len(),
                    actions.as_ptr(),
                    actions.len(),
                    features.as_ptr(),
                    features.len(),
                    lengths.as_ptr(),
                    k,
                    order.as_ptr(),
                    order.len(),
                )
            } else {
                consim_learner_demonstrate(
                    h,
                    states.as_ptr(),
                    states.len(),
                    actions.as_ptr(),
                    actions.len(),
                    features.as_ptr(),
                    features.len(),
                    lengths.as_ptr(),
                    k,
                    beta_d,
                )
            }
        };
        if s != CONSIM_STATUS_OK {
            assert_eq!(mem, before, "a failed K-way answer changed the learner");
            continue;
        }
        let mut m = [0.0f32; 5];
        // SAFETY: valid handle and pointers.
        unsafe { assert_eq!(consim_learner_mean(h, m.as_mut_ptr(), 5), CONSIM_STATUS_OK) };
        assert!(m.iter().all(|v| v.is_finite()));
    }
    let buf = save(h);
    let mut copy = vec![0u64; 8192];
    let r = learner(&mut copy);
    // SAFETY: valid handle and buffer.
    let s = unsafe { consim_learner_restore(r, buf.as_ptr(), buf.len()) };
    assert_eq!(s, CONSIM_STATUS_OK);
    assert_eq!(save(r), buf, "the K-way evidence saves and restores");
});

/// `consim_learner_choice_from_candidates` over the packed candidates with `kind` and `k`
/// options; checks the promises of the module documentation.
#[allow(clippy::too_many_arguments)]
fn choose(
    h: *mut consim_learner_t,
    mem: &mut [u64],
    states: &[f32],
    actions: &[f32],
    features: &[f32],
    lengths: &[u32],
    kind: u32,
    k: usize,
) {
    let (before, saved) = (mem.to_vec(), save(h));
    let (mut idx, mut value) = (vec![99u32; k], 7.0f32);
    // SAFETY: valid handle and arrays of the stated lengths.
    let s = unsafe {
        consim_learner_choice_from_candidates(
            h,
            states.as_ptr(),
            states.len(),
            actions.as_ptr(),
            actions.len(),
            features.as_ptr(),
            features.len(),
            lengths.as_ptr(),
            lengths.len(),
            kind,
            idx.as_mut_ptr(),
            k,
            &mut value,
        )
    };
    if s != CONSIM_STATUS_OK {
        assert_eq!(
            mem,
            &before[..],
            "a failed K-way choice changed the learner"
        );
        assert!(
            value == 7.0 && idx.iter().all(|&i| i == 99),
            "written on {s:?}"
        );
        return;
    }
    assert_eq!(save(h), saved, "a K-way choice changed the learner's state");
    // The entropy of the answer bounds the information: ln k answers of a best-of-k, ln k! of
    // a ranking.
    let answers: f32 = if kind == CONSIM_CHOICE_RANKING {
        (2..=k).map(|i| (i as f32).ln()).sum()
    } else {
        (k as f32).ln()
    };
    assert!(
        value.is_finite() && value >= 0.0 && value <= answers + 1e-5,
        "{value}"
    );
    for (a, &i) in idx.iter().enumerate() {
        assert!(
            (i as usize) < lengths.len() && !idx[..a].contains(&i),
            "{idx:?}"
        );
    }
}

/// `consim_learner_batch_from_candidates` over the packed candidates with `method` and `b`
/// pairs; checks the promises of the module documentation.
#[allow(clippy::too_many_arguments)]
fn batch(
    h: *mut consim_learner_t,
    mem: &mut [u64],
    states: &[f32],
    actions: &[f32],
    features: &[f32],
    lengths: &[u32],
    method: u32,
    b: usize,
) {
    let (before, saved) = (mem.to_vec(), save(h));
    let (mut first, mut second, mut value) = (vec![99u32; b], vec![99u32; b], 7.0f32);
    // SAFETY: valid handle and arrays of the stated lengths.
    let s = unsafe {
        consim_learner_batch_from_candidates(
            h,
            states.as_ptr(),
            states.len(),
            actions.as_ptr(),
            actions.len(),
            features.as_ptr(),
            features.len(),
            lengths.as_ptr(),
            lengths.len(),
            method,
            first.as_mut_ptr(),
            second.as_mut_ptr(),
            b,
            &mut value,
        )
    };
    if s != CONSIM_STATUS_OK {
        assert_eq!(mem, &before[..], "a failed batch changed the learner");
        assert!(
            value == 7.0 && first.iter().chain(&second).all(|&i| i == 99),
            "written on {s:?}"
        );
        return;
    }
    assert_eq!(save(h), saved, "a batch changed the learner's state");
    assert!(
        value.is_finite() && value >= 0.0 && value <= b as f32 * 2f32.ln() + 1e-5,
        "{value}"
    );
    let pairs: Vec<_> = first.iter().zip(&second).collect();
    for (a, &(&i, &j)) in pairs.iter().enumerate() {
        assert!(
            i < j && (j as usize) < lengths.len() && !pairs[..a].contains(&(&i, &j)),
            "{pairs:?}"
        );
    }
}

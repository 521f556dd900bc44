//! Drives `consim_learner_restore` with arbitrary buffers: raw bytes, or a valid save with
//! bytes changed and (half of the time) its CRC-32 recomputed so that the checks behind the
//! checksum are reached. A failed restore must leave the learner's memory bit-identical; a
//! successful one must save back the same bytes and keep working (its open query can be
//! answered, its read-outs are finite). The learner's user model (`model`: summing or one of
//! the three grid models, issue 17) is `data.len() % 4`; the template has answered one query
//! before its open one, so a grid model saves evidence and particles too.
#![no_main]

use consim::learner::*;
use consim::status::consim_status_t::*;
use consim_core::learn::crc32;
use libfuzzer_sys::fuzz_target;

#[path = "common/learner.rs"]
mod common;
use common::save;

fn learner(mem: &mut [u64], model: u32) -> *mut consim_learner_t {
    common::learner(mem, 1, |c| {
        c.max_steps = 12;
        c.segmentation.min_length = 2;
        c.model = model;
    })
}

fuzz_target!(|data: &[u8]| {
    let model = (data.len() % 4) as u32;
    let mut src_mem = vec![0u64; 8192];
    let src = learner(&mut src_mem, model);
    // An open query on two 12-step trajectories (turning differently), as the template.
    let mut states = vec![];
    let mut features = vec![];
    for k in 0..2 {
        for t in 0..12 {
            let h = if (4..8).contains(&t) {
                0.2 * k as f32
            } else {
                0.0
            };
            states.extend([t as f32, 0.0, h, 8.0]);
            features.extend((0..5).map(|f| ((t * 5 + f + k * 7) % 11) as f32 * 0.1 - 0.5));
        }
    }
    let actions = vec![0.0f32; 48];
    for round in 0..2 {
        // SAFETY: valid arrays.
        let s = unsafe {
            consim_learner_next_query_from_pair(
                src,
                states.as_ptr(),
                states.len(),
                actions.as_ptr(),
                actions.len(),
                features.as_ptr(),
                features.len(),
                12,
                12,
            )
        };
        assert_eq!(s, CONSIM_STATUS_OK);
        if round == 0 {
            let mut q = consim_learner_query_t::default();
            // SAFETY: valid handle and pointers.
            unsafe {
                assert_eq!(consim_learner_query(src, &mut q), CONSIM_STATUS_OK);
                let ans = vec![1i32; q.questions as usize];
                let s = consim_learner_answer(src, ans.as_ptr(), ans.len());
                assert_eq!(s, CONSIM_STATUS_OK);
            }
        }
    }
    let mut buf = save(src);
    if let Some((&mode, rest)) = data.split_first() {
        if mode & 1 == 0 {
            buf = rest.to_vec();
        } else {
            for (i, &d) in rest.iter().enumerate() {
                let n = buf.len().max(1);
                if let Some(b) = buf.get_mut((i * 131 + usize::from(d)) % n) {
                    *b ^= d;
                }
            }
            if mode & 2 != 0 {
                buf.truncate(buf.len().saturating_sub(usize::from(mode >> 2)));
            }
            if mode & 4 != 0 && buf.len() >= 4 {
                let n = buf.len();
                let crc = crc32(&buf[..n - 4]);
                buf[n - 4..].copy_from_slice(&crc.to_le_bytes());
            }
        }
    }
    let mut mem = vec![0u64; 8192];
    let h = learner(&mut mem, model);
    let before = mem.clone();
    // SAFETY: valid handle and buffer.
    let s = unsafe { consim_learner_restore(h, buf.as_ptr(), buf.len()) };
    if s != CONSIM_STATUS_OK {
        assert_eq!(mem, before, "a failed restore changed the learner");
        return;
    }
    assert_eq!(save(h), buf, "a restored learner saves what it read");
    let mut q = consim_learner_query_t::default();
    // SAFETY: valid handle and pointers.
    unsafe {
        assert_eq!(consim_learner_query(h, &mut q), CONSIM_STATUS_OK);
        if q.ask != CONSIM_LEARNER_ASK_NONE {
            let ans = vec![1i32; q.questions as usize];
            let s = consim_learner_answer(h, ans.as_ptr(), ans.len());
            assert!(
                s == CONSIM_STATUS_OK
                    || s == CONSIM_STATUS_CAPACITY_EXCEEDED
                    || s == CONSIM_STATUS_INVALID_ARGUMENT
            );
        }
        let mut m = [0.0f32; 5];
        assert_eq!(consim_learner_mean(h, m.as_mut_ptr(), 5), CONSIM_STATUS_OK);
        assert!(m.iter().all(|v| v.is_finite()));
    }
});

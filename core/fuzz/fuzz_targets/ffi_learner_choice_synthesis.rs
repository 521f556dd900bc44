//! Drives `consim_learner_next_choice_synthesized` (a K-way query synthesised on the learner's
//! posterior) with arbitrary option counts, seeds, workspace and buffer lengths (short by a
//! few floats or not), a NULL or short NPC buffer, mid-episode worlds, and feeds successful
//! queries to `consim_learner_choice_segment` (the segmented question) and back through
//! `consim_learner_answer_choice` with arbitrary orders. A synthesis
//! must never change the learner's memory (on success or failure) and must write nothing on
//! failure; a success gives finite outputs, an information in `[0, ln k]`, and trajectories
//! that the learner takes back as a best-of-k or ranking answer (or refuses with a status,
//! the learner then unchanged). Option 0 of a successful query is also given to
//! `consim_learner_demonstrate_sampled` as a demonstration with arbitrary alternative
//! counts, seeds, β_D and short or NULL outputs: a failure changes neither the learner nor
//! the world and writes nothing; a success writes finite alternatives, and the learner is
//! bit for bit the one `consim_learner_demonstrate` makes of the demonstration and those
//! alternatives.
#![no_main]

use consim::learner::*;
use consim::learner_choice::*;
use consim::status::consim_status_t::*;
use consim::world::*;
use libfuzzer_sys::fuzz_target;

#[path = "common/learner.rs"]
mod common;

/// Steps of every synthesised option (small: one call is `evaluations` rollouts of K
/// options).
const H: usize = 8;

fuzz_target!(|data: &[u8]| {
    let mut bytes = data.iter().copied();
    let mut next = || bytes.next().unwrap_or(0);
    let mut mem = vec![0u64; 16384];
    let h = common::learner(&mut mem, u32::from(next() % 3), |c| {
        c.synthesis.horizon = H as u32;
        c.synthesis.intervals = 2;
        c.synthesis.starts = 2;
        c.synthesis.evaluations = 6;
        c.max_steps = 16;
        c.segmentation.min_length = 1;
    });
    let mut wc = std::mem::MaybeUninit::<consim_world_config_t>::zeroed();
    // SAFETY: an all-zero world config is the default one (fields documented so).
    let mut wc = unsafe { wc.assume_init() };
    wc.scenario = u32::from(next() % 5);
    let mut wmem = vec![0u64; 1024];
    let mut w = std::ptr::null_mut();
    // SAFETY: aligned memory of the stated size.
    let s = unsafe { consim_world_init(wmem.as_mut_ptr().cast(), wmem.len() * 8, &wc, 1, &mut w) };
    assert_eq!(s, CONSIM_STATUS_OK);
    // SAFETY: a live world.
    unsafe { assert_eq!(consim_world_reset(w, u64::from(next())), CONSIM_STATUS_OK) };
    let mut work = vec![0.0f32; CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS + 40 * 8 * (H + 1) + 200];
    for _ in 0..3 {
        let k = usize::from(next() % 10);
        let seed = u64::from(next());
        let short = |b: u8| usize::from(b % 4 == 0) * usize::from(b / 4 % 3);
        let kk = k.max(1);
        let (sw, ss, sc, sp) = (short(next()), short(next()), short(next()), short(next()));
        let npc_mode = next() % 3;
        let work_len = (CONSIM_LEARNER_CHOICE_SCRATCH_FLOATS + 33 * kk * H + 4 * H + 14 * kk)
            .saturating_sub(sw)
            .min(work.len());
        let mut states = vec![7.0f32; (kk * H * 4).saturating_sub(ss)];
        let mut controls = vec![7.0f32; (kk * H * 2).saturating_sub(sc)];
        let mut phi = vec![7.0f32; (kk * H * 5).saturating_sub(sp)];
        let mut npc = vec![7.0f32; if npc_mode == 2 { H * 4 - 1 } else { H * 4 }];
        let npc_ptr = if npc_mode == 0 { std::ptr::null_mut() } else { npc.as_mut_ptr() };
        let mut value = 7.0f32;
        let before = mem.clone();
        // SAFETY: a live learner and world, arrays of the stated lengths.
        let s = unsafe {
            consim_learner_next_choice_synthesized(
                h,
                w,
                seed,
                k,
                work.as_mut_ptr(),
                work_len,
                states.as_mut_ptr(),
                states.len(),
                controls.as_mut_ptr(),
                controls.len(),
                phi.as_mut_ptr(),
                phi.len(),
                npc_ptr,
                npc.len(),
                &mut value,
            )
        };
        assert_eq!(mem, before, "a K-way synthesis changed the learner");
        let untouched = |v: &[f32]| v.iter().all(|&x| x == 7.0);
        if s != CONSIM_STATUS_OK {
            assert!(value == 7.0 && untouched(&states) && untouched(&controls));
            assert!(untouched(&phi) && untouched(&npc), "written on {s:?}");
            continue;
        }
        assert!(value >= 0.0 && value <= (k as f32).ln() + 1e-5, "{value}");
        for v in [&states, &controls, &phi] {
            assert!(v.iter().all(|x| x.is_finite()));
        }
        // The segmented question about the k options (an arbitrary ends length): the
        // learner never changes; on success its asked segment is within the ends.
        let mut ends = vec![7u32; usize::from(next() % 10)];
        let (mut segs, mut chosen, mut info) = (0u32, 0u32, 0.0f32);
        let lengths = vec![H as u32; k];
        // SAFETY: live learner, arrays of the stated lengths.
        let c = unsafe {
            consim_learner_choice_segment(
                h,
                states.as_ptr(),
                states.len(),
                controls.as_ptr(),
                controls.len(),
                phi.as_ptr(),
                phi.len(),
                lengths.as_ptr(),
                k,
                std::ptr::null_mut(),
                0,
                ends.as_mut_ptr(),
                ends.len(),
                &mut segs,
                &mut chosen,
                &mut info,
            )
        };
        assert_eq!(mem, before, "a segmented question changed the learner");
        if c == CONSIM_STATUS_OK {
            assert!(chosen < segs && segs as usize <= ends.len());
            assert_eq!(ends[segs as usize - 1], H as u32);
            assert!(info.is_finite() && info >= 0.0);
        } else {
            assert!(ends.iter().all(|&e| e == 7), "ends written on {c:?}");
        }
        // Option 0 as a demonstration against n sampled alternatives.
        demonstrate_sampled(h, w, &mut mem, &wmem, &states, &controls, &phi, &mut next);
        // The answer back: an arbitrary order over the k options.
        let order: Vec<u32> = (0..usize::from(next() % 4).max(1))
            .map(|_| u32::from(next()) % k as u32)
            .collect();
        let before = mem.clone();
        // SAFETY: live learner, arrays of the stated lengths.
        let a = unsafe {
            consim_learner_answer_choice(
                h,
                states.as_ptr(),
                states.len(),
                controls.as_ptr(),
                controls.len(),
                phi.as_ptr(),
                phi.len(),
                lengths.as_ptr(),
                k,
                order.as_ptr(),
                order.len(),
            )
        };
        if a != CONSIM_STATUS_OK {
            assert_eq!(mem, before, "a failed answer changed the learner");
        }
    }
});

/// `consim_learner_demonstrate_sampled` with the first `H` steps of the arrays as the
/// demonstration and arbitrary other arguments from `next`; checks the promises above.
#[allow(clippy::too_many_arguments)]
fn demonstrate_sampled(
    h: *mut consim_learner_t,
    w: *mut consim_world_t,
    mem: &mut [u64],
    wmem: &[u64],
    states: &[f32],
    controls: &[f32],
    phi: &[f32],
    next: &mut impl FnMut() -> u8,
) {
    let (n, seed) = (usize::from(next() % 9), u64::from(next()));
    let beta_d = [1.0f32, 0.5, 20.0, 0.0, f32::NAN][usize::from(next() % 5)];
    let short = usize::from(next() % 4 == 0);
    let npc_null = next() % 2 == 0;
    let nn = n.max(1);
    let mut o_s = vec![7.0f32; (nn * H * 4).saturating_sub(short)];
    let mut o_c = vec![7.0f32; nn * H * 2];
    let mut o_p = vec![7.0f32; nn * H * 5];
    let mut o_n = vec![7.0f32; H * 4];
    let npc_ptr = if npc_null { std::ptr::null_mut() } else { o_n.as_mut_ptr() };
    let (before, wbefore) = (mem.to_vec(), wmem.to_vec());
    // SAFETY: live learner and world, arrays of the stated lengths.
    let s = unsafe {
        consim_learner_demonstrate_sampled(
            h,
            w,
            seed,
            n,
            states.as_ptr(),
            H * 4,
            controls.as_ptr(),
            H * 2,
            phi.as_ptr(),
            H * 5,
            H as u32,
            beta_d,
            o_s.as_mut_ptr(),
            o_s.len(),
            o_c.as_mut_ptr(),
            o_c.len(),
            o_p.as_mut_ptr(),
            o_p.len(),
            npc_ptr,
            o_n.len(),
        )
    };
    assert_eq!(wmem, &wbefore[..], "a sampled demonstration changed the world");
    let untouched = |v: &[f32]| v.iter().all(|&x| x == 7.0);
    if s != CONSIM_STATUS_OK {
        assert_eq!(mem, &before[..], "a failed sampled demonstration changed the learner");
        assert!(untouched(&o_s) && untouched(&o_c) && untouched(&o_p) && untouched(&o_n));
        return;
    }
    for v in [&o_s, &o_c, &o_p] {
        assert!(v.iter().all(|x| x.is_finite()));
    }
    assert_eq!(untouched(&o_n), npc_null);
    // By hand: the same update from the memory before, through consim_learner_demonstrate.
    let after = mem.to_vec();
    mem.copy_from_slice(&before);
    let cat = |a: &[f32], b: &[f32]| [a, b].concat();
    let (ps, pc, pp) = (
        cat(&states[..H * 4], &o_s[..n * H * 4]),
        cat(&controls[..H * 2], &o_c[..n * H * 2]),
        cat(&phi[..H * 5], &o_p[..n * H * 5]),
    );
    let lengths = vec![H as u32; n + 1];
    // SAFETY: live learner, arrays of the stated lengths.
    let d = unsafe {
        consim_learner_demonstrate(
            h,
            ps.as_ptr(),
            ps.len(),
            pc.as_ptr(),
            pc.len(),
            pp.as_ptr(),
            pp.len(),
            lengths.as_ptr(),
            n + 1,
            beta_d,
        )
    };
    assert_eq!(d, CONSIM_STATUS_OK);
    assert_eq!(mem, &after[..], "the sampled demonstration is not the one fed by hand");
}

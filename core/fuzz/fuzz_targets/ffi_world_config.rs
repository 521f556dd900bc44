//! Drives `consim_world_init` with arbitrary `consim_world_config_t` fields (scenario and
//! observation ids, flag bits, horizon incl. above the 100000 cap, dt incl. NaN/inf/negative/
//! > 1) and memory sizes, then `consim_expert_default_config` and `consim_world_run_expert`
//! with arbitrary `consim_expert_config_t` fields (NaN, inf, negative, lane ids), seeds and
//! buffer lengths (short or not), then `consim_world_status`/`_state`/`_observation`.
//! Checks: a failed init writes neither memory nor handle; a failed run leaves world and
//! arrays bit-identical and writes no step count; a successful run records exactly the steps
//! left, every recorded value is finite, the speed stays within [0, v_max], and the world is
//! then done.
#![no_main]

use consim::status::consim_status_t::*;
use consim::world::*;
use libfuzzer_sys::fuzz_target;

const S: f32 = -12345.5;

#[repr(C, align(8))]
struct Mem([u8; CONSIM_WORLD_FOOTPRINT + 8]);

fn floats(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fn pick(sel: u8, raw: f32, nice: f32) -> f32 {
    match sel % 6 {
        0 | 1 => nice,
        2 => raw,
        3 => f32::NAN,
        4 => -nice,
        _ => nice * 3.0,
    }
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 20 {
        return;
    }
    let (h, rest) = data.split_at(20);
    let x = floats(rest);
    let r = |i: usize| x.get(i).copied().unwrap_or(1.0);
    let horizon = match h[1] % 8 {
        0 => 0,
        1 => 100_000 + u32::from(h[2]),
        _ => u32::from(h[2]) % 300,
    };
    let dt = match h[3] % 6 {
        0 => 0.0,
        1 => 0.1,
        2 => r(0),
        3 => f32::INFINITY,
        4 => -0.1,
        _ => f32::from(h[4]) / 128.0,
    };
    let cfg = consim_world_config_t {
        scenario: u32::from(h[0] % 7),
        horizon,
        observation: u32::from(h[5] % 6),
        flags: u32::from(h[6] % 5),
        dt,
    };
    let mut mem = Mem([0xA5; CONSIM_WORLD_FOOTPRINT + 8]);
    let mem_len = if h[7] % 8 == 0 { CONSIM_WORLD_FOOTPRINT - 8 } else { CONSIM_WORLD_FOOTPRINT };
    let mut w: *mut consim_world_t = std::ptr::null_mut();
    let nul = h[8] % 8;
    let seed = u64::from(h[9]) | (u64::from(h[10]) << 56);
    // SAFETY: mem is aligned and holds mem_len bytes; cfg is a real config (or NULL).
    let s = unsafe {
        consim_world_init(
            mem.0.as_mut_ptr().cast(),
            mem_len,
            if nul == 1 { std::ptr::null() } else { &cfg },
            seed,
            &mut w,
        )
    };
    if s != CONSIM_STATUS_OK {
        assert!(w.is_null(), "failed init wrote a handle");
        assert!(mem.0.iter().all(|b| *b == 0xA5), "failed init wrote memory");
        return;
    }
    assert!(cfg.scenario <= 4 && cfg.observation <= 3 && cfg.flags <= 1 && horizon <= 100_000);
    assert!(cfg.dt.is_finite() && cfg.dt >= 0.0 && cfg.dt <= 1.0);

    // Expert style: defaults of this (or an unknown) scenario, fields perturbed.
    let mut e = std::mem::MaybeUninit::<consim_expert_config_t>::uninit();
    // SAFETY: valid out pointer.
    assert_eq!(unsafe { consim_expert_default_config(cfg.scenario, e.as_mut_ptr()) }, CONSIM_STATUS_OK);
    // SAFETY: written on success.
    let mut e = unsafe { e.assume_init() };
    let mut bad = std::mem::MaybeUninit::<consim_expert_config_t>::uninit();
    // SAFETY: valid out pointer; unknown scenario.
    assert_eq!(unsafe { consim_expert_default_config(9, bad.as_mut_ptr()) }, CONSIM_STATUS_UNKNOWN_ENUM);
    e.target_speed = pick(h[11], r(1), e.target_speed);
    e.time_headway = pick(h[12], r(2), e.time_headway);
    e.lane_change_distance = pick(h[13], r(3), e.lane_change_distance);
    e.return_gap = pick(h[14], r(4), e.return_gap);
    e.merge_gap = pick(h[15], r(5), e.merge_gap);
    e.time_margin = pick(h[16], r(6), e.time_margin);
    e.accel_noise = pick(h[17], r(7), e.accel_noise);
    if h[18] & 0x80 != 0 {
        e.target_lane = u32::from(h[18] % 6);
    }

    let mut t = 0u32;
    let (mut col, mut comp) = (0u32, 0u32);
    // SAFETY: valid handle and out pointers.
    unsafe { assert_eq!(consim_world_status(w, &mut t, &mut col, &mut comp), CONSIM_STATUS_OK) };
    let eff_h = if horizon == 0 { 148 } else { horizon } as usize;
    let left = eff_h.saturating_sub(t as usize);
    let steps_cap = if h[19] % 4 == 0 { left.saturating_sub(1) } else { left + usize::from(h[19] % 3) };
    let steps_cap = steps_cap.min(2_000);
    let (mut st, mut ac, mut np) = (vec![S; 4 * steps_cap], vec![S; 2 * steps_cap], vec![S; 4 * steps_cap]);
    if h[19] & 0x40 != 0 {
        st.truncate(st.len().saturating_sub(1));
    }
    let before = mem.0;
    let mut k = usize::MAX;
    // SAFETY: valid handle; arrays are real buffers of the lengths passed.
    let s = unsafe {
        consim_world_run_expert(
            w,
            if nul == 2 { std::ptr::null() } else { &e },
            u64::from(h[4]),
            st.as_mut_ptr(),
            st.len(),
            ac.as_mut_ptr(),
            ac.len(),
            np.as_mut_ptr(),
            np.len(),
            if nul == 3 { std::ptr::null_mut() } else { &mut k },
        )
    };
    if s != CONSIM_STATUS_OK {
        assert_eq!(k, usize::MAX, "failed run wrote the step count");
        assert!(mem.0 == before, "failed run changed the world ({s:?})");
        for b in [&st, &ac, &np] {
            assert!(b.iter().all(|v| v.to_bits() == S.to_bits()), "failed run wrote an array");
        }
    } else {
        assert!(k >= 1 && k <= left, "k {k} left {left}");
        for b in [&st[..4 * k], &ac[..2 * k], &np[..4 * k]] {
            assert!(b.iter().all(|v| v.is_finite()), "non-finite recording");
        }
        for row in st[..4 * k].chunks(4) {
            assert!(row[3] >= 0.0 && row[3] <= 100.0, "speed {}", row[3]);
        }
        for b in [&st[4 * k..], &ac[2 * k..], &np[4 * k..]] {
            assert!(b.iter().all(|v| v.to_bits() == S.to_bits()), "run wrote past its steps");
        }
        let (mut t2, mut c2, mut d2) = (0u32, 0u32, 0u32);
        // SAFETY: valid handle and out pointers.
        unsafe { assert_eq!(consim_world_status(w, &mut t2, &mut c2, &mut d2), CONSIM_STATUS_OK) };
        assert_eq!(t2 as usize, t as usize + k);
        assert!(c2 == 1 || t2 as usize == eff_h, "run ended early without a collision");
        // A second run on a finished episode is rejected and changes nothing.
        let snap = mem.0;
        let mut k2 = 77usize;
        // SAFETY: as above.
        let s2 = unsafe {
            consim_world_run_expert(w, &e, 0, st.as_mut_ptr(), st.len(), ac.as_mut_ptr(), ac.len(), np.as_mut_ptr(), np.len(), &mut k2)
        };
        assert_eq!(s2, CONSIM_STATUS_INVALID_ARGUMENT);
        assert_eq!(k2, 77);
        assert!(mem.0 == snap);
    }
    let mut ego = [S; 4];
    let mut npc = [S; 4];
    let mut obs = [S; CONSIM_OBSERVATION_MAX];
    let mut n = 0usize;
    // SAFETY: valid handle and buffers.
    unsafe {
        assert_eq!(consim_world_state(w, ego.as_mut_ptr(), 4, npc.as_mut_ptr(), 4), CONSIM_STATUS_OK);
        assert_eq!(consim_world_observation(w, obs.as_mut_ptr(), obs.len(), &mut n), CONSIM_STATUS_OK);
    }
    assert!(ego.iter().chain(&npc).all(|v| v.is_finite()));
    assert!((5..=CONSIM_OBSERVATION_MAX).contains(&n) && obs[..n].iter().all(|v| v.is_finite()));
    // SAFETY: valid handle.
    unsafe { assert_eq!(consim_world_deinit(w), CONSIM_STATUS_OK) };
});

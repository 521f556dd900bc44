//! Drives the ConSim world (`consim_core::sim::World`) and its C entry points with arbitrary
//! scenario ids, seeds and action sequences (including NaN, ±inf, huge values). Checks: no
//! panic; a rejected action leaves the world bit-identical; accepted steps keep the state
//! finite, the speed within [0, v_max]; the features of every reached state are finite; the C
//! step agrees with the core step bit for bit. The length arguments of ABI 4 (`action_len` of
//! `consim_world_step`, `out_len` / `npc_out_len` of `consim_world_state`) are drawn from the
//! input (mostly right, sometimes one off or 0): a wrong one gives
//! `CONSIM_STATUS_DIMENSION_MISMATCH`, writes nothing and leaves the world unchanged.
#![no_main]

#[path = "common/lengths.rs"]
mod lengths;

use consim::status::consim_status_t::*;
use consim::world::{
    consim_world_config_t, consim_world_init, consim_world_state, consim_world_step, CONSIM_WORLD_FOOTPRINT,
};
use consim_core::features::Features;
use consim_core::sim::{Action, World};
use consim_core::scenario::Scenario;
use libfuzzer_sys::fuzz_target;

const S: f32 = -12345.5;

#[repr(C, align(8))]
struct Mem([u8; CONSIM_WORLD_FOOTPRINT]);

fuzz_target!(|data: &[u8]| {
    if data.len() < 9 {
        return;
    }
    let id = u32::from(data[0]) % 7; // 5 and 6 are unknown ids
    let seed = u64::from_le_bytes([data[1], data[2], data[3], data[4], data[5], data[6], data[7], data[8]]);
    let c = consim_world_config_t { scenario: id, horizon: 0, observation: 0, flags: 0, dt: 0.0 };
    let mut mem = Mem([0; CONSIM_WORLD_FOOTPRINT]);
    let mut h = std::ptr::null_mut();
    // SAFETY: mem is aligned and CONSIM_WORLD_FOOTPRINT bytes long; pointers are valid.
    let s = unsafe { consim_world_init(mem.0.as_mut_ptr().cast(), mem.0.len(), &c, seed, &mut h) };
    let Some(scenario) = Scenario::from_u32(id) else {
        assert_eq!(s, CONSIM_STATUS_UNKNOWN_ENUM);
        assert!(h.is_null());
        return;
    };
    assert_eq!(s, CONSIM_STATUS_OK);
    let cfg = scenario.config();
    let mut w = World::new(&cfg).unwrap();
    w.reset(seed);
    let f = Features::new(&cfg).unwrap();
    let mut obs = [0.0f32; 6];
    let (mut len, mut done) = (0usize, 0u32);
    // Each step: 8 bytes of action and one byte of drawn lengths.
    for chunk in data[9..].chunks_exact(9) {
        let u = [
            f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]),
            f32::from_le_bytes([chunk[4], chunk[5], chunk[6], chunk[7]]),
            0.0,
        ];
        let before = w;
        let mem_before = mem.0;
        let action_len = lengths::drawn(chunk[8], 2);
        if action_len != 2 {
            let (mut o, mut l, mut d) = ([S; 6], usize::MAX, u32::MAX);
            // SAFETY: h is a live handle; u holds 3 floats, at least action_len.
            let sc = unsafe { consim_world_step(h, u.as_ptr(), action_len, o.as_mut_ptr(), o.len(), &mut l, &mut d) };
            assert_eq!(sc, CONSIM_STATUS_DIMENSION_MISMATCH, "action_len {action_len}");
            assert!(o.iter().all(|v| v.to_bits() == S.to_bits()) && l == usize::MAX && d == u32::MAX);
            assert!(mem.0 == mem_before, "a wrong action_len changed the world");
        }
        let (out_len, npc_len) = (lengths::drawn(chunk[8] >> 3, 4), lengths::drawn(chunk[8] >> 5, 4));
        let (mut ego, mut npc) = ([S; 5], [S; 5]);
        // SAFETY: h is a live handle; ego and npc hold 5 floats, at least each length.
        let ss = unsafe { consim_world_state(h, ego.as_mut_ptr(), out_len, npc.as_mut_ptr(), npc_len) };
        if out_len == 4 && npc_len == 4 {
            assert_eq!(ss, CONSIM_STATUS_OK);
            assert_eq!(ego[..4], w.ego().to_array());
            assert_eq!(npc[..4], w.npc_state().to_array());
            assert!(ego[4].to_bits() == S.to_bits() && npc[4].to_bits() == S.to_bits(), "state wrote past 4");
        } else {
            assert_eq!(ss, CONSIM_STATUS_DIMENSION_MISMATCH, "state lengths {out_len}, {npc_len}");
            assert!(ego.iter().chain(&npc).all(|v| v.to_bits() == S.to_bits()), "failed state wrote");
        }
        assert!(mem.0 == mem_before, "consim_world_state changed the world");
        // SAFETY: h is a live handle, all pointers valid.
        let sc = unsafe { consim_world_step(h, u.as_ptr(), 2, obs.as_mut_ptr(), obs.len(), &mut len, &mut done) };
        match w.step(&Action::new(u[0], u[1])) {
            Err(_) => {
                assert_eq!(w, before, "world changed on a rejected action");
                assert_ne!(sc, CONSIM_STATUS_OK);
                if w.done() {
                    w.reset(seed ^ 1);
                    // SAFETY: as above.
                    unsafe { consim::world::consim_world_reset(h, seed ^ 1) };
                }
            }
            Ok(info) => {
                assert_eq!(sc, CONSIM_STATUS_OK);
                let e = *w.ego();
                assert!(e.to_array().iter().all(|v| v.is_finite()));
                assert!(e.speed >= 0.0 && e.speed <= cfg.vehicle.max_speed);
                let (o, n) = w.observe();
                assert_eq!(&obs[..n], &o[..n]);
                assert_eq!(done, u32::from(info.done));
                let phi = f.phi(&e, &Action::new(0.0, 0.0), &w.npc_state()).unwrap();
                assert!(phi.iter().all(|v| v.is_finite()));
            }
        }
    }
});

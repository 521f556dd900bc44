//! C ABI of the simulator (`consim_world_*`, `consim_features_*`): the same bits as the core,
//! documented statuses on bad input, and objects and outputs unchanged on error.

use consim::features::*;
use consim::status::consim_status_t::{self, *};
use consim::world::*;
use consim_core::features::Features;
use consim_core::scenario::Scenario;
use consim_core::sim::{Expert, ExpertStyle, Step, Trajectory, World};
use std::ptr::{null, null_mut};

#[repr(C, align(8))]
struct Mem([u8; CONSIM_WORLD_FOOTPRINT]);

fn cfg(id: u32) -> consim_world_config_t {
    consim_world_config_t {
        scenario: id,
        horizon: 0,
        observation: 0,
        flags: 0,
        dt: 0.0,
    }
}

fn init(mem: &mut Mem, c: &consim_world_config_t, seed: u64) -> *mut consim_world_t {
    let mut w = null_mut();
    // SAFETY: mem is aligned, CONSIM_WORLD_FOOTPRINT bytes; c and &mut w are valid.
    let s = unsafe { consim_world_init(mem.0.as_mut_ptr().cast(), mem.0.len(), c, seed, &mut w) };
    assert_eq!(s, CONSIM_STATUS_OK);
    w
}

#[test]
fn footprint_and_init_errors() {
    let mut fp = 0usize;
    // SAFETY: valid out pointer.
    assert_eq!(unsafe { consim_world_footprint(&mut fp) }, CONSIM_STATUS_OK);
    assert_eq!(fp, CONSIM_WORLD_FOOTPRINT);
    assert!(std::mem::size_of::<World>() + 8 <= fp);
    let mut mem = Mem([0xAB; CONSIM_WORLD_FOOTPRINT]);
    let mut w = null_mut();
    let cases: [(consim_world_config_t, consim_status_t); 6] = [
        (cfg(5), CONSIM_STATUS_UNKNOWN_ENUM),
        (cfg(u32::MAX), CONSIM_STATUS_UNKNOWN_ENUM),
        (
            consim_world_config_t {
                observation: 4,
                ..cfg(0)
            },
            CONSIM_STATUS_UNKNOWN_ENUM,
        ),
        (
            consim_world_config_t { flags: 2, ..cfg(0) },
            CONSIM_STATUS_INVALID_ARGUMENT,
        ),
        (
            consim_world_config_t {
                dt: f32::NAN,
                ..cfg(0)
            },
            CONSIM_STATUS_NON_FINITE,
        ),
        (
            consim_world_config_t {
                horizon: 100_001,
                ..cfg(0)
            },
            CONSIM_STATUS_INVALID_ARGUMENT,
        ),
    ];
    for (c, want) in cases {
        // SAFETY: valid memory and pointers.
        let s = unsafe { consim_world_init(mem.0.as_mut_ptr().cast(), mem.0.len(), &c, 0, &mut w) };
        assert_eq!(s, want, "{c:?}");
        assert!(w.is_null());
        assert!(mem.0.iter().all(|b| *b == 0xAB));
    }
    // SAFETY: as above, with a too-short length, a NULL config and a misaligned block.
    unsafe {
        assert_eq!(
            consim_world_init(mem.0.as_mut_ptr().cast(), fp - 1, &cfg(0), 0, &mut w),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert_eq!(
            consim_world_init(mem.0.as_mut_ptr().cast(), fp, null(), 0, &mut w),
            CONSIM_STATUS_NULL_POINTER
        );
        assert_eq!(
            consim_world_init(mem.0.as_mut_ptr().add(4).cast(), fp - 8, &cfg(0), 0, &mut w),
            CONSIM_STATUS_MISALIGNED
        );
        let mut ex = std::mem::zeroed::<consim_expert_config_t>();
        assert_eq!(
            consim_expert_default_config(9, &mut ex),
            CONSIM_STATUS_UNKNOWN_ENUM
        );
        assert_eq!(ex.target_speed, 0.0);
    }
}

#[test]
fn run_expert_matches_the_core_bit_for_bit() {
    for s in Scenario::ALL {
        let mut mem = Mem([0; CONSIM_WORLD_FOOTPRINT]);
        let w = init(&mut mem, &cfg(s as u32), 17);
        let mut ex = unsafe { std::mem::zeroed::<consim_expert_config_t>() };
        // SAFETY: valid pointers.
        assert_eq!(
            unsafe { consim_expert_default_config(s as u32, &mut ex) },
            CONSIM_STATUS_OK
        );
        let (mut st, mut ac, mut np) = (
            vec![0.0f32; 148 * 4],
            vec![0.0f32; 148 * 2],
            vec![0.0f32; 148 * 4],
        );
        let mut n = 0usize;
        // SAFETY: arrays of the stated lengths, valid handle.
        let r = unsafe {
            consim_world_run_expert(
                w,
                &ex,
                17,
                st.as_mut_ptr(),
                st.len(),
                ac.as_mut_ptr(),
                ac.len(),
                np.as_mut_ptr(),
                np.len(),
                &mut n,
            )
        };
        assert_eq!(r, CONSIM_STATUS_OK);
        assert_eq!(n, 148);
        // Core reference.
        let mut world = World::new(&s.config()).unwrap();
        world.reset(17);
        let mut e = Expert::new(&ExpertStyle::default_for(s), 17).unwrap();
        let mut t: Trajectory<[Step; 148]> = Trajectory::new();
        t.record_expert(&mut world, &mut e).unwrap();
        for (k, step) in t.steps().iter().enumerate() {
            assert_eq!(st[4 * k..4 * k + 4], step.ego.to_array());
            assert_eq!(ac[2 * k..2 * k + 2], step.action.to_array());
            assert_eq!(np[4 * k..4 * k + 4], step.npc.to_array());
        }
        // Features: C equals core, per step and over a segment.
        let f = Features::new(&s.config()).unwrap();
        let mut phi = [0.0f32; CONSIM_FEATURES];
        // SAFETY: valid arrays.
        let r = unsafe {
            consim_features_sum(
                &cfg(s as u32),
                st.as_ptr(),
                st.len(),
                ac.as_ptr(),
                ac.len(),
                np.as_ptr(),
                np.len(),
                148,
                20,
                90,
                phi.as_mut_ptr(),
                5,
            )
        };
        assert_eq!(r, CONSIM_STATUS_OK);
        assert_eq!(phi, f.sum(t.steps(), 20, 90).unwrap());
        let mut per = vec![0.0f32; 148 * 5];
        // SAFETY: valid arrays.
        let r = unsafe {
            consim_features_per_step(
                &cfg(s as u32),
                st.as_ptr(),
                st.len(),
                ac.as_ptr(),
                ac.len(),
                np.as_ptr(),
                np.len(),
                148,
                per.as_mut_ptr(),
                per.len(),
            )
        };
        assert_eq!(r, CONSIM_STATUS_OK);
        let mut one = [0.0f32; 5];
        // SAFETY: valid arrays.
        let r = unsafe {
            consim_features_step(
                &cfg(s as u32),
                st[40..].as_ptr(),
                4,
                ac[20..].as_ptr(),
                2,
                np[40..].as_ptr(),
                4,
                one.as_mut_ptr(),
                5,
            )
        };
        assert_eq!(r, CONSIM_STATUS_OK);
        assert_eq!(per[50..55], one);
        assert_eq!(consim_world_deinit_ok(w), CONSIM_STATUS_OK);
    }
}

fn consim_world_deinit_ok(w: *mut consim_world_t) -> consim_status_t {
    // SAFETY: w is a live handle.
    unsafe { consim_world_deinit(w) }
}

#[test]
fn bad_inputs_leave_world_and_outputs_unchanged() {
    let mut mem = Mem([0; CONSIM_WORLD_FOOTPRINT]);
    let w = init(&mut mem, &cfg(CONSIM_SCENARIO_MERGE), 3);
    let snapshot = mem.0;
    let mut obs = [9.0f32; 6];
    let (mut len, mut done) = (77usize, 77u32);
    for bad in [
        [f32::NAN, 0.0],
        [0.0, f32::INFINITY],
        [f32::NEG_INFINITY, 1.0],
    ] {
        // SAFETY: valid pointers.
        let s = unsafe {
            consim_world_step(w, bad.as_ptr(), 2, obs.as_mut_ptr(), 6, &mut len, &mut done)
        };
        assert_eq!(s, CONSIM_STATUS_NON_FINITE);
    }
    // SAFETY: valid pointers; short observation buffer, NULL action.
    unsafe {
        assert_eq!(
            consim_world_step(
                w,
                [0.0f32, 0.0].as_ptr(),
                2,
                obs.as_mut_ptr(),
                4,
                &mut len,
                &mut done
            ),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert_eq!(
            consim_world_step(w, null(), 2, obs.as_mut_ptr(), 6, &mut len, &mut done),
            CONSIM_STATUS_NULL_POINTER
        );
    }
    let mut ex = unsafe { std::mem::zeroed::<consim_expert_config_t>() };
    // SAFETY: valid pointers.
    unsafe { consim_expert_default_config(CONSIM_SCENARIO_MERGE, &mut ex) };
    let (mut st, mut ac, mut np) = (
        vec![5.0f32; 148 * 4],
        vec![5.0f32; 148 * 2],
        vec![5.0f32; 148 * 4],
    );
    let mut n = 99usize;
    // SAFETY: arrays of the stated lengths (shorter lengths are declared, not real).
    unsafe {
        assert_eq!(
            consim_world_run_expert(
                w,
                &ex,
                0,
                st.as_mut_ptr(),
                147 * 4,
                ac.as_mut_ptr(),
                ac.len(),
                np.as_mut_ptr(),
                np.len(),
                &mut n
            ),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        let mut bad_ex = ex;
        bad_ex.target_lane = 0;
        assert_eq!(
            consim_world_run_expert(
                w,
                &bad_ex,
                0,
                st.as_mut_ptr(),
                st.len(),
                ac.as_mut_ptr(),
                ac.len(),
                np.as_mut_ptr(),
                np.len(),
                &mut n
            ),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        bad_ex = ex;
        bad_ex.accel_noise = f32::NAN;
        assert_eq!(
            consim_world_run_expert(
                w,
                &bad_ex,
                0,
                st.as_mut_ptr(),
                st.len(),
                ac.as_mut_ptr(),
                ac.len(),
                np.as_mut_ptr(),
                np.len(),
                &mut n
            ),
            CONSIM_STATUS_NON_FINITE
        );
        let mut acts = [0.0f32; 20];
        acts[13] = f32::NAN;
        assert_eq!(
            consim_world_rollout(
                w,
                acts.as_ptr(),
                acts.len(),
                10,
                st.as_mut_ptr(),
                st.len(),
                np.as_mut_ptr(),
                np.len(),
                &mut n
            ),
            CONSIM_STATUS_NON_FINITE
        );
        assert_eq!(
            consim_world_rollout(
                w,
                acts.as_ptr(),
                acts.len(),
                0,
                st.as_mut_ptr(),
                st.len(),
                np.as_mut_ptr(),
                np.len(),
                &mut n
            ),
            CONSIM_STATUS_EMPTY
        );
        assert_eq!(
            consim_world_rollout(
                w,
                acts.as_ptr(),
                acts.len(),
                11,
                st.as_mut_ptr(),
                st.len(),
                np.as_mut_ptr(),
                np.len(),
                &mut n
            ),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert_eq!(
            consim_world_rollout(
                w,
                acts.as_ptr(),
                acts.len(),
                10,
                st.as_mut_ptr(),
                39,
                np.as_mut_ptr(),
                np.len(),
                &mut n
            ),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
    }
    assert_eq!(mem.0, snapshot, "world changed on error");
    assert!(obs.iter().all(|v| *v == 9.0) && len == 77 && done == 77 && n == 99);
    assert!(st.iter().chain(&ac).chain(&np).all(|v| *v == 5.0));
    // Features: bad ranges and buffers.
    let mut phi = [3.0f32; 5];
    // SAFETY: valid arrays of the lengths given.
    unsafe {
        let c = cfg(CONSIM_SCENARIO_MERGE);
        assert_eq!(
            consim_features_sum(
                &c,
                st.as_ptr(),
                40,
                ac.as_ptr(),
                20,
                np.as_ptr(),
                40,
                10,
                5,
                5,
                phi.as_mut_ptr(),
                5
            ),
            CONSIM_STATUS_EMPTY
        );
        assert_eq!(
            consim_features_sum(
                &c,
                st.as_ptr(),
                40,
                ac.as_ptr(),
                20,
                np.as_ptr(),
                40,
                10,
                6,
                11,
                phi.as_mut_ptr(),
                5
            ),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
        assert_eq!(
            consim_features_sum(
                &c,
                st.as_ptr(),
                40,
                ac.as_ptr(),
                19,
                np.as_ptr(),
                40,
                10,
                0,
                10,
                phi.as_mut_ptr(),
                5
            ),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert_eq!(
            consim_features_sum(
                &cfg(7),
                st.as_ptr(),
                40,
                ac.as_ptr(),
                20,
                np.as_ptr(),
                40,
                10,
                0,
                10,
                phi.as_mut_ptr(),
                5
            ),
            CONSIM_STATUS_UNKNOWN_ENUM
        );
        let nan = [f32::NAN, 0.0, 0.0, 0.0];
        assert_eq!(
            consim_features_step(
                &c,
                nan.as_ptr(),
                4,
                ac.as_ptr(),
                2,
                np.as_ptr(),
                4,
                phi.as_mut_ptr(),
                5
            ),
            CONSIM_STATUS_NON_FINITE
        );
        let mut per = [3.0f32; 49];
        assert_eq!(
            consim_features_per_step(
                &c,
                st.as_ptr(),
                40,
                ac.as_ptr(),
                20,
                np.as_ptr(),
                40,
                10,
                per.as_mut_ptr(),
                per.len()
            ),
            CONSIM_STATUS_BUFFER_TOO_SMALL
        );
        assert!(per.iter().all(|v| *v == 3.0));
    }
    assert_eq!(phi, [3.0; 5]);
    // A freed handle is refused.
    assert_eq!(consim_world_deinit_ok(w), CONSIM_STATUS_OK);
    // SAFETY: memory still valid; the tag says freed.
    assert_eq!(
        unsafe { consim_world_reset(w, 1) },
        CONSIM_STATUS_INVALID_HANDLE
    );
}

#[test]
fn step_observation_and_episode_end() {
    let mut mem = Mem([0; CONSIM_WORLD_FOOTPRINT]);
    let c = consim_world_config_t {
        horizon: 5,
        flags: CONSIM_WORLD_NO_JITTER,
        ..cfg(CONSIM_SCENARIO_ROUNDABOUT)
    };
    let w = init(&mut mem, &c, 0);
    let mut core = World::new(&{
        let mut k = Scenario::Roundabout.config();
        k.horizon = 5;
        k.npc_position_jitter = 0.0;
        k.npc_speed_jitter = 0.0;
        k.ego_speed_jitter = 0.0;
        k
    })
    .unwrap();
    core.reset(0);
    let mut obs = [0.0f32; 6];
    let (mut len, mut done) = (0usize, 0u32);
    for k in 0..5 {
        let u = [0.01 * k as f32, 0.5];
        // SAFETY: valid pointers.
        let s = unsafe {
            consim_world_step(w, u.as_ptr(), 2, obs.as_mut_ptr(), 6, &mut len, &mut done)
        };
        assert_eq!(s, CONSIM_STATUS_OK);
        let info = core
            .step(&consim_core::sim::Action::new(u[0], u[1]))
            .unwrap();
        let (o, n) = core.observe();
        assert_eq!((len, &obs[..n]), (n, &o[..n]));
        assert_eq!(done, u32::from(info.done));
    }
    assert_eq!(done, 1);
    let (mut t, mut col, mut comp) = (0u32, 9u32, 9u32);
    let (mut e, mut np) = ([0.0f32; 4], [0.0f32; 4]);
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(
            consim_world_status(w, &mut t, &mut col, &mut comp),
            CONSIM_STATUS_OK
        );
        assert_eq!(
            consim_world_state(w, e.as_mut_ptr(), 4, np.as_mut_ptr(), 4),
            CONSIM_STATUS_OK
        );
        assert_eq!(
            consim_world_step(
                w,
                [0.0f32, 0.0].as_ptr(),
                2,
                obs.as_mut_ptr(),
                6,
                &mut len,
                &mut done
            ),
            CONSIM_STATUS_INVALID_ARGUMENT
        );
    }
    assert_eq!((t, col, comp), (5, 0, 0));
    assert_eq!(e, core.ego().to_array());
    assert_eq!(np, core.npc_state().to_array());
}

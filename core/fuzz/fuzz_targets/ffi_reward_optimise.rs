//! Drives `consim_imitation_optimise_reward` (driving from a learned reward, thesis section
//! 6.2.3) on tiny live objects (overtaking with a horizon of 1..4 steps, an untrained model
//! 5-4-10, K = 6 particles (D + 1), policy 5-3-2) with arbitrary reward weights, NPC path, initial
//! moments, termination id, step count, Adam settings and array lengths (NaN, infinities and
//! huge values included). Buffers are real (lengths never lie about memory). Checks: on every
//! error the policy's memory and the cost output are unchanged; on success the cost is finite
//! and the cost per step too.
#![no_main]

use consim::bnn::*;
use consim::imitation::*;
use consim::policy::*;
use consim::status::consim_status_t::*;
use consim::world::*;
use libfuzzer_sys::fuzz_target;

/// Little reader over the fuzz input (zeros once exhausted).
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((b, r)) => {
                self.0 = r;
                *b
            }
            None => 0,
        }
    }
    /// A float that is usually moderate, sometimes raw bits (NaN, inf, huge).
    fn value(&mut self) -> f32 {
        let tag = self.u8();
        if tag < 16 {
            f32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
        } else {
            (tag as f32 - 136.0) / 8.0
        }
    }
    fn floats(&mut self, n: usize) -> Vec<f32> {
        (0..n).map(|_| self.value()).collect()
    }
}

fn aligned(bytes: usize) -> Vec<u64> {
    vec![0u64; bytes.div_ceil(8)]
}

const MARK: u32 = 0x7fc0_4321;

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let h = 1 + (b.u8() % 4) as usize;
    let (d, k) = (5usize, 6u32);
    // SAFETY: every pointer is NULL or points to a live value/buffer of at least the given
    // length, as the C contract requires.
    unsafe {
        let wc = consim_world_config_t {
            scenario: CONSIM_SCENARIO_OVERTAKING,
            horizon: h as u32,
            observation: CONSIM_OBSERVATION_DEFAULT,
            flags: CONSIM_WORLD_NO_JITTER,
            dt: 0.0,
        };
        let mut wmem = aligned(CONSIM_WORLD_FOOTPRINT);
        let mut world = std::ptr::null_mut();
        assert_eq!(
            consim_world_init(wmem.as_mut_ptr().cast(), wmem.len() * 8, &wc, 1, &mut world),
            CONSIM_STATUS_OK
        );
        let mut bc = std::mem::MaybeUninit::<consim_bnn_config_t>::zeroed();
        assert_eq!(
            consim_bnn_config_default(d as u32, 2, 4, 1, 8, bc.as_mut_ptr()),
            CONSIM_STATUS_OK
        );
        let bc = bc.assume_init();
        let mut bytes = 0usize;
        assert_eq!(consim_bnn_footprint(&bc, &mut bytes), CONSIM_STATUS_OK);
        let mut bmem = aligned(bytes);
        let mut bnn = std::ptr::null_mut();
        assert_eq!(
            consim_bnn_init(bmem.as_mut_ptr().cast(), bytes, &bc, &mut bnn),
            CONSIM_STATUS_OK
        );
        let mut rc: consim_rollout_config_t = std::mem::zeroed();
        rc.particles = k;
        rc.horizon = h as u32;
        rc.policy_depth = 1;
        rc.policy_hidden = [3; 4];
        rc.policy_dropout = 0.0;
        rc.jitter = 1e-6;
        rc.jitter_tries = 4;
        rc.seed = u64::from(b.u8());
        assert_eq!(consim_rollout_footprint(&bc, &rc, &mut bytes), CONSIM_STATUS_OK);
        let mut rmem = aligned(bytes);
        let mut ro = std::ptr::null_mut();
        assert_eq!(
            consim_rollout_init(rmem.as_mut_ptr().cast(), bytes, &bc, &rc, &mut ro),
            CONSIM_STATUS_OK
        );
        let mut pc = std::mem::MaybeUninit::<consim_policy_config_t>::zeroed();
        assert_eq!(
            consim_policy_config_default(d as u32, 2, 3, 1, pc.as_mut_ptr()),
            CONSIM_STATUS_OK
        );
        let pc = pc.assume_init();
        assert_eq!(consim_policy_footprint(&pc, &mut bytes), CONSIM_STATUS_OK);
        let mut pmem = aligned(bytes);
        let mut pol = std::ptr::null_mut();
        assert_eq!(
            consim_policy_init(pmem.as_mut_ptr().cast(), bytes, &pc, &mut pol),
            CONSIM_STATUS_OK
        );
        let mut ic = std::mem::MaybeUninit::<consim_imitation_config_t>::zeroed();
        assert_eq!(
            consim_imitation_config_default(1, ic.as_mut_ptr()),
            CONSIM_STATUS_OK
        );
        let mut ic = ic.assume_init();
        ic.policy_iterations = u32::from(b.u8() % 4);
        ic.tape_segment = u32::from(b.u8() % 6);
        if b.u8() & 1 == 1 {
            ic.learning_rate = b.value();
            ic.clip = b.value();
        }
        let term = u32::from(b.u8() % 3);
        let len_jitter = |b: &mut Bytes, n: usize| {
            if b.u8() < 240 {
                n
            } else {
                (n + 1).saturating_sub((b.u8() % 3) as usize)
            }
        };
        let w = b.floats(5);
        let npc = b.floats((h + 1) * 4);
        let m0 = b.floats(d);
        let mut c0 = vec![0.0f32; d * d];
        for i in 0..d {
            c0[i * d + i] = b.value().abs().min(10.0);
        }
        let (wl, nl) = (len_jitter(&mut b, 5), len_jitter(&mut b, npc.len()));
        let mut floats = 0usize;
        let sf = consim_imitation_optimise_reward_work_floats(ro, pol, &ic, &mut floats);
        let floats = if sf == CONSIM_STATUS_OK { floats } else { 64 };
        let wlen = floats.saturating_sub(usize::from(b.u8() % 2));
        let mut work = vec![0.0f32; floats];
        let iters = ic.policy_iterations as usize;
        let mut costs = vec![f32::from_bits(MARK); iters + 1];
        let cl = len_jitter(&mut b, iters);
        let mut cost = f32::from_bits(MARK);
        let before = pmem.clone();
        let s = consim_imitation_optimise_reward(
            world,
            bnn,
            ro,
            pol,
            w.as_ptr(),
            wl.min(w.len()),
            npc.as_ptr(),
            nl.min(npc.len()),
            m0.as_ptr(),
            d,
            c0.as_ptr(),
            d * d,
            term,
            &ic,
            work.as_mut_ptr(),
            wlen,
            costs.as_mut_ptr(),
            cl.min(costs.len()),
            &mut cost,
        );
        if s == CONSIM_STATUS_OK {
            assert!(cost.is_finite(), "non-finite cost");
            assert!(costs[..iters].iter().all(|v| v.is_finite()));
        } else {
            assert_eq!(cost.to_bits(), MARK, "cost written on error");
            assert!(costs.iter().all(|v| v.to_bits() == MARK), "costs written on error");
            assert!(before == pmem, "policy changed on error");
        }
        for s in [
            consim_policy_deinit(pol),
            consim_rollout_deinit(ro),
            consim_bnn_deinit(bnn),
            consim_world_deinit(world),
        ] {
            assert_eq!(s, CONSIM_STATUS_OK);
        }
    }
});

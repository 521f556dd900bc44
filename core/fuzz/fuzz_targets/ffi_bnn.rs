//! Drives the C entry points `consim_bnn_*` and `consim_rollout_*` with arbitrary small
//! configurations (dimensions, widths, depths, batch and sample counts, dropout, bounds),
//! arbitrary transition data (NaN and infinities included), training step counts, prediction
//! inputs and rollout policies/initial moments. Buffers are real (lengths never lie about
//! memory); the model and rollout are driven through every state (empty, with data, trained,
//! after a failed training, after a successful and a failed run). Checks: every failed call
//! leaves its objects (every byte of their memory) and outputs unchanged; successful
//! predictions and runs have finite outputs; after a failed run the last successful run's
//! particles are still there; a copy of the trained model with one header byte changed is
//! rejected or used without touching memory past its footprint.
#![no_main]

use consim::bnn::*;
use consim::rng::{consim_rng_deinit, consim_rng_init};
use consim::status::consim_status_t::*;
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
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    /// A float that is usually moderate, sometimes raw bits (NaN, inf, huge).
    fn value(&mut self) -> f32 {
        let tag = self.u8();
        if tag < 16 {
            self.f32()
        } else {
            (tag as f32 - 136.0) / 32.0
        }
    }
    fn floats(&mut self, n: usize) -> Vec<f32> {
        (0..n).map(|_| self.value()).collect()
    }
}

fn aligned(bytes: usize) -> Vec<u64> {
    vec![0u64; bytes.div_ceil(8)]
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let d = 1 + (b.u8() % 5) as u32;
    let u = 1 + (b.u8() % 3) as u32;
    let width = (b.u8() % 12) as u32; // 0 is invalid on purpose
    let depth = (b.u8() % 6) as u32; // 5 is above the cap
    let capacity = 1 + (b.u8() % 40) as u32;
    let mut cfg = unsafe {
        let mut c = std::mem::MaybeUninit::<consim_bnn_config_t>::zeroed();
        let _ = consim_bnn_config_default(d, u, width, depth, capacity, c.as_mut_ptr());
        c.assume_init()
    };
    cfg.batch = (b.u8() % 20) as u32;
    cfg.max_samples = (b.u8() % 20) as u32;
    if b.u8() & 1 == 1 {
        cfg.dropout = b.value();
        cfg.log_std_min = b.value();
        cfg.log_std_max = b.value();
        cfg.learning_rate = b.value();
        cfg.weight_decay = b.value();
    }
    cfg.seed = u64::from(b.u8());
    let mut bytes = 0usize;
    // SAFETY: every pointer is NULL or points to a live value/buffer of at least the given
    // length, as the C contract requires.
    unsafe {
        if consim_bnn_footprint(&cfg, &mut bytes) != CONSIM_STATUS_OK {
            let mut h = std::ptr::null_mut();
            let mut mem = aligned(64);
            assert_ne!(consim_bnn_init(mem.as_mut_ptr().cast(), 512, &cfg, &mut h), CONSIM_STATUS_OK);
            assert!(h.is_null());
            return;
        }
        if bytes > 1 << 22 {
            return;
        }
        let mut mem = aligned(bytes);
        let mut bnn = std::ptr::null_mut();
        let short = bytes.saturating_sub(8 * usize::from(b.u8() % 2));
        let s = consim_bnn_init(mem.as_mut_ptr().cast(), short, &cfg, &mut bnn);
        if s != CONSIM_STATUS_OK {
            assert_eq!(s, CONSIM_STATUS_BUFFER_TOO_SMALL);
            return;
        }
        let (du, uu) = (d as usize, u as usize);
        // Transitions: lengths occasionally wrong, values occasionally non-finite.
        for _ in 0..(b.u8() % 4) {
            let n = (b.u8() % 24) as usize;
            let skew = usize::from(b.u8() % 8 == 0);
            let x = b.floats(n * du);
            let a = b.floats(n * uu + skew);
            let xn = b.floats(n * du);
            let mut before = 0usize;
            assert_eq!(consim_bnn_len(bnn, &mut before), CONSIM_STATUS_OK);
            let snap = mem.clone();
            let s = consim_bnn_add_transitions(
                bnn, x.as_ptr(), x.len(), a.as_ptr(), a.len(), xn.as_ptr(), xn.len(),
            );
            let mut after = 0usize;
            assert_eq!(consim_bnn_len(bnn, &mut after), CONSIM_STATUS_OK);
            if s == CONSIM_STATUS_OK {
                assert_eq!(after, before + n);
            } else {
                assert_eq!(after, before, "data changed on error {s:?}");
                assert!(mem == snap, "add_transitions changed the model on error {s:?}");
            }
        }
        // Training twice: the second call sees a trained model (or one after a failure).
        for _ in 0..2 {
            let mut loss = f32::from_bits(0x7fc0_4321);
            let steps = u32::from(b.u8() % 6);
            let snap = mem.clone();
            let s = consim_bnn_train(bnn, steps, &mut loss);
            if s != CONSIM_STATUS_OK {
                assert_eq!(loss.to_bits(), 0x7fc0_4321, "loss written on error");
                assert!(mem == snap, "failed training changed the model ({s:?})");
            } else {
                assert!(loss.is_finite(), "non-finite loss on success");
            }
        }
        // A moved copy of the model with one header byte changed: rejected, or used without
        // writing past its memory (the guard words after it).
        {
            let at = usize::from(b.u8()) % CONSIM_BNN_HEADER_BYTES;
            let mut copy = mem.clone();
            copy.extend_from_slice(&[0xA5A5_A5A5_A5A5_A5A5u64; 512]);
            let base = copy.as_mut_ptr().cast::<u8>();
            *base.add(at) ^= 1 << (b.u8() % 8);
            let h2 = base.cast::<consim_bnn_t>();
            let mut n = 0usize;
            let _ = consim_bnn_len(h2, &mut n);
            let mut loss = 0.0f32;
            let _ = consim_bnn_train(h2, 1, &mut loss);
            assert!(copy[mem.len()..].iter().all(|w| *w == 0xA5A5_A5A5_A5A5_A5A5), "write past a corrupted model");
        }
        // Prediction.
        let mut rmem = [0u64; 8];
        let mut rng = std::ptr::null_mut();
        assert_eq!(consim_rng_init(rmem.as_mut_ptr().cast(), 64, 1, 40, &mut rng), CONSIM_STATUS_OK);
        let x = b.floats(du);
        let a = b.floats(uu);
        let samples = u32::from(b.u8() % 24);
        let mut m = vec![7.0f32; du];
        let mut v = vec![7.0f32; du];
        let (snap, rsnap) = (mem.clone(), rmem);
        let s = consim_bnn_predict(
            bnn, x.as_ptr(), x.len(), a.as_ptr(), a.len(), samples, rng, m.as_mut_ptr(), m.len(),
            v.as_mut_ptr(), v.len(),
        );
        if s == CONSIM_STATUS_OK {
            assert!(v.iter().all(|v| !(*v < 0.0)), "negative variance {v:?}");
            assert!(m.iter().chain(&v).all(|t| t.is_finite()), "OK with a non-finite prediction");
        } else {
            assert!(m.iter().chain(&v).all(|t| *t == 7.0), "outputs written on error");
            assert!(rmem == rsnap, "failed prediction advanced the stream");
        }
        assert!(mem == snap, "prediction changed the model");
        // Rollout with an arbitrary small policy.
        let mut rc = consim_rollout_config_t {
            particles: u32::from(b.u8() % 12),
            horizon: u32::from(b.u8() % 5),
            policy_depth: u32::from(b.u8() % 3),
            policy_hidden: [1 + u32::from(b.u8() % 6); 4],
            policy_dropout: if b.u8() & 1 == 1 { b.value() } else { 0.1 },
            jitter: 1e-6,
            jitter_tries: u32::from(b.u8() % 8),
            seed: u64::from(b.u8()),
        };
        if b.u8() % 8 == 0 {
            rc.jitter = b.value();
        }
        let mut rbytes = 0usize;
        if consim_rollout_footprint(&cfg, &rc, &mut rbytes) == CONSIM_STATUS_OK && rbytes < 1 << 22 {
            let mut rm = aligned(rbytes);
            let mut ro = std::ptr::null_mut();
            if consim_rollout_init(rm.as_mut_ptr().cast(), rbytes, &cfg, &rc, &mut ro) == CONSIM_STATUS_OK {
                let (k, h) = (rc.particles as usize, rc.horizon as usize);
                let pd = rc.policy_depth as usize;
                let pw = rc.policy_hidden[0] as usize;
                let np = if pd == 0 {
                    (du + 1) * uu
                } else {
                    (du + 1) * pw + (pd - 1) * (pw + 1) * pw + (pw + 1) * uu
                } + usize::from(b.u8() % 16 == 0);
                let pp = b.floats(np);
                let lo = vec![-1.0f32; uu];
                let hi: Vec<f32> = (0..uu).map(|_| b.value()).collect();
                let m0 = b.floats(du);
                let mut s0 = vec![0.0f32; du * du];
                for i in 0..du {
                    s0[i * du + i] = b.value();
                }
                // Two runs from different initial moments: the second sees a rollout after a
                // success or a failure.
                let mut last: Option<Vec<f32>> = None;
                for round in 0..2 {
                    let m0 = if round == 0 { m0.clone() } else { b.floats(du) };
                    let mut om = vec![3.0f32; (h + 1) * du];
                    let mut oc = vec![3.0f32; (h + 1) * du * du];
                    let snap = rm.clone();
                    let s = consim_rollout_run(
                        ro, bnn, pp.as_ptr(), pp.len(), lo.as_ptr(), hi.as_ptr(), uu, m0.as_ptr(),
                        m0.len(), s0.as_ptr(), s0.len(), om.as_mut_ptr(), om.len(), oc.as_mut_ptr(),
                        oc.len(),
                    );
                    let mut parts = vec![0.0f32; (h + 1) * k * du];
                    let sp = consim_rollout_particles(ro, parts.as_mut_ptr(), parts.len());
                    if s == CONSIM_STATUS_OK {
                        assert!(om.iter().chain(&oc).all(|v| v.is_finite()), "non-finite output on success");
                        assert_eq!(sp, CONSIM_STATUS_OK);
                        last = Some(parts);
                    } else {
                        assert!(om.iter().chain(&oc).all(|t| *t == 3.0), "outputs written on error");
                        assert!(rm == snap, "failed run changed the rollout ({s:?})");
                        match &last {
                            Some(p) => assert!(sp == CONSIM_STATUS_OK && *p == parts, "last run lost"),
                            None => assert_eq!(sp, CONSIM_STATUS_EMPTY),
                        }
                    }
                }
                assert_eq!(consim_rollout_deinit(ro), CONSIM_STATUS_OK);
            }
        }
        assert_eq!(consim_rng_deinit(rng), CONSIM_STATUS_OK);
        assert_eq!(consim_bnn_deinit(bnn), CONSIM_STATUS_OK);
        assert_eq!(consim_bnn_deinit(bnn), CONSIM_STATUS_INVALID_HANDLE);
    }
});

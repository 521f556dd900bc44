//! Benchmark (not a test) of one policy gradient of thesis Algorithm 3 at the anchor sizes of
//! `pilco-sim-anchors.md` section 4/5: K = 100 particles, H = 148 steps, dynamics
//! 7-200-200-10, policy 5-200-200-2, f32, one thread — a taped forward rollout, the KL cost
//! eq. 4.9 against an expert distribution and its moment gradients, the BPTT adjoint and the
//! global-norm clip (the semantics of `pytorch_baseline.py --mode policy_gradient`). Also: the
//! tape memory with and without checkpointing and the time each costs; the footprint of one
//! policy action for the embedded 5-32-32-2 policy.
//!
//! Run: `cargo bench -p consim-core --bench imitation` (add `RUSTFLAGS="-C target-cpu=native"`
//! for AVX code; the bits do not change).

use consim_core::bnn::mlp::{self, MlpShape};
use consim_core::bnn::{Bnn, BnnConfig, BnnState};
use consim_core::imitation::cost::{CostWeights, TrajectoryCost};
use consim_core::rng::Rng;
use consim_core::rollout::tape::{Tape, TapeConfig, TapeState};
use consim_core::rollout::{InputScale, Policy, Rollout, RolloutConfig, RolloutState};
use std::hint::black_box;

const D: usize = 5;
const U: usize = 2;

fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Min and median wall time and median thread CPU time of `reps` runs (after one warm-up),
/// on stderr, and a `BENCH name wall_median wall_min cpu_median cpu_min` line on stdout (ms).
/// Returns the thread CPU minimum, or the wall minimum for runs under 20 ms.
fn report(name: &str, reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    for _ in 0..reps {
        let (t0, c0) = (std::time::Instant::now(), thread_cpu_ns());
        f();
        wall.push(t0.elapsed().as_secs_f64() * 1e3);
        if let (Some(a), Some(b)) = (c0, thread_cpu_ns()) {
            cpu.push((b - a) as f64 * 1e-6);
        }
    }
    wall.sort_by(|a, b| a.total_cmp(b));
    cpu.sort_by(|a, b| a.total_cmp(b));
    let med = |v: &[f64]| v.get(v.len() / 2).copied().unwrap_or(f64::NAN);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    eprintln!(
        "{name}: wall min {:.2} ms, median {:.2} ms; thread CPU median {:.2} ms, min {:.2} ms ({reps} reps; loadavg {})",
        wall[0],
        med(&wall),
        med(&cpu),
        cpu.first().copied().unwrap_or(f64::NAN),
        load.trim()
    );
    println!(
        "BENCH {name} {:.3} {:.3} {:.3} {:.3}",
        med(&wall),
        wall[0],
        med(&cpu),
        cpu.first().copied().unwrap_or(f64::NAN)
    );
    // Thread CPU time is tick-coarse (1-4 ms): the wall minimum for short runs.
    match cpu.first() {
        Some(c) if *c >= 20.0 => *c,
        _ => wall[0],
    }
}

/// Multiply-adds of one row through every layer of `shape`.
fn layer_macs(shape: &MlpShape) -> usize {
    (0..shape.layers())
        .map(|l| {
            let (a, b) = shape.layer_dims(l);
            a * b
        })
        .sum()
}

/// The arithmetic peak without fused multiply-add, GMAC/s: the nominal clock of
/// `/proc/cpuinfo` (or `CONSIM_PEAK_GHZ`) × the f32 lanes of this build's vectors (8 with AVX,
/// 4 with the SSE2 baseline) × `CONSIM_PEAK_MACS_PER_CYCLE` vector multiply-adds per cycle
/// (default 2: AMD Zen 3 issues two vector multiplies and two vector adds per cycle, on
/// separate pipes).
fn non_fused_peak_gmacs() -> f64 {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let ghz = env("CONSIM_PEAK_GHZ").unwrap_or_else(|| {
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("cpu MHz"))
                    .and_then(|l| l.split(':').nth(1))
                    .and_then(|v| v.trim().parse::<f64>().ok())
            })
            .map_or(f64::NAN, |mhz| mhz / 1e3)
    });
    let lanes = if cfg!(target_feature = "avx") {
        8.0
    } else {
        4.0
    };
    ghz * lanes * env("CONSIM_PEAK_MACS_PER_CYCLE").unwrap_or(2.0)
}

fn main() {
    let (k, h, width) = (100usize, 148usize, 200usize);
    let reps: usize = std::env::var("CONSIM_IMITATION_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(7);
    // CONSIM_IMITATION_QUICK=1: the full-tape gradient only (no checkpointed segments, no
    // kernel widths), for side-by-side rounds (scripts/bench-imitation.sh).
    let quick = std::env::var("CONSIM_IMITATION_QUICK").is_ok_and(|v| v == "1");
    let mcfg = BnnConfig {
        batch: 100,
        max_samples: 32,
        ..BnnConfig::with_hidden(D, U, width, 2)
    };
    let mut mst = BnnState::new(mcfg, 1).unwrap();
    let mut marena = vec![0.0f32; mcfg.floats_needed()];
    let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
    // As benches/bnn.rs and pytorch_baseline.py: target std 0.05, identity input scaling.
    let params = model.params().to_vec();
    model
        .load(&params, &[0.0; D + U], &[1.0; D + U], &[0.0; D], &[0.05; D])
        .unwrap();
    let pshape = MlpShape::new(D, &[width, width], U);
    let mut pp = vec![0.0f32; pshape.param_count()];
    mlp::init_params(&pshape, &mut Rng::from_seed(2), &mut pp).unwrap();
    pp.iter_mut().for_each(|v| *v *= 0.1);
    let (lo, hi) = ([-5.0f32, -0.8], [5.0f32, 0.8]);
    let policy = Policy::new(pshape, &pp, &lo, &hi).unwrap();
    let cfg = RolloutConfig::new(&mcfg, pshape, k, h); // policy dropout 0.1, as the anchors
    let mut st = RolloutState::new(cfg).unwrap();
    let mut arena = vec![0.0f32; cfg.floats_needed()];
    let mut ro = Rollout::init(&mut st, &mut arena, 4).unwrap();
    let m0 = [0.0f32, 0.0, 1.0, 0.0, 0.5];
    let mut s0 = [0.0f32; D * D];
    for i in 0..D {
        s0[i * D + i] = 0.01;
    }
    let scale = InputScale {
        mean: &[0.0; D],
        std: &[1.0; D],
    };
    // An expert distribution: the untrained rollout's means shifted by 0.1, covariances
    // doubled (any SPD target gives the same amount of work).
    let tc = TapeConfig::new(cfg, h);
    let mut tst = TapeState::new(tc).unwrap();
    let mut tarena = vec![0.0f32; tc.floats_needed()];
    {
        let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
        ro.run_taped(&model, &policy, &scale, &m0, &s0, &mut tape)
            .unwrap();
    }
    let em: Vec<f32> = ro.means().unwrap().iter().map(|v| v + 0.1).collect();
    let ec: Vec<f32> = ro.covariances().unwrap().iter().map(|v| 2.0 * v).collect();
    let cost = TrajectoryCost::new(&em, &ec, h + 1, D, CostWeights::default()).unwrap();
    let mut work = vec![0.0f32; TrajectoryCost::work_floats(D)];
    let (mut dm, mut dc) = (vec![0.0f32; (h + 1) * D], vec![0.0f32; (h + 1) * D * D]);
    let mut grad = vec![0.0f32; pshape.param_count()];
    let mut forward_only = 0.0;
    let mut reference: Option<Vec<f32>> = None;
    let segments: &[usize] = if quick { &[h] } else { &[h, 37, 12, 1] };
    for &seg in segments {
        let tc = TapeConfig::new(cfg, seg);
        let mut tst = TapeState::new(tc).unwrap();
        let mut tarena = vec![0.0f32; tc.floats_needed()];
        let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
        eprintln!(
            "segment {seg:3}: tape {:.2} MB (+ rollout arena {:.2} MB)",
            4.0 * tc.floats_needed() as f64 / 1e6,
            4.0 * cfg.floats_needed() as f64 / 1e6
        );
        if seg == h {
            forward_only = report("rollout_forward_taped", reps, || {
                ro.run_taped(&model, &policy, &scale, &m0, &s0, &mut tape)
                    .unwrap();
            });
        }
        let t = report(&format!("policy_gradient_segment_{seg}"), reps, || {
            ro.run_taped(&model, &policy, &scale, &m0, &s0, &mut tape)
                .unwrap();
            let j = cost
                .evaluate(
                    ro.means().unwrap(),
                    ro.covariances().unwrap(),
                    Some((&mut dm, &mut dc)),
                    &mut work,
                )
                .unwrap();
            ro.backward(&model, &policy, &scale, &dm, &dc, &mut tape, &mut grad)
                .unwrap();
            // Global-norm clip to 1 (Algorithm 3).
            let n = grad.iter().map(|g| g * g).sum::<f32>().sqrt();
            if n > 1.0 {
                grad.iter_mut().for_each(|g| *g /= n);
            }
            black_box(j);
        });
        match &reference {
            None => {
                // FNV-1a of the gradient's bits: equal in every build (default, native).
                let fnv = grad.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, g| {
                    (h ^ u64::from(g.to_bits())).wrapping_mul(0x100_0000_01b3)
                });
                eprintln!("gradient bits: FNV-1a {fnv:016x}");
                reference = Some(grad.clone())
            }
            Some(r) => assert_eq!(r, &grad, "checkpointing changed the gradient"),
        }
        if seg == h {
            // The adjoint alone (cost and backward, no clip) on the tape of the last run.
            report("policy_gradient_backward_only", reps, || {
                let j = cost
                    .evaluate(
                        ro.means().unwrap(),
                        ro.covariances().unwrap(),
                        Some((&mut dm, &mut dc)),
                        &mut work,
                    )
                    .unwrap();
                ro.backward(&model, &policy, &scale, &dm, &dc, &mut tape, &mut grad)
                    .unwrap();
                black_box(j);
            });
        }
        if seg == h {
            // MACs per particle-step, from the shapes: forward = both nets; backward = the
            // policy's ∂x and ∂θ and the dynamics' ∂x (every layer: ∂x of the first layers is
            // needed, the state feeds both nets).
            let (fp, fd) = (layer_macs(&pshape), layer_macs(&mcfg.shape()));
            let (fwd, macs) = (
                (k * h) as f64 * (fp + fd) as f64,
                (k * h) as f64 * (3 * fp + 2 * fd) as f64,
            );
            let peak = non_fused_peak_gmacs();
            eprintln!(
                "gradient: {:.3} GMAC ({} + {} MAC per particle-step forward, {} backward) in {:.1} ms = {:.1} GMAC/s \
                 ({:.0} % of the taped forward's {:.1} GMAC/s; {:.0} % of the non-fused peak {:.1} GMAC/s, forward {:.0} %)",
                macs / 1e9,
                fp,
                fd,
                2 * fp + fd,
                t,
                macs / 1e6 / t,
                100.0 * (macs / t) / (fwd / forward_only),
                fwd / 1e6 / forward_only,
                100.0 * macs / 1e6 / t / peak,
                peak,
                100.0 * fwd / 1e6 / forward_only / peak,
            );
        }
    }
    if quick {
        return;
    }
    // The input-gradient kernel alone at the big layers' shape (100 rows × 200 × 200, panels
    // outside, rows inside as in `mlp`), for each panel width: the width is a per-target
    // constant of `mlp` (the bits do not depend on it), chosen from these figures.
    let (rows, n) = (100usize, 200usize);
    let mut rng = Rng::from_seed(9);
    let mut wpack = vec![0.0f32; n * n];
    rng.fill_normal(&mut wpack);
    let mut delta = vec![0.0f32; rows * n];
    rng.fill_normal(&mut delta);
    let mut out = vec![0.0f32; rows * n];
    fn panels<const C: usize>(wpack: &[f32], delta: &[f32], out: &mut [f32], n: usize) {
        for (p, panel) in wpack.chunks_exact(n * C).enumerate() {
            for (dr, or) in delta.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
                let v = consim_core::math::kernel::dot_panel::<C>(panel, dr);
                or[p * C..p * C + C].copy_from_slice(&v);
            }
        }
    }
    let kreps = 20 * reps;
    let macs = (rows * n * n) as f64;
    for (c, t) in [
        (
            4,
            report("input_gradient_panel_4", kreps, || {
                panels::<4>(&wpack, &delta, &mut out, n)
            }),
        ),
        (
            8,
            report("input_gradient_panel_8", kreps, || {
                panels::<8>(&wpack, &delta, &mut out, n)
            }),
        ),
        (
            16,
            report("input_gradient_panel_16", kreps, || {
                panels::<16>(&wpack, &delta, &mut out, n)
            }),
        ),
    ] {
        eprintln!(
            "panel width {c:2}: {:.1} GMAC/s ({:.0} % of the non-fused peak)",
            macs / 1e6 / t,
            100.0 * macs / 1e6 / t / non_fused_peak_gmacs()
        );
    }
    // The embedded policy: footprint of one action.
    let small = MlpShape::new(D, &[32, 32], U);
    eprintln!(
        "embedded policy 5-32-32-2: {} parameters = {} B, activations of one action {} B",
        small.param_count(),
        4 * small.param_count(),
        4 * small.act_total()
    );
}

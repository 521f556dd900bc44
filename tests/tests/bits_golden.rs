//! Golden bit patterns of `examples_c/bits.c`, recomputed through `consim-core` alone.
//!
//! `examples_c/bits.c` runs a fixed computation through the C API and prints one
//! `<group>.<name>[<index>] 0x<bits>` line per value; `scripts/firmware.sh` runs it on the
//! host and as Cortex-M4F / Cortex-M3 firmware under QEMU and diffs every run with the
//! committed `examples_c/bits.expected`. This test derives the same lines from the core's Rust
//! API (no C, no `extern "C"` call), so host Rust, host C and firmware C must all agree bit
//! for bit. It also checks the values for plausibility (ranges, `L Lᵀ = A`), so a golden file
//! that is self-consistent but wrong still fails.
//!
//! To add a computation: append a case to `BITS_CASES` in bits.c, the same values to
//! [`golden_lines`] here (same group, names and order), and the new lines to
//! `examples_c/bits.expected` (the actual lines are written to
//! `$CARGO_TARGET_TMPDIR/bits.actual` on every run, ready to diff or copy).

use consim::math::CONSIM_MATH_MAX_N;
use consim::rng::CONSIM_RNG_FOOTPRINT;
use consim::status::consim_status_t::{self, *};
use consim::version::CONSIM_ABI_VERSION;
use consim_core::bnn::{Bnn, BnnConfig, BnnState, Dataset, DatasetLayout, MlpShape};
use consim_core::error::ensure_finite;
use consim_core::math::{kernel, linalg, special};
use consim_core::rng::{Rng, StreamId};
use consim_core::rollout::{Policy, Rollout, RolloutConfig, RolloutState};
use consim_tests::workspace_root;

/// `BITS_SEED` of bits.c.
const SEED: u64 = 0x5EED_C0DE_2026_0001;
/// `BITS_INPUT_STREAM` of bits.c.
const INPUT_STREAM: u32 = 40;

/// The value lines, in bits.c's format and order.
#[derive(Default)]
struct Lines(Vec<String>);

impl Lines {
    fn u32(&mut self, group: &str, name: &str, index: Option<usize>, bits: u32) {
        self.0.push(match index {
            Some(i) => format!("{group}.{name}[{i}] 0x{bits:08x}"),
            None => format!("{group}.{name} 0x{bits:08x}"),
        });
    }
    fn f32(&mut self, group: &str, name: &str, index: Option<usize>, v: f32) {
        self.u32(group, name, index, v.to_bits());
    }
    fn f32s(&mut self, group: &str, name: &str, v: &[f32]) {
        for (i, x) in v.iter().enumerate() {
            self.f32(group, name, Some(i), *x);
        }
    }
    fn status(&mut self, group: &str, name: &str, s: consim_status_t) {
        self.u32(group, name, None, s as i32 as u32);
    }
}

/// bits.c `dyadic`: k / scale with k uniform in [-half, half] (exact in binary32).
fn dyadic(r: &mut Rng, half: u32, scale: f32) -> f32 {
    ((r.next_u32() % (2 * half + 1)) as i32 - half as i32) as f32 / scale
}

fn case_abi(o: &mut Lines, g: &str) {
    o.u32(g, "abi_version", None, CONSIM_ABI_VERSION);
    o.u32(g, "status_size", None, size_of::<consim_status_t>() as u32);
    o.u32(g, "rng_footprint", None, CONSIM_RNG_FOOTPRINT as u32);
    o.u32(g, "rng_footprint_macro", None, CONSIM_RNG_FOOTPRINT as u32);
}

fn case_rng(o: &mut Lines, g: &str, stream: u32) {
    let mut r = Rng::stream(SEED, StreamId(stream));
    for i in 0..8 {
        o.u32(g, "u32", Some(i), r.next_u32());
    }
    let uniform: Vec<f32> = (0..8).map(|_| r.uniform()).collect();
    assert!(uniform.iter().all(|u| (0.0..1.0).contains(u)));
    o.f32s(g, "uniform", &uniform);
    let mut normal = [0.0f32; 9];
    r.fill_normal(&mut normal);
    assert!(normal.iter().all(|z| z.is_finite() && z.abs() < 8.0));
    o.f32s(g, "normal", &normal);
    for (dim, name) in [(1, "ball1"), (2, "ball2"), (3, "ball3"), (8, "ball8")] {
        let mut w = vec![0.0f32; dim];
        r.unit_ball(&mut w).expect("dim > 0");
        let norm: f64 = w.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
        assert!(norm <= 1.0 + 1e-6, "{g}.{name}: |w| = {norm}");
        o.f32s(g, name, &w);
    }
}

/// bits.c's `case_normals`: 4096 normals of `stream`, FNV-1a of their bits, min and max
/// (checked against a direct scan here, and the sample against N(0, 1) loosely: mean and
/// variance within 5 standard errors).
fn case_normals(o: &mut Lines, g: &str, stream: u32) {
    let mut r = Rng::stream(SEED, StreamId(stream));
    let mut z = vec![0.0f32; 4096];
    r.fill_normal(&mut z);
    let hash = z.iter().fold(2_166_136_261u32, |h, x| {
        (h ^ x.to_bits()).wrapping_mul(16_777_619)
    });
    let (lo, hi) = z
        .iter()
        .fold((0.0f32, 0.0f32), |(l, h), &x| (l.min(x), h.max(x)));
    let n = z.len() as f64;
    let mean = z.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
    let var = z
        .iter()
        .map(|&x| (f64::from(x) - mean).powi(2))
        .sum::<f64>()
        / n;
    assert!(mean.abs() < 5.0 / n.sqrt() && (var - 1.0).abs() < 5.0 * (2.0 / n).sqrt());
    o.u32(g, "fnv1a", None, hash);
    o.f32(g, "min", None, lo);
    o.f32(g, "max", None, hi);
}

fn case_dot(o: &mut Lines, g: &str) {
    let mut r = Rng::stream(SEED, StreamId(INPUT_STREAM));
    let mut a = [0.0f32; 100];
    let mut b = [0.0f32; 100];
    for i in 0..37 {
        a[i] = dyadic(&mut r, 1000, 64.0);
        b[i] = dyadic(&mut r, 1000, 64.0);
    }
    let d = kernel::dot(&a[..37], &b[..37]);
    // Dyadic inputs: every product and partial sum is exact, so any order gives this.
    let exact: f64 = (0..37).map(|i| f64::from(a[i]) * f64::from(b[i])).sum();
    assert_eq!(f64::from(d), exact);
    o.f32(g, "dyadic37", None, d);
    a[..37].iter_mut().for_each(|v| *v = r.uniform());
    b[..37].iter_mut().for_each(|v| *v = r.uniform());
    o.f32(g, "uniform37", None, kernel::dot(&a[..37], &b[..37]));
    r.fill_normal(&mut a);
    r.fill_normal(&mut b);
    for (len, name) in [
        (1, "normal1"),
        (7, "normal7"),
        (8, "normal8"),
        (9, "normal9"),
        (100, "normal100"),
    ] {
        let d = kernel::dot(&a[..len], &b[..len]);
        let reference: f64 = (0..len).map(|i| f64::from(a[i]) * f64::from(b[i])).sum();
        assert!((f64::from(d) - reference).abs() <= 1e-5 * (1.0 + reference.abs()));
        o.f32(g, name, None, d);
    }
}

fn case_logsumexp(o: &mut Lines, g: &str) {
    let mut r = Rng::stream(SEED, StreamId(INPUT_STREAM + 1));
    let mut x = [0.0f32; 21];
    r.fill_normal(&mut x);
    let lse = |x: &[f32]| {
        let v = special::logsumexp(x);
        let m = x
            .iter()
            .fold(f64::NEG_INFINITY, |m, v| m.max(f64::from(*v)));
        if m.is_finite() {
            let reference = m + x
                .iter()
                .map(|v| (f64::from(*v) - m).exp())
                .sum::<f64>()
                .ln();
            assert!((f64::from(v) - reference).abs() <= 1e-5 * (1.0 + reference.abs()));
        }
        v
    };
    o.f32(g, "normal21", None, lse(&x));
    for v in x.iter_mut().take(13) {
        *v = dyadic(&mut r, 1000, 8.0);
    }
    o.f32(g, "wide13", None, lse(&x[..13]));
    x[0] = f32::NEG_INFINITY;
    x[1] = 1.5;
    x[2] = f32::NEG_INFINITY;
    o.f32(g, "neginf3", None, lse(&x[..3]));
    x[1] = f32::NEG_INFINITY;
    let all = lse(&x[..3]);
    assert_eq!(all, f32::NEG_INFINITY);
    o.f32(g, "allneginf3", None, all);
}

/// bits.c `spd_matrix`: A = B Bᵀ + n I with B entries k/8, |k| <= 8.
fn spd_matrix(r: &mut Rng, n: usize) -> Vec<f32> {
    let bm: Vec<f32> = (0..n * n).map(|_| dyadic(r, 8, 8.0)).collect();
    let mut a = vec![0.0f32; n * n];
    for i in 0..n {
        for j in 0..n {
            let mut s = if i == j { n as f32 } else { 0.0 };
            for k in 0..n {
                s += bm[i * n + k] * bm[j * n + k];
            }
            a[i * n + j] = s;
        }
    }
    a
}

/// Checks `L Lᵀ = A` and returns `(L, ln|A|)` from the core.
fn factor(a: &[f32], n: usize) -> (Vec<f32>, f32) {
    let mut l = vec![0.0f32; n * n];
    linalg::cholesky(a, n, &mut l).expect("A is SPD");
    for i in 0..n {
        for j in 0..n {
            let llt: f64 = (0..n)
                .map(|k| f64::from(l[i * n + k]) * f64::from(l[j * n + k]))
                .sum();
            let aij = f64::from(a[i * n + j]);
            assert!(
                (llt - aij).abs() <= 1e-4 * (1.0 + aij.abs()),
                "LLᵀ[{i},{j}]"
            );
        }
    }
    let log_det = linalg::log_det_cholesky(&l, n).expect("square");
    let reference: f64 = 2.0 * (0..n).map(|i| f64::from(l[i * n + i]).ln()).sum::<f64>();
    assert!((f64::from(log_det) - reference).abs() <= 1e-5 * (1.0 + reference.abs()));
    (l, log_det)
}

fn case_cholesky(o: &mut Lines, g: &str) {
    let mut r = Rng::stream(SEED, StreamId(INPUT_STREAM + 2));
    let a6 = spd_matrix(&mut r, 6);
    let (l6, ld6) = factor(&a6, 6);
    o.f32s(g, "l6", &l6);
    o.f32(g, "logdet6", None, ld6);
    let n = CONSIM_MATH_MAX_N;
    let a16 = spd_matrix(&mut r, n);
    let (l16, ld16) = factor(&a16, n);
    for i in 0..n {
        o.f32(g, "l16diag", Some(i), l16[i * n + i]);
    }
    o.f32(g, "l16last", None, l16[n * n - 1]);
    o.f32(g, "logdet16", None, ld16);
}

fn case_status(o: &mut Lines, g: &str) {
    let mut v = [1.0f32, 2.0, 3.0, 4.0];
    o.status(g, "dot_len0", CONSIM_STATUS_EMPTY);
    o.status(g, "dot_null", CONSIM_STATUS_NULL_POINTER);
    v[2] = f32::NAN;
    let non_finite = ensure_finite(&v).expect_err("NaN input");
    o.status(g, "dot_nan", non_finite.into());
    o.status(g, "lse_nan", CONSIM_STATUS_NON_FINITE);
    let mut l = [0.0f32; 4];
    let indefinite = linalg::cholesky(&[1.0, 2.0, 2.0, 1.0], 2, &mut l).expect_err("indefinite");
    o.status(g, "chol_indefinite", indefinite.into());
    o.status(g, "chol_n17", CONSIM_STATUS_CAPACITY_EXCEEDED);
    o.status(g, "rng_stream256", CONSIM_STATUS_INVALID_ARGUMENT);
    o.status(g, "rng_misaligned", CONSIM_STATUS_MISALIGNED);
    o.status(g, "rng_too_small", CONSIM_STATUS_BUFFER_TOO_SMALL);
    o.status(g, "rng_after_deinit", CONSIM_STATUS_INVALID_HANDLE);
    o.status(g, "rng_double_deinit", CONSIM_STATUS_INVALID_HANDLE);
    o.f32(g, "out_untouched", None, 0.0);
}

/// bits.c `case_bnn`: D = 3, U = 1, dynamics 4-8-8-6, 16 exact transitions, 5 Adam steps, one
/// 4-sample prediction, a K = 5, H = 3 rollout under a fixed 3-4-1 policy; through the core
/// (`Bnn`, `Dataset`, `Rollout`) exactly as `ffi/src/bnn.rs` calls it.
fn case_bnn(o: &mut Lines, g: &str) {
    const D: usize = 3;
    const N: usize = 16;
    const K: usize = 5;
    const H: usize = 3;
    let mcfg = BnnConfig {
        batch: 8,
        max_samples: 4,
        learning_rate: 0.007_812_5,
        ..BnnConfig::with_hidden(D, 1, 8, 2)
    };
    let layout = DatasetLayout {
        state_dim: D,
        action_dim: 1,
        capacity: N,
    };
    // The handle's footprint: 320 header bytes + 4 bytes per arena float, rounded to 8.
    let fp = |floats: usize| (320 + 4 * floats).div_ceil(8) * 8;
    o.u32(
        g,
        "footprint",
        None,
        fp(mcfg.floats_needed() + layout.floats_needed()) as u32,
    );
    let (mut x, mut u, mut xn) = ([0.0f32; N * D], [0.0f32; N], [0.0f32; N * D]);
    for i in 0..N {
        u[i] = (((i * 7) % 5) as i32 - 2) as f32 / 4.0;
        for j in 0..D {
            x[i * D + j] = (((i * 3 + j * 5) % 9) as i32 - 4) as f32 / 8.0;
            xn[i * D + j] = x[i * D + j] + (((i + 2 * j) % 5) as i32 - 2) as f32 / 16.0;
        }
    }
    let pshape = MlpShape::new(D, &[4], 1);
    let pp: Vec<f32> = (0..pshape.param_count())
        .map(|i| (((i * 5) % 9) as i32 - 4) as f32 / 16.0)
        .collect();
    assert_eq!(pp.len(), (D + 1) * 4 + 5);
    let mut st = BnnState::new(mcfg, SEED).unwrap();
    let mut arena = vec![0.0f32; mcfg.floats_needed()];
    let mut model = Bnn::init(&mut st, &mut arena).unwrap();
    let mut buf = vec![0.0f32; layout.floats_needed()];
    let mut data = Dataset::new(layout, &mut buf).unwrap();
    data.extend_transitions(&x, &u, &xn).unwrap();
    let loss = model.train(&data, 5).unwrap();
    assert!(loss.is_finite());
    o.f32(g, "loss", None, loss);
    let mut rng = Rng::stream(SEED, StreamId(INPUT_STREAM + 3));
    let (mut mean, mut var) = ([0.0f32; D], [0.0f32; D]);
    model
        .predict(
            &[0.5, 0.25, -0.25],
            &[0.5],
            4,
            &mut rng,
            &mut mean,
            &mut var,
        )
        .unwrap();
    // Plausible: the data's state changes are within ±1/8, variances positive.
    assert!(mean.iter().all(|m| m.abs() < 1.0) && var.iter().all(|v| *v > 0.0));
    o.f32s(g, "pred_mean", &mean);
    o.f32s(g, "pred_var", &var);
    let rcfg = RolloutConfig {
        policy_dropout: 0.125,
        jitter: 1.0 / 1_048_576.0, // 2^-20
        jitter_tries: 6,
        ..RolloutConfig::new(&mcfg, pshape, K, H)
    };
    o.u32(
        g,
        "rollout_footprint",
        None,
        fp(rcfg.floats_needed()) as u32,
    );
    let policy = Policy::new(pshape, &pp, &[-1.0], &[1.0]).unwrap();
    let mut rst = RolloutState::new(rcfg).unwrap();
    let mut rarena = vec![0.0f32; rcfg.floats_needed()];
    let mut ro = Rollout::init(&mut rst, &mut rarena, SEED + 1).unwrap();
    let m0 = [0.25f32, -0.5, 0.125];
    let s0 = [0.015625f32, 0.0, 0.0, 0.0, 0.015625, 0.0, 0.0, 0.0, 0.03125];
    ro.run(&model, &policy, &m0, &s0).unwrap();
    let means = ro.means().unwrap();
    // Step 0 has exactly the requested moments (whitened resampling normals).
    for (a, b) in means[..D].iter().zip(&m0) {
        assert!((a - b).abs() < 1e-5);
    }
    o.f32s(g, "ro_means", means);
    o.f32s(g, "ro_covs", ro.covariances().unwrap());
}

/// The learner of bits.c's `learner` case: dim 5, 16 samples, 16 answers (so that folding
/// happens), 8-step trajectories, every-segment method (`consim_learner_config_default` of
/// method 1, scenario 0, with these edits).
fn learner_config() -> consim_core::learn::LearnerConfig {
    use consim_core::segment::{Attribute, Criterion, PairMode, SegmentConfig};
    let seg = SegmentConfig {
        criterion: Criterion::none()
            .with(Attribute::Speed, 1.0)
            .with(Attribute::Heading, 0.1),
        min_length: 3,
        max_segments: Some(8),
        mode: PairMode::Joint,
    };
    let mut c = consim_core::learn::LearnerConfig::experiment(
        consim_core::learn::Method::Every,
        seg,
        0.1,
        5,
    );
    c.posterior = consim_core::reward::PosteriorConfig::particles(5, 16, 16);
    c.max_steps = 8;
    c.max_candidates = 2;
    c.synthesis.horizon = 0;
    c.seed = 11;
    c
}

/// The pair of query `q` of the learner case (exact dyadic values, as bits.c's
/// `learner_pair`): 8 steps, A turns by q/8 rad on steps 3..6, features (t·5 + f + q) mod 9,
/// minus 4, over 16; B straight with features (t + 2f + q) mod 7, minus 3, over 16.
fn learner_pair(q: u32) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let (mut s, mut u, mut f) = (vec![], vec![], vec![]);
    for k in 0..2u32 {
        for t in 0..8u32 {
            let h = if k == 0 && (3..6).contains(&t) {
                (q % 4) as f32 / 8.0
            } else {
                0.0
            };
            s.extend([t as f32, 0.0, h, 8.0]);
            u.extend([0.0, 0.0]);
            for j in 0..5u32 {
                let v = if k == 0 {
                    ((t * 5 + j + q) % 9) as f32 - 4.0
                } else {
                    ((t + 2 * j + q) % 7) as f32 - 3.0
                };
                f.push(v / 16.0);
            }
        }
    }
    (s, u, f)
}

fn learner_open(l: &mut consim_core::learn::Learner<'_>, q: u32) {
    let (s, u, f) = learner_pair(q);
    let rows: Vec<[f32; 4]> = s.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    let t = |k: usize| {
        consim_core::features::TrajectoryView::from_features(
            &rows[k * 8..(k + 1) * 8],
            &u[k * 16..(k + 1) * 16],
            &f[k * 40..(k + 1) * 40],
            5,
        )
        .unwrap()
    };
    l.next_query_from_pair(&t(0), &t(1)).unwrap();
}

/// Answers of the learner case: question i of query q gets +1 if (i + q) is even.
fn learner_answers(n: usize, q: u32) -> Vec<consim_core::reward::Answer> {
    use consim_core::reward::Answer;
    (0..n)
        .map(|i| {
            if (i as u32 + q).is_multiple_of(2) {
                Answer::PreferA
            } else {
                Answer::PreferB
            }
        })
        .collect()
}

/// The state saved on the host that bits.c restores (examples_c/learner_saved.h): 20
/// answered queries (past the 16-answer store: folded), then query 20 open.
fn learner_saved() -> Vec<u8> {
    let c = learner_config();
    let mut rows = vec![[0.0f32; 4]; c.rows_needed()];
    let mut words = vec![0u32; consim_core::learn::Learner::words_for(&c)];
    let mut l = consim_core::learn::Learner::new(c, &mut rows, &mut words).unwrap();
    for q in 0..20 {
        learner_open(&mut l, q);
        let a = learner_answers(l.questions(), q);
        l.answer(&a).unwrap();
    }
    assert!(l.state().folded() > 0);
    learner_open(&mut l, 20);
    let mut b = vec![0u8; l.save_len()];
    l.save(&mut b).unwrap();
    b
}

/// bits.c `case_learner`: restores the host-saved learner, records its open query (questions,
/// information), answers it, opens and answers query 21, and records the mean, the goodness
/// against (1, −1, 1, −1, 1)/2 and the save length.
fn case_learner(o: &mut Lines, g: &str) {
    let c = learner_config();
    let mut rows = vec![[0.0f32; 4]; c.rows_needed()];
    let mut words = vec![0u32; consim_core::learn::Learner::words_for(&c)];
    let mut l = consim_core::learn::Learner::new(c, &mut rows, &mut words).unwrap();
    l.restore(&learner_saved()).unwrap();
    o.u32(g, "questions", None, l.questions() as u32);
    o.f32(g, "information", None, l.information().unwrap());
    let a = learner_answers(l.questions(), 20);
    l.answer(&a).unwrap();
    learner_open(&mut l, 21);
    o.u32(g, "questions21", None, l.questions() as u32);
    let a = learner_answers(l.questions(), 21);
    l.answer(&a).unwrap();
    let mut mean = [0.0f32; 5];
    l.mean(&mut mean).unwrap();
    o.f32s(g, "mean", &mean);
    let w = [0.5f32, -0.5, 0.5, -0.5, 0.5];
    o.f32(g, "goodness", None, l.goodness(&w).unwrap());
    o.u32(g, "save_len", None, l.save_len() as u32);
}

/// examples_c/learner_saved.h: the bytes of [`learner_saved`] as a C array.
fn learner_saved_header() -> String {
    let b = learner_saved();
    let mut s = String::from(
        "/* Generated by tests/tests/bits_golden.rs (regenerate: CONSIM_BLESS=1 cargo test\n * -p consim-tests --test bits_golden): a consim_learner_t saved on the host, restored by\n * bits.c on every target (case `learner`). Do not edit by hand. */\n",
    );
    s += &format!("#define LEARNER_SAVED_LEN {}u\nstatic const unsigned char LEARNER_SAVED[LEARNER_SAVED_LEN] = {{\n", b.len());
    for chunk in b.chunks(16) {
        s += "   ";
        for v in chunk {
            s += &format!(" 0x{v:02x},");
        }
        s += "\n";
    }
    s += "};\n";
    s
}

#[test]
fn committed_learner_save_matches_the_core() {
    let path = workspace_root().join("examples_c/learner_saved.h");
    let want = learner_saved_header();
    if std::env::var_os("CONSIM_BLESS").is_some() {
        std::fs::write(&path, &want).expect("write learner_saved.h");
    }
    let got = std::fs::read_to_string(&path).expect("examples_c/learner_saved.h");
    assert!(
        got == want,
        "examples_c/learner_saved.h drifted: CONSIM_BLESS=1 regenerates it"
    );
}

/// bits.c `case_policy`: the 5-32-32-2 policy with seed 7 (weights from the imitation stream,
/// identity input scaling), bounds [−0.5, 0.5] × [−3, 2], actions for four dyadic states,
/// the saved length and the saved blob's CRC word, through the core as `ffi/src/policy.rs`
/// calls it.
fn case_policy(o: &mut Lines, g: &str) {
    use consim_core::imitation::saved;
    use consim_core::rollout::{InputScale, Policy};
    let shape = MlpShape::new(5, &[32, 32], 2);
    let mut p = vec![0.0; shape.param_count()];
    consim_core::bnn::mlp::init_params(&shape, &mut Rng::stream(7, StreamId::IMITATION), &mut p)
        .unwrap();
    let (lo, hi) = ([-0.5f32, -3.0], [0.5f32, 2.0]);
    let pol = Policy::new(shape, &p, &lo, &hi).unwrap();
    let mut acts = vec![0.0; shape.act_total()];
    let mut u = vec![0.0f32; 8];
    for k in 0..4 {
        let kf = k as f32;
        let x = [
            kf * 0.25 - 0.5,
            1.5 - kf * 0.125,
            kf * 0.0625,
            1.0 + 0.5 * kf,
            -0.5,
        ];
        // The ffi scales (x − 0)/1 first: the same bits.
        let s: Vec<f32> = x.iter().map(|v| (v - 0.0) / 1.0).collect();
        pol.act(&s, 1, None, &mut acts, &mut u[2 * k..2 * k + 2])
            .unwrap();
    }
    let (m, sd) = ([0.0f32; 5], [1.0f32; 5]);
    let mut b = vec![0u8; saved::saved_len(&shape)];
    let n = saved::save(&pol, &InputScale { mean: &m, std: &sd }, &mut b).unwrap();
    o.f32s(g, "actions", &u);
    o.u32(g, "save_len", None, n as u32);
    o.u32(
        g,
        "crc",
        None,
        u32::from_le_bytes(b[n - 4..].try_into().unwrap()),
    );
}

/// All value lines of bits.c, in `BITS_CASES` order.
fn golden_lines() -> Vec<String> {
    let mut o = Lines::default();
    case_abi(&mut o, "abi");
    for (g, s) in [("rng0", 0), ("rng3", 3), ("rng32", 32), ("rng255", 255)] {
        case_rng(&mut o, g, s);
    }
    case_dot(&mut o, "dot");
    case_logsumexp(&mut o, "lse");
    case_cholesky(&mut o, "chol");
    case_status(&mut o, "status");
    case_bnn(&mut o, "bnn");
    case_learner(&mut o, "learner");
    case_normals(&mut o, "normals", 41);
    case_policy(&mut o, "policy");
    o.0
}

#[test]
fn core_reproduces_the_c_golden_bits() {
    let actual = golden_lines();
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bits.actual");
    std::fs::write(&out, actual.join("\n") + "\n").expect("write bits.actual");

    let path = workspace_root().join("examples_c/bits.expected");
    let text = std::fs::read_to_string(&path).expect("examples_c/bits.expected");
    let expected: Vec<&str> = text
        .lines()
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    let diffs: Vec<String> = actual
        .iter()
        .map(String::as_str)
        .zip(expected.iter().copied())
        .enumerate()
        .filter(|(_, (a, e))| a != e)
        .take(10)
        .map(|(i, (a, e))| format!("line {}: core `{a}` vs golden `{e}`", i + 1))
        .collect();
    assert!(
        diffs.is_empty() && actual.len() == expected.len(),
        "core and {} disagree ({} vs {} lines; actual in {}):\n{}",
        path.display(),
        actual.len(),
        expected.len(),
        out.display(),
        diffs.join("\n")
    );
}

#[test]
fn golden_streams_differ_and_are_reproducible() {
    // The golden file would be meaningless if the named streams coincided.
    let first = |s| Rng::stream(SEED, StreamId(s)).next_u32();
    let firsts = [
        first(0),
        first(3),
        first(32),
        first(255),
        first(INPUT_STREAM),
    ];
    for i in 0..firsts.len() {
        for j in i + 1..firsts.len() {
            assert_ne!(firsts[i], firsts[j]);
        }
    }
    assert_eq!(golden_lines(), golden_lines());
}

//! APReL's synthetic task family (issue 20), shared by the `query_types` and `batch_types`
//! examples: `N = 40` candidate trajectories with standard-normal `D = 5`-dimensional
//! features and a hidden unit `w_true` (standard normal, normalised), both from stream 90 of
//! the seed; the simulated user answers from stream 91; the learner is the particle
//! posterior with `M = 512` particles.

use consim_core::reward::{Posterior, PosteriorConfig};
use consim_core::rng::{Rng, StreamId};

/// Feature dimension.
pub const D: usize = 5;
/// Candidates.
pub const N: usize = 40;
/// Posterior particles.
pub const M: usize = 512;

/// One task: the candidates' features (row-major `N × D`), `w_true`, the user's stream and
/// the posterior's configuration (evidence capacity 256).
pub struct Task {
    pub feats: Vec<f32>,
    pub w: Vec<f32>,
    pub user: Rng,
    pub cfg: PosteriorConfig,
}

impl Task {
    pub fn new(seed: u64) -> Task {
        let mut r = Rng::stream(seed, StreamId(90));
        let feats: Vec<f32> = (0..N * D).map(|_| r.normal()).collect();
        let mut w: Vec<f32> = (0..D).map(|_| r.normal()).collect();
        let n = w.iter().map(|v| v * v).sum::<f32>().sqrt();
        w.iter_mut().for_each(|v| *v /= n);
        Task {
            feats,
            w,
            user: Rng::stream(seed, StreamId(91)),
            cfg: PosteriorConfig::particles(D, M, 256),
        }
    }

    /// The task of `seed` and a fresh posterior over `arena` (resized to
    /// `cfg.floats_needed()` floats) seeded by `seed`.
    pub fn start(seed: u64, arena: &mut Vec<f32>) -> (Task, Posterior<'_>) {
        let t = Task::new(seed);
        arena.resize(t.cfg.floats_needed(), 0.0);
        let p = Posterior::new(t.cfg, arena, seed).unwrap();
        (t, p)
    }
}

/// Mean and standard error of `v`.
pub fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// `mean ± se` with `digits` decimals as docs/results.md writes it: a typographic minus, and
/// with `signed` an explicit `+` on non-negative means (a paired difference).
pub fn pm(mean: f64, se: f64, digits: usize, signed: bool) -> String {
    let m = if signed {
        format!("{mean:+.digits$}")
    } else {
        format!("{mean:.digits$}")
    };
    format!("{} ± {se:.digits$}", m.replace('-', "−"))
}

/// Prints `text` (a markdown table) and, with `--tables DIR` on the command line, writes it to
/// `DIR/name` too: the fragment `scripts/results.sh` splices into docs/results.md.
pub fn emit_table(name: &str, text: &str) {
    print!("{text}");
    let args: Vec<String> = std::env::args().collect();
    if let Some(dir) = args
        .iter()
        .position(|a| a == "--tables")
        .and_then(|i| args.get(i + 1))
    {
        let f = std::path::Path::new(dir).join(name);
        std::fs::write(&f, text).unwrap_or_else(|e| panic!("write {}: {e}", f.display()));
    }
}

/// Command-line argument `i` parsed as `T`, or `default`.
pub fn arg<T: std::str::FromStr>(i: usize, default: T) -> T {
    std::env::args()
        .nth(i)
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

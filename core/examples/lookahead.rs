//! Beyond the greedy query choice (issue 17, item 7), on APReL's synthetic task family (Bıyık
//! et al., "APReL: A Library for Active Preference-based Reward Learning Algorithms", 2022):
//! per task N = 40 candidate trajectories with standard-normal 5-D features `x_i`, a hidden
//! unit-norm `w_true`, a softmax (noisy-rational) user with β = 1 answering "i over j" with
//! probability σ(β w_true·(x_i − x_j)) (thesis eq. 5.7), a uniform unit-ball prior, and the
//! query chosen among the 780 pairs. Three choices, each run on the same tasks, prior samples
//! and user random numbers:
//! - *random*: a uniformly drawn pair;
//! - *greedy*: the pair of largest information gain I(a; w) = H(a) − E_w H(a | w) (thesis
//!   section 5.3, eq. 5.10), the choice of the thesis and of APReL;
//! - *look-ahead*: two-step, non-myopic: among the [`WIDTH`] pairs of largest information gain,
//!   the pair q₁ maximising I(a₁; w) + Σ_{a₁} P(a₁) max_{q₂} I(a₂; w | a₁) — the expected
//!   information of the next two answers, I(a₁, a₂; w), with the second query chosen after
//!   seeing a₁.
//!
//! The posterior is exact importance weighting of [`M`] fixed prior samples (log weights =
//! sum of log-likelihoods), so both choices see the same posterior; alignment is
//! cos(E[w], w_true), E[w] the weighted mean. Host-only (std, f64).
//!
//! ```text
//! cargo run --release -p consim-core --example lookahead -- [--seeds N] [--answers N] [--out FILE]
//! ```
//! Prints (and with `--out` writes) a markdown table: alignment per answer count, mean ± s.e.
//! over tasks, answers to alignment ≥ 0.84 and the paired difference look-ahead − greedy.
use consim_core::rng::{Rng, StreamId};
use std::fmt::Write as _;

/// Candidates per task.
const N: usize = 40;
/// Feature dimension.
const D: usize = 5;
/// Prior samples of the importance-weighted posterior.
const M: usize = 2000;
/// First queries considered by the look-ahead (the largest information gains).
const WIDTH: usize = 10;
/// Rationality β of the user and the learner.
const BETA: f64 = 1.0;
/// Alignment target (APReL's greedy curve reaches it after about 15 answers).
const TARGET: f64 = 0.84;

#[derive(Clone, Copy, PartialEq)]
enum Choice {
    Random,
    Greedy,
    LookAhead,
}

const CHOICES: [(Choice, &str); 3] = [
    (Choice::Random, "random"),
    (Choice::Greedy, "greedy"),
    (Choice::LookAhead, "look-ahead"),
];

/// Binary entropy (nats).
fn h(p: f64) -> f64 {
    let q = 1.0 - p;
    let a = if p > 0.0 { -p * p.ln() } else { 0.0 };
    let b = if q > 0.0 { -q * q.ln() } else { 0.0 };
    a + b
}

/// One task: candidates, prior samples, and per pair and sample σ(β w_m·ψ) and its entropy.
struct Task {
    w_true: [f64; D],
    samples: Vec<[f64; D]>,
    pairs: Vec<(usize, usize)>,
    /// `[pair][sample]`: P(answer "first") under sample m.
    p: Vec<Vec<f64>>,
    /// `[pair][sample]`: h(p).
    hp: Vec<Vec<f64>>,
    /// `[pair]`: w_true·ψ.
    u_true: Vec<f64>,
}

fn task(seed: u64) -> Task {
    let mut rng = Rng::stream(seed, StreamId(60));
    let mut x = [[0.0f64; D]; N];
    for row in x.iter_mut() {
        for v in row.iter_mut() {
            *v = f64::from(rng.normal());
        }
    }
    let mut w_true = [0.0f64; D];
    for v in w_true.iter_mut() {
        *v = f64::from(rng.normal());
    }
    let n = w_true.iter().map(|v| v * v).sum::<f64>().sqrt();
    w_true.iter_mut().for_each(|v| *v /= n);
    let mut prior = Rng::stream(seed, StreamId(61));
    let samples: Vec<[f64; D]> = (0..M)
        .map(|_| {
            let mut w = [0.0f32; D];
            prior.unit_ball(&mut w).expect("5-D unit ball");
            w.map(f64::from)
        })
        .collect();
    let pairs: Vec<(usize, usize)> = (0..N)
        .flat_map(|i| (i + 1..N).map(move |j| (i, j)))
        .collect();
    let dot = |w: &[f64; D], i: usize, j: usize| -> f64 {
        (0..D).map(|d| w[d] * (x[i][d] - x[j][d])).sum()
    };
    let p: Vec<Vec<f64>> = pairs
        .iter()
        .map(|&(i, j)| {
            samples
                .iter()
                .map(|w| 1.0 / (1.0 + (-BETA * dot(w, i, j)).exp()))
                .collect()
        })
        .collect();
    let hp = p
        .iter()
        .map(|r| r.iter().map(|&v| h(v)).collect())
        .collect();
    let u_true = pairs.iter().map(|&(i, j)| dot(&w_true, i, j)).collect();
    Task {
        w_true,
        samples,
        pairs,
        p,
        hp,
        u_true,
    }
}

/// Information gain of pair `q` under normalised weights `om` (eq. 5.10).
fn gain(t: &Task, q: usize, om: &[f64]) -> f64 {
    let (mut pa, mut eh) = (0.0, 0.0);
    for ((o, p), hp) in om.iter().zip(&t.p[q]).zip(&t.hp[q]) {
        pa += o * p;
        eh += o * hp;
    }
    h(pa) - eh
}

fn normalise(logw: &[f64]) -> Vec<f64> {
    let mx = logw.iter().cloned().fold(f64::MIN, f64::max);
    let e: Vec<f64> = logw.iter().map(|l| (l - mx).exp()).collect();
    let s: f64 = e.iter().sum();
    e.into_iter().map(|v| v / s).collect()
}

fn alignment(t: &Task, om: &[f64]) -> f64 {
    let mut m = [0.0f64; D];
    for (o, w) in om.iter().zip(&t.samples) {
        for d in 0..D {
            m[d] += o * w[d];
        }
    }
    let n = m.iter().map(|v| v * v).sum::<f64>().sqrt();
    if n == 0.0 {
        return 0.0;
    }
    (0..D).map(|d| m[d] * t.w_true[d]).sum::<f64>() / n
}

/// The query of `choice` under weights `om`.
fn choose(t: &Task, choice: Choice, om: &[f64], rng: &mut Rng) -> usize {
    let gains: Vec<f64> = (0..t.pairs.len()).map(|q| gain(t, q, om)).collect();
    let best = |g: &[f64]| {
        g.iter().enumerate().fold(
            (0usize, f64::MIN),
            |b, (q, &v)| if v > b.1 { (q, v) } else { b },
        )
    };
    match choice {
        Choice::Random => rng.below(t.pairs.len() as u32) as usize,
        Choice::Greedy => best(&gains).0,
        Choice::LookAhead => {
            let mut order: Vec<usize> = (0..t.pairs.len()).collect();
            order.sort_by(|&a, &b| gains[b].total_cmp(&gains[a]));
            let mut top = (order[0], f64::MIN);
            for &q1 in order.iter().take(WIDTH) {
                let pa: f64 = om.iter().zip(&t.p[q1]).map(|(o, p)| o * p).sum();
                let mut value = gains[q1];
                for (first, prob) in [(true, pa), (false, 1.0 - pa)] {
                    if prob <= 0.0 {
                        continue;
                    }
                    let om2: Vec<f64> = om
                        .iter()
                        .zip(&t.p[q1])
                        .map(|(o, p)| o * if first { *p } else { 1.0 - p } / prob)
                        .collect();
                    let g2: Vec<f64> = (0..t.pairs.len()).map(|q| gain(t, q, &om2)).collect();
                    value += prob * best(&g2).1;
                }
                if value > top.1 {
                    top = (q1, value);
                }
            }
            top.0
        }
    }
}

/// Alignment after 0..=`answers` answers of one task with one choice rule.
fn run(t: &Task, seed: u64, choice: Choice, answers: usize) -> Vec<f64> {
    let mut logw = vec![0.0f64; M];
    let mut user = Rng::stream(seed, StreamId(62));
    let mut pick = Rng::stream(seed, StreamId(63));
    let mut out = vec![alignment(t, &normalise(&logw))];
    for _ in 0..answers {
        let om = normalise(&logw);
        let q = choose(t, choice, &om, &mut pick);
        let p_true = 1.0 / (1.0 + (-BETA * t.u_true[q]).exp());
        let first = f64::from(user.uniform()) < p_true;
        for (l, p) in logw.iter_mut().zip(&t.p[q]) {
            *l += if first { p.ln() } else { (1.0 - p).ln() };
        }
        out.push(alignment(t, &normalise(&logw)));
    }
    out
}

fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, (var / n).sqrt())
}

fn main() -> Result<(), String> {
    let (mut seeds, mut answers, mut out) = (20u64, 20usize, None);
    let mut it = std::env::args().skip(1);
    while let Some(f) = it.next() {
        let mut num = |name: &str| -> Result<u64, String> {
            it.next()
                .and_then(|v| v.parse().ok())
                .filter(|&v: &u64| v >= 1)
                .ok_or(format!("{name} needs a positive integer"))
        };
        match f.as_str() {
            "--seeds" => seeds = num("--seeds")?,
            "--answers" => answers = num("--answers")? as usize,
            "--out" => out = Some(it.next().ok_or("--out needs a file")?),
            _ => {
                return Err(format!(
                "unknown argument '{f}' (usage: lookahead [--seeds N] [--answers N] [--out FILE])"
            ))
            }
        }
    }
    let t0 = std::time::Instant::now();
    // curves[choice][seed][answer]
    let mut curves = vec![vec![]; CHOICES.len()];
    for seed in 0..seeds {
        let t = task(seed);
        for (k, &(c, _)) in CHOICES.iter().enumerate() {
            curves[k].push(run(&t, seed, c, answers));
        }
    }
    let reach = |c: &[f64]| -> f64 {
        c.iter()
            .position(|&a| a >= TARGET)
            .map_or((answers + 1) as f64, |i| i as f64)
    };
    let mut s = format!(
        "APReL synthetic tasks: N = {N} candidates, {D}-D standard-normal features, β = {BETA}, \
         unit-ball prior ({M} importance-weighted samples), look-ahead width {WIDTH}; tasks \
         (seeds) 0..{}, {answers} answers; wall time {:.0} s.\n\n| answers |",
        seeds - 1,
        t0.elapsed().as_secs_f64()
    );
    for (_, name) in CHOICES {
        let _ = write!(s, " {name} |");
    }
    s.push_str(" look-ahead − greedy |\n|---|---|---|---|---|\n");
    for a in (0..=answers).filter(|a| a % 2 == 0 || *a == 15) {
        let _ = write!(s, "| {a} |");
        for c in &curves {
            let v: Vec<f64> = c.iter().map(|r| r[a]).collect();
            let (m, se) = mean_se(&v);
            let _ = write!(s, " {m:.3} ± {se:.3} |");
        }
        let d: Vec<f64> = curves[2]
            .iter()
            .zip(&curves[1])
            .map(|(l, g)| l[a] - g[a])
            .collect();
        let (m, se) = mean_se(&d);
        let _ = writeln!(s, " {m:+.3} ± {se:.3} |");
    }
    let _ = write!(
        s,
        "| answers to alignment ≥ {TARGET} (unreached = {}) |",
        answers + 1
    );
    for c in &curves {
        let v: Vec<f64> = c.iter().map(|r| reach(r)).collect();
        let (m, se) = mean_se(&v);
        let reached = v.iter().filter(|&&x| x <= answers as f64).count();
        let _ = write!(s, " {m:.1} ± {se:.1} ({reached}/{seeds}) |");
    }
    let d: Vec<f64> = curves[2]
        .iter()
        .zip(&curves[1])
        .map(|(l, g)| reach(l) - reach(g))
        .collect();
    let (m, se) = mean_se(&d);
    let _ = writeln!(s, " {m:+.1} ± {se:.1} |");
    print!("{s}");
    if let Some(p) = out {
        std::fs::write(&p, &s).map_err(|e| format!("write {p}: {e}"))?;
    }
    Ok(())
}

//! Batch selection by a determinantal point process (Bıyık et al. 2019, "Batch active learning
//! using determinantal point processes"; APReL's `dpp` batch, `aprel/utils/dpp.py`), beside the
//! greedy joint-information batch of [`super::batch_pairs`]: `b` pair queries of a candidate
//! set that are each informative *and* different from one another.
//!
//! The items are the pair queries `ψ = Φ_i − Φ_j` (`i < j`) of the `N` candidates. Each has a
//! quality `q = I(ψ)` (information gain, nats, section 5.4) and two queries a similarity
//! `S(ψ_a, ψ_b)`; the DPP kernel is `L_ab = q_a^{γ/2} S_ab q_b^{γ/2}`, so that
//! `det L_Y = Π_{a∈Y} q_a^γ · det S_Y` (γ weighs informativeness against diversity: `γ = 0`
//! is diversity only, a large γ the top-quality queries). The batch is the greedy MAP of the
//! DPP: start empty, add the query that maximises `det L_{Y∪{a}}`.
//!
//! The similarity is sign-invariant (a query and its swap `−ψ` are the same question, which
//! the Euclidean distance on `Φ_A − Φ_B` of APReL misses) and positive semi-definite:
//! `S(x, y) = cosh(x·y/R²) / √(cosh(‖x‖²/R²) cosh(‖y‖²/R²))`, the normalised even part of
//! the Gaussian kernel (`cosh(x·y/R²) = Σ_n (x·y)^{2n}/(R^{4n}(2n)!)` is a sum of PSD
//! kernels). `S(x, x) = 1`, `0 < S ≤ 1`, and for well-separated large queries with
//! `x·y > 0` it is the Gaussian `exp(−‖x − y‖²/(2R²))` of APReL. `R` is the bandwidth (feature
//! units); `0` chooses the mean sign-invariant distance `min(‖x − y‖, ‖x + y‖)` over the pool
//! (APReL draws it at random from the distances; here it is deterministic).
//!
//! **Bounded cost** (two stages, as Bıyık et al. and APReL's `reduced_size`): (1) score at
//! most `max_pairs` pairs (spread over all `N(N−1)/2` as in [`super::best_pair_within`]) by
//! information gain and keep the `pool ≤` [`MAX_DPP_POOL`] best (insertion into a sorted
//! list: `≤ pool` comparisons each); (2) `b ≤` [`MAX_JOINT_SEGMENTS`] greedy steps over the
//! pool, each `pool·(s·d + s²)` multiply-adds and `pool·s` kernel evaluations for a batch of
//! `s` so far (an incremental Cholesky factor of `L_Y`, `b²` floats). Stack: the two stages
//! run in a frame of their own (the pool's pairs and qualities and the factor, 1.9 KB on the
//! Cortex-M4F), which returns before the batch's joint information runs in another (its
//! queries and 2 KiB of answer-pattern arrays, 2.7 KB): `consim_posterior_dpp_pairs` needs
//! 3.6 KB in all (examples_c/embedded/budget.txt).

use super::acquisition::{ig, joint_unchecked_in, Acquisition, JointBlocks, MAX_JOINT_SEGMENTS};
use super::candidates::{best_pair_within, pair_count};
use crate::math::exp::exp;
use crate::math::kernel::dot;
use crate::math::log::{log, log1p};
use crate::reward::{SampleSet, MAX_DIM};
use crate::rng::{Rng, StreamId};
use crate::{Error, Result};
use libm::sqrtf;

/// Largest pool of top-quality pairs the greedy MAP runs over (APReL: `reduced_size = 100`).
pub const MAX_DPP_POOL: usize = 64;
/// Largest quality exponent γ.
pub const MAX_DPP_GAMMA: f32 = 16.0;
/// Smallest explicit bandwidth `R` (feature units): keeps `x·y/R²` finite for every accepted
/// query (`‖ψ‖ ≤ MAX_PSI_NORM`).
pub const MIN_DPP_BANDWIDTH: f32 = 1.0e-3;

/// Settings of [`dpp_pairs`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DppConfig {
    /// Top-quality pairs kept for the greedy MAP, `1..=MAX_DPP_POOL` (and at least `b`).
    pub pool: usize,
    /// Quality exponent γ, `0 ≤ γ ≤ MAX_DPP_GAMMA` (APReL 1).
    pub gamma: f32,
    /// Bandwidth `R` of the similarity (feature units), `≥ MIN_DPP_BANDWIDTH`, or 0 for the
    /// mean sign-invariant distance over the pool.
    pub bandwidth: f32,
}

impl DppConfig {
    /// APReL's defaults within the pool bound: pool 64, `γ = 1`, automatic bandwidth.
    pub const fn aprel() -> DppConfig {
        DppConfig {
            pool: MAX_DPP_POOL,
            gamma: 1.0,
            bandwidth: 0.0,
        }
    }

    /// Checks the documented ranges.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a value out of range (NaN included).
    pub fn validate(&self) -> Result<()> {
        let ok = (1..=MAX_DPP_POOL).contains(&self.pool)
            && self.gamma >= 0.0
            && self.gamma <= MAX_DPP_GAMMA
            && (self.bandwidth == 0.0
                || (self.bandwidth >= MIN_DPP_BANDWIDTH && self.bandwidth.is_finite()));
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }
}

/// The rule that chooses a batch of pair queries for one stop (issue 20 item 4): the greedy
/// joint-information batch of [`super::batch_pairs`] or the DPP batch of [`dpp_pairs`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BatchRule {
    /// [`super::batch_pairs`]: each pair maximises the joint information of the batch so far.
    Greedy,
    /// [`dpp_pairs`] with these settings: informative and diverse pairs.
    Dpp(DppConfig),
}

impl BatchRule {
    /// The batch of `b = first.len()` pairs under this rule: [`super::batch_pairs`] or
    /// [`dpp_pairs`] with the same arguments; returns the batch's joint information (nats).
    ///
    /// # Errors
    /// As the rule's function; the outputs are written only on success.
    pub fn choose(
        &self,
        set: &SampleSet<'_>,
        features: &[f32],
        max_pairs: usize,
        first: &mut [usize],
        second: &mut [usize],
    ) -> Result<f32> {
        match self {
            BatchRule::Greedy => super::batch_pairs(set, features, max_pairs, first, second),
            BatchRule::Dpp(cfg) => dpp_pairs(set, features, max_pairs, cfg, first, second),
        }
    }
}

/// `ln cosh t − ln ½` = `|t| + ln(1 + e^{−2|t|})` (the constant cancels in [`similarity`]).
fn log_cosh(t: f32) -> f32 {
    let a = t.abs();
    a + log1p(exp(-2.0 * a))
}

/// The sign-invariant similarity `S(x, y)` of the module documentation for bandwidth `r2 = R²`.
pub fn similarity(x: &[f32], y: &[f32], r2: f32) -> f32 {
    let inv = 1.0 / r2;
    let e = log_cosh(dot(x, y) * inv)
        - 0.5 * log_cosh(dot(x, x) * inv)
        - 0.5 * log_cosh(dot(y, y) * inv);
    exp(e.min(0.0))
}

/// One pool entry: the pair and its kernel scale `q^{γ/2}`.
#[derive(Clone, Copy)]
struct Item {
    i: usize,
    j: usize,
    quality: f32,
}

fn psi_of(features: &[f32], d: usize, it: &Item, out: &mut [f32]) {
    let a = features.get(it.i * d..(it.i + 1) * d).unwrap_or(&[]);
    let b = features.get(it.j * d..(it.j + 1) * d).unwrap_or(&[]);
    for ((o, &x), &y) in out.iter_mut().zip(a).zip(b) {
        *o = x - y;
    }
}

/// DPP batch: `b = first.len()` pairs (`1 ≤ b ≤ MAX_JOINT_SEGMENTS`, `b ≤ cfg.pool`) of the
/// `N` candidates (`features` row-major `N × dim`), by the greedy MAP of the DPP with kernel
/// `L = diag(q^{γ/2}) S diag(q^{γ/2})` over the `cfg.pool` most informative of at most
/// `max_pairs` scored pairs (see the module documentation; ties: the first in pool order,
/// which is quality order, then lexicographic). When no remaining query adds volume
/// (`det L_{Y∪{a}} ≤ 0` for every `a`, e.g. zero quality) the batch is completed in pool
/// order. Writes the pairs to `first`/`second` (`first[k] < second[k]`, in the order picked)
/// and returns the joint information of the batch's answers (eq. 5.12, nats), comparable
/// with [`super::batch_pairs`]'s.
///
/// Cost: `min(max_pairs, N(N−1)/2)` information gains (`M·(d+1)` multiply-adds, `2M`
/// transcendentals each), `≤ pool` comparisons per scored pair, `b` greedy steps of
/// `pool·(s·d + s²)` multiply-adds and `pool·s` similarities, one joint information
/// (`M·b·(d+1)` and `M·2^b`).
///
/// # Errors
/// As [`super::best_pair_within`] for the features and samples; as [`DppConfig::validate`];
/// [`Error::InvalidArgument`] for `b = 0`, `first.len() ≠ second.len()`, `max_pairs = 0`,
/// `b > cfg.pool` or fewer than `b` pairs scored; [`Error::CapacityExceeded`] for
/// `b > MAX_JOINT_SEGMENTS`. The outputs are written only on success.
pub fn dpp_pairs(
    set: &SampleSet<'_>,
    features: &[f32],
    max_pairs: usize,
    cfg: &DppConfig,
    first: &mut [usize],
    second: &mut [usize],
) -> Result<f32> {
    let b = first.len();
    if b == 0 || second.len() != b || max_pairs == 0 {
        return Err(Error::InvalidArgument);
    }
    if b > MAX_JOINT_SEGMENTS {
        return Err(Error::CapacityExceeded);
    }
    cfg.validate()?;
    if b > cfg.pool {
        return Err(Error::InvalidArgument);
    }
    // Checks the features and samples (information gain draws nothing from the stream).
    let mut rng = Rng::stream(0, StreamId::QUERY);
    best_pair_within(set, features, Acquisition::InformationGain, 1, &mut rng)?;
    let d = set.dim().max(1);
    let n = features.len() / d;
    let total_pairs = pair_count(n) as u64;
    let cap = (max_pairs as u64).min(total_pairs);
    if (b as u64) > cap {
        return Err(Error::InvalidArgument);
    }

    dpp_map(set, features, d, (n, total_pairs, cap), cfg, first, second)?;
    Ok(batch_information(set, features, d, first, second))
}

/// The joint information of the answers to the pair queries `(first[k], second[k])` (at
/// most [`MAX_JOINT_SEGMENTS`]; eq. 5.12, nats, at least 0). Not inlined (issue 20): its
/// queries' array is on the stack only while it runs, not while [`dpp_map`] does.
#[inline(never)]
fn batch_information(
    set: &SampleSet<'_>,
    features: &[f32],
    d: usize,
    first: &[usize],
    second: &[usize],
) -> f32 {
    let mut psis = [0.0f32; MAX_JOINT_SEGMENTS * MAX_DIM];
    let pairs = first.iter().zip(second);
    for (slot, (&i, &j)) in psis.chunks_exact_mut(d.max(1)).zip(pairs) {
        psi_of(features, d, &Item { i, j, quality: 0.0 }, slot);
    }
    let b = first.len().min(second.len()).min(MAX_JOINT_SEGMENTS);
    let all = [0usize, 1, 2, 3, 4, 5, 6, 7];
    let mut blocks = JointBlocks::BLANK;
    joint_unchecked_in(
        set,
        psis.get(..b * d).unwrap_or(&[]),
        all.get(..b).unwrap_or(&all),
        &mut blocks,
    )
    .max(0.0)
}

/// The two stages of [`dpp_pairs`] after its checks (`d` the features' width; `(n,
/// total_pairs, cap)`: candidates, their pairs, pairs scored): the pool of the most
/// informative pairs and the greedy MAP over it; writes the `b = first.len()` pairs
/// `(first[k], second[k])` in the order picked (only on success). Not inlined (issue 20):
/// its frame (the pool, its qualities and the Cholesky factor, about 2 KB) returns before [`batch_information`], whose 2 KiB of arrays would
/// otherwise sit below it on the stack.
#[inline(never)]
fn dpp_map(
    set: &SampleSet<'_>,
    features: &[f32],
    d: usize,
    (n, total_pairs, cap): (usize, u64, u64),
    cfg: &DppConfig,
    first: &mut [usize],
    second: &mut [usize],
) -> Result<()> {
    let b = first.len();
    // Stage 1: the pool of the most informative pairs, sorted by quality (descending).
    let blank = Item {
        i: 0,
        j: 0,
        quality: 0.0,
    };
    let mut pool = [blank; MAX_DPP_POOL];
    let mut gains = [0.0f32; MAX_DPP_POOL];
    let mut len = 0usize;
    let mut psi = [0.0f32; MAX_DIM];
    let psi = psi.get_mut(..d).ok_or(Error::InvalidArgument)?;
    let (mut idx, mut k) = (0u64, 0u64);
    for i in 0..n {
        for j in i + 1..n {
            let pick = k < cap && idx == k * total_pairs / cap;
            idx += 1;
            if !pick {
                continue;
            }
            k += 1;
            let it = Item { i, j, quality: 0.0 };
            psi_of(features, d, &it, psi);
            let g = ig(set, psi);
            // Insert after every entry of at least the same gain (stable).
            let at = gains
                .get(..len)
                .map_or(0, |gs| gs.partition_point(|&x| x >= g));
            if at >= cfg.pool {
                continue;
            }
            let end = len.min(cfg.pool - 1);
            for s in (at..end).rev() {
                if let (Some(&p), Some(&q)) = (pool.get(s), gains.get(s)) {
                    if let (Some(pp), Some(qq)) = (pool.get_mut(s + 1), gains.get_mut(s + 1)) {
                        *pp = p;
                        *qq = q;
                    }
                }
            }
            if let (Some(p), Some(q)) = (pool.get_mut(at), gains.get_mut(at)) {
                *p = it;
                *q = g;
            }
            len = (len + 1).min(cfg.pool);
        }
    }
    let pool = pool.get_mut(..len).ok_or(Error::InvalidArgument)?;
    for (it, &g) in pool.iter_mut().zip(gains.iter()) {
        it.quality = if cfg.gamma == 0.0 {
            1.0
        } else if g > 0.0 {
            exp(0.5 * cfg.gamma * log(g))
        } else {
            0.0
        };
    }

    // The bandwidth: given, or the mean sign-invariant distance over the pool.
    let r = if cfg.bandwidth > 0.0 {
        cfg.bandwidth
    } else {
        mean_distance(features, d, pool)
    };
    let r2 = r * r;

    // Stage 2: greedy MAP with an incremental Cholesky factor of L_Y.
    let mut chosen = [0usize; MAX_JOINT_SEGMENTS];
    let mut factor = [0.0f32; MAX_JOINT_SEGMENTS * MAX_JOINT_SEGMENTS];
    let mut taken = [false; MAX_DPP_POOL];
    let mut dependent = false;
    let mut y = [0.0f32; MAX_DIM];
    let y = y.get_mut(..d).ok_or(Error::InvalidArgument)?;
    for s in 0..b {
        let mut best = (usize::MAX, 0.0f32, [0.0f32; MAX_JOINT_SEGMENTS]);
        if !dependent {
            for (a, it) in pool.iter().enumerate() {
                if taken.get(a).copied().unwrap_or(true) {
                    continue;
                }
                psi_of(features, d, it, psi);
                // c = F⁻¹ L_{Y,a} (forward substitution), d² = L_aa − ‖c‖².
                let mut c = [0.0f32; MAX_JOINT_SEGMENTS];
                let mut rest = it.quality * it.quality;
                for t in 0..s {
                    let yt = pool
                        .get(chosen.get(t).copied().unwrap_or(0))
                        .unwrap_or(&blank);
                    psi_of(features, d, yt, y);
                    let mut u = yt.quality * similarity(y, psi, r2) * it.quality;
                    let row = factor
                        .get(t * MAX_JOINT_SEGMENTS..(t + 1) * MAX_JOINT_SEGMENTS)
                        .unwrap_or(&[]);
                    for (&f, &cl) in row.iter().zip(c.iter()).take(t) {
                        u -= f * cl;
                    }
                    let diag = row.get(t).copied().unwrap_or(1.0);
                    let ct = u / diag;
                    if let Some(x) = c.get_mut(t) {
                        *x = ct;
                    }
                    rest -= ct * ct;
                }
                // Below f32 cancellation noise counts as no volume.
                if rest > best.1 && rest > 1.0e-6 * it.quality * it.quality {
                    best = (a, rest, c);
                }
            }
        }
        let a = if best.0 == usize::MAX {
            // No volume left: complete in pool order.
            dependent = true;
            (0..pool.len())
                .find(|&a| !taken.get(a).copied().unwrap_or(true))
                .ok_or(Error::InvalidArgument)?
        } else {
            if let Some(row) = factor.get_mut(s * MAX_JOINT_SEGMENTS..(s + 1) * MAX_JOINT_SEGMENTS)
            {
                for (f, &c) in row.iter_mut().zip(best.2.iter()).take(s) {
                    *f = c;
                }
                if let Some(f) = row.get_mut(s) {
                    *f = sqrtf(best.1);
                }
            }
            best.0
        };
        if let Some(t) = taken.get_mut(a) {
            *t = true;
        }
        if let Some(c) = chosen.get_mut(s) {
            *c = a;
        }
    }

    for ((f, s), &a) in first.iter_mut().zip(second.iter_mut()).zip(chosen.iter()) {
        let it = pool.get(a).unwrap_or(&blank);
        *f = it.i;
        *s = it.j;
    }
    Ok(())
}

/// Mean of `min(‖x − y‖, ‖x + y‖)` over the pool's pairs of queries; 1 if it is not
/// positive (a pool of one query, or all equal up to sign). Cost `pool²/2` distances.
fn mean_distance(features: &[f32], d: usize, pool: &[Item]) -> f32 {
    let mut x = [0.0f32; MAX_DIM];
    let mut y = [0.0f32; MAX_DIM];
    let (x, y) = (&mut x[..d.min(MAX_DIM)], &mut y[..d.min(MAX_DIM)]);
    let (mut sum, mut count) = (0.0f32, 0u32);
    for (a, ia) in pool.iter().enumerate() {
        psi_of(features, d, ia, x);
        for ib in pool.iter().skip(a + 1) {
            psi_of(features, d, ib, y);
            let (xx, yy, xy) = (dot(x, x), dot(y, y), dot(x, y));
            let d2 = (xx + yy - 2.0 * xy.abs()).max(0.0);
            sum += sqrtf(d2);
            count += 1;
        }
    }
    let m = if count > 0 { sum / count as f32 } else { 0.0 };
    if m >= MIN_DPP_BANDWIDTH && m.is_finite() {
        m
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f64 determinant by Gaussian elimination with partial pivoting.
    fn det(mut a: Vec<Vec<f64>>) -> f64 {
        let n = a.len();
        let mut d = 1.0;
        for c in 0..n {
            let p = (c..n)
                .max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))
                .unwrap();
            if a[p][c] == 0.0 {
                return 0.0;
            }
            if p != c {
                a.swap(p, c);
                d = -d;
            }
            d *= a[c][c];
            for r in c + 1..n {
                let f = a[r][c] / a[c][c];
                for k in c..n {
                    a[r][k] -= f * a[c][k];
                }
            }
        }
        d
    }

    #[test]
    fn greedy_map_matches_brute_force_determinants() {
        let (d, n, m) = (3usize, 7usize, 64usize);
        for seed in 0..6u64 {
            let mut r = Rng::from_seed(seed);
            let feats: std::vec::Vec<f32> = (0..n * d).map(|_| r.normal()).collect();
            let mut samples = std::vec![0.0f32; m * d];
            for w in samples.chunks_mut(d) {
                r.unit_ball(w).unwrap();
                w[0] += 0.5;
            }
            let weights: std::vec::Vec<f32> = (0..m).map(|_| 0.5 + r.uniform()).collect();
            let set = SampleSet::new(&samples, &weights, d, 2.0).unwrap();
            // Independent f64 quality (information gain) of every pair.
            let tot: f64 = weights.iter().map(|&p| p as f64).sum();
            let h = |p: f64| {
                if p <= 0.0 || p >= 1.0 {
                    0.0
                } else {
                    -p * p.ln() - (1.0 - p) * (1.0 - p).ln()
                }
            };
            let mut pairs = std::vec::Vec::new();
            for i in 0..n {
                for j in i + 1..n {
                    let psi: std::vec::Vec<f64> = (0..d)
                        .map(|k| (feats[i * d + k] - feats[j * d + k]) as f64)
                        .collect();
                    let (mut pbar, mut cond) = (0.0, 0.0);
                    for (w, &p) in samples.chunks(d).zip(&weights) {
                        let z: f64 = (0..d).map(|k| w[k] as f64 * psi[k]).sum();
                        let pm = 1.0 / (1.0 + (-2.0 * z).exp());
                        pbar += p as f64 * pm / tot;
                        cond += p as f64 * h(pm) / tot;
                    }
                    pairs.push((i, j, psi, h(pbar) - cond));
                }
            }
            for (gamma, bw) in [(1.0f32, 1.5f32), (0.0, 2.0), (3.0, 0.7), (1.0, 0.0)] {
                let cfg = DppConfig {
                    pool: 21,
                    gamma,
                    bandwidth: bw,
                };
                let b = 5;
                let (mut f, mut s) = (std::vec![0usize; b], std::vec![0usize; b]);
                dpp_pairs(&set, &feats, 1000, &cfg, &mut f, &mut s).unwrap();
                let r2 = if bw > 0.0 {
                    (bw as f64).powi(2)
                } else {
                    // Mean sign-invariant distance over all 21 pairs (the pool).
                    let mut acc = (0.0, 0.0);
                    for a in 0..pairs.len() {
                        for c in a + 1..pairs.len() {
                            let (x, y) = (&pairs[a].2, &pairs[c].2);
                            let dm: f64 = (0..d).map(|k| (x[k] - y[k]).powi(2)).sum();
                            let dp: f64 = (0..d).map(|k| (x[k] + y[k]).powi(2)).sum();
                            acc.0 += dm.min(dp).sqrt();
                            acc.1 += 1.0;
                        }
                    }
                    (acc.0 / acc.1).powi(2)
                };
                let kern = |a: usize, c: usize| {
                    let (x, y) = (&pairs[a].2, &pairs[c].2);
                    let dt = |u: &[f64], v: &[f64]| (0..d).map(|k| u[k] * v[k]).sum::<f64>();
                    let s = (dt(x, y) / r2).cosh()
                        / ((dt(x, x) / r2).cosh() * (dt(y, y) / r2).cosh()).sqrt();
                    let q = |e: usize| pairs[e].3.max(0.0).powf(gamma as f64 / 2.0);
                    q(a) * s * q(c)
                };
                let logdet = |set: &[usize]| {
                    det(set
                        .iter()
                        .map(|&a| set.iter().map(|&c| kern(a, c)).collect())
                        .collect())
                };
                let picked: std::vec::Vec<usize> = f
                    .iter()
                    .zip(&s)
                    .map(|(&i, &j)| pairs.iter().position(|p| p.0 == i && p.1 == j).unwrap())
                    .collect();
                for t in 0..b {
                    let prev = &picked[..t];
                    let best = (0..pairs.len())
                        .filter(|a| !prev.contains(a))
                        .map(|a| logdet(&[prev, &[a]].concat()))
                        .fold(f64::NEG_INFINITY, f64::max);
                    let ours = logdet(&picked[..=t]);
                    assert!(
                        ours >= best * (1.0 - 1e-3),
                        "seed {seed} γ {gamma} R {bw} step {t}: det {ours} < greedy best {best}"
                    );
                }
                // The greedy batch against the exhaustive best 3-set (reported; greedy MAP is
                // an approximation).
                let full = logdet(&picked[..3]);
                let mut opt = 0.0f64;
                for a in 0..21 {
                    for c in a + 1..21 {
                        for e in c + 1..21 {
                            opt = opt.max(logdet(&[a, c, e]));
                        }
                    }
                }
                assert!(full <= opt * (1.0 + 1e-6) && full > 0.0);
                // A smaller pool: every pick among the 8 most informative pairs.
                let small = DppConfig { pool: 8, ..cfg };
                dpp_pairs(&set, &feats, 1000, &small, &mut f[..3], &mut s[..3]).unwrap();
                let mut order: std::vec::Vec<usize> = (0..pairs.len()).collect();
                order.sort_by(|&a, &c| pairs[c].3.total_cmp(&pairs[a].3));
                for (&i, &j) in f[..3].iter().zip(&s[..3]) {
                    let at = pairs.iter().position(|p| p.0 == i && p.1 == j).unwrap();
                    let rank = order.iter().position(|&o| o == at).unwrap();
                    assert!(
                        rank < 8 || pairs[at].3 >= pairs[order[7]].3 - 1e-5,
                        "rank {rank}"
                    );
                }
                println!("seed {seed} γ {gamma} R {bw}: greedy det {full:.3e} / best {opt:.3e}");
            }
        }
    }

    #[test]
    fn similarity_is_sign_invariant_bounded_and_gaussian_for_large_queries() {
        let x = [3.0f32, 1.0];
        let y = [2.5f32, 1.5];
        let mx = [-3.0f32, -1.0];
        assert!((similarity(&x, &x, 1.0) - 1.0).abs() < 1e-6);
        assert_eq!(similarity(&x, &y, 1.0), similarity(&mx, &y, 1.0));
        let g = (-((0.5f32 * 0.5 + 0.5 * 0.5) / 2.0)).exp();
        assert!((similarity(&x, &y, 1.0) - g).abs() < 1e-5);
        let s = similarity(&[0.1, 0.0], &[0.0, 0.1], 1.0);
        assert!(s > 0.0 && s <= 1.0);
        assert_eq!(DppConfig::aprel().validate(), Ok(()));
        for bad in [
            DppConfig {
                pool: 0,
                ..DppConfig::aprel()
            },
            DppConfig {
                gamma: f32::NAN,
                ..DppConfig::aprel()
            },
            DppConfig {
                bandwidth: 1.0e-5,
                ..DppConfig::aprel()
            },
        ] {
            assert_eq!(bad.validate(), Err(Error::InvalidArgument));
        }
    }
}

//! Query choice over a fixed candidate set (section 5.4 over a discrete feasible set instead
//! of trajectory optimisation; APReL's `exhaustive_search`): given the feature vectors
//! `Φ_1..Φ_N` of `N` candidate trajectories, find the pair `(i, j)`, `i < j`, whose query
//! `ψ = Φ_i − Φ_j` maximises the acquisition — exactly, over all `N(N−1)/2` pairs.

use super::acquisition::Acquisition;
use crate::reward::{SampleSet, MAX_DIM, MAX_PSI_NORM};
use crate::rng::Rng;
use crate::{Error, Result};

/// Largest number of candidates `N` (bounds the cost to `N(N−1)/2` pair evaluations).
pub const MAX_CANDIDATES: usize = 1024;

/// The chosen pair: ask "τ_first or τ_second?" with `ψ = Φ_first − Φ_second` (an answer
/// `PreferA` means τ_first is preferred).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairChoice {
    /// Index of τ_A (the smaller index).
    pub first: usize,
    /// Index of τ_B.
    pub second: usize,
    /// Acquisition value of the pair (nats for information gain).
    pub score: f32,
}

/// The best pair of the `N = features.len()/dim` candidates (`features` row-major `N × dim`,
/// `2 ≤ N ≤ MAX_CANDIDATES`) under `acquisition`, by exhaustive search over all pairs in
/// lexicographic order (first maximum wins, so the result is deterministic): [`best_pair_within`]
/// with no cap. With [`Acquisition::Random`] each pair gets one uniform from `rng` (a
/// uniformly random pair); other acquisitions do not touch `rng`.
///
/// Cost: `N(N−1)/2` evaluations of `M·(dim + 1)` multiply-adds and `2M` transcendental
/// functions each (information gain); for `N = 40`, `M = 100`, `d = 5` that is 780 pairs,
/// for `N = 1024` 523 776 pairs (10.5 s with M = 512 on x86-64): cap it with
/// [`best_pair_within`].
///
/// # Errors
/// As [`best_pair_within`].
pub fn best_pair(
    set: &SampleSet<'_>,
    features: &[f32],
    acquisition: Acquisition,
    rng: &mut Rng,
) -> Result<PairChoice> {
    let n = features.len() / set.dim().max(1);
    let all = pair_count(n.min(MAX_CANDIDATES));
    best_pair_within(set, features, acquisition, all.max(1), rng)
}

/// Number of pairs `N(N−1)/2` of `n` candidates.
pub const fn pair_count(n: usize) -> usize {
    n * n.saturating_sub(1) / 2
}

/// The best pair among at most `max_pairs` pairs of the `N` candidates: all `P = N(N−1)/2`
/// pairs if `max_pairs ≥ P`, otherwise the `max_pairs` pairs at the lexicographic indices
/// `⌊k·P/max_pairs⌋`, `k = 0..max_pairs` (evenly spread over the candidates, no random
/// numbers: the same pairs every call). Cost: `min(max_pairs, P)` acquisition evaluations
/// (each `M·(dim + 1)` multiply-adds and `2M` transcendental functions for information gain)
/// plus `P` index steps. First maximum in lexicographic order wins.
///
/// # Errors
/// As [`super::information_gain`] for the samples; [`Error::DimensionMismatch`] unless
/// `features.len()` is a positive multiple of `dim`; [`Error::InvalidArgument`] if `N < 2`,
/// `max_pairs == 0`, or a feature vector has norm above `MAX_PSI_NORM/2`;
/// [`Error::CapacityExceeded`] if `N > MAX_CANDIDATES`; [`Error::NonFinite`] for NaN/±∞
/// features. `rng` is untouched on error.
pub fn best_pair_within(
    set: &SampleSet<'_>,
    features: &[f32],
    acquisition: Acquisition,
    max_pairs: usize,
    rng: &mut Rng,
) -> Result<PairChoice> {
    if max_pairs == 0 {
        return Err(Error::InvalidArgument);
    }
    let dim = set.dim();
    if features.is_empty() || features.len() % dim.max(1) != 0 {
        return Err(Error::DimensionMismatch);
    }
    let n = features.len() / dim.max(1);
    if n < 2 {
        return Err(Error::InvalidArgument);
    }
    if n > MAX_CANDIDATES {
        return Err(Error::CapacityExceeded);
    }
    crate::error::ensure_finite(features)?;
    let half = 0.5 * MAX_PSI_NORM;
    for phi in features.chunks_exact(dim.max(1)) {
        let mut n2 = 0.0f32;
        for &v in phi {
            let s = v / half;
            n2 += s * s;
        }
        if n2.is_nan() || n2 > 1.0 {
            return Err(Error::InvalidArgument);
        }
    }
    let mut best = PairChoice {
        first: 0,
        second: 1,
        score: f32::NEG_INFINITY,
    };
    let mut psi = [0.0f32; MAX_DIM];
    let psi = &mut psi[..dim.min(MAX_DIM)];
    // Pair `idx` (lexicographic) is evaluated when it is the next pick ⌊k·P/cap⌋.
    let total_pairs = pair_count(n) as u64;
    let cap = (max_pairs as u64).min(total_pairs);
    let (mut idx, mut k) = (0u64, 0u64);
    for (i, fi) in features.chunks_exact(dim.max(1)).enumerate() {
        for (j, fj) in features.chunks_exact(dim.max(1)).enumerate().skip(i + 1) {
            let pick = k < cap && idx == k * total_pairs / cap;
            idx += 1;
            if !pick {
                continue;
            }
            k += 1;
            for ((p, &a), &b) in psi.iter_mut().zip(fi).zip(fj) {
                *p = a - b;
            }
            let v = acquisition.score_unchecked(set, psi, rng);
            if v > best.score {
                best = PairChoice {
                    first: i,
                    second: j,
                    score: v,
                };
            }
        }
    }
    // A NaN-free score is guaranteed by the checks; keep a defined pair regardless.
    if !best.score.is_finite() {
        best.score = 0.0;
    }
    Ok(best)
}

/// Batch selection (APReL's greedy batch, for a learner that asks several questions in one
/// stop): `b = first.len()` pairs of the `N` candidates (`features` row-major `N × dim`,
/// `1 ≤ b ≤ MAX_JOINT_SEGMENTS`), chosen greedily — each step adds the pair whose answer
/// maximises the **joint information** of all the batch's answers so far (eq. 5.12 over the
/// batch; first pair in lexicographic order on ties; a pair already in the batch is skipped).
/// Joint information is monotone submodular in the set of queries, so the batch is within
/// `1 − 1/e` of the best `b`-set. At most `max_pairs` pairs are scored per step, spread as in
/// [`best_pair_within`]. Writes the pairs to `first`/`second` (`first[i] < second[i]`) and
/// returns the joint information of the batch (nats). With `b = 1` the pair is
/// [`best_pair_within`]'s under joint information of one query (= information gain).
///
/// Cost: `b` steps of at most `min(max_pairs, N(N−1)/2)` joint evaluations of `s ≤ b`
/// queries (`M·s·(dim + 1)` multiply-adds and `M·2^s` products each).
///
/// # Errors
/// As [`best_pair_within`]; [`Error::InvalidArgument`] for `b = 0` or
/// `first.len() ≠ second.len()`, or fewer than `b` pairs to score; [`Error::CapacityExceeded`]
/// for `b > MAX_JOINT_SEGMENTS`. The outputs are written only on success.
pub fn batch_pairs(
    set: &SampleSet<'_>,
    features: &[f32],
    max_pairs: usize,
    first: &mut [usize],
    second: &mut [usize],
) -> Result<f32> {
    use super::acquisition::{joint_unchecked, MAX_JOINT_SEGMENTS};
    let b = first.len();
    if b == 0 || second.len() != b || max_pairs == 0 {
        return Err(Error::InvalidArgument);
    }
    if b > MAX_JOINT_SEGMENTS {
        return Err(Error::CapacityExceeded);
    }
    // Checks the features as the pair search does (one throw-away random draw is never made:
    // the information-gain acquisition does not use the stream).
    let mut rng = Rng::stream(0, crate::rng::StreamId::QUERY);
    best_pair_within(set, features, Acquisition::InformationGain, 1, &mut rng)?;
    let d = set.dim().max(1);
    let n = features.len() / d;
    let total_pairs = pair_count(n) as u64;
    let cap = (max_pairs as u64).min(total_pairs);
    if (b as u64) > cap {
        return Err(Error::InvalidArgument);
    }
    // Nothing fails past the checks: the pairs picked so far are kept in the outputs.
    let mut psis = [0.0f32; MAX_JOINT_SEGMENTS * MAX_DIM];
    let all: &[usize; MAX_JOINT_SEGMENTS] = &[0, 1, 2, 3, 4, 5, 6, 7];
    let mut value = 0.0f32;
    for s in 0..b {
        let mut best = (0usize, 0usize, f32::NEG_INFINITY);
        let (mut idx, mut k) = (0u64, 0u64);
        for (i, fi) in features.chunks_exact(d).enumerate() {
            for (j, fj) in features.chunks_exact(d).enumerate().skip(i + 1) {
                let pick = k < cap && idx == k * total_pairs / cap;
                idx += 1;
                if !pick {
                    continue;
                }
                k += 1;
                let mut taken = first.iter().zip(second.iter()).take(s);
                if taken.any(|(&x, &y)| (x, y) == (i, j)) {
                    continue;
                }
                if let Some(slot) = psis.get_mut(s * d..(s + 1) * d) {
                    for ((p, &x), &y) in slot.iter_mut().zip(fi).zip(fj) {
                        *p = x - y;
                    }
                }
                let q = psis.get(..(s + 1) * d).unwrap_or(&[]);
                let v = joint_unchecked(set, q, all.get(..=s).unwrap_or(all));
                if v > best.2 {
                    best = (i, j, v);
                }
            }
        }
        if let (Some(f), Some(t)) = (first.get_mut(s), second.get_mut(s)) {
            (*f, *t) = (best.0, best.1);
        }
        value = best.2.max(0.0);
        let (fi, fj) = (
            features.get(best.0 * d..(best.0 + 1) * d).unwrap_or(&[]),
            features.get(best.1 * d..(best.1 + 1) * d).unwrap_or(&[]),
        );
        if let Some(slot) = psis.get_mut(s * d..(s + 1) * d) {
            for ((p, &x), &y) in slot.iter_mut().zip(fi).zip(fj) {
                *p = x - y;
            }
        }
    }
    Ok(value)
}

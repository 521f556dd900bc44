//! Information of a K-way query (best-of-K or a full ranking; [`crate::reward::choice`]) and
//! the greedy choice of its `K` options from a candidate set (APReL's best-of-K and ranking
//! queries, section 5.4 with `K` options instead of two).
//!
//! With scores `s_mc = β w_m·Φ_c`, the answer distribution of sample `m` is
//! `P_m(c) = softmax_c(s_m)` (best-of-K: `K` answers) or the Plackett–Luce
//! `P_m(σ) = Π_i e^{s_mσ_i} / Σ_{j≥i} e^{s_mσ_j}` (ranking: `K!` answers), and the
//! information gain is `I = H(P̄) − Σ_m π̂_m H(P_m)` with `P̄ = Σ_m π̂_m P_m` (nats,
//! `0 ≤ I ≤ ln(#answers)`). Best-of-K is an exact `K`-term sum per sample; the ranking is
//! enumerated exactly over its `K!` orders, so it is offered up to
//! [`MAX_RANKING_OPTIONS`]` = 5` (120 orders; `K = 8` would be 40 320).

use crate::math::exp::exp;
use crate::math::kernel::dot;
use crate::math::log::log;
use crate::reward::{SampleSet, MAX_CHOICE, MAX_DIM, MAX_PSI_NORM};
use crate::{Error, Result};

/// Largest `K` of [`choice_information`] for a full ranking (`K!` answer orders).
pub const MAX_RANKING_OPTIONS: usize = 5;
/// Number of orders of [`MAX_RANKING_OPTIONS`] options (`5! = 120`).
const MAX_ORDERS: usize = 120;

/// What a K-way query asks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ChoiceKind {
    /// "Which is best?" (`K` answers).
    BestOf,
    /// "Rank them" (`K!` answers, `K ≤ MAX_RANKING_OPTIONS`).
    Ranking,
}

/// Checks `K = features.len()/dim` options: `2 ≤ K ≤ MAX_CHOICE` (`≤ MAX_RANKING_OPTIONS` for
/// a ranking), finite, each of norm at most `MAX_PSI_NORM/2`. Returns `K`.
fn check_options(set: &SampleSet<'_>, features: &[f32], kind: ChoiceKind) -> Result<usize> {
    let d = set.dim().max(1);
    if features.len().checked_rem(d) != Some(0) {
        return Err(Error::DimensionMismatch);
    }
    let k = features.len() / d;
    let max = match kind {
        ChoiceKind::BestOf => MAX_CHOICE,
        ChoiceKind::Ranking => MAX_RANKING_OPTIONS,
    };
    if k > max {
        return Err(Error::CapacityExceeded);
    }
    if k < 2 {
        return Err(Error::InvalidArgument);
    }
    crate::error::ensure_finite(features)?;
    let half = 0.5 * MAX_PSI_NORM;
    for phi in features.chunks_exact(d) {
        let n2: f32 = phi.iter().map(|&v| (v / half) * (v / half)).sum();
        if n2.is_nan() || n2 > 1.0 {
            return Err(Error::InvalidArgument);
        }
    }
    Ok(k)
}

/// `P_m` of one sample into `p` (`K` or `K!` entries) and its entropy, from the scores `s`.
fn answer_distribution(s: &[f32], kind: ChoiceKind, p: &mut [f32]) -> f32 {
    let mut h = 0.0f32;
    match kind {
        ChoiceKind::BestOf => {
            let m = s.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let mut z = 0.0f32;
            for (pi, &si) in p.iter_mut().zip(s) {
                *pi = exp(si - m);
                z += *pi;
            }
            let lz = log(z);
            for (pi, &si) in p.iter_mut().zip(s) {
                *pi /= z;
                h -= *pi * (si - m - lz);
            }
        }
        ChoiceKind::Ranking => {
            let k = s.len();
            for (t, pt) in p.iter_mut().enumerate() {
                // Order number t in the factorial number system: at stage i pick the
                // (r mod (k − i))-th option not used yet (index order), r ← r / (k − i).
                let (mut used, mut r, mut lp) = (0u32, t, 0.0f32);
                for n in (2..=k).rev() {
                    let pick = r.checked_rem(n).unwrap_or(0);
                    r = r.checked_div(n).unwrap_or(0);
                    let free = || s.iter().enumerate().filter(|(j, _)| used >> j & 1 == 0);
                    let m = free().map(|(_, &v)| v).fold(f32::NEG_INFINITY, f32::max);
                    let z: f32 = free().map(|(_, &v)| exp(v - m)).sum();
                    if let Some((c, &sc)) = free().nth(pick) {
                        lp += sc - m - log(z);
                        used |= 1 << c;
                    }
                }
                *pt = exp(lp);
                h -= *pt * lp;
            }
        }
    }
    h
}

/// The number of answers of a K-way query: `K` (best-of-K) or `K!` (ranking).
pub fn answer_count(k: usize, kind: ChoiceKind) -> usize {
    match kind {
        ChoiceKind::BestOf => k,
        ChoiceKind::Ranking => (1..=k).product(),
    }
}

/// Information gain (nats) of showing the `K = features.len()/dim` options `Φ_1..Φ_K`
/// (row-major) and asking `kind` (module documentation). For `K = 2` both kinds equal
/// [`super::information_gain`] of `ψ = Φ_1 − Φ_2` up to round-off.
///
/// Cost: `M·K·(dim + 1)` multiply-adds and `M·K` exponentials (best-of-K), or
/// `M·K!·K²` operations and `M·K!·K` exponentials (ranking; 120·5 per sample at `K = 5`).
/// Stack: about 1 KiB.
///
/// # Errors
/// [`Error::DimensionMismatch`] (`features.len()` not a multiple of `dim`),
/// [`Error::CapacityExceeded`] (`K > MAX_CHOICE`, or `K > MAX_RANKING_OPTIONS` for a
/// ranking), [`Error::InvalidArgument`] (`K < 2`, an option of norm above
/// `MAX_PSI_NORM/2`), [`Error::NonFinite`].
pub fn choice_information(set: &SampleSet<'_>, features: &[f32], kind: ChoiceKind) -> Result<f32> {
    let k = check_options(set, features, kind)?;
    Ok(choice_information_unchecked(set, features, k, kind))
}

fn choice_information_unchecked(
    set: &SampleSet<'_>,
    features: &[f32],
    k: usize,
    kind: ChoiceKind,
) -> f32 {
    let answers = answer_count(k, kind).min(MAX_ORDERS.max(MAX_CHOICE));
    let mut pbar = [0.0f32; MAX_ORDERS];
    let mut p = [0.0f32; MAX_ORDERS];
    let mut s = [0.0f32; MAX_CHOICE];
    let mut cond = 0.0f32;
    let (beta, d) = (set.beta(), set.dim().max(1));
    for (w, pi) in set.iter() {
        for (sc, phi) in s.iter_mut().zip(features.chunks_exact(d)) {
            *sc = beta * dot(w, phi);
        }
        let pm = p.get_mut(..answers).unwrap_or(&mut []);
        cond += pi * answer_distribution(s.get(..k).unwrap_or(&[]), kind, pm);
        for (b, &q) in pbar.iter_mut().zip(pm.iter()) {
            *b += pi * q;
        }
    }
    let inv = 1.0 / set.total();
    let mut h = 0.0f32;
    for &b in pbar.iter().take(answers) {
        let q = b * inv;
        if q > 0.0 {
            h -= q * log(q);
        }
    }
    (h - cond * inv).max(0.0)
}

/// Gradient of the best-of-K information (nats; [`choice_information`] with
/// [`ChoiceKind::BestOf`]) with respect to the options' features: writes
/// `∂I/∂Φ_e = Σ_m g_me β w_m` to `grad` (row-major `K × dim`, like `features`) and returns
/// `I`. With `P_m = softmax(β w_m·Φ)`, `P̄ = Σ_m π̂_m P_m` and `KL_m = KL(P_m ‖ P̄)`,
/// `g_me = ∂I/∂s_me = π̂_m P_me (ln(P_me/P̄_e) − KL_m)` (differentiating `H(P̄)` and
/// `Σ π̂_m H(P_m)` through the softmax). This is the objective gradient a synthesis of `K`
/// trajectories needs (`∂J/∂Φ_k`, to be pushed back through each trajectory's rollout as the
/// pair synthesis does with `±∂J/∂ψ`); for `K = 2` it is `(∂I/∂ψ, −∂I/∂ψ)` of the pairwise
/// information gain.
///
/// Cost: two passes, `2·M·K·(dim + 1)` multiply-adds and `2·M·K` exponentials and
/// logarithms. Stack under 1 KiB.
///
/// # Errors
/// As [`choice_information`] for best-of-K; [`Error::DimensionMismatch`] unless
/// `grad.len() == features.len()`. `grad` is written only on success.
pub fn choice_information_gradient(
    set: &SampleSet<'_>,
    features: &[f32],
    grad: &mut [f32],
) -> Result<f32> {
    let k = check_options(set, features, ChoiceKind::BestOf)?;
    if grad.len() != features.len() {
        return Err(Error::DimensionMismatch);
    }
    let (beta, d) = (set.beta(), set.dim().max(1));
    let inv = 1.0 / set.total();
    let mut s = [0.0f32; MAX_CHOICE];
    let mut p = [0.0f32; MAX_CHOICE];
    let scores = |w: &[f32], s: &mut [f32; MAX_CHOICE]| {
        for (sc, phi) in s.iter_mut().zip(features.chunks_exact(d)) {
            *sc = beta * dot(w, phi);
        }
    };
    // Pass 1: P̄ and the conditional entropy.
    let mut pbar = [0.0f32; MAX_CHOICE];
    let mut cond = 0.0f32;
    for (w, pi) in set.iter() {
        scores(w, &mut s);
        let pm = p.get_mut(..k).unwrap_or(&mut []);
        cond += pi * answer_distribution(s.get(..k).unwrap_or(&[]), ChoiceKind::BestOf, pm);
        for (b, &q) in pbar.iter_mut().zip(pm.iter()) {
            *b += pi * q;
        }
    }
    let mut lbar = [0.0f32; MAX_CHOICE];
    let mut h = 0.0f32;
    for (l, b) in lbar.iter_mut().zip(pbar.iter_mut()).take(k) {
        *b *= inv;
        *l = if *b > 0.0 { log(*b) } else { 0.0 };
        h -= *b * *l;
    }
    // Pass 2: g_me = π̂_m P_me (ln P_me − ln P̄_e − KL_m), accumulated into Σ_m g_me β w_m.
    grad.iter_mut().for_each(|g| *g = 0.0);
    for (w, pi) in set.iter() {
        scores(w, &mut s);
        let sk = s.get(..k).unwrap_or(&[]);
        let mx = sk.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut z = 0.0f32;
        for (q, &sc) in p.iter_mut().zip(sk) {
            *q = exp(sc - mx);
            z += *q;
        }
        let lz = log(z);
        // ln P_me = s_me − max − ln Z (no log of a probability rounded to zero).
        let mut kl = 0.0f32;
        for ((q, &sc), &l) in p.iter_mut().zip(sk).zip(&lbar) {
            *q /= z;
            kl += *q * (sc - mx - lz - l);
        }
        for (((row, &q), &sc), &l) in grad.chunks_exact_mut(d).zip(p.iter()).zip(sk).zip(&lbar) {
            let g = pi * inv * q * ((sc - mx - lz - l) - kl) * beta;
            for (o, &x) in row.iter_mut().zip(w) {
                *o += g * x;
            }
        }
    }
    Ok((h - cond * inv).max(0.0))
}

/// Greedy choice of a K-way query from `N = features.len()/dim` candidates (row-major,
/// `K = chosen.len()`, `2 ≤ K ≤ N`): the first two options are the best pair by information
/// gain ([`super::best_pair`], exhaustive), then each further option is the candidate that
/// maximises [`choice_information`] of the options so far plus it (first index on ties).
/// The indices are written to `chosen` in the order picked; returns the information of the
/// whole set.
///
/// Cost: `N(N−1)/2` pairwise evaluations plus `Σ_{s=2}^{K−1} (N − s)` evaluations of
/// `s + 1` options (`N ≤ MAX_CANDIDATES`, `K ≤ MAX_CHOICE`).
///
/// # Errors
/// As [`choice_information`] and [`super::best_pair`]; [`Error::InvalidArgument`] for
/// `K < 2` or `K > N`. `chosen` is written only on success.
pub fn greedy_choice(
    set: &SampleSet<'_>,
    features: &[f32],
    kind: ChoiceKind,
    chosen: &mut [usize],
) -> Result<f32> {
    let d = set.dim().max(1);
    let k = chosen.len();
    let max = match kind {
        ChoiceKind::BestOf => MAX_CHOICE,
        ChoiceKind::Ranking => MAX_RANKING_OPTIONS,
    };
    if k > max {
        return Err(Error::CapacityExceeded);
    }
    if features.len().checked_rem(d) != Some(0) {
        return Err(Error::DimensionMismatch);
    }
    let n = features.len() / d;
    if k < 2 || k > n {
        return Err(Error::InvalidArgument);
    }
    let mut rng = crate::rng::Rng::stream(0, crate::rng::StreamId::QUERY);
    let pair = super::best_pair(set, features, super::Acquisition::InformationGain, &mut rng)?;
    let mut picked = [0usize; MAX_CHOICE];
    let mut opts = [0.0f32; MAX_CHOICE * MAX_DIM];
    let (p0, p1) = (pair.first, pair.second);
    picked[0] = p0;
    picked[1] = p1;
    let row = |i: usize| features.get(i * d..(i + 1) * d).unwrap_or(&[]);
    opts.iter_mut()
        .zip(row(p0).iter().chain(row(p1)))
        .for_each(|(o, &v)| *o = v);
    let mut value = choice_information_unchecked(set, opts.get(..2 * d).unwrap_or(&[]), 2, kind);
    for s in 2..k {
        let mut best = (usize::MAX, f32::NEG_INFINITY);
        for c in 0..n {
            if picked.get(..s).is_some_and(|p| p.contains(&c)) {
                continue;
            }
            if let Some(dst) = opts.get_mut(s * d..(s + 1) * d) {
                dst.iter_mut().zip(row(c)).for_each(|(o, &v)| *o = v);
            }
            let f = opts.get(..(s + 1) * d).unwrap_or(&[]);
            let v = choice_information_unchecked(set, f, s + 1, kind);
            if v > best.1 {
                best = (c, v);
            }
        }
        if let Some(p) = picked.get_mut(s) {
            *p = best.0;
        }
        value = best.1;
        if let Some(dst) = opts.get_mut(s * d..(s + 1) * d) {
            dst.iter_mut().zip(row(best.0)).for_each(|(o, &v)| *o = v);
        }
    }
    chosen
        .iter_mut()
        .zip(picked.iter())
        .for_each(|(o, &v)| *o = v);
    Ok(value)
}

/// Information (nats) of asking "which is best?" about one segment of `K =
/// features.len()/dim` options with segment totals `Φ_{1,k}..Φ_{K,k}` (row-major): the
/// selective method (section 5.10) for K-way queries ([`crate::learn::Learner::choice_segment`]).
/// For `K = 2` it is [`super::information_gain`] of `ψ_k = Φ_{1,k} − Φ_{2,k}` (the bits of
/// the pair's selective path, [`super::best_segment`]), else [`choice_information`] with
/// [`ChoiceKind::BestOf`].
///
/// # Errors
/// As [`choice_information`] (`K = 2`: as [`super::information_gain`]).
pub fn segment_choice_information(set: &SampleSet<'_>, features: &[f32]) -> Result<f32> {
    let d = set.dim().max(1);
    if features.len() == 2 * d {
        let mut psi = [0.0f32; MAX_DIM];
        let psi = psi.get_mut(..d).ok_or(Error::DimensionMismatch)?;
        for ((p, a), b) in psi
            .iter_mut()
            .zip(features)
            .zip(features.get(d..).unwrap_or(&[]))
        {
            *p = a - b;
        }
        return super::information_gain(set, psi);
    }
    choice_information(set, features, ChoiceKind::BestOf)
}

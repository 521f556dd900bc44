//! Acquisition functions on a candidate query `ψ` (section 5.4 and 5.10).
//!
//! With `z_m = β·w_m·ψ`, `p_m = σ(z_m)` (eq. 5.7 for `I = +1`) and `p̄ = Σ_m π_m p_m`:
//! - **information gain** (default): `I(w; answer) = H(p̄) − Σ_m π_m H(p_m)` in nats
//!   (`0 ≤ I ≤ ln 2`, `I(0) = 0`); algebraically equal to Bıyık et al.'s
//!   `Σ_m π_m Σ_a P(a|w_m) ln(P(a|w_m)/P̄(a))` ([`information_gain_kl_form`]);
//! - **volume removal** (Sadigh et al. 2017, thesis eq. 5.8 and 5.11):
//!   `min(E[1 − f_ψ(w)], E[1 − f_{−ψ}(w)])` with `f_ψ(w) = min(1, exp(β·w·ψ))`.
//!   **Why not the logistic `f`**: with `f = σ` the two terms are `P̄(−)` and `P̄(+)`, whose
//!   minimum is at most ½ and equals ½ exactly at the trivial query `ψ = 0` (two identical
//!   trajectories, every `w` answers at random) — the global maximum is a useless question,
//!   and an optimiser drifts to near-identical trajectories. Sadigh's `min(1, e^x)` is not a
//!   probability, but it gives `VR(0) = 0`. Information gain has neither problem;
//! - **random**: a uniform score (a uniformly random query over a candidate set);
//! - **joint information** of a `K`-segment query (all `K` answers, eq. 5.12):
//!   `I(w; I_1..I_K) = H(P(a)) − Σ_k Σ_m π_m H(p_mk)` with
//!   `P(a) = Σ_m π_m Π_k P(a_k | w_m)` over the `2^K` answer patterns (`K ≤ 8`), bounded by
//!   `max_k I_k ≤ joint ≤ min(Σ_k I_k, K ln 2, ln M)`;
//! - **smart segment query** (section 5.10): ask only `argmax_k I_k` ([`best_segment`]), or a
//!   greedy set of the most informative segments by joint information ([`greedy_segments`]).
//!
//! Queries may be zero (then `I = 0`); they must be finite with norm at most
//! [`crate::reward::MAX_PSI_NORM`].

use crate::features::FEATURES;
use crate::math::exp::exp;
use crate::math::kernel::{combine, dot, LANES};
use crate::math::log::{log, log1p_unit};
use crate::math::special::{binary_entropy, log_sigmoid, sigmoid};
use crate::reward::{check_psi, SampleSet, MAX_DIM};
use crate::rng::Rng;
use crate::{Error, Result};
use core::f32::consts::LN_2;
use libm::expm1f;

/// Largest number of segments of one joint-information evaluation (`2^8 = 256` answer
/// patterns).
pub const MAX_JOINT_SEGMENTS: usize = 8;
/// Largest number of segment queries passed to [`greedy_segments`] / [`best_segment`] /
/// [`segment_information`].
pub const MAX_SEGMENTS: usize = 64;

/// Particles per block of the information-gain loops ([`LogisticBlock`]; stack scratch
/// `4·IG_BLOCK` floats = 512 B).
const IG_BLOCK: usize = 32;

/// Particles per block of the joint-information enumeration (scratch
/// `2·BLOCK·MAX_JOINT_SEGMENTS + 256` floats = 2 KiB, [`JointBlocks`]).
const BLOCK: usize = 16;

/// The acquisition objectives: the one enumeration of the library (the C ABI's
/// `CONSIM_ACQUISITION_*` codes are [`Acquisition::code`]). Each objective's value and
/// gradient are dispatched by the enum: [`Acquisition::score`] (values, this file) and
/// [`Acquisition::gradient`] ([`super::psi_gradient`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Acquisition {
    /// Information gain `H(p̄) − Σ π_m H(p_m)` (default). Code 0.
    InformationGain = 0,
    /// Sadigh's volume removal with `f = min(1, exp(β w·ψ))`. Code 1.
    VolumeRemoval = 1,
    /// A uniform random score in `[0, 1)` (no gradient). Code 2.
    Random = 2,
    /// Joint information of the `K` segment answers of a segmented query (eq. 5.12); on one
    /// query (`K = 1`) it is the information gain. Code 3.
    JointInformation = 3,
}

impl Acquisition {
    /// The objective of code `id` (0..=3), `None` otherwise.
    pub const fn from_u32(id: u32) -> Option<Acquisition> {
        match id {
            0 => Some(Acquisition::InformationGain),
            1 => Some(Acquisition::VolumeRemoval),
            2 => Some(Acquisition::Random),
            3 => Some(Acquisition::JointInformation),
            _ => None,
        }
    }

    /// The code of the objective (the inverse of [`Acquisition::from_u32`]).
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// Scores the query `psis` (see the module documentation): one `ψ` (`dim` floats) for
    /// information gain, volume removal and random, `K = psis.len()/dim ≤ 8` segment
    /// queries for joint information. `rng` is used only by [`Acquisition::Random`] (one
    /// uniform).
    ///
    /// # Errors
    /// As [`information_gain`] / [`joint_information`].
    pub fn score(self, set: &SampleSet<'_>, psis: &[f32], rng: &mut Rng) -> Result<f32> {
        match self {
            Acquisition::JointInformation => joint_information(set, psis),
            _ => {
                check_psi(psis, set.dim(), true)?;
                Ok(self.score_unchecked(set, psis, rng))
            }
        }
    }

    /// [`Acquisition::score`] of one checked `ψ` (`dim` floats).
    pub(crate) fn score_unchecked(self, set: &SampleSet<'_>, psi: &[f32], rng: &mut Rng) -> f32 {
        match self {
            Acquisition::InformationGain => ig(set, psi),
            Acquisition::VolumeRemoval => vr(set, psi),
            Acquisition::Random => rng.uniform(),
            Acquisition::JointInformation => joint_unchecked(set, psi, &[0]),
        }
    }
}

/// `(σ(z), σ(−z), H(σ(z)))` from one exponential `e = exp(−|z|)`: bit-identical to
/// `sigmoid(z)`, `sigmoid(−z)` and `binary_entropy_logit(z)` of [`crate::math::special`]
/// (the same expressions with the shared `e`; tested), at half the transcendental cost.
/// Branch-free (the core's `exp` and `log1p` kernels, the sign as a select), so a loop of it
/// vectorises.
#[inline(always)]
fn logistic_terms(z: f32) -> (f32, f32, f32) {
    let a = z.abs();
    let e = exp(-a);
    let big = 1.0 / (1.0 + e);
    let small = e / (1.0 + e);
    let h = log1p_unit(e) + a * small;
    if z >= 0.0 {
        (big, small, h)
    } else {
        (small, big, h)
    }
}

/// The logits `z_m = β·w_m·ψ` of up to [`IG_BLOCK`] particles and their
/// [`logistic_terms`]: the products `w_m·ψ = Σ_k w_mk ψ_k` first (in index order `k`: at
/// `d = 5` five multiply-adds, where [`dot`]'s lane tree takes twelve additions; the rows
/// are independent chains), then the logistic terms of the whole block in one branch-free
/// pass (vectorised on x86-64; the same bits in scalar code on Cortex-M).
struct LogisticBlock {
    z: [f32; IG_BLOCK],
    sp: [f32; IG_BLOCK],
    sm: [f32; IG_BLOCK],
    h: [f32; IG_BLOCK],
}

impl LogisticBlock {
    fn new() -> LogisticBlock {
        LogisticBlock {
            z: [0.0; IG_BLOCK],
            sp: [0.0; IG_BLOCK],
            sm: [0.0; IG_BLOCK],
            h: [0.0; IG_BLOCK],
        }
    }

    /// Fills the block from the rows of `wb` (at most `IG_BLOCK` rows of `dim`; the logits
    /// past the last row are those of zero rows).
    #[inline]
    fn fill(&mut self, wb: &[f32], dim: usize, psi: &[f32], beta: f32) {
        /// `z_m = β Σ_k w_mk ψ_k` (index order) for the rows `rows`.
        #[inline(always)]
        fn logits<'a>(
            z: &mut [f32; IG_BLOCK],
            rows: impl Iterator<Item = &'a [f32]>,
            psi: &[f32],
            beta: f32,
        ) {
            for (z, w) in z.iter_mut().zip(rows) {
                let mut acc = 0.0f32;
                for (&wk, &pk) in w.iter().zip(psi) {
                    acc += wk * pk;
                }
                *z = beta * acc;
            }
        }
        // At d = FEATURES the row length is a constant: the products unroll (the same
        // operations in the same order as the general loop).
        if dim == FEATURES {
            logits(&mut self.z, wb.chunks_exact(FEATURES), psi, beta);
        } else {
            logits(&mut self.z, wb.chunks_exact(dim.max(1)), psi, beta);
        }
        for (((&z, sp), sm), h) in self
            .z
            .iter()
            .zip(self.sp.iter_mut())
            .zip(self.sm.iter_mut())
            .zip(self.h.iter_mut())
        {
            (*sp, *sm, *h) = logistic_terms(z);
        }
    }
}

/// `I = Σ_m π_m (ln 2 − H(p_m)) − (ln 2 − H(p̄))`: the same quantity as
/// `H(p̄) − Σ π_m H(p_m)`, written as the difference of two non-negative "entropy gaps" so that
/// `ψ = 0` gives exactly 0 (every gap is exactly 0 and `p̄ = (½Σπ)/Σπ = ½` exactly).
pub(crate) fn ig(set: &SampleSet<'_>, psi: &[f32]) -> f32 {
    let (samples, weights, dim) = (set.samples(), set.weights(), set.dim());
    let (beta, total) = (set.beta(), set.total());
    // Particle m adds to lane m % LANES (blocks are whole multiples of LANES); the lanes
    // are combined in the fixed tree of `math::kernel`.
    let mut pbar = [0.0f32; LANES];
    let mut gap = [0.0f32; LANES];
    let mut block = LogisticBlock::new();
    for (wb, pb) in samples
        .chunks((IG_BLOCK * dim).max(1))
        .zip(weights.chunks(IG_BLOCK))
    {
        block.fill(wb, dim, psi, beta);
        lane_sums(&mut pbar, pb, &block.sp, |p, sp| p * sp);
        lane_sums(&mut gap, pb, &block.h, |p, h| p * (LN_2 - h));
    }
    let (pbar, gap) = (combine(pbar), combine(gap));
    (gap / total - (LN_2 - binary_entropy(pbar / total))).max(0.0)
}

fn vr(set: &SampleSet<'_>, psi: &[f32]) -> f32 {
    let inv = 1.0 / set.total();
    let beta = set.beta();
    // 1 − min(1, e^{z}) = −expm1(min(z, 0)).
    let mut plus = 0.0f32;
    let mut minus = 0.0f32;
    for (w, p) in set.iter() {
        // Only one branch is non-zero: expm1(0) = 0.
        let z = beta * dot(w, psi);
        if z < 0.0 {
            plus += p * -expm1f(z);
        } else {
            minus += p * -expm1f(-z);
        }
    }
    (plus * inv).min(minus * inv)
}

/// Information gain `I(w; answer) = H(p̄) − Σ_m π_m H(p_m)` of the query `ψ` in nats, with
/// `p_m = σ(β·w_m·ψ)` (sections 5.4 and 5.10; the default acquisition). `0 ≤ I ≤ ln 2`
/// (negative round-off is clamped to 0) and `I = 0` for `ψ = 0`.
///
/// Cost: `M·(dim + 1)` multiply-adds, `M` sigmoids and `M` binary entropies.
///
/// # Errors
/// [`Error::InvalidArgument`] (`‖ψ‖ > MAX_PSI_NORM`), [`Error::DimensionMismatch`]
/// (`ψ.len() ≠ dim`), [`Error::NonFinite`] (NaN/±∞ in `ψ`); the sample set was checked by
/// [`SampleSet::new`].
pub fn information_gain(set: &SampleSet<'_>, psi: &[f32]) -> Result<f32> {
    check_psi(psi, set.dim(), true)?;
    Ok(ig(set, psi))
}

/// The information gain in Bıyık et al.'s (2019) form,
/// `Σ_m π_m Σ_{a=±1} P(a|w_m) ln(P(a|w_m) / P̄(a))` with `P̄(a) = Σ_m π_m P(a|w_m)`: the same
/// quantity as [`information_gain`] by another route (a cross-check; twice the cost).
///
/// # Errors
/// As [`information_gain`].
pub fn information_gain_kl_form(set: &SampleSet<'_>, psi: &[f32]) -> Result<f32> {
    let (inv, beta) = (1.0 / set.total(), set.beta());
    check_psi(psi, set.dim(), true)?;
    let (mut pp, mut pm) = (0.0f32, 0.0f32);
    for (w, p) in set.iter() {
        let z = beta * dot(w, psi);
        pp += p * sigmoid(z);
        pm += p * sigmoid(-z);
    }
    let (lp, lm) = (log(pp * inv), log(pm * inv));
    let mut s = 0.0f32;
    for (w, p) in set.iter() {
        let z = beta * dot(w, psi);
        let (a, b) = (log_sigmoid(z), log_sigmoid(-z));
        let mut t = 0.0f32;
        if pp > 0.0 {
            t += sigmoid(z) * (a - lp);
        }
        if pm > 0.0 {
            t += sigmoid(-z) * (b - lm);
        }
        s += p * t;
    }
    Ok((s * inv).max(0.0))
}

/// Information gain and its gradient with respect to `ψ` (for query synthesis by
/// trajectory optimisation, section 5.4 eq. 5.10):
/// `∂I/∂ψ = β Σ_m π_m (z_m − logit p̄) σ(z_m) σ(−z_m) w_m` (using `H'(p) = −logit p`),
/// written to `grad` (`dim` floats). Returns `I` (as [`information_gain`], unclamped
/// round-off aside).
///
/// # Errors
/// As [`information_gain`]; [`Error::DimensionMismatch`] unless `grad.len() == dim`. `grad`
/// is written only on success.
pub fn information_gain_gradient(
    set: &SampleSet<'_>,
    psi: &[f32],
    grad: &mut [f32],
) -> Result<f32> {
    check_psi(psi, set.dim(), true)?;
    if grad.len() != set.dim() {
        return Err(Error::DimensionMismatch);
    }
    let mut g = [0.0f32; MAX_DIM];
    let value = ig_with_gradient(set, psi, &mut g);
    for (o, &gj) in grad.iter_mut().zip(&g) {
        *o = gj;
    }
    Ok(value)
}

/// [`information_gain_gradient`] without input checks (the caller has checked `ψ`), writing `∂I/∂ψ` into the first `dim` entries of
/// `grad`, in **one pass** over the samples with one `exp` and one `log1p` per sample: with
/// `s_m = σ(z_m) σ(−z_m)`, `∂I/∂ψ = β (Σ π_m z_m s_m w_m − logit p̄ · Σ π_m s_m w_m) / Σπ`
/// (the gradient's sum split at `logit p̄`, which needs every sample first). The value is
/// bit-identical to [`information_gain`].
pub(crate) fn ig_with_gradient(set: &SampleSet<'_>, psi: &[f32], grad: &mut [f32; MAX_DIM]) -> f32 {
    let (samples, weights, dim) = (set.samples(), set.weights(), set.dim());
    let (beta, total) = (set.beta(), set.total());
    // The scalar sums in lanes as in `ig` (the same bits for the value).
    let (mut pp, mut pm, mut gap) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
    let mut a = [0.0f32; MAX_DIM];
    let mut b = [0.0f32; MAX_DIM];
    let mut block = LogisticBlock::new();
    for (wb, pb) in samples
        .chunks((IG_BLOCK * dim).max(1))
        .zip(weights.chunks(IG_BLOCK))
    {
        block.fill(wb, dim, psi, beta);
        // Each sum below gets the same terms in the same (sample) order as one loop over
        // the samples doing all of them would: the loops are split so that each vectorises.
        lane_sums(&mut pp, pb, &block.sp, |p, sp| p * sp);
        lane_sums(&mut pm, pb, &block.sm, |p, sm| p * sm);
        lane_sums(&mut gap, pb, &block.h, |p, h| p * (LN_2 - h));
        // Then, in place (σ(±z) are no longer needed): sp ← c_s = π σ(z)σ(−z), sm ← c_z = c_s z.
        let terms = block
            .z
            .iter()
            .zip(block.sp.iter_mut().zip(block.sm.iter_mut()));
        for (&p, (&z, (sp, sm))) in pb.iter().zip(terms) {
            let c = p * (*sp * *sm);
            (*sp, *sm) = (c, c * z);
        }
        let (cs, cz) = (&block.sp, &block.sm);
        // At d = FEATURES the row length is a constant: the running sums stay in registers.
        if let (FEATURES, Some(a5), Some(b5)) = (dim, a.get_mut(..FEATURES), b.get_mut(..FEATURES))
        {
            moment_sums(a5, b5, wb.chunks_exact(FEATURES), cz, cs);
        } else {
            moment_sums(&mut a, &mut b, wb.chunks_exact(dim.max(1)), cz, cs);
        }
    }
    let (pp, pm, gap) = (combine(pp), combine(pm), combine(gap));
    let logit = if pp > 0.0 && pm > 0.0 {
        log(pp) - log(pm)
    } else {
        0.0
    };
    for ((o, &aj), &bj) in grad.iter_mut().zip(&a).zip(&b).take(dim) {
        *o = beta * (aj - logit * bj) / total;
    }
    (gap / total - (LN_2 - binary_entropy(pp / total))).max(0.0)
}

/// `acc[m % LANES] += term(p_m, t_m)` over the block's weights `pb` (at most [`IG_BLOCK`],
/// a multiple of `LANES` except in the last block) and per-sample values `t`, in sample
/// order: whole chunks of `LANES` as one vector operation, the tail element by element.
#[inline(always)]
fn lane_sums(
    acc: &mut [f32; LANES],
    pb: &[f32],
    t: &[f32; IG_BLOCK],
    term: impl Fn(f32, f32) -> f32,
) {
    #[inline(always)]
    fn add(acc: &mut [f32; LANES], p8: &[f32], t8: &[f32], term: &impl Fn(f32, f32) -> f32) {
        for ((l, &p), &v) in acc.iter_mut().zip(p8).zip(t8) {
            *l += term(p, v);
        }
    }
    for (p8, t8) in pb.chunks(LANES).zip(t.chunks_exact(LANES)) {
        // A whole chunk with its length known (one vector operation), or the tail.
        match <&[f32; LANES]>::try_from(p8) {
            Ok(full) => add(acc, full, t8, &term),
            Err(_) => add(acc, p8, t8, &term),
        }
    }
}

/// `a += Σ_m cz_m w_m` and `b += Σ_m cs_m w_m` over the block's `rows` (`w_m`, `a.len()`
/// floats used of each), in row order.
#[inline(always)]
fn moment_sums<'a>(
    a: &mut [f32],
    b: &mut [f32],
    rows: impl Iterator<Item = &'a [f32]>,
    cz: &[f32; IG_BLOCK],
    cs: &[f32; IG_BLOCK],
) {
    for ((w, &czm), &csm) in rows.zip(cz).zip(cs) {
        for ((x, y), &wj) in a.iter_mut().zip(b.iter_mut()).zip(w) {
            *x += czm * wj;
            *y += csm * wj;
        }
    }
}

/// Sadigh's volume removal `min(E[1 − f_ψ(w)], E[1 − f_{−ψ}(w)])` with
/// `f_ψ(w) = min(1, exp(β·w·ψ))` (thesis eq. 5.8, 5.11; `0 ≤ VR < 1`, `VR(0) = 0`). See the
/// module documentation for why the logistic `f` must not be used here.
///
/// # Errors
/// As [`information_gain`].
pub fn volume_removal(set: &SampleSet<'_>, psi: &[f32]) -> Result<f32> {
    check_psi(psi, set.dim(), true)?;
    Ok(vr(set, psi))
}

fn check_segments(psis: &[f32], dim: usize, max: usize) -> Result<usize> {
    if psis.is_empty() || psis.len() % dim.max(1) != 0 {
        return Err(Error::DimensionMismatch);
    }
    let k = psis.len() / dim.max(1);
    if k > max {
        return Err(Error::CapacityExceeded);
    }
    for psi in psis.chunks_exact(dim.max(1)) {
        check_psi(psi, dim, true)?;
    }
    Ok(k)
}

/// Per-segment information gains `I_k` of `K = out.len()` segment queries `ψ_k` (row-major in
/// `psis`; section 5.10), written to `out`.
///
/// # Errors
/// As [`information_gain`]; [`Error::DimensionMismatch`] unless `psis.len() == K·dim` with
/// `K ≥ 1`; [`Error::CapacityExceeded`] if `K > MAX_SEGMENTS`. `out` is written only on
/// success.
pub fn segment_information(set: &SampleSet<'_>, psis: &[f32], out: &mut [f32]) -> Result<()> {
    let dim = set.dim();
    let k = check_segments(psis, dim, MAX_SEGMENTS)?;
    if out.len() != k {
        return Err(Error::DimensionMismatch);
    }
    for (o, psi) in out.iter_mut().zip(psis.chunks_exact(dim.max(1))) {
        *o = ig(set, psi);
    }
    Ok(())
}

/// The "smart segment query" of section 5.10: the segment `k* = argmax_k I_k` (first index
/// on ties) and its information gain.
///
/// # Errors
/// As [`segment_information`].
pub fn best_segment(set: &SampleSet<'_>, psis: &[f32]) -> Result<(usize, f32)> {
    let dim = set.dim();
    check_segments(psis, dim, MAX_SEGMENTS)?;
    let mut best = (0usize, f32::NEG_INFINITY);
    for (k, psi) in psis.chunks_exact(dim.max(1)).enumerate() {
        let v = ig(set, psi);
        if v > best.1 {
            best = (k, v);
        }
    }
    Ok(best)
}

/// The arrays of one joint-information evaluation ([`joint_unchecked_in`]): the answer
/// pattern probabilities `P(a)` and one block of per-sample answer probabilities
/// (`256 + 2·BLOCK·MAX_JOINT_SEGMENTS` floats = 2 KiB). Their content between calls is
/// scratch.
#[derive(Clone, Debug)]
pub(crate) struct JointBlocks {
    pa: [f32; 1 << MAX_JOINT_SEGMENTS],
    sp: [[f32; MAX_JOINT_SEGMENTS]; BLOCK],
    sn: [[f32; MAX_JOINT_SEGMENTS]; BLOCK],
}

impl JointBlocks {
    /// All zero.
    pub(crate) const BLANK: JointBlocks = JointBlocks {
        pa: [0.0; 1 << MAX_JOINT_SEGMENTS],
        sp: [[0.0; MAX_JOINT_SEGMENTS]; BLOCK],
        sn: [[0.0; MAX_JOINT_SEGMENTS]; BLOCK],
    };
}

/// Joint information of the segments `subset` of the segment queries in `psis` (all
/// answered; eq. 5.12): `H(P(a)) − Σ_k Σ_m π_m H(p_mk)` over the `2^{|subset|}` answer
/// patterns. Its 2 KiB of arrays on the stack; [`joint_unchecked_in`] takes them from the
/// caller.
#[inline(never)]
pub(crate) fn joint_unchecked(set: &SampleSet<'_>, psis: &[f32], subset: &[usize]) -> f32 {
    let mut blocks = JointBlocks::BLANK;
    joint_unchecked_in(set, psis, subset, &mut blocks)
}

/// [`joint_unchecked`] with its arrays in `blocks` (same bits).
pub(crate) fn joint_unchecked_in(
    set: &SampleSet<'_>,
    psis: &[f32],
    subset: &[usize],
    blocks: &mut JointBlocks,
) -> f32 {
    let (samples, weights, dim) = (set.samples(), set.weights(), set.dim());
    let (beta, inv) = (set.beta(), 1.0 / set.total());
    let k = subset.len();
    let patterns = 1usize << k;
    let JointBlocks { pa, sp, sn } = blocks;
    pa.fill(0.0);
    let mut cond = 0.0f32;
    for (wb, pb) in samples
        .chunks((BLOCK * dim).max(1))
        .zip(weights.chunks(BLOCK))
    {
        for (((w, &p), spb), snb) in wb
            .chunks_exact(dim.max(1))
            .zip(pb)
            .zip(sp.iter_mut())
            .zip(sn.iter_mut())
        {
            for ((&s, spj), snj) in subset.iter().zip(spb.iter_mut()).zip(snb.iter_mut()) {
                let psi = psis.get(s * dim..(s + 1) * dim).unwrap_or(&[]);
                let (a, b, h) = logistic_terms(beta * dot(w, psi));
                *spj = a;
                *snj = b;
                cond += p * h;
            }
        }
        for (a, acc_out) in pa.iter_mut().enumerate().take(patterns) {
            let mut acc = 0.0f32;
            for ((&p, spb), snb) in pb.iter().zip(sp.iter()).zip(sn.iter()) {
                let mut prod = p;
                for (j, (&x, &y)) in spb.iter().zip(snb.iter()).take(k).enumerate() {
                    prod *= if (a >> j) & 1 == 1 { x } else { y };
                }
                acc += prod;
            }
            *acc_out += acc;
        }
    }
    let mut h = 0.0f32;
    for &p in pa.iter().take(patterns) {
        let q = p * inv;
        if q > 0.0 {
            h -= q * log(q);
        }
    }
    (h - cond * inv).max(0.0)
}

/// Joint information `I(w; I_1..I_K)` of all `K = psis.len()/dim ≤ 8` segment answers of a
/// segmented query (eq. 5.12), in nats, by exact enumeration of the `2^K` answer patterns.
/// Satisfies `max_k I_k ≤ joint ≤ min(Σ_k I_k, K ln 2, ln M)` up to round-off.
///
/// Cost: `M·K·(dim + 1)` multiply-adds, `3·M·K` transcendental functions and `M·K·2^K`
/// multiplications. Stack: about 2 KiB.
///
/// # Errors
/// As [`segment_information`], with [`Error::CapacityExceeded`] for `K > MAX_JOINT_SEGMENTS`.
pub fn joint_information(set: &SampleSet<'_>, psis: &[f32]) -> Result<f32> {
    let mut blocks = JointBlocks::BLANK;
    joint_information_in(set, psis, &mut blocks)
}

/// [`joint_information`] with its arrays in `blocks` (same bits).
pub(crate) fn joint_information_in(
    set: &SampleSet<'_>,
    psis: &[f32],
    blocks: &mut JointBlocks,
) -> Result<f32> {
    let k = check_segments(psis, set.dim(), MAX_JOINT_SEGMENTS)?;
    let all = [0usize, 1, 2, 3, 4, 5, 6, 7];
    Ok(joint_unchecked_in(
        set,
        psis,
        all.get(..k).unwrap_or(&all),
        blocks,
    ))
}

/// Joint information of the answers to the segments listed in `subset` (distinct indices
/// into the `K = psis.len()/dim ≤ MAX_SEGMENTS` segment queries; `1 ≤ |subset| ≤ 8`).
///
/// # Errors
/// As [`joint_information`]; [`Error::InvalidArgument`] for an empty subset, an index out of
/// range or a repeated index.
pub fn joint_information_of(set: &SampleSet<'_>, psis: &[f32], subset: &[usize]) -> Result<f32> {
    let k = check_segments(psis, set.dim(), MAX_SEGMENTS)?;
    if subset.is_empty() || subset.len() > MAX_JOINT_SEGMENTS {
        return Err(if subset.is_empty() {
            Error::InvalidArgument
        } else {
            Error::CapacityExceeded
        });
    }
    for (i, &s) in subset.iter().enumerate() {
        if s >= k || subset.iter().take(i).any(|&t| t == s) {
            return Err(Error::InvalidArgument);
        }
    }
    Ok(joint_unchecked(set, psis, subset))
}

/// Greedy choice of `r = chosen.len()` segments (`1 ≤ r ≤ min(K, 8)`) to ask about: at each
/// step adds the segment that maximises the joint information of the chosen set (first index
/// on ties). Joint information is monotone submodular in the set, so this is within
/// `1 − 1/e` of the best `r`-set. The chosen indices are written in the order picked; returns
/// the joint information of the whole chosen set. With `r = 1` this is [`best_segment`].
///
/// Cost: at most `Σ_{s=1..r} (K − s + 1)` joint evaluations of `s` segments.
///
/// # Errors
/// As [`joint_information_of`]; [`Error::InvalidArgument`] if `r = 0` or `r > K`. `chosen`
/// is written only on success.
pub fn greedy_segments(set: &SampleSet<'_>, psis: &[f32], chosen: &mut [usize]) -> Result<f32> {
    let k = check_segments(psis, set.dim(), MAX_SEGMENTS)?;
    let r = chosen.len();
    if r == 0 || r > k {
        return Err(Error::InvalidArgument);
    }
    if r > MAX_JOINT_SEGMENTS {
        return Err(Error::CapacityExceeded);
    }
    let mut picked = [0usize; MAX_JOINT_SEGMENTS];
    let mut value = 0.0f32;
    for s in 0..r {
        let mut best = (usize::MAX, f32::NEG_INFINITY);
        for cand in 0..k {
            if picked[..s].contains(&cand) {
                continue;
            }
            picked[s] = cand;
            let v = joint_unchecked(set, psis, &picked[..=s]);
            if v > best.1 {
                best = (cand, v);
            }
        }
        picked[s] = best.0;
        value = best.1;
    }
    chosen.copy_from_slice(&picked[..r]);
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::special::binary_entropy_logit;

    #[test]
    fn fused_logistic_terms_are_bit_identical_to_the_special_functions() {
        let mut z = -120.0f32;
        while z < 120.0 {
            for v in [z, -z, z * 1.0e-3, 0.0, -0.0] {
                let (a, b, h) = logistic_terms(v);
                assert_eq!(a.to_bits(), sigmoid(v).to_bits(), "σ({v})");
                assert_eq!(b.to_bits(), sigmoid(-v).to_bits(), "σ(−{v})");
                assert_eq!(h.to_bits(), binary_entropy_logit(v).to_bits(), "H({v})");
            }
            z += 0.0137;
        }
    }

    /// The information gain and gradient as one loop over the samples doing every sum in
    /// turn (the formulation before the loops were split; an independent reference for the
    /// order of every addition).
    fn ig_with_gradient_one_loop(set: &SampleSet<'_>, psi: &[f32]) -> (f32, [f32; MAX_DIM]) {
        let (dim, beta, total) = (set.dim(), set.beta(), set.total());
        let (mut pp, mut pm, mut gap) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
        let (mut a, mut b) = ([0.0f32; MAX_DIM], [0.0f32; MAX_DIM]);
        for (m, (w, p)) in set.iter().enumerate() {
            let mut acc = 0.0f32;
            for (&wk, &pk) in w.iter().zip(psi) {
                acc += wk * pk;
            }
            let z = beta * acc;
            let (sp, sm, h) = logistic_terms(z);
            pp[m % LANES] += p * sp;
            pm[m % LANES] += p * sm;
            gap[m % LANES] += p * (LN_2 - h);
            let cs = p * (sp * sm);
            let cz = cs * z;
            for j in 0..dim {
                a[j] += cz * w[j];
                b[j] += cs * w[j];
            }
        }
        let (pp, pm, gap) = (combine(pp), combine(pm), combine(gap));
        let logit = if pp > 0.0 && pm > 0.0 {
            log(pp) - log(pm)
        } else {
            0.0
        };
        let mut g = [0.0f32; MAX_DIM];
        for j in 0..dim {
            g[j] = beta * (a[j] - logit * b[j]) / total;
        }
        (
            (gap / total - (LN_2 - binary_entropy(pp / total))).max(0.0),
            g,
        )
    }

    #[test]
    fn split_loops_are_bit_identical_to_one_loop() {
        let mut rng = Rng::from_seed(5);
        // Dimensions on both paths (FEATURES and the padded one), sample counts that end
        // mid-lane and mid-block.
        for (dim, m) in [
            (5, 1000),
            (5, 37),
            (5, 1),
            (2, 70),
            (7, 33),
            (16, 65),
            (1, 8),
        ] {
            let w: std::vec::Vec<f32> = (0..dim * m).map(|_| rng.normal()).collect();
            let pi: std::vec::Vec<f32> = (0..m).map(|_| rng.uniform_in(0.1, 2.0)).collect();
            let set = SampleSet::new(&w, &pi, dim, 1.3).unwrap();
            for _ in 0..20 {
                let psi: std::vec::Vec<f32> = (0..dim).map(|_| rng.uniform_in(-2.0, 2.0)).collect();
                let mut g = [0.0f32; MAX_DIM];
                let v = ig_with_gradient(&set, &psi, &mut g);
                let (v_ref, g_ref) = ig_with_gradient_one_loop(&set, &psi);
                assert_eq!(v.to_bits(), v_ref.to_bits(), "dim {dim} M {m}");
                assert_eq!(
                    g.map(f32::to_bits),
                    g_ref.map(f32::to_bits),
                    "dim {dim} M {m}"
                );
                assert_eq!(ig(&set, &psi).to_bits(), v_ref.to_bits(), "dim {dim} M {m}");
            }
        }
    }
}

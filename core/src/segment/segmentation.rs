//! Temporal segmentation of a trajectory pair (thesis §5.7–5.8; Buchin et al. 2011).
//!
//! A segmentation of an `n`-step trajectory is a sequence of segment ends
//! `0 < e_0 < e_1 < … < e_{K−1} = n`; segment `k` holds the steps `[e_{k−1}, e_k)` (with
//! `e_{−1} = 0`), so the segments partition the steps and per-step features add up
//! (`Σ_k Φ_k = Φ`, see [`features`](super::features)). Because the two trajectories of a query
//! are sampled at the same times, a *common* segmentation cuts both at the same steps, and the
//! user answers about segment `k` of A against segment `k` of B (§5.8).
//!
//! Two ways to obtain a common segmentation ([`PairMode`]):
//! - [`PairMode::Joint`] (default): one greedy scan that requires the criterion on **both**
//!   trajectories at once. The joint criterion is a conjunction of decreasing-monotone range
//!   criteria, so greedy ("extend the segment while the criterion holds, cut before the first
//!   sample that breaks it") gives the **minimum number of common segments**, each valid on
//!   both trajectories and maximal (proof: "greedy stays ahead" — if greedy's `i`-th cut is not
//!   before an optimal solution's `i`-th cut, the next optimal segment, shortened at its start,
//!   is still valid, so greedy's next cut is not before the optimum's next cut either).
//!   O(n·A) time, O(1) memory.
//! - [`PairMode::ThesisRule`]: the thesis' rule — segment A and B separately and apply the cuts
//!   of the trajectory with more segments (A on a tie) to both. Kept for comparison: its
//!   segments may break the criterion on the other trajectory (see [`count_invalid`]).
//!
//! **Minimum segment length** `L` (steps): segments shorter than `L` are not allowed. Together
//! with a range criterion this is no longer decreasing monotone, so greedy is not optimal;
//! instead an exact O(n) dynamic programme is used. With `lo(j)` the smallest start `i` such
//! that the steps `[i, j)` satisfy the criterion (`lo` never decreases in `j`),
//! `best[j] = 1 + min_{i ∈ [lo(j), j−L]} best[i]`, `best[0] = 0`; both window ends only move
//! right, so monotone deques give `lo(j)` and the window minimum in amortised O(1). It needs a
//! caller workspace of [`work_len`] words. A minimum length can make the problem infeasible.
//!
//! **Maximum number of segments** `K_max`: greedy's (or the DP's) count is the minimum for the
//! given tolerances, so when it exceeds `K_max` (or the problem is infeasible) the tolerances
//! are relaxed towards the full range of the pair ([`Criterion::relaxed`]) and the smallest
//! relaxation meeting `K_max` is found by bisection ([`BISECTION_STEPS`] steps; the count is
//! non-increasing in the tolerances). The segmentation records the criterion it satisfies.
//!
//! The number of segments is bounded by the const generic capacity `K` of [`Segmentation`].

use super::attribute::{
    validate_trajectory, AttributeStream, AttributeValues, State, ATTRIBUTE_COUNT,
};
use super::criterion::{Criterion, RangeWindow};
use crate::{Error, Result};
use core::ops::Range;

/// Number of bisection steps on the tolerance relaxation when a maximum number of segments is
/// configured: the relaxation parameter is located to within `2^−24` of the full range.
/// Each step runs one segmentation pass, so the worst-case cost is `(BISECTION_STEPS + 3)`
/// passes of O(n).
pub const BISECTION_STEPS: u32 = 24;

/// Words of workspace per step for the minimum-length dynamic programme.
const WORK_PER_STEP: usize = 21;

/// Number of attribute series a pair has (2 trajectories × [`ATTRIBUTE_COUNT`]).
const SERIES: usize = 2 * ATTRIBUTE_COUNT;

/// How a pair of trajectories gets its common segmentation (thesis §5.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum PairMode {
    /// One greedy scan with the criterion required on both trajectories: the minimum number of
    /// common segments, all valid on both.
    #[default]
    Joint,
    /// The thesis' rule: segment each trajectory alone, then apply the cuts of the one with more
    /// segments (A on a tie) to both. Segments may break the criterion on the other trajectory.
    ThesisRule,
}

/// Configuration of a segmentation (thesis §5.7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentConfig {
    /// The criterion every segment must satisfy (on both trajectories in [`PairMode::Joint`]).
    pub criterion: Criterion,
    /// Minimum segment length `L` in steps (≥ 1; 1 = no minimum, greedy scan).
    pub min_length: usize,
    /// Maximum number of segments `K_max`: `None` = no limit other than the capacity `K`
    /// (exceeding it is an error); `Some(m)` with `1 ≤ m ≤ K` relaxes the tolerances by
    /// bisection until at most `m` segments are needed.
    pub max_segments: Option<usize>,
    /// Joint greedy or the thesis' rule.
    pub mode: PairMode,
}

impl SegmentConfig {
    /// Joint mode, no minimum length, no maximum count.
    pub const fn new(criterion: Criterion) -> SegmentConfig {
        SegmentConfig {
            criterion,
            min_length: 1,
            max_segments: None,
            mode: PairMode::Joint,
        }
    }

    /// Checks the configuration for a segmentation with capacity `capacity` and step `dt` (s).
    ///
    /// # Errors
    /// As [`Criterion::validate`]; [`Error::InvalidArgument`] if `min_length == 0` or
    /// `max_segments == Some(0)`; [`Error::CapacityExceeded`] if `max_segments > capacity` or
    /// `capacity == 0`.
    pub fn validate(&self, dt: f32, capacity: usize) -> Result<()> {
        self.criterion.validate(dt)?;
        if self.min_length == 0 || self.max_segments == Some(0) {
            return Err(Error::InvalidArgument);
        }
        if capacity == 0 || self.max_segments.is_some_and(|m| m > capacity) {
            return Err(Error::CapacityExceeded);
        }
        Ok(())
    }

    /// Workspace words needed for `n_steps` steps: see [`work_len`].
    pub const fn work_len(&self, n_steps: usize) -> usize {
        work_len(n_steps, self.min_length)
    }
}

/// Workspace (`u32` words) a segmentation of `n_steps`-step trajectories with minimum length
/// `min_length` needs: 0 when `min_length ≤ 1` (greedy scan), else `21·n_steps + 3`
/// (saturating).
pub const fn work_len(n_steps: usize, min_length: usize) -> usize {
    if min_length <= 1 {
        0
    } else {
        n_steps.saturating_mul(WORK_PER_STEP).saturating_add(3)
    }
}

/// A common segmentation with at most `K` segments: segment ends `0 < e_0 < … < e_{K−1} = n`,
/// segment `k` = steps `[e_{k−1}, e_k)`, plus the (possibly relaxed) criterion it was computed
/// with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segmentation<const K: usize> {
    ends: [u32; K],
    len: usize,
    n_steps: usize,
    criterion: Criterion,
}

impl<const K: usize> Segmentation<K> {
    /// Number of segments (≥ 1 for a computed segmentation).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is no segment (never true for a computed segmentation).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of steps `n` of the segmented trajectories.
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// Segment ends `e_0 < … < e_{K−1} = n` (exclusive step indices).
    pub fn ends(&self) -> &[u32] {
        self.ends.get(..self.len).unwrap_or(&[])
    }

    /// Interior cut indices: the first step of every segment but the first (`ends` without the
    /// final `n`).
    pub fn cuts(&self) -> &[u32] {
        let e = self.ends();
        e.get(..e.len().saturating_sub(1)).unwrap_or(&[])
    }

    /// Steps of segment `k`, or `None` if `k ≥ len()`.
    pub fn get(&self, k: usize) -> Option<Range<usize>> {
        let end = *self.ends().get(k)? as usize;
        let start = match k {
            0 => 0,
            _ => *self.ends().get(k - 1)? as usize,
        };
        Some(start..end)
    }

    /// The segments in order, as step ranges.
    pub fn iter(&self) -> impl Iterator<Item = Range<usize>> + '_ {
        (0..self.len).filter_map(move |k| self.get(k))
    }

    /// The criterion the segmentation was computed with: the configured one, or its relaxation
    /// when a maximum number of segments forced a bisection.
    pub fn criterion(&self) -> &Criterion {
        &self.criterion
    }
}

/// Checks that `ends` is a valid list of segment ends for `n_steps` steps: non-empty, strictly
/// increasing, first > 0, last = `n_steps`.
///
/// # Errors
/// [`Error::Empty`] for no segment; [`Error::InvalidArgument`] otherwise.
pub fn validate_ends(ends: &[u32], n_steps: usize) -> Result<()> {
    let last = *ends.last().ok_or(Error::Empty)?;
    let mut prev = 0u32;
    for &e in ends {
        if e <= prev {
            return Err(Error::InvalidArgument);
        }
        prev = e;
    }
    if last as usize != n_steps || u32::try_from(n_steps).is_err() {
        return Err(Error::InvalidArgument);
    }
    Ok(())
}

/// Segments one trajectory (thesis §5.7): the minimum number of segments satisfying
/// `cfg.criterion` (and `cfg.min_length`), relaxed by bisection to meet `cfg.max_segments`.
/// `cfg.mode` is irrelevant. Equivalent to [`segment_pair`]`(states, states, …)`.
///
/// # Errors
/// As [`segment_pair`].
pub fn segment<const K: usize>(
    states: &[State],
    dt: f32,
    cfg: &SegmentConfig,
    work: &mut [u32],
) -> Result<Segmentation<K>> {
    let cfg = SegmentConfig {
        mode: PairMode::Joint,
        ..*cfg
    };
    segment_pair(states, states, dt, &cfg, work)
}

/// Common segmentation of a trajectory pair (thesis §5.7), both sampled every `dt` seconds:
/// in [`PairMode::Joint`] the minimum number of segments valid on both trajectories, in
/// [`PairMode::ThesisRule`] the thesis' rule (see the module docs).
///
/// `work` needs [`work_len`]`(n, cfg.min_length)` words (it may be empty when
/// `cfg.min_length == 1`); its contents on return are unspecified.
///
/// # Errors
/// - as [`SegmentConfig::validate`] and [`validate_trajectory`] (NaN/±∞ states or `dt`:
///   [`Error::NonFinite`]; empty trajectories: [`Error::Empty`]);
/// - [`Error::DimensionMismatch`] if `a.len() != b.len()`;
/// - [`Error::CapacityExceeded`] if `n > u32::MAX`, or, with `max_segments == None`, if more
///   than `K` segments are needed;
/// - [`Error::BufferTooSmall`] if `work` is shorter than [`work_len`];
/// - [`Error::InvalidArgument`] if no segmentation satisfies the minimum length (infeasible
///   with `max_segments == None`, or `n < min_length`).
pub fn segment_pair<const K: usize>(
    a: &[State],
    b: &[State],
    dt: f32,
    cfg: &SegmentConfig,
    work: &mut [u32],
) -> Result<Segmentation<K>> {
    cfg.validate(dt, K)?;
    let cms = cfg.criterion.curvature_min_speed;
    validate_trajectory(a, dt, cms)?;
    validate_trajectory(b, dt, cms)?;
    if a.len() != b.len() {
        return Err(Error::DimensionMismatch);
    }
    let n = a.len();
    if u32::try_from(n).is_err() {
        return Err(Error::CapacityExceeded);
    }
    if work.len() < work_len(n, cfg.min_length) {
        return Err(Error::BufferTooSmall);
    }
    let pass = Pass {
        a,
        b,
        dt,
        min_length: cfg.min_length,
        mode: cfg.mode,
    };
    let mut ends = [0u32; K];
    let cap = cfg.max_segments.unwrap_or(K);
    let base = cfg.criterion;
    let mut criterion = base;
    let mut outcome = pass.run(&base, cap, &mut ends, work);
    if !matches!(outcome, Outcome::Done(_)) {
        if cfg.max_segments.is_none() {
            return Err(match outcome {
                Outcome::TooMany => Error::CapacityExceeded,
                _ => Error::InvalidArgument,
            });
        }
        let range = pair_range(a, b, dt, cms);
        let full = base.relaxed(1.0, &range);
        if !matches!(pass.run(&full, cap, &mut ends, work), Outcome::Done(_)) {
            return Err(Error::InvalidArgument);
        }
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..BISECTION_STEPS {
            let mid = 0.5 * (lo + hi);
            if matches!(
                pass.run(&base.relaxed(mid, &range), cap, &mut ends, work),
                Outcome::Done(_)
            ) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        criterion = if hi >= 1.0 {
            full
        } else {
            base.relaxed(hi, &range)
        };
        outcome = pass.run(&criterion, cap, &mut ends, work);
    }
    match outcome {
        Outcome::Done(len) => Ok(Segmentation {
            ends,
            len,
            n_steps: n,
            criterion,
        }),
        _ => Err(Error::InvalidArgument),
    }
}

/// Number of segments (given by `ends`) of the trajectory `states` on which `criterion` does
/// **not** hold. 0 means the segmentation is valid on this trajectory. Used to measure how
/// often the thesis' rule breaks the criterion on the other trajectory.
///
/// # Errors
/// As [`Criterion::validate`] and [`validate_trajectory`]; as [`validate_ends`] for
/// `ends` against `states.len()`.
pub fn count_invalid(
    states: &[State],
    dt: f32,
    criterion: &Criterion,
    ends: &[u32],
) -> Result<usize> {
    criterion.validate(dt)?;
    let stream = AttributeStream::new(states, dt, criterion.curvature_min_speed)?;
    validate_ends(ends, states.len())?;
    let mut bad = 0;
    let mut seg = 0usize;
    let mut window: Option<RangeWindow> = None;
    for (t, v) in stream.enumerate() {
        match window.as_mut() {
            Some(w) => w.push(&v),
            None => window = Some(RangeWindow::start(&v)),
        }
        if ends.get(seg).is_some_and(|&e| e as usize == t + 1) {
            if let Some(w) = window.take() {
                if !criterion.holds_for_range(&w.min, &w.max) {
                    bad += 1;
                }
            }
            seg += 1;
        }
    }
    Ok(bad)
}

/// Largest per-attribute range of the two trajectories (validated input).
fn pair_range(a: &[State], b: &[State], dt: f32, cms: f32) -> AttributeValues {
    let mut out = [0.0f32; ATTRIBUTE_COUNT];
    for s in [a, b] {
        let mut it = AttributeStream::new_unchecked(s, dt, cms);
        if let Some(first) = it.next() {
            let mut w = RangeWindow::start(&first);
            for v in it {
                w.push(&v);
            }
            for k in 0..ATTRIBUTE_COUNT {
                out[k] = out[k].max(w.max[k] - w.min[k]);
            }
        }
    }
    out
}

/// Result of one segmentation pass with a fixed criterion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Outcome {
    /// Segment ends written, this many segments.
    Done(usize),
    /// More segments than the cap are needed.
    TooMany,
    /// No segmentation satisfies the minimum length.
    Infeasible,
}

/// One segmentation problem (validated input), run for various criteria.
struct Pass<'a> {
    a: &'a [State],
    b: &'a [State],
    dt: f32,
    min_length: usize,
    mode: PairMode,
}

impl Pass<'_> {
    fn run<const K: usize>(
        &self,
        c: &Criterion,
        cap: usize,
        ends: &mut [u32; K],
        work: &mut [u32],
    ) -> Outcome {
        let cap = cap.min(K);
        let Some(out) = ends.get_mut(..cap) else {
            return Outcome::TooMany;
        };
        match self.mode {
            PairMode::Joint => self.scan(self.a, self.b, c, out, work),
            PairMode::ThesisRule => {
                let mut tmp = [0u32; K];
                let Some(tmp) = tmp.get_mut(..cap) else {
                    return Outcome::TooMany;
                };
                let ka = match self.scan(self.a, self.a, c, tmp, work) {
                    Outcome::Done(k) => k,
                    other => return other,
                };
                match self.scan(self.b, self.b, c, out, work) {
                    // B has strictly more segments: its cuts are already in `out`.
                    Outcome::Done(kb) if kb > ka => Outcome::Done(kb),
                    Outcome::Done(_) => match (out.get_mut(..ka), tmp.get(..ka)) {
                        (Some(o), Some(t)) => {
                            o.copy_from_slice(t);
                            Outcome::Done(ka)
                        }
                        _ => Outcome::TooMany,
                    },
                    other => other,
                }
            }
        }
    }

    fn scan(
        &self,
        a: &[State],
        b: &[State],
        c: &Criterion,
        out: &mut [u32],
        work: &mut [u32],
    ) -> Outcome {
        if self.min_length <= 1 {
            greedy(a, b, self.dt, c, out)
        } else {
            min_length_dp(a, b, self.dt, c, self.min_length, out, work)
        }
    }
}

/// Appends a segment end, or reports that the cap is reached.
fn emit(out: &mut [u32], count: &mut usize, end: usize) -> bool {
    match out.get_mut(*count) {
        Some(slot) => {
            *slot = end as u32;
            *count += 1;
            true
        }
        None => false,
    }
}

/// Joint greedy scan over a validated pair: cut before the first step that breaks the
/// criterion on either trajectory. At most `n` iterations.
fn greedy(a: &[State], b: &[State], dt: f32, c: &Criterion, out: &mut [u32]) -> Outcome {
    let cms = c.curvature_min_speed;
    let sa = AttributeStream::new_unchecked(a, dt, cms);
    let sb = AttributeStream::new_unchecked(b, dt, cms);
    let mut count = 0;
    let mut win: Option<(RangeWindow, RangeWindow)> = None;
    for (t, (va, vb)) in sa.zip(sb).enumerate() {
        match win.as_mut() {
            Some((wa, wb)) if wa.holds_with(c, &va) && wb.holds_with(c, &vb) => {
                wa.push(&va);
                wb.push(&vb);
            }
            Some(_) => {
                if !emit(out, &mut count, t) {
                    return Outcome::TooMany;
                }
                win = Some((RangeWindow::start(&va), RangeWindow::start(&vb)));
            }
            None => win = Some((RangeWindow::start(&va), RangeWindow::start(&vb))),
        }
    }
    if emit(out, &mut count, a.len()) {
        Outcome::Done(count)
    } else {
        Outcome::TooMany
    }
}

/// Monotone deque of step indices stored in a slice (head only moves right; each index is
/// pushed once, so `len` slots suffice).
struct Deque {
    head: usize,
    tail: usize,
}

impl Deque {
    fn front(&self, buf: &[u32]) -> Option<usize> {
        if self.head < self.tail {
            buf.get(self.head).map(|&i| i as usize)
        } else {
            None
        }
    }

    fn back(&self, buf: &[u32]) -> Option<usize> {
        if self.head < self.tail {
            buf.get(self.tail - 1).map(|&i| i as usize)
        } else {
            None
        }
    }

    fn push(&mut self, buf: &mut [u32], i: usize) {
        if let Some(slot) = buf.get_mut(self.tail) {
            *slot = i as u32;
            self.tail += 1;
        }
    }

    fn pop_front_below(&mut self, buf: &[u32], lo: usize) {
        while self.front(buf).is_some_and(|i| i < lo) {
            self.head += 1;
        }
    }
}

const INF: u32 = u32::MAX;

/// Splits `len` words off the front of `work`.
fn take<'w>(work: &mut &'w mut [u32], len: usize) -> Option<&'w mut [u32]> {
    let w = core::mem::take(work);
    let (head, tail) = w.split_at_mut_checked(len)?;
    *work = tail;
    Some(head)
}

/// Exact minimum-count segmentation with minimum length `l ≥ 2` (O(n) amortised, see module
/// docs). The outer loop runs `n` times; every deque pop is paid for by a push.
fn min_length_dp(
    a: &[State],
    b: &[State],
    dt: f32,
    c: &Criterion,
    l: usize,
    out: &mut [u32],
    work: &mut [u32],
) -> Outcome {
    let n = a.len();
    let mut rest = work;
    let (Some(best), Some(parent), Some(dqbuf), Some(vals), Some(mins), Some(maxs)) = (
        take(&mut rest, n + 1),
        take(&mut rest, n + 1),
        take(&mut rest, n + 1),
        take(&mut rest, SERIES * n),
        take(&mut rest, SERIES * n),
        take(&mut rest, SERIES * n),
    ) else {
        return Outcome::Infeasible;
    };
    let cms = c.curvature_min_speed;
    let sa = AttributeStream::new_unchecked(a, dt, cms);
    let sb = AttributeStream::new_unchecked(b, dt, cms);
    let enabled = |s: usize| c.epsilon[s % ATTRIBUTE_COUNT];
    let mut mind: [Deque; SERIES] = core::array::from_fn(|_| Deque { head: 0, tail: 0 });
    let mut maxd: [Deque; SERIES] = core::array::from_fn(|_| Deque { head: 0, tail: 0 });
    let mut dq = Deque { head: 0, tail: 0 };
    let val = |vals: &[u32], s: usize, t: usize| f32::from_bits(vals[s * n + t]);
    best[0] = 0;
    parent[0] = 0;
    let mut lo = 0usize;
    for (t, (va, vb)) in sa.zip(sb).enumerate() {
        let j = t + 1;
        for s in 0..SERIES {
            if enabled(s).is_none() {
                continue;
            }
            let v = if s < ATTRIBUTE_COUNT {
                va[s]
            } else {
                vb[s - ATTRIBUTE_COUNT]
            };
            vals[s * n + t] = v.to_bits();
            let (mb, xb) = (&mut mins[s * n..(s + 1) * n], &mut maxs[s * n..(s + 1) * n]);
            while mind[s].back(mb).is_some_and(|i| val(vals, s, i) >= v) {
                mind[s].tail -= 1;
            }
            mind[s].push(mb, t);
            while maxd[s].back(xb).is_some_and(|i| val(vals, s, i) <= v) {
                maxd[s].tail -= 1;
            }
            maxd[s].push(xb, t);
        }
        // Shrink the window [lo, t] until valid; [t, t] always is (range 0 ≤ ε).
        while lo < t {
            let valid = (0..SERIES).all(|s| match enabled(s) {
                None => true,
                Some(e) => {
                    let (mb, xb) = (&mins[s * n..(s + 1) * n], &maxs[s * n..(s + 1) * n]);
                    match (mind[s].front(mb), maxd[s].front(xb)) {
                        (Some(i), Some(k)) => val(vals, s, k) - val(vals, s, i) <= e,
                        _ => true,
                    }
                }
            });
            if valid {
                break;
            }
            lo += 1;
            for s in 0..SERIES {
                if enabled(s).is_some() {
                    mind[s].pop_front_below(&mins[s * n..(s + 1) * n], lo);
                    maxd[s].pop_front_below(&maxs[s * n..(s + 1) * n], lo);
                }
            }
        }
        if j >= l {
            let i = j - l;
            while dq.back(dqbuf).is_some_and(|k| best[k] >= best[i]) {
                dq.tail -= 1;
            }
            dq.push(dqbuf, i);
        }
        dq.pop_front_below(dqbuf, lo);
        match dq.front(dqbuf) {
            Some(i) if best[i] != INF => {
                best[j] = best[i] + 1;
                parent[j] = i as u32;
            }
            _ => {
                best[j] = INF;
                parent[j] = 0;
            }
        }
    }
    let k = best[n];
    if k == INF {
        return Outcome::Infeasible;
    }
    let k = k as usize;
    if k > out.len() {
        return Outcome::TooMany;
    }
    let mut j = n;
    for idx in (0..k).rev() {
        out[idx] = j as u32;
        j = parent[j] as usize;
    }
    Outcome::Done(k)
}

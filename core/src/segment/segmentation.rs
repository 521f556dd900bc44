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
//! relaxation meeting `K_max` on the grid `t = m·2^−24` is found by a bisection over `m`
//! ([`BISECTION_STEPS`] steps at most; the count is non-increasing in the tolerances). Every
//! pass also reports the tolerance interval on which its result cannot change (the largest
//! range of a window it accepted and the smallest range of a window whose rejection it used,
//! per attribute), and the bisection jumps to that interval's end: the result is the one of
//! the plain bisection (the same smallest `m`, the same segment ends) in fewer passes.
//! The segmentation records the criterion it satisfies.
//!
//! The number of segments is bounded by the const generic capacity `K` of [`Segmentation`].

use super::attribute::{
    validate_trajectory, Attribute, AttributeStream, AttributeValues, State, ATTRIBUTE_COUNT,
};
use super::criterion::{relax_tolerance, Criterion, RangeWindow};
use crate::features::TrajectoryView;
use crate::{Error, Result};
use core::ops::Range;

/// Number of bisection steps on the tolerance relaxation when a maximum number of segments is
/// configured: the relaxation parameter is located on the grid `m·2^−24` of the full range.
/// Each step runs one segmentation pass, so the worst-case cost is `(BISECTION_STEPS + 2)`
/// passes of O(n) (the first at the configured tolerances, one per step, and one at the
/// result unless the last successful step already gave its ends); the jumps over the
/// intervals where a pass's result cannot change end the search earlier.
pub const BISECTION_STEPS: u32 = 24;

/// Points of the relaxation grid: `t = m / GRID`, `m ∈ [0, GRID]` (exact in `f32`).
const GRID: u32 = 1 << BISECTION_STEPS;

/// Words of workspace per step for the minimum-length dynamic programme: the attribute
/// values of both trajectories ([`VALUE_WORDS_PER_STEP`]), the DP's best count, parent and
/// window deque (3), and the min and max deques of every series (`2·SERIES`).
const WORK_PER_STEP: usize = VALUE_WORDS_PER_STEP + 3 + 2 * SERIES;

/// Words per step of the attribute values kept for the whole call (both trajectories).
const VALUE_WORDS_PER_STEP: usize = SERIES;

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
    /// No segments yet (the starting value for [`segment_pair_into`]).
    pub const fn empty() -> Self {
        Segmentation {
            ends: [0; K],
            len: 0,
            n_steps: 0,
            criterion: Criterion::none(),
        }
    }

    /// A segmentation of `n_steps` steps with the ends `ends` (checked by the caller:
    /// [`validate_ends`], at most `K`) computed with `criterion`.
    pub(super) fn from_ends(ends: &[u32], n_steps: usize, criterion: Criterion) -> Self {
        let mut s = Segmentation {
            criterion,
            n_steps,
            ..Segmentation::empty()
        };
        for (o, &e) in s.ends.iter_mut().zip(ends) {
            *o = e;
            s.len += 1;
        }
        s
    }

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
    let mut seg = Segmentation::empty();
    segment_pair_into(a, b, dt, cfg, work, &mut seg)?;
    Ok(seg)
}

/// [`segment_pair`] into `seg` (its previous contents are overwritten; on error they are
/// unspecified): lets a caller keep the one `K`-array of ends where it likes (the C layer
/// keeps it in its own frame, so the call's stack holds no second copy).
///
/// # Errors
/// As [`segment_pair`].
pub fn segment_pair_into<const K: usize>(
    a: &[State],
    b: &[State],
    dt: f32,
    cfg: &SegmentConfig,
    work: &mut [u32],
    seg: &mut Segmentation<K>,
) -> Result<()> {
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
    let (values, work) = if cfg.min_length > 1 {
        let (v, w) = work
            .split_at_mut_checked(VALUE_WORDS_PER_STEP * n)
            .ok_or(Error::BufferTooSmall)?;
        let curvature = cfg.criterion.epsilon[Attribute::Curvature.index()].is_some();
        attribute_bits(a, b, dt, cms, curvature, v);
        (&*v, w)
    } else {
        (&[][..], work)
    };
    let pass = Pass {
        a,
        b,
        dt,
        min_length: cfg.min_length,
        mode: cfg.mode,
        values,
    };
    // One K-array for the whole call (the result itself), filled in place by every pass:
    // the stack holds no second copy of the ends (firmware stack budget).
    seg.len = 0;
    seg.n_steps = n;
    seg.criterion = cfg.criterion;
    let cap = cfg.max_segments.unwrap_or(K);
    let base = cfg.criterion;
    let mut stability = Stability::new();
    let mut outcome = pass.run(&base, cap, &mut seg.ends, work, &mut stability);
    if !matches!(outcome, Outcome::Done(_)) {
        if cfg.max_segments.is_none() {
            return Err(match outcome {
                Outcome::TooMany => Error::CapacityExceeded,
                _ => Error::InvalidArgument,
            });
        }
        let range = pair_range(a, b, dt, cms);
        let full = base.relaxed(1.0, &range);
        // At full relaxation every window of either trajectory holds (its range is at most
        // that trajectory's whole range, and rounding is monotone), so one segment is valid
        // exactly when it is long enough and allowed: no pass is needed to know it.
        if n < cfg.min_length.max(1) || cap.min(K) == 0 {
            return Err(Error::InvalidArgument);
        }
        // Bisection for the smallest grid point m ≥ 1 where the pass succeeds (m = GRID, full
        // relaxation, counts as a success without a pass): `lo` fails, `hi` succeeds. A pass
        // at `mid` gives the same result on its whole interval [first, end) of grid points,
        // so a success moves `hi` down to `first` and a failure `lo` up to `end − 1`; each
        // step still at least halves `hi − lo`, so BISECTION_STEPS steps reach `hi = lo + 1`.
        let grid = RelaxationGrid { base, range };
        let mut lo = grid.interval(&stability).end.saturating_sub(1);
        let mut hi = GRID;
        // Whether `seg.ends` holds the segmentation at `hi` (a failing pass of the greedy
        // scan may overwrite them; the dynamic programme writes only on success).
        let mut ends_at_hi = false;
        for _ in 0..BISECTION_STEPS {
            if hi - lo <= 1 {
                break;
            }
            let mid = lo + (hi - lo) / 2;
            let mut stability = Stability::new();
            let out = pass.run(&grid.at(mid), cap, &mut seg.ends, work, &mut stability);
            let same = grid.interval(&stability);
            if matches!(out, Outcome::Done(_)) {
                hi = same.start.max(lo + 1).min(mid);
                outcome = out;
                ends_at_hi = true;
            } else {
                lo = same.end.saturating_sub(1).min(hi - 1).max(mid);
                ends_at_hi &= pass.min_length > 1;
            }
        }
        seg.criterion = if hi >= GRID { full } else { grid.at(hi) };
        if !ends_at_hi {
            outcome = pass.run(&seg.criterion, cap, &mut seg.ends, work, &mut stability);
        }
    }
    match outcome {
        Outcome::Done(len) => {
            seg.len = len;
            Ok(())
        }
        _ => Err(Error::InvalidArgument),
    }
}

/// [`segment_pair`] of two [`TrajectoryView`]s: their ego states `[x, y, θ, v]` sampled every
/// `dt` seconds (thesis §5.7–5.8; the segments' features are then
/// [`crate::features::FeatureMap::sum_view`] over each segment's steps).
///
/// # Errors
/// As [`segment_pair`].
pub fn segment_views<const K: usize>(
    a: &TrajectoryView<'_>,
    b: &TrajectoryView<'_>,
    dt: f32,
    cfg: &SegmentConfig,
    work: &mut [u32],
) -> Result<Segmentation<K>> {
    segment_pair(a.states(), b.states(), dt, cfg, work)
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

/// What a pass's result depends on: per attribute, the largest range of a window it accepted
/// and the smallest range of a window whose rejection decided a cut or a window start (the
/// range criterion accepts a window when `max − min ≤ ε`). For tolerances `ε'` with
/// `admitted[a] ≤ ε'_a < rejected[a]` for every enabled attribute, every test the pass made
/// comes out the same, so the pass gives the same result (the same segment ends or the same
/// failure).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Stability {
    admitted: AttributeValues,
    rejected: AttributeValues,
}

impl Stability {
    /// No test made yet (every tolerance keeps the result).
    const fn new() -> Self {
        Stability {
            admitted: [0.0; ATTRIBUTE_COUNT],
            rejected: [f32::INFINITY; ATTRIBUTE_COUNT],
        }
    }

    /// Records a window of range `r` accepted (`r ≤ ε`) on attribute `a`.
    #[inline]
    fn admit(&mut self, a: usize, r: f32) {
        if let Some(x) = self.admitted.get_mut(a) {
            *x = x.max(r);
        }
    }

    /// Records a window of range `r` rejected (`r > ε`) on attribute `a`.
    #[inline]
    fn reject(&mut self, a: usize, r: f32) {
        if let Some(x) = self.rejected.get_mut(a) {
            *x = x.min(r);
        }
    }
}

/// The relaxations the bisection may run: `base.relaxed(m / GRID, range)`, `m ∈ [0, GRID)`.
struct RelaxationGrid {
    base: Criterion,
    range: AttributeValues,
}

impl RelaxationGrid {
    /// The criterion at grid point `m < GRID`.
    fn at(&self, m: u32) -> Criterion {
        self.base.relaxed(grid_t(m), &self.range)
    }

    /// The grid points `m ∈ [start, end)` whose tolerances keep a pass's result
    /// (`stability`): the smallest `m` whose tolerance admits every accepted range, up to the
    /// smallest `m` whose tolerance admits a rejected one (`GRID` if none below `GRID`). Each
    /// tolerance is non-decreasing in `m` ([`relax_tolerance`]), so the bounds are found by
    /// bisection on the tolerance alone (no pass; `BISECTION_STEPS` evaluations each).
    fn interval(&self, stability: &Stability) -> Range<u32> {
        let mut out = 0..GRID;
        for a in 0..ATTRIBUTE_COUNT {
            let (Some(e), Some(r)) = (self.base.epsilon[a], self.range.get(a)) else {
                continue;
            };
            let first = |x: f32| first_grid_point(|m| relax_tolerance(e, *r, grid_t(m)) >= x);
            out.start = out.start.max(first(stability.admitted[a]));
            if stability.rejected[a] < f32::INFINITY {
                out.end = out.end.min(first(stability.rejected[a]));
            }
        }
        out
    }
}

/// `m / GRID` (exact: `m ≤ GRID = 2^24`).
fn grid_t(m: u32) -> f32 {
    m as f32 * (1.0 / GRID as f32)
}

/// The smallest `m ∈ [0, GRID)` with `holds(m)`, or `GRID` if none, for `holds` monotone
/// (false then true). `BISECTION_STEPS + 1` evaluations.
fn first_grid_point(holds: impl Fn(u32) -> bool) -> u32 {
    if holds(0) {
        return 0;
    }
    let (mut lo, mut hi) = (0u32, GRID);
    for _ in 0..BISECTION_STEPS {
        let mid = lo + (hi - lo) / 2;
        if holds(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// One segmentation problem (validated input), run for various criteria.
struct Pass<'a> {
    a: &'a [State],
    b: &'a [State],
    dt: f32,
    min_length: usize,
    mode: PairMode,
    /// The minimum-length DP's attribute values, computed once per call ([`attribute_bits`]):
    /// A's `ATTRIBUTE_COUNT` series of `n` values, then B's (empty for the greedy scan).
    values: &'a [u32],
}

impl Pass<'_> {
    /// One pass with criterion `c` and at most `cap` segments into `ends`, recording in
    /// `stability` what its result depends on. A failing pass leaves `ends` unchanged with
    /// the dynamic programme (`min_length > 1`) and may overwrite them with the greedy scan.
    fn run<const K: usize>(
        &self,
        c: &Criterion,
        cap: usize,
        ends: &mut [u32; K],
        work: &mut [u32],
        stability: &mut Stability,
    ) -> Outcome {
        #[cfg(test)]
        tests::PASSES.with(|p| p.set(p.get() + 1));
        let cap = cap.min(K);
        let Some(out) = ends.get_mut(..cap) else {
            return Outcome::TooMany;
        };
        match self.mode {
            PairMode::Joint => self.scan((self.a, 0), (self.b, 1), c, out, work, stability),
            PairMode::ThesisRule => self.thesis_rule::<K>(c, cap, out, work, stability),
        }
    }

    /// The thesis' rule (module docs): A's and B's own segmentations, the one with more
    /// segments wins. Not inlined, so its second K-array is on the stack only in this mode.
    #[inline(never)]
    fn thesis_rule<const K: usize>(
        &self,
        c: &Criterion,
        cap: usize,
        out: &mut [u32],
        work: &mut [u32],
        stability: &mut Stability,
    ) -> Outcome {
        let mut tmp = [0u32; K];
        let Some(tmp) = tmp.get_mut(..cap) else {
            return Outcome::TooMany;
        };
        let ka = match self.scan((self.a, 0), (self.a, 0), c, tmp, work, stability) {
            Outcome::Done(k) => k,
            other => return other,
        };
        match self.scan((self.b, 1), (self.b, 1), c, out, work, stability) {
            // B has strictly more segments: its cuts are already in `out`.
            Outcome::Done(kb) if kb > ka => Outcome::Done(kb),
            Outcome::Done(_) => match (out.get_mut(..ka), tmp.get(..ka)) {
                (Some(o), Some(t)) => {
                    for (o, t) in o.iter_mut().zip(t.iter()) {
                        *o = *t;
                    }
                    Outcome::Done(ka)
                }
                _ => Outcome::TooMany,
            },
            other => other,
        }
    }

    /// One pass over the pair `(a, b)`; the second element of each is the trajectory's index
    /// in [`Pass::values`] (0 = A, 1 = B).
    fn scan(
        &self,
        (a, ia): (&[State], usize),
        (b, ib): (&[State], usize),
        c: &Criterion,
        out: &mut [u32],
        work: &mut [u32],
        stability: &mut Stability,
    ) -> Outcome {
        if self.min_length <= 1 {
            return greedy(a, b, self.dt, c, out, stability);
        }
        let n = a.len();
        let per = ATTRIBUTE_COUNT * n;
        let of = |i: usize| self.values.get(i * per..(i + 1) * per).unwrap_or(&[]);
        // The same trajectory twice (the thesis rule): its own series suffice.
        let second = if ia == ib { None } else { Some(of(ib)) };
        min_length_dp(
            n,
            [Some(of(ia)), second],
            c,
            self.min_length,
            out,
            work,
            stability,
        )
    }
}

/// Writes the attribute values of `a` and then `b` (as `f32` bits) into `out`
/// (`2·ATTRIBUTE_COUNT·n` words, series by series: A's speed, heading, curvature, then B's),
/// computing curvature only if `curvature` (else 0). Computed once per segmentation call:
/// every pass of the tolerance bisection reads them.
fn attribute_bits(a: &[State], b: &[State], dt: f32, cms: f32, curvature: bool, out: &mut [u32]) {
    let n = a.len();
    for (k, s) in [a, b].into_iter().enumerate() {
        let stream = AttributeStream::new_unchecked(s, dt, cms).with_curvature(curvature);
        for (t, v) in stream.enumerate() {
            for (at, x) in v.iter().enumerate() {
                if let Some(o) = out.get_mut((k * ATTRIBUTE_COUNT + at) * n + t) {
                    *o = x.to_bits();
                }
            }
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
/// criterion on either trajectory. At most `n` iterations. Records in `stability` the
/// segments' ranges (accepted) and, for every cut, the ranges of the attributes that broke
/// the extended window (rejected: it stays broken while one of them does).
fn greedy(
    a: &[State],
    b: &[State],
    dt: f32,
    c: &Criterion,
    out: &mut [u32],
    stability: &mut Stability,
) -> Outcome {
    let cms = c.curvature_min_speed;
    let curv = c.epsilon[Attribute::Curvature.index()].is_some();
    let sa = AttributeStream::new_unchecked(a, dt, cms).with_curvature(curv);
    let sb = AttributeStream::new_unchecked(b, dt, cms).with_curvature(curv);
    let mut count = 0;
    let mut win: Option<(RangeWindow, RangeWindow)> = None;
    // Per attribute, the larger range of the two trajectories' windows.
    let ranges = |wa: &RangeWindow, wb: &RangeWindow| {
        let (ra, rb) = (wa.range(), wb.range());
        let mut r = [0.0f32; ATTRIBUTE_COUNT];
        for k in 0..ATTRIBUTE_COUNT {
            r[k] = ra[k].max(rb[k]);
        }
        r
    };
    for (t, (va, vb)) in sa.zip(sb).enumerate() {
        let Some((wa, wb)) = win.as_mut() else {
            win = Some((RangeWindow::start(&va), RangeWindow::start(&vb)));
            continue;
        };
        let (mut xa, mut xb) = (*wa, *wb);
        xa.push(&va);
        xb.push(&vb);
        if c.holds_for_range(&xa.min, &xa.max) && c.holds_for_range(&xb.min, &xb.max) {
            (*wa, *wb) = (xa, xb);
            continue;
        }
        for (k, (e, (kept, broken))) in c
            .epsilon
            .iter()
            .zip(ranges(wa, wb).iter().zip(ranges(&xa, &xb)))
            .enumerate()
        {
            if let Some(e) = e {
                stability.admit(k, *kept);
                if broken > *e {
                    stability.reject(k, broken);
                }
            }
        }
        if !emit(out, &mut count, t) {
            return Outcome::TooMany;
        }
        win = Some((RangeWindow::start(&va), RangeWindow::start(&vb)));
    }
    if let Some((wa, wb)) = win.as_ref() {
        for (k, r) in ranges(wa, wb).iter().enumerate() {
            stability.admit(k, *r);
        }
    }
    if emit(out, &mut count, a.len()) {
        Outcome::Done(count)
    } else {
        Outcome::TooMany
    }
}

/// Monotone deque of step indices over a caller slice (the head only moves right and each
/// index is pushed at most once, so `len` slots suffice). Every access is checked; with the
/// sizes validated by the caller the checks never fail.
struct Deque<'w> {
    buf: &'w mut [u32],
    head: usize,
    tail: usize,
}

impl<'w> Deque<'w> {
    fn new(buf: &'w mut [u32]) -> Self {
        Deque {
            buf,
            head: 0,
            tail: 0,
        }
    }

    #[inline]
    fn front(&self) -> Option<usize> {
        if self.head < self.tail {
            self.buf.get(self.head).map(|&i| i as usize)
        } else {
            None
        }
    }

    #[inline]
    fn back(&self) -> Option<usize> {
        if self.head < self.tail {
            self.buf.get(self.tail - 1).map(|&i| i as usize)
        } else {
            None
        }
    }

    /// Pops from the back while `pop(back)` holds, then pushes `i`.
    #[inline]
    fn push_popping(&mut self, i: usize, pop: impl Fn(usize) -> bool) {
        while self.back().is_some_and(&pop) {
            self.tail -= 1;
        }
        if let Some(slot) = self.buf.get_mut(self.tail) {
            *slot = i as u32;
            self.tail += 1;
        }
    }

    #[inline]
    fn pop_front_below(&mut self, lo: usize) {
        while self.front().is_some_and(|i| i < lo) {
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

/// One attribute series of one trajectory in the minimum-length DP: its values (as `f32`
/// bits, computed once per call) and the monotone deques of its window minimum and maximum.
struct Series<'w> {
    epsilon: f32,
    vals: &'w [u32],
    min: Deque<'w>,
    max: Deque<'w>,
    /// Smallest start of a window ending at the last step on which this series' range
    /// criterion holds (never decreases).
    lo: usize,
    /// Largest range of a window `[lo, t]` so far (accepted), and smallest range of a window
    /// `[lo − 1, t]` (rejected, by the minimality of `lo`): the tolerances between them give
    /// the same `lo` at every step ([`Stability`]).
    admitted: f32,
    rejected: f32,
}

impl<'w> Series<'w> {
    fn new(epsilon: f32, vals: &'w [u32], work: &mut &'w mut [u32], n: usize) -> Option<Self> {
        Some(Series {
            epsilon,
            vals,
            min: Deque::new(take(work, n)?),
            max: Deque::new(take(work, n)?),
            lo: 0,
            admitted: 0.0,
            rejected: f32::INFINITY,
        })
    }

    #[inline]
    fn val(vals: &[u32], i: usize) -> f32 {
        vals.get(i).map_or(0.0, |b| f32::from_bits(*b))
    }

    /// Appends step `t` and moves the window start `lo` right until the range criterion
    /// holds on `[lo, t]`: while the range of the fronts exceeds ε, every start up to the
    /// older front keeps both fronts, so `lo` jumps past it. Each iteration pops at least one
    /// front (the window `[t, t]` always holds: range 0 ≤ ε), so the work over a whole pass
    /// is bounded by the pushes. Then records the ranges of `[lo, t]` and `[lo − 1, t]`.
    #[inline]
    fn push(&mut self, t: usize) {
        let vals = self.vals;
        let v = Self::val(vals, t);
        self.min.push_popping(t, |i| Self::val(vals, i) >= v);
        self.max.push_popping(t, |i| Self::val(vals, i) <= v);
        while let (Some(i), Some(k)) = (self.min.front(), self.max.front()) {
            let (lo, hi) = (Self::val(vals, i), Self::val(vals, k));
            if hi - lo <= self.epsilon {
                self.admitted = self.admitted.max(hi - lo);
                if let Some(p) = self.lo.checked_sub(1) {
                    let p = Self::val(vals, p);
                    self.rejected = self.rejected.min(hi.max(p) - lo.min(p));
                }
                break;
            }
            self.lo = i.min(k) + 1;
            self.min.pop_front_below(self.lo);
            self.max.pop_front_below(self.lo);
        }
    }
}

/// Exact minimum-count segmentation with minimum length `l ≥ 2` (O(n) amortised, see module
/// docs) of `n` steps whose attribute values (`ATTRIBUTE_COUNT` series of `n` words per
/// trajectory, [`attribute_bits`]) are `trajectories` (`None`: not used). Only the series
/// of enabled attributes run. The outer loop runs `n` times; every deque pop is paid for by
/// a push.
fn min_length_dp(
    n: usize,
    trajectories: [Option<&[u32]>; 2],
    c: &Criterion,
    l: usize,
    out: &mut [u32],
    work: &mut [u32],
    stability: &mut Stability,
) -> Outcome {
    let mut rest = work;
    let (Some(best), Some(parent), Some(dqbuf)) = (
        take(&mut rest, n + 1),
        take(&mut rest, n + 1),
        take(&mut rest, n + 1),
    ) else {
        return Outcome::Infeasible;
    };
    // The enabled series, packed at the front (at most SERIES).
    let mut series: [Option<(usize, Series<'_>)>; SERIES] = [const { None }; SERIES];
    let mut active = 0usize;
    for vals in trajectories.into_iter().flatten() {
        for (at, e) in c.epsilon.iter().enumerate() {
            let (Some(e), Some(v)) = (e, vals.get(at * n..(at + 1) * n)) else {
                continue;
            };
            let (Some(slot), Some(ser)) =
                (series.get_mut(active), Series::new(*e, v, &mut rest, n))
            else {
                return Outcome::Infeasible;
            };
            *slot = Some((at, ser));
            active += 1;
        }
    }
    let series = series.get_mut(..active).unwrap_or(&mut []);
    let mut dq = Deque::new(dqbuf);
    let get = |best: &[u32], i: usize| best.get(i).copied().unwrap_or(INF);
    if let Some(b0) = best.get_mut(0) {
        *b0 = 0;
    }
    let mut lo = 0usize;
    for t in 0..n {
        let j = t + 1;
        // The smallest valid start of the conjunction is the largest of the series' own
        // (each criterion is decreasing monotone); [t, t] is always valid (range 0 ≤ ε).
        for (_, ser) in series.iter_mut().flatten() {
            ser.push(t);
            lo = lo.max(ser.lo);
        }
        if j >= l {
            let i = j - l;
            let bi = get(best, i);
            dq.push_popping(i, |k| get(best, k) >= bi);
        }
        dq.pop_front_below(lo);
        let (bj, pj) = match dq.front() {
            Some(i) if get(best, i) != INF => (get(best, i) + 1, i as u32),
            _ => (INF, 0),
        };
        if let (Some(x), Some(p)) = (best.get_mut(j), parent.get_mut(j)) {
            *x = bj;
            *p = pj;
        }
    }
    for (at, ser) in series.iter().flatten() {
        stability.admit(*at, ser.admitted);
        stability.reject(*at, ser.rejected);
    }
    let k = get(best, n);
    if k == INF {
        return Outcome::Infeasible;
    }
    let k = k as usize;
    if k > out.len() {
        return Outcome::TooMany;
    }
    let mut j = n;
    for o in out.iter_mut().take(k).rev() {
        *o = j as u32;
        j = parent.get(j).map_or(0, |&p| p as usize);
    }
    Outcome::Done(k)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::rng::{Rng, StreamId};
    use crate::segment::attribute::{attribute_values, Attribute};
    use proptest::prelude::*;

    const CAP: usize = 64;

    std::thread_local! {
        /// Segmentation passes run by this thread (counted by `Pass::run`).
        pub(crate) static PASSES: core::cell::Cell<u32> = const { core::cell::Cell::new(0) };
    }

    /// Passes of one call of `f`.
    fn passes<T>(f: impl FnOnce() -> T) -> (T, u32) {
        let before = PASSES.with(|p| p.get());
        let out = f();
        (out, PASSES.with(|p| p.get()) - before)
    }

    /// The plain bisection of the relaxation (the algorithm before the interval jumps), through
    /// the public API with no maximum: 24 halvings of `[0, 1]` in `f32`, a success when the
    /// unlimited segmentation has at most `m` segments; the result at the final `hi` (full
    /// relaxation when no step succeeded). Also returns its pass count.
    fn plain_bisection(
        a: &[State],
        b: &[State],
        cf: &SegmentConfig,
        m: usize,
        work: &mut [u32],
    ) -> (Result<Segmentation<CAP>>, u32) {
        let unlimited = |c: Criterion, work: &mut [u32]| {
            let cf = SegmentConfig {
                criterion: c,
                max_segments: None,
                ..*cf
            };
            let (r, _) = passes(|| segment_pair::<CAP>(a, b, 0.1, &cf, work));
            r.ok().filter(|s| s.len() <= m)
        };
        if let Some(s) = unlimited(cf.criterion, work) {
            return (Ok(s), 1);
        }
        if a.len() < cf.min_length {
            return (Err(Error::InvalidArgument), 1);
        }
        let cms = cf.criterion.curvature_min_speed;
        let range = pair_range(a, b, 0.1, cms);
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..BISECTION_STEPS {
            let mid = 0.5 * (lo + hi);
            if unlimited(cf.criterion.relaxed(mid, &range), work).is_some() {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let c = cf.criterion.relaxed(hi, &range);
        let mut s = unlimited(c, work).ok_or(Error::InvalidArgument);
        if let Ok(s) = s.as_mut() {
            s.criterion = c;
        }
        (s, BISECTION_STEPS + 2)
    }

    /// A data-sheet pair (examples_c/embedded/datasheet.c): two 148-step drives at 8–14 m/s,
    /// each with a lane change (a heading bump of random size and time).
    fn lane_change_pair(rng: &mut Rng) -> (Vec<State>, Vec<State>) {
        let mut drive = || {
            let u: [f32; 4] = core::array::from_fn(|_| rng.uniform_in(0.0, 1.0));
            let (mut x, mut y) = (0.0f32, 0.0f32);
            (0..148)
                .map(|t| {
                    let (start, len) = (20.0 + 60.0 * u[0], 20.0 + 30.0 * u[1]);
                    let v = 8.0 + 6.0 * u[2] + 0.05 * t as f32 * (u[3] - 0.5);
                    let ph = (t as f32 - start) / len;
                    let h = if ph > 0.0 && ph < 1.0 {
                        2.4 * (u[3] - 0.5) * ph.min(1.0 - ph)
                    } else {
                        0.0
                    };
                    x += v * 0.1 * (1.0 - 0.5 * h * h);
                    y += v * 0.1 * h;
                    [x, y, h, v]
                })
                .collect()
        };
        let a = drive();
        (a, drive())
    }

    /// A random trajectory: speed and heading random walks (heading starting anywhere on the
    /// circle, so the walk often crosses ±π), positions integrated with simple kinematics.
    pub(crate) fn random_trajectory(rng: &mut Rng, n: usize, dv: f32, dh: f32) -> Vec<State> {
        let dt = 0.1;
        let mut v = rng.uniform_in(0.0, 20.0);
        let mut h = rng.uniform_in(-core::f32::consts::PI, core::f32::consts::PI);
        let (mut x, mut y) = (rng.uniform_in(-50.0, 50.0), rng.uniform_in(-5.0, 5.0));
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            out.push([x, y, h, v]);
            v += dv * rng.normal();
            h += dh * rng.normal();
            if h >= core::f32::consts::PI {
                h -= core::f32::consts::TAU;
            } else if h < -core::f32::consts::PI {
                h += core::f32::consts::TAU;
            }
            x += v * dt * libm::cosf(h);
            y += v * dt * libm::sinf(h);
        }
        out
    }

    pub(crate) fn random_criterion(rng: &mut Rng) -> Criterion {
        let mut c = Criterion::none();
        // At least one attribute on; ε drawn so that segments have a few steps.
        let mask = 1 + rng.below(7);
        if mask & 1 != 0 {
            c = c.with(Attribute::Speed, rng.uniform_in(0.0, 2.0));
        }
        if mask & 2 != 0 {
            c = c.with(Attribute::Heading, rng.uniform_in(0.0, 0.3));
        }
        if mask & 4 != 0 {
            c = c.with(Attribute::Curvature, rng.uniform_in(0.0, 0.3));
        }
        c
    }

    fn vals(s: &[State], c: &Criterion) -> Vec<AttributeValues> {
        let mut v = vec![[0.0; 3]; s.len()];
        attribute_values(s, 0.1, c.curvature_min_speed, &mut v).unwrap();
        v
    }

    /// Brute-force O(n³) DP: minimum number of segments of length ≥ `l` valid on both value
    /// sequences (None if infeasible). Validity by direct range evaluation.
    fn brute_force(
        va: &[AttributeValues],
        vb: &[AttributeValues],
        c: &Criterion,
        l: usize,
    ) -> Option<usize> {
        let n = va.len();
        let mut best = vec![usize::MAX; n + 1];
        best[0] = 0;
        for j in 1..=n {
            for i in 0..j {
                if j - i >= l
                    && best[i] != usize::MAX
                    && c.holds_on(&va[i..j])
                    && c.holds_on(&vb[i..j])
                {
                    best[j] = best[j].min(best[i] + 1);
                }
            }
        }
        (best[n] != usize::MAX).then_some(best[n])
    }

    fn cfg(c: Criterion, l: usize, mode: PairMode) -> SegmentConfig {
        SegmentConfig {
            criterion: c,
            min_length: l,
            max_segments: None,
            mode,
        }
    }

    #[test]
    fn joint_greedy_is_minimal_valid_maximal_and_bounded() {
        let mut rng = Rng::stream(1, StreamId::USER_DEFINED);
        let mut splits = 0;
        for _ in 0..3000 {
            let n = 1 + rng.below(30) as usize;
            let a = random_trajectory(&mut rng, n, 0.5, 0.05);
            let b = random_trajectory(&mut rng, n, 0.5, 0.05);
            let c = random_criterion(&mut rng);
            let (va, vb) = (vals(&a, &c), vals(&b, &c));
            let s: Segmentation<CAP> =
                segment_pair(&a, &b, 0.1, &cfg(c, 1, PairMode::Joint), &mut []).unwrap();
            assert_eq!(Some(s.len()), brute_force(&va, &vb, &c, 1));
            splits += s.len() - 1;
            for r in s.iter() {
                assert!(c.holds_on(&va[r.clone()]) && c.holds_on(&vb[r.clone()]));
                if r.end < n {
                    let longer = r.start..r.end + 1;
                    assert!(
                        !(c.holds_on(&va[longer.clone()]) && c.holds_on(&vb[longer])),
                        "not maximal"
                    );
                }
            }
            let sa: Segmentation<CAP> =
                segment(&a, 0.1, &cfg(c, 1, PairMode::Joint), &mut []).unwrap();
            let sb: Segmentation<CAP> =
                segment(&b, 0.1, &cfg(c, 1, PairMode::Joint), &mut []).unwrap();
            assert_eq!(Some(sa.len()), brute_force(&va, &va, &c, 1));
            let mut union: Vec<u32> = sa.cuts().iter().chain(sb.cuts()).copied().collect();
            union.sort_unstable();
            union.dedup();
            assert!(sa.len().max(sb.len()) <= s.len() && s.len() <= union.len() + 1);
            assert_eq!(count_invalid(&a, 0.1, &c, s.ends()), Ok(0));
            assert_eq!(count_invalid(&b, 0.1, &c, s.ends()), Ok(0));
        }
        // The random data must actually exercise cutting.
        assert!(splits > 3000, "only {splits} cuts");
    }

    #[test]
    fn min_length_dp_equals_quadratic_dp() {
        let mut rng = Rng::stream(2, StreamId::USER_DEFINED);
        let (mut feasible, mut infeasible) = (0, 0);
        for _ in 0..3000 {
            let n = 1 + rng.below(30) as usize;
            let a = random_trajectory(&mut rng, n, 0.5, 0.05);
            let b = random_trajectory(&mut rng, n, 0.5, 0.05);
            let c = random_criterion(&mut rng);
            let l = 2 + rng.below(4) as usize;
            let (va, vb) = (vals(&a, &c), vals(&b, &c));
            let mut work = vec![0u32; work_len(n, l)];
            let got = segment_pair::<CAP>(&a, &b, 0.1, &cfg(c, l, PairMode::Joint), &mut work);
            match brute_force(&va, &vb, &c, l) {
                Some(k) => {
                    feasible += 1;
                    let s = got.unwrap();
                    assert_eq!(s.len(), k);
                    for r in s.iter() {
                        assert!(r.len() >= l);
                        assert!(c.holds_on(&va[r.clone()]) && c.holds_on(&vb[r]));
                    }
                }
                None => {
                    infeasible += 1;
                    assert_eq!(got, Err(Error::InvalidArgument));
                }
            }
        }
        assert!(
            feasible > 500 && infeasible > 100,
            "{feasible} feasible, {infeasible} infeasible"
        );
    }

    #[test]
    fn thesis_rule_takes_the_finer_cuts_and_often_breaks_the_other_trajectory() {
        // Random-walk pairs as in the research note (n = 5–25); the rule's segments are valid on
        // the trajectory whose cuts it took, but often not on the other one.
        let mut rng = Rng::stream(3, StreamId::USER_DEFINED);
        let trials = 3000;
        let mut broken = 0;
        let mut joint_more = 0;
        for _ in 0..trials {
            let n = 5 + rng.below(21) as usize;
            let a = random_trajectory(&mut rng, n, 0.5, 0.02);
            let b = random_trajectory(&mut rng, n, 0.5, 0.02);
            let c = Criterion::none().with(Attribute::Speed, 1.0);
            let t: Segmentation<CAP> =
                segment_pair(&a, &b, 0.1, &cfg(c, 1, PairMode::ThesisRule), &mut []).unwrap();
            let j: Segmentation<CAP> =
                segment_pair(&a, &b, 0.1, &cfg(c, 1, PairMode::Joint), &mut []).unwrap();
            let sa: Segmentation<CAP> =
                segment(&a, 0.1, &cfg(c, 1, PairMode::Joint), &mut []).unwrap();
            let sb: Segmentation<CAP> =
                segment(&b, 0.1, &cfg(c, 1, PairMode::Joint), &mut []).unwrap();
            let (chosen, other) = if sa.len() >= sb.len() {
                (&sa, &b)
            } else {
                (&sb, &a)
            };
            assert_eq!(t.ends(), chosen.ends());
            assert!(j.len() >= t.len());
            let bad_a = count_invalid(&a, 0.1, &c, t.ends()).unwrap();
            let bad_b = count_invalid(&b, 0.1, &c, t.ends()).unwrap();
            let bad_other = count_invalid(other, 0.1, &c, t.ends()).unwrap();
            assert_eq!(
                bad_a + bad_b,
                bad_other,
                "the chosen trajectory's own cuts must be valid on it"
            );
            if bad_other > 0 {
                broken += 1;
            }
            if j.len() > t.len() {
                joint_more += 1;
            }
        }
        let rate = broken as f64 / trials as f64;
        std::println!(
            "thesis rule: a segment breaks the criterion on the other trajectory in {broken}/{trials} pairs ({:.1}%); joint needs more segments in {joint_more}",
            100.0 * rate
        );
        // The research note measured 66% on similar random walks; joint greedy is valid always,
        // so every broken pair must be one where joint needs at least as many segments.
        assert!((0.4..0.9).contains(&rate), "rate {rate}");
        assert!(joint_more <= broken);
    }

    #[test]
    fn heading_wrap_around_is_one_segment() {
        // Driving straight west: headings ±π with tiny noise; raw max − min would be ~2π.
        let states: Vec<State> = (0..50)
            .map(|t| {
                let h = if t % 2 == 0 { 3.138 } else { -3.138 };
                [-(t as f32), 0.0, h, 10.0]
            })
            .collect();
        let c = Criterion::none().with(Attribute::Heading, 0.01);
        let s: Segmentation<4> = segment(&states, 0.1, &SegmentConfig::new(c), &mut []).unwrap();
        assert_eq!(s.ends(), &[50]);
        let raw_range = 3.138f32 - -3.138;
        assert!(raw_range > 6.0);
        // A real heading change across ±π: cut exactly there.
        let turn: Vec<State> = (0..20)
            .map(|t| [0.0, 0.0, if t < 10 { 3.1 } else { -2.9 }, 1.0])
            .collect();
        let s: Segmentation<4> = segment(&turn, 0.1, &SegmentConfig::new(c), &mut []).unwrap();
        assert_eq!(s.ends(), &[10, 20]);
    }

    #[test]
    fn constant_attribute_gives_one_segment() {
        let mut rng = Rng::stream(4, StreamId::USER_DEFINED);
        // Constant speed (exactly), heading wandering: speed criterion with ε = 0.
        let mut s = random_trajectory(&mut rng, 40, 0.0, 0.3);
        for st in s.iter_mut() {
            st[3] = 7.5;
        }
        let c = Criterion::none().with(Attribute::Speed, 0.0);
        for l in [1usize, 3, 40] {
            let mut work = vec![0; work_len(40, l)];
            let cfg = SegmentConfig {
                min_length: l,
                ..SegmentConfig::new(c)
            };
            let seg: Segmentation<2> = segment(&s, 0.1, &cfg, &mut work).unwrap();
            assert_eq!(seg.ends(), &[40]);
        }
    }

    #[test]
    fn zero_tolerance_gives_finest_segmentation_allowed_by_min_length() {
        // Speed ramps strictly (0.1 m/s per step): with ε = 0 every step is its own segment.
        let n = 24;
        let s: Vec<State> = (0..n)
            .map(|t| [t as f32, 0.0, 0.0, 0.1 * t as f32])
            .collect();
        let c = Criterion::none().with(Attribute::Speed, 0.0);
        let seg: Segmentation<32> = segment(&s, 0.1, &SegmentConfig::new(c), &mut []).unwrap();
        assert_eq!(seg.len(), n);
        assert!(seg.iter().all(|r| r.len() == 1));
        // With a minimum length L, ε = 0 is infeasible; bisection relaxes ε just enough, giving
        // the finest segmentation with segments of at least L steps: n / L segments of L steps.
        for l in [2usize, 3, 4, 6] {
            let mut work = vec![0; work_len(n, l)];
            let strict = SegmentConfig {
                min_length: l,
                ..SegmentConfig::new(c)
            };
            assert_eq!(
                segment::<32>(&s, 0.1, &strict, &mut work),
                Err(Error::InvalidArgument)
            );
            let relaxed = SegmentConfig {
                max_segments: Some(32),
                ..strict
            };
            let seg: Segmentation<32> = segment(&s, 0.1, &relaxed, &mut work).unwrap();
            assert_eq!(seg.len(), n / l, "L = {l}");
            assert!(seg.iter().all(|r| r.len() == l));
            let e = seg.criterion().epsilon[0].unwrap();
            assert!(
                e >= 0.1 * (l - 1) as f32 - 1e-4 && e < 0.1 * l as f32,
                "ε = {e}"
            );
        }
    }

    #[test]
    fn max_segments_bisection_meets_the_limit_with_a_minimal_relaxation() {
        let mut rng = Rng::stream(5, StreamId::USER_DEFINED);
        let mut relaxed = 0;
        for _ in 0..300 {
            let n = 2 + rng.below(60) as usize;
            let a = random_trajectory(&mut rng, n, 0.5, 0.05);
            let b = random_trajectory(&mut rng, n, 0.5, 0.05);
            let c = random_criterion(&mut rng);
            let l = 1 + rng.below(3) as usize;
            let m = 1 + rng.below(6) as usize;
            let mode = if rng.below(2) == 0 {
                PairMode::Joint
            } else {
                PairMode::ThesisRule
            };
            let mut work = vec![0; work_len(n, l)];
            let cf = SegmentConfig {
                criterion: c,
                min_length: l,
                max_segments: Some(m),
                mode,
            };
            let Ok(s) = segment_pair::<CAP>(&a, &b, 0.1, &cf, &mut work) else {
                assert!(n < l);
                continue;
            };
            assert!(s.len() <= m);
            assert!(s.iter().all(|r| r.len() >= l));
            let used = *s.criterion();
            if mode == PairMode::Joint {
                assert_eq!(count_invalid(&a, 0.1, &used, s.ends()), Ok(0));
                assert_eq!(count_invalid(&b, 0.1, &used, s.ends()), Ok(0));
            }
            if used != c {
                relaxed += 1;
                // Minimal: a clearly smaller relaxation (1% of the way back) exceeds the limit.
                let mut less = used;
                for (e, e0) in less.epsilon.iter_mut().zip(c.epsilon) {
                    if let (Some(e), Some(e0)) = (e.as_mut(), e0) {
                        *e = e0 + 0.99 * (*e - e0);
                    }
                }
                let strict = SegmentConfig {
                    criterion: less,
                    max_segments: None,
                    ..cf
                };
                match segment_pair::<CAP>(&a, &b, 0.1, &strict, &mut work) {
                    Ok(t) => assert!(t.len() > m, "{} ≤ {m} with less relaxation", t.len()),
                    Err(e) => assert_eq!(e, Error::InvalidArgument),
                }
            } else {
                let strict = SegmentConfig {
                    max_segments: None,
                    ..cf
                };
                assert_eq!(segment_pair::<CAP>(&a, &b, 0.1, &strict, &mut work), Ok(s));
            }
        }
        assert!(relaxed > 50, "only {relaxed} relaxed");
    }

    #[test]
    fn interval_jumps_give_the_plain_bisection_result_in_fewer_passes() {
        let mut rng = Rng::stream(6, StreamId::USER_DEFINED);
        let (mut relaxed, mut ours, mut plain) = (0u32, 0u32, 0u32);
        let (mut worst, mut sheet, mut sheet_cases) = (0u32, 0u32, 0u32);
        for case in 0..1200 {
            // Every third case a data-sheet pair (148 steps, speed 1 m/s and heading 0.1 rad,
            // at least 10 steps, at most 8 segments), else random walks and criteria.
            let (a, b, c, l, m) = if case % 3 == 0 {
                let (a, b) = lane_change_pair(&mut rng);
                let c = Criterion::none()
                    .with(Attribute::Speed, 1.0)
                    .with(Attribute::Heading, 0.1);
                (a, b, c, 10usize, 8usize)
            } else {
                let n = 2 + rng.below(80) as usize;
                let a = random_trajectory(&mut rng, n, 0.5, 0.05);
                let b = random_trajectory(&mut rng, n, 0.5, 0.05);
                let l = 1 + rng.below(6) as usize;
                (
                    a,
                    b,
                    random_criterion(&mut rng),
                    l,
                    1 + rng.below(8) as usize,
                )
            };
            let mode = if rng.below(4) == 0 {
                PairMode::ThesisRule
            } else {
                PairMode::Joint
            };
            let mut work = vec![0; work_len(a.len(), l)];
            let cf = SegmentConfig {
                criterion: c,
                min_length: l,
                max_segments: Some(m),
                mode,
            };
            let (want, p0) = plain_bisection(&a, &b, &cf, m, &mut work);
            let (got, p1) = passes(|| segment_pair::<CAP>(&a, &b, 0.1, &cf, &mut work));
            assert_eq!(got, want, "case {case}");
            assert!(p1 <= p0, "case {case}: {p1} passes > {p0}");
            if p0 > 1 {
                relaxed += 1;
                ours += p1;
                plain += p0;
                if case % 3 == 0 && mode == PairMode::Joint {
                    worst = worst.max(p1);
                    sheet += p1;
                    sheet_cases += 1;
                }
            }
        }
        std::println!(
            "relaxed cases {relaxed}: {ours} passes with the jumps, {plain} plain; data-sheet pairs: {sheet} passes in {sheet_cases}, worst {worst}"
        );
        assert!(relaxed > 300, "only {relaxed} relaxed");
        assert!(2 * ours < plain, "{ours} vs {plain}");
    }

    #[test]
    fn bad_input_is_an_error() {
        let good = [
            [0.0f32, 0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 2.0],
            [2.0, 0.0, 0.0, 3.0],
        ];
        let c = Criterion::none().with(Attribute::Speed, 0.5);
        let cf = SegmentConfig::new(c);
        let mut nan = good;
        nan[1][0] = f32::NAN;
        let mut inf = good;
        inf[2][3] = f32::INFINITY;
        let s = |a: &[State], b: &[State], dt: f32, cf: &SegmentConfig, w: &mut [u32]| {
            segment_pair::<4>(a, b, dt, cf, w)
        };
        assert_eq!(s(&nan, &good, 0.1, &cf, &mut []), Err(Error::NonFinite));
        assert_eq!(s(&good, &inf, 0.1, &cf, &mut []), Err(Error::NonFinite));
        assert_eq!(s(&[], &[], 0.1, &cf, &mut []), Err(Error::Empty));
        assert_eq!(
            s(&good, &good[..2], 0.1, &cf, &mut []),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            s(&good, &good, 0.0, &cf, &mut []),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            s(&good, &good, f32::NAN, &cf, &mut []),
            Err(Error::NonFinite)
        );
        let neg = SegmentConfig::new(c.with(Attribute::Heading, -0.1));
        assert_eq!(
            s(&good, &good, 0.1, &neg, &mut []),
            Err(Error::InvalidArgument)
        );
        let zero_len = SegmentConfig {
            min_length: 0,
            ..cf
        };
        assert_eq!(
            s(&good, &good, 0.1, &zero_len, &mut []),
            Err(Error::InvalidArgument)
        );
        let zero_max = SegmentConfig {
            max_segments: Some(0),
            ..cf
        };
        assert_eq!(
            s(&good, &good, 0.1, &zero_max, &mut []),
            Err(Error::InvalidArgument)
        );
        let over = SegmentConfig {
            max_segments: Some(5),
            ..cf
        };
        assert_eq!(
            s(&good, &good, 0.1, &over, &mut []),
            Err(Error::CapacityExceeded)
        );
        // Three segments needed, capacity two.
        assert_eq!(
            segment_pair::<2>(&good, &good, 0.1, &cf, &mut []),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(
            segment_pair::<0>(&good, &good, 0.1, &cf, &mut []),
            Err(Error::CapacityExceeded)
        );
        let ml = SegmentConfig {
            min_length: 2,
            ..cf
        };
        let mut short = vec![0; work_len(3, 2) - 1];
        assert_eq!(
            s(&good, &good, 0.1, &ml, &mut short),
            Err(Error::BufferTooSmall)
        );
        let ml4 = SegmentConfig {
            min_length: 4,
            max_segments: Some(4),
            ..cf
        };
        let mut work = vec![0; work_len(3, 4)];
        assert_eq!(
            s(&good, &good, 0.1, &ml4, &mut work),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            count_invalid(&good, 0.1, &c, &[1, 1, 3]),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            count_invalid(&good, 0.1, &c, &[2]),
            Err(Error::InvalidArgument)
        );
        assert_eq!(count_invalid(&good, 0.1, &c, &[]), Err(Error::Empty));
        assert_eq!(count_invalid(&good, 0.1, &c, &[1, 2, 3]), Ok(0));
        assert_eq!(count_invalid(&good, 0.1, &c, &[1, 3]), Ok(1));
    }

    #[test]
    fn overflowing_ranges_relax_to_infinity_and_stay_checkable() {
        // Found by the fuzz target: a speed range of 6e38 overflows to +∞, so the full
        // relaxation is ε = +∞, which must still be a valid, checkable criterion.
        let a = [
            [0.0f32, 0.0, 0.0, 3e38],
            [1.0, 0.0, 0.0, -3e38],
            [2.0, 0.0, 0.0, 0.0],
        ];
        let c = Criterion::none().with(Attribute::Speed, 1.0);
        let cf = SegmentConfig {
            max_segments: Some(1),
            ..SegmentConfig::new(c)
        };
        let s = segment_pair::<4>(&a, &a, 0.1, &cf, &mut []).unwrap();
        assert_eq!(s.ends(), &[3]);
        assert_eq!(s.criterion().epsilon[0], Some(f32::INFINITY));
        assert_eq!(count_invalid(&a, 0.1, s.criterion(), s.ends()), Ok(0));
        let c = SegmentConfig::new(Criterion::none().with(Attribute::Speed, f32::INFINITY));
        assert_eq!(
            segment_pair::<4>(&a, &a, 0.1, &c, &mut []).map(|s| s.len()),
            Ok(1)
        );
    }

    #[test]
    fn deterministic_bits() {
        let mut rng = Rng::stream(6, StreamId::USER_DEFINED);
        let a = random_trajectory(&mut rng, 148, 0.3, 0.02);
        let b = random_trajectory(&mut rng, 148, 0.3, 0.02);
        let c = Criterion::none()
            .with(Attribute::Speed, 0.8)
            .with(Attribute::Heading, 0.05);
        let cf = SegmentConfig {
            min_length: 3,
            max_segments: Some(6),
            ..SegmentConfig::new(c)
        };
        let mut w = vec![0; work_len(148, 3)];
        let s1 = segment_pair::<16>(&a, &b, 0.1, &cf, &mut w).unwrap();
        w.iter_mut().for_each(|x| *x = 0xdead_beef);
        let s2 = segment_pair::<16>(&a, &b, 0.1, &cf, &mut w).unwrap();
        assert_eq!(s1, s2);
        assert!(s1.len() <= 6);
    }

    fn arb_states(n: usize) -> impl Strategy<Value = Vec<State>> {
        proptest::collection::vec(
            (-100.0f32..100.0, -10.0f32..10.0, -3.2f32..3.2, 0.0f32..30.0)
                .prop_map(|(x, y, h, v)| [x, y, h, v]),
            n,
        )
    }

    fn arb_pair() -> impl Strategy<Value = (Vec<State>, Vec<State>)> {
        (1usize..25).prop_flat_map(|n| (arb_states(n), arb_states(n)))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn prop_joint_valid_and_bounded((a, b) in arb_pair(), es in 0.0f32..20.0, eh in 0.0f32..3.0, l in 1usize..4) {
            let c = Criterion::none().with(Attribute::Speed, es).with(Attribute::Heading, eh);
            let n = a.len();
            let mut work = vec![0; work_len(n, l)];
            let cf = SegmentConfig { min_length: l, ..SegmentConfig::new(c) };
            match segment_pair::<CAP>(&a, &b, 0.1, &cf, &mut work) {
                Ok(s) => {
                    prop_assert_eq!(s.ends().last().copied(), Some(n as u32));
                    prop_assert_eq!(count_invalid(&a, 0.1, &c, s.ends()), Ok(0));
                    prop_assert_eq!(count_invalid(&b, 0.1, &c, s.ends()), Ok(0));
                    prop_assert!(s.iter().all(|r| r.len() >= l));
                    let sa = segment::<CAP>(&a, 0.1, &cf, &mut work).unwrap();
                    prop_assert!(sa.len() <= s.len());
                }
                Err(e) => prop_assert_eq!(e, Error::InvalidArgument),
            }
        }

        #[test]
        fn prop_more_tolerance_never_more_segments((a, b) in arb_pair(), e in 0.0f32..10.0, f in 1.0f32..3.0) {
            let c1 = Criterion::none().with(Attribute::Speed, e);
            let c2 = Criterion::none().with(Attribute::Speed, e * f);
            let s1 = segment_pair::<CAP>(&a, &b, 0.1, &SegmentConfig::new(c1), &mut []).unwrap();
            let s2 = segment_pair::<CAP>(&a, &b, 0.1, &SegmentConfig::new(c2), &mut []).unwrap();
            prop_assert!(s2.len() <= s1.len());
        }
    }
}

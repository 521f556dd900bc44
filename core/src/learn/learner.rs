//! The [`Learner`]: one posterior and the open query of the thesis' loop (chapter 6).

use super::config::{LearnerConfig, Method, MAX_QUERY_SEGMENTS};
use crate::features::{TrajectoryView, FEATURES};
use crate::math::copy_prefix;
use crate::query::synthesis::SynthesisScratch;
use crate::query::{
    self, AlternativeBuffers, ChoiceBuffers, ChoiceSynthesisReport, ChoiceSynthesisScratch,
    ChoiceWork, PairBuffers, SynthesisWork,
};
use crate::reward::evidence::EvidenceView;
use crate::reward::fold::{accumulate_laplace, QuadraticPrior};
use crate::reward::misspecified::{
    discounted_difference, discounted_features, GridPosterior, GridState, GAMMAS, GAMMA_CELLS,
};
use crate::reward::{
    check_psi, Answer, Choice, Posterior, PosteriorState, SampleSet, Sampler, MAX_CHOICE, MAX_DIM,
    MAX_PSI_NORM,
};
use crate::segment::{segment_pair, segment_psi, Segmentation};
use crate::sim::vehicle::STATE_DIM;
use crate::sim::World;
use crate::{Error, Result};
use core::ops::Range;

/// Checks a caller trajectory for the learner: given per-step features of dimension `dim`
/// (the view's road and NPC, if any, are not read), `1 ≤ n ≤ max_steps`, every state, action
/// and feature finite, and a feature total `Φ` of norm at most `MAX_PSI_NORM/2`; returns `Φ`.
fn check_view(t: &TrajectoryView<'_>, dim: usize, max_steps: usize) -> Result<[f32; MAX_DIM]> {
    let n = t.len();
    if n == 0 {
        return Err(Error::Empty);
    }
    if n > max_steps {
        return Err(Error::CapacityExceeded);
    }
    if t.dim() != dim || t.phi().len() != dim * n {
        return Err(Error::DimensionMismatch);
    }
    crate::error::ensure_finite(t.states().as_flattened())?;
    crate::error::ensure_finite(t.actions())?;
    crate::error::ensure_finite(t.phi())?;
    let total = t.phi_total();
    check_total(&total, dim)?;
    Ok(total)
}

/// What the open query asks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Ask {
    /// One answer about the whole pair (method whole; `ψ = Φ_A − Φ_B`).
    Whole,
    /// One answer per kept segment (method every segment).
    Every,
    /// One answer about kept segment `k` only (method selective).
    Segment(usize),
}

/// One question of the open query: the step range it covers (of both trajectories) and its
/// feature difference `ψ` (eq. 5.6, or `ψ_k` of a segment).
#[derive(Clone, Debug, PartialEq)]
pub struct Question<'q> {
    /// Steps `[start, end)`.
    pub steps: Range<usize>,
    /// `ψ` (`d` floats).
    pub psi: &'q [f32],
}

/// The segment a segmented K-way question asks about ([`Learner::choice_segment`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ChoiceSegment {
    /// Number of common segments of the options.
    pub segments: usize,
    /// The asked segment (index into the segment ends).
    pub chosen: usize,
    /// Its steps `[start, end)` (of every option).
    pub steps: Range<usize>,
    /// Its best-of-K information (nats).
    pub information: f32,
}

/// Whether the `K = rows.len()/d` rows of `rows` differ pairwise (a best-of-K answer about
/// them has no zero difference, [`crate::reward::Choice::new`]).
fn distinct(rows: &[f32], d: usize) -> bool {
    let d = d.max(1);
    let k = rows.len() / d;
    (0..k).all(|i| {
        (i + 1..k).all(
            |j| match (rows.get(i * d..(i + 1) * d), rows.get(j * d..(j + 1) * d)) {
                (Some(a), Some(b)) => a != b,
                _ => false,
            },
        )
    })
}

/// The scalar state of a [`Learner`] besides the arena: configuration, the posterior's
/// state and the open query's bookkeeping. `Clone`, so the C layer keeps it in its handle
/// slot and re-attaches the arena on every call ([`Learner::attach`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LearnerState {
    pub(crate) cfg: LearnerConfig,
    pub(crate) posterior: PosteriorState,
    pub(crate) open: bool,
    /// Steps of A and B of the open query.
    pub(crate) lengths: [u32; 2],
    /// Segments of the open query (`ends` in the word arena).
    pub(crate) segments: u32,
    /// Kept segments (ψ_k ≠ 0; `kept` indices in the word arena, ψ_k in the psi region).
    pub(crate) kept: u32,
    /// The asked kept segment (selective), else 0.
    pub(crate) chosen: u32,
    /// Whether the NPC region holds the open query's NPC states (synthesised queries).
    pub(crate) npc: bool,
    /// Answers given (a K-segment answer counts K).
    pub(crate) answers: u32,
    /// Queries opened.
    pub(crate) queries: u32,
    /// Answers folded into the quadratic prior (past the evidence capacity).
    pub(crate) folded: u32,
    /// Queries closed by a "can't tell" ([`Learner::skip`]; no evidence).
    pub(crate) skipped: u32,
    /// The grid posterior's state (a grid [`LearnerConfig::model`] only).
    pub(crate) grid: Option<GridState>,
}

impl LearnerState {
    /// The configuration.
    pub fn config(&self) -> &LearnerConfig {
        &self.cfg
    }

    /// Number of answers given so far (a `K`-segment answer counts `K`).
    pub fn answers(&self) -> u32 {
        self.answers
    }

    /// Number of queries opened so far.
    pub fn queries(&self) -> u32 {
        self.queries
    }

    /// Number of answers folded into the quadratic prior (past the evidence capacity).
    pub fn folded(&self) -> u32 {
        self.folded
    }

    /// Whether a query waits for its answers.
    pub fn is_open(&self) -> bool {
        self.open
    }
}

/// The learner's trajectory storage (one of A, B) in its arena.
struct TrajectoryBuf<'b> {
    /// `S + 1` rows: `x_0..x_S` while synthesising, post-step states after.
    states: &'b mut [[f32; 4]],
    actions: &'b mut [f32],
    features: &'b mut [f32],
}

/// The regions of the arena besides the posterior, in layout order.
struct Store<'b> {
    pair: [TrajectoryBuf<'b>; 2],
    npc: &'b mut [[f32; 4]],
    psis: &'b mut [f32],
    candidates: &'b mut [f32],
    synthesis: &'b mut [f32],
}

fn take<'b, T>(rest: &mut &'b mut [T], n: usize) -> Result<&'b mut [T]> {
    let r = core::mem::take(rest);
    let (a, b) = r.split_at_mut_checked(n).ok_or(Error::BufferTooSmall)?;
    *rest = b;
    Ok(a)
}

fn split_store<'b>(
    cfg: &LearnerConfig,
    rows: &'b mut [[f32; 4]],
    store: &'b mut [f32],
) -> Result<Store<'b>> {
    let l = cfg.layout();
    let mut r = rows;
    let (sa, sb, npc) = (
        take(&mut r, l.states)?,
        take(&mut r, l.states)?,
        take(&mut r, l.npc)?,
    );
    let mut f = store;
    let (ua, fa, ub, fb) = (
        take(&mut f, l.actions)?,
        take(&mut f, l.features)?,
        take(&mut f, l.actions)?,
        take(&mut f, l.features)?,
    );
    Ok(Store {
        pair: [
            TrajectoryBuf {
                states: sa,
                actions: ua,
                features: fa,
            },
            TrajectoryBuf {
                states: sb,
                actions: ub,
                features: fb,
            },
        ],
        npc,
        psis: take(&mut f, l.psis)?,
        candidates: take(&mut f, l.candidates)?,
        synthesis: take(&mut f, l.synthesis)?,
    })
}

/// Float region `i` of the layout (1 actions A, 2 features A, 3 actions B, 4 features B,
/// 5 segment queries, 6 candidate totals, 7 synthesis work, 8 folded evidence) as a range of
/// the float part after the posterior.
fn float_region(cfg: &LearnerConfig, i: usize) -> Range<usize> {
    match cfg.layout().floats() {
        Some(f) => match (f.get(i), f.get(i + 1), f.get(1)) {
            (Some(&a), Some(&b), Some(&p)) => a - p..b - p,
            _ => 0..0,
        },
        None => 0..0,
    }
}

/// `(ends, kept, segmentation work)` of the word arena.
fn split_words(words: &mut [u32]) -> Result<(&mut [u32], &mut [u32], &mut [u32])> {
    let mut rest = words;
    let ends = take(&mut rest, MAX_QUERY_SEGMENTS)?;
    let kept = take(&mut rest, MAX_QUERY_SEGMENTS)?;
    Ok((ends, kept, rest))
}

/// Words of the word arena besides the segmentation work: segment ends and kept indices.
pub(crate) const QUERY_WORDS: usize = 2 * MAX_QUERY_SEGMENTS;

/// A learner arena split into `(rows, posterior, rest, grid)`.
type ArenaParts<'b> = (
    &'b mut [[f32; 4]],
    &'b mut [f32],
    &'b mut [f32],
    &'b mut [f32],
);

/// Splits a learner arena into `(rows, posterior, rest, grid)` (the grid region is empty
/// for the summing model).
fn split_arena<'b>(cfg: &LearnerConfig, arena: &'b mut [[f32; 4]]) -> Result<ArenaParts<'b>> {
    let rows = cfg.layout().rows().ok_or(Error::CapacityExceeded)?;
    let (r, flat) = arena
        .split_at_mut_checked(rows)
        .ok_or(Error::BufferTooSmall)?;
    let (p, rest) = flat
        .as_flattened_mut()
        .split_at_mut_checked(cfg.posterior.floats_needed())
        .ok_or(Error::BufferTooSmall)?;
    let grid = float_region(cfg, 9);
    let (rest, tail) = rest
        .split_at_mut_checked(grid.start)
        .ok_or(Error::BufferTooSmall)?;
    let g = tail.get_mut(..grid.len()).ok_or(Error::BufferTooSmall)?;
    Ok((r, p, rest, g))
}

/// The grid posterior of a state over its arena region (`None` for the summing model).
///
/// # Errors
/// [`Error::InvalidArgument`] if the state's grid does not match the configuration's model;
/// as [`GridPosterior::attach`].
fn attach_grid<'b>(
    cfg: &LearnerConfig,
    state: &Option<GridState>,
    arena: &'b mut [f32],
) -> Result<Option<GridPosterior<'b>>> {
    match (cfg.grid_config(), state) {
        (None, None) => Ok(None),
        (Some(g), Some(st)) if st.config() == &g => {
            Ok(Some(GridPosterior::attach(st.clone(), arena)?))
        }
        _ => Err(Error::InvalidArgument),
    }
}

/// A learner's scalar state held by value (the default of [`Learner`]).
#[derive(Clone, Debug, PartialEq)]
pub struct OwnedState(LearnerState);

impl core::ops::Deref for OwnedState {
    type Target = LearnerState;
    fn deref(&self) -> &LearnerState {
        &self.0
    }
}

impl core::ops::DerefMut for OwnedState {
    fn deref_mut(&mut self) -> &mut LearnerState {
        &mut self.0
    }
}

/// The active preference learner (module documentation of [`super`]). Its scalar state is
/// `S`: held by value ([`OwnedState`], [`Learner::new`]) or borrowed from a slot
/// (`&mut LearnerState`, [`Learner::attach_in`], what the C layer uses so that no copy of
/// the state lands on a microcontroller's stack).
#[derive(Debug)]
pub struct Learner<'a, S = OwnedState>
where
    S: core::ops::DerefMut<Target = LearnerState>,
{
    st: S,
    post: Posterior<'a>,
    grid: Option<GridPosterior<'a>>,
    rows: &'a mut [[f32; 4]],
    store: &'a mut [f32],
    words: &'a mut [u32],
}

impl<'a, 's> Learner<'a, &'s mut LearnerState> {
    /// Attaches the arenas of the state in `slot` without copying it; the posterior's part
    /// of the slot is brought up to date by [`Learner::finish`]. (Use the learner inside the
    /// returned `Result`, e.g. `if let Ok(l) = &mut r`: moving it out copies it.)
    ///
    /// # Errors
    /// As [`Learner::attach`].
    pub fn attach_in(
        slot: &'s mut LearnerState,
        arena: &'a mut [[f32; 4]],
        words: &'a mut [u32],
    ) -> Result<Self> {
        let (rows, pa, store, ga) = check_attach(slot, arena, words)?;
        let grid = attach_grid(&slot.cfg, &slot.grid, ga)?;
        let post = Posterior::attach(slot.posterior.clone(), pa)?;
        Ok(Learner {
            st: slot,
            post,
            grid,
            rows,
            store,
            words,
        })
    }

    /// Writes the posterior's state back into the slot (only if it changed, so that a
    /// failed call leaves every byte of the slot, padding included, as it was). By
    /// reference: the C layer keeps the learner where [`Learner::attach_in`]'s result is
    /// (no move of it, whose copy would sit on the stack beside it).
    pub fn finish(&mut self) {
        let Learner { st, post, grid, .. } = self;
        let new = post.state();
        if st.posterior != *new {
            st.posterior = new.clone();
        }
        if let Some(g) = grid {
            let new = g.state();
            if st.grid.as_ref() != Some(new) {
                st.grid = Some(new.clone());
            }
        }
    }
}

/// The checks of [`Learner::attach`] and the arena split.
fn check_attach<'b>(
    state: &LearnerState,
    arena: &'b mut [[f32; 4]],
    words: &[u32],
) -> Result<ArenaParts<'b>> {
    let cfg = &state.cfg;
    cfg.validate()?;
    if arena.len() < cfg.rows_needed() || words.len() < QUERY_WORDS + cfg.words_needed() {
        return Err(Error::BufferTooSmall);
    }
    state.check_query()?;
    split_arena(cfg, arena)
}

impl<'a> Learner<'a> {
    /// A new learner over `arena` (at least [`LearnerConfig::rows_needed`] rows) and
    /// `words` (at least [`LearnerConfig::words_needed`] + 128 words; see
    /// [`Learner::words_for`]): the posterior's prior samples (seed `cfg.seed`), no query.
    ///
    /// # Errors
    /// As [`LearnerConfig::validate`]; [`Error::BufferTooSmall`] if a buffer is too short.
    /// Nothing is written on error.
    pub fn new(
        cfg: LearnerConfig,
        arena: &'a mut [[f32; 4]],
        words: &'a mut [u32],
    ) -> Result<Self> {
        cfg.validate()?;
        if arena.len() < cfg.rows_needed() || words.len() < Self::words_for(&cfg) {
            return Err(Error::BufferTooSmall);
        }
        let (rows, pa, store, ga) = split_arena(&cfg, arena)?;
        let grid = match cfg.grid_config() {
            Some(g) => Some(GridPosterior::new(g, ga, cfg.seed)?),
            None => None,
        };
        let post = Posterior::new(cfg.posterior, pa, cfg.seed)?;
        rows.iter_mut().for_each(|v| *v = [0.0; 4]);
        store.iter_mut().for_each(|v| *v = 0.0);
        words.iter_mut().for_each(|v| *v = 0);
        Ok(Learner {
            st: OwnedState(LearnerState {
                cfg,
                posterior: post.state().clone(),
                open: false,
                lengths: [0; 2],
                segments: 0,
                kept: 0,
                chosen: 0,
                npc: false,
                answers: 0,
                queries: 0,
                folded: 0,
                skipped: 0,
                grid: grid.as_ref().map(|g| g.state().clone()),
            }),
            post,
            grid,
            rows,
            store,
            words,
        })
    }

    /// Re-attaches the arenas of a saved state (no re-initialisation); they must be the ones
    /// the state was built with (or bit-copies).
    ///
    /// # Errors
    /// As [`LearnerConfig::validate`] and [`Posterior::attach`]; [`Error::BufferTooSmall`];
    /// [`Error::InvalidArgument`] if the state is inconsistent (open query bookkeeping out
    /// of range).
    pub fn attach(
        state: LearnerState,
        arena: &'a mut [[f32; 4]],
        words: &'a mut [u32],
    ) -> Result<Self> {
        let (rows, pa, store, ga) = check_attach(&state, arena, words)?;
        let grid = attach_grid(&state.cfg, &state.grid, ga)?;
        let post = Posterior::attach(state.posterior.clone(), pa)?;
        Ok(Learner {
            st: OwnedState(state),
            post,
            grid,
            rows,
            store,
            words,
        })
    }

    /// Gives back the scalar state, releasing the arenas.
    pub fn into_state(self) -> LearnerState {
        let mut st = self.st.0;
        st.posterior = self.post.into_state();
        st.grid = self.grid.map(|g| g.into_state());
        st
    }
}

impl<'a> Learner<'a, OwnedState> {
    /// Words of the word arena for `cfg`: 128 (the open query's segment ends and kept
    /// indices) plus the segmentation work ([`LearnerConfig::words_needed`]).
    pub const fn words_for(cfg: &LearnerConfig) -> usize {
        QUERY_WORDS + cfg.words_needed()
    }

    /// Floats of the caller workspace of [`Learner::next_choice_synthesized`] for `k`
    /// options of `h` steps: the synthesis' [`ChoiceWork`] (`29·k·h + 4·h + 10·k`) and the
    /// options' states `x_0..x_H` before only the post-step states are copied out
    /// (`4·k·(h + 1)`), `33·k·h + 4·h + 14·k` in all.
    pub const fn choice_work_floats(k: usize, h: usize) -> usize {
        ChoiceWork::floats_needed(k, h) + k * (h + 1) * STATE_DIM
    }
}

/// The words of a validated saved learner, in the order [`Learner::restore_parts`] reads them
/// (the reader lives in `save.rs`, which depends on this file, not the other way round).
pub(crate) trait SavedWords {
    /// The next float.
    fn f32(&mut self) -> f32;
    /// The next word.
    fn word(&mut self) -> u32;
}

impl<'a, S: core::ops::DerefMut<Target = LearnerState>> Learner<'a, S> {
    /// The scalar state (its posterior part is brought up to date by
    /// [`Learner::into_state`] or [`Learner::finish`]; read the posterior through
    /// [`Learner::posterior`]).
    pub fn state(&self) -> &LearnerState {
        &self.st
    }

    /// The configuration.
    pub fn config(&self) -> &LearnerConfig {
        &self.st.cfg
    }

    /// The posterior (read-only): the summing model's, which chooses the queries (also with
    /// a grid [`LearnerConfig::model`]; its estimate is [`Learner::grid`]).
    pub fn posterior(&self) -> &Posterior<'a> {
        &self.post
    }

    /// The grid posterior of a grid [`LearnerConfig::model`] (read-only; `None` for the
    /// summing model): the learner's estimate ([`Learner::mean`] and the other read-outs)
    /// and its cell weights ([`GridPosterior::cell_weights`]).
    pub fn grid(&self) -> Option<&GridPosterior<'a>> {
        self.grid.as_ref()
    }

    /// Number of answers given so far (a `K`-segment answer counts `K`).
    pub fn answers(&self) -> u32 {
        self.st.answers
    }

    /// Number of queries closed by "can't tell" ([`Learner::skip`]).
    pub fn skipped(&self) -> u32 {
        self.st.skipped
    }

    // ---- the open query --------------------------------------------------------------

    /// What the open query asks, `None` if no query is open.
    pub fn ask(&self) -> Option<Ask> {
        if !self.st.open {
            return None;
        }
        Some(match self.st.cfg.method {
            Method::Whole => Ask::Whole,
            Method::Every => Ask::Every,
            Method::Selective => Ask::Segment(self.st.chosen as usize),
        })
    }

    /// Number of answers the open query needs (0 if none is open, or if every segment of the
    /// pair has `ψ_k = 0`, when [`Learner::answer`] with no answer closes it).
    pub fn questions(&self) -> usize {
        if !self.st.open {
            return 0;
        }
        match self.st.cfg.method {
            Method::Every => self.st.kept as usize,
            _ => (self.st.kept as usize).min(1),
        }
    }

    fn buf_region(&self, k: usize) -> Option<TrajectoryView<'_>> {
        let cfg = &self.st.cfg;
        let (rows, d) = (cfg.layout().states, cfg.dim());
        let n = *self.st.lengths.get(k)? as usize;
        let states = self.rows.get(k * rows..k * rows + n)?;
        let ua = float_region(cfg, 1 + 2 * k);
        let fa = float_region(cfg, 2 + 2 * k);
        let actions = self.store.get(ua.start..ua.start + 2 * n)?;
        let features = self.store.get(fa.start..fa.start + d * n)?;
        let view = TrajectoryView::from_features(states, actions, features, d).ok()?;
        if !self.st.npc {
            return Some(view);
        }
        let base = 2 * rows;
        view.with_npc(self.rows.get(base..base + n)?).ok()
    }

    /// Trajectory `k` (0 = A, 1 = B) of the open query, `None` if none is open: its states,
    /// actions and per-step features (`d` per step), with the NPC states of a synthesised
    /// query; no road (the learner keeps none: a synthesised query's is its world's).
    pub fn trajectory(&self, k: usize) -> Option<TrajectoryView<'_>> {
        if !self.st.open {
            return None;
        }
        self.buf_region(k)
    }

    /// NPC states after each step (`4n`) of a synthesised open query (shared by A and B);
    /// empty for caller trajectories or without an open query.
    pub fn npc(&self) -> &[f32] {
        if !(self.st.open && self.st.npc) {
            return &[];
        }
        let base = 2 * self.st.cfg.layout().states;
        let [n, _] = self.st.lengths;
        let n = n as usize;
        self.rows
            .get(base..base + n)
            .map(|r| r.as_flattened())
            .unwrap_or(&[])
    }

    /// Segment ends of the open query's segmentation (`e_0 < … < e_{K−1}`, step indices; one
    /// segment `[0, min(n_A, n_B))` for the whole method or a pair of unequal lengths).
    pub fn segment_ends(&self) -> &[u32] {
        if !self.st.open {
            return &[];
        }
        self.words.get(..self.st.segments as usize).unwrap_or(&[])
    }

    /// Kept segment `j` (ψ ≠ 0): its index into [`Learner::segment_ends`], its steps and `ψ`.
    fn kept_question(&self, j: usize) -> Option<(usize, Question<'_>)> {
        if j >= self.st.kept as usize {
            return None;
        }
        let seg = *self.words.get(MAX_QUERY_SEGMENTS + j)? as usize;
        let ends = self.segment_ends();
        let end = *ends.get(seg)? as usize;
        let start = if seg == 0 {
            0
        } else {
            *ends.get(seg - 1)? as usize
        };
        let d = self.st.cfg.dim();
        let base = float_region(&self.st.cfg, 5).start;
        let psi = self.store.get(base + j * d..base + (j + 1) * d)?;
        Some((
            seg,
            Question {
                steps: start..end,
                psi,
            },
        ))
    }

    /// Number of kept segments of the open query (`ψ_k ≠ 0`; 1 for the whole method unless
    /// `ψ = 0`).
    pub fn segments(&self) -> usize {
        if self.st.open {
            self.st.kept as usize
        } else {
            0
        }
    }

    /// Question `i` of the open query (`i < questions()`): its steps and `ψ`.
    pub fn question(&self, i: usize) -> Option<Question<'_>> {
        if i >= self.questions() {
            return None;
        }
        let j = match self.st.cfg.method {
            Method::Every => i,
            _ => self.st.chosen as usize,
        };
        self.kept_question(j).map(|(_, q)| q)
    }

    /// Index into [`Learner::segment_ends`] of question `i`.
    pub fn question_segment(&self, i: usize) -> Option<usize> {
        let j = match self.st.cfg.method {
            Method::Every => i,
            _ => self.st.chosen as usize,
        };
        if i >= self.questions() {
            return None;
        }
        self.kept_question(j).map(|(s, _)| s)
    }

    /// The folded evidence `H` (`d²`) then `b` (`d`) ([`crate::reward::fold`]).
    pub(crate) fn fold_region(&self) -> &[f32] {
        self.store.get(float_region(&self.st.cfg, 8)).unwrap_or(&[])
    }

    /// Indices (into [`Learner::segment_ends`]) of the kept segments of the open query.
    pub(crate) fn kept_indices(&self) -> &[u32] {
        let k = if self.st.open {
            self.st.kept as usize
        } else {
            0
        };
        self.words
            .get(MAX_QUERY_SEGMENTS..MAX_QUERY_SEGMENTS + k)
            .unwrap_or(&[])
    }

    /// `ψ_k` of the kept segments of the open query, row-major.
    pub(crate) fn kept_psis(&self) -> &[f32] {
        let k = if self.st.open {
            self.st.kept as usize
        } else {
            0
        };
        let d = self.st.cfg.dim();
        let base = float_region(&self.st.cfg, 5).start;
        self.store.get(base..base + k * d).unwrap_or(&[])
    }

    /// Writes a validated saved state ([`Learner::restore`]): the posterior's arena float
    /// `i` from `arena(i)`, the folded evidence, the grid posterior's saved parts and the
    /// open query's regions from `q` (A's states, actions, features, B's, NPC, ends, kept
    /// indices, ψ), then the scalars.
    pub(crate) fn restore_parts(
        &mut self,
        state: LearnerState,
        arena: impl FnMut(usize) -> f32,
        mut q: impl SavedWords,
    ) -> Result<()> {
        let cfg = state.cfg;
        if cfg != self.st.cfg {
            return Err(Error::DimensionMismatch);
        }
        self.post.overwrite(state.posterior.clone(), arena)?;
        let d = cfg.dim();
        let fold = float_region(&cfg, 8);
        if let Some(f) = self.store.get_mut(fold) {
            f.iter_mut().for_each(|v| *v = q.f32());
        }
        if let (Some(g), Some(gs)) = (self.grid.as_mut(), &state.grid) {
            g.overwrite(gs.clone(), || q.f32())?;
        }
        if state.open {
            let st = split_store(&cfg, self.rows, self.store)?;
            let [na, nb] = state.lengths;
            for (buf, n) in st.pair.into_iter().zip([na as usize, nb as usize]) {
                buf.states
                    .iter_mut()
                    .take(n)
                    .flatten()
                    .for_each(|v| *v = q.f32());
                buf.actions
                    .iter_mut()
                    .take(2 * n)
                    .for_each(|v| *v = q.f32());
                buf.features
                    .iter_mut()
                    .take(d * n)
                    .for_each(|v| *v = q.f32());
            }
            if state.npc {
                st.npc
                    .iter_mut()
                    .take(na as usize)
                    .flatten()
                    .for_each(|v| *v = q.f32());
            }
            let (ends, kept, _) = split_words(self.words)?;
            ends.iter_mut()
                .take(state.segments as usize)
                .for_each(|v| *v = q.word());
            kept.iter_mut()
                .take(state.kept as usize)
                .for_each(|v| *v = q.word());
            st.psis
                .iter_mut()
                .take(state.kept as usize * d)
                .for_each(|v| *v = q.f32());
        }
        *self.st = state;
        Ok(())
    }

    /// The asked `ψ` rows of the open query, row-major (`questions()·d` floats).
    fn asked_psis(&self) -> &[f32] {
        let d = self.st.cfg.dim();
        let base = float_region(&self.st.cfg, 5).start;
        let (first, count) = match self.st.cfg.method {
            Method::Every => (0, self.questions()),
            _ => (self.st.chosen as usize, self.questions()),
        };
        self.store
            .get(base + first * d..base + (first + count) * d)
            .unwrap_or(&[])
    }

    /// Information (nats) the answers of the open query are expected to give: the
    /// information gain of its `ψ` (whole, selective; eq. 5.8–5.10), the joint information
    /// of its `K` segments (every segment, eq. 5.12; for `K > 8` the sum of the segments'
    /// information gains, an upper bound). 0 for a query without questions.
    ///
    /// # Errors
    /// [`Error::Empty`] if no query is open.
    pub fn information(&self) -> Result<f32> {
        if !self.st.open {
            return Err(Error::Empty);
        }
        let k = self.questions();
        if k == 0 {
            return Ok(0.0);
        }
        let (p, d) = (&self.post, self.st.cfg.dim());
        let set = p.sample_set()?;
        let psis = self.asked_psis();
        if k == 1 {
            query::information_gain(&set, psis)
        } else if k <= query::MAX_JOINT_SEGMENTS {
            query::joint_information(&set, psis)
        } else {
            let mut sum = 0.0f32;
            for psi in psis.chunks_exact(d.max(1)) {
                sum += query::information_gain(&set, psi)?;
            }
            Ok(sum)
        }
    }

    // ---- opening a query -------------------------------------------------------------

    /// Opens a query on a caller-supplied pair (A = `a`, B = `b`): stores both, segments
    /// them and chooses what to ask ([`Learner::ask`]). An open query is replaced.
    ///
    /// # Errors
    /// Checked before anything changes: [`Error::Empty`] (a trajectory without steps),
    /// [`Error::CapacityExceeded`] (longer than `max_steps`), [`Error::DimensionMismatch`]
    /// (array lengths), [`Error::NonFinite`]; [`Error::InvalidArgument`] for a feature
    /// total of norm above `MAX_PSI_NORM/2`. Then, as [`crate::segment::segment_pair`]
    /// (segmentation infeasible, e.g. fewer steps than the minimum length): the query is
    /// not opened (any previous open query is closed); the posterior never changes.
    pub fn next_query_from_pair(
        &mut self,
        a: &TrajectoryView<'_>,
        b: &TrajectoryView<'_>,
    ) -> Result<()> {
        let (d, s) = (self.st.cfg.dim(), self.st.cfg.max_steps);
        for t in [a, b] {
            check_view(t, d, s)?;
        }
        self.store_pair(a, b)?;
        self.open_query(false, None)
    }

    /// Opens a query on the pair of `candidates` (2 ≤ N ≤ `max_candidates`) whose
    /// `ψ = Φ_i − Φ_j` maximises the acquisition (exhaustive over the `N(N−1)/2` pairs,
    /// [`crate::query::best_pair`]; [`crate::query::Acquisition::Random`] draws from the
    /// posterior's query stream; with a grid model and [`LearnerConfig::model_queries`],
    /// [`crate::query::misspecified::best_pair`] over the candidates' discounted totals
    /// `Φ_γ` and the grid posterior's answer model); A = the smaller index. Then as
    /// [`Learner::next_query_from_pair`]. Returns the chosen indices `(i, j)`.
    ///
    /// # Errors
    /// As [`Learner::next_query_from_pair`] for every candidate; [`Error::InvalidArgument`]
    /// for `N < 2`; [`Error::CapacityExceeded`] for `N > max_candidates`.
    pub fn next_query_from_candidates(
        &mut self,
        candidates: &[TrajectoryView<'_>],
    ) -> Result<(usize, usize)> {
        self.next_query_from_candidates_with(candidates.len(), |i| {
            candidates.get(i).copied().ok_or(Error::InvalidArgument)
        })
    }

    /// [`Learner::next_query_from_candidates`] over `n` candidates given by `candidate(i)`
    /// (`i < n`; called at most twice per candidate plus twice in all), so that a candidate
    /// set needs no array of views: the C layer reads each one from its packed arrays
    /// instead of keeping up to 64 views on a microcontroller's stack.
    ///
    /// # Errors
    /// As [`Learner::next_query_from_candidates`]; an error of `candidate` is returned as is
    /// (nothing changes).
    pub fn next_query_from_candidates_with<'c>(
        &mut self,
        n: usize,
        candidate: impl Fn(usize) -> Result<TrajectoryView<'c>>,
    ) -> Result<(usize, usize)> {
        let cfg = self.st.cfg;
        let (d, s) = (cfg.dim(), cfg.max_steps);
        if n < 2 {
            return Err(Error::InvalidArgument);
        }
        if n > cfg.max_candidates {
            return Err(Error::CapacityExceeded);
        }
        for i in 0..n {
            check_view(&candidate(i)?, d, s)?;
        }
        // Validated: from here on only scratch is written until the pair is chosen.
        let mut qrng = self.post.query_rng().clone();
        let pair = {
            let st = split_store(&cfg, self.rows, self.store)?;
            match (self.grid.as_mut(), cfg.model_queries) {
                (Some(g), true) => {
                    // The grid model: the discounted totals Φ_γ of every candidate.
                    let per = GAMMA_CELLS * d;
                    let totals = st
                        .candidates
                        .get_mut(..n * per)
                        .ok_or(Error::BufferTooSmall)?;
                    for (i, row) in totals.chunks_exact_mut(per.max(1)).enumerate() {
                        let c = candidate(i)?;
                        for (gamma, out) in GAMMAS.iter().zip(row.chunks_exact_mut(d.max(1))) {
                            discounted_features(c.phi(), d, *gamma, out)?;
                        }
                    }
                    let model = g.answer_model()?;
                    query::misspecified::best_pair(&model, totals, cfg.acquisition, &mut qrng)?
                }
                _ => {
                    let feats = st
                        .candidates
                        .get_mut(..n * d)
                        .ok_or(Error::BufferTooSmall)?;
                    for (i, row) in feats.chunks_exact_mut(d.max(1)).enumerate() {
                        let total = candidate(i)?.phi_total();
                        row.iter_mut().zip(total).for_each(|(o, v)| *o = v);
                    }
                    let p = &self.post;
                    query::best_pair(&p.sample_set()?, feats, cfg.acquisition, &mut qrng)?
                }
            }
        };
        let (a, b) = (candidate(pair.first)?, candidate(pair.second)?);
        self.store_pair(&a, &b)?;
        self.open_query(false, Some(qrng))?;
        Ok((pair.first, pair.second))
    }

    /// Opens a query on a pair synthesised from the start of `world` (its current ego and
    /// NPC states; thesis section 5.4, [`crate::query::synthesize`]) with the configured
    /// synthesis settings, objective [`LearnerConfig::synthesis_objective`] and starts
    /// seeded by `seed`; both trajectories run `synthesis.horizon` steps. With a grid model
    /// and [`LearnerConfig::model_queries`] the information gain objective is the grid
    /// model's of the discounted differences
    /// ([`crate::query::synthesis::synthesize_grid_into_with`]) and the other objectives run
    /// on the grid posterior's particles. Then as [`Learner::next_query_from_pair`]; the NPC
    /// states are kept ([`Learner::npc`]).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] without synthesis (`synthesis.horizon == 0`) or with
    /// [`crate::query::Acquisition::Random`]; [`Error::DimensionMismatch`] unless `d = 5`;
    /// as [`crate::query::synthesize`] (nothing changed). After a successful synthesis, as
    /// [`Learner::next_query_from_pair`] for the segmentation.
    ///
    /// The optimiser's state (a [`SynthesisScratch`], about 9.4 KB) is on the stack here;
    /// [`Learner::next_query_synthesized_with`] takes it from the caller (the C ABI keeps it
    /// in the learner's memory, so the call fits the firmware's 4 KB of stack).
    pub fn next_query_synthesized(&mut self, world: &World, seed: u64) -> Result<()> {
        let mut scratch = SynthesisScratch::BLANK;
        self.next_query_synthesized_with(world, seed, &mut scratch)
    }

    /// [`Learner::next_query_synthesized`] with the optimiser's state in `scratch` (its
    /// content after the call is scratch); same bits.
    ///
    /// # Errors
    /// As [`Learner::next_query_synthesized`].
    pub fn next_query_synthesized_with(
        &mut self,
        world: &World,
        seed: u64,
        scratch: &mut SynthesisScratch,
    ) -> Result<()> {
        let cfg = self.st.cfg;
        let sc = cfg.synthesis_for(seed)?;
        let h = sc.horizon as usize;
        {
            let st = split_store(&cfg, self.rows, self.store)?;
            let mut work = SynthesisWork::new(st.synthesis)?;
            let [a, b] = st.pair;
            let out = PairBuffers {
                states: [a.states.as_flattened_mut(), b.states.as_flattened_mut()],
                controls: [a.actions, b.actions],
                phi: [a.features, b.features],
                npc: st.npc.as_flattened_mut(),
            };
            match (self.grid.as_mut(), cfg.model_queries) {
                // The grid-aware objective: the grid information gain of the discounted
                // differences (`query::synthesis`, *Objectives*).
                (Some(g), true) if sc.objective == query::Acquisition::InformationGain => {
                    synthesize_grid(g, world, &sc, &mut work, out, scratch)?;
                }
                (grid, queries) => {
                    let set = match (grid, queries) {
                        (Some(g), true) => {
                            SampleSet::new(g.samples(), g.weights(), cfg.dim(), cfg.posterior.beta)?
                        }
                        _ => self.post.sample_set()?,
                    };
                    query::synthesis::synthesize_into_with(
                        world, &set, &sc, &mut work, out, scratch,
                    )?;
                }
            }
        }
        // The buffers now hold the pair: x_0..x_H; keep the post-step states x_1..x_H.
        let st = split_store(&cfg, self.rows, self.store)?;
        for t in st.pair {
            crate::math::move_left(t.states, 1, 0, h);
        }
        self.st.lengths = [h as u32; 2];
        self.open_query(true, None)
    }

    /// Synthesises a best-of-K query of `k` trajectories (`2 ≤ k ≤ MAX_CHOICE`) on the
    /// learner's posterior from the start of `world` (its current ego and NPC states;
    /// thesis section 5.4 with `K` options, [`crate::query::synthesize_choice`]) with the
    /// learner's synthesis settings and starts seeded by `seed`. The objective is the
    /// best-of-K information gain (the only K-way objective, whatever
    /// [`LearnerConfig::acquisition`]; volume removal and the joint information of segments
    /// are pairwise); every option runs `synthesis.horizon` steps.
    ///
    /// The learner does not change: no query is opened (an open pair query stays open) and
    /// no random stream is drawn. The `K` options are written to `out` in the form the
    /// learner stores trajectories and [`Learner::answer_choice`] takes them back: option
    /// `c`'s post-step states `x_1..x_H` at `states[c·H·4 ..]` (`K·H·4` floats; not the
    /// `K·(H+1)·4` of [`crate::query::synthesize_choice`]: the shared start is the report's
    /// `start`), its controls at `controls[c·H·2 ..]`, per-step features at
    /// `phi[c·H·5 ..]`, and the NPC states after each step (`H·4`, or `npc` empty). The
    /// answer ("option c is best", or a ranking) goes in through [`Learner::answer_choice`]
    /// with these trajectories. `K = 2` gives the trajectories of
    /// [`Learner::next_query_synthesized`] bit for bit when the learner's pair objective is
    /// the information gain of the whole `ψ` ([`LearnerConfig::synthesis_objective`]).
    ///
    /// Memory: `work` of [`Learner::choice_work_floats`]`(k, H)` floats and the optimiser's
    /// state `scratch` (about 18 KB), both the caller's; their content after the call is
    /// scratch.
    ///
    /// # Errors
    /// Checked before anything is written (`out` unchanged; the learner never changes):
    /// [`Error::InvalidArgument`] for a grid [`LearnerConfig::model`] (its likelihood has no
    /// K-way term, so [`Learner::answer_choice`] would refuse the answer), without synthesis
    /// (`synthesis.horizon == 0`), with [`crate::query::Acquisition::Random`], or `k < 2`;
    /// [`Error::CapacityExceeded`] for `k > MAX_CHOICE`; [`Error::BufferTooSmall`] for a
    /// short `work` or buffer of `out`; [`Error::DimensionMismatch`] unless `d = 5`; as
    /// [`crate::query::synthesize_choice`] (settings out of range for the world's car, every
    /// start non-finite).
    pub fn next_choice_synthesized(
        &self,
        world: &World,
        seed: u64,
        k: usize,
        work: &mut [f32],
        scratch: &mut ChoiceSynthesisScratch,
        out: ChoiceBuffers<'_>,
    ) -> Result<ChoiceSynthesisReport> {
        let cfg = &self.st.cfg;
        if self.grid.is_some() {
            return Err(Error::InvalidArgument);
        }
        if k > MAX_CHOICE {
            return Err(Error::CapacityExceeded);
        }
        if k < 2 {
            return Err(Error::InvalidArgument);
        }
        let mut sc = cfg.synthesis_for(seed)?;
        sc.objective = query::Acquisition::InformationGain;
        let h = sc.horizon as usize;
        let ChoiceBuffers {
            states,
            controls,
            phi,
            npc,
        } = out;
        let states = states
            .get_mut(..k * h * STATE_DIM)
            .ok_or(Error::BufferTooSmall)?;
        let (full, rest) = work
            .split_at_mut_checked(k * (h + 1) * STATE_DIM)
            .ok_or(Error::BufferTooSmall)?;
        let set = self.post.sample_set()?;
        let bufs = ChoiceBuffers {
            states: full,
            controls,
            phi,
            npc,
        };
        let r = query::synthesize_choice(
            world,
            &set,
            &sc,
            k,
            &mut ChoiceWork::new(rest),
            bufs,
            scratch,
        )?;
        // Option c's x_1..x_H, without the shared start x_0 (by index: no chunk iterator of
        // variable size, whose length division is a panic path for the firmware's link).
        let n = h * STATE_DIM;
        for c in 0..k {
            if let (Some(dst), Some(src)) = (
                states.get_mut(c * n..(c + 1) * n),
                full.get(c * (n + STATE_DIM) + STATE_DIM..(c + 1) * (n + STATE_DIM)),
            ) {
                copy_prefix(dst, src);
            }
        }
        Ok(r)
    }

    /// The segmented K-way question (issue 20; thesis section 5.10's selective method with
    /// `K` options): the `k = options.len()` options (`2 ≤ k ≤ MAX_CHOICE`, caller
    /// trajectories of equal length `n` with per-step features, e.g. those of
    /// [`Learner::next_choice_synthesized`]) are cut at common steps by the learner's
    /// segmentation ([`crate::segment::segment_options`]: for `k = 2` the pair's
    /// [`crate::segment::segment_pair`], for `k > 2` the common refinement of the pairs
    /// `(0, c)`), segments where two options have equal totals are dropped (nothing could be
    /// learnt from them, as `ψ_k = 0` for a pair), and the kept segment of largest best-of-K
    /// information ([`crate::query::segment_choice_information`], first on ties) is the one
    /// to ask about. Writes the segment ends to `ends` and returns the chosen segment. The
    /// answer goes in through [`Learner::answer_choice`] with each option's steps of that
    /// segment. For `k = 2` the ends, the chosen segment and its information are those of
    /// [`Learner::next_query_from_pair`] on the same pair with the selective method, bit for
    /// bit. The learner does not change.
    ///
    /// Asking every kept segment (method every segment, eq. 5.12) is not offered for
    /// `k > 2`: a best-of-K answer per segment can be given segment by segment through
    /// [`Learner::answer_choice`] (one update each, not one multiple-evidence update).
    ///
    /// `work`: [`crate::segment::work_len`]`(n, min_length)` words of scratch.
    ///
    /// # Errors
    /// Checked before anything is written: as [`Learner::answer_choice`] for every option
    /// (and [`Error::InvalidArgument`] for a grid [`LearnerConfig::model`]);
    /// [`Error::InvalidArgument`] for `k < 2`; [`Error::CapacityExceeded`] for
    /// `k > MAX_CHOICE`; [`Error::DimensionMismatch`] for options of different lengths;
    /// [`Error::BufferTooSmall`] if `ends` is shorter than the number of segments; as
    /// [`crate::segment::segment_options`]; [`Error::Empty`] if every segment has two options
    /// with equal totals.
    pub fn choice_segment(
        &self,
        options: &[TrajectoryView<'_>],
        work: &mut [u32],
        ends: &mut [u32],
    ) -> Result<ChoiceSegment> {
        let cfg = &self.st.cfg;
        let (d, k) = (cfg.dim(), options.len());
        if self.grid.is_some() {
            return Err(Error::InvalidArgument);
        }
        let mut f = [0.0f32; MAX_CHOICE * MAX_DIM];
        self.option_totals(options, &mut f)?;
        if k < 2 {
            return Err(Error::InvalidArgument);
        }
        let n = options.first().map_or(0, |t| t.len());
        if options.iter().any(|t| t.len() != n) {
            return Err(Error::DimensionMismatch);
        }
        let mut seg: Segmentation<MAX_QUERY_SEGMENTS> = Segmentation::empty();
        crate::segment::segment_options(
            k,
            |c| {
                options
                    .get(c)
                    .map(|t| t.states())
                    .ok_or(Error::InvalidArgument)
            },
            cfg.dt,
            &cfg.segmentation,
            work,
            &mut seg,
        )?;
        let out = ends.get_mut(..seg.len()).ok_or(Error::BufferTooSmall)?;
        let set = self.post.sample_set()?;
        let mut best: Option<ChoiceSegment> = None;
        for (s, steps) in seg.iter().enumerate() {
            // The options' totals over the segment's steps (the order of the pair's ψ_k).
            let rows = f.get_mut(..k * d).ok_or(Error::CapacityExceeded)?;
            for (c, t) in options.iter().enumerate() {
                let phi = t
                    .phi()
                    .get(steps.start * d..steps.end * d)
                    .ok_or(Error::DimensionMismatch)?;
                let row = rows
                    .get_mut(c * d..(c + 1) * d)
                    .ok_or(Error::CapacityExceeded)?;
                crate::segment::segment_features(&[steps.len() as u32], phi, d, row)?;
            }
            if !distinct(rows, d) {
                continue;
            }
            let v = query::segment_choice_information(&set, rows)?;
            if best.as_ref().is_none_or(|b| v > b.information) {
                best = Some(ChoiceSegment {
                    segments: seg.len(),
                    chosen: s,
                    steps,
                    information: v,
                });
            }
        }
        let best = best.ok_or(Error::Empty)?;
        copy_prefix(out, seg.ends());
        Ok(best)
    }

    /// Copies a validated pair into the trajectory buffers.
    fn store_pair(&mut self, a: &TrajectoryView<'_>, b: &TrajectoryView<'_>) -> Result<()> {
        let cfg = self.st.cfg;
        let st = split_store(&cfg, self.rows, self.store)?;
        for (buf, t) in st.pair.into_iter().zip([a, b]) {
            let n = t.len();
            let (s, u, f) = (
                buf.states.get_mut(..n).map(|r| r.as_flattened_mut()),
                buf.actions.get_mut(..2 * n),
                buf.features.get_mut(..cfg.dim() * n),
            );
            match (s, u, f) {
                (Some(s), Some(u), Some(f)) => {
                    copy_prefix(s, t.states().as_flattened());
                    copy_prefix(u, t.actions());
                    copy_prefix(f, t.phi());
                }
                _ => return Err(Error::BufferTooSmall),
            }
        }
        self.st.lengths = [a.len() as u32, b.len() as u32];
        Ok(())
    }

    /// Segments the stored pair, keeps the segments with `ψ_k ≠ 0`, chooses the asked one
    /// (selective: largest information gain, of the grid model with a grid model and
    /// [`LearnerConfig::model_queries`]) and opens the query; commits `qrng` as the
    /// posterior's query stream.
    fn open_query(&mut self, npc: bool, qrng: Option<crate::rng::Rng>) -> Result<()> {
        self.st.open = false;
        let cfg = self.st.cfg;
        let d = cfg.dim();
        let [na, nb] = self.st.lengths;
        let (na, nb) = (na as usize, nb as usize);
        let segments = {
            let st = split_store(&cfg, self.rows, self.store)?;
            let (ends, kept, work) = split_words(self.words)?;
            let [a, b] = &st.pair;
            let raw = if cfg.method != Method::Whole && na == nb {
                let sa = a.states.get(..na).ok_or(Error::BufferTooSmall)?;
                let sb = b.states.get(..nb).ok_or(Error::BufferTooSmall)?;
                let seg: Segmentation<MAX_QUERY_SEGMENTS> =
                    segment_pair(sa, sb, cfg.dt, &cfg.segmentation, work)?;
                let k = seg.len();
                copy_prefix(
                    ends.get_mut(..k).ok_or(Error::CapacityExceeded)?,
                    seg.ends(),
                );
                let fa = a.features.get(..d * na).ok_or(Error::BufferTooSmall)?;
                let fb = b.features.get(..d * nb).ok_or(Error::BufferTooSmall)?;
                let out = st.psis.get_mut(..k * d).ok_or(Error::CapacityExceeded)?;
                segment_psi(seg.ends(), fa, fb, d, out)?;
                k
            } else {
                // One segment: the whole pair (ψ = Φ_A − Φ_B of the totals).
                if let Some(e) = ends.first_mut() {
                    *e = na.min(nb) as u32;
                }
                let (ta, tb) = (buf_total(a, na, d)?, buf_total(b, nb, d)?);
                for ((o, x), y) in st.psis.iter_mut().zip(ta).zip(tb).take(d) {
                    *o = x - y;
                }
                1
            };
            // Keep the segments with ψ_k ≠ 0 (the posterior refuses zero queries).
            let mut n_kept = 0usize;
            for k in 0..raw {
                let nz = st
                    .psis
                    .get(k * d..(k + 1) * d)
                    .is_some_and(|p| p.iter().any(|v| *v != 0.0));
                if nz {
                    crate::math::move_left(st.psis, k * d, n_kept * d, d);
                    if let Some(x) = kept.get_mut(n_kept) {
                        *x = k as u32;
                    }
                    n_kept += 1;
                }
            }
            for p in st
                .psis
                .get(..n_kept * d)
                .unwrap_or(&[])
                .chunks_exact(d.max(1))
            {
                check_psi(p, d, false)?;
            }
            (raw, n_kept)
        };
        let (raw, n_kept) = segments;
        self.st.segments = raw as u32;
        self.st.kept = n_kept as u32;
        self.st.chosen = 0;
        if cfg.method == Method::Selective && n_kept > 0 {
            let base = float_region(&cfg, 5).start;
            let psis = self
                .store
                .get(base..base + n_kept * d)
                .ok_or(Error::BufferTooSmall)?;
            let i = match (self.grid.as_mut(), cfg.model_queries) {
                (Some(g), true) => {
                    let model = g.answer_model()?;
                    let mut rows = [0.0f32; GAMMA_CELLS * MAX_DIM];
                    let rows = rows
                        .get_mut(..GAMMA_CELLS * d)
                        .ok_or(Error::InvalidArgument)?;
                    let mut best = (0usize, f32::NEG_INFINITY);
                    for j in 0..n_kept {
                        let (fa, fb) = kept_rows(&self.st, &*self.words, &*self.store, j)
                            .ok_or(Error::BufferTooSmall)?;
                        for (gamma, out) in GAMMAS.iter().zip(rows.chunks_exact_mut(d.max(1))) {
                            discounted_difference(fa, fb, d, *gamma, out)?;
                        }
                        let v = query::misspecified::information_gain(&model, rows)?;
                        if v > best.1 {
                            best = (j, v);
                        }
                    }
                    best.0
                }
                _ => query::best_segment(&self.post.sample_set()?, psis)?.0,
            };
            self.st.chosen = i as u32;
        }
        if let Some(r) = qrng {
            *self.post.query_rng() = r;
        }
        self.st.npc = npc;
        self.st.open = true;
        self.st.queries = self.st.queries.wrapping_add(1);
        Ok(())
    }

    // ---- answering -------------------------------------------------------------------

    /// Answers the open query: `answers.len() == questions()` answers, in question order
    /// ([`Answer::AboutEqual`] only with `δ > 0`); one multiple-evidence update (eq. 5.12)
    /// of the posterior, then the query is closed. A query without questions is closed by an
    /// empty answer. When the evidence store is full, the oldest answers are first folded
    /// into a quadratic prior ([`crate::reward::fold`], docs/learner-capacity.md).
    ///
    /// # Errors
    /// Checked before anything changes: [`Error::Empty`] if no query is open;
    /// [`Error::DimensionMismatch`] for the wrong number of answers; as
    /// [`Posterior::update_many`] (e.g. [`Error::InvalidArgument`] for "about equal" with
    /// `δ = 0`); [`Error::CapacityExceeded`] when the store is full and cannot be folded
    /// (`δ > 0`, the Metropolis sampler, or more answers than the capacity), and with a grid
    /// [`LearnerConfig::model`] when its store (the evidence capacity) is full (the grid
    /// does not fold); as [`GridPosterior::update_steps`].
    ///
    /// The update is complete when it returns: rejuvenation moves still pending from an
    /// earlier [`Learner::answer_deferred`] run first (at most `R·M` moves in all, one
    /// rejuvenation's worth, because a new resampling drops what is left of the old one).
    pub fn answer(&mut self, answers: &[Answer]) -> Result<()> {
        self.answer_with(answers, true)
    }

    /// [`Learner::answer`] with a bounded cost that does not grow with the stored answers:
    /// the answers are stored and reweighted in ([`Posterior::observe_many_with`]) and, if
    /// that resamples, the Metropolis rejuvenation moves are only scheduled; run them with
    /// [`Learner::work`] when there is time. Until they have run the learner is usable as
    /// usual (queries, mean, save/restore), its posterior the weighted particles. The same
    /// calls with the same budgets give the same bits; `answer_deferred` followed by `work`
    /// to completion gives the bits of [`Learner::answer`].
    ///
    /// # Errors
    /// As [`Learner::answer`]; [`Error::InvalidArgument`] with a grid
    /// [`LearnerConfig::model`] (its update cannot be deferred; use [`Learner::answer`]).
    pub fn answer_deferred(&mut self, answers: &[Answer]) -> Result<()> {
        self.answer_with(answers, false)
    }

    /// Runs at most `budget` pending rejuvenation moves ([`Posterior::rejuvenate`]: one
    /// Metropolis proposal over the stored answers each) and returns how many remain (0 =
    /// the posterior is fully updated). Cost per move in docs/data-sheet.md.
    ///
    /// # Errors
    /// None in practice (a corrupted folded prior gives [`Error::InvalidArgument`], nothing
    /// changes then).
    pub fn work(&mut self, budget: u32) -> Result<u32> {
        let d = self.st.cfg.dim();
        if self.st.folded == 0 {
            return self.post.rejuvenate(budget, None);
        }
        let fold = float_region(&self.st.cfg, 8);
        let region = self
            .store
            .get(fold.start..fold.end)
            .ok_or(Error::BufferTooSmall)?;
        let (h, b) = region
            .split_at_checked(d * d)
            .ok_or(Error::BufferTooSmall)?;
        let q = QuadraticPrior::new(h, b.get(..d).unwrap_or(&[]))?;
        self.post.rejuvenate(budget, Some(&q))
    }

    /// Rejuvenation moves still pending ([`Learner::work`]).
    pub fn pending_work(&self) -> u32 {
        self.post.pending_rejuvenation()
    }

    fn answer_with(&mut self, answers: &[Answer], now: bool) -> Result<()> {
        if !self.st.open {
            return Err(Error::Empty);
        }
        let k = self.questions();
        if answers.len() != k {
            return Err(Error::DimensionMismatch);
        }
        if let (Some(g), true) = (&self.grid, k > 0) {
            if !now {
                return Err(Error::InvalidArgument);
            }
            let (st, words, store) = (&*self.st, &*self.words, &*self.store);
            g.check_steps(answers, |i| question_rows(st, words, store, i))?;
        }
        if k > 0 {
            let cfg = self.st.cfg;
            let d = cfg.dim();
            let base = float_region(&cfg, 5).start;
            let first = match cfg.method {
                Method::Every => 0,
                _ => self.st.chosen as usize,
            };
            let cap = cfg.posterior.evidence_capacity;
            let len = self.post.state().evidence_len();
            if len + k > cap {
                // Checked before folding (the update would refuse it after the fold).
                if answers.contains(&Answer::AboutEqual) && cfg.posterior.delta == 0.0 {
                    return Err(Error::InvalidArgument);
                }
                self.fold(len, k)?;
            }
            let fold = float_region(&cfg, 8);
            let (head, tail) = self
                .store
                .split_at_checked(fold.start)
                .ok_or(Error::BufferTooSmall)?;
            let psis = head
                .get(base + first * d..base + (first + k) * d)
                .ok_or(Error::BufferTooSmall)?;
            let q = if self.st.folded > 0 {
                let (h, b) = tail.split_at_checked(d * d).ok_or(Error::BufferTooSmall)?;
                Some(QuadraticPrior::new(h, b.get(..d).unwrap_or(&[]))?)
            } else {
                None
            };
            self.post.observe_many_with(psis, answers, q.as_ref())?;
        }
        if now {
            // Cannot fail: the folded prior was accepted by `observe_many_with` (or unused).
            self.work(u32::MAX)?;
        }
        if let (Some(g), true) = (self.grid.as_mut(), k > 0) {
            // Cannot fail: checked above with the same answers and rows.
            let (st, words, store) = (&*self.st, &*self.words, &*self.store);
            g.update_steps(answers, |i| question_rows(st, words, store, i))?;
        }
        self.st.open = false;
        self.st.answers = self.st.answers.wrapping_add(k as u32);
        Ok(())
    }

    /// The user "can't tell" (B-Pref's skip; issue 20 item 3): the open query is closed and
    /// counted ([`Learner::skipped`]) but carries no evidence — the posterior, its random
    /// streams and the answer count are unchanged, so the next query is chosen from the same
    /// posterior.
    ///
    /// # Errors
    /// [`Error::Empty`] if no query is open (nothing changes).
    pub fn skip(&mut self) -> Result<()> {
        if !self.st.open {
            return Err(Error::Empty);
        }
        self.st.open = false;
        self.st.skipped = self.st.skipped.wrapping_add(1);
        Ok(())
    }

    /// A best-of-K or ranking answer (issue 20; Plackett–Luce, [`crate::reward::choice`])
    /// about `options`, `2 ≤ K ≤ MAX_CHOICE` caller trajectories with per-step features
    /// (their `Φ_i = Σ_t φ_t`, eq. 5.3): `order` lists the preferred options best first (one
    /// index: best of K; `K − 1` or `K`: a full ranking). The posterior is updated at once
    /// ([`Posterior::update_choice`]; `K = 2` is bit for bit the pairwise answer to the pair
    /// `(options[0], options[1])` of the whole method) and the answer stays in the evidence
    /// as `Σ_i (K − 1 − i)` rows (saved and restored with it; past the capacity folded whole,
    /// by its Laplace term, [`crate::reward::fold`]). Counts as one answer. The open query,
    /// if any, stays open.
    ///
    /// # Errors
    /// Checked before anything changes: [`Error::Empty`], [`Error::CapacityExceeded`] (a
    /// trajectory longer than `max_steps`, `K > MAX_CHOICE`, a full store that cannot be
    /// folded), [`Error::DimensionMismatch`], [`Error::NonFinite`] and
    /// [`Error::InvalidArgument`] (a feature total of norm above `MAX_PSI_NORM/2`) as
    /// [`Learner::next_query_from_pair`] for every option; as [`crate::reward::Choice::new`]
    /// (`K < 2`, a bad or repeated index, two options with equal totals); `K > 2` with
    /// "about equal" answers enabled (`δ > 0`), or a learner with a grid user model
    /// ([`LearnerConfig::model`] other than summing), gives [`Error::InvalidArgument`].
    pub fn answer_choice(&mut self, options: &[TrajectoryView<'_>], order: &[usize]) -> Result<()> {
        let mut f = [0.0f32; MAX_CHOICE * MAX_DIM];
        let f = self.option_totals(options, &mut f)?;
        self.absorb_choice(f, order)
    }

    /// A demonstration (issue 20, APReL's `Demonstration`): the driver drove `demo` and so
    /// preferred it to each of `alternatives` (`1 ≤ n ≤ MAX_CHOICE − 1` trajectories: the
    /// caller's, or sampled ones) with its own rationality `beta_d` (`0 < β_D ≤ MAX_BETA`):
    /// `P(demo | w) = e^{β_D w·Φ_demo} / Σ_{j ∈ {demo} ∪ alts} e^{β_D w·Φ_j}`
    /// ([`Posterior::update_demonstration`]: the best-of-`(n + 1)` answer on the totals
    /// scaled by `β_D/β`). In the evidence, saved, restored and folded as
    /// [`Learner::answer_choice`]; counts as one answer; the open query stays open.
    ///
    /// # Errors
    /// As [`Learner::answer_choice`] for `demo` and the alternatives;
    /// [`Error::DimensionMismatch`] without alternatives; [`Error::CapacityExceeded`] for
    /// more than `MAX_CHOICE − 1`; [`Error::InvalidArgument`] for `β_D` out of range or a
    /// scaled difference above `MAX_PSI_NORM`. Nothing changes then.
    pub fn demonstrate(
        &mut self,
        demo: &TrajectoryView<'_>,
        alternatives: &[TrajectoryView<'_>],
        beta_d: f32,
    ) -> Result<()> {
        let cfg = self.st.cfg;
        let d = cfg.dim();
        if alternatives.is_empty() {
            return Err(Error::DimensionMismatch);
        }
        let n = alternatives.len();
        if n >= MAX_CHOICE {
            return Err(Error::CapacityExceeded);
        }
        // Φ_demo, then the alternatives' totals, in one buffer scaled in place.
        let mut f = [0.0f32; MAX_CHOICE * MAX_DIM];
        let (head, tail) = f.split_at_mut_checked(d).ok_or(Error::DimensionMismatch)?;
        self.option_totals(core::slice::from_ref(demo), head)?;
        self.option_totals(alternatives, tail)?;
        let f = f.get_mut(..(n + 1) * d).ok_or(Error::CapacityExceeded)?;
        crate::reward::choice::scale_demonstration(f, d, beta_d, cfg.posterior.beta)?;
        self.absorb_choice(f, &[0])
    }

    /// A demonstration against sampled alternatives (issue 20, APReL's `Demonstration` with
    /// its sampled trajectories): the driver drove `demo` from `world`'s current state (the
    /// caller sets the world there), and the library draws `n` alternatives of the demo's
    /// length `H` from that state ([`crate::query::sample_alternatives`]: random
    /// piecewise-constant controls in the box and intervals of the learner's synthesis
    /// settings, from `Rng::stream(seed, StreamId::ALTERNATIVES)`), then applies
    /// [`Learner::demonstrate`] with them and `beta_d` — bit for bit the same update as
    /// feeding `demo` and the alternatives written to `out` through [`Learner::demonstrate`].
    /// `out` receives the alternatives in the packed form ([`AlternativeBuffers`]; the NPC
    /// buffer may be empty); it is written only when the update succeeded. Cost: `2·n·H`
    /// bicycle, NPC and feature steps (the alternatives are rolled out to check the update,
    /// then again into `out`).
    ///
    /// # Errors
    /// Checked before anything changes or is written: as [`Learner::demonstrate`]
    /// (`n = 0` gives [`Error::DimensionMismatch`], `n > MAX_CHOICE − 1`
    /// [`Error::CapacityExceeded`]; a sampled alternative with the demo's totals, or of norm
    /// above `MAX_PSI_NORM/2`, [`Error::InvalidArgument`]); [`Error::DimensionMismatch`]
    /// unless `d = 5` (the features); [`Error::InvalidArgument`] without synthesis settings
    /// (`synthesis.horizon == 0`); as [`crate::query::sample_alternatives`] (the control
    /// box against the world's car, a non-finite state, short `out` buffers).
    #[allow(clippy::too_many_arguments)]
    pub fn demonstrate_sampled(
        &mut self,
        world: &World,
        demo: &TrajectoryView<'_>,
        n: usize,
        seed: u64,
        beta_d: f32,
        out: AlternativeBuffers<'_>,
    ) -> Result<()> {
        let cfg = self.st.cfg;
        let d = cfg.dim();
        if n == 0 {
            return Err(Error::DimensionMismatch);
        }
        if n >= MAX_CHOICE {
            return Err(Error::CapacityExceeded);
        }
        if d != FEATURES {
            return Err(Error::DimensionMismatch);
        }
        if cfg.synthesis.horizon == 0 {
            return Err(Error::InvalidArgument);
        }
        let h = demo.len();
        out.check(n, h)?;
        let mut f = [0.0f32; MAX_CHOICE * MAX_DIM];
        let (head, tail) = f.split_at_mut_checked(d).ok_or(Error::DimensionMismatch)?;
        self.option_totals(core::slice::from_ref(demo), head)?;
        let tail = tail.get_mut(..n * d).ok_or(Error::CapacityExceeded)?;
        query::sample_alternatives(world, &cfg.synthesis, h, seed, tail, None)?;
        for row in tail.chunks_exact(FEATURES) {
            let mut total = [0.0f32; MAX_DIM];
            total.iter_mut().zip(row).for_each(|(o, v)| *o = *v);
            check_total(&total, d)?;
        }
        let f = f.get_mut(..(n + 1) * d).ok_or(Error::CapacityExceeded)?;
        crate::reward::choice::scale_demonstration(f, d, beta_d, cfg.posterior.beta)?;
        self.absorb_choice(f, &[0])?;
        // The same rollouts again, into `out` (checked above; cannot fail where the first
        // pass did not).
        let again = f.get_mut(d..).ok_or(Error::CapacityExceeded)?;
        query::sample_alternatives(world, &cfg.synthesis, h, seed, again, Some(out))
    }

    /// A K-way query from the caller's candidates (issue 20; APReL's best-of-K or ranking
    /// query over a candidate set): the `K = chosen.len()` options among `n` candidate
    /// trajectories (`candidate(i)`, `2 ≤ K ≤ n ≤ max_candidates`) chosen greedily on the
    /// learner's posterior ([`crate::query::greedy_choice`] on the candidates' totals
    /// `Φ_i`: the best pair by information gain, then each further option of largest
    /// information of `kind`), written to `chosen` in the order picked; returns the
    /// information of the set (nats). The posterior and the open query do not change (only
    /// the candidates' scratch rows are written); the answer goes in through
    /// [`Learner::answer_choice`] with the chosen candidates. Cost: as
    /// [`crate::query::greedy_choice`].
    ///
    /// # Errors
    /// Checked before anything is written: [`Error::InvalidArgument`] for a grid
    /// [`LearnerConfig::model`] (its answer could not go in) or `n < 2`;
    /// [`Error::CapacityExceeded`] for `n > max_candidates` or `K` above `MAX_CHOICE`
    /// (`MAX_RANKING_OPTIONS` for a ranking); [`Error::InvalidArgument`] for `K < 2` or
    /// `K > n`; as [`Learner::next_query_from_candidates`] for every candidate.
    pub fn choice_from_candidates<'c>(
        &mut self,
        n: usize,
        candidate: impl Fn(usize) -> Result<TrajectoryView<'c>>,
        kind: query::ChoiceKind,
        chosen: &mut [usize],
    ) -> Result<f32> {
        let cfg = &self.st.cfg;
        let (d, s) = (cfg.dim(), cfg.max_steps);
        if self.grid.is_some() || n < 2 {
            return Err(Error::InvalidArgument);
        }
        if n > cfg.max_candidates {
            return Err(Error::CapacityExceeded);
        }
        // K's range as greedy_choice checks it, here before the scratch rows are written.
        let k = chosen.len();
        let max = match kind {
            query::ChoiceKind::BestOf => MAX_CHOICE,
            query::ChoiceKind::Ranking => query::MAX_RANKING_OPTIONS,
        };
        if k > max {
            return Err(Error::CapacityExceeded);
        }
        if k < 2 || k > n {
            return Err(Error::InvalidArgument);
        }
        for i in 0..n {
            check_view(&candidate(i)?, d, s)?;
        }
        let st = split_store(cfg, self.rows, self.store)?;
        let feats = st
            .candidates
            .get_mut(..n * d)
            .ok_or(Error::BufferTooSmall)?;
        for (i, row) in feats.chunks_exact_mut(d.max(1)).enumerate() {
            let total = candidate(i)?.phi_total();
            row.iter_mut().zip(total).for_each(|(o, v)| *o = v);
        }
        query::greedy_choice(&self.post.sample_set()?, feats, kind, chosen)
    }

    /// A batch of pair queries from the caller's candidates (issue 20 item 4, for a learner
    /// that asks several questions in one stop): `b = first.len()` pairs of the `n`
    /// candidate trajectories (`candidate(i)`, `2 ≤ n ≤ max_candidates`,
    /// `1 ≤ b ≤ MAX_JOINT_SEGMENTS`, `b ≤ n(n−1)/2`) chosen at once on the learner's
    /// posterior by `rule` on the candidates' totals `Φ_i` over all `n(n−1)/2` pairs
    /// ([`crate::query::batch_pairs`]: greedy joint information; [`crate::query::dpp_pairs`]:
    /// the DPP), written to `first`/`second` (`first[k] < second[k]`, in the order picked);
    /// returns the joint information of the batch's answers (eq. 5.12, nats). The posterior
    /// and the open query do not change (only the candidates' scratch rows are written); ask
    /// each pair with [`Learner::next_query_from_pair`] and give its answer to
    /// [`Learner::answer`]. Cost: as the rule's function with `max_pairs = n(n−1)/2`.
    ///
    /// # Errors
    /// Checked before anything is written: [`Error::InvalidArgument`] when the learner's
    /// queries are chosen on a grid model's answer model ([`LearnerConfig::model_queries`]),
    /// for `n < 2`, `b = 0`, `first.len() ≠ second.len()`, `b > n(n−1)/2`, or a DPP setting
    /// out of range ([`crate::query::DppConfig::validate`], `b > pool`);
    /// [`Error::CapacityExceeded`] for `n > max_candidates` or `b > MAX_JOINT_SEGMENTS`; as
    /// [`Learner::next_query_from_candidates`] for every candidate; as the rule's function.
    pub fn batch_from_candidates<'c>(
        &mut self,
        n: usize,
        candidate: impl Fn(usize) -> Result<TrajectoryView<'c>>,
        rule: query::BatchRule,
        first: &mut [usize],
        second: &mut [usize],
    ) -> Result<f32> {
        let cfg = &self.st.cfg;
        let (d, s) = (cfg.dim(), cfg.max_steps);
        let b = first.len();
        if (self.grid.is_some() && cfg.model_queries) || n < 2 || b == 0 || second.len() != b {
            return Err(Error::InvalidArgument);
        }
        if n > cfg.max_candidates || b > query::MAX_JOINT_SEGMENTS {
            return Err(Error::CapacityExceeded);
        }
        let pairs = query::pair_count(n);
        if b > pairs {
            return Err(Error::InvalidArgument);
        }
        if let query::BatchRule::Dpp(c) = rule {
            c.validate()?;
            if b > c.pool {
                return Err(Error::InvalidArgument);
            }
        }
        for i in 0..n {
            check_view(&candidate(i)?, d, s)?;
        }
        let st = split_store(cfg, self.rows, self.store)?;
        let feats = st
            .candidates
            .get_mut(..n * d)
            .ok_or(Error::BufferTooSmall)?;
        for (i, row) in feats.chunks_exact_mut(d.max(1)).enumerate() {
            let total = candidate(i)?.phi_total();
            row.iter_mut().zip(total).for_each(|(o, v)| *o = v);
        }
        rule.choose(&self.post.sample_set()?, feats, pairs, first, second)
    }

    /// The checked totals `Φ_i` of `options` (at most `MAX_CHOICE`), row-major at the front
    /// of `out`; returns them.
    fn option_totals<'o>(
        &self,
        options: &[TrajectoryView<'_>],
        out: &'o mut [f32],
    ) -> Result<&'o mut [f32]> {
        let (d, s) = (self.st.cfg.dim(), self.st.cfg.max_steps);
        if options.len() > MAX_CHOICE {
            return Err(Error::CapacityExceeded);
        }
        let rows = out
            .get_mut(..options.len() * d)
            .ok_or(Error::CapacityExceeded)?;
        for (row, t) in rows.chunks_exact_mut(d.max(1)).zip(options) {
            let total = check_view(t, d, s)?;
            row.iter_mut().zip(total).for_each(|(o, v)| *o = v);
        }
        Ok(rows)
    }

    /// Updates the posterior with the K-way answer `order` over the option totals
    /// `features` (`K·d`), folding first when the store is full; validated before anything
    /// changes.
    fn absorb_choice(&mut self, features: &[f32], order: &[usize]) -> Result<()> {
        let cfg = self.st.cfg;
        // The grid user model's likelihood (issue 17) is over pairwise answers and per-step
        // features of the asked steps: a K-way answer or a demonstration has no term in it.
        if self.grid.is_some() {
            return Err(Error::InvalidArgument);
        }
        let p = &cfg.posterior;
        let choice = Choice::new(features, cfg.dim(), order)?;
        if choice.options() > 2 && p.delta > 0.0 {
            return Err(Error::InvalidArgument);
        }
        let rows = choice.rows();
        let len = self.post.state().evidence_len();
        if len + rows > p.evidence_capacity {
            self.fold(len, rows)?;
        }
        let d = cfg.dim();
        let fold = float_region(&cfg, 8);
        let q = if self.st.folded > 0 {
            let region = self.store.get(fold).ok_or(Error::BufferTooSmall)?;
            let (h, b) = region
                .split_at_checked(d * d)
                .ok_or(Error::BufferTooSmall)?;
            Some(QuadraticPrior::new(h, b.get(..d).unwrap_or(&[]))?)
        } else {
            None
        };
        self.post.update_choice(features, order, q.as_ref())?;
        self.st.answers = self.st.answers.wrapping_add(1);
        Ok(())
    }

    /// Makes room for `k` answers in a full evidence store of `len` items (module
    /// documentation of [`crate::reward::fold`]): the oldest `max(len/2, len + k − cap)`
    /// answers (extended to the end of a K-way answer's choice stage, which is folded whole
    /// by its own Laplace term) are folded into the quadratic prior by their Laplace approximation at the
    /// posterior mean. Only strict answers and the particle sampler are folded.
    ///
    /// # Errors
    /// [`Error::CapacityExceeded`] if `k` exceeds the capacity, with the Metropolis sampler
    /// or with "about equal" answers enabled (`δ > 0`); nothing changes then.
    fn fold(&mut self, len: usize, k: usize) -> Result<()> {
        let cfg = self.st.cfg;
        let p = &cfg.posterior;
        if k > p.evidence_capacity || p.delta > 0.0 || p.sampler != Sampler::Particles {
            return Err(Error::CapacityExceeded);
        }
        let d = cfg.dim();
        let n = (len / 2).max(len + k - p.evidence_capacity);
        // Never split a K-way answer's choice stage.
        let n = match n.checked_sub(1) {
            Some(last) => self.post.evidence().stage_end(last),
            None => 0,
        };
        let mut w0 = [0.0f32; MAX_DIM];
        let w0 = w0.get_mut(..d).ok_or(Error::DimensionMismatch)?;
        self.post.mean(w0)?;
        let fold = float_region(&cfg, 8);
        let region = self
            .store
            .get_mut(fold.start..fold.end)
            .ok_or(Error::BufferTooSmall)?;
        let (h, b) = region
            .split_at_mut_checked(d * d)
            .ok_or(Error::BufferTooSmall)?;
        {
            let all = self.post.evidence();
            let (ps, cs) = (all.psis(), all.codes());
            let old = EvidenceView::new(
                d,
                ps.get(..n * d).ok_or(Error::InvalidArgument)?,
                cs.get(..n).ok_or(Error::InvalidArgument)?,
            )?;
            accumulate_laplace(&old, w0, p.beta, h, b)?;
        }
        let q = QuadraticPrior::new(h, b)?;
        self.post.fold_oldest(n, &q)?;
        self.st.folded = self.st.folded.wrapping_add(n as u32);
        Ok(())
    }

    // ---- read-outs -------------------------------------------------------------------

    /// Posterior mean `E[w]` into `out` (`d` floats); of the grid posterior with a grid
    /// [`LearnerConfig::model`] (as the other read-outs below).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `out.len() == d`.
    pub fn mean(&self, out: &mut [f32]) -> Result<()> {
        match &self.grid {
            Some(g) => g.mean(out),
            None => self.post.mean(out),
        }
    }

    /// Posterior covariance, row-major `d × d` into `out`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `out.len() == d²`.
    pub fn covariance(&self, out: &mut [f32]) -> Result<()> {
        match &self.grid {
            Some(g) => g.covariance(out),
            None => self.post.covariance(out),
        }
    }

    /// Goodness `m = E[w·w*/(|w||w*|)]` against `w_true` (eq. 6.1).
    ///
    /// # Errors
    /// As [`Posterior::goodness`].
    pub fn goodness(&self, w_true: &[f32]) -> Result<f32> {
        match &self.grid {
            Some(g) => g.goodness(w_true),
            None => self.post.goodness(w_true),
        }
    }

    /// Alignment `cos(E[w], w_true)`.
    ///
    /// # Errors
    /// As [`Posterior::alignment`].
    pub fn alignment(&self, w_true: &[f32]) -> Result<f32> {
        match &self.grid {
            Some(g) => g.alignment(w_true),
            None => self.post.alignment(w_true),
        }
    }
}

/// `Φ` of the first `n` steps of a stored trajectory buffer ([`TrajectoryView::phi_total`]).
/// The grid-aware synthesis of [`Learner::next_query_synthesized_with`] (the answer model of
/// `grid`, then [`query::synthesis::synthesize_grid_into_with`]), in its own frame so that
/// the summing model's synthesis keeps its stack (the M4F budget of
/// `consim_learner_next_query_synthesized`, examples_c/embedded/budget.txt).
#[inline(never)]
fn synthesize_grid(
    grid: &mut GridPosterior<'_>,
    world: &World,
    sc: &query::SynthesisConfig,
    work: &mut SynthesisWork<'_>,
    out: PairBuffers<'_>,
    scratch: &mut SynthesisScratch,
) -> Result<()> {
    let model = grid.answer_model()?;
    query::synthesis::synthesize_grid_into_with(world, &model, sc, work, out, scratch).map(|_| ())
}

fn buf_total(t: &TrajectoryBuf<'_>, n: usize, d: usize) -> Result<[f32; MAX_DIM]> {
    let states = t.states.get(..n).ok_or(Error::BufferTooSmall)?;
    let actions = t.actions.get(..2 * n).ok_or(Error::BufferTooSmall)?;
    let features = t.features.get(..d * n).ok_or(Error::BufferTooSmall)?;
    Ok(TrajectoryView::from_features(states, actions, features, d)?.phi_total())
}

/// The per-step features of A and B (row-major, `d` per step) behind question `i` of the
/// open query: the whole trajectories for a query of one segment (the whole method, or a
/// pair of unequal lengths), else the asked segment's steps of both. The grid posterior's
/// discounted differences `ψ_γ` are computed from them ([`GridPosterior::update_steps`]).
fn question_rows<'b>(
    st: &LearnerState,
    words: &'b [u32],
    store: &'b [f32],
    i: usize,
) -> Option<(&'b [f32], &'b [f32])> {
    let j = match st.cfg.method {
        Method::Every => i,
        _ => st.chosen as usize,
    };
    kept_rows(st, words, store, j)
}

/// The per-step features of A and B behind kept segment `j` of the open query (the whole
/// trajectories for a query of one segment).
fn kept_rows<'b>(
    st: &LearnerState,
    words: &'b [u32],
    store: &'b [f32],
    j: usize,
) -> Option<(&'b [f32], &'b [f32])> {
    let cfg = &st.cfg;
    let d = cfg.dim();
    let [na, nb] = st.lengths;
    let fa = store.get(float_region(cfg, 2))?.get(..d * na as usize)?;
    let fb = store.get(float_region(cfg, 4))?.get(..d * nb as usize)?;
    if st.segments <= 1 {
        return Some((fa, fb));
    }
    let seg = *words.get(MAX_QUERY_SEGMENTS + j)? as usize;
    let end = *words.get(seg)? as usize;
    let start = match seg.checked_sub(1) {
        Some(p) => *words.get(p)? as usize,
        None => 0,
    };
    Some((fa.get(start * d..end * d)?, fb.get(start * d..end * d)?))
}

/// [`Error::InvalidArgument`] if a feature total has norm above `MAX_PSI_NORM/2` (so that
/// every difference of two totals is a valid query).
fn check_total(total: &[f32; MAX_DIM], d: usize) -> Result<()> {
    let half = 0.5 * MAX_PSI_NORM;
    let mut n2 = 0.0f32;
    for &v in total.iter().take(d) {
        let s = v / half;
        n2 += s * s;
    }
    if n2.is_finite() && n2 <= 1.0 {
        Ok(())
    } else {
        Err(Error::InvalidArgument)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::query::Acquisition;
    use crate::reward::PosteriorConfig;
    use crate::rng::Rng;
    use crate::segment::{Attribute, Criterion, SegmentConfig};
    use std::vec;
    use std::vec::Vec;

    const D: usize = 3;

    fn config(method: Method) -> LearnerConfig {
        let seg = SegmentConfig {
            criterion: Criterion::none().with(Attribute::Heading, 0.1),
            min_length: 5,
            max_segments: Some(8),
            mode: crate::segment::PairMode::Joint,
        };
        let mut c = LearnerConfig::experiment(method, seg, 0.1, D);
        c.posterior = PosteriorConfig::particles(D, 200, 64);
        c.synthesis.horizon = 0;
        c.max_steps = 40;
        c.max_candidates = 6;
        c.seed = 9;
        c
    }

    /// A 30-step trajectory that turns by `turn` rad on steps 10..20, features of step t
    /// `[sin(t·a), cos(t·b), c]`.
    type Traj = (Vec<[f32; 4]>, Vec<f32>, Vec<f32>);

    /// Six distinct trajectories (turns, speeds and offsets stepping with the index), the
    /// candidates of the grid-model query tests.
    fn six_trajectories() -> Vec<Traj> {
        (0..6)
            .map(|i| {
                let i = i as f32;
                traj(0.3 * (i % 3.0), 0.1 + 0.05 * i, 0.07 * i, 0.1 * i - 0.2)
            })
            .collect()
    }

    fn traj(turn: f32, a: f32, b: f32, c: f32) -> Traj {
        let mut s = vec![];
        let mut u = vec![];
        let mut f = vec![];
        for t in 0..30 {
            let h = if (10..20).contains(&t) { turn } else { 0.0 };
            s.push([t as f32, 0.0, h, 10.0]);
            u.extend([0.0, 0.0]);
            f.extend([libm::sinf(t as f32 * a), libm::cosf(t as f32 * b), c]);
        }
        (s, u, f)
    }

    fn view(t: &Traj) -> TrajectoryView<'_> {
        TrajectoryView::from_features(&t.0, &t.1, &t.2, D).unwrap()
    }

    struct Mem {
        rows: Vec<[f32; 4]>,
        words: Vec<u32>,
    }

    fn mem(c: &LearnerConfig) -> Mem {
        Mem {
            rows: vec![[0.0; 4]; c.rows_needed()],
            words: vec![0; Learner::words_for(c)],
        }
    }

    #[test]
    fn every_segment_update_equals_the_posterior_fed_by_hand() {
        let c = config(Method::Every);
        let (ta, tb) = (traj(0.3, 0.2, 0.1, 0.5), traj(0.0, 0.3, 0.05, -0.2));
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        l.next_query_from_pair(&view(&ta), &view(&tb)).unwrap();
        assert_eq!(l.ask(), Some(Ask::Every));
        // Independent: the heading changes at 10 and 20, so the joint segments are
        // [0,10), [10,20), [20,30); ψ_k summed by hand.
        assert_eq!(l.segment_ends(), &[10, 20, 30]);
        assert_eq!(l.questions(), 3);
        let mut psis = vec![];
        for (k, (s, e)) in [(0usize, 10usize), (10, 20), (20, 30)].iter().enumerate() {
            let q = l.question(k).unwrap();
            assert_eq!(q.steps, *s..*e);
            for f in 0..D {
                let mut v = 0.0f32;
                for t in *s..*e {
                    v += ta.2[t * D + f];
                }
                let mut w = 0.0f32;
                for t in *s..*e {
                    w += tb.2[t * D + f];
                }
                assert!((q.psi[f] - (v - w)).abs() < 1e-5);
                psis.push(q.psi[f]);
            }
        }
        let answers = [Answer::PreferA, Answer::PreferB, Answer::PreferA];
        l.answer(&answers).unwrap();
        assert_eq!(l.answers(), 3);
        assert!(l.ask().is_none());
        let mut arena = vec![0.0f32; c.posterior.floats_needed()];
        let mut p = Posterior::new(c.posterior, &mut arena, c.seed).unwrap();
        p.update_many(&psis, &answers).unwrap();
        assert_eq!(p.samples(), l.posterior().samples());
        assert_eq!(p.weights(), l.posterior().weights());
    }

    #[test]
    fn selective_asks_the_segment_of_largest_information_gain() {
        let c = config(Method::Selective);
        let (ta, tb) = (traj(0.3, 0.2, 0.1, 0.5), traj(0.0, 0.3, 0.05, -0.2));
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        l.next_query_from_pair(&view(&ta), &view(&tb)).unwrap();
        assert_eq!(l.questions(), 1);
        let Some(Ask::Segment(i)) = l.ask() else {
            panic!("selective asks one segment")
        };
        let p = l.posterior();
        let mut best = (0, -1.0f32);
        for k in 0..l.segments() {
            let (_, q) = l.kept_question(k).unwrap();
            let g = query::information_gain(&p.sample_set().unwrap(), q.psi).unwrap();
            if g > best.1 {
                best = (k, g);
            }
        }
        assert_eq!(i, best.0);
        assert_eq!(l.information().unwrap(), best.1);
    }

    #[test]
    fn out_of_order_and_bad_answers_change_nothing() {
        let c = config(Method::Every);
        let (ta, tb) = (traj(0.3, 0.2, 0.1, 0.5), traj(0.0, 0.3, 0.05, -0.2));
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        let before = l.state().clone();
        assert_eq!(l.answer(&[Answer::PreferA]), Err(Error::Empty));
        assert_eq!(l.information(), Err(Error::Empty));
        assert_eq!(l.state(), &before);
        l.next_query_from_pair(&view(&ta), &view(&tb)).unwrap();
        let open = l.state().clone();
        let samples = l.posterior().samples().to_vec();
        assert_eq!(l.answer(&[Answer::PreferA]), Err(Error::DimensionMismatch));
        // "about equal" needs δ > 0.
        let eq = [Answer::PreferA, Answer::AboutEqual, Answer::PreferA];
        assert_eq!(l.answer(&eq), Err(Error::InvalidArgument));
        assert_eq!(l.state(), &open);
        assert_eq!(l.posterior().samples(), &samples[..]);
        // Bad trajectories: NaN, wrong shape, too long; the open query stays.
        let mut bad = ta.clone();
        bad.2[7] = f32::NAN;
        assert_eq!(
            l.next_query_from_pair(&view(&bad), &view(&tb)),
            Err(Error::NonFinite)
        );
        // Features of another dimension, or none (a view on a road only).
        let two = TrajectoryView::from_features(&ta.0, &ta.1, &ta.2[..60], 2).unwrap();
        assert_eq!(
            l.next_query_from_pair(&two, &view(&tb)),
            Err(Error::DimensionMismatch)
        );
        let road = crate::scenario::Scenario::Overtaking
            .config()
            .road()
            .unwrap();
        let rows = ta.0.clone();
        let acts: Vec<[f32; 2]> = ta.1.chunks(2).map(|c| [c[0], c[1]]).collect();
        let bare = TrajectoryView::new(&road, &rows, &acts, &rows, 30).unwrap();
        assert_eq!(
            l.next_query_from_pair(&view(&ta), &bare),
            Err(Error::DimensionMismatch)
        );
        let long = traj(0.0, 0.1, 0.1, 0.1);
        let long2 = (
            [long.0.clone(), long.0.clone()].concat(),
            [long.1.clone(), long.1.clone()].concat(),
            [long.2.clone(), long.2.clone()].concat(),
        );
        assert_eq!(
            l.next_query_from_pair(&view(&long2), &view(&tb)),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(l.state(), &open);
        // Synthesis is off in this configuration; candidates need two.
        let w = crate::sim::World::new(&crate::scenario::Scenario::Overtaking.config()).unwrap();
        assert_eq!(l.next_query_synthesized(&w, 1), Err(Error::InvalidArgument));
        assert_eq!(
            l.next_query_from_candidates(&[view(&ta)]),
            Err(Error::InvalidArgument)
        );
        assert_eq!(l.state(), &open);
    }

    #[test]
    fn cant_tell_closes_the_query_and_leaves_the_posterior_alone() {
        let c = config(Method::Whole);
        let ts: Vec<_> = (0..3)
            .map(|i| traj(0.0, 0.1 * i as f32, 0.07 * i as f32, 0.1 * i as f32 - 0.2))
            .collect();
        let views: Vec<_> = ts.iter().map(view).collect();
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        assert_eq!(l.skip(), Err(Error::Empty));
        l.next_query_from_pair(&views[0], &views[1]).unwrap();
        l.answer(&[Answer::PreferA]).unwrap();
        let post = l.posterior().state().clone();
        let bits: Vec<u32> = l
            .posterior()
            .samples()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        let first = l.next_query_from_candidates(&views).unwrap();
        l.skip().unwrap();
        assert_eq!((l.skipped(), l.answers(), l.ask()), (1, 1, None));
        assert_eq!(l.answer(&[Answer::PreferA]), Err(Error::Empty));
        assert_eq!(l.skip(), Err(Error::Empty));
        assert_eq!(l.posterior().state(), &post);
        let now: Vec<u32> = l
            .posterior()
            .samples()
            .iter()
            .map(|v| v.to_bits())
            .collect();
        assert_eq!(now, bits);
        // No evidence: the same posterior asks the same query again.
        assert_eq!(l.next_query_from_candidates(&views).unwrap(), first);
    }

    #[test]
    fn k_way_choices_from_candidates_are_the_greedy_choice_on_the_posterior() {
        use crate::query::ChoiceKind;
        let c = config(Method::Whole);
        let ts = six_trajectories();
        let views: Vec<_> = ts.iter().map(view).collect();
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        l.answer_choice(&views[..3], &[2]).unwrap();
        let before = (bits(&l), l.state().clone());
        // By hand: the candidates' totals summed in step order (eq. 5.3) and the posterior's
        // greedy choice on them.
        let mut feats = vec![0.0f32; 6 * D];
        for (i, t) in ts.iter().enumerate() {
            for step in t.2.chunks_exact(D) {
                (0..D).for_each(|f| feats[i * D + f] += step[f]);
            }
        }
        let set_bits = bits(&l);
        for (k, kind) in [
            (3, ChoiceKind::BestOf),
            (4, ChoiceKind::Ranking),
            (2, ChoiceKind::BestOf),
        ] {
            let mut want = vec![0usize; k];
            let v = query::greedy_choice(
                &l.posterior().sample_set().unwrap(),
                &feats,
                kind,
                &mut want,
            )
            .unwrap();
            let mut got = vec![9usize; k];
            let r = l
                .choice_from_candidates(6, |i| Ok(views[i]), kind, &mut got)
                .unwrap();
            assert_eq!((got, r.to_bits()), (want, v.to_bits()));
            assert_eq!(bits(&l), set_bits);
        }
        assert_eq!((bits(&l), l.state().clone()), before);
        // Bad input: nothing written.
        let mut out = [9usize; 3];
        let cases: [(usize, usize, Error); 3] = [
            (1, 3, Error::InvalidArgument),
            (6, 9, Error::CapacityExceeded),
            (2, 3, Error::InvalidArgument),
        ];
        for (n, k, e) in cases {
            let mut o = vec![9usize; k];
            assert_eq!(
                l.choice_from_candidates(n, |i| Ok(views[i]), ChoiceKind::BestOf, &mut o),
                Err(e)
            );
            assert!(o.iter().all(|&x| x == 9));
        }
        let nan: Traj = (
            ts[0].0.clone(),
            ts[0].1.clone(),
            vec![f32::NAN; ts[0].2.len()],
        );
        let bad = |i: usize| Ok(if i == 1 { view(&nan) } else { views[i] });
        assert_eq!(
            l.choice_from_candidates(3, bad, ChoiceKind::BestOf, &mut out),
            Err(Error::NonFinite)
        );
        assert_eq!(out, [9; 3]);
        assert_eq!((bits(&l), l.state().clone()), before);
    }

    #[test]
    fn batches_from_candidates_are_the_posterior_batch_rules_on_the_samples() {
        use crate::query::{BatchRule, DppConfig};
        let c = config(Method::Whole);
        let ts = six_trajectories();
        let views: Vec<_> = ts.iter().map(view).collect();
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        l.answer_choice(&views[..3], &[2]).unwrap();
        let before = (bits(&l), l.state().clone());
        // By hand: the candidates' totals summed in step order (eq. 5.3), then the posterior
        // batch functions on the learner's samples over all 15 pairs.
        let mut feats = vec![0.0f32; 6 * D];
        for (i, t) in ts.iter().enumerate() {
            for step in t.2.chunks_exact(D) {
                (0..D).for_each(|f| feats[i * D + f] += step[f]);
            }
        }
        let small = DppConfig {
            pool: 4,
            gamma: 2.0,
            bandwidth: 0.5,
        };
        for (b, rule) in [
            (3, BatchRule::Greedy),
            (1, BatchRule::Greedy),
            (4, BatchRule::Dpp(DppConfig::aprel())),
            (4, BatchRule::Dpp(small)),
        ] {
            let set = l.posterior().sample_set().unwrap();
            let (mut wf, mut ws) = (vec![0usize; b], vec![0usize; b]);
            let v = match rule {
                BatchRule::Greedy => query::batch_pairs(&set, &feats, 15, &mut wf, &mut ws),
                BatchRule::Dpp(cfg) => query::dpp_pairs(&set, &feats, 15, &cfg, &mut wf, &mut ws),
            }
            .unwrap();
            let (mut gf, mut gs) = (vec![99usize; b], vec![99usize; b]);
            let r = l
                .batch_from_candidates(6, |i| Ok(views[i]), rule, &mut gf, &mut gs)
                .unwrap();
            assert_eq!((gf, gs, r.to_bits()), (wf, ws, v.to_bits()));
            assert!(v > 0.0);
            assert_eq!((bits(&l), l.state().clone()), before);
        }
        // Bad input: nothing written, nothing changed.
        let bad_pool = DppConfig { pool: 2, ..small };
        let nan_gamma = DppConfig {
            gamma: f32::NAN,
            ..small
        };
        let cases: [(usize, usize, usize, BatchRule, Error); 8] = [
            (1, 1, 1, BatchRule::Greedy, Error::InvalidArgument),
            (6, 0, 0, BatchRule::Greedy, Error::InvalidArgument),
            (6, 2, 3, BatchRule::Greedy, Error::InvalidArgument),
            (2, 2, 2, BatchRule::Greedy, Error::InvalidArgument),
            (6, 9, 9, BatchRule::Greedy, Error::CapacityExceeded),
            (7, 2, 2, BatchRule::Greedy, Error::CapacityExceeded),
            (6, 3, 3, BatchRule::Dpp(bad_pool), Error::InvalidArgument),
            (6, 3, 3, BatchRule::Dpp(nan_gamma), Error::InvalidArgument),
        ];
        let seven: Vec<_> = (0..7).map(|i| views[i % 6]).collect();
        for (n, b1, b2, rule, e) in cases {
            let (mut f, mut s) = (vec![99usize; b1], vec![99usize; b2]);
            assert_eq!(
                l.batch_from_candidates(n, |i| Ok(seven[i]), rule, &mut f, &mut s),
                Err(e),
                "n {n} b {b1}/{b2} {rule:?}"
            );
            assert!(f.iter().chain(&s).all(|&x| x == 99));
        }
        let nan: Traj = (
            ts[0].0.clone(),
            ts[0].1.clone(),
            vec![f32::NAN; ts[0].2.len()],
        );
        let bad = |i: usize| Ok(if i == 1 { view(&nan) } else { views[i] });
        let (mut f, mut s) = ([99usize; 2], [99usize; 2]);
        assert_eq!(
            l.batch_from_candidates(3, bad, BatchRule::Greedy, &mut f, &mut s),
            Err(Error::NonFinite)
        );
        assert_eq!((f, s), ([99; 2], [99; 2]));
        assert_eq!((bits(&l), l.state().clone()), before);
    }

    #[test]
    fn candidates_pick_the_exhaustive_best_pair() {
        let mut c = config(Method::Whole);
        c.acquisition = Acquisition::InformationGain;
        let ts: Vec<_> = (0..5)
            .map(|i| traj(0.0, 0.1 * i as f32, 0.07 * i as f32, 0.1 * i as f32 - 0.2))
            .collect();
        let views: Vec<_> = ts.iter().map(view).collect();
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        l.next_query_from_pair(&views[0], &views[1]).unwrap();
        l.answer(&[Answer::PreferB]).unwrap();
        let (i, j) = l.next_query_from_candidates(&views).unwrap();
        let p = l.posterior();
        let tot = |t: &TrajectoryView<'_>| t.phi_total();
        let mut best = (0, 0, -1.0f32);
        for a in 0..5 {
            for b in a + 1..5 {
                let (x, y) = (tot(&views[a]), tot(&views[b]));
                let psi: Vec<f32> = (0..D).map(|f| x[f] - y[f]).collect();
                let g = query::information_gain(&p.sample_set().unwrap(), &psi).unwrap();
                if g > best.2 {
                    best = (a, b, g);
                }
            }
        }
        assert_eq!((i, j), (best.0, best.1));
        assert_eq!(l.trajectory(0).unwrap(), views[i]);
        assert_eq!(l.trajectory(1).unwrap(), views[j]);
        assert_eq!(l.ask(), Some(Ask::Whole));
        assert_eq!(l.segment_ends(), &[30]);
    }
    fn bits(l: &Learner<'_>) -> Vec<u32> {
        let p = l.posterior();
        p.samples()
            .iter()
            .chain(p.weights())
            .chain(p.log_likelihoods())
            .map(|v| v.to_bits())
            .collect()
    }

    /// Trajectory `i` of a family with distinct totals.
    fn option(i: usize) -> Traj {
        let x = i as f32;
        traj(0.0, 0.05 + 0.11 * x, 0.03 + 0.07 * x, 0.13 * x - 0.3)
    }

    #[test]
    fn two_way_choices_are_the_pairwise_answers_bit_for_bit() {
        // 80 answers through a 64-answer store: the fold runs on both sides.
        let c = config(Method::Whole);
        let ts: Vec<Traj> = (0..6).map(option).collect();
        let (mut m1, mut m2) = (mem(&c), mem(&c));
        let mut pair = Learner::new(c, &mut m1.rows, &mut m1.words).unwrap();
        let mut choice = Learner::new(c, &mut m2.rows, &mut m2.words).unwrap();
        for q in 0..80usize {
            let (i, j) = (q % 6, (q * 5 + 1) % 6);
            if i == j {
                continue;
            }
            let a = if q % 3 == 0 {
                Answer::PreferB
            } else {
                Answer::PreferA
            };
            pair.next_query_from_pair(&view(&ts[i]), &view(&ts[j]))
                .unwrap();
            pair.answer(&[a]).unwrap();
            let best = usize::from(a == Answer::PreferB);
            choice
                .answer_choice(&[view(&ts[i]), view(&ts[j])], &[best])
                .unwrap();
            assert_eq!(bits(&pair), bits(&choice), "answer {q}");
            assert_eq!(pair.answers(), choice.answers());
        }
        assert!(pair.state().folded() > 0);
        assert_eq!(pair.state().folded(), choice.state().folded());
        assert_eq!(pair.fold_region(), choice.fold_region());
    }

    #[test]
    fn choices_and_demonstrations_are_the_posterior_updates_of_their_totals() {
        let c = config(Method::Every);
        let ts: Vec<Traj> = (0..5).map(option).collect();
        let views: Vec<TrajectoryView<'_>> = ts.iter().map(view).collect();
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        let mut arena = vec![0.0f32; c.posterior.floats_needed()];
        let mut p = Posterior::new(c.posterior, &mut arena, c.seed).unwrap();
        // Independent totals: Φ_i summed by hand, step by step.
        let total = |t: &Traj| -> Vec<f32> {
            (0..D)
                .map(|f| (0..30).fold(0.0f32, |s, k| s + t.2[k * D + f]))
                .collect()
        };
        let phis: Vec<f32> = ts.iter().flat_map(total).collect();
        l.answer_choice(&views[..4], &[2, 0, 3]).unwrap();
        p.update_choice(&phis[..4 * D], &[2, 0, 3], None).unwrap();
        assert_eq!(l.posterior().samples(), p.samples());
        assert_eq!(l.posterior().weights(), p.weights());
        l.answer_choice(&views[1..], &[3]).unwrap();
        p.update_choice(&phis[D..], &[3], None).unwrap();
        l.demonstrate(&views[4], &views[..3], 2.5).unwrap();
        p.update_demonstration(&phis[4 * D..], &phis[..3 * D], 2.5, None)
            .unwrap();
        assert_eq!(l.posterior().samples(), p.samples());
        assert_eq!(l.posterior().weights(), p.weights());
        // Rows: a full ranking of 4 (3 + 2 + 1), best of 4 (3), a demonstration over 3 (3).
        assert_eq!(l.posterior().evidence().len(), 6 + 3 + 3);
        assert_eq!(l.answers(), 3);
        // Bad input changes nothing.
        let before = (l.state().clone(), bits(&l));
        let mut nan = ts[0].clone();
        nan.2[4] = f32::NAN;
        let bad: [(&[TrajectoryView<'_>], &[usize], Error); 5] = [
            (&views[..1], &[0], Error::InvalidArgument),
            (&views[..3], &[0, 0], Error::InvalidArgument),
            (&views[..3], &[3], Error::InvalidArgument),
            (&[views[0], views[0]], &[0], Error::InvalidArgument),
            (&[views[0], view(&nan)], &[0], Error::NonFinite),
        ];
        for (opts, order, e) in bad {
            assert_eq!(l.answer_choice(opts, order), Err(e));
        }
        let nine = [views[0]; 9];
        assert_eq!(l.answer_choice(&nine, &[0]), Err(Error::CapacityExceeded));
        assert_eq!(
            l.demonstrate(&views[0], &[], 1.0),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            l.demonstrate(&views[0], &nine[..8], 1.0),
            Err(Error::CapacityExceeded)
        );
        for beta in [0.0, -1.0, f32::NAN, 2.0e3] {
            assert_eq!(
                l.demonstrate(&views[0], &views[1..3], beta),
                Err(Error::InvalidArgument)
            );
        }
        assert_eq!(
            l.demonstrate(&views[0], &views[..2], 1.0),
            Err(Error::InvalidArgument)
        );
        let two = TrajectoryView::from_features(&ts[1].0, &ts[1].1, &ts[1].2[..60], 2).unwrap();
        assert_eq!(
            l.demonstrate(&views[0], &[two], 1.0),
            Err(Error::DimensionMismatch)
        );
        assert_eq!((l.state().clone(), bits(&l)), before);
    }

    /// A summing learner of the ConSim features (d = 5) synthesising 40-step queries, a
    /// prior posterior of 100 particles and a few answers.
    fn synthesis_learner(method: Method) -> LearnerConfig {
        let mut c = config(method);
        c.posterior = PosteriorConfig::particles(5, 100, 64);
        c.synthesis = crate::query::SynthesisConfig::for_vehicle(
            &crate::scenario::Scenario::Overtaking.config().vehicle,
        );
        c.synthesis.horizon = 40;
        c.synthesis.intervals = 4;
        c.synthesis.evaluations = 40;
        c
    }

    /// The outputs of one learner K-way synthesis: post-step states, controls, features, NPC.
    fn choice_out(k: usize, h: usize) -> [Vec<f32>; 4] {
        [
            vec![7.0; k * h * 4],
            vec![7.0; k * h * 2],
            vec![7.0; k * h * 5],
            vec![7.0; h * 4],
        ]
    }

    fn choice_bufs(o: &mut [Vec<f32>; 4]) -> ChoiceBuffers<'_> {
        let [s, c, p, n] = o;
        ChoiceBuffers {
            states: s,
            controls: c,
            phi: p,
            npc: n,
        }
    }

    /// `n` sampled alternatives of `h` steps from `w` (seed `seed`) as trajectories.
    fn sampled(w: &World, c: &LearnerConfig, n: usize, h: usize, seed: u64) -> Vec<Traj> {
        let mut o = choice_out(n, h);
        let mut totals = vec![0.0f32; n * 5];
        let [s, u, p, q] = &mut o;
        let out = AlternativeBuffers {
            states: s,
            controls: u,
            phi: p,
            npc: q,
        };
        query::sample_alternatives(w, &c.synthesis, h, seed, &mut totals, Some(out)).unwrap();
        (0..n)
            .map(|a| {
                let st = o[0][a * h * 4..(a + 1) * h * 4]
                    .chunks_exact(4)
                    .map(|r| [r[0], r[1], r[2], r[3]])
                    .collect();
                let u = o[1][a * h * 2..(a + 1) * h * 2].to_vec();
                (st, u, o[2][a * h * 5..(a + 1) * h * 5].to_vec())
            })
            .collect()
    }

    #[test]
    fn sampled_demonstrations_are_the_demonstration_with_their_alternatives_bit_for_bit() {
        use crate::query::synthesis::tests::world;
        use crate::scenario::Scenario;
        fn view5(t: &Traj) -> TrajectoryView<'_> {
            TrajectoryView::from_features(&t.0, &t.1, &t.2, 5).unwrap()
        }
        let c = synthesis_learner(Method::Whole);
        let w = world(Scenario::Overtaking);
        let (h, n) = (30, 4);
        let demo = sampled(&w, &c, 1, h, 99).remove(0);
        let (mut m1, mut m2) = (mem(&c), mem(&c));
        let mut l = Learner::new(c, &mut m1.rows, &mut m1.words).unwrap();
        let mut by_hand = Learner::new(c, &mut m2.rows, &mut m2.words).unwrap();
        let mut o = choice_out(n, h);
        let [s, u, p, q] = &mut o;
        let out = AlternativeBuffers {
            states: s,
            controls: u,
            phi: p,
            npc: q,
        };
        l.demonstrate_sampled(&w, &view5(&demo), n, 3, 2.0, out)
            .unwrap();
        // The written alternatives are those of the sampler, and fed by hand they give the
        // same posterior and the same answer count.
        let alts = sampled(&w, &c, n, h, 3);
        let b = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (a, t) in alts.iter().enumerate() {
            assert_eq!(b(&o[2][a * h * 5..(a + 1) * h * 5]), b(&t.2));
        }
        let views: Vec<_> = alts.iter().map(view5).collect();
        by_hand.demonstrate(&view5(&demo), &views, 2.0).unwrap();
        assert_eq!(bits(&l), bits(&by_hand));
        assert_eq!(l.answers(), 1);
        // The update moved the posterior (an independent check of its direction: the mean
        // reward of the demo rose against the alternatives' mean).
        let mut m0 = [0.0f32; 5];
        let mut m = [0.0f32; 5];
        let mut m3 = mem(&c);
        let fresh = Learner::new(c, &mut m3.rows, &mut m3.words).unwrap();
        fresh.mean(&mut m0).unwrap();
        l.mean(&mut m).unwrap();
        let gap = |w: &[f32; 5]| {
            let r = |t: &Traj| (0..5).map(|i| w[i] * view5(t).phi_total()[i]).sum::<f32>();
            r(&demo) - alts.iter().map(r).sum::<f32>() / n as f32
        };
        assert!(gap(&m) > gap(&m0), "{} vs {}", gap(&m), gap(&m0));
        // Bad input: nothing changes, nothing is written.
        let before = bits(&l);
        let mut o2 = choice_out(n, h);
        let written = o2.clone();
        let dv = view5(&demo);
        for (k, beta, hh, want) in [
            (0, 1.0, h, Error::DimensionMismatch),
            (8, 1.0, h, Error::CapacityExceeded),
            (n, f32::NAN, h, Error::InvalidArgument),
            (n, 1.0, h - 1, Error::BufferTooSmall),
        ] {
            let mut short = choice_out(n, hh);
            let [s, u, p, q] = if hh < h { &mut short } else { &mut o2 };
            let out = AlternativeBuffers {
                states: s,
                controls: u,
                phi: p,
                npc: q,
            };
            assert_eq!(l.demonstrate_sampled(&w, &dv, k, 3, beta, out), Err(want));
        }
        assert_eq!(o2, written);
        let mut no_synth = c;
        no_synth.synthesis.horizon = 0;
        let mut m5 = mem(&no_synth);
        let mut l5 = Learner::new(no_synth, &mut m5.rows, &mut m5.words).unwrap();
        let [s, u, p, q] = &mut o2;
        let out = AlternativeBuffers {
            states: s,
            controls: u,
            phi: p,
            npc: q,
        };
        assert_eq!(
            l5.demonstrate_sampled(&w, &dv, n, 3, 1.0, out),
            Err(Error::InvalidArgument)
        );
        assert_eq!(bits(&l), before);
    }

    #[test]
    fn synthesised_k_way_queries_are_the_pair_at_two_and_answer_back() {
        use crate::query::{synthesis::tests::world, ChoiceSynthesisScratch};
        use crate::scenario::Scenario;
        let c = synthesis_learner(Method::Whole);
        let h = 40;
        let w = world(Scenario::Overtaking);
        let (mut m1, mut m2) = (mem(&c), mem(&c));
        let mut pair = Learner::new(c, &mut m1.rows, &mut m1.words).unwrap();
        let mut l = Learner::new(c, &mut m2.rows, &mut m2.words).unwrap();
        let mut scratch = std::boxed::Box::new(ChoiceSynthesisScratch::BLANK);
        let mut work = vec![0.0f32; Learner::choice_work_floats(crate::reward::MAX_CHOICE, h)];
        // K = 2: the learner's pair synthesis (information gain of the whole ψ), bit for bit.
        pair.next_query_synthesized(&w, 4).unwrap();
        let before = bits(&l);
        let mut o = choice_out(2, h);
        let r = l
            .next_choice_synthesized(&w, 4, 2, &mut work, &mut scratch, choice_bufs(&mut o))
            .unwrap();
        assert_eq!(bits(&l), before);
        assert!(l.ask().is_none() && l.state().queries() == 0);
        let b = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for t in 0..2 {
            let p = pair.trajectory(t).unwrap();
            assert_eq!(
                b(&o[0][t * h * 4..(t + 1) * h * 4]),
                b(p.states().as_flattened())
            );
            assert_eq!(b(&o[1][t * h * 2..(t + 1) * h * 2]), b(p.actions()));
            assert_eq!(b(&o[2][t * h * 5..(t + 1) * h * 5]), b(p.phi()));
        }
        assert_eq!(b(&o[3]), b(pair.npc()));
        let ig = pair.information().unwrap();
        assert_eq!(r.value.to_bits(), ig.to_bits());
        // K = 3 after two pairwise answers: the reported value is the best-of-3 information
        // recomputed in f64 from the returned features and the posterior's particles.
        for (a, seed) in [(Answer::PreferA, 5), (Answer::PreferB, 0)] {
            let (ta, tb) = (pair.trajectory(0).unwrap(), pair.trajectory(1).unwrap());
            let best = usize::from(a == Answer::PreferB);
            l.answer_choice(&[ta, tb], &[best]).unwrap();
            pair.answer(&[a]).unwrap();
            if seed > 0 {
                pair.next_query_synthesized(&w, seed).unwrap();
            }
        }
        assert_eq!(bits(&l), bits(&pair));
        let k = 3;
        let mut o = choice_out(k, h);
        let r = l
            .next_choice_synthesized(&w, 6, k, &mut work, &mut scratch, choice_bufs(&mut o))
            .unwrap();
        let totals: Vec<[f64; 5]> = (0..k)
            .map(|c| {
                let mut t = [0.0f64; 5];
                for s in 0..h {
                    for (f, tf) in t.iter_mut().enumerate() {
                        *tf += o[2][(c * h + s) * 5 + f] as f64;
                    }
                }
                t
            })
            .collect();
        let set = l.posterior().sample_set().unwrap();
        let (mut pbar, mut cond, mut total) = ([0.0f64; 3], 0.0f64, 0.0f64);
        for (wm, pi) in set.iter() {
            let s: Vec<f64> = totals
                .iter()
                .map(|t| (0..5).map(|f| wm[f] as f64 * t[f]).sum::<f64>())
                .collect();
            let z: f64 = s.iter().map(|v| v.exp()).sum();
            for (c, &sc) in s.iter().enumerate() {
                let p = sc.exp() / z;
                pbar[c] += pi as f64 * p;
                cond -= pi as f64 * p * p.ln();
            }
            total += pi as f64;
        }
        let h_bar: f64 = pbar.iter().map(|&q| -(q / total) * (q / total).ln()).sum();
        let want = h_bar - cond / total;
        assert!((want - r.value as f64).abs() < 1e-4, "{want} {}", r.value);
        assert!(r.value > 0.0);
        // The options start where the world's ego is and follow the car's dynamics: step 0
        // from the ego state with control 0 gives the first stored state.
        let p = w.config().vehicle;
        for c in 0..k {
            let u = crate::sim::vehicle::Action::new(o[1][c * h * 2], o[1][c * h * 2 + 1]);
            let x1 = crate::sim::vehicle::step(&p, w.ego(), &u);
            assert_eq!(&o[0][c * h * 4..c * h * 4 + 4], &x1.to_array()[..]);
        }
        // The answer goes back in as a best-of-3 answer about the returned trajectories.
        let views: Vec<TrajectoryView<'_>> = (0..k)
            .map(|c| {
                TrajectoryView::from_features(
                    o[0][c * h * 4..(c + 1) * h * 4].as_chunks::<4>().0,
                    &o[1][c * h * 2..(c + 1) * h * 2],
                    &o[2][c * h * 5..(c + 1) * h * 5],
                    5,
                )
                .unwrap()
            })
            .collect();
        l.answer_choice(&views, &[1]).unwrap();
        assert_eq!(l.answers(), 3);
        // Bad input: nothing written, the learner unchanged.
        let before = bits(&l);
        let n = Learner::choice_work_floats(3, h);
        for (k, len, short, err) in [
            (1, n, 0, Error::InvalidArgument),
            (9, n, 0, Error::CapacityExceeded),
            (3, n - 1, 0, Error::BufferTooSmall),
            (3, n, 1, Error::BufferTooSmall),
        ] {
            let mut o = choice_out(3, h);
            o[0].truncate(3 * h * 4 - short);
            let r = l.next_choice_synthesized(
                &w,
                6,
                k,
                &mut work[..len],
                &mut scratch,
                choice_bufs(&mut o),
            );
            assert_eq!(r.err(), Some(err), "K = {k}");
            assert!(o.iter().all(|v| v.iter().all(|&x| x == 7.0)));
        }
        assert_eq!(bits(&l), before);
        // Without synthesis, or with a random acquisition: refused.
        let mut c0 = c;
        c0.synthesis.horizon = 0;
        let mut m3 = mem(&c0);
        let l0 = Learner::new(c0, &mut m3.rows, &mut m3.words).unwrap();
        let mut o = choice_out(3, h);
        let r = l0.next_choice_synthesized(&w, 6, 3, &mut work, &mut scratch, choice_bufs(&mut o));
        assert_eq!(r.err(), Some(Error::InvalidArgument));
    }

    #[test]
    fn two_option_segment_questions_are_the_selective_pair_bit_for_bit() {
        let c = config(Method::Selective);
        let (mut m1, mut m2) = (mem(&c), mem(&c));
        let mut pair = Learner::new(c, &mut m1.rows, &mut m1.words).unwrap();
        let mut l = Learner::new(c, &mut m2.rows, &mut m2.words).unwrap();
        let mut work = vec![0u32; crate::segment::work_len(30, c.segmentation.min_length)];
        // A pair whose first segment has ψ = 0 (B equals A before step 10): dropped by both.
        let ta = traj(0.3, 0.2, 0.1, 0.5);
        let mut tb = traj(0.0, 0.3, 0.05, -0.2);
        tb.2[..30].copy_from_slice(&ta.2[..30]);
        let pairs = [
            (traj(0.3, 0.2, 0.1, 0.5), traj(0.0, 0.3, 0.05, -0.2)),
            (ta, tb),
            (option(1), traj(0.3, 0.4, 0.2, 0.1)),
            (traj(0.2, 0.1, 0.3, -0.4), option(4)),
        ];
        for (q, (a, b)) in pairs.iter().enumerate() {
            let mut ends = [0u32; MAX_QUERY_SEGMENTS];
            let s = l
                .choice_segment(&[view(a), view(b)], &mut work, &mut ends)
                .unwrap();
            pair.next_query_from_pair(&view(a), &view(b)).unwrap();
            assert_eq!(&ends[..s.segments], pair.segment_ends(), "pair {q}");
            assert_eq!(Some(s.chosen), pair.question_segment(0), "pair {q}");
            assert_eq!(s.steps, pair.question(0).unwrap().steps);
            assert_eq!(
                s.information.to_bits(),
                pair.information().unwrap().to_bits()
            );
            assert!(s.segments > 1, "pair {q}: segmented");
            if q == 1 {
                assert_eq!(pair.segments(), s.segments - 1, "a ψ = 0 segment dropped");
            }
            // The same answer to both: the pair's, and best-of-2 about the asked steps.
            let a_first = q % 2 == 0;
            pair.answer(&[if a_first {
                Answer::PreferA
            } else {
                Answer::PreferB
            }])
            .unwrap();
            let r = s.steps.clone();
            let sub = |t: &Traj| {
                let (s0, u0, f0) = (
                    &t.0[r.clone()],
                    &t.1[2 * r.start..2 * r.end],
                    &t.2[D * r.start..D * r.end],
                );
                (s0.to_vec(), u0.to_vec(), f0.to_vec())
            };
            let (sa, sb) = (sub(a), sub(b));
            l.answer_choice(&[view(&sa), view(&sb)], &[usize::from(!a_first)])
                .unwrap();
            assert_eq!(bits(&l), bits(&pair), "pair {q}");
        }
        // Bad input: nothing written.
        let mut ends = [7u32; MAX_QUERY_SEGMENTS];
        let a = option(0);
        let short = (a.0[..20].to_vec(), a.1[..40].to_vec(), a.2[..60].to_vec());
        for (opts, err) in [
            (vec![view(&a)], Error::InvalidArgument),
            (vec![view(&a), view(&short)], Error::DimensionMismatch),
            (vec![view(&a); 9], Error::CapacityExceeded),
            (vec![view(&a), view(&a)], Error::Empty),
        ] {
            assert_eq!(
                l.choice_segment(&opts, &mut work, &mut ends).err(),
                Some(err)
            );
            assert!(ends.iter().all(|&e| e == 7));
        }
        let (a, b) = (traj(0.3, 0.2, 0.1, 0.5), traj(0.0, 0.3, 0.05, -0.2));
        assert_eq!(
            l.choice_segment(&[view(&a), view(&b)], &mut work, &mut ends[..1])
                .err(),
            Some(Error::BufferTooSmall)
        );
    }

    #[test]
    fn k_way_answers_past_the_capacity_are_folded_whole() {
        // Rankings of 4 (6 rows each) through a 64-row store: the fold never splits a stage.
        let c = config(Method::Whole);
        let ts: Vec<Traj> = (0..6).map(option).collect();
        let views: Vec<TrajectoryView<'_>> = ts.iter().map(view).collect();
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        let w = [0.6f32, -0.5, 0.3];
        for q in 0..40usize {
            let opts: Vec<TrajectoryView<'_>> = (0..4).map(|k| views[(q + k) % 6]).collect();
            let mut order: Vec<usize> = (0..4).collect();
            let score = |k: usize| -> f32 { (0..D).map(|f| w[f] * opts[k].phi_total()[f]).sum() };
            order.sort_by(|&a, &b| score(b).total_cmp(&score(a)));
            l.answer_choice(&opts, &order).unwrap();
            let ev = l.posterior().evidence();
            assert_ne!(ev.codes()[0], crate::reward::choice::CONTINUES);
            assert_eq!(ev.len() % 6, 0);
        }
        assert!(l.state().folded() > 0 && l.state().folded() % 6 == 0);
        // The learned direction agrees with w: it ranked by it.
        let mut mean = [0.0f32; D];
        l.mean(&mut mean).unwrap();
        let cos = (0..D).map(|i| mean[i] * w[i]).sum::<f32>()
            / (mean.iter().map(|v| v * v).sum::<f32>().sqrt() * 0.8366);
        assert!(cos > 0.8, "cos {cos}");
    }

    /// A grid-model learner (issue 17) with `model_queries = false`: its summing posterior
    /// and queries are those of the summing learner (bit for bit), its read-outs are those of a [`GridPosterior`] fed by
    /// hand with the per-step features of the asked steps, and the deferred update is refused;
    /// for the γ model and the known-γ oracle.
    #[test]
    fn grid_model_estimate_is_the_grid_posterior_fed_by_hand() {
        use crate::reward::misspecified::{GammaCell, GridPosterior, UserModel};
        let models = [UserModel::Gamma, UserModel::KnownGamma(GammaCell::G099)];
        for (method, model) in Method::ALL.into_iter().flat_map(|m| models.map(|g| (m, g))) {
            let mut c = config(method);
            c.model = model;
            c.model_samples = 150;
            c.model_queries = false;
            let summing = LearnerConfig {
                model: UserModel::Summing,
                ..c
            };
            assert!(c.rows_needed() > summing.rows_needed());
            let (mut m, mut ms) = (mem(&c), mem(&summing));
            let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
            let mut s = Learner::new(summing, &mut ms.rows, &mut ms.words).unwrap();
            let g = c.grid_config().unwrap();
            assert_eq!(g.samples, 150);
            let mut ga = vec![0.0f32; g.floats_needed()];
            let mut hand = GridPosterior::new(g, &mut ga, c.seed).unwrap();
            let ts = six_trajectories();
            for q in 0..5 {
                let (ta, tb) = (&ts[q], &ts[q + 1]);
                l.next_query_from_pair(&view(ta), &view(tb)).unwrap();
                s.next_query_from_pair(&view(ta), &view(tb)).unwrap();
                assert_eq!(l.questions(), s.questions());
                let answers: Vec<Answer> = (0..l.questions())
                    .map(|i| {
                        if (i + q) % 2 == 0 {
                            Answer::PreferA
                        } else {
                            Answer::PreferB
                        }
                    })
                    .collect();
                if q == 0 {
                    let before = l.state().clone();
                    assert_eq!(l.answer_deferred(&answers), Err(Error::InvalidArgument));
                    // K-way answers and demonstrations have no term in the grid's likelihood.
                    let (va, vb) = (view(ta), view(tb));
                    assert_eq!(
                        l.answer_choice(&[va, vb], &[0]),
                        Err(Error::InvalidArgument)
                    );
                    assert_eq!(l.demonstrate(&va, &[vb], 1.0), Err(Error::InvalidArgument));
                    assert_eq!(l.state(), &before);
                }
                // By hand: the question's steps of both trajectories (all of them for one
                // segment).
                let ranges: Vec<Range<usize>> = (0..l.questions())
                    .map(|i| {
                        let r = l.question(i).unwrap().steps;
                        if l.segment_ends().len() == 1 {
                            0..30
                        } else {
                            r
                        }
                    })
                    .collect();
                hand.update_steps(&answers, |i| {
                    let r = ranges.get(i)?;
                    Some((&ta.2[r.start * D..r.end * D], &tb.2[r.start * D..r.end * D]))
                })
                .unwrap();
                l.answer(&answers).unwrap();
                s.answer(&answers).unwrap();
            }
            assert_eq!(l.posterior().samples(), s.posterior().samples());
            let grid = l.grid().unwrap();
            assert_eq!(grid.state(), hand.state());
            assert_eq!(grid.samples(), hand.samples());
            let (mut a, mut b) = ([0.0f32; D], [0.0f32; D]);
            l.mean(&mut a).unwrap();
            hand.mean(&mut b).unwrap();
            assert_eq!(a, b);
            let w = [0.5f32, -0.3, 0.2];
            assert_eq!(l.goodness(&w).unwrap(), hand.goodness(&w).unwrap());
            assert_ne!(l.goodness(&w).unwrap(), s.goodness(&w).unwrap());
        }
        // "About equal" answers are not in the grid's likelihood.
        let mut c = config(Method::Whole);
        c.model = UserModel::GammaBeta;
        c.posterior.delta = 0.5;
        assert_eq!(c.validate(), Err(Error::InvalidArgument));
    }

    /// A grid-model learner with `model_queries` synthesises exactly the pair of
    /// [`query::synthesis::synthesize_grid_into_with`] with the answer model of a
    /// [`GridPosterior`] fed the same answers by hand (bits of both trajectories' per-step
    /// features, three queries); with `model_queries = false` it asks the summing learner's
    /// synthesised pairs (the summing objective, bits).
    #[test]
    fn grid_model_synthesis_is_the_grid_objective_fed_by_hand() {
        use crate::query::synthesis::tests::world;
        use crate::reward::misspecified::{GridPosterior, UserModel};
        use crate::scenario::Scenario;
        const F: usize = crate::features::FEATURES;
        let seg = SegmentConfig {
            criterion: Criterion::none().with(Attribute::Heading, 0.1),
            min_length: 5,
            max_segments: Some(8),
            mode: crate::segment::PairMode::Joint,
        };
        let mut c = LearnerConfig::experiment(Method::Whole, seg, 0.1, F);
        c.posterior = PosteriorConfig::particles(F, 100, 16);
        c.synthesis.horizon = 40;
        c.synthesis.evaluations = 30;
        c.max_steps = 40;
        c.model = UserModel::Gamma;
        c.model_samples = 120;
        let w = world(Scenario::Overtaking);
        let feats = |l: &Learner<'_>, k: usize| -> Vec<u32> {
            let t = l.trajectory(k).unwrap();
            t.phi()[..40 * F].iter().map(|v| v.to_bits()).collect()
        };
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
        let g = c.grid_config().unwrap();
        let mut ga = vec![0.0f32; g.floats_needed()];
        let mut hand = GridPosterior::new(g, &mut ga, c.seed).unwrap();
        for q in 0..3u64 {
            l.next_query_synthesized(&w, q).unwrap();
            let mut out = std::boxed::Box::new(query::QueryPair::new());
            let mut arena = vec![0.0f32; query::synthesis::MAX_WORK_FLOATS];
            let mut work = SynthesisWork::new(&mut arena).unwrap();
            let mut scratch = std::boxed::Box::new(SynthesisScratch::BLANK);
            {
                let model = hand.answer_model().unwrap();
                let [sa, sb] = &mut out.states;
                let [ca, cb] = &mut out.controls;
                let [pa, pb] = &mut out.phi;
                let bufs = PairBuffers {
                    states: [sa.as_flattened_mut(), sb.as_flattened_mut()],
                    controls: [ca.as_flattened_mut(), cb.as_flattened_mut()],
                    phi: [pa.as_flattened_mut(), pb.as_flattened_mut()],
                    npc: out.npc.as_flattened_mut(),
                };
                let sc = c.synthesis_for(q).unwrap();
                query::synthesis::synthesize_grid_into_with(
                    &w,
                    &model,
                    &sc,
                    &mut work,
                    bufs,
                    &mut scratch,
                )
                .unwrap();
            }
            for k in 0..2 {
                let want: Vec<u32> = out.phi[k][..40]
                    .iter()
                    .flatten()
                    .map(|v| v.to_bits())
                    .collect();
                assert_eq!(feats(&l, k), want, "query {q} trajectory {k}");
            }
            let ans = if q % 2 == 0 {
                Answer::PreferA
            } else {
                Answer::PreferB
            };
            let (fa, fb) = (
                out.phi[0][..40].as_flattened().to_vec(),
                out.phi[1][..40].as_flattened().to_vec(),
            );
            l.answer(&[ans]).unwrap();
            hand.update_steps(&[ans], |_| Some((&fa[..], &fb[..])))
                .unwrap();
        }
        // model_queries = false: the summing learner's pairs.
        let mut cs = c;
        cs.model_queries = false;
        let mut summing = c;
        summing.model = UserModel::Summing;
        let (mut m1, mut m2) = (mem(&cs), mem(&summing));
        let mut l1 = Learner::new(cs, &mut m1.rows, &mut m1.words).unwrap();
        let mut l2 = Learner::new(summing, &mut m2.rows, &mut m2.words).unwrap();
        for q in 0..2u64 {
            l1.next_query_synthesized(&w, q).unwrap();
            l2.next_query_synthesized(&w, q).unwrap();
            assert_eq!(feats(&l1, 0), feats(&l2, 0), "query {q}");
            assert_eq!(feats(&l1, 1), feats(&l2, 1), "query {q}");
            l1.answer(&[Answer::PreferA]).unwrap();
            l2.answer(&[Answer::PreferA]).unwrap();
        }
    }

    /// A grid-model learner with `model_queries` (the default) chooses its candidate pair
    /// and its selective segment under the grid model: the pair is
    /// [`query::misspecified::best_pair`] over the discounted totals `Φ_γ` computed by hand
    /// and the asked segment the argmax of the grid information gain of the segments' `ψ_γ`,
    /// both with the answer model of a [`GridPosterior`] fed the same answers by hand; and at
    /// least once the choice differs from the summing posterior's (the test discriminates).
    #[test]
    fn grid_model_queries_are_chosen_under_the_grid_model() {
        use crate::reward::misspecified::{GridPosterior, UserModel};
        let ts = six_trajectories();
        let views: Vec<_> = ts.iter().map(view).collect();
        let mut differs = 0;
        for method in Method::ALL {
            let mut c = config(method);
            c.model = UserModel::Gamma;
            c.model_samples = 150;
            assert!(c.model_queries);
            let mut m = mem(&c);
            let mut l = Learner::new(c, &mut m.rows, &mut m.words).unwrap();
            let g = c.grid_config().unwrap();
            let mut ga = vec![0.0f32; g.floats_needed()];
            let mut hand = GridPosterior::new(g, &mut ga, c.seed).unwrap();
            for q in 0..5 {
                let (i, j) = l.next_query_from_candidates(&views).unwrap();
                let totals: Vec<f32> = ts
                    .iter()
                    .flat_map(|t| {
                        let mut out = vec![0.0f32; GAMMA_CELLS * D];
                        for (gamma, row) in GAMMAS.iter().zip(out.chunks_exact_mut(D)) {
                            discounted_features(&t.2, D, *gamma, row).unwrap();
                        }
                        out
                    })
                    .collect();
                let mut rng = Rng::from_seed(0);
                let want = {
                    let model = hand.answer_model().unwrap();
                    query::misspecified::best_pair(
                        &model,
                        &totals,
                        Acquisition::InformationGain,
                        &mut rng,
                    )
                    .unwrap()
                };
                assert_eq!((i, j), (want.first, want.second), "{method:?} query {q}");
                let whole: Vec<f32> = ts
                    .iter()
                    .flat_map(|t| view(t).phi_total()[..D].to_vec())
                    .collect();
                let summing = query::best_pair(
                    &l.posterior().sample_set().unwrap(),
                    &whole,
                    Acquisition::InformationGain,
                    &mut rng,
                )
                .unwrap();
                differs += usize::from((summing.first, summing.second) != (i, j));
                let (ta, tb) = (&ts[i], &ts[j]);
                if method == Method::Selective && l.segments() > 1 {
                    let model = hand.answer_model().unwrap();
                    let mut best = (0usize, f32::NEG_INFINITY);
                    for k in 0..l.segments() {
                        let r = l.kept_question(k).unwrap().1.steps;
                        let mut rows = vec![0.0f32; GAMMA_CELLS * D];
                        for (gamma, row) in GAMMAS.iter().zip(rows.chunks_exact_mut(D)) {
                            discounted_difference(
                                &ta.2[r.start * D..r.end * D],
                                &tb.2[r.start * D..r.end * D],
                                D,
                                *gamma,
                                row,
                            )
                            .unwrap();
                        }
                        let v = query::misspecified::information_gain(&model, &rows).unwrap();
                        if v > best.1 {
                            best = (k, v);
                        }
                    }
                    assert_eq!(l.st.chosen as usize, best.0, "query {q}");
                    let psis: Vec<f32> = (0..l.segments())
                        .flat_map(|k| l.kept_question(k).unwrap().1.psi.to_vec())
                        .collect();
                    let (summing, _) =
                        query::best_segment(&l.posterior().sample_set().unwrap(), &psis).unwrap();
                    differs += usize::from(summing != best.0);
                }
                let answers: Vec<Answer> = (0..l.questions())
                    .map(|k| {
                        if (k + q) % 2 == 0 {
                            Answer::PreferA
                        } else {
                            Answer::PreferB
                        }
                    })
                    .collect();
                let ranges: Vec<Range<usize>> = (0..l.questions())
                    .map(|k| {
                        if l.segment_ends().len() == 1 {
                            0..30
                        } else {
                            l.question(k).unwrap().steps
                        }
                    })
                    .collect();
                hand.update_steps(&answers, |k| {
                    let r = ranges.get(k)?;
                    Some((&ta.2[r.start * D..r.end * D], &tb.2[r.start * D..r.end * D]))
                })
                .unwrap();
                l.answer(&answers).unwrap();
            }
            assert_eq!(l.grid().unwrap().samples(), hand.samples());
        }
        assert!(
            differs > 0,
            "the grid-aware choice never differed from the summing one"
        );
    }
}

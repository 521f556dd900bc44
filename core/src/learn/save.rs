//! Save and restore of a [`Learner`] into a caller buffer: a versioned little-endian layout
//! with a CRC-32 (`docs/learner-format.md`).
//!
//! The buffer is a sequence of 32-bit little-endian words (`f32` as their IEEE bits, `u64`
//! as low then high word):
//! 1. header: magic [`MAGIC`] (`"CSLR"`), [`VERSION`], total bytes, number of
//!    configuration words;
//! 2. the configuration, every field ([`LearnerConfig`]);
//! 3. the posterior's scalars (evidence count, updates, resamples, acceptance, the pending
//!    rejuvenation: moves remaining, accepted, proposal kind) and its three
//!    random streams (4 words each), then the learner's (open flag, lengths of A and B,
//!    segments, kept segments, chosen, NPC flag, answers, queries, folded answers, skipped
//!    queries), then with a grid model the grid posterior's (answer count, two random
//!    streams);
//! 4. the posterior's whole arena ([`crate::reward::PosteriorConfig::floats_needed`]
//!    floats: samples, log-likelihoods, log-weights, weights, evidence, scratch), then the
//!    folded evidence `H` (`d²`) and `b` (`d`) ([`crate::reward::fold`]), then with a grid
//!    model the grid posterior's stored answers (`n·(G·d + 1)`) and particles (`M_g·(d + 3)`);
//! 5. if a query is open: A's states, actions, features, B's, the NPC states of a
//!    synthesised query, the segment ends, the kept segments' indices and their ψ;
//! 6. the CRC-32 (IEEE 802.3, reflected, as zlib's `crc32`) of every byte before it.
//!
//! [`Learner::restore`] accepts only a buffer saved by a learner with the **same
//! configuration** (the configuration words must match: the footprint is fixed by it) and
//! restores the state bit for bit, or fails and changes nothing. Version 4 buffers (no
//! `model_queries` word: a grid learner of version 4 chose its queries by the summing
//! posterior) are read by a learner of either `model_queries`, which then chooses its next
//! queries as its configuration says. Version 3 buffers (no model or prior words, no grid)
//! are read by a learner with the summing model and the unit-ball prior.

use super::config::{LearnerConfig, Method, SelectivePair, MAX_QUERY_SEGMENTS};
use super::learner::{Learner, LearnerState, SavedWords};
use crate::reward::misspecified::{GridState, UserModel, GAMMA_CELLS};
use crate::reward::{PendingWork, PosteriorState, Prior, Sampler};
use crate::segment::PairMode;
use crate::{Error, Result};

/// First word of a saved learner: the bytes `"CSLR"`.
pub const MAGIC: u32 = u32::from_le_bytes(*b"CSLR");
/// Layout version written by [`Learner::save`]; [`Learner::restore`] reads it, version 4
/// (the same layout without the `model_queries` word) and, for the summing model, version 3
/// (without the model words either).
pub const VERSION: u32 = 5;
/// The previous version (no `model_queries` word), readable by every learner.
const VERSION_4: u32 = 4;
/// The version before, readable by a summing-model learner.
const VERSION_3: u32 = 3;
/// Words of the header.
const HEADER_WORDS: usize = 4;

/// The CRC-32 register after shifting the 4 low bits of `i` through it (bitwise), for
/// [`crc32`]'s nibble table.
const fn crc_nibble(i: u32) -> u32 {
    let mut c = i;
    let mut k = 0;
    while k < 4 {
        c = (c >> 1) ^ (0xEDB8_8320 & (c & 1).wrapping_neg());
        k += 1;
    }
    c
}

/// [`crc32`]'s 16-entry table (64 bytes of flash): `CRC_NIBBLE[i] = crc_nibble(i)`.
const CRC_NIBBLE: [u32; 16] = {
    let mut t = [0u32; 16];
    let mut i = 0;
    while i < 16 {
        t[i] = crc_nibble(i as u32);
        i += 1;
    }
    t
};

/// CRC-32 (IEEE 802.3 polynomial `0xEDB88320`, reflected, initial and final XOR
/// `0xFFFFFFFF`; zlib's `crc32`) of `bytes`, a nibble at a time (two table steps per byte:
/// a quarter of the bitwise loop's instructions on a Cortex-M4F).
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= u32::from(b);
        c = (c >> 4) ^ CRC_NIBBLE[(c & 15) as usize];
        c = (c >> 4) ^ CRC_NIBBLE[(c & 15) as usize];
    }
    !c
}

/// Where words go: counted, written, or compared with a saved buffer.
trait Sink {
    fn word(&mut self, v: u32) -> Result<()>;
    fn f32(&mut self, v: f32) -> Result<()> {
        self.word(v.to_bits())
    }
    fn u64(&mut self, v: u64) -> Result<()> {
        self.word(v as u32)?;
        self.word((v >> 32) as u32)
    }
    fn size(&mut self, v: usize) -> Result<()> {
        self.word(u32::try_from(v).map_err(|_| Error::CapacityExceeded)?)
    }
    fn floats(&mut self, v: &[f32]) -> Result<()> {
        for &x in v {
            self.f32(x)?;
        }
        Ok(())
    }
    fn words(&mut self, v: &[u32]) -> Result<()> {
        for &x in v {
            self.word(x)?;
        }
        Ok(())
    }
    fn stream(&mut self, s: [u8; 16]) -> Result<()> {
        for c in s.chunks_exact(4) {
            let mut w = [0u8; 4];
            crate::math::copy_prefix(&mut w, c);
            self.word(u32::from_le_bytes(w))?;
        }
        Ok(())
    }
}

/// Counts words.
struct Count(usize);
impl Sink for Count {
    fn word(&mut self, _: u32) -> Result<()> {
        self.0 += 1;
        Ok(())
    }
}

/// Writes words into a buffer checked to be long enough.
struct Writer<'b> {
    buf: &'b mut [u8],
    pos: usize,
}
impl Sink for Writer<'_> {
    fn word(&mut self, v: u32) -> Result<()> {
        let d = self
            .buf
            .get_mut(self.pos..self.pos + 4)
            .ok_or(Error::BufferTooSmall)?;
        crate::math::copy_prefix(d, &v.to_le_bytes());
        self.pos += 4;
        Ok(())
    }
}

/// Reads words of a saved buffer.
#[derive(Clone, Copy)]
struct Reader<'b> {
    buf: &'b [u8],
    pos: usize,
}
impl Reader<'_> {
    fn next(&mut self) -> Result<u32> {
        let v = word_at(self.buf, self.pos)?;
        self.pos += 4;
        Ok(v)
    }
    fn f32(&mut self) -> Result<f32> {
        self.next().map(f32::from_bits)
    }
    fn stream(&mut self) -> Result<[u8; 16]> {
        let mut s = [0u8; 16];
        for c in s.chunks_exact_mut(4) {
            crate::math::copy_prefix(c, &self.next()?.to_le_bytes());
        }
        Ok(s)
    }
    /// Skips `n` finite floats.
    fn finite(&mut self, n: usize) -> Result<()> {
        for _ in 0..n {
            if !self.f32()?.is_finite() {
                return Err(Error::NonFinite);
            }
        }
        Ok(())
    }
}
/// Compares words with a saved buffer.
struct Match<'b>(Reader<'b>);
impl Sink for Match<'_> {
    fn word(&mut self, v: u32) -> Result<()> {
        if self.0.next()? == v {
            Ok(())
        } else {
            Err(Error::DimensionMismatch)
        }
    }
}

fn word_at(buf: &[u8], pos: usize) -> Result<u32> {
    match buf.get(pos..pos + 4) {
        Some(&[a, b, c, d]) => Ok(u32::from_le_bytes([a, b, c, d])),
        _ => Err(Error::BufferTooSmall),
    }
}

/// Every field of the configuration, in declaration order, then (version 4) the user model,
/// its particle count and the posterior's prior (version 3 has none of the three), then
/// (version 5) `model_queries`.
fn config_words(s: &mut impl Sink, c: &LearnerConfig, version: u32) -> Result<()> {
    s.word(c.method as u32)?;
    s.word(c.acquisition.code())?;
    s.word(match c.selective_pair {
        SelectivePair::WholeInformation => 0,
        SelectivePair::JointInformation => 1,
    })?;
    s.word(c.selective_cuts)?;
    let g = &c.segmentation;
    for e in g.criterion.epsilon {
        s.word(u32::from(e.is_some()))?;
        s.f32(e.unwrap_or(0.0))?;
    }
    s.f32(g.criterion.curvature_min_speed)?;
    s.size(g.min_length)?;
    s.size(g.max_segments.unwrap_or(0))?;
    s.word(match g.mode {
        PairMode::Joint => 0,
        PairMode::ThesisRule => 1,
    })?;
    s.f32(c.dt)?;
    let p = &c.posterior;
    s.size(p.dim)?;
    s.size(p.samples)?;
    s.size(p.evidence_capacity)?;
    s.f32(p.beta)?;
    s.f32(p.delta)?;
    s.word(match p.sampler {
        Sampler::Particles => 0,
        Sampler::Metropolis => 1,
    })?;
    s.f32(p.step)?;
    s.word(p.rejuvenation_steps)?;
    s.f32(p.rejuvenation_scale)?;
    s.word(p.burn_in)?;
    s.word(p.thinning)?;
    s.u64(c.seed)?;
    let y = &c.synthesis;
    s.words(&[y.intervals, y.horizon, y.starts, y.evaluations])?;
    s.word(y.objective.code())?;
    s.word(y.segments)?;
    s.words(&y.segment_ends)?;
    s.word(u32::from(y.optimize_start))?;
    s.floats(&y.start_lower.to_array())?;
    s.floats(&y.start_upper.to_array())?;
    s.floats(&y.control_lower.to_array())?;
    s.floats(&y.control_upper.to_array())?;
    s.u64(y.seed)?;
    let l = &y.lbfgs;
    s.words(&[
        l.max_iterations,
        l.max_evaluations,
        l.max_line_search_trials,
    ])?;
    s.floats(&[
        l.gradient_tolerance,
        l.value_tolerance,
        l.armijo,
        l.curvature,
    ])?;
    s.size(c.max_steps)?;
    s.size(c.max_candidates)?;
    if version == VERSION_3 {
        return Ok(());
    }
    s.word(c.model.code())?;
    s.size(c.model_samples)?;
    s.word(c.posterior.prior.code())?;
    if version == VERSION_4 {
        return Ok(());
    }
    s.word(u32::from(c.model_queries))
}

/// Floats of the grid posterior's saved parts for `n` stored answers.
fn grid_floats(cfg: &LearnerConfig, n: usize) -> usize {
    match cfg.grid_config() {
        Some(g) => n * (GAMMA_CELLS * g.dim + 1) + g.samples * (g.dim + 3),
        None => 0,
    }
}

/// Words of the open query for lengths `(n_a, n_b)`, `segments`, `kept` and the NPC flag.
fn query_words(cfg: &LearnerConfig, st: &LearnerState) -> usize {
    if !st.open {
        return 0;
    }
    let d = cfg.dim();
    let [a, b] = st.lengths;
    let (a, b) = (a as usize, b as usize);
    let npc = if st.npc { 4 * a } else { 0 };
    (a + b) * (6 + d) + npc + st.segments as usize + st.kept as usize * (1 + d)
}

impl<S: core::ops::DerefMut<Target = LearnerState>> Learner<'_, S> {
    fn emit(&self, s: &mut impl Sink, total_bytes: usize) -> Result<()> {
        let cfg = self.config();
        let mut n = Count(0);
        config_words(&mut n, cfg, VERSION)?;
        s.words(&[MAGIC, VERSION])?;
        s.size(total_bytes)?;
        s.size(n.0)?;
        config_words(s, cfg, VERSION)?;
        let p = self.posterior().state();
        s.size(p.evidence_len())?;
        s.word(p.updates())?;
        s.word(p.resamples())?;
        s.f32(p.acceptance())?;
        let w = p.pending_work();
        s.words(&[w.remaining, w.accepted, u32::from(w.correlated)])?;
        for r in p.stream_states() {
            s.stream(r)?;
        }
        let st = self.state();
        s.word(u32::from(st.open))?;
        // A closed query's bookkeeping is saved as zeros (it is not used).
        let q = |v: u32| if st.open { v } else { 0 };
        let [la, lb] = st.lengths;
        s.words(&[q(la), q(lb)])?;
        s.words(&[
            q(st.segments),
            q(st.kept),
            q(st.chosen),
            q(u32::from(st.npc)),
        ])?;
        s.words(&[st.answers, st.queries, st.folded, st.skipped])?;
        if let Some(g) = self.grid() {
            s.size(g.len())?;
            for r in g.state().stream_states() {
                s.stream(r)?;
            }
        }
        s.floats(self.posterior().arena())?;
        s.floats(self.fold_region())?;
        if let Some(g) = self.grid() {
            for r in g.saved() {
                s.floats(r)?;
            }
        }
        if st.open {
            for k in 0..2 {
                let t = self.trajectory(k).ok_or(Error::Empty)?;
                s.floats(t.states().as_flattened())?;
                s.floats(t.actions())?;
                s.floats(t.phi())?;
            }
            s.floats(self.npc())?;
            s.words(self.segment_ends())?;
            s.words(self.kept_indices())?;
            s.floats(self.kept_psis())?;
        }
        Ok(())
    }

    /// Bytes [`Learner::save`] writes for the current state (it grows with an open query:
    /// at most [`LearnerConfig::max_save_len`]).
    pub fn save_len(&self) -> usize {
        let mut c = Count(0);
        match self.emit(&mut c, 0) {
            Ok(()) => 4 * (c.0 + 1),
            Err(_) => 0,
        }
    }

    /// Writes the whole state (module documentation) into `out`; returns the bytes written
    /// ([`Learner::save_len`]). The learner is not changed.
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `out` is shorter than [`Learner::save_len`] (nothing is
    /// written then).
    pub fn save(&self, out: &mut [u8]) -> Result<usize> {
        let len = self.save_len();
        if len == 0 {
            return Err(Error::CapacityExceeded);
        }
        let buf = out.get_mut(..len).ok_or(Error::BufferTooSmall)?;
        let mut w = Writer { buf, pos: 0 };
        self.emit(&mut w, len)?;
        let (body, tail) = buf
            .split_at_mut_checked(len - 4)
            .ok_or(Error::BufferTooSmall)?;
        crate::math::copy_prefix(tail, &crc32(body).to_le_bytes());
        Ok(len)
    }

    /// Restores a state saved by [`Learner::save`] from a learner with the same
    /// configuration: afterwards this learner continues exactly as the saved one would (same
    /// next query, same bits), on any target.
    ///
    /// # Errors
    /// Everything is checked before anything changes (the learner is then bit-identical):
    /// [`Error::BufferTooSmall`] (shorter than a header); [`Error::InvalidArgument`] (wrong
    /// magic or version, CRC mismatch, inconsistent counts); [`Error::DimensionMismatch`]
    /// (the length is not the one recorded, or the configuration differs from this
    /// learner's); [`Error::NonFinite`] (a non-finite sample, weight or trajectory value);
    /// [`Error::CapacityExceeded`] (counts above the configuration's capacities).
    pub fn restore(&mut self, buf: &[u8]) -> Result<()> {
        let cfg = *self.config();
        if buf.len() < 4 * (HEADER_WORDS + 1) {
            return Err(Error::BufferTooSmall);
        }
        let version = word_at(buf, 4)?;
        let v3 = version == VERSION_3
            && cfg.model == UserModel::Summing
            && cfg.posterior.prior == Prior::UnitBall;
        if word_at(buf, 0)? != MAGIC || !(version == VERSION || version == VERSION_4 || v3) {
            return Err(Error::InvalidArgument);
        }
        if word_at(buf, 8)? as usize != buf.len() || buf.len() % 4 != 0 {
            return Err(Error::DimensionMismatch);
        }
        let (body, tail) = buf
            .split_at_checked(buf.len() - 4)
            .ok_or(Error::BufferTooSmall)?;
        if crc32(body).to_le_bytes() != tail {
            return Err(Error::InvalidArgument);
        }
        let mut n = Count(0);
        config_words(&mut n, &cfg, version)?;
        if word_at(buf, 12)? as usize != n.0 {
            return Err(Error::DimensionMismatch);
        }
        let mut m = Match(Reader {
            buf: body,
            pos: 4 * HEADER_WORDS,
        });
        config_words(&mut m, &cfg, version)?;
        let mut r = m.0;
        let evidence = r.next()? as usize;
        let (updates, resamples, acceptance) = (r.next()?, r.next()?, r.f32()?);
        let (remaining, accepted) = (r.next()?, r.next()?);
        let correlated = match r.next()? {
            0 => false,
            1 => true,
            _ => return Err(Error::InvalidArgument),
        };
        let work = PendingWork::new(remaining, accepted, correlated);
        let streams = [r.stream()?, r.stream()?, r.stream()?];
        let posterior = PosteriorState::from_parts(
            cfg.posterior,
            evidence,
            updates,
            resamples,
            acceptance,
            work,
            streams,
        )?;
        let open = match r.next()? {
            0 => false,
            1 => true,
            _ => return Err(Error::InvalidArgument),
        };
        let lengths = [r.next()?, r.next()?];
        let (segments, kept, chosen) = (r.next()?, r.next()?, r.next()?);
        let npc = match r.next()? {
            0 => false,
            1 => true,
            _ => return Err(Error::InvalidArgument),
        };
        let (answers, queries, folded) = (r.next()?, r.next()?, r.next()?);
        let skipped = r.next()?;
        let grid = match cfg.grid_config() {
            Some(g) => {
                let len = r.next()? as usize;
                let streams = [r.stream()?, r.stream()?];
                Some(GridState::from_parts(g, len, streams)?)
            }
            None => None,
        };
        let grid_len = grid.as_ref().map_or(0, |g| g.len());
        let state = LearnerState {
            cfg,
            posterior,
            open,
            lengths: if open { lengths } else { [0; 2] },
            segments,
            kept,
            chosen,
            npc,
            answers,
            queries,
            folded,
            skipped,
            grid,
        };
        if !open && (lengths != [0; 2] || segments != 0 || kept != 0 || chosen != 0 || npc) {
            // A closed query is saved with zero counts.
            return Err(Error::InvalidArgument);
        }
        state.check_query()?;
        let arena_at = r;
        let pf = cfg.posterior.floats_needed();
        r.finite(pf)?;
        let query_at = r;
        let d = cfg.dim();
        r.finite(d * d + d)?;
        let grid_at = r;
        r.finite(grid_floats(&cfg, grid_len))?;
        if let Some(g) = cfg.grid_config() {
            // The grid's particle weights: non-negative with a positive sum (its read-outs
            // and answers need them so).
            let mut w = grid_at;
            w.finite(grid_len * (GAMMA_CELLS * g.dim + 1) + g.samples * (g.dim + 2))?;
            let mut total = 0.0f32;
            for _ in 0..g.samples {
                let v = w.f32()?;
                if v < 0.0 {
                    return Err(Error::InvalidArgument);
                }
                total += v;
            }
            if !(total > 0.0 && total.is_finite()) {
                return Err(Error::InvalidArgument);
            }
        }
        let qw = query_words(&cfg, &state);
        if body.len() != r.pos + 4 * qw {
            return Err(Error::DimensionMismatch);
        }
        if open {
            let [a, b] = lengths;
            let floats = (a as usize + b as usize) * (6 + d) + if npc { 4 * a as usize } else { 0 };
            r.finite(floats)?;
            let mut prev = 0u32;
            for _ in 0..segments {
                let e = r.next()?;
                if e <= prev || e > a.min(b) {
                    return Err(Error::InvalidArgument);
                }
                prev = e;
            }
            let mut last = None;
            for _ in 0..kept {
                let k = r.next()?;
                if k >= segments || last.is_some_and(|l| k <= l) {
                    return Err(Error::InvalidArgument);
                }
                last = Some(k);
            }
            r.finite(kept as usize * d)?;
        }
        // Validated: now write.
        let mut a = arena_at;
        self.restore_parts(state, |_| a.f32().unwrap_or(0.0), QueryReader(query_at))
    }
}

impl LearnerState {
    /// Checks the open query's bookkeeping against the configuration.
    pub(crate) fn check_query(&self) -> Result<()> {
        let s = self.cfg.max_steps as u32;
        let q = MAX_QUERY_SEGMENTS as u32;
        if self.lengths.iter().any(|&n| n > s) || self.segments > q {
            return Err(Error::CapacityExceeded);
        }
        let selective = self.cfg.method == Method::Selective;
        let ok = self.kept <= self.segments
            && (self.chosen == 0 || selective && self.chosen < self.kept)
            && (!self.open || self.lengths.iter().all(|&n| n > 0) && self.segments > 0)
            && (!self.npc
                || self
                    .lengths
                    .iter()
                    .all(|&n| Some(&n) == self.lengths.first()))
            && self.posterior.config() == &self.cfg.posterior;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }
}

/// Reads the open query's regions from a validated buffer (used by [`Learner::restore`]).
pub(crate) struct QueryReader<'b>(Reader<'b>);

impl SavedWords for QueryReader<'_> {
    /// The next float (0 past the end; the buffer was validated).
    fn f32(&mut self) -> f32 {
        self.0.f32().unwrap_or(0.0)
    }
    /// The next word.
    fn word(&mut self) -> u32 {
        self.0.next().unwrap_or(0)
    }
}

impl LearnerConfig {
    /// Largest number of bytes [`Learner::save`] writes for this configuration (with an open
    /// query of two `max_steps`-step trajectories, their NPC and 64 kept segments).
    pub fn max_save_len(&self) -> usize {
        let mut n = Count(0);
        if config_words(&mut n, self, VERSION).is_err() {
            return 0;
        }
        let (s, d) = (self.max_steps, self.dim());
        let grid = match self.grid_config() {
            Some(_) => 9 + grid_floats(self, self.posterior.evidence_capacity),
            None => 0,
        };
        let words = HEADER_WORDS
            + n.0
            + 7
            + 12
            + 12
            + self.posterior.floats_needed()
            + self.dim() * (self.dim() + 1)
            + grid
            + 2 * s * (6 + d)
            + 4 * s
            + MAX_QUERY_SEGMENTS * (2 + d)
            + 1;
        4 * words
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::TrajectoryView;
    use crate::learn::Ask;
    use crate::query::Acquisition;
    use crate::reward::{Answer, PosteriorConfig};
    use crate::rng::{Rng, StreamId};
    use crate::segment::{Attribute, Criterion, SegmentConfig};
    use std::vec;
    use std::vec::Vec;

    const D: usize = 3;
    const W: [f32; D] = [0.6, -0.5, 0.3];

    /// The bitwise definition (8 shift steps per byte), against which the table is checked.
    fn crc32_bitwise(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = (c >> 1) ^ (0xEDB8_8320 & (c & 1).wrapping_neg());
            }
        }
        !c
    }

    #[test]
    fn crc32_table_equals_the_bitwise_definition() {
        let mut r = Rng::from_seed(8);
        for n in 0..300 {
            let b: Vec<u8> = (0..n).map(|_| r.next_u32() as u8).collect();
            assert_eq!(crc32(&b), crc32_bitwise(&b));
        }
    }

    #[test]
    fn crc32_known_vectors() {
        assert_eq!(crc32(b""), 0);
        assert_eq!(crc32(b"a"), 0xE8B7_BE43);
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(
            crc32(b"The quick brown fox jumps over the lazy dog"),
            0x414F_A339
        );
    }

    fn config(method: Method, acquisition: Acquisition) -> LearnerConfig {
        let seg = SegmentConfig {
            criterion: Criterion::none().with(Attribute::Heading, 0.05),
            min_length: 3,
            max_segments: Some(6),
            mode: PairMode::Joint,
        };
        let mut c = LearnerConfig::experiment(method, seg, 0.1, D);
        c.acquisition = acquisition;
        c.posterior = PosteriorConfig::particles(D, 64, 200);
        c.synthesis.horizon = 0;
        c.max_steps = 24;
        c.max_candidates = 5;
        c.seed = 3;
        c
    }

    type Traj = (Vec<[f32; 4]>, Vec<f32>, Vec<f32>);

    /// Candidate set `i`: 5 trajectories of 20 steps with random headings and features.
    fn candidates(i: u64) -> Vec<Traj> {
        let mut r = Rng::stream(i, StreamId::USER_DEFINED);
        (0..5)
            .map(|_| {
                let (mut s, mut u, mut f) = (vec![], vec![], vec![]);
                let turn = r.uniform_in(-0.3, 0.3);
                for t in 0..20 {
                    let h = if (5..12).contains(&t) { turn } else { 0.0 };
                    s.push([t as f32, 0.0, h, 8.0]);
                    u.extend([0.0, 0.1]);
                    f.extend((0..D).map(|_| r.uniform_in(-0.5, 0.5)));
                }
                (s, u, f)
            })
            .collect()
    }

    fn views(c: &[Traj]) -> Vec<TrajectoryView<'_>> {
        c.iter()
            .map(|t| TrajectoryView::from_features(&t.0, &t.1, &t.2, D).unwrap())
            .collect()
    }

    /// A deterministic user: the sign of `w·ψ`.
    fn answers(l: &Learner<'_>) -> Vec<Answer> {
        (0..l.questions())
            .map(|i| {
                let q = l.question(i).unwrap();
                let z: f32 = q.psi.iter().zip(W).map(|(a, b)| a * b).sum();
                if z >= 0.0 {
                    Answer::PreferA
                } else {
                    Answer::PreferB
                }
            })
            .collect()
    }

    struct Mem(Vec<[f32; 4]>, Vec<u32>);
    fn mem(c: &LearnerConfig) -> Mem {
        Mem(
            vec![[0.0; 4]; c.rows_needed()],
            vec![0; Learner::words_for(c)],
        )
    }

    fn save(l: &Learner<'_>) -> Vec<u8> {
        let mut b = vec![0u8; l.config().max_save_len()];
        let n = l.save(&mut b).unwrap();
        assert_eq!(n, l.save_len());
        b.truncate(n);
        b
    }

    /// Runs queries `from..40` on `l` (step 2q opens query q, step 2q+1 answers it), starting
    /// at half-step `from_step`; returns the saves after every half-step. With a `budget`
    /// the answers are deferred and `budget` rejuvenation moves run after each.
    fn run(l: &mut Learner<'_>, from_step: usize, budget: Option<u32>) -> Vec<Vec<u8>> {
        let mut out = vec![];
        for step in from_step..80 {
            if step % 2 == 0 {
                let c = candidates(step as u64 / 2);
                l.next_query_from_candidates(&views(&c)).unwrap();
            } else {
                let a = answers(l);
                match budget {
                    None => l.answer(&a).unwrap(),
                    Some(b) => {
                        l.answer_deferred(&a).unwrap();
                        l.work(b).unwrap();
                    }
                }
            }
            out.push(save(l));
        }
        out
    }

    #[test]
    fn save_at_every_step_restore_in_fresh_memory_continue_identically() {
        let s = UserModel::Summing;
        for (method, acq, capacity, budget, model) in [
            (Method::Every, Acquisition::InformationGain, 200, None, s),
            (Method::Selective, Acquisition::Random, 200, None, s),
            (Method::Whole, Acquisition::VolumeRemoval, 200, None, s),
            // Past the capacity: old answers are folded (and saved) along the way.
            (Method::Every, Acquisition::InformationGain, 24, None, s),
            // Deferred rejuvenation in slices of 150 of the R·M = 640 moves: saved and
            // restored while moves are pending, folding included.
            (
                Method::Every,
                Acquisition::InformationGain,
                24,
                Some(150),
                s,
            ),
            // The grid user models (issue 17): their posterior saved and restored too.
            (
                Method::Every,
                Acquisition::InformationGain,
                400,
                None,
                UserModel::GammaBeta,
            ),
            (
                Method::Selective,
                Acquisition::InformationGain,
                200,
                None,
                UserModel::Gamma,
            ),
            (
                Method::Whole,
                Acquisition::VolumeRemoval,
                200,
                None,
                UserModel::Beta,
            ),
            (
                Method::Whole,
                Acquisition::InformationGain,
                200,
                None,
                UserModel::KnownGamma(crate::reward::misspecified::GammaCell::G099),
            ),
        ] {
            let mut c = config(method, acq);
            c.posterior.evidence_capacity = capacity;
            c.model = model;
            c.model_samples = match model {
                UserModel::Beta | UserModel::KnownGamma(_) => 48,
                _ => 0,
            };
            let mut m = mem(&c);
            let mut l = Learner::new(c, &mut m.0, &mut m.1).unwrap();
            let saves = run(&mut l, 0, budget);
            let mut cw = Count(0);
            config_words(&mut cw, &c, VERSION).unwrap();
            let at = 4 * (HEADER_WORDS + cw.0 + 4);
            let pending = saves.iter().filter(|s| s[at..at + 4] != [0; 4]).count();
            assert_eq!(pending > 0, budget.is_some(), "saved with moves pending");
            assert!(
                l.posterior().state().resamples() > 0,
                "resampling exercised"
            );
            assert!(l.answers() >= 40);
            assert_eq!(l.state().folded() > 0, capacity < 40, "folding exercised");
            for (i, s) in saves.iter().enumerate() {
                // Fresh memory, a different seed (restore overwrites everything but the
                // configuration, which must match: use the same).
                let mut m2 = mem(&c);
                let mut l2 = Learner::new(c, &mut m2.0, &mut m2.1).unwrap();
                l2.restore(s).unwrap();
                assert_eq!(
                    &save(&l2),
                    s,
                    "{method:?} step {i}: restored state saves the same"
                );
                let rest = run(&mut l2, i + 1, budget);
                assert_eq!(
                    rest[..],
                    saves[i + 1..],
                    "{method:?}: continuation after step {i}"
                );
                assert_eq!(l2.posterior().samples(), l.posterior().samples());
                let grid = |l: &Learner<'_>| l.grid().map(|g| g.samples().to_vec());
                assert_eq!(grid(&l2), grid(&l));
            }
            if let Some(g) = l.grid() {
                assert_eq!(g.len() as u32, l.answers(), "every answer reached the grid");
                assert!(g.samples() != l.posterior().samples());
            }
        }
    }

    /// `v5` (a version-5 save of a learner of configuration `c`) rewritten as version
    /// `version` by dropping the last `drop` configuration words, with its header and CRC
    /// fixed.
    fn downgrade(v5: &[u8], c: &LearnerConfig, drop: usize, version: u32) -> Vec<u8> {
        let mut cw = Count(0);
        config_words(&mut cw, c, VERSION).unwrap();
        let end = 4 * (HEADER_WORDS + cw.0);
        let mut old = [&v5[..end - 4 * drop], &v5[end..v5.len() - 4]].concat();
        let n = old.len() + 4;
        old[4..8].copy_from_slice(&version.to_le_bytes());
        old[8..12].copy_from_slice(&(n as u32).to_le_bytes());
        old[12..16].copy_from_slice(&((cw.0 - drop) as u32).to_le_bytes());
        let crc = crc32(&old);
        old.extend(crc.to_le_bytes());
        old
    }

    /// A version-3 buffer (the layout without the model, prior and `model_queries` words)
    /// restores into a summing-model learner as its version-5 save does; a grid-model
    /// learner refuses it.
    #[test]
    fn version_3_buffers_restore_with_the_summing_model() {
        let c = config(Method::Every, Acquisition::InformationGain);
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.0, &mut m.1).unwrap();
        let saves = run(&mut l, 0, None);
        let v5 = &saves[21];
        let v3 = downgrade(v5, &c, 4, 3);
        let mut m2 = mem(&c);
        let mut t = Learner::new(c, &mut m2.0, &mut m2.1).unwrap();
        t.restore(&v3).unwrap();
        assert_eq!(&save(&t), v5);
        let mut g = c;
        g.model = UserModel::Gamma;
        let mut m3 = mem(&g);
        let mut t = Learner::new(g, &mut m3.0, &mut m3.1).unwrap();
        let before = save(&t);
        assert_eq!(t.restore(&v3), Err(Error::InvalidArgument));
        assert_eq!(save(&t), before);
        // A unit-sphere learner (issue 20) refuses it too: version 3 knew only the ball, and
        // its own saves differ from the ball learner's in the prior word.
        let mut p = c;
        p.posterior.prior = Prior::UnitSphere;
        let mut m4 = mem(&p);
        let mut t = Learner::new(p, &mut m4.0, &mut m4.1).unwrap();
        let before = save(&t);
        assert_eq!(t.restore(&v3), Err(Error::InvalidArgument));
        assert_ne!(t.restore(v5), Ok(()));
        assert_eq!(save(&t), before);
    }

    /// A version-4 buffer (no `model_queries` word) restores into a learner of the same
    /// configuration with either `model_queries`, summing and grid models alike: the state
    /// is the version-5 save's, bit for bit; a version-5 buffer needs the same
    /// `model_queries`.
    #[test]
    fn version_4_buffers_restore_with_either_query_model() {
        for model in [UserModel::Summing, UserModel::Gamma] {
            let mut c = config(Method::Selective, Acquisition::InformationGain);
            c.model = model;
            c.model_samples = 48;
            c.model_queries = false;
            let mut m = mem(&c);
            let mut l = Learner::new(c, &mut m.0, &mut m.1).unwrap();
            let saves = run(&mut l, 0, None);
            let v5 = &saves[13];
            let v4 = downgrade(v5, &c, 1, 4);
            for queries in [false, true] {
                let d = LearnerConfig {
                    model_queries: queries,
                    ..c
                };
                let mut m2 = mem(&d);
                let mut t = Learner::new(d, &mut m2.0, &mut m2.1).unwrap();
                t.restore(&v4).unwrap();
                let again = save(&t);
                // The same state; only the configuration word differs.
                assert_eq!(again.len(), v5.len());
                let diff = again.iter().zip(v5.iter()).filter(|(a, b)| a != b).count();
                if queries {
                    assert!(diff > 0);
                    let before = save(&t);
                    assert_eq!(t.restore(v5), Err(Error::DimensionMismatch));
                    assert_eq!(save(&t), before);
                } else {
                    assert_eq!(&again, v5);
                }
            }
        }
    }

    /// A buffer whose grid particle weights are finite but negative, or all zero (CRC
    /// recomputed, found by fuzz target `ffi_learner_restore`), is refused and the learner
    /// is unchanged: its read-outs would fail after such a restore.
    #[test]
    fn grid_weights_must_be_non_negative_with_a_positive_sum() {
        let mut c = config(Method::Whole, Acquisition::InformationGain);
        c.model = UserModel::Beta;
        c.model_samples = 16;
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.0, &mut m.1).unwrap();
        let good = run(&mut l, 0, None).swap_remove(5);
        // The grid's weights: the last `M_g` floats of its region, right before the CRC (no
        // query is open after an answer).
        let end = good.len() - 4;
        for bad in [-0.5f32, 0.0] {
            let mut buf = good.clone();
            for k in 0..16 {
                let at = end - 4 * (16 - k);
                let v = if bad == 0.0 || k == 3 {
                    bad
                } else {
                    f32::from_le_bytes(buf[at..at + 4].try_into().unwrap())
                };
                buf[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
            let crc = crc32(&buf[..end]);
            buf[end..].copy_from_slice(&crc.to_le_bytes());
            let mut m2 = mem(&c);
            let mut t = Learner::new(c, &mut m2.0, &mut m2.1).unwrap();
            let before = save(&t);
            assert_eq!(t.restore(&buf), Err(Error::InvalidArgument), "weight {bad}");
            assert_eq!(save(&t), before);
            t.restore(&good).unwrap();
        }
    }

    #[test]
    fn skipped_queries_are_saved_and_restored() {
        let c = config(Method::Every, Acquisition::InformationGain);
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.0, &mut m.1).unwrap();
        let cand = candidates(5);
        for _ in 0..3 {
            l.next_query_from_candidates(&views(&cand)).unwrap();
            l.skip().unwrap();
        }
        let buf = save(&l);
        let mut m2 = mem(&c);
        let mut t = Learner::new(c, &mut m2.0, &mut m2.1).unwrap();
        t.restore(&buf).unwrap();
        assert_eq!((t.skipped(), t.answers()), (3, 0));
        assert_eq!(save(&t), buf);
    }

    #[test]
    fn corrupt_truncated_wrong_version_and_wrong_size_buffers_change_nothing() {
        let c = config(Method::Every, Acquisition::InformationGain);
        let mut m = mem(&c);
        let mut l = Learner::new(c, &mut m.0, &mut m.1).unwrap();
        let saves = run(&mut l, 0, None);
        let good = &saves[20]; // an open query
                               // The target: another learner in some other state.
        let mut m2 = mem(&c);
        let mut t = Learner::new(c, &mut m2.0, &mut m2.1).unwrap();
        let cand = candidates(99);
        t.next_query_from_candidates(&views(&cand)).unwrap();
        assert_eq!(t.ask(), Some(Ask::Every));
        let before = save(&t);
        let state = t.state().clone();
        let mut check = |buf: &[u8], want: Option<Error>| {
            let r = t.restore(buf);
            assert!(r.is_err(), "accepted a bad buffer");
            if let Some(e) = want {
                assert_eq!(r, Err(e));
            }
            assert_eq!(t.state(), &state);
            assert_eq!(save(&t), before, "learner changed by a failed restore");
        };
        // Every single-bit flip at a spread of positions is caught (CRC or header checks).
        for pos in (0..good.len()).step_by(7) {
            let mut b = good.clone();
            b[pos] ^= 1 << (pos % 8);
            check(&b, None);
        }
        // Truncated, extended.
        check(&good[..good.len() - 4], None);
        check(&good[..10], Some(Error::BufferTooSmall));
        let mut long = good.clone();
        long.extend([0u8; 4]);
        check(&long, Some(Error::DimensionMismatch));
        // Wrong version (the previous one, 1) with a valid CRC.
        let mut v = good.clone();
        v[4..8].copy_from_slice(&(VERSION + 1).to_le_bytes());
        let n = v.len();
        let crc = crc32(&v[..n - 4]);
        v[n - 4..].copy_from_slice(&crc.to_le_bytes());
        check(&v, Some(Error::InvalidArgument));
        // Saved by a learner of another configuration (more samples).
        let mut c3 = c;
        c3.posterior.samples = 80;
        let mut m3 = mem(&c3);
        let l3 = Learner::new(c3, &mut m3.0, &mut m3.1).unwrap();
        check(&save(&l3), Some(Error::DimensionMismatch));
        // A NaN sample with a valid CRC.
        let mut nan = good.clone();
        let mut cw = Count(0);
        config_words(&mut cw, &c, VERSION).unwrap();
        let at = 4 * (HEADER_WORDS + cw.0 + 19 + 12);
        nan[at..at + 4].copy_from_slice(&f32::NAN.to_bits().to_le_bytes());
        let crc = crc32(&nan[..n - 4]);
        nan[n - 4..].copy_from_slice(&crc.to_le_bytes());
        check(&nan, Some(Error::NonFinite));
        // Pending rejuvenation beyond one resampling's R·M moves, or a bad proposal flag.
        for (word, value) in [(4, c.posterior.moves_per_resampling() + 1), (6, 2)] {
            let mut bad = good.clone();
            let at = 4 * (HEADER_WORDS + cw.0 + word);
            bad[at..at + 4].copy_from_slice(&value.to_le_bytes());
            let crc = crc32(&bad[..n - 4]);
            bad[n - 4..].copy_from_slice(&crc.to_le_bytes());
            check(&bad, Some(Error::InvalidArgument));
        }
        // And the good buffer restores.
        t.restore(good).unwrap();
        assert_eq!(&save(&t), good);
    }
}

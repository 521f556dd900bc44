//! The question loop of the thesis (chapter 6) for a person: one [`Learner`] with the C
//! API's default configuration (`consim_learner_config_default`), queries synthesised from
//! the scenario's start (section 5.4), answered through the page.
//!
//! **Same queries as the C API**: the learner's configuration is the one
//! `consim_learner_config_default(method, scenario)` writes, with `seed` the learner's seed
//! and `posterior.delta` the "about equal" margin. Query `q` (1, 2, ...) resets the world
//! with the `q`-th `u32` of `Rng::stream(seed, StreamId::USER_DEFINED)` (`world_seed`) and
//! synthesises with seed `world_seed·3 + method id`, as the experiment runner does
//! (`core/examples/experiment/active.rs`). A query whose segments all have `ψ = 0` has no
//! question: it is closed by the empty answer and the next one opened (the same on replay).
//!
//! Every change is made on a copy ([`Machine`]) that replaces the live one only after the
//! journal has the answer on disk ([`crate::journal`]), so a failed call changes nothing.

use consim_core::features::FEATURES;
use consim_core::learn::{Ask, Learner, LearnerConfig, LearnerState, Method, SelectivePair};
use consim_core::query::{Acquisition, SynthesisConfig};
use consim_core::reward::{Answer, PosteriorConfig};
use consim_core::rng::{Rng, StreamId};
use consim_core::scenario::Scenario;
use consim_core::segment::{Attribute, Criterion, PairMode, SegmentConfig};
use consim_core::sim::World;

/// Horizon of a synthesised query (steps): the C default's.
pub const HORIZON: u32 = 148;
/// Queries skipped in a row (every `ψ_k = 0`) before the session gives up.
pub const MAX_SKIPS: usize = 64;

/// What the person chose on the command line; the journal's first line records it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The driving scenario (thesis figures 3.1–3.6).
    pub scenario: Scenario,
    /// Whole, every segment, selective (chapter 6).
    pub method: Method,
    /// The learner's seed (posterior and queries).
    pub seed: u64,
    /// Margin δ of "about equal" answers (0: strict answers only, as in the thesis).
    pub delta: f32,
}

/// The learner configuration of `s`: `consim_learner_config_default(method, scenario)`
/// with the seed and δ of `s`.
pub fn learner_config(s: &Settings) -> LearnerConfig {
    let sc = s.scenario.config();
    let criterion = Criterion::none()
        .with(Attribute::Speed, 1.0)
        .with(Attribute::Heading, 0.1);
    let segmentation = SegmentConfig {
        criterion,
        min_length: 10,
        max_segments: Some(8),
        mode: PairMode::Joint,
    };
    let mut cfg = LearnerConfig::experiment(s.method, segmentation, sc.vehicle.dt, FEATURES);
    cfg.acquisition = Acquisition::InformationGain;
    cfg.selective_pair = SelectivePair::JointInformation;
    cfg.synthesis = SynthesisConfig {
        horizon: HORIZON,
        ..SynthesisConfig::for_vehicle(&sc.vehicle)
    };
    cfg.posterior = PosteriorConfig {
        delta: s.delta,
        ..cfg.posterior
    };
    cfg.seed = s.seed;
    cfg
}

/// The learner and everything that decides the next query; cloned for each change.
#[derive(Clone)]
pub struct Machine {
    state: LearnerState,
    rows: Vec<[f32; 4]>,
    words: Vec<u32>,
    world: World,
    seeds: Rng,
    /// Id of the open query (queries opened so far).
    query: u64,
}

/// One segment of the open query's pair: its index, steps `[start, end)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Span {
    /// Index into the segment ends.
    pub index: usize,
    /// First step.
    pub start: usize,
    /// One past the last step.
    pub end: usize,
}

/// The open query as the page and the journal see it.
#[derive(Clone, Debug, PartialEq)]
pub struct Query {
    /// Id (1-based count of queries opened).
    pub id: u64,
    /// What is asked.
    pub ask: Ask,
    /// Post-step states `[x, y, θ, v]` of A and B.
    pub a: Vec<f32>,
    /// Of B.
    pub b: Vec<f32>,
    /// NPC states, `4n`.
    pub npc: Vec<f32>,
    /// All segments of the pair's segmentation.
    pub segments: Vec<Span>,
    /// The questions: their segment and `ψ`.
    pub questions: Vec<(Span, Vec<f32>)>,
    /// Expected information of the answers (nats).
    pub information: f32,
    /// FNV-1a of the bits of A, B and the segment ends (identifies the query in the journal).
    pub fingerprint: u64,
}

/// Posterior read-outs after some answers.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Answers so far (a K-segment answer counts K).
    pub answers: u32,
    /// E[w].
    pub mean: Vec<f32>,
    /// Covariance, row-major `d × d`.
    pub covariance: Vec<f32>,
}

/// FNV-1a 64 over the little-endian bytes of `words`.
pub fn fnv1a(words: impl IntoIterator<Item = u32>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for w in words {
        for b in w.to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

fn err(e: consim_core::Error) -> String {
    format!("learner: {e:?}")
}

impl Machine {
    /// A new learner for `s` with its first query open.
    ///
    /// # Errors
    /// A message if the configuration is refused (e.g. a bad δ) or the synthesis fails.
    pub fn new(s: &Settings) -> Result<Machine, String> {
        let cfg = learner_config(s);
        let mut rows = vec![[0.0f32; 4]; cfg.rows_needed()];
        let mut words = vec![0u32; Learner::words_for(&cfg)];
        let state = Learner::new(cfg, &mut rows, &mut words)
            .map_err(err)?
            .into_state();
        let world = World::new(&s.scenario.config()).map_err(err)?;
        let mut m = Machine {
            state,
            rows,
            words,
            world,
            seeds: Rng::stream(s.seed, StreamId::USER_DEFINED),
            query: 0,
        };
        m.open_next()?;
        Ok(m)
    }

    fn with<R>(
        &mut self,
        f: impl FnOnce(&mut Learner<'_>, &mut World, &mut Rng) -> Result<R, String>,
    ) -> Result<R, String> {
        let mut l =
            Learner::attach(self.state.clone(), &mut self.rows, &mut self.words).map_err(err)?;
        let r = f(&mut l, &mut self.world, &mut self.seeds);
        self.state = l.into_state();
        r
    }

    /// Opens the next query, closing (and skipping) queries without a question.
    fn open_next(&mut self) -> Result<(), String> {
        let method = self.state.config().method as u64;
        let mut opened = 0u64;
        let r = self.with(|l, world, seeds| {
            for _ in 0..MAX_SKIPS {
                let world_seed = u64::from(seeds.next_u32());
                world.reset(world_seed);
                l.next_query_synthesized(world, world_seed * 3 + method)
                    .map_err(err)?;
                opened += 1;
                if l.questions() > 0 {
                    return Ok(());
                }
                l.answer(&[]).map_err(err)?;
            }
            Err(format!("{MAX_SKIPS} queries in a row without a question"))
        });
        self.query += opened;
        r
    }

    /// The open query.
    ///
    /// # Errors
    /// A message if no query is open (a broken learner).
    pub fn query(&mut self) -> Result<Query, String> {
        let id = self.query;
        self.with(|l, _, _| {
            let ask = l.ask().ok_or("no open query")?;
            let traj = |k| {
                l.trajectory(k)
                    .map(|t| t.states().as_flattened().to_vec())
                    .ok_or("no trajectory")
            };
            let (a, b) = (traj(0)?, traj(1)?);
            let ends = l.segment_ends().to_vec();
            let span = |index: usize| Span {
                index,
                start: if index == 0 {
                    0
                } else {
                    ends.get(index - 1).copied().unwrap_or(0) as usize
                },
                end: ends.get(index).copied().unwrap_or(0) as usize,
            };
            let segments = (0..ends.len()).map(span).collect();
            let mut questions = Vec::with_capacity(l.questions());
            for i in 0..l.questions() {
                let q = l.question(i).ok_or("no question")?;
                let s = l.question_segment(i).ok_or("no question segment")?;
                questions.push((span(s), q.psi.to_vec()));
            }
            let fingerprint = fnv1a(
                a.iter()
                    .chain(&b)
                    .map(|v| v.to_bits())
                    .chain(ends.iter().copied()),
            );
            Ok(Query {
                id,
                ask,
                a,
                b,
                npc: l.npc().to_vec(),
                segments,
                questions,
                information: l.information().map_err(err)?,
                fingerprint,
            })
        })
    }

    /// The posterior's read-outs.
    ///
    /// # Errors
    /// A message if the learner refuses (never for a valid state).
    pub fn estimate(&mut self) -> Result<Estimate, String> {
        self.with(|l, _, _| {
            let d = l.config().dim();
            let mut mean = vec![0.0; d];
            let mut covariance = vec![0.0; d * d];
            l.mean(&mut mean).map_err(err)?;
            l.covariance(&mut covariance).map_err(err)?;
            Ok(Estimate {
                answers: l.answers(),
                mean,
                covariance,
            })
        })
    }

    /// Id of the open query.
    pub fn query_id(&self) -> u64 {
        self.query
    }

    /// Whether "about equal" answers are accepted (δ > 0).
    pub fn about_equal(&self) -> bool {
        self.state.config().posterior.delta > 0.0
    }

    /// A copy with `answers` applied to the open query and the next query open; `self` is
    /// unchanged.
    ///
    /// # Errors
    /// A message for a wrong number of answers, "about equal" without δ, or an update the
    /// learner refuses.
    pub fn answered(&self, answers: &[Answer]) -> Result<Machine, String> {
        let mut next = self.clone();
        next.with(|l, _, _| {
            let k = l.questions();
            if answers.len() != k {
                return Err(format!("{} answers given, {k} expected", answers.len()));
            }
            l.answer(answers).map_err(err)
        })?;
        next.open_next()?;
        Ok(next)
    }

    /// Checks that a recorded answer to query `id` with `fingerprint` answers the open query.
    ///
    /// # Errors
    /// A message naming what differs.
    pub fn check_recorded(&mut self, id: u64, fingerprint: u64) -> Result<(), String> {
        let q = self.query()?;
        if id != q.id {
            return Err(format!("answers query {id}, the learner asks {}", q.id));
        }
        if fingerprint != q.fingerprint {
            return Err(format!(
                "query {} differs from the one the learner asks (fingerprint {fingerprint:016x}, expected {:016x})",
                q.id, q.fingerprint
            ));
        }
        Ok(())
    }
}

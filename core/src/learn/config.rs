//! Configuration of a [`super::Learner`]: the thesis' method (chapter 6: whole, every
//! segment, selective), the acquisition (section 5.4), the segmentation (section 5.7), the
//! posterior (section 5.3) and the query synthesis (section 5.4), plus the capacities that
//! fix the learner's footprint.

use crate::query::{Acquisition, SynthesisConfig, SynthesisWork};
use crate::reward::misspecified::{GridConfig, UserModel};
use crate::reward::PosteriorConfig;
use crate::segment::{work_len, SegmentConfig};
use crate::{Error, Result};

/// Largest number of segments of one query the learner keeps (its [`crate::segment`]
/// capacity and the limit of [`crate::query::best_segment`]).
pub const MAX_QUERY_SEGMENTS: usize = crate::query::MAX_SEGMENTS;
/// Largest trajectory length (steps) the learner stores.
pub const MAX_STEPS: usize = 4096;
/// Largest candidate set of one [`super::Learner::next_query_from_candidates`] call.
pub const MAX_CANDIDATES: usize = crate::query::MAX_CANDIDATES;
/// Default number of posterior samples `M` (module documentation of [`super`], *Sample
/// count*).
pub const DEFAULT_SAMPLES: usize = 512;

/// What the user is asked about a query pair (thesis chapter 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// (a) one preference over the whole trajectories, `ψ = Φ_A − Φ_B` (eq. 5.6).
    Whole,
    /// (b) one preference per segment (section 5.8), one multiple-evidence update (eq. 5.12).
    Every,
    /// (c) the most informative segment only (section 5.10).
    Selective,
}

impl Method {
    /// All methods, in the order of their ids.
    pub const ALL: [Method; 3] = [Method::Whole, Method::Every, Method::Selective];

    /// Short name: `whole`, `every`, `selective`.
    pub const fn name(self) -> &'static str {
        match self {
            Method::Whole => "whole",
            Method::Every => "every",
            Method::Selective => "selective",
        }
    }

    /// The method with id `id` (0 whole, 1 every, 2 selective).
    pub const fn from_u32(id: u32) -> Option<Method> {
        match id {
            0 => Some(Method::Whole),
            1 => Some(Method::Every),
            2 => Some(Method::Selective),
            _ => None,
        }
    }
}

/// How the selective method's pair is synthesised (only with synthesised queries and
/// information gain; issue 17).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SelectivePair {
    /// The thesis (section 5.4): the pair maximises the information gain of the whole `ψ`,
    /// then its most informative segment is asked.
    WholeInformation,
    /// Segment-aware: the pair maximises the joint information (eq. 5.12) of
    /// [`LearnerConfig::selective_cuts`] equal frozen segments (the thesis' future work,
    /// section 7.1), then it is segmented by the criterion and its most informative segment
    /// is asked.
    JointInformation,
}

impl SelectivePair {
    /// The variant with id `id` (0 whole information, 1 joint information).
    pub const fn from_u32(id: u32) -> Option<SelectivePair> {
        match id {
            0 => Some(SelectivePair::WholeInformation),
            1 => Some(SelectivePair::JointInformation),
            _ => None,
        }
    }
}

/// Configuration of a [`super::Learner`]. `Copy`; [`LearnerConfig::validate`];
/// [`LearnerConfig::rows_needed`] and [`LearnerConfig::words_needed`] fix the footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LearnerConfig {
    /// Whole / every segment / selective.
    pub method: Method,
    /// Acquisition of the query pair (candidates and synthesis; [`Acquisition::Random`] only
    /// for candidate sets; [`Acquisition::JointInformation`] is not a pair objective here:
    /// the selective method's joint pair is [`SelectivePair::JointInformation`]).
    pub acquisition: Acquisition,
    /// Pair objective of the selective method under synthesis and information gain.
    pub selective_pair: SelectivePair,
    /// Equal frozen segments of [`SelectivePair::JointInformation`],
    /// `1..=MAX_JOINT_SEGMENTS`, at most the synthesis horizon.
    pub selective_cuts: u32,
    /// Segmentation (criterion, minimum length, maximum segments `≤ MAX_QUERY_SEGMENTS`,
    /// pair mode).
    pub segmentation: SegmentConfig,
    /// Step of the trajectories (s), for the segmentation's attributes.
    pub dt: f32,
    /// The posterior (samples `M`, evidence capacity, β, δ for "about equal", sampler).
    pub posterior: PosteriorConfig,
    /// Seed of the posterior's streams ([`crate::reward::Posterior::new`]).
    pub seed: u64,
    /// Synthesis settings; `horizon` is the synthesised trajectories' length (steps,
    /// `≤ max_steps`) and `0` disables synthesis (no work arena). `objective`,
    /// `segments`, `segment_ends` and `seed` are set by the learner per query.
    pub synthesis: SynthesisConfig,
    /// Longest stored trajectory (steps), `1..=MAX_STEPS`.
    pub max_steps: usize,
    /// Largest candidate set, `2..=MAX_CANDIDATES` (or 0: no candidate queries).
    pub max_candidates: usize,
    /// The user model of the learner's estimate (issue 17 item 6; module documentation of
    /// [`super`], *User model*): [`UserModel::Summing`] (the thesis, default) or a grid
    /// posterior over the discount γ and/or the rationality β
    /// ([`crate::reward::misspecified`]).
    pub model: UserModel,
    /// Particles of the grid posterior (`0`: the posterior's `M`); unused with
    /// [`UserModel::Summing`].
    pub model_samples: usize,
    /// With a grid [`LearnerConfig::model`]: `true` (the default) chooses the queries under
    /// the grid model (the candidate pair, the selective segment and the synthesis
    /// objective; module documentation of [`super`], *User model*), `false` by the summing
    /// posterior (the learner of saved-format version 4). Unused with
    /// [`UserModel::Summing`].
    pub model_queries: bool,
}

/// The learner's arena regions, in order: `4`-float rows (states of A and B, `S + 1` rows
/// each; NPC states, `S` rows), then floats (the posterior, actions and features of A and
/// B, segment queries, candidate totals, synthesis work).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Layout {
    /// Rows of states per trajectory (`S + 1`).
    pub states: usize,
    /// Rows of NPC states (`S`).
    pub npc: usize,
    pub posterior: usize,
    pub actions: usize,
    pub features: usize,
    pub psis: usize,
    pub candidates: usize,
    pub synthesis: usize,
    /// Folded evidence `H` (`d²`) and `b` (`d`), [`crate::reward::fold`].
    pub fold: usize,
    /// The grid posterior ([`GridConfig::floats_needed`], 0 for the summing model).
    pub grid: usize,
}

impl Layout {
    /// Rows of the row part.
    pub const fn rows(&self) -> Option<usize> {
        match self.states.checked_mul(2) {
            Some(v) => v.checked_add(self.npc),
            None => None,
        }
    }

    /// Offsets of the float regions (posterior, actions A, features A, actions B,
    /// features B, psis, candidates, synthesis, fold, grid) and the end, relative to the
    /// float part.
    pub const fn floats(&self) -> Option<[usize; 11]> {
        let sizes = [
            self.posterior,
            self.actions,
            self.features,
            self.actions,
            self.features,
            self.psis,
            self.candidates,
            self.synthesis,
            self.fold,
            self.grid,
        ];
        let mut out = [0usize; 11];
        let mut i = 0;
        while i < sizes.len() {
            out[i + 1] = match out[i].checked_add(sizes[i]) {
                Some(v) => v,
                None => return None,
            };
            i += 1;
        }
        Some(out)
    }

    /// Total rows of 4 floats (the float part rounded up to whole rows).
    pub const fn total_rows(&self) -> Option<usize> {
        let (Some(r), Some(f)) = (self.rows(), self.floats()) else {
            return None;
        };
        match f[10].checked_add(3) {
            Some(v) => r.checked_add(v / 4),
            None => None,
        }
    }
}

impl LearnerConfig {
    /// The settings of the experiments for `method` (chapter 6): information gain, the
    /// segment-aware selective pair over 3 cuts, `posterior` with [`DEFAULT_SAMPLES`]
    /// samples and 1024 answers, synthesis with the library defaults over 148 steps,
    /// trajectories up to 512 steps, up to 64 candidates; `segmentation` and `dt` as given.
    pub fn experiment(method: Method, segmentation: SegmentConfig, dt: f32, dim: usize) -> Self {
        let synthesis = SynthesisConfig {
            horizon: 148,
            ..SynthesisConfig::default()
        };
        LearnerConfig {
            method,
            acquisition: Acquisition::InformationGain,
            selective_pair: SelectivePair::JointInformation,
            selective_cuts: 3,
            segmentation,
            dt,
            posterior: PosteriorConfig::particles(dim, DEFAULT_SAMPLES, 1024),
            seed: 0,
            synthesis,
            max_steps: 512,
            max_candidates: 64,
            model: UserModel::Summing,
            model_samples: 0,
            model_queries: true,
        }
    }

    /// The grid posterior's configuration (`None` for [`UserModel::Summing`]): the model's
    /// cells, the posterior's dimension, evidence capacity and base β, `model_samples`
    /// particles (or the posterior's `M`).
    pub const fn grid_config(&self) -> Option<GridConfig> {
        if matches!(self.model, UserModel::Summing) {
            return None;
        }
        let p = &self.posterior;
        Some(GridConfig {
            model: self.model,
            dim: p.dim,
            samples: if self.model_samples == 0 {
                p.samples
            } else {
                self.model_samples
            },
            capacity: p.evidence_capacity,
            beta: p.beta,
        })
    }

    /// Feature dimension `d` (the posterior's).
    pub const fn dim(&self) -> usize {
        self.posterior.dim
    }

    pub(crate) const fn layout(&self) -> Layout {
        let (s, d) = (self.max_steps, self.posterior.dim);
        // Sizes are bounded by validate (MAX_STEPS, MAX_DIM, MAX_CANDIDATES); saturate
        // otherwise (such a configuration fails validate).
        Layout {
            states: s.saturating_add(1),
            npc: s,
            posterior: self.posterior.floats_needed(),
            actions: s.saturating_mul(2),
            features: s.saturating_mul(d),
            psis: MAX_QUERY_SEGMENTS * d,
            candidates: match self.model {
                UserModel::Summing => self.max_candidates.saturating_mul(d),
                _ => self
                    .max_candidates
                    .saturating_mul(d)
                    .saturating_mul(crate::reward::misspecified::GAMMA_CELLS),
            },
            synthesis: if self.synthesis.horizon == 0 {
                0
            } else {
                SynthesisWork::floats_needed(self.synthesis.horizon as usize)
            },
            fold: d.saturating_mul(d).saturating_add(d),
            grid: match self.grid_config() {
                Some(g) => g.floats_needed(),
                None => 0,
            },
        }
    }

    /// Rows of 4 floats (16 bytes, `[f32; 4]`) of arena this configuration needs: states of
    /// A and B (`S + 1` rows each) and NPC states (`S` rows), then, as floats rounded up to
    /// rows, the posterior's ([`PosteriorConfig::floats_needed`]), actions and features of
    /// A and B (`S·(2 + d)` each), segment queries `64·d`, candidate totals `N·d` (`N·5·d`,
    /// the discounted totals `Φ_γ`, with a grid model), the
    /// synthesis work ([`SynthesisWork::floats_needed`] of the horizon, 0 without
    /// synthesis), the folded evidence `d² + d` and the grid posterior
    /// ([`GridConfig::floats_needed`], 0 for the summing model). 0 if it overflows (such a configuration fails
    /// [`LearnerConfig::validate`]).
    pub const fn rows_needed(&self) -> usize {
        match self.layout().total_rows() {
            Some(v) => v,
            None => 0,
        }
    }

    /// Bytes of arena (`16·rows_needed`).
    pub const fn bytes_needed(&self) -> usize {
        self.rows_needed().saturating_mul(16)
    }

    /// Words (`u32`) of segmentation work this configuration needs
    /// ([`crate::segment::work_len`] of `max_steps` and the minimum length).
    pub const fn words_needed(&self) -> usize {
        work_len(self.max_steps, self.segmentation.min_length)
    }

    /// The synthesis objective of this method and acquisition (module documentation of
    /// [`super`]), `None` for [`Acquisition::Random`] and [`Acquisition::JointInformation`].
    pub fn synthesis_objective(&self) -> Option<Acquisition> {
        match (self.acquisition, self.method, self.selective_pair) {
            (Acquisition::Random | Acquisition::JointInformation, _, _) => None,
            (Acquisition::VolumeRemoval, _, _) => Some(Acquisition::VolumeRemoval),
            (_, Method::Selective, SelectivePair::JointInformation) => {
                Some(Acquisition::JointInformation)
            }
            _ => Some(Acquisition::InformationGain),
        }
    }

    /// The synthesis settings of one query with seed `seed` (objective and frozen cuts of
    /// [`LearnerConfig::synthesis_objective`]).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] without synthesis (`horizon == 0`) or for
    /// [`Acquisition::Random`].
    pub fn synthesis_for(&self, seed: u64) -> Result<SynthesisConfig> {
        let objective = self.synthesis_objective().ok_or(Error::InvalidArgument)?;
        let h = self.synthesis.horizon;
        if h == 0 {
            return Err(Error::InvalidArgument);
        }
        let mut c = self.synthesis;
        c.objective = objective;
        c.seed = seed;
        if objective == Acquisition::JointInformation {
            let k = self.selective_cuts;
            c.segments = k;
            for (i, e) in c.segment_ends.iter_mut().take(k as usize).enumerate() {
                *e = h * (i as u32 + 1) / k.max(1);
            }
        }
        Ok(c)
    }

    /// Checks every documented range.
    ///
    /// # Errors
    /// As [`PosteriorConfig::validate`]; [`Error::InvalidArgument`] for the
    /// [`Acquisition::JointInformation`] acquisition, a bad `dt`,
    /// segmentation (as [`SegmentConfig::validate`]) or `selective_cuts`, `synthesis.horizon
    /// > max_steps` or `max_candidates == 1`; the other synthesis settings are checked
    /// against the world's vehicle by each synthesis ([`SynthesisConfig::validate`]); [`Error::CapacityExceeded`] for sizes above
    /// [`MAX_STEPS`], [`MAX_CANDIDATES`] or [`MAX_QUERY_SEGMENTS`].
    ///
    /// A grid model ([`LearnerConfig::model`]): as [`GridConfig::validate`], and
    /// [`Error::InvalidArgument`] with "about equal" answers (`δ > 0`: the grid's
    /// likelihood is the strict one).
    pub fn validate(&self) -> Result<()> {
        self.posterior.validate()?;
        if let Some(g) = self.grid_config() {
            g.validate()?;
            if self.posterior.delta > 0.0 {
                return Err(Error::InvalidArgument);
            }
        }
        if self.acquisition == Acquisition::JointInformation {
            return Err(Error::InvalidArgument);
        }
        if !(self.dt > 0.0 && self.dt <= 10.0) {
            return Err(Error::InvalidArgument);
        }
        if self.max_steps > MAX_STEPS || self.max_candidates > MAX_CANDIDATES {
            return Err(Error::CapacityExceeded);
        }
        if self.max_steps == 0 || self.max_candidates == 1 {
            return Err(Error::InvalidArgument);
        }
        self.segmentation.validate(self.dt, MAX_QUERY_SEGMENTS)?;
        if self.synthesis.horizon as usize > self.max_steps {
            return Err(Error::InvalidArgument);
        }
        if self.synthesis.horizon > 0 {
            let k = self.selective_cuts;
            let joint = self.synthesis_objective() == Some(Acquisition::JointInformation);
            if joint
                && (!(1..=crate::query::MAX_JOINT_SEGMENTS as u32).contains(&k)
                    || k > self.synthesis.horizon)
            {
                return Err(Error::InvalidArgument);
            }
        }
        if self.layout().total_rows().is_none() {
            return Err(Error::CapacityExceeded);
        }
        Ok(())
    }
}

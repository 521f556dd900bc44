//! The active preference learner: the thesis' loop (chapter 6) in one object.
//!
//! A [`Learner`] owns one [`crate::reward::Posterior`] (section 5.3) and at most one *open
//! query*. Per iteration:
//! 1. **next query** — the two trajectories τ_A, τ_B come from one of three sources:
//!    - [`Learner::next_query_synthesized`]: synthesised by multi-start L-BFGS from a
//!      world's start state (section 5.4, [`crate::query::synthesize`]);
//!    - [`Learner::next_query_from_candidates`]: the best pair of a caller-supplied
//!      candidate set under the acquisition ([`crate::query::best_pair`]);
//!    - [`Learner::next_query_from_pair`]: a caller-supplied pair.
//!
//!    Every trajectory comes in and goes out as the one [`crate::features::TrajectoryView`]
//!    (states, actions, per-step features of the learner's `d`; the road is not needed,
//!    because the caller supplies `φ_t`, and a synthesised query runs on its world's road).
//!    The learner stores both trajectories (states, actions, per-step features) in its
//!    arena, segments them (section 5.7, [`crate::segment::segment_pair`]; one segment for
//!    the whole method or a pair of unequal lengths), drops segments with `ψ_k = 0`, and
//!    decides what to ask ([`Ask`]): the whole pair (method (a)), every segment (b), or the
//!    segment with the largest information gain (c, section 5.10,
//!    [`crate::query::best_segment`]);
//! 2. **answer** — [`Learner::answer`] takes the answers to the open query's questions
//!    ([`Learner::question`]: steps and `ψ`) and makes one multiple-evidence update (eq.
//!    5.12);
//!    Past the evidence capacity the oldest answers are folded into a quadratic (Laplace)
//!    log-prior ([`crate::reward::fold`]; cost measured in docs/learner-capacity.md);
//!
//!    Besides the open query, [`Learner::answer_choice`] takes a best-of-K or ranking answer
//!    about `K ≤ 8` caller trajectories and [`Learner::demonstrate`] a demonstration against
//!    alternatives with its own rationality `β_D` (issue 20; [`crate::reward::choice`]); both
//!    update the posterior at once, stay in its evidence (saved, restored, and folded whole
//!    past the capacity) and leave the open query open. `K = 2` is bit for bit the pairwise
//!    answer of the whole method. A best-of-K query is synthesised on the learner's
//!    posterior by [`Learner::next_choice_synthesized`] (into caller buffers, in the form
//!    `answer_choice` takes back; the learner does not change; `K = 2` is its synthesised
//!    pair) and its segmented form, the selective method of section 5.10 with `K` options,
//!    by [`Learner::choice_segment`] (common segments of the `K` options, the most
//!    informative asked; `K = 2` is the selective pair); the cost of folding choice stages is
//!    measured in docs/results.md ("The learner's K-way queries");
//! 3. **read-outs** — mean, covariance, goodness `m` (eq. 6.1), alignment, the open
//!    query's information ([`Learner::information`]), the number of answers.
//!
//! **Synthesis objective** ([`LearnerConfig::synthesis_objective`]): volume removal for
//! [`crate::query::Acquisition::VolumeRemoval`]; for information gain, the information
//! gain of the whole `ψ`, except for the selective method with
//! [`SelectivePair::JointInformation`] (the segment-aware variant, the default of the
//! experiments), which maximises the joint information of `selective_cuts` equal frozen
//! segments. [`SelectivePair::WholeInformation`] is the thesis' own selective method.
//!
//! **Determinism**: same configuration, seed and answers ⇒ same bits. The operations and
//! random streams are those of the experiment runner before the learner existed
//! (`core/examples/experiment/active.rs`, now a user of this module).
//!
//! # User model
//! [`LearnerConfig::model`] (issue 17 item 6, beyond the thesis): with
//! [`crate::reward::misspecified::UserModel::Summing`] (the default) the learner is the
//! thesis'. With a grid model (the user's discount γ, the rationality multiplier of β, or
//! both unknown on the grid of [`crate::reward::misspecified`]; or, Rust only, one discount
//! of the grid known, [`crate::reward::misspecified::UserModel::KnownGamma`], the γ model's
//! oracle) it also keeps a
//! [`crate::reward::misspecified::GridPosterior`] of [`LearnerConfig::model_samples`]
//! particles in its arena, fed the same answers: each with the `G = 5` discounted feature
//! differences `ψ_γ` of the asked steps (the whole trajectories for a one-segment query,
//! else the asked segment's steps of both), computed from the stored per-step features.
//! The read-outs ([`Learner::mean`], [`Learner::covariance`], [`Learner::goodness`],
//! [`Learner::alignment`]) are then the grid posterior's, its cell weights
//! [`Learner::grid`]. With [`LearnerConfig::model_queries`] (the default) the queries are
//! chosen under the grid model ([`crate::query::misspecified`]: the acquisitions of section
//! 5.4 with the predicted answer `P(I | w_m) = Σ_c q_mc σ(I s_c β w_m·ψ_{γ_c})`, the cells
//! marginalised by their posterior given each particle):
//! - **candidate pair**: the pair of largest grid information gain (or volume removal) of
//!   its discounted differences `ψ_γ`, computed from the candidates' per-step features;
//! - **selective segment** (section 5.10): the kept segment of largest grid information
//!   gain of its steps' `ψ_γ`;
//! - **synthesis** (section 5.4): with the information gain objective (whole trajectories,
//!   every segment, the selective method with the thesis' whole pair) the grid-aware
//!   objective, the grid information gain of the pair's discounted differences
//!   `ψ_γ = Φ_γ(A) − Φ_γ(B)` over the `H` synthesised steps, its gradient through the
//!   adjoint with the discounted per-step seeds
//!   ([`crate::query::synthesis::synthesize_grid_into_with`]); the other objectives (volume
//!   removal, the segment-aware selective pair's joint information) run on the grid
//!   posterior's weighted particles with the base `β` and the summed `ψ`.
//!
//! [`Learner::information`] stays the summing posterior's. With `model_queries = false`
//! (the learner of saved-format version 4) the summing posterior chooses every query, so a
//! grid learner asks exactly the queries of a summing one.
//! Supported: every method, acquisition and query source. Refused: the deferred answer
//! ([`Learner::answer_deferred`], [`crate::Error::InvalidArgument`]: the grid's update is not
//! split), "about equal" answers (`δ > 0` fails [`LearnerConfig::validate`]) and answers past
//! the evidence capacity ([`crate::Error::CapacityExceeded`]: the grid posterior does not
//! fold). Cost per answer: the grid's reweighting and, when it resamples, its rejuvenation
//! (`M_g·R` mixture log-likelihoods over the stored answers). Cost per grid-aware query
//! choice: the answer model (`M_g` cell log-likelihoods over the stored answers), then per
//! scored pair or segment `M_g·(G` dot products `+ K` logistic functions`)`; per evaluation
//! of the grid-aware synthesis objective two passes over the `M_g` particles (`2G` dot
//! products, `3K` logistic functions and 3 logarithms each) and `2·G·H·d` multiply-adds of
//! the discounted totals, in the learner's existing synthesis scratch (no new memory).
//!
//! # Sample count
//! The posterior's `M` samples are most of the footprint (`M·(d + 3)` floats) and set its
//! calibration. Measured from outside on APReL-style tasks (5-D features, unit-ball prior,
//! β = 1), the mean |m − exact m| after 5 answers is about 0.04 at M = 100, 0.015 at
//! M = 512 and 0.010 at M = 1000, and M = 100 is over-confident by about +0.01 in m. The
//! default [`DEFAULT_SAMPLES`] = 512 takes the knee of that curve: error within about 1.5 %
//! of m for 8 KiB of samples (`512·8` floats with `d = 5`), where doubling M would buy only
//! another 0.005 and M = 100 would be biased upwards by as much as its noise.
//!
//! # Memory
//! Two caller arenas, sized by the configuration: rows of 4 floats
//! ([`LearnerConfig::rows_needed`]: states, then the posterior, actions, features, segment
//! queries, candidate totals, synthesis work and folded evidence) and `u32` words
//! ([`Learner::words_for`]: segment ends and the segmentation work). The scalar state
//! ([`LearnerState`]) is held by value ([`Learner::new`]) or borrowed from a slot
//! ([`Learner::attach_in`], the C handle), so no copy of it lands on the stack. Stack: the
//! firmware test (examples_c/bits.c, case `learner`: init, restore, query, answer, opening a
//! segmented query) measures 3 916 bytes on the Cortex-M4F and 3 876 on the M3 (budget
//! 4 096); a synthesised query (`consim_learner_next_query_synthesized`, its optimiser state
//! in the learner's memory) is measured on its own by `examples_c/embedded/stack.c`:
//! 3 764 / 3 684 bytes.
//!
//! # Save and restore
//! [`Learner::save`] / [`Learner::restore`] ([`save`]): a versioned little-endian layout with
//! a CRC-32, the same bytes on every target (docs/learner-format.md).

pub mod config;
pub mod learner;
pub mod save;

pub use config::{
    LearnerConfig, Method, SelectivePair, DEFAULT_SAMPLES, MAX_CANDIDATES, MAX_QUERY_SEGMENTS,
    MAX_STEPS,
};
pub use learner::{Ask, ChoiceSegment, Learner, LearnerState, Question};
pub use save::{crc32, MAGIC, VERSION};

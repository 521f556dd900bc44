//! Query selection (thesis section 5.4, eq. 5.8–5.11, and section 5.10 "smart segment
//! query"): acquisition functions that score a candidate query `ψ` against the current
//! posterior samples, and the exact choice of the best pair from a candidate set.
//!
//! All functions are pure and take the posterior as one validated
//! [`crate::reward::SampleSet`] — samples `w_m` row-major (`M × dim`), weights `π_m` (`M`,
//! normalised internally by their sum), the dimension and the rationality `β`, checked once
//! by [`crate::reward::SampleSet::new`] or [`crate::reward::Posterior::sample_set`] — and the
//! query `ψ` (or `K` segment queries `ψ_k`, row-major `K × dim`). The objectives are one
//! enumeration, [`Acquisition`], with each objective's value and gradient dispatched there.
//!
//! The acquisition functions use the strict answer model `σ(β·w·ψ)` (eq. 5.7), also for a
//! posterior that accepts "about equal" answers (`δ > 0`).

pub mod acquisition;
pub mod alternatives;
pub mod candidates;
pub mod choice;
pub mod choice_synthesis;
pub mod dpp;
pub mod misspecified;

pub use acquisition::{
    best_segment, greedy_segments, information_gain, information_gain_gradient,
    information_gain_kl_form, joint_information, joint_information_of, segment_information,
    volume_removal, Acquisition, MAX_JOINT_SEGMENTS, MAX_SEGMENTS,
};
pub use alternatives::{sample_alternatives, AlternativeBuffers};
pub use candidates::{
    batch_pairs, best_pair, best_pair_within, pair_count, PairChoice, MAX_CANDIDATES,
};
pub use choice::{
    answer_count, choice_information, choice_information_gradient, greedy_choice,
    segment_choice_information, ChoiceKind, MAX_RANKING_OPTIONS,
};
pub use choice_synthesis::{
    synthesize_choice, ChoiceBuffers, ChoiceSynthesisReport, ChoiceSynthesisScratch, ChoiceWork,
    MAX_CHOICE_VARIABLES,
};
pub use dpp::{dpp_pairs, BatchRule, DppConfig, MAX_DPP_POOL};
pub mod adjoint;
pub mod psi_gradient;
pub mod synthesis;

pub use psi_gradient::{
    joint_information_gradient, joint_information_gradient_in, volume_removal_gradient,
    JointScratch,
};
pub use synthesis::{
    synthesize, synthesize_for, synthesize_into, PairBuffers, QueryPair, SynthesisConfig,
    SynthesisReport, SynthesisWork,
};

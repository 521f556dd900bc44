//! Query selection (thesis section 5.4, eq. 5.8–5.11, and section 5.10 "smart segment
//! query"): acquisition functions that score a candidate query `ψ` against the current
//! posterior samples, and the exact choice of the best pair from a candidate set.
//!
//! All functions are pure and take the posterior as slices — samples `w_m` row-major
//! (`M × dim`), weights `π_m` (`M`, normalised internally by their sum), the dimension, the
//! query `ψ` (or `K` segment queries `ψ_k`, row-major `K × dim`) and the rationality `β` —
//! so that trajectory-optimisation code can call them directly (e.g. with
//! [`crate::reward::Posterior::samples`] and [`crate::reward::Posterior::weights`]).
//!
//! The acquisition functions use the strict answer model `σ(β·w·ψ)` (eq. 5.7), also for a
//! posterior that accepts "about equal" answers (`δ > 0`).

pub mod acquisition;
pub mod candidates;

pub use acquisition::{
    best_segment, greedy_segments, information_gain, information_gain_gradient,
    information_gain_kl_form, joint_information, joint_information_of, segment_information,
    volume_removal, Acquisition, MAX_JOINT_SEGMENTS, MAX_SEGMENTS,
};
pub use candidates::{best_pair, best_pair_within, pair_count, PairChoice, MAX_CANDIDATES};
pub mod adjoint;
pub mod psi_gradient;
pub mod synthesis;

pub use psi_gradient::{joint_information_gradient, volume_removal_gradient};
pub use synthesis::{
    synthesize, synthesize_for, synthesize_into, PairBuffers, QueryPair, SynthesisConfig,
    SynthesisObjective, SynthesisReport, SynthesisWork,
};

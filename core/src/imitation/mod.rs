//! Model-based imitation learning by probabilistic trajectory matching (thesis chapter 4,
//! after Englert et al. and HMD18's Deep-PILCO): the expert's demonstrations as a Gaussian
//! per step (section 4.3.1, eq. 4.7), the imitation cost — the sum over steps of the KL
//! divergence from the expert's to the policy's predicted state distribution (eq. 4.9, with
//! the correct Gaussian KL) — and the policy optimiser of Algorithm 3 (gradient by
//! backpropagation through the particle rollout, [`crate::rollout::tape`], global-norm
//! clipping, Adam, a bounded number of iterations), the learned policy saved for
//! deployment ([`saved`]), and the same optimiser driving from a learned reward (section
//! 6.2.3, [`reward_cost`]).

pub mod cost;
pub mod expert;
pub mod learn;
pub mod optimise;
pub mod reward_cost;
pub mod saved;

pub use cost::{gaussian_kl, CostWeights, TrajectoryCost};
pub use expert::{demonstrate, expert_moments};
pub use learn::{learn, learn_with, ImitationSystem, IterationReport, LearnConfig, ReportSink};
pub use optimise::{Adam, AdamConfig, PolicyOptimiser, RolloutCost};
pub use reward_cost::{RewardCost, Termination};

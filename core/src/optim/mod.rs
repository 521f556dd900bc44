//! Numerical optimisation for query synthesis (thesis section 5.4: the two trajectories of a
//! query are found by maximising the acquisition over start state and controls with L-BFGS,
//! following Sadigh et al.).
//!
//! - [`lbfgs`]: projected (box-constrained) L-BFGS with a fixed history length, Moré–Thuente
//!   and projected-arc Armijo line searches, iteration and evaluation caps;
//! - [`mod@multistart`]: several seeded starts within one total evaluation budget, keeping the best;
//! - [`fd`]: a central finite-difference gradient checker for the adjoint gradients of other
//!   modules' objectives.
//!
//! Everything is allocation-free: the workspaces are const-generic values.

pub mod fd;
pub mod lbfgs;
mod line_search;
pub mod multistart;

pub use fd::{check_gradient, GradientCheck, Stencil};
pub use lbfgs::{
    AcceptedStep, ConvergenceReason, Lbfgs, LbfgsConfig, Objective, Report, StepKind, Termination,
};
pub use multistart::{draw_start, multistart, multistart_in, MultiStartConfig, MultiStartReport};

#[cfg(test)]
mod test_problems;

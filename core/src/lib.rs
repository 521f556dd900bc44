//! # consim-core
//!
//! The allocation-free, deterministic core of **libconsim**: learning what a driver wants (a
//! linear reward `w·Φ(τ)`) from a few preference answers, segmenting trajectories, driving
//! scenarios (chapter 3), small Bayesian dynamics models and imitation by probabilistic
//! trajectory matching — the method of the thesis in `shared/seeds/`: chapter 3 (ConSim,
//! [`sim`]), chapter 4 (BNN dynamics [`bnn`], particle rollout and its adjoint [`rollout`],
//! expert distribution, KL cost and the Algorithm 3 loop [`imitation`]; figures 4.3–4.14 by
//! `examples/imitation.rs --figures`), chapters 5–6 (preference learning with segmentation:
//! [`features`], [`segment`], [`reward`], [`query`]) and driving from a learned reward
//! (section 6.2.3, [`imitation::RewardCost`], the return ended at a predicted collision;
//! compared on the true reward by `examples/imitation.rs --reward` on overtaking, merge and
//! roundabout, with figures 6.3/6.4-style plots).
//!
//! Rules this crate keeps (see `DESIGN.md` section 3):
//! - **No allocation**: neither `std` nor `alloc` is linked. Every buffer has a size fixed at
//!   compile time or is borrowed from the caller.
//! - **Bounded work**: every loop is bounded by a configured size or iteration cap.
//! - **Deterministic**: one scalar type (`f32`), transcendental functions from [`libm`] called
//!   directly, randomness from seeded xoshiro streams ([`rng`]), fixed summation orders
//!   ([`math::kernel`]). Same seed and inputs give the same bits on x86-64 and on Cortex-M.
//! - **Errors, not panics**: fallible functions return [`Result`] with the small [`Error`] enum;
//!   a failed call leaves its object as it was.
//!
//! ```
//! use consim_core::{math, rng::{Rng, StreamId}};
//! let mut r = Rng::stream(42, StreamId::PRIOR);
//! let mut w = [0.0f32; 5];
//! r.unit_ball(&mut w).unwrap();
//! assert!(math::kernel::dot(&w, &w) <= 1.0);
//! ```
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
// Numerical kernels index several arrays with one loop variable; iterator chains read worse.
#![allow(clippy::needless_range_loop)]

pub mod bnn;
pub mod error;
pub mod features;
pub mod imitation;
pub mod learn;
pub mod math;
pub mod optim;
pub mod query;
pub mod reward;
pub mod rng;
pub mod road;
pub mod rollout;
pub mod scenario;
pub mod segment;
pub mod sim;

pub use error::{Error, Result};

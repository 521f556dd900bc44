//! The Bayesian neural network dynamics model of the thesis (sections 2.5 and 4.2): an
//! MC-dropout MLP `f(x, u) → δx` that knows its uncertainty (Gal & Ghahramani), trained on a
//! fixed-capacity buffer of transitions with the objective of eq. 4.3, and queried by dropout
//! sampling.
//!
//! - [`mlp`]: the network (ReLU, dropout before every weight layer but the first), forward and
//!   hand-written backward pass over weights in a caller slice;
//! - [`dataset`]: the transition buffer `(x, u, δx)`;
//! - [`model`]: configuration, arena layout, normalisation and heteroscedastic head ([`Bnn`]);
//! - [`train`]: Gaussian NLL + dropout weight penalty / N, mini-batch Adam;
//! - [`predict`]: one-step predictive mean and variance from dropout samples;
//! - [`collect`]: transitions from ConSim (random actions, experts, or both).
//!
//! Particle rollouts through the model (Algorithm 2) are in [`crate::rollout`].
//!
//! ```
//! use consim_core::bnn::{Bnn, BnnConfig, BnnState, Dataset, DatasetLayout};
//! let cfg = BnnConfig { batch: 16, max_samples: 8, ..BnnConfig::with_hidden(2, 1, 16, 2) };
//! let mut arena = vec![0.0f32; cfg.floats_needed()];
//! let mut st = BnnState::new(cfg, 7).unwrap();
//! let mut model = Bnn::init(&mut st, &mut arena).unwrap();
//! let layout = DatasetLayout { state_dim: 2, action_dim: 1, capacity: 64 };
//! let mut buf = vec![0.0f32; layout.floats_needed()];
//! let mut data = Dataset::new(layout, &mut buf).unwrap();
//! for i in 0..64 {
//!     let (x, u) = ([i as f32 * 0.1, 1.0], [0.5]);
//!     data.push_transition(&x, &u, &[x[0] + 0.1 * x[1], x[1] + 0.1 * u[0]]).unwrap();
//! }
//! model.train(&data, 10).unwrap();
//! let (mut mean, mut var) = ([0.0; 2], [0.0; 2]);
//! let mut rng = consim_core::rng::Rng::from_seed(1);
//! model.predict(&[1.0, 1.0], &[0.5], 8, &mut rng, &mut mean, &mut var).unwrap();
//! assert!(var.iter().all(|v| *v > 0.0));
//! ```

pub mod collect;
pub mod dataset;
pub mod mlp;
pub mod model;
pub mod predict;
pub mod train;

pub use dataset::{Dataset, DatasetLayout};
pub use mlp::MlpShape;
pub use model::{Bnn, BnnConfig, BnnState};

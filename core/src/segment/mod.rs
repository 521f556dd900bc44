//! Temporal segmentation of trajectories (thesis §5.5–5.8, after Buchin et al. 2011).
//!
//! The thesis answers the temporal credit assignment problem (§5.5) by asking the user about
//! *segments* of the two query trajectories rather than the whole trajectories (§5.6). A
//! segmentation is driven by an **attribute function** ([`attribute`]: speed, unwrapped heading,
//! curvature) and a **criterion** ([`criterion`]: range `max − min ≤ ε`, conjunctions); a pair is
//! cut at common steps ([`segmentation`]: joint greedy, or the thesis' rule for comparison, with
//! minimum segment length and maximum segment count), and each segment gets its features
//! `Φ_k` and `ψ_k = Φ_{A,k} − Φ_{B,k}` ([`features`]).
//!
//! ```
//! use consim_core::segment::{segment_pair, Attribute, Criterion, SegmentConfig, Segmentation};
//! // Straight driving vs. a lane change (heading 0 → 0.2 → 0 rad), 10 m/s, dt = 0.1 s.
//! let dt = 0.1;
//! let straight: Vec<[f32; 4]> = (0..30).map(|t| [t as f32, 0.0, 0.0, 10.0]).collect();
//! let change: Vec<[f32; 4]> = (0..30)
//!     .map(|t| [t as f32, 0.0, if (10..20).contains(&t) { 0.2 } else { 0.0 }, 10.0])
//!     .collect();
//! let cfg = SegmentConfig::new(Criterion::none().with(Attribute::Heading, 0.1));
//! let seg: Segmentation<8> = segment_pair(&straight, &change, dt, &cfg, &mut []).unwrap();
//! assert_eq!(seg.ends(), &[10, 20, 30]);
//! ```

pub mod attribute;
pub mod criterion;
pub mod features;
pub mod options;
pub mod segmentation;

pub use attribute::{
    Attribute, AttributeStream, AttributeValues, State, ATTRIBUTE_COUNT, STATE_DIM,
};
pub use criterion::{Criterion, RangeWindow};
pub use features::{segment_features, segment_psi};
pub use options::segment_options;
pub use segmentation::{
    count_invalid, segment, segment_pair, segment_pair_into, segment_views, validate_ends,
    work_len, PairMode, SegmentConfig, Segmentation,
};

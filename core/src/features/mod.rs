//! Reward features of ConSim (thesis section 6.2, 6.3; DESIGN.md section 5 `features/`).
//!
//! The reward is linear, `r = w·φ(x, u)`, in the five per-step features of section 6.2,
//! computed from the ego state `x = [x, y, θ, v]`, the action `u` and the NPC state:
//!
//! | # | feature | formula | range per step |
//! |---|---|---|---|
//! | 0 | road border | `Σ_b c1·exp(−c2·d_b²)`, `d_b` distance to border `b`; off the road the nearest border counts `c1` | `[0, n_borders·c1]`, ≈ 0.02 lane-centred |
//! | 1 | lane centre | `exp(−d_lane² / (2σ_lane²))`, `d_lane` distance to the nearest lane centre | `[0, 1]`, 1 on the centre line |
//! | 2 | speed | `((v − v_max) / v_scale)²` (the thesis' `(v − v_max)²` divided by `v_scale²`) | `[0, 1]` for `v ∈ [0, 2 v_max]` with `v_scale = v_max` |
//! | 3 | heading | `cos(θ − θ_road)` = heading unit vector · road direction (wrap-free) | `[−1, 1]` |
//! | 4 | collision | `exp(−½ (d_l²/σ_l² + d_w²/σ_w²))`, `(d_l, d_w)` the NPC's offset in the ego's heading frame (major axis along the ego heading) | `[0, 1]` |
//!
//! **Scaling** (the reward learner takes differences of sums): every feature is O(1) per step,
//! so over a trajectory of H steps each Φ component is at most O(H) (H = 148: Φ_lane and
//! Φ_heading ≈ 148 when driving well, Φ_border ≈ 3, Φ_speed and Φ_collision a few units).
//! Defaults: `c1 = 1`, `c2 = 1 m⁻²` (0.37 when the car's side touches the kerb, 0.018 with
//! the car centred in a 4 m lane), `σ_lane = 1 m` (a quarter lane, as Sadigh's
//! `w/4`), `v_scale = v_max`, `σ_l = 3 m`, `σ_w = 1.2 m` (0.6 × the 5 m × 2 m box, so that the
//! Gaussian is 0.25 at the boxes' contact distance in both directions).
//!
//! Trajectory feature `Φ = Σ_t φ_t` (eq. 5.3) and segment features over any step range
//! `[a, b)` of a [`TrajectoryView`] on any road ([`FeatureMap::sum_view`]; [`Features::sum`]
//! on a fixed road). Analytic gradients with respect to the ego state
//! ([`Features::gradient`]) are provided for query synthesis and checked by finite
//! differences.

mod config;
mod step;
mod sum;
mod view;

pub use config::{FeatureConfig, BORDER, COLLISION, FEATURES, HEADING, LANE, SPEED};
pub use step::{FeatureMap, Features};
pub use view::{TrajectoryView, ViewColumns, MAX_DIM};

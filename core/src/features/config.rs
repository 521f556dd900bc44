//! The five features of section 6.2 (their indices) and their constants ([`FeatureConfig`],
//! defaults in the module table of [`super`]).

use crate::{Error, Result};

/// Number of features per step (section 6.2: five per scenario).
pub const FEATURES: usize = 5;

/// Index of the road-border feature.
pub const BORDER: usize = 0;
/// Index of the lane-centre feature.
pub const LANE: usize = 1;
/// Index of the speed feature.
pub const SPEED: usize = 2;
/// Index of the heading-alignment feature.
pub const HEADING: usize = 3;
/// Index of the collision feature.
pub const COLLISION: usize = 4;

/// Constants and scaling of the features (module table).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureConfig {
    /// Border penalty height c1 (dimensionless). Default 1.
    pub border_scale: f32,
    /// Border penalty sharpness c2 (m⁻²). Default 1.
    pub border_sharpness: f32,
    /// Lane-centre width σ_lane (m). Default 1.
    pub lane_sigma: f32,
    /// Speed limit v_max (m/s), per scenario.
    pub speed_limit: f32,
    /// Speed normaliser v_scale (m/s). Default v_max.
    pub speed_scale: f32,
    /// Collision Gaussian width along the ego heading σ_l (m). Default 3.
    pub collision_sigma_long: f32,
    /// Collision Gaussian width across the ego heading σ_w (m). Default 1.2.
    pub collision_sigma_lat: f32,
}

impl FeatureConfig {
    /// Defaults with speed limit (and normaliser) `v_max` m/s.
    pub const fn with_speed_limit(v_max: f32) -> FeatureConfig {
        FeatureConfig {
            border_scale: 1.0,
            border_sharpness: 1.0,
            lane_sigma: 1.0,
            speed_limit: v_max,
            speed_scale: v_max,
            collision_sigma_long: 3.0,
            collision_sigma_lat: 1.2,
        }
    }

    /// [`Error::InvalidArgument`] unless every constant is finite and positive.
    pub fn validate(&self) -> Result<()> {
        let v = [
            self.border_scale,
            self.border_sharpness,
            self.lane_sigma,
            self.speed_limit,
            self.speed_scale,
            self.collision_sigma_long,
            self.collision_sigma_lat,
        ];
        if v.iter().all(|x| x.is_finite() && *x > 0.0) {
            Ok(())
        } else {
            Err(Error::InvalidArgument)
        }
    }
}

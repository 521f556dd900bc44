//! Per-step features φ(x, u) of section 6.2 and their gradient with respect to the ego state.

use super::config::{FeatureConfig, BORDER, COLLISION, FEATURES, HEADING, LANE, SPEED};
use crate::math::exp::exp;
use crate::math::trig::sincos;
use crate::road::{Road, MAX_BORDERS};
use crate::sim::vehicle::{Action, State, STATE_DIM};
use crate::sim::WorldSource;
use crate::Result;

/// Bound (m, m/s) applied to the positions and speeds of `ego` and `npc` before the features
/// are evaluated: physical states are far inside it, and it keeps every feature finite for any
/// finite input (without it a speed of 10³⁴ m/s squared to +inf, and positions near ±f32::MAX
/// made `npc − ego` overflow). Beyond it the features are those of the clamped state.
pub const STATE_MAGNITUDE_BOUND: f32 = 1.0e6;

fn bounded(s: &State) -> State {
    // `f32::clamp` returns NaN for NaN (phi_unchecked keeps propagating it); its min ≤ max
    // assertion folds away for these constants.
    let b = |v: f32| v.clamp(-STATE_MAGNITUDE_BOUND, STATE_MAGNITUDE_BOUND);
    State::new(b(s.x), b(s.y), s.heading, b(s.speed))
}

/// The feature map φ of section 6.2 without a road: the constants and the `1/σ²` derived from
/// them. Small (40 bytes) and `Copy`; evaluated on a borrowed [`Road`]
/// ([`FeatureMap::phi_on`], and on a whole [`super::TrajectoryView`] in [`super::sum`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureMap {
    cfg: FeatureConfig,
    inv: InverseSquares,
}

/// The feature map on one road (a scenario's, or the caller's): the road and the
/// [`FeatureMap`]. `Copy`, built once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Features {
    road: Road,
    map: FeatureMap,
}

/// `1/σ²` of the lane and collision Gaussians, computed once from the [`FeatureConfig`] by
/// the same expressions [`Features::eval`] used per call (so the same bits).
#[derive(Clone, Copy, Debug, PartialEq)]
struct InverseSquares {
    lane: f32,
    long: f32,
    lat: f32,
}

impl InverseSquares {
    fn of(c: &FeatureConfig) -> InverseSquares {
        InverseSquares {
            lane: 1.0 / (c.lane_sigma * c.lane_sigma),
            long: 1.0 / (c.collision_sigma_long * c.collision_sigma_long),
            lat: 1.0 / (c.collision_sigma_lat * c.collision_sigma_lat),
        }
    }
}

impl Features {
    /// The features on the road of the world `source` describes (a scenario preset or a
    /// [`crate::sim::WorldConfig`]), with the default constants for its speed limit
    /// ([`FeatureConfig::with_speed_limit`]).
    ///
    /// # Errors
    /// As [`WorldSource::road`].
    pub fn new(source: &impl WorldSource) -> Result<Features> {
        Features::with_road(
            source.road()?,
            FeatureConfig::with_speed_limit(source.speed_limit()),
        )
    }

    /// Features over an explicit road.
    ///
    /// # Errors
    /// As [`FeatureConfig::validate`].
    pub fn with_road(road: Road, cfg: FeatureConfig) -> Result<Features> {
        Ok(Features {
            road,
            map: FeatureMap::new(cfg)?,
        })
    }

    /// The road-free feature map.
    pub const fn map(&self) -> &FeatureMap {
        &self.map
    }

    /// The road.
    pub const fn road(&self) -> &Road {
        &self.road
    }

    /// The constants.
    pub const fn config(&self) -> &FeatureConfig {
        &self.map.cfg
    }

    /// φ(x, u) (module table of [`crate::features`]): `[border, lane, speed, heading,
    /// collision]`. The action is accepted for extensions (control-effort features); the five
    /// thesis features do not depend on it.
    ///
    /// # Errors
    /// [`crate::Error::NonFinite`] if a component of `ego`, `action` or `npc` is NaN or
    /// infinite.
    pub fn phi(&self, ego: &State, action: &Action, npc: &State) -> Result<[f32; FEATURES]> {
        self.map.phi(&self.road, ego, action, npc)
    }

    /// φ without input checks (finite inputs give finite outputs: positions and speeds are
    /// clamped to ±`STATE_MAGNITUDE_BOUND` (10⁶) first). Pure.
    #[inline]
    pub fn phi_unchecked(&self, ego: &State, npc: &State) -> [f32; FEATURES] {
        self.map
            .eval(&self.road, ego, npc, sincos(ego.heading), None)
    }

    /// φ and its Jacobian `∂φ_i/∂x_j` with respect to the ego state `[x, y, θ, v]` (row i =
    /// feature). The road's nearest-piece choice is held fixed (the gradient is that of the
    /// active branch; the features are continuous but not differentiable where the nearest
    /// lane or border switches).
    ///
    /// # Errors
    /// As [`Features::phi`].
    pub fn gradient(
        &self,
        ego: &State,
        action: &Action,
        npc: &State,
    ) -> Result<([f32; FEATURES], [[f32; STATE_DIM]; FEATURES])> {
        self.map.gradient(&self.road, ego, action, npc)
    }
}

impl FeatureMap {
    /// A placeholder map (constants for a 1 m/s speed limit, the `1/σ²` zero) that objects
    /// built in place start from before they are filled ([`crate::road::Road::BLANK`]); not
    /// a map to evaluate.
    pub const BLANK: FeatureMap = FeatureMap {
        cfg: FeatureConfig::with_speed_limit(1.0),
        inv: InverseSquares {
            lane: 0.0,
            long: 0.0,
            lat: 0.0,
        },
    };

    /// The map of constants `cfg`.
    ///
    /// # Errors
    /// As [`FeatureConfig::validate`].
    pub fn new(cfg: FeatureConfig) -> Result<FeatureMap> {
        cfg.validate()?;
        Ok(FeatureMap {
            cfg,
            inv: InverseSquares::of(&cfg),
        })
    }

    /// The map of the default constants for the speed limit `v_max` (m/s) of a world's road
    /// ([`FeatureConfig::with_speed_limit`]): the map of [`Features::new`].
    ///
    /// # Errors
    /// As [`FeatureConfig::validate`] (e.g. a non-positive or non-finite `v_max`).
    pub fn for_speed_limit(v_max: f32) -> Result<FeatureMap> {
        FeatureMap::new(FeatureConfig::with_speed_limit(v_max))
    }

    /// The constants.
    pub const fn config(&self) -> &FeatureConfig {
        &self.cfg
    }

    /// φ and `∂φ/∂x` on `road`, as [`Features::gradient`].
    ///
    /// # Errors
    /// As [`Features::phi`].
    pub fn gradient(
        &self,
        road: &Road,
        ego: &State,
        action: &Action,
        npc: &State,
    ) -> Result<([f32; FEATURES], [[f32; STATE_DIM]; FEATURES])> {
        self.gradient_at(road, ego, action, npc, sincos(ego.heading))
    }

    /// [`FeatureMap::gradient`] given `heading = sincos(ego.heading)` (bit-identical when it
    /// is): a rollout passes it on to the next step
    /// ([`crate::sim::vehicle::step_with_jacobian_at`]) instead of computing it twice.
    ///
    /// # Errors
    /// As [`Features::phi`].
    pub fn gradient_at(
        &self,
        road: &Road,
        ego: &State,
        action: &Action,
        npc: &State,
        heading: (f32, f32),
    ) -> Result<([f32; FEATURES], [[f32; STATE_DIM]; FEATURES])> {
        action.validate()?;
        npc.validate()?;
        self.gradient_at_checked(road, ego, npc, heading)
    }

    /// [`FeatureMap::gradient_at`] for an action and an `npc` the caller has already checked
    /// to be finite (a rollout: the action once per control interval, the NPC state as it is
    /// read): only `ego` is checked.
    ///
    /// # Errors
    /// [`crate::Error::NonFinite`] if a component of `ego` is NaN or infinite.
    pub(crate) fn gradient_at_checked(
        &self,
        road: &Road,
        ego: &State,
        npc: &State,
        heading: (f32, f32),
    ) -> Result<([f32; FEATURES], [[f32; STATE_DIM]; FEATURES])> {
        ego.validate()?;
        let mut jac = [[0.0f32; STATE_DIM]; FEATURES];
        let phi = self.eval(road, ego, npc, heading, Some(&mut jac));
        Ok((phi, jac))
    }

    /// φ(x, u) on `road`, as [`Features::phi`].
    ///
    /// # Errors
    /// [`crate::Error::NonFinite`] if a component of `ego`, `action` or `npc` is NaN or
    /// infinite.
    pub fn phi(
        &self,
        road: &Road,
        ego: &State,
        action: &Action,
        npc: &State,
    ) -> Result<[f32; FEATURES]> {
        ego.validate()?;
        action.validate()?;
        npc.validate()?;
        Ok(self.eval(road, ego, npc, sincos(ego.heading), None))
    }

    /// φ on `road` without input checks, as [`Features::phi_unchecked`]. Pure.
    #[inline]
    pub fn phi_on(&self, road: &Road, ego: &State, npc: &State) -> [f32; FEATURES] {
        self.eval(road, ego, npc, sincos(ego.heading), None)
    }

    /// φ (and `∂φ/∂x` into `jac`) with `(sh, ch) = sincos(ego.heading)` (the callers' value).
    ///
    /// **Cost.** The step's exponentials (one per border, the lane's, the collision's) are
    /// evaluated together in 4-wide vectors of one fixed array ([`exp`] element by element,
    /// the same bits as one call each; the loop vectorises), and the heading feature reuses
    /// `(sh, ch)` when `θ − θ_road` is `θ` bit for bit (a road direction of `+0`, e.g. the
    /// straight scenarios' lanes along +x): the same input, so the same `sincos` output.
    fn eval(
        &self,
        road: &Road,
        ego: &State,
        npc: &State,
        (sh, ch): (f32, f32),
        mut jac: Option<&mut [[f32; STATE_DIM]; FEATURES]>,
    ) -> [f32; FEATURES] {
        let (ego, npc) = (&bounded(ego), &bounded(npc));
        let c = &self.cfg;
        let p = ego.position();
        let q = road.query(p);
        let mut phi = [0.0f32; FEATURES];

        // The exponentials' arguments: `−½ d²/σ²` of the lane, the collision exponent, `−c2 d²`
        // per border (`f32::MAX` past the border count: `exp(−∞) = 0`, never read).
        let d = q.lane.distance;
        let inv_s2 = self.inv.lane;
        let (dx, dy) = (npc.x - ego.x, npc.y - ego.y);
        let dl = dx * ch + dy * sh;
        let dw = -dx * sh + dy * ch;
        let (il, iw) = (self.inv.long, self.inv.lat);
        let mut e = [0.0f32; EXPONENTIALS];
        e[LANE_EXP] = -0.5 * d * d * inv_s2;
        e[COLLISION_EXP] = -(0.5 * (dl * dl * il + dw * dw * iw));
        for (a, &db) in e.iter_mut().skip(BORDER_EXP).zip(&q.border) {
            *a = -(c.border_sharpness * db * db);
        }
        // Only the vectors holding a used slot (one for roads of at most two borders).
        let vectors = (BORDER_EXP + road.border_count()).div_ceil(EXP_LANES);
        for v in e.chunks_exact_mut(EXP_LANES).take(vectors) {
            for a in v.iter_mut() {
                *a = exp(*a);
            }
        }

        // 0: border penalty.
        for (b, &eb) in e
            .iter()
            .skip(BORDER_EXP)
            .enumerate()
            .take(road.border_count())
        {
            let off_nearest = !q.on_road && b == q.nearest_border;
            if off_nearest {
                phi[BORDER] += c.border_scale;
            } else {
                let e = c.border_scale * eb;
                phi[BORDER] += e;
                if let (Some(j), Some(closest)) = (jac.as_deref_mut(), q.border_closest.get(b)) {
                    // ∂(c1 e^{−c2 d²})/∂p = −2 c2 c1 e^{−c2 d²} d ∇d, d ∇d = p − closest.
                    let k = -2.0 * c.border_sharpness * e;
                    j[BORDER][0] += k * (p[0] - closest[0]);
                    j[BORDER][1] += k * (p[1] - closest[1]);
                }
            }
        }

        // 1: lane centre.
        phi[LANE] = e[LANE_EXP];
        if let Some(j) = jac.as_deref_mut() {
            j[LANE][0] = -phi[LANE] * inv_s2 * (p[0] - q.lane.closest[0]);
            j[LANE][1] = -phi[LANE] * inv_s2 * (p[1] - q.lane.closest[1]);
        }

        // 2: speed.
        let dv = (ego.speed - c.speed_limit) / c.speed_scale;
        phi[SPEED] = dv * dv;
        if let Some(j) = jac.as_deref_mut() {
            j[SPEED][3] = 2.0 * dv / c.speed_scale;
        }

        // 3: heading alignment cos(θ − θ_road).
        // `sincos` returns exactly the bits of `sin` and `cos` (they are its outputs).
        let rel = ego.heading - q.lane.heading;
        let (s, cr) = if rel.to_bits() == ego.heading.to_bits() {
            (sh, ch)
        } else {
            sincos(rel)
        };
        phi[HEADING] = cr;
        if let Some(j) = jac.as_deref_mut() {
            j[HEADING][2] = -s;
            j[HEADING][0] = s * q.lane.heading_grad[0];
            j[HEADING][1] = s * q.lane.heading_grad[1];
        }

        // 4: collision Gaussian in the ego frame (`(sh, ch)`: bounding keeps the heading).
        let g = e[COLLISION_EXP];
        phi[COLLISION] = g;
        if let Some(j) = jac {
            // ∂dl/∂(x, y, θ) = (−cos, −sin, dw); ∂dw/∂(x, y, θ) = (sin, −cos, −dl).
            let (a, b) = (dl * il, dw * iw);
            j[COLLISION][0] = -g * (a * -ch + b * sh);
            j[COLLISION][1] = -g * (a * -sh + b * -ch);
            j[COLLISION][2] = -g * (a * dw + b * -dl);
        }
        phi
    }
}

/// Exponentials of one feature evaluation ([`FeatureMap::eval`]): the lane's, the
/// collision's, then one per border slot, padded to whole vectors of [`EXP_LANES`].
const EXPONENTIALS: usize = (BORDER_EXP + MAX_BORDERS).div_ceil(EXP_LANES) * EXP_LANES;
/// Width of one vector of exponentials (SSE2, Cortex-M: computed element by element).
const EXP_LANES: usize = 4;
/// Slot of the lane exponential.
const LANE_EXP: usize = 0;
/// Slot of the collision exponential.
const COLLISION_EXP: usize = 1;
/// Slot of border 0's exponential.
const BORDER_EXP: usize = 2;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;
    use core::f32::consts::{FRAC_PI_2, PI};

    fn feats(s: Scenario) -> Features {
        Features::new(&s.config()).unwrap()
    }

    /// The map a borrowed-road caller builds is the one `Features::new` holds, on every
    /// scenario; a bad speed limit is refused.
    #[test]
    fn map_for_speed_limit_is_that_of_features_new() {
        for s in Scenario::ALL {
            let c = s.config();
            let map = FeatureMap::for_speed_limit(c.speed_limit).unwrap();
            assert_eq!(&map, feats(s).map());
        }
        assert!(FeatureMap::for_speed_limit(f32::NAN).is_err());
        assert!(FeatureMap::for_speed_limit(0.0).is_err());
    }

    const FAR: State = State::new(1.0e4, 1.0e4, 0.0, 0.0);
    const U: Action = Action::new(0.0, 0.0);

    /// Regression (fuzz target ffi_features): huge finite states gave +inf/NaN features.
    #[test]
    fn huge_finite_states_give_finite_features() {
        let big = [1.0e34f32, -1.0e34, 3.0e38, -3.0e38, f32::MAX, -f32::MAX];
        for s in [Scenario::Overtaking, Scenario::Merge, Scenario::Roundabout] {
            let f = feats(s);
            for &a in &big {
                for &b in &big {
                    let ego = State::new(a, b, a, b);
                    let npc = State::new(b, a, 0.0, a);
                    let phi = f.phi(&ego, &U, &npc).unwrap();
                    assert!(phi.iter().all(|v| v.is_finite()), "{s:?} {a} {b}: {phi:?}");
                    let (g, jac) = f.gradient(&ego, &U, &npc).unwrap();
                    assert!(g.iter().all(|v| v.is_finite()));
                    assert!(jac.iter().flatten().all(|v| v.is_finite()), "{jac:?}");
                }
            }
        }
        // Inside the bound nothing changes: the speed feature keeps its closed form.
        let f = feats(Scenario::Overtaking);
        let v = 0.9 * STATE_MAGNITUDE_BOUND;
        let phi = f.phi(&State::new(10.0, 0.0, 0.0, v), &U, &FAR).unwrap();
        let want = ((v - 15.0) / 15.0).powi(2);
        assert!(
            (phi[SPEED] - want).abs() <= 1e-6 * want,
            "{} vs {want}",
            phi[SPEED]
        );
    }

    #[test]
    fn hand_computed_values_overtaking() {
        let f = feats(Scenario::Overtaking);
        // Ego at (10, 0.5), heading 0.1, 12 m/s; NPC 4 m ahead and 1 m to the left.
        let ego = State::new(10.0, 0.5, 0.1, 12.0);
        let npc = State::new(
            10.0 + 4.0 * 0.1f32.cos() - 0.1f32.sin(),
            0.5 + 4.0 * 0.1f32.sin() + 0.1f32.cos(),
            0.0,
            8.0,
        );
        let phi = f.phi(&ego, &U, &npc).unwrap();
        let border = (-(2.5f32 * 2.5)).exp() + (-(5.5f32 * 5.5)).exp();
        assert!((phi[BORDER] - border).abs() < 1e-6, "{}", phi[BORDER]);
        assert!((phi[LANE] - (-0.125f32).exp()).abs() < 1e-6);
        assert!((phi[SPEED] - (3.0f32 / 15.0).powi(2)).abs() < 1e-6);
        assert!((phi[HEADING] - 0.1f32.cos()).abs() < 1e-6);
        let want = (-0.5 * (16.0 / 9.0 + 1.0 / 1.44f32)).exp();
        assert!(
            (phi[COLLISION] - want).abs() < 1e-5,
            "{} {want}",
            phi[COLLISION]
        );
        // Off the road, beyond the lower kerb: the nearest border counts c1 = 1.
        let off = f.phi(&State::new(10.0, -5.0, 0.0, 12.0), &U, &FAR).unwrap();
        assert!((off[BORDER] - (1.0 + (-(11.0f32 * 11.0)).exp())).abs() < 1e-6);
        assert!(off[COLLISION] == 0.0);
    }

    #[test]
    fn hand_computed_values_roundabout_and_intersection() {
        // At the entry point (0, −20), heading 0, at the speed limit: island kerb 6 m away,
        // outer kerb 2 m, the western kerb ≈ 12.8 m (underflows), on the lane centre.
        let f = feats(Scenario::Roundabout);
        let phi = f.phi(&State::new(0.0, -20.0, 0.0, 10.0), &U, &FAR).unwrap();
        let border = (-36.0f32).exp() + (-4.0f32).exp();
        assert!((phi[BORDER] - border).abs() < 1e-7, "{}", phi[BORDER]);
        assert_eq!((phi[LANE], phi[SPEED]), (1.0, 0.0));
        assert!((phi[HEADING] - 1.0).abs() < 1e-6);
        // On the ring's east point (21, 0), heading north-east: 1 m outside the outer lane
        // centre, 7 m from the island, 1 m from the outer kerb; road direction +π/2.
        let phi = f.phi(&State::new(21.0, 0.0, 0.8, 5.0), &U, &FAR).unwrap();
        assert!((phi[BORDER] - ((-49.0f32).exp() + (-1.0f32).exp())).abs() < 1e-6);
        assert!((phi[LANE] - (-0.5f32).exp()).abs() < 1e-6);
        assert!((phi[SPEED] - 0.25).abs() < 1e-6);
        assert!((phi[HEADING] - (0.8f32 - FRAC_PI_2).cos()).abs() < 1e-5);
        // Intersection: in the box at (1, −1), 3 m from the SW and SE kerb corners' legs.
        let f = feats(Scenario::Intersection);
        let npc = State::new(2.0, -1.0, FRAC_PI_2, 8.0); // 1 m ahead of the ego
        let phi = f.phi(&State::new(1.0, -1.0, 0.0, 10.0), &U, &npc).unwrap();
        // Nearest points: SW (−4,−4): d² = 25+9; SE (4,−4): 9+9; NE (4,4): 9+25; NW 25+25.
        let want = (-34.0f32).exp() + (-18.0f32).exp() + (-34.0f32).exp() + (-50.0f32).exp();
        assert!((phi[BORDER] - want).abs() < 1e-9, "{}", phi[BORDER]);
        assert!((phi[LANE] - (-0.5f32).exp()).abs() < 1e-6); // 1 m from y = −2
        assert!((phi[COLLISION] - (-0.5f32 / 9.0).exp()).abs() < 1e-6);
    }

    #[test]
    fn heading_handles_wrap_on_the_ring() {
        let f = feats(Scenario::Roundabout);
        // At the ring's west point (−20, 0) the road runs south (−π/2, counter-clockwise).
        let p = [-20.0f32, 0.0];
        for k in -3..=3 {
            let th = -FRAC_PI_2 + 2.0 * PI * k as f32;
            let phi = f.phi(&State::new(p[0], p[1], th, 10.0), &U, &FAR).unwrap();
            assert!((phi[HEADING] - 1.0).abs() < 1e-4, "k {k}: {}", phi[HEADING]);
            let back = f
                .phi(&State::new(p[0], p[1], th + PI, 10.0), &U, &FAR)
                .unwrap();
            assert!((back[HEADING] + 1.0).abs() < 1e-4);
        }
    }

    #[test]
    fn features_finite_and_bounded_everywhere() {
        for s in Scenario::ALL {
            let f = feats(s);
            let n = f.road().border_count() as f32;
            for ix in -40..40 {
                for iy in -40..40 {
                    let ego = State::new(ix as f32 * 3.1, iy as f32 * 1.7, ix as f32 * 0.3, 30.0);
                    let npc = State::new(3.0, 1.0, 0.0, 0.0);
                    let phi = f.phi(&ego, &U, &npc).unwrap();
                    assert!(phi.iter().all(|v| v.is_finite()));
                    assert!(phi[BORDER] >= 0.0 && phi[BORDER] <= n + 1e-6);
                    assert!(
                        (0.0..=1.0).contains(&phi[LANE]) && (0.0..=1.0).contains(&phi[COLLISION])
                    );
                    assert!(phi[HEADING].abs() <= 1.0 + 1e-6);
                }
            }
        }
        let f = feats(Scenario::Merge);
        assert!(f
            .phi(&State::new(f32::NAN, 0.0, 0.0, 0.0), &U, &FAR)
            .is_err());
        assert!(f
            .phi(
                &State::new(0.0, 0.0, 0.0, 0.0),
                &Action::new(f32::INFINITY, 0.0),
                &FAR
            )
            .is_err());
        assert!(f
            .phi(
                &State::new(0.0, 0.0, 0.0, 0.0),
                &U,
                &State::new(0.0, f32::NAN, 0.0, 0.0)
            )
            .is_err());
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let cases = [
            (
                Scenario::Overtaking,
                State::new(10.0, 1.2, 0.2, 11.0),
                State::new(14.0, 2.0, 0.0, 8.0),
            ),
            (
                Scenario::Merge,
                State::new(90.0, -2.7, 0.05, 12.0),
                State::new(93.0, 0.0, 0.0, 11.0),
            ),
            (
                Scenario::Intersection,
                State::new(-7.0, -1.5, 0.3, 5.0),
                State::new(-3.0, -3.0, 1.5, 8.0),
            ),
            (
                Scenario::Roundabout,
                State::new(12.0, 13.0, 2.5, 9.0),
                State::new(9.0, 17.0, 2.7, 8.0),
            ),
            (
                Scenario::Roundabout,
                State::new(-19.0, 3.0, -1.4, 9.0),
                State::new(-18.0, -1.0, -1.6, 8.0),
            ),
            (
                Scenario::FourLanes,
                State::new(50.0, 10.3, -0.2, 14.0),
                State::new(52.0, 9.0, 0.1, 8.0),
            ),
        ];
        for (s, ego, npc) in cases {
            let f = feats(s);
            let (phi, jac) = f.gradient(&ego, &U, &npc).unwrap();
            assert_eq!(phi, f.phi(&ego, &U, &npc).unwrap());
            let h = 1e-2f32;
            for j in 0..STATE_DIM {
                let mut a = ego.to_array();
                let mut b = ego.to_array();
                a[j] += h;
                b[j] -= h;
                let pa = f.phi(&State::from_array(a), &U, &npc).unwrap();
                let pb = f.phi(&State::from_array(b), &U, &npc).unwrap();
                for i in 0..FEATURES {
                    let fd = (pa[i] - pb[i]) / (2.0 * h);
                    let tol = 2e-3 + 2e-2 * fd.abs();
                    assert!(
                        (fd - jac[i][j]).abs() < tol,
                        "{s:?} φ{i}/x{j}: fd {fd} analytic {}",
                        jac[i][j]
                    );
                }
            }
        }
    }

    use crate::math::trig::{cos, sin};

    /// `exp(−x)` (the old evaluation's helper).
    fn exp_neg(x: f32) -> f32 {
        exp(-x)
    }

    /// The feature evaluation before the fast paths (verbatim, over the old road query).
    fn reference_eval(
        f: &Features,
        ego: &State,
        npc: &State,
        mut jac: Option<&mut [[f32; STATE_DIM]; FEATURES]>,
    ) -> [f32; FEATURES] {
        let (ego, npc) = (&bounded(ego), &bounded(npc));
        let c = f.config();
        let p = ego.position();
        let q = crate::road::reference::road_query(&f.road, p);
        let mut phi = [0.0f32; FEATURES];

        // 0: border penalty.
        for b in 0..f.road.border_count() {
            let d = q.border[b];
            let off_nearest = !q.on_road && b == q.nearest_border;
            if off_nearest {
                phi[BORDER] += c.border_scale;
            } else {
                let e = c.border_scale * exp_neg(c.border_sharpness * d * d);
                phi[BORDER] += e;
                if let Some(j) = jac.as_deref_mut() {
                    // ∂(c1 e^{−c2 d²})/∂p = −2 c2 c1 e^{−c2 d²} d ∇d, d ∇d = p − closest.
                    let k = -2.0 * c.border_sharpness * e;
                    j[BORDER][0] += k * (p[0] - q.border_closest[b][0]);
                    j[BORDER][1] += k * (p[1] - q.border_closest[b][1]);
                }
            }
        }

        // 1: lane centre.
        let d = q.lane.distance;
        let inv_s2 = 1.0 / (c.lane_sigma * c.lane_sigma);
        phi[LANE] = exp(-0.5 * d * d * inv_s2);
        if let Some(j) = jac.as_deref_mut() {
            j[LANE][0] = -phi[LANE] * inv_s2 * (p[0] - q.lane.closest[0]);
            j[LANE][1] = -phi[LANE] * inv_s2 * (p[1] - q.lane.closest[1]);
        }

        // 2: speed.
        let dv = (ego.speed - c.speed_limit) / c.speed_scale;
        phi[SPEED] = dv * dv;
        if let Some(j) = jac.as_deref_mut() {
            j[SPEED][3] = 2.0 * dv / c.speed_scale;
        }

        // 3: heading alignment cos(θ − θ_road).
        let rel = ego.heading - q.lane.heading;
        phi[HEADING] = cos(rel);
        if let Some(j) = jac.as_deref_mut() {
            let s = sin(rel);
            j[HEADING][2] = -s;
            j[HEADING][0] = s * q.lane.heading_grad[0];
            j[HEADING][1] = s * q.lane.heading_grad[1];
        }

        // 4: collision Gaussian in the ego frame.
        let (ch, sh) = (cos(ego.heading), sin(ego.heading));
        let (dx, dy) = (npc.x - ego.x, npc.y - ego.y);
        let dl = dx * ch + dy * sh;
        let dw = -dx * sh + dy * ch;
        let (il, iw) = (
            1.0 / (c.collision_sigma_long * c.collision_sigma_long),
            1.0 / (c.collision_sigma_lat * c.collision_sigma_lat),
        );
        let g = exp_neg(0.5 * (dl * dl * il + dw * dw * iw));
        phi[COLLISION] = g;
        if let Some(j) = jac {
            // ∂dl/∂(x, y, θ) = (−cos, −sin, dw); ∂dw/∂(x, y, θ) = (sin, −cos, −dl).
            let (a, b) = (dl * il, dw * iw);
            j[COLLISION][0] = -g * (a * -ch + b * sh);
            j[COLLISION][1] = -g * (a * -sh + b * -ch);
            j[COLLISION][2] = -g * (a * dw + b * -dl);
        }
        phi
    }

    /// `phi_unchecked` and `gradient` return exactly the bits of the old evaluation
    /// ([`reference_eval`]) for random states of every scenario (on and off the road, any
    /// heading, NPC near and far) and for huge inputs.
    #[test]
    fn eval_bit_identical_to_reference() {
        let mut rng = crate::rng::Rng::from_seed(3);
        let bits = |phi: [f32; FEATURES], jac: [[f32; STATE_DIM]; FEATURES]| {
            let mut out = [0u32; FEATURES * (STATE_DIM + 1)];
            for (o, v) in out.iter_mut().zip(phi.iter().chain(jac.iter().flatten())) {
                *o = v.to_bits();
            }
            out
        };
        for s in Scenario::ALL {
            let f = feats(s);
            for k in 0..20_000 {
                let ego = if k % 50 == 0 {
                    let big = [1.0e34f32, -3.0e38, 2.0e6, -0.0][k / 50 % 4];
                    State::new(big, -big, big, big)
                } else {
                    State::new(
                        rng.uniform_in(-80.0, 520.0),
                        rng.uniform_in(-60.0, 60.0),
                        rng.uniform_in(-20.0, 20.0),
                        rng.uniform_in(-5.0, 40.0),
                    )
                };
                let npc = State::new(
                    ego.x + rng.uniform_in(-15.0, 15.0),
                    ego.y + rng.uniform_in(-6.0, 6.0),
                    rng.uniform_in(-4.0, 4.0),
                    rng.uniform_in(0.0, 20.0),
                );
                let (phi, jac) = f.gradient(&ego, &U, &npc).unwrap();
                let mut want_jac = [[0.0f32; STATE_DIM]; FEATURES];
                let want = reference_eval(&f, &ego, &npc, Some(&mut want_jac));
                assert_eq!(
                    bits(phi, jac),
                    bits(want, want_jac),
                    "{s:?} {ego:?} {npc:?}"
                );
                let plain = f.phi_unchecked(&ego, &npc);
                let want = reference_eval(&f, &ego, &npc, None);
                assert_eq!(
                    plain.map(f32::to_bits),
                    want.map(f32::to_bits),
                    "{s:?} {ego:?}"
                );
            }
        }
    }

    #[test]
    fn scenario_features_shortcut() {
        let ego = State::new(0.0, 0.0, 0.0, 10.0);
        let a = Scenario::Intersection.features(&ego, &U, &FAR).unwrap();
        let b = feats(Scenario::Intersection).phi(&ego, &U, &FAR).unwrap();
        assert_eq!(a, b);
    }
}

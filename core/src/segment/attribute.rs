//! Attribute functions (thesis §5.7, after Buchin et al. 2011): a value at every sample of a
//! trajectory that a criterion looks at. Three attributes are computed from the states
//! `[x, y, heading, speed]` (m, m, rad, m/s) of a trajectory sampled at a fixed step `dt` (s):
//!
//! - **speed** `v_t` (m/s): the state's speed component;
//! - **heading** `θ_t` (rad), **unwrapped over time**: `θ_0 = wrap(h_0)` and
//!   `θ_t = θ_{t−1} + wrap(h_t − h_{t−1})`, where `wrap` maps an angle into `[−π, π)`. So a
//!   car driving straight along heading ±π has a constant heading attribute, and a range
//!   criterion never sees the artificial 2π jump of a raw `max − min` across ±π. The step
//!   between two samples is taken to be the shortest rotation (|Δh| ≤ π per step);
//! - **curvature** `κ_t` (1/m): heading change per distance travelled,
//!   `κ_t = wrap(h_t − h_{t−1}) / max(‖p_t − p_{t−1}‖, v_min·dt)` for `t ≥ 1`, and
//!   `κ_0 = κ_1` (`κ_0 = 0` for a one-sample trajectory). The floor `v_min·dt` (the distance
//!   covered in one step at the *curvature minimum speed* `v_min`, m/s) keeps the value
//!   bounded when the car is (nearly) standing: below `v_min` the attribute degrades
//!   gracefully to the turning angle per step divided by `v_min·dt`, instead of blowing up as
//!   `Δh / 0`. Above `v_min` it is the geometric curvature of the sampled path.
//!
//! All values are finite for finite input (curvature is clamped to `±f32::MAX`), so range
//! criteria never compare NaN.

use crate::{Error, Result};
use core::f32::consts::{PI, TAU};

/// Number of components of a trajectory state `[x, y, heading, speed]`.
pub const STATE_DIM: usize = 4;

/// One trajectory sample `[x (m), y (m), heading (rad), speed (m/s)]`.
pub type State = [f32; STATE_DIM];

/// Number of attribute functions ([`Attribute::ALL`]).
pub const ATTRIBUTE_COUNT: usize = 3;

/// The values of all attributes at one sample, indexed by [`Attribute::index`]:
/// `[speed (m/s), unwrapped heading (rad), curvature (1/m)]`.
pub type AttributeValues = [f32; ATTRIBUTE_COUNT];

/// Default curvature minimum speed `v_min` (m/s) used by the curvature floor `v_min·dt`.
pub const DEFAULT_CURVATURE_MIN_SPEED: f32 = 0.5;

/// An attribute function of thesis §5.7 (Buchin et al.'s "attribute function").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Attribute {
    /// Speed `v_t` (m/s).
    Speed = 0,
    /// Heading `θ_t` (rad), unwrapped over time.
    Heading = 1,
    /// Curvature `κ_t` (1/m), heading change per distance travelled.
    Curvature = 2,
}

impl Attribute {
    /// All attributes, in index order.
    pub const ALL: [Attribute; ATTRIBUTE_COUNT] =
        [Attribute::Speed, Attribute::Heading, Attribute::Curvature];

    /// Position of this attribute in an [`AttributeValues`] array.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// `a` mapped into `[−π, π)`, for `a ∈ (−2π, 2π)`.
fn wrap_step(a: f32) -> f32 {
    if a >= PI {
        a - TAU
    } else if a < -PI {
        a + TAU
    } else {
        a
    }
}

/// `h` reduced into `[−π, π)` (exact for |h| < π; IEEE remainder otherwise).
fn wrap_angle(h: f32) -> f32 {
    if (-PI..PI).contains(&h) {
        // Same bits as the general path (the IEEE remainder of |h| < π by 2π is h).
        h
    } else {
        wrap_step(libm::remainderf(h, TAU))
    }
}

/// Shortest signed rotation (rad, in `[−π, π)`) from heading `a` to heading `b`.
fn heading_step(a: f32, b: f32) -> f32 {
    wrap_step(wrap_angle(b) - wrap_angle(a))
}

/// Checks a trajectory and the sampling parameters used by the attribute functions.
///
/// # Errors
/// - [`Error::Empty`] if `states` is empty;
/// - [`Error::NonFinite`] if `dt`, `curvature_min_speed` or any state component is NaN or ±∞;
/// - [`Error::InvalidArgument`] if `dt ≤ 0`, `curvature_min_speed ≤ 0`, or the floor
///   `curvature_min_speed·dt` is not a positive normal `f32`.
pub fn validate_trajectory(states: &[State], dt: f32, curvature_min_speed: f32) -> Result<()> {
    if states.is_empty() {
        return Err(Error::Empty);
    }
    validate_sampling(dt, curvature_min_speed)?;
    if states.iter().all(|s| s.iter().all(|v| v.is_finite())) {
        Ok(())
    } else {
        Err(Error::NonFinite)
    }
}

/// Checks `dt` (s) and `curvature_min_speed` (m/s); see [`validate_trajectory`].
pub fn validate_sampling(dt: f32, curvature_min_speed: f32) -> Result<()> {
    if !dt.is_finite() || !curvature_min_speed.is_finite() {
        return Err(Error::NonFinite);
    }
    let floor = curvature_min_speed * dt;
    if dt <= 0.0 || curvature_min_speed <= 0.0 || !floor.is_normal() {
        return Err(Error::InvalidArgument);
    }
    Ok(())
}

/// Streams the [`AttributeValues`] of a trajectory, one sample at a time, in O(1) memory.
///
/// Created by [`AttributeStream::new`], which validates the trajectory; afterwards the stream
/// yields exactly `states.len()` values.
#[derive(Clone, Debug)]
pub struct AttributeStream<'a> {
    states: &'a [State],
    floor: f32,
    next: usize,
    heading: f32,
    curvature: bool,
}

impl<'a> AttributeStream<'a> {
    /// A stream over `states` sampled every `dt` seconds, with curvature floor
    /// `curvature_min_speed·dt` (m). Errors as [`validate_trajectory`].
    pub fn new(states: &'a [State], dt: f32, curvature_min_speed: f32) -> Result<Self> {
        validate_trajectory(states, dt, curvature_min_speed)?;
        Ok(Self::new_unchecked(states, dt, curvature_min_speed))
    }

    /// Same as [`new`](Self::new) for input already validated.
    pub(crate) fn new_unchecked(states: &'a [State], dt: f32, curvature_min_speed: f32) -> Self {
        AttributeStream {
            states,
            floor: curvature_min_speed * dt,
            next: 0,
            heading: 0.0,
            curvature: true,
        }
    }

    /// This stream with the curvature attribute computed only if `on` (else it yields 0 for
    /// it): a criterion that ignores curvature saves the distance of every step (`hypotf`,
    /// which computes in double precision: software arithmetic on a Cortex-M4F).
    pub(crate) fn with_curvature(mut self, on: bool) -> Self {
        self.curvature = on;
        self
    }

    /// Curvature of the step from sample `t−1` to `t` (`t ≥ 1`) that turns by `turn` rad, in
    /// 1/m.
    fn curvature(&self, turn: f32, prev: &State, cur: &State) -> f32 {
        if !self.curvature {
            return 0.0;
        }
        let ds = libm::hypotf(cur[0] - prev[0], cur[1] - prev[1]);
        let k = turn / ds.max(self.floor);
        k.clamp(-f32::MAX, f32::MAX)
    }
}

impl Iterator for AttributeStream<'_> {
    type Item = AttributeValues;

    fn next(&mut self) -> Option<AttributeValues> {
        let t = self.next;
        let cur = self.states.get(t)?;
        let kappa = if t == 0 {
            self.heading = wrap_angle(cur[2]);
            match self.states.get(1) {
                Some(s1) => self.curvature(heading_step(cur[2], s1[2]), cur, s1),
                None => 0.0,
            }
        } else {
            let prev = self.states.get(t - 1)?;
            let turn = heading_step(prev[2], cur[2]);
            self.heading += turn;
            self.curvature(turn, prev, cur)
        };
        self.next = t + 1;
        Some([cur[3], self.heading, kappa])
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.states.len().saturating_sub(self.next);
        (left, Some(left))
    }
}

/// Writes the attribute values of every sample of `states` to `out` (`out.len() ==
/// states.len()`): speed, unwrapped heading and curvature as defined in the module docs.
///
/// # Errors
/// As [`validate_trajectory`], plus [`Error::DimensionMismatch`] if `out.len() !=
/// states.len()`. `out` is unchanged on error.
pub fn attribute_values(
    states: &[State],
    dt: f32,
    curvature_min_speed: f32,
    out: &mut [AttributeValues],
) -> Result<()> {
    let stream = AttributeStream::new(states, dt, curvature_min_speed)?;
    if out.len() != states.len() {
        return Err(Error::DimensionMismatch);
    }
    for (o, v) in out.iter_mut().zip(stream) {
        *o = v;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(states: &[State], dt: f32) -> Vec<AttributeValues> {
        let mut out = vec![[0.0; 3]; states.len()];
        attribute_values(states, dt, DEFAULT_CURVATURE_MIN_SPEED, &mut out).unwrap();
        out
    }

    #[test]
    fn heading_unwraps_across_pi() {
        // Headings oscillating across ±π: raw values jump by ~2π, unwrapped ones by 0.02.
        let raw = [3.13f32, -3.13, 3.12, -3.12, 3.135];
        let states: Vec<State> = raw.iter().map(|&h| [0.0, 0.0, h, 1.0]).collect();
        let v = values(&states, 0.1);
        let (mut lo, mut hi) = (f32::MAX, f32::MIN);
        for x in &v {
            lo = lo.min(x[1]);
            hi = hi.max(x[1]);
        }
        // Independent: the true angles along the shortest rotations, 2π − |h| for the negative ones.
        let truth: Vec<f64> = vec![
            3.13,
            2.0 * core::f64::consts::PI - 3.13,
            3.12,
            2.0 * core::f64::consts::PI - 3.12,
            3.135,
        ];
        for (x, t) in v.iter().zip(&truth) {
            assert!((x[1] as f64 - t).abs() < 1e-5, "{} vs {}", x[1], t);
        }
        assert!(hi - lo < 0.05, "unwrapped range {}", hi - lo);
    }

    #[test]
    fn heading_unwrap_accumulates_full_turns() {
        // A car turning left at a constant 0.5 rad per step for 40 steps (more than 3 turns):
        // raw headings wrapped into [−π, π), unwrapped ones must be 0.5·t exactly-ish.
        let states: Vec<State> = (0..40)
            .map(|t| {
                let a = 0.5 * t as f64;
                let w = (a + core::f64::consts::PI).rem_euclid(2.0 * core::f64::consts::PI)
                    - core::f64::consts::PI;
                [0.0, 0.0, w as f32, 2.0]
            })
            .collect();
        let v = values(&states, 0.1);
        for (t, x) in v.iter().enumerate() {
            assert!((x[1] - 0.5 * t as f32).abs() < 1e-3, "t={t}: {}", x[1]);
        }
    }

    #[test]
    fn curvature_of_a_circle() {
        // Circle of radius R driven at speed v: heading advances v·dt/R per step, chord length
        // 2R·sin(v·dt/(2R)). Curvature = Δθ / chord → 1/R as dt → 0.
        let (r, v, dt) = (20.0f64, 10.0f64, 0.1f64);
        let states: Vec<State> = (0..30)
            .map(|t| {
                let a = v * dt * t as f64 / r;
                [
                    (r * a.sin()) as f32,
                    (r - r * a.cos()) as f32,
                    a as f32,
                    v as f32,
                ]
            })
            .collect();
        let vals = values(&states, dt as f32);
        let dth = v * dt / r;
        let expect = dth / (2.0 * r * (dth / 2.0).sin());
        for x in &vals {
            assert!(
                (x[2] as f64 - expect).abs() < 1e-4,
                "{} vs {}",
                x[2],
                expect
            );
            assert!((x[0] as f64 - v).abs() < 1e-6);
        }
        // Turning right gives negative curvature.
        let mirrored: Vec<State> = states.iter().map(|s| [s[0], -s[1], -s[2], s[3]]).collect();
        let m = values(&mirrored, dt as f32);
        assert!((m[5][2] as f64 + expect).abs() < 1e-4);
    }

    #[test]
    fn curvature_is_bounded_when_standing() {
        // Standing still while the heading rotates 0.1 rad per step: floor v_min·dt applies.
        let dt = 0.2f32;
        let states: Vec<State> = (0..5).map(|t| [1.0, 1.0, 0.1 * t as f32, 0.0]).collect();
        let v = values(&states, dt);
        let expect = 0.1 / (DEFAULT_CURVATURE_MIN_SPEED * dt);
        for x in &v {
            assert!((x[2] - expect).abs() < 1e-4, "{}", x[2]);
        }
        // Huge coordinates and headings stay finite.
        let wild = [[3e38, -3e38, 3e38, 1.0], [-3e38, 3e38, -3e38, -1.0]];
        for x in values(&wild, 1e-3) {
            assert!(x.iter().all(|c| c.is_finite()));
        }
    }

    #[test]
    fn bad_input_is_rejected_and_output_unchanged() {
        let good = [[0.0f32, 0.0, 0.0, 1.0]; 3];
        let mut out = [[7.0f32; 3]; 3];
        let before = out;
        let mut nan = good;
        nan[1][2] = f32::NAN;
        assert_eq!(
            attribute_values(&nan, 0.1, 0.5, &mut out),
            Err(Error::NonFinite)
        );
        assert_eq!(
            attribute_values(&[], 0.1, 0.5, &mut out[..0]),
            Err(Error::Empty)
        );
        assert_eq!(
            attribute_values(&good, 0.0, 0.5, &mut out),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            attribute_values(&good, -1.0, 0.5, &mut out),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            attribute_values(&good, f32::NAN, 0.5, &mut out),
            Err(Error::NonFinite)
        );
        assert_eq!(
            attribute_values(&good, 0.1, 0.0, &mut out),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            attribute_values(&good, 1e-30, 1e-30, &mut out),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            attribute_values(&good, 0.1, 0.5, &mut out[..2]),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(out, before);
    }

    #[test]
    fn stream_has_exact_length() {
        let s = [[0.0f32, 0.0, 0.0, 1.0]; 7];
        let st = AttributeStream::new(&s, 0.1, 0.5).unwrap();
        assert_eq!(st.size_hint(), (7, Some(7)));
        assert_eq!(st.count(), 7);
        let one = [[0.0f32, 0.0, 1.0, 1.0]];
        assert_eq!(values(&one, 0.1), vec![[1.0, 1.0, 0.0]]);
    }
}

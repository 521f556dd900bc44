//! Criteria (thesis §5.7, Buchin et al. 2011): a rule that says whether a segment is
//! homogeneous enough to be kept whole.
//!
//! The **range criterion** on attribute `a` with tolerance `ε ≥ 0` holds on a segment when
//! `max_{t∈seg} a_t − min_{t∈seg} a_t ≤ ε` — this pins down the thesis' "split when the
//! attribute changes by more than ε" (§5.7) as Buchin et al.'s range criterion. A
//! [`Criterion`] is the **conjunction** of the range criteria of the enabled attributes; a joint
//! segmentation of a pair uses the conjunction of that criterion on both trajectories.
//!
//! Every range criterion is **decreasing monotone** (if it holds on a segment it holds on every
//! sub-segment: the range of a subset is never larger), and a conjunction of decreasing
//! monotone criteria is decreasing monotone. That is what makes the greedy scan of
//! [`segmentation`](super::segmentation) optimal.

use super::attribute::Attribute;
use super::attribute::{
    validate_sampling, AttributeValues, ATTRIBUTE_COUNT, DEFAULT_CURVATURE_MIN_SPEED,
};
use crate::{Error, Result};

/// Conjunction of range criteria `max − min ≤ ε_a`, one per enabled attribute (thesis §5.7).
///
/// `epsilon[a.index()]` is `Some(ε_a)` (in the attribute's unit: m/s, rad, 1/m) to enable the
/// range criterion on attribute `a`, or `None` to ignore that attribute. With no attribute
/// enabled the criterion always holds (one segment). `curvature_min_speed` (m/s) is the `v_min`
/// of the curvature attribute (see [`attribute`](super::attribute)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Criterion {
    /// Per-attribute tolerance ε (≥ 0; `+∞` accepts any range) or `None` (attribute off).
    pub epsilon: [Option<f32>; ATTRIBUTE_COUNT],
    /// `v_min` (m/s, > 0) of the curvature floor `v_min·dt`.
    pub curvature_min_speed: f32,
}

impl Default for Criterion {
    fn default() -> Self {
        Criterion::none()
    }
}

impl Criterion {
    /// The empty conjunction (every attribute off; holds on every segment), with
    /// [`DEFAULT_CURVATURE_MIN_SPEED`].
    pub const fn none() -> Criterion {
        Criterion {
            epsilon: [None; ATTRIBUTE_COUNT],
            curvature_min_speed: DEFAULT_CURVATURE_MIN_SPEED,
        }
    }

    /// This criterion with the range criterion `max − min ≤ epsilon` on `attribute` added
    /// (replacing any previous tolerance for it).
    pub const fn with(mut self, attribute: Attribute, epsilon: f32) -> Criterion {
        self.epsilon[attribute.index()] = Some(epsilon);
        self
    }

    /// Checks the tolerances and `curvature_min_speed` (with a sampling step `dt`, s).
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN tolerance, [`Error::InvalidArgument`] for a negative
    /// one; otherwise as [`validate_sampling`].
    pub fn validate(&self, dt: f32) -> Result<()> {
        for e in self.epsilon.iter().flatten() {
            if e.is_nan() {
                return Err(Error::NonFinite);
            }
            if *e < 0.0 {
                return Err(Error::InvalidArgument);
            }
        }
        validate_sampling(dt, self.curvature_min_speed)
    }

    /// Whether the conjunction holds for a segment whose attribute minima and maxima are
    /// `min` and `max`: `max_a − min_a ≤ ε_a` for every enabled attribute `a`.
    pub fn holds_for_range(&self, min: &AttributeValues, max: &AttributeValues) -> bool {
        self.epsilon
            .iter()
            .zip(min.iter().zip(max))
            .all(|(e, (lo, hi))| match e {
                Some(e) => *hi - *lo <= *e,
                None => true,
            })
    }

    /// Whether the conjunction holds on a segment given by its attribute values (a direct
    /// O(len) evaluation; an empty segment trivially satisfies it).
    pub fn holds_on(&self, values: &[AttributeValues]) -> bool {
        let mut w = match values.first() {
            Some(v) => RangeWindow::start(v),
            None => return true,
        };
        for v in values {
            w.push(v);
        }
        self.holds_for_range(&w.min, &w.max)
    }

    /// The criterion with every enabled tolerance relaxed towards `full_range`:
    /// `ε_a(t) = ε_a + t·max(0, r_a − ε_a)`, `t ∈ [0, 1]` (clamped; NaN counts as 0). At `t = 1` every enabled
    /// attribute tolerates the range `r_a` of the whole trajectory (pair), so one segment is
    /// valid; the relaxed tolerances never decrease in `t`. Used by the bisection on ε that
    /// meets a maximum number of segments.
    pub fn relaxed(&self, t: f32, full_range: &AttributeValues) -> Criterion {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let mut out = *self;
        for (e, r) in out.epsilon.iter_mut().zip(full_range) {
            if let Some(e) = e {
                *e = if t >= 1.0 {
                    (*e).max(*r)
                } else {
                    relax_tolerance(*e, *r, t)
                };
            }
        }
        out
    }
}

/// One tolerance of [`Criterion::relaxed`] below full relaxation: `ε + t·max(0, r − ε)` for
/// `t ∈ [0, 1)` in this operation order (a finite `ε`; `+∞` stays). Non-decreasing in `t`
/// (every rounding is monotone), which the segmentation's search over `t` relies on.
pub(crate) fn relax_tolerance(e: f32, r: f32, t: f32) -> f32 {
    if e.is_finite() {
        // Both terms are finite, so the sum is finite or +∞ (clamped to f32::MAX, still ≤
        // the t = 1 value max(ε, r) because that exceeds it).
        let gap = (r - e).clamp(0.0, f32::MAX);
        (e + t * gap).min(f32::MAX).max(e)
    } else {
        e
    }
}

/// Running minimum and maximum of every attribute over a growing segment (O(1) per sample).
/// Because the greedy scan only ever appends samples, two scalars per attribute suffice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeWindow {
    /// Per-attribute minimum over the window.
    pub min: AttributeValues,
    /// Per-attribute maximum over the window.
    pub max: AttributeValues,
}

impl RangeWindow {
    /// A window holding one sample.
    pub fn start(v: &AttributeValues) -> RangeWindow {
        RangeWindow { min: *v, max: *v }
    }

    /// Adds a sample.
    pub fn push(&mut self, v: &AttributeValues) {
        for a in 0..ATTRIBUTE_COUNT {
            self.min[a] = self.min[a].min(v[a]);
            self.max[a] = self.max[a].max(v[a]);
        }
    }

    /// Whether `criterion` would still hold after adding `v`.
    pub fn holds_with(&self, criterion: &Criterion, v: &AttributeValues) -> bool {
        let mut w = *self;
        w.push(v);
        criterion.holds_for_range(&w.min, &w.max)
    }

    /// Per-attribute range `max − min` of the window (the quantity the range criterion
    /// compares with ε).
    pub fn range(&self) -> AttributeValues {
        let mut r = [0.0; ATTRIBUTE_COUNT];
        for a in 0..ATTRIBUTE_COUNT {
            r[a] = self.max[a] - self.min[a];
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_conjunction() {
        let c = Criterion::none()
            .with(Attribute::Speed, 1.0)
            .with(Attribute::Heading, 0.1);
        assert!(c.holds_on(&[[0.0, 0.0, 100.0], [1.0, 0.1, -100.0]]));
        assert!(!c.holds_on(&[[0.0, 0.0, 0.0], [1.01, 0.0, 0.0]]));
        assert!(!c.holds_on(&[[0.0, 0.0, 0.0], [0.0, 0.11, 0.0]]));
        assert!(Criterion::none().holds_on(&[[0.0; 3], [1e30, -1e30, 1e30]]));
        // Decreasing monotone: every sub-window of a valid window is valid (exhaustive check).
        let vals: Vec<AttributeValues> = [0.0f32, 0.4, 0.9, 0.5, 0.1]
            .iter()
            .map(|&v| [v, 0.0, 0.0])
            .collect();
        let c = Criterion::none().with(Attribute::Speed, 0.9);
        for i in 0..vals.len() {
            for j in i + 1..=vals.len() {
                if c.holds_on(&vals[i..j]) {
                    for a in i..j {
                        for b in a + 1..=j {
                            assert!(c.holds_on(&vals[a..b]));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn validate_rejects_bad_tolerances() {
        let ok = Criterion::none().with(Attribute::Speed, 0.0);
        assert_eq!(ok.validate(0.1), Ok(()));
        assert_eq!(
            ok.with(Attribute::Heading, -0.1).validate(0.1),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            ok.with(Attribute::Heading, f32::NAN).validate(0.1),
            Err(Error::NonFinite)
        );
        // +∞ accepts every range (a relaxed criterion can reach it when a range overflows).
        let inf = ok.with(Attribute::Heading, f32::INFINITY);
        assert_eq!(inf.validate(0.1), Ok(()));
        assert!(inf.holds_for_range(&[0.0, -3e38, 0.0], &[0.0, 3e38, 0.0]));
        assert_eq!(
            ok.with(Attribute::Heading, f32::NEG_INFINITY).validate(0.1),
            Err(Error::InvalidArgument)
        );
        let mut c = ok;
        c.curvature_min_speed = 0.0;
        assert_eq!(c.validate(0.1), Err(Error::InvalidArgument));
    }

    #[test]
    fn relaxation_is_monotone_and_reaches_full_range() {
        let c = Criterion::none()
            .with(Attribute::Speed, 0.5)
            .with(Attribute::Curvature, 0.0);
        let r = [3.0, 9.0, 0.2];
        let mut prev = c.relaxed(0.0, &r);
        assert_eq!(prev, c);
        for k in 1..=10 {
            let cur = c.relaxed(k as f32 / 10.0, &r);
            for a in 0..3 {
                match (prev.epsilon[a], cur.epsilon[a]) {
                    (Some(p), Some(q)) => assert!(q >= p),
                    (None, None) => {}
                    _ => panic!("enabled set changed"),
                }
            }
            prev = cur;
        }
        assert_eq!(prev.epsilon, [Some(3.0), None, Some(0.2)]);
    }
}

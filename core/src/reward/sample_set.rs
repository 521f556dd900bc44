//! A validated view of the posterior's particles (section 5.3): the samples `w_m`, their
//! weights `π_m`, the dimension `d` and the rationality `β` of the answer model (eq. 5.7),
//! checked once when the view is made, so that every acquisition, query choice and segment
//! choice of [`crate::query`] takes one [`SampleSet`] instead of re-checking
//! `(samples, weights, dim, beta)` itself.

use super::{check_beta, check_samples};
use crate::Result;

/// The particles of a posterior, checked: `1 ≤ d ≤ MAX_DIM`, `samples.len() = M·d` with
/// `M = weights.len() ≥ 1`, every value finite, weights non-negative with a positive finite
/// sum, `0 < β ≤ MAX_BETA`.
#[derive(Clone, Copy, Debug)]
pub struct SampleSet<'a> {
    samples: &'a [f32],
    weights: &'a [f32],
    dim: usize,
    beta: f32,
    total: f32,
}

impl<'a> SampleSet<'a> {
    /// Checks and views `M = weights.len()` samples of dimension `dim` (row-major `M × dim`)
    /// with rationality `beta`.
    ///
    /// Cost: one pass over the samples and weights.
    ///
    /// # Errors
    /// As [`check_samples`] and [`check_beta`]: [`crate::Error::InvalidArgument`] (dimension
    /// out of range, no samples, negative or zero-sum weights, `β` out of range),
    /// [`crate::Error::DimensionMismatch`], [`crate::Error::NonFinite`].
    pub fn new(samples: &'a [f32], weights: &'a [f32], dim: usize, beta: f32) -> Result<Self> {
        let (_, total) = check_samples(samples, weights, dim)?;
        check_beta(beta)?;
        Ok(SampleSet {
            samples,
            weights,
            dim,
            beta,
            total,
        })
    }

    /// The samples `w_m`, row-major `M × d`.
    pub fn samples(&self) -> &'a [f32] {
        self.samples
    }

    /// The weights `π_m` (not normalised; see [`SampleSet::total`]).
    pub fn weights(&self) -> &'a [f32] {
        self.weights
    }

    /// The feature dimension `d` (`≥ 1`; written `max(1)` so that the compiler sees a
    /// non-zero divisor and chunk size: no panic path in the firmware's link proof).
    pub fn dim(&self) -> usize {
        self.dim.max(1)
    }

    /// The number of samples `M` (`≥ 1`).
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Always `false` (a sample set has at least one sample); for symmetry with [`Self::len`].
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// The rationality `β` of the answer model.
    pub fn beta(&self) -> f32 {
        self.beta
    }

    /// The weight total `Σ_m π_m` (positive, finite), summed in index order.
    pub fn total(&self) -> f32 {
        self.total
    }

    /// The samples with their weights, `(w_m, π_m)` in index order.
    pub fn iter(&self) -> impl Iterator<Item = (&'a [f32], f32)> + 'a {
        self.samples
            .chunks_exact(self.dim.max(1))
            .zip(self.weights.iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    #[test]
    fn checks_once_and_exposes_the_total() {
        let s = [0.1f32, 0.2, -0.3, 0.4];
        let w = [1.0f32, 3.0];
        let set = SampleSet::new(&s, &w, 2, 2.0).unwrap();
        assert_eq!(
            (set.len(), set.dim(), set.beta(), set.total()),
            (2, 2, 2.0, 4.0)
        );
        let rows: std::vec::Vec<_> = set.iter().map(|(r, p)| (r.to_vec(), p)).collect();
        assert_eq!(rows, vec![(vec![0.1, 0.2], 1.0), (vec![-0.3, 0.4], 3.0)]);
        assert_eq!(
            SampleSet::new(&s, &w, 3, 1.0).err(),
            Some(Error::DimensionMismatch)
        );
        assert_eq!(
            SampleSet::new(&s, &w, 0, 1.0).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            SampleSet::new(&s, &w, 2, 0.0).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            SampleSet::new(&s, &w, 2, f32::NAN).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            SampleSet::new(&s, &[1.0, -1.0], 2, 1.0).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            SampleSet::new(&s, &[0.0, 0.0], 2, 1.0).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            SampleSet::new(&[f32::NAN; 4], &w, 2, 1.0).err(),
            Some(Error::NonFinite)
        );
        assert_eq!(
            SampleSet::new(&[], &[], 2, 1.0).err(),
            Some(Error::InvalidArgument)
        );
    }
}

//! The training set of the dynamics model (thesis section 4.2): tuples `((x_t, u_t), δx)` with
//! `δx = x_{t+1} − x_t` (the thesis prints `x_{t−1} − x_t`; the model predicts the change
//! *to* the next state), in a fixed-capacity buffer borrowed from the caller.
//!
//! The buffer is generic over where transitions come from: random-action and expert runs of a
//! simulator, logged vehicle data, or a synthetic system in a test.

use super::model::{copy_into, row, row_mut};
use crate::error::ensure_finite;
use crate::{Error, Result};

/// Dimensions and capacity of a [`Dataset`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DatasetLayout {
    /// State dimension `D` (entries of `x` and of `δx`).
    pub state_dim: usize,
    /// Action dimension `U`.
    pub action_dim: usize,
    /// Most transitions the buffer holds.
    pub capacity: usize,
}

impl DatasetLayout {
    /// Floats per stored transition, `D + U + D`.
    pub const fn row_floats(&self) -> usize {
        2 * self.state_dim + self.action_dim
    }

    /// Floats of storage the buffer needs, `capacity · (2D + U)` (saturating).
    pub const fn floats_needed(&self) -> usize {
        self.capacity.saturating_mul(self.row_floats())
    }

    /// # Errors
    /// [`Error::InvalidArgument`] if a dimension or the capacity is zero.
    pub fn validate(&self) -> Result<()> {
        if self.state_dim == 0 || self.action_dim == 0 || self.capacity == 0 {
            return Err(Error::InvalidArgument);
        }
        Ok(())
    }
}

/// A fixed-capacity buffer of transitions `(x, u, δx)` over caller storage.
///
/// Row `i` occupies `storage[i·(2D+U)..]` as `x (D) | u (U) | δx (D)`. Only finite values are
/// stored. The length is plain state ([`Dataset::len`]); [`Dataset::attach`] rebuilds the view
/// over saved storage.
#[derive(Debug)]
pub struct Dataset<'a> {
    layout: DatasetLayout,
    storage: &'a mut [f32],
    len: usize,
}

/// Largest magnitude of a stored value (state, action or state change; 10¹²). Beyond it the
/// normalisation's sums of squares over a full buffer could overflow `f32`, and training and
/// prediction would give infinities for finite data; such rows are rejected instead.
pub const MAX_MAGNITUDE: f32 = 1e12;

/// [`Error::NonFinite`] for NaN/∞, [`Error::InvalidArgument`] beyond [`MAX_MAGNITUDE`].
fn in_range(v: &[f32]) -> Result<()> {
    ensure_finite(v)?;
    if v.iter().any(|x| x.abs() > MAX_MAGNITUDE) {
        return Err(Error::InvalidArgument);
    }
    Ok(())
}

impl<'a> Dataset<'a> {
    /// An empty dataset over `storage`.
    ///
    /// # Errors
    /// [`DatasetLayout::validate`]'s errors; [`Error::BufferTooSmall`] if `storage` is shorter
    /// than [`DatasetLayout::floats_needed`].
    pub fn new(layout: DatasetLayout, storage: &'a mut [f32]) -> Result<Dataset<'a>> {
        Dataset::attach(layout, storage, 0)
    }

    /// Re-attaches storage that already holds `len` rows (written by an earlier view).
    ///
    /// # Errors
    /// As [`Dataset::new`]; [`Error::CapacityExceeded`] if `len > capacity`.
    pub fn attach(
        layout: DatasetLayout,
        storage: &'a mut [f32],
        len: usize,
    ) -> Result<Dataset<'a>> {
        layout.validate()?;
        if storage.len() < layout.floats_needed()
            || layout.capacity.checked_mul(layout.row_floats()).is_none()
        {
            return Err(Error::BufferTooSmall);
        }
        if len > layout.capacity {
            return Err(Error::CapacityExceeded);
        }
        Ok(Dataset {
            layout,
            storage,
            len,
        })
    }

    /// The layout.
    pub fn layout(&self) -> DatasetLayout {
        self.layout
    }

    /// Number of stored transitions.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` if no transition is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends the transition `(x, u, δx)`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong lengths, [`Error::NonFinite`] for NaN/∞,
    /// [`Error::InvalidArgument`] for a value of magnitude above [`MAX_MAGNITUDE`],
    /// [`Error::CapacityExceeded`] when full. The dataset is unchanged on error.
    pub fn push(&mut self, x: &[f32], u: &[f32], dx: &[f32]) -> Result<()> {
        let (d, a) = (self.layout.state_dim, self.layout.action_dim);
        if x.len() != d || u.len() != a || dx.len() != d {
            return Err(Error::DimensionMismatch);
        }
        for v in [x, u, dx] {
            in_range(v)?;
        }
        if self.len >= self.layout.capacity {
            return Err(Error::CapacityExceeded);
        }
        let rf = self.layout.row_floats();
        let row = row_mut(self.storage, self.len, rf);
        let (rx, rest) = row.split_at_mut_checked(d).ok_or(Error::BufferTooSmall)?;
        let (ru, rdx) = rest.split_at_mut_checked(a).ok_or(Error::BufferTooSmall)?;
        copy_into(rx, x);
        copy_into(ru, u);
        copy_into(rdx, dx);
        self.len += 1;
        Ok(())
    }

    /// Appends the transition `x → x_next` under `u`, storing `δx = x_next − x`.
    ///
    /// # Errors
    /// As [`Dataset::push`] (also [`Error::NonFinite`] if the difference overflows).
    pub fn push_transition(&mut self, x: &[f32], u: &[f32], x_next: &[f32]) -> Result<()> {
        let d = self.layout.state_dim;
        if x.len() != d || x_next.len() != d || d > MAX_STATE_DIM {
            return Err(Error::DimensionMismatch);
        }
        let mut dx = [0.0f32; MAX_STATE_DIM];
        for i in 0..d {
            dx[i] = x_next[i] - x[i];
        }
        self.push(x, u, &dx[..d])
    }

    /// Appends `n` transitions given as row-major arrays `xs` (`n × D`), `us` (`n × U`),
    /// `xs_next` (`n × D`), all or nothing.
    ///
    /// # Errors
    /// As [`Dataset::push_transition`], checked for every row before anything is stored.
    pub fn extend_transitions(&mut self, xs: &[f32], us: &[f32], xs_next: &[f32]) -> Result<()> {
        let (d, a) = (self.layout.state_dim, self.layout.action_dim);
        if d == 0 || xs.len() % d != 0 {
            return Err(Error::DimensionMismatch);
        }
        let n = xs.len() / d;
        if n.checked_mul(a) != Some(us.len()) || xs_next.len() != xs.len() || d > MAX_STATE_DIM {
            return Err(Error::DimensionMismatch);
        }
        for v in [xs, us, xs_next] {
            in_range(v)?;
        }
        for (x, xn) in xs.iter().zip(xs_next) {
            in_range(&[xn - x])?;
        }
        if n > self.layout.capacity - self.len {
            return Err(Error::CapacityExceeded);
        }
        for k in 0..n {
            self.push_transition(row(xs, k, d), row(us, k, a), row(xs_next, k, d))?;
        }
        Ok(())
    }

    /// Removes every transition (the storage is kept).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Transition `i` as `(x, u, δx)`, or `None` if `i >= len()`.
    pub fn get(&self, i: usize) -> Option<(&[f32], &[f32], &[f32])> {
        if i >= self.len {
            return None;
        }
        let (d, a) = (self.layout.state_dim, self.layout.action_dim);
        let rf = self.layout.row_floats();
        let row = self.storage.get(i * rf..(i + 1) * rf)?;
        let (x, rest) = row.split_at_checked(d)?;
        let (u, dx) = rest.split_at_checked(a)?;
        Some((x, u, dx))
    }

    /// Row `i` as one slice `x | u | δx`, or `None` if `i >= len()`.
    pub(crate) fn row(&self, i: usize) -> Option<&[f32]> {
        if i >= self.len {
            return None;
        }
        let rf = self.layout.row_floats();
        self.storage.get(i * rf..(i + 1) * rf)
    }
}

/// Largest state dimension [`Dataset::push_transition`] accepts (its `δx` scratch is on the
/// stack).
pub const MAX_STATE_DIM: usize = 64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_get_capacity_and_bad_input_leave_it_unchanged() {
        let layout = DatasetLayout {
            state_dim: 2,
            action_dim: 1,
            capacity: 2,
        };
        let mut buf = vec![0.0; layout.floats_needed()];
        let mut ds = Dataset::new(layout, &mut buf).unwrap();
        ds.push_transition(&[1.0, 2.0], &[0.5], &[1.5, 1.0])
            .unwrap();
        assert_eq!(
            ds.get(0),
            Some((&[1.0, 2.0][..], &[0.5][..], &[0.5, -1.0][..]))
        );
        assert_eq!(
            ds.push(&[f32::NAN, 0.0], &[0.0], &[0.0, 0.0]),
            Err(Error::NonFinite)
        );
        assert_eq!(
            ds.push(&[0.0], &[0.0], &[0.0, 0.0]),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(ds.len(), 1);
        // All-or-nothing batch: the second row holds a NaN.
        assert_eq!(
            ds.extend_transitions(&[0.0, 0.0, 1.0, f32::NAN], &[0.0, 0.0], &[0.0; 4]),
            Err(Error::NonFinite)
        );
        assert_eq!(
            ds.extend_transitions(&[0.0; 4], &[0.0, 0.0], &[0.0; 4]),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(ds.len(), 1);
        ds.push(&[3.0, 4.0], &[1.0], &[0.0, 0.0]).unwrap();
        assert_eq!(
            ds.push(&[3.0, 4.0], &[1.0], &[0.0, 0.0]),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(ds.get(2), None);
        let snapshot = buf.clone();
        let ds = Dataset::attach(layout, &mut buf, 2).unwrap();
        assert_eq!(ds.get(1).unwrap().0, &[3.0, 4.0]);
        assert_eq!(buf, snapshot);
        assert_eq!(
            Dataset::attach(layout, &mut buf, 3).err(),
            Some(Error::CapacityExceeded)
        );
        assert_eq!(
            Dataset::new(layout, &mut buf[..5]).err(),
            Some(Error::BufferTooSmall)
        );
    }
}

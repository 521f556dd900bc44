//! The evidence store: the answered queries `(ψ, I)` of the thesis (section 5.3, eq. 5.6),
//! kept in a fixed-capacity store in caller memory.
//!
//! Each item is a feature difference `ψ = Φ(τ_A) − Φ(τ_B)` (or `ψ_k` of segment `k`, section
//! 5.8) and its [`Answer`]. A segment answer of `K` bits (eq. 5.12) is stored as `K` items. The
//! store never grows: a push that does not fit fails with [`Error::CapacityExceeded`] and
//! stores nothing.

use super::answer::Answer;
use super::check_psi;
use super::choice::{Choice, Stage, CONTINUES};
use crate::{Error, Result};

/// Floats of arena an evidence store of `capacity` items of dimension `dim` needs:
/// `capacity·(dim + 1)` (ψ row-major, then one answer code per item). `None` on overflow.
pub const fn evidence_floats(dim: usize, capacity: usize) -> Option<usize> {
    match dim.checked_add(1) {
        Some(d1) => capacity.checked_mul(d1),
        None => None,
    }
}

/// A read-only view of stored evidence: `len` items, `psis` row-major `len × dim`, `codes` the
/// answer codes. This is what the likelihood of all evidence is evaluated over.
#[derive(Clone, Copy, Debug)]
pub struct EvidenceView<'a> {
    dim: usize,
    psis: &'a [f32],
    codes: &'a [f32],
}

impl<'a> EvidenceView<'a> {
    /// A view of `codes.len()` items of dimension `dim`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `dim == 0`; [`Error::DimensionMismatch`] unless
    /// `psis.len() == codes.len()·dim`.
    pub fn new(dim: usize, psis: &'a [f32], codes: &'a [f32]) -> Result<Self> {
        if dim == 0 {
            return Err(Error::InvalidArgument);
        }
        if codes.len().checked_mul(dim) != Some(psis.len()) {
            return Err(Error::DimensionMismatch);
        }
        Ok(EvidenceView { dim, psis, codes })
    }

    /// A view with no items (`dim` is raised to at least 1).
    pub const fn empty(dim: usize) -> EvidenceView<'static> {
        EvidenceView {
            dim: if dim == 0 { 1 } else { dim },
            psis: &[],
            codes: &[],
        }
    }

    /// Feature dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// `true` if there is no item.
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }

    /// The feature differences, row-major `len × dim`.
    pub fn psis(&self) -> &'a [f32] {
        self.psis
    }

    /// The answer codes (`+1`, `−1`, `0` as `f32`).
    pub fn codes(&self) -> &'a [f32] {
        self.codes
    }

    /// The end of the choice stage that item `i` starts or belongs to: the smallest
    /// `m > i` whose item is not coded [`CONTINUES`] (or `len`). Folding and dropping old
    /// items stop there, so that a K-way answer is never split. Bounded by `len`.
    pub fn stage_end(&self, i: usize) -> usize {
        let rest = self.codes.get(i + 1..).unwrap_or(&[]);
        let more = rest.iter().take_while(|&&c| c == CONTINUES).count();
        (i + 1 + more).min(self.len().max(i))
    }

    /// Items in insertion order.
    pub fn iter(&self) -> impl Iterator<Item = (&'a [f32], Answer)> + 'a {
        let (psis, codes) = (self.psis, self.codes);
        psis.chunks_exact(self.dim.max(1))
            .zip(codes)
            .map(|(p, &c)| (p, Answer::from_stored(c)))
    }

    /// Log-likelihood of all items, `Σ_i ln P(I_i | w)` (eq. 5.12 over the whole store; eq. 5.7
    /// per item), summed in insertion order. Rows coded [`CONTINUES`] join the choice stage of
    /// the row before (a K-way answer, [`super::choice`]; a continuation row at the start of
    /// the store, left by dropping old items, starts a stage). Cost: `len·(dim + 1)`
    /// multiply-adds and `len` log-sigmoids or exponentials.
    pub fn log_likelihood(&self, w: &[f32], beta: f32, delta: f32) -> f32 {
        let c = if delta > 0.0 {
            super::likelihood::weak_equal_log_constant(delta)
        } else {
            f32::NEG_INFINITY
        };
        let pair =
            |a: Answer| move |z: f32| super::likelihood::log_likelihood_with(a, z, beta, delta, c);
        let mut s = 0.0f32;
        let mut open: Option<(Stage, Answer)> = None;
        for (psi, &code) in self.psis.chunks_exact(self.dim.max(1)).zip(self.codes) {
            let z = crate::math::kernel::dot(w, psi);
            match open.as_mut() {
                Some((stage, _)) if code == CONTINUES => stage.push(z, beta),
                _ => {
                    if let Some((stage, a)) = open.take() {
                        s += stage.value(pair(a));
                    }
                    open = Some((Stage::new(z), Answer::from_stored(code)));
                }
            }
        }
        if let Some((stage, a)) = open {
            s += stage.value(pair(a));
        }
        s
    }
}

/// A fixed-capacity store of answered queries over caller memory.
///
/// `psi` holds `capacity·dim` floats (item `i` at `psi[i·dim..(i+1)·dim]`), `codes` holds
/// `capacity` answer codes (`+1`, `−1`, `0` as `f32`). The number of items is part of the
/// owner's saved state (see [`EvidenceStore::attach`]).
#[derive(Debug)]
pub struct EvidenceStore<'a> {
    dim: usize,
    len: usize,
    psi: &'a mut [f32],
    codes: &'a mut [f32],
}

impl<'a> EvidenceStore<'a> {
    /// Views `psi` and `codes` as a store of dimension `dim` holding its first `len` items;
    /// the capacity is `codes.len()`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `dim == 0`; [`Error::DimensionMismatch`] unless
    /// `psi.len() == codes.len()·dim`; [`Error::CapacityExceeded`] if `len > capacity`.
    pub fn attach(
        dim: usize,
        len: usize,
        psi: &'a mut [f32],
        codes: &'a mut [f32],
    ) -> Result<Self> {
        if dim == 0 {
            return Err(Error::InvalidArgument);
        }
        if codes.len().checked_mul(dim) != Some(psi.len()) {
            return Err(Error::DimensionMismatch);
        }
        if len > codes.len() {
            return Err(Error::CapacityExceeded);
        }
        Ok(EvidenceStore {
            dim,
            len,
            psi,
            codes,
        })
    }

    /// Feature dimension `d`.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of stored items.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` if nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Maximum number of items.
    pub fn capacity(&self) -> usize {
        self.codes.len()
    }

    /// Item `i` as `(ψ_i, answer_i)`, or `None` if `i ≥ len`.
    pub fn get(&self, i: usize) -> Option<(&[f32], Answer)> {
        if i >= self.len {
            return None;
        }
        let psi = self.psi.get(i * self.dim..(i + 1) * self.dim)?;
        let code = *self.codes.get(i)?;
        Some((psi, Answer::from_stored(code)))
    }

    /// The stored feature differences, row-major `len × dim`.
    pub fn psis(&self) -> &[f32] {
        self.psi.get(..self.len * self.dim).unwrap_or(&[])
    }

    /// The stored answer codes (`+1`, `−1`, `0` as `f32`), one per item.
    pub fn codes(&self) -> &[f32] {
        self.codes.get(..self.len).unwrap_or(&[])
    }

    /// Checks a batch of `K = answers.len() ≥ 1` items (`psis` row-major `K × dim`) without
    /// storing it: every `ψ_k` passes [`check_psi`] (finite, non-zero, bounded norm), no
    /// "about equal" answer unless `weak` is true, and the batch fits.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] (empty batch, zero or oversized ψ, "about equal" without
    /// weak model), [`Error::DimensionMismatch`], [`Error::NonFinite`],
    /// [`Error::CapacityExceeded`] (the batch does not fit in the remaining capacity).
    pub fn check_batch(&self, psis: &[f32], answers: &[Answer], weak: bool) -> Result<()> {
        let k = answers.len();
        if k == 0 {
            return Err(Error::InvalidArgument);
        }
        if k.checked_mul(self.dim) != Some(psis.len()) {
            return Err(Error::DimensionMismatch);
        }
        for (psi, &a) in psis.chunks_exact(self.dim.max(1)).zip(answers) {
            check_psi(psi, self.dim, false)?;
            if a == Answer::AboutEqual && !weak {
                return Err(Error::InvalidArgument);
            }
        }
        if k > self.capacity() - self.len {
            return Err(Error::CapacityExceeded);
        }
        Ok(())
    }

    /// Checks the batch ([`EvidenceStore::check_batch`]) and, only if it passes, appends it.
    /// Returns the index of the first new item.
    ///
    /// # Errors
    /// As [`EvidenceStore::check_batch`]; nothing is stored on error.
    pub fn push(&mut self, psis: &[f32], answers: &[Answer], weak: bool) -> Result<usize> {
        self.check_batch(psis, answers, weak)?;
        let first = self.len;
        let d = self.dim;
        let dst = self
            .psi
            .get_mut(first * d..(first + answers.len()) * d)
            .ok_or(Error::CapacityExceeded)?;
        for (d, &s) in dst.iter_mut().zip(psis) {
            *d = s;
        }
        let codes = self
            .codes
            .get_mut(first..first + answers.len())
            .ok_or(Error::CapacityExceeded)?;
        for (c, a) in codes.iter_mut().zip(answers) {
            *c = a.code() as f32;
        }
        self.len += answers.len();
        Ok(first)
    }

    /// Appends the rows of a checked K-way answer ([`Choice`]: the first row of each stage
    /// with code `+1`, the others [`CONTINUES`]). Returns the index of the first new row.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if the choice has another dimension,
    /// [`Error::CapacityExceeded`] if its rows do not fit; nothing is stored on error.
    pub fn push_choice(&mut self, choice: &Choice<'_>) -> Result<usize> {
        if choice.dim() != self.dim {
            return Err(Error::DimensionMismatch);
        }
        let rows = choice.rows();
        if rows > self.capacity() - self.len {
            return Err(Error::CapacityExceeded);
        }
        let first = self.len;
        let d = self.dim.max(1);
        let psi = self
            .psi
            .get_mut(first * d..(first + rows) * d)
            .ok_or(Error::CapacityExceeded)?;
        let codes = self
            .codes
            .get_mut(first..first + rows)
            .ok_or(Error::CapacityExceeded)?;
        let mut dst = psi.chunks_exact_mut(d).zip(codes.iter_mut());
        choice.for_each_row(|lead, row| {
            if let Some((p, c)) = dst.next() {
                p.iter_mut().zip(row).for_each(|(o, &v)| *o = v);
                *c = if lead { 1.0 } else { CONTINUES };
            }
        });
        self.len += rows;
        Ok(first)
    }

    /// A read-only view of the stored items.
    pub fn view(&self) -> EvidenceView<'_> {
        EvidenceView {
            dim: self.dim,
            psis: self.psis(),
            codes: self.codes(),
        }
    }

    /// Removes the `n` oldest items (the others move to the front, in order).
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] if `n > len()`; nothing changes then.
    pub fn drop_oldest(&mut self, n: usize) -> Result<()> {
        if n > self.len {
            return Err(Error::InvalidArgument);
        }
        let d = self.dim;
        crate::math::move_left(self.psi, n * d, 0, (self.len - n) * d);
        crate::math::move_left(self.codes, n, 0, self.len - n);
        self.len -= n;
        Ok(())
    }

    /// Removes every item (the memory is kept).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Iterator over the stored items in insertion order.
    pub fn iter(&self) -> impl Iterator<Item = (&[f32], Answer)> + '_ {
        self.psis()
            .chunks_exact(self.dim.max(1))
            .zip(self.codes())
            .map(|(p, &c)| (p, Answer::from_stored(c)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_reject_others() {
        for a in [Answer::PreferA, Answer::PreferB, Answer::AboutEqual] {
            assert_eq!(Answer::from_code(a.code()), Ok(a));
            assert_eq!(a.flipped().flipped(), a);
            assert_eq!(a.flipped().sign(), -a.sign());
        }
        for c in [2, -2, 7, i32::MIN, i32::MAX] {
            assert_eq!(Answer::from_code(c), Err(Error::InvalidArgument));
        }
    }

    #[test]
    fn push_checks_first_and_keeps_order() {
        let mut psi = [0.0f32; 6];
        let mut codes = [0.0f32; 3];
        let mut s = EvidenceStore::attach(2, 0, &mut psi, &mut codes).unwrap();
        assert_eq!(s.capacity(), 3);
        assert_eq!(s.push(&[1.0, 2.0], &[Answer::PreferA], false), Ok(0));
        // Rejected batches store nothing.
        assert_eq!(
            s.push(
                &[1.0, 2.0, 0.0, 0.0],
                &[Answer::PreferA, Answer::PreferB],
                false
            ),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            s.push(&[1.0, f32::NAN], &[Answer::PreferA], false),
            Err(Error::NonFinite)
        );
        assert_eq!(
            s.push(&[1.0, 1.0], &[Answer::AboutEqual], false),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            s.push(
                &[1.0, 1.0, 2.0, 2.0, 3.0, 3.0],
                &[Answer::PreferA; 3],
                false
            ),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(
            s.push(&[1.0e7, 0.0], &[Answer::PreferA], false),
            Err(Error::InvalidArgument)
        );
        assert_eq!(s.len(), 1);
        assert_eq!(
            s.push(
                &[3.0, 4.0, 5.0, 6.0],
                &[Answer::PreferB, Answer::AboutEqual],
                true
            ),
            Ok(1)
        );
        let got: Vec<(Vec<f32>, Answer)> = s.iter().map(|(p, a)| (p.to_vec(), a)).collect();
        assert_eq!(
            got,
            vec![
                (vec![1.0, 2.0], Answer::PreferA),
                (vec![3.0, 4.0], Answer::PreferB),
                (vec![5.0, 6.0], Answer::AboutEqual)
            ]
        );
        assert_eq!(s.get(3), None);
        assert_eq!(
            s.push(&[1.0, 1.0], &[Answer::PreferA], false),
            Err(Error::CapacityExceeded)
        );
        s.clear();
        assert!(s.is_empty());
    }
}

//! K-way answers (APReL's best-of-K and ranking queries): the user sees `K` trajectories with
//! features `Φ_1..Φ_K` and names the best one, or ranks them. The answer model is the
//! Plackett–Luce extension of the thesis' softmax (eq. 5.5 with `K` options): the top of the
//! remaining options is chosen with probability
//! `P(c | S, w) = e^{β w·Φ_c} / Σ_{j∈S} e^{β w·Φ_j}`, and a ranking `σ_1 ≻ … ≻ σ_r` is
//! `r` such choices from the shrinking set `S_i = {1..K} ∖ {σ_1..σ_{i−1}}`.
//!
//! **Stored form.** Stage `i` is kept as `|S_i| − 1` feature differences
//! `ψ_ij = Φ_{σ_i} − Φ_j` (`j ∈ S_i ∖ {σ_i}` in index order) with
//! `ln P(σ_i | S_i, w) = −ln(1 + Σ_j e^{−β w·ψ_ij})`: the first row carries the answer code
//! `+1` (a stage of two options is exactly the pairwise `ln σ(β w·ψ)`, eq. 5.7), the others
//! the code [`CONTINUES`]. A best-of-K answer is one stage (`K − 1` rows), a full ranking
//! `K − 1` stages (`K(K − 1)/2` rows, 28 at `K = 8`). A `K = 2` answer is stored as today's
//! pairwise answer `ψ = Φ_1 − Φ_2` with `PreferA` / `PreferB` (bit for bit the same update).
//!
//! Limits: `2 ≤ K ≤` [`MAX_CHOICE`]; the options must differ pairwise (a zero `ψ` is refused,
//! as for pairwise answers); no "about equal" (a posterior with `δ > 0` takes `K = 2` only).

use super::check_psi;
use crate::{Error, Result};

/// Largest number of options `K` of one K-way answer.
pub const MAX_CHOICE: usize = 8;
/// Largest number of stored rows of one K-way answer (a full ranking of `MAX_CHOICE`).
pub const MAX_CHOICE_ROWS: usize = MAX_CHOICE * (MAX_CHOICE - 1) / 2;
/// Answer code of a stored row that continues the choice stage of the row before it.
pub const CONTINUES: f32 = 2.0;

/// A checked K-way answer: `K` options' features (row-major `K × d`) and the ranked prefix
/// `order` (best first; `order.len() = 1` is a best-of-K answer, `K − 1` or `K` a full
/// ranking).
#[derive(Clone, Copy, Debug)]
pub struct Choice<'a> {
    features: &'a [f32],
    order: &'a [usize],
    dim: usize,
    k: usize,
    stages: usize,
}

impl<'a> Choice<'a> {
    /// Checks `features` (`K·dim` floats, `2 ≤ K ≤ MAX_CHOICE`, finite) and `order`
    /// (`1..=K` distinct indices below `K`); every stored difference `Φ_{σ_i} − Φ_j` must
    /// pass [`check_psi`] (non-zero, norm at most [`super::MAX_PSI_NORM`]).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] (`features.len()` not a multiple of `dim`, `dim = 0` or
    /// `dim > MAX_DIM`),
    /// [`Error::CapacityExceeded`] (`K > MAX_CHOICE`), [`Error::InvalidArgument`] (`K < 2`,
    /// empty or too long `order`, an index `≥ K` or repeated, two equal options, an oversized
    /// difference), [`Error::NonFinite`].
    pub fn new(features: &'a [f32], dim: usize, order: &'a [usize]) -> Result<Self> {
        if dim == 0 || dim > super::MAX_DIM || features.len() % dim != 0 {
            return Err(Error::DimensionMismatch);
        }
        let k = features.len() / dim;
        if k > MAX_CHOICE {
            return Err(Error::CapacityExceeded);
        }
        if k < 2 || order.is_empty() || order.len() > k {
            return Err(Error::InvalidArgument);
        }
        for (i, &o) in order.iter().enumerate() {
            if o >= k || order.iter().take(i).any(|&p| p == o) {
                return Err(Error::InvalidArgument);
            }
        }
        crate::error::ensure_finite(features)?;
        let c = Choice {
            features,
            order,
            dim,
            k,
            stages: order.len().min(k - 1),
        };
        let mut bad = Ok(());
        c.for_each_row(|_, psi| {
            if bad.is_ok() {
                bad = check_psi(psi, dim, false);
            }
        });
        bad?;
        Ok(c)
    }

    /// Feature dimension `d`.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of options `K`.
    pub fn options(&self) -> usize {
        self.k
    }

    /// Number of choice stages `r = min(order.len(), K − 1)`.
    pub fn stages(&self) -> usize {
        self.stages
    }

    /// Number of stored rows `Σ_{i<r} (K − 1 − i)`.
    pub fn rows(&self) -> usize {
        (0..self.stages).map(|i| self.k - 1 - i).sum()
    }

    /// The answer of a `K = 2` choice as today's pairwise answer: `ψ = Φ_1 − Φ_2` into
    /// `psi` (`dim` floats) and `true` if option 1 is preferred; `None` for `K > 2`.
    pub fn as_pair(&self, psi: &mut [f32]) -> Option<bool> {
        if self.k != 2 {
            return None;
        }
        let (a, b) = self.features.split_at_checked(self.dim)?;
        for ((p, &x), &y) in psi.iter_mut().zip(a).zip(b) {
            *p = x - y;
        }
        Some(self.order.first() == Some(&0))
    }

    /// Calls `f(first, ψ)` for every stored row in order (`first` for the first row of each
    /// stage). Cost: `rows()·dim` subtractions; `K(K−1)/2 ≤ 28` rows.
    pub fn for_each_row(&self, mut f: impl FnMut(bool, &[f32])) {
        let d = self.dim.max(1);
        let mut psi = [0.0f32; super::MAX_DIM];
        let psi = &mut psi[..d.min(super::MAX_DIM)];
        for (i, &c) in self.order.iter().take(self.stages).enumerate() {
            let fc = self.features.get(c * d..(c + 1) * d).unwrap_or(&[]);
            let mut first = true;
            for (j, fj) in self.features.chunks_exact(d).enumerate() {
                if self.order.iter().take(i + 1).any(|&p| p == j) {
                    continue;
                }
                for ((p, &x), &y) in psi.iter_mut().zip(fc).zip(fj) {
                    *p = x - y;
                }
                f(first, psi);
                first = false;
            }
        }
    }
}

/// Turns the features of a demonstration into a best-of-`(n + 1)` answer, in place (APReL's
/// `Demonstration`, [`super::Posterior::update_demonstration`]): `features` holds the
/// demonstrated `Φ_demo` first, then the `n` alternatives (`(n + 1)·dim` floats,
/// `1 ≤ n ≤ MAX_CHOICE − 1`); every value is scaled by `β_D/β`, so that a posterior of
/// rationality `beta` gives the demonstration its own `beta_d`. Answer it with the order
/// `[0]`.
///
/// # Errors
/// [`Error::InvalidArgument`] (`β_D` or `β` not in `(0, MAX_BETA]`);
/// [`Error::DimensionMismatch`] (`features.len()` not a multiple of `dim ≥ 1`, or fewer than
/// two rows); [`Error::CapacityExceeded`] (more than `MAX_CHOICE − 1` alternatives). Values
/// are checked by [`Choice::new`] (a finite input may overflow when scaled). Nothing is
/// written on error.
pub fn scale_demonstration(features: &mut [f32], dim: usize, beta_d: f32, beta: f32) -> Result<()> {
    super::check_beta(beta_d)?;
    super::check_beta(beta)?;
    if dim == 0 || features.len() % dim != 0 || features.len() < 2 * dim {
        return Err(Error::DimensionMismatch);
    }
    if features.len() / dim > MAX_CHOICE {
        return Err(Error::CapacityExceeded);
    }
    let scale = beta_d / beta;
    features.iter_mut().for_each(|v| *v *= scale);
    Ok(())
}

/// The log-likelihood of one choice stage, accumulated row by row (the stage's rows hold
/// `z_j = w·ψ_j`): a stage of one row is the pairwise [`super::likelihood::log_likelihood_with`]
/// (bit for bit), a longer one `−ln(1 + Σ_j e^{−β z_j})` by a running log-sum-exp.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stage {
    rows: usize,
    z0: f32,
    /// Running maximum `m` and `Σ e^{u − m}` over `u ∈ {0, −β z_j}`.
    m: f32,
    acc: f32,
}

impl Stage {
    /// A stage whose first row has score `z0`.
    pub(crate) fn new(z0: f32) -> Stage {
        Stage {
            rows: 1,
            z0,
            m: 0.0,
            acc: 0.0,
        }
    }

    fn add_u(&mut self, u: f32) {
        use crate::math::exp::exp;
        if u > self.m {
            self.acc = self.acc * exp(self.m - u) + 1.0;
            self.m = u;
        } else {
            self.acc += exp(u - self.m);
        }
    }

    /// Adds a continuation row with score `z`.
    pub(crate) fn push(&mut self, z: f32, beta: f32) {
        if self.rows == 1 {
            self.m = 0.0;
            self.acc = 1.0;
            self.add_u(-beta * self.z0);
        }
        self.add_u(-beta * z);
        self.rows += 1;
    }

    /// The stage's log-likelihood; `pair` gives the one-row value from `z0`.
    pub(crate) fn value(&self, pair: impl FnOnce(f32) -> f32) -> f32 {
        if self.rows == 1 {
            pair(self.z0)
        } else {
            -(self.m + crate::math::log::log(self.acc))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_the_plackett_luce_stages() {
        // K = 3, features 1-D: Φ = [1, 2, 4]; ranking 2 ≻ 0 ≻ 1.
        let f = [1.0f32, 2.0, 4.0];
        let order = [2usize, 0, 1];
        let c = Choice::new(&f, 1, &order).unwrap();
        assert_eq!((c.options(), c.stages(), c.rows()), (3, 2, 3));
        let mut rows = std::vec::Vec::new();
        c.for_each_row(|first, p| rows.push((first, p[0])));
        assert_eq!(rows, vec![(true, 3.0), (false, 2.0), (true, -1.0)]);
        let best = Choice::new(&f, 1, &order[..1]).unwrap();
        assert_eq!((best.stages(), best.rows()), (1, 2));
        // A stage value equals −ln Σ e^{β(Φ_j − Φ_c)} over the remaining options.
        for (beta, w) in [(1.0f32, 0.3f32), (2.0, -0.7), (0.5, 1.0)] {
            let mut s = Stage::new(w * 3.0);
            s.push(w * 2.0, beta);
            let want = -((0.0f64).exp()
                + (-(beta as f64) * (w as f64) * 3.0).exp()
                + (-(beta as f64) * (w as f64) * 2.0).exp())
            .ln();
            assert!((s.value(|_| 0.0) as f64 - want).abs() < 1e-6);
        }
    }

    #[test]
    fn bad_choices_are_refused() {
        let f = [1.0f32, 0.0, 0.0, 1.0, 1.0, 1.0];
        assert!(Choice::new(&f, 2, &[0]).is_ok());
        assert_eq!(
            Choice::new(&f, 2, &[0, 0]).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(Choice::new(&f, 2, &[3]).err(), Some(Error::InvalidArgument));
        assert_eq!(Choice::new(&f, 2, &[]).err(), Some(Error::InvalidArgument));
        assert_eq!(
            Choice::new(&f, 2, &[0, 1, 2, 0]).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            Choice::new(&f[..5], 2, &[0]).err(),
            Some(Error::DimensionMismatch)
        );
        assert_eq!(
            Choice::new(&f[..2], 2, &[0]).err(),
            Some(Error::InvalidArgument)
        );
        assert_eq!(
            Choice::new(&[1.0; 9], 1, &[0]).err(),
            Some(Error::CapacityExceeded)
        );
        let mut n = f;
        n[3] = f32::NAN;
        assert_eq!(Choice::new(&n, 2, &[0]).err(), Some(Error::NonFinite));
        let same = [1.0f32, 0.0, 1.0, 0.0, 2.0, 2.0];
        // Options 0 and 1 equal: a stage comparing them has ψ = 0.
        assert!(Choice::new(&same, 2, &[2]).is_ok());
        assert_eq!(
            Choice::new(&same, 2, &[0]).err(),
            Some(Error::InvalidArgument)
        );
    }
}

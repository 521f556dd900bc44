//! Small dense linear algebra on caller buffers: Cholesky factorisation (with an optional
//! jitter floor), triangular solves, `L z` products and the log-determinant.
//!
//! Matrices are row-major `n × n` slices. The input matrix is never modified: the factor `L`
//! is written to a separate buffer, with its strict upper triangle set to zero, so `A = L Lᵀ`
//! can be checked directly. Inner sums run in index order, so results are deterministic.
//!
//! `nalgebra`'s decompositions need owned storage for run-time sizes (an allocator), so the core
//! keeps these slice kernels; the tests check them against `nalgebra` as an independent
//! reference.

use crate::{Error, Result};
use libm::{logf, sqrtf};

fn check_square(a: &[f32], n: usize) -> Result<()> {
    if n == 0 {
        return Err(Error::InvalidArgument);
    }
    if n.checked_mul(n) != Some(a.len()) {
        return Err(Error::DimensionMismatch);
    }
    Ok(())
}

/// Cholesky factorisation `A = L Lᵀ` of a symmetric positive-definite `n × n` matrix `a`
/// (only its lower triangle is read), written to `l`.
///
/// # Errors
/// - [`Error::InvalidArgument`] if `n == 0`; [`Error::DimensionMismatch`] unless
///   `a.len() == l.len() == n²`;
/// - [`Error::NonFinite`] if the lower triangle of `a` holds NaN or ±∞;
/// - [`Error::NotPositiveDefinite`] if a pivot is not strictly positive.
///
/// On error the contents of `l` are unspecified; `a` is never modified.
///
/// ```
/// use consim_core::math::linalg::cholesky;
/// let a = [4.0, 2.0, 2.0, 5.0];
/// let mut l = [0.0; 4];
/// cholesky(&a, 2, &mut l).unwrap();
/// assert_eq!(l, [2.0, 0.0, 1.0, 2.0]);
/// ```
pub fn cholesky(a: &[f32], n: usize, l: &mut [f32]) -> Result<()> {
    cholesky_shifted(a, n, 0.0, l)
}

/// Cholesky factorisation of `A + shift·I` (see [`cholesky`]).
fn cholesky_shifted(a: &[f32], n: usize, shift: f32, l: &mut [f32]) -> Result<()> {
    check_square(a, n)?;
    if l.len() != a.len() {
        return Err(Error::DimensionMismatch);
    }
    for (i, a_row) in a.chunks_exact(n).enumerate() {
        if a_row.iter().take(i + 1).any(|v| !v.is_finite()) {
            return Err(Error::NonFinite);
        }
    }
    // Rows are taken as sub-slices (no index can be out of bounds, so no panic path: the
    // firmware's panic-never link checks this); the arithmetic and its order are those of the
    // textbook loop `d = a_jj − Σ_k l_jk²`, `l_ij = (a_ij − Σ_k l_ik l_jk) / l_jj`.
    for j in 0..n {
        // above: rows 0..j; row_j: row j; below: rows j+1..n.
        let (above, rest) = l
            .split_at_mut_checked(j * n)
            .ok_or(Error::DimensionMismatch)?;
        let (row_j, below) = rest
            .split_at_mut_checked(n)
            .ok_or(Error::DimensionMismatch)?;
        let (lj, diag_j) = row_j
            .split_at_mut_checked(j)
            .ok_or(Error::DimensionMismatch)?;
        let mut a_rows = a.chunks_exact(n).skip(j);
        let a_jj = a_rows
            .next()
            .and_then(|r| r.get(j))
            .ok_or(Error::DimensionMismatch)?;
        let mut d = a_jj + shift;
        for &x in lj.iter() {
            d -= x * x;
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(Error::NotPositiveDefinite);
        }
        let ljj = sqrtf(d);
        if let Some(v) = diag_j.first_mut() {
            *v = ljj;
        }
        for (row_i, a_row_i) in below.chunks_exact_mut(n).zip(a_rows) {
            let (li, rest_i) = row_i
                .split_at_mut_checked(j)
                .ok_or(Error::DimensionMismatch)?;
            let mut s = *a_row_i.get(j).ok_or(Error::DimensionMismatch)?;
            for (x, y) in li.iter().zip(lj.iter()) {
                s -= x * y;
            }
            if let Some(v) = rest_i.first_mut() {
                *v = s / ljj;
            }
        }
        for row_i in above.chunks_exact_mut(n) {
            if let Some(v) = row_i.get_mut(j) {
                *v = 0.0;
            }
        }
    }
    Ok(())
}

/// Cholesky factorisation with a jitter floor: tries `A`, then `A + jitter·I` with the jitter
/// multiplied by 10 on each of at most `max_tries` further attempts. Returns the jitter that
/// was added (0 if `A` itself factored).
///
/// This is the "jitter floor, then a clear error" rule for sample covariances of particles
/// (thesis Algorithm 2): a rank-deficient but valid covariance gets a tiny ridge, a broken one
/// still fails.
///
/// # Errors
/// As [`cholesky`]; [`Error::InvalidArgument`] if `jitter` is not finite and positive;
/// [`Error::NotPositiveDefinite`] if the last attempt still fails.
pub fn cholesky_jittered(
    a: &[f32],
    n: usize,
    jitter: f32,
    max_tries: u32,
    l: &mut [f32],
) -> Result<f32> {
    if !(jitter.is_finite() && jitter > 0.0) {
        return Err(Error::InvalidArgument);
    }
    match cholesky_shifted(a, n, 0.0, l) {
        Err(Error::NotPositiveDefinite) => {}
        other => return other.map(|()| 0.0),
    }
    let mut eps = jitter;
    for _ in 0..max_tries {
        match cholesky_shifted(a, n, eps, l) {
            Ok(()) => return Ok(eps),
            Err(Error::NotPositiveDefinite) => eps *= 10.0,
            Err(e) => return Err(e),
        }
    }
    Err(Error::NotPositiveDefinite)
}

fn check_factor(l: &[f32], n: usize, b: &[f32]) -> Result<()> {
    check_square(l, n)?;
    if b.len() != n {
        return Err(Error::DimensionMismatch);
    }
    Ok(())
}

/// Forward substitution: solves `L x = b` in place (`b` becomes `x`) for lower-triangular `l`.
///
/// # Errors
/// [`Error::InvalidArgument`] if `n == 0`, [`Error::DimensionMismatch`] for wrong lengths
/// (`b` untouched). A zero on the diagonal gives ±∞/NaN entries, as IEEE division does.
pub fn solve_lower(l: &[f32], n: usize, b: &mut [f32]) -> Result<()> {
    check_factor(l, n, b)?;
    for (i, row) in l.chunks_exact(n).enumerate() {
        // solved = x[0..i], b_i = b[i]
        let (solved, rest) = b.split_at_mut_checked(i).ok_or(Error::DimensionMismatch)?;
        let (Some(b_i), Some(l_ii)) = (rest.first_mut(), row.get(i)) else {
            return Err(Error::DimensionMismatch);
        };
        let mut s = *b_i;
        for (x, y) in row.iter().zip(solved.iter()) {
            s -= x * y;
        }
        *b_i = s / l_ii;
    }
    Ok(())
}

/// Back substitution with the transpose: solves `Lᵀ x = b` in place for lower-triangular `l`.
///
/// Together with [`solve_lower`] this solves `A x = b` for `A = L Lᵀ`.
///
/// # Errors
/// As [`solve_lower`].
pub fn solve_lower_transpose(l: &[f32], n: usize, b: &mut [f32]) -> Result<()> {
    check_factor(l, n, b)?;
    for i in (0..n).rev() {
        // head = b[0..=i], solved = x[i+1..n]
        let (head, solved) = b
            .split_at_mut_checked(i + 1)
            .ok_or(Error::DimensionMismatch)?;
        let b_i = head.last_mut().ok_or(Error::DimensionMismatch)?;
        let l_ii = *l.get(i * n + i).ok_or(Error::DimensionMismatch)?;
        let mut s = *b_i;
        for (row_k, x_k) in l.chunks_exact(n).skip(i + 1).zip(solved.iter()) {
            s -= row_k.get(i).ok_or(Error::DimensionMismatch)? * x_k;
        }
        *b_i = s / l_ii;
    }
    Ok(())
}

/// `out = L z` for lower-triangular `l`: the resampling step `x = μ + L z` of the particle
/// rollout (Algorithm 2, with the Cholesky factor where the thesis prints `Σ z`).
///
/// # Errors
/// As [`solve_lower`]; also if `out.len() != n`.
pub fn lower_mul(l: &[f32], n: usize, z: &[f32], out: &mut [f32]) -> Result<()> {
    check_factor(l, n, z)?;
    if out.len() != n {
        return Err(Error::DimensionMismatch);
    }
    for ((i, row), o) in l.chunks_exact(n).enumerate().zip(out.iter_mut()) {
        let mut s = 0.0f32;
        for (x, y) in row.iter().take(i + 1).zip(z.iter()) {
            s += x * y;
        }
        *o = s;
    }
    Ok(())
}

/// `ln |A| = 2 Σ_i ln L_ii` from the Cholesky factor of `A`.
///
/// # Errors
/// [`Error::InvalidArgument`] if `n == 0`, [`Error::DimensionMismatch`] if `l.len() != n²`.
pub fn log_det_cholesky(l: &[f32], n: usize) -> Result<f32> {
    check_square(l, n)?;
    let mut s = 0.0f32;
    for (i, row) in l.chunks_exact(n).enumerate() {
        s += logf(*row.get(i).ok_or(Error::DimensionMismatch)?);
    }
    Ok(2.0 * s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A deterministic SPD matrix `B Bᵀ + n·I` with pseudo-random `B`.
    fn spd(n: usize, seed: u32) -> Vec<f32> {
        let mut s = seed.wrapping_mul(2654435761).wrapping_add(1);
        let mut b = vec![0.0f32; n * n];
        for v in b.iter_mut() {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            *v = (s as f32 / u32::MAX as f32) * 2.0 - 1.0;
        }
        let mut a = vec![0.0f32; n * n];
        for i in 0..n {
            for j in 0..n {
                let mut acc = 0.0f32;
                for k in 0..n {
                    acc += b[i * n + k] * b[j * n + k];
                }
                a[i * n + j] = acc + if i == j { n as f32 } else { 0.0 };
            }
        }
        a
    }

    #[test]
    fn cholesky_matches_nalgebra() {
        for n in 1..=9 {
            let a = spd(n, n as u32);
            let mut l = vec![0.0f32; n * n];
            cholesky(&a, n, &mut l).unwrap();
            let m = DMatrix::<f64>::from_row_slice(
                n,
                n,
                &a.iter().map(|&x| x as f64).collect::<Vec<_>>(),
            );
            let want_ld = m.determinant().ln();
            let reference = m.cholesky().expect("spd").l();
            for i in 0..n {
                for j in 0..n {
                    let want = reference[(i, j)];
                    assert!(
                        ((l[i * n + j] as f64) - want).abs() <= 1e-5 * (1.0 + want.abs()),
                        "n={n} ({i},{j}) got {} want {want}",
                        l[i * n + j]
                    );
                }
            }
            let ld = log_det_cholesky(&l, n).unwrap() as f64;
            assert!(
                (ld - want_ld).abs() <= 1e-4 * (1.0 + want_ld.abs()),
                "n={n}"
            );
        }
    }

    #[test]
    fn solves_recover_the_right_hand_side() {
        let n = 6;
        let a = spd(n, 7);
        let mut l = vec![0.0f32; n * n];
        cholesky(&a, n, &mut l).unwrap();
        let x_true: Vec<f32> = (0..n).map(|i| i as f32 - 2.5).collect();
        let mut b = vec![0.0f32; n];
        for i in 0..n {
            b[i] = (0..n).map(|j| a[i * n + j] * x_true[j]).sum();
        }
        solve_lower(&l, n, &mut b).unwrap();
        solve_lower_transpose(&l, n, &mut b).unwrap();
        for i in 0..n {
            assert!(
                (b[i] - x_true[i]).abs() < 1e-4,
                "{i}: {} vs {}",
                b[i],
                x_true[i]
            );
        }
        // L z reproduces the product with the factor.
        let z: Vec<f32> = (0..n).map(|i| 0.3 * i as f32).collect();
        let mut out = vec![0.0f32; n];
        lower_mul(&l, n, &z, &mut out).unwrap();
        for i in 0..n {
            let want: f32 = (0..=i).map(|k| l[i * n + k] * z[k]).sum();
            assert!((out[i] - want).abs() < 1e-5);
        }
    }

    #[test]
    fn rejects_bad_input_without_touching_it() {
        let a = [1.0f32, 2.0, 2.0, 1.0]; // indefinite
        let mut l = [0.0f32; 4];
        assert_eq!(cholesky(&a, 2, &mut l), Err(Error::NotPositiveDefinite));
        assert_eq!(a, [1.0, 2.0, 2.0, 1.0]);
        assert_eq!(cholesky(&a, 0, &mut l), Err(Error::InvalidArgument));
        assert_eq!(cholesky(&a, 3, &mut l), Err(Error::DimensionMismatch));
        assert_eq!(cholesky(&a, 2, &mut l[..3]), Err(Error::DimensionMismatch));
        let nan = [f32::NAN, 0.0, 0.0, 1.0];
        assert_eq!(cholesky(&nan, 2, &mut l), Err(Error::NonFinite));
        let mut b = [1.0f32; 3];
        assert_eq!(solve_lower(&l, 2, &mut b), Err(Error::DimensionMismatch));
        assert_eq!(b, [1.0; 3]);
    }

    #[test]
    fn jitter_floor_rescues_singular_but_not_broken_matrices() {
        // Rank one: [1 1; 1 1] is positive semi-definite.
        let a = [1.0f32, 1.0, 1.0, 1.0];
        let mut l = [0.0f32; 4];
        let j = cholesky_jittered(&a, 2, 1e-6, 6, &mut l).unwrap();
        assert!(j > 0.0 && j <= 1e-1);
        let a_ok = [4.0f32, 2.0, 2.0, 5.0];
        assert_eq!(cholesky_jittered(&a_ok, 2, 1e-6, 6, &mut l), Ok(0.0));
        let broken = [-100.0f32, 0.0, 0.0, 1.0];
        assert_eq!(
            cholesky_jittered(&broken, 2, 1e-6, 3, &mut l),
            Err(Error::NotPositiveDefinite)
        );
        assert_eq!(
            cholesky_jittered(&a, 2, f32::NAN, 3, &mut l),
            Err(Error::InvalidArgument)
        );
    }
}

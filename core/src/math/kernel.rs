//! Deterministic reduction kernels with a fixed summation order.
//!
//! Every reduction here accumulates into [`LANES`] explicit partial sums — element `i` goes to
//! lane `i % LANES` — and combines the lanes in one fixed tree. The order of floating-point
//! additions therefore depends only on the length, never on the target: LLVM may vectorise the
//! lanes on x86-64 (no re-association is needed) and Cortex-M runs the same order in scalar
//! code, so both give the same bits (DESIGN.md section 3, invariant 3).

use crate::{Error, Result};

/// Number of explicit accumulators in every reduction.
pub const LANES: usize = 8;

#[inline(always)]
fn combine(acc: [f32; LANES]) -> f32 {
    ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
}

/// Dot product `Σ_i a_i b_i` over the common length of `a` and `b` (the shorter one decides),
/// in the fixed lane order of this module.
///
/// ```
/// use consim_core::math::kernel::dot;
/// assert_eq!(dot(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]), 32.0);
/// ```
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f32; LANES];
    let mut ca = a.chunks_exact(LANES);
    let mut cb = b.chunks_exact(LANES);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    for (a, (x, y)) in acc
        .iter_mut()
        .zip(ca.remainder().iter().zip(cb.remainder()))
    {
        *a += x * y;
    }
    combine(acc)
}

/// Sum `Σ_i a_i` in the fixed lane order of this module.
#[inline]
pub fn sum(a: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let mut c = a.chunks_exact(LANES);
    for x in &mut c {
        for l in 0..LANES {
            acc[l] += x[l];
        }
    }
    for (a, x) in acc.iter_mut().zip(c.remainder()) {
        *a += x;
    }
    combine(acc)
}

#[inline(always)]
fn lanes_at(s: &[f32], at: usize) -> &[f32; LANES] {
    match s.get(at..at + LANES).map(<&[f32; LANES]>::try_from) {
        Some(Ok(c)) => c,
        _ => &[0.0; LANES],
    }
}

/// A register tile of dot products: `out[r][s] = dot(a[r], b[s])` for `R` rows `a` and `S`
/// rows `b`, **bit-identical to [`dot`]** of each pair when all rows have the same length
/// (otherwise the shortest row decides the length for the whole tile). Each pair keeps its own
/// [`LANES`] partial sums in the same order as [`dot`]; the tile only shares the loads (every
/// `a` chunk is used `S` times, every `b` chunk `R` times), which makes matrix products such
/// as `Δ Wᵀ` load-bound no longer.
#[inline(always)]
pub fn dot_tile<const R: usize, const S: usize>(
    a: &[&[f32]; R],
    b: &[&[f32]; S],
) -> [[f32; S]; R] {
    let mut n = usize::MAX;
    for r in a.iter().chain(b.iter()) {
        n = n.min(r.len());
    }
    if R == 0 || S == 0 {
        n = 0;
    }
    let full = n / LANES * LANES;
    let mut acc = [[[0.0f32; LANES]; S]; R];
    let mut o = 0;
    while o < full {
        let ca: [&[f32; LANES]; R] = core::array::from_fn(|r| lanes_at(a[r], o));
        let cb: [&[f32; LANES]; S] = core::array::from_fn(|s| lanes_at(b[s], o));
        for (ar, x) in acc.iter_mut().zip(ca) {
            for (acc, y) in ar.iter_mut().zip(cb) {
                for l in 0..LANES {
                    acc[l] += x[l] * y[l];
                }
            }
        }
        o += LANES;
    }
    for (ar, x) in acc.iter_mut().zip(a) {
        let xt = x.get(full..n).unwrap_or(&[]);
        for (acc, y) in ar.iter_mut().zip(b) {
            let yt = y.get(full..n).unwrap_or(&[]);
            for (a, (x, y)) in acc.iter_mut().zip(xt.iter().zip(yt)) {
                *a += x * y;
            }
        }
    }
    let mut out = [[0.0f32; S]; R];
    for (orow, ar) in out.iter_mut().zip(&acc) {
        for (o, a) in orow.iter_mut().zip(ar) {
            *o = combine(*a);
        }
    }
    out
}

/// `y ← a·x + y` over the common length (element-wise, no reduction).
#[inline]
pub fn axpy(a: f32, x: &[f32], y: &mut [f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// Matrix–vector product `y = A x` for a row-major `rows × cols` matrix `a`.
///
/// Each output is a [`dot`] of one row with `x`, so it has the same fixed summation order.
///
/// # Errors
/// [`Error::DimensionMismatch`] unless `a.len() == rows·cols`, `x.len() == cols` and
/// `y.len() == rows`; `y` is not touched then.
pub fn matvec(a: &[f32], rows: usize, cols: usize, x: &[f32], y: &mut [f32]) -> Result<()> {
    if rows.checked_mul(cols) != Some(a.len()) || x.len() != cols || y.len() != rows {
        return Err(Error::DimensionMismatch);
    }
    if cols == 0 {
        y.iter_mut().for_each(|v| *v = 0.0);
        return Ok(());
    }
    for (yi, row) in y.iter_mut().zip(a.chunks_exact(cols)) {
        *yi = dot(row, x);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lane_order_reference(a: &[f32], b: &[f32]) -> f32 {
        let mut acc = [0.0f32; LANES];
        for i in 0..a.len().min(b.len()) {
            acc[i % LANES] += a[i] * b[i];
        }
        ((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))
    }

    #[test]
    fn dot_is_exact_on_integers_and_follows_lane_order() {
        for n in 0..40usize {
            let a: Vec<f32> = (0..n).map(|i| i as f32 - 7.0).collect();
            let b: Vec<f32> = (0..n).map(|i| (i as f32) * 0.5 + 1.0).collect();
            let exact: f64 = a.iter().zip(&b).map(|(x, y)| *x as f64 * *y as f64).sum();
            assert_eq!(dot(&a, &b) as f64, exact, "n={n}");
            let c: Vec<f32> = (0..n).map(|i| 1.0 / (i as f32 + 1.3)).collect();
            assert_eq!(
                dot(&c, &b).to_bits(),
                lane_order_reference(&c, &b).to_bits(),
                "n={n}"
            );
        }
    }

    #[test]
    fn dot_uses_shorter_length() {
        assert_eq!(dot(&[1.0, 2.0, 3.0], &[1.0, 1.0]), 3.0);
        assert_eq!(dot(&[], &[1.0]), 0.0);
    }

    #[test]
    fn sum_matches_dot_with_ones() {
        let a: Vec<f32> = (0..37).map(|i| 1.0 / (i as f32 + 0.7)).collect();
        let ones = vec![1.0f32; 37];
        assert_eq!(sum(&a).to_bits(), dot(&a, &ones).to_bits());
    }

    #[test]
    fn matvec_against_naive_and_rejects_bad_shapes() {
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let x = [1.0, -1.0, 2.0];
        let mut y = [9.0f32; 2];
        matvec(&a, 2, 3, &x, &mut y).unwrap();
        assert_eq!(y, [5.0, 11.0]);
        let mut y2 = [7.0f32; 2];
        assert_eq!(matvec(&a, 3, 3, &x, &mut y2), Err(Error::DimensionMismatch));
        assert_eq!(
            matvec(&a, 2, 3, &x[..2], &mut y2),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            matvec(&a, usize::MAX, 2, &x, &mut y2),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(y2, [7.0, 7.0]);
    }

    #[test]
    fn dot_tile_is_bitwise_dot() {
        for n in [0usize, 1, 7, 8, 9, 23, 200] {
            let rows: Vec<Vec<f32>> = (0..7)
                .map(|r| (0..n).map(|i| 1.0 / (i as f32 + 0.3 * r as f32 + 1.1)).collect())
                .collect();
            let a: [&[f32]; 4] = core::array::from_fn(|r| rows[r].as_slice());
            let b: [&[f32]; 3] = core::array::from_fn(|s| rows[4 + s].as_slice());
            let t = dot_tile(&a, &b);
            for r in 0..4 {
                for s in 0..3 {
                    assert_eq!(t[r][s].to_bits(), dot(a[r], b[s]).to_bits(), "n={n}");
                    assert_eq!(
                        t[r][s].to_bits(),
                        lane_order_reference(a[r], b[s]).to_bits()
                    );
                }
            }
            let one = dot_tile(&[a[0]], &[b[1]]);
            assert_eq!(one[0][0].to_bits(), dot(a[0], b[1]).to_bits());
        }
    }

    #[test]
    fn axpy_adds() {
        let mut y = [1.0f32, 1.0];
        axpy(2.0, &[1.0, 3.0], &mut y);
        assert_eq!(y, [3.0, 7.0]);
    }
}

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

/// Combines the lane sums in the module's fixed tree
/// `((l0 + l4) + (l2 + l6)) + ((l1 + l5) + (l3 + l7))`.
#[inline(always)]
pub fn combine(acc: [f32; LANES]) -> f32 {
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
    let mut acc = [0.0f32; LANES];
    for (x, y) in chunks_upto(a, n).zip(chunks_upto(b, n)) {
        mac_lanes(&mut acc, lanes(x), lanes(y));
    }
    finish(acc, a, b, n / LANES * LANES, n)
}

/// `acc[l] += x[l] · y[l]` for every lane (one vector multiply and add).
#[inline(always)]
fn mac_lanes(acc: &mut [f32; LANES], x: &[f32; LANES], y: &[f32; LANES]) {
    for ((a, xv), yv) in acc.iter_mut().zip(x).zip(y) {
        *a += xv * yv;
    }
}

/// A `LANES`-long chunk as an array (zeros for any other length, which `chunks_exact` rules
/// out; the fallback only keeps the kernel free of a panic path).
#[inline(always)]
fn lanes(s: &[f32]) -> &[f32; LANES] {
    <&[f32; LANES]>::try_from(s).unwrap_or(&[0.0; LANES])
}

/// The full `LANES`-long chunks of `s[..n]` (none if `s` is shorter, which the callers rule
/// out).
#[inline(always)]
fn chunks_upto(s: &[f32], n: usize) -> core::slice::ChunksExact<'_, f32> {
    s.get(..n).unwrap_or(&[]).chunks_exact(LANES)
}

/// Adds the elements `t..n` of `x · y` to their lanes (the tail of [`dot`]) and combines.
#[inline(always)]
fn finish(mut acc: [f32; LANES], x: &[f32], y: &[f32], t: usize, n: usize) -> f32 {
    if t < n {
        let (xs, ys) = (x.get(t..n).unwrap_or(&[]), y.get(t..n).unwrap_or(&[]));
        for (l, (xv, yv)) in acc.iter_mut().zip(xs.iter().zip(ys)) {
            *l += xv * yv;
        }
    }
    combine(acc)
}

/// The 2 × 4 dot products `a_r · b_k` over the shortest length `n` of all six slices:
/// `[[dot(&a0[..n], &b_k[..n])], [dot(&a1[..n], &b_k[..n])]]`, `k = 0..4`, **bit-identical**
/// (the same lanes, per-lane order and combining tree; [`dot`] is built from the same
/// pieces). Eight independent lane accumulators, and every loaded chunk used two or
/// four times: this runs at the arithmetic throughput, where one [`dot`] waits on its single
/// chain's add latency.
///
/// ```
/// use consim_core::math::kernel::{dot, dot_2x4};
/// let (a, b) = ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
/// let t = dot_2x4(&a, &b, [&a, &b, &a, &b]);
/// assert_eq!(t, [[dot(&a, &a), dot(&a, &b), dot(&a, &a), dot(&a, &b)],
///                [dot(&b, &a), dot(&b, &b), dot(&b, &a), dot(&b, &b)]]);
/// ```
#[inline(always)]
pub fn dot_2x4(a0: &[f32], a1: &[f32], b: [&[f32]; 4]) -> [[f32; 4]; 2] {
    let n = b.iter().fold(a0.len().min(a1.len()), |m, s| m.min(s.len()));
    let cut = |s| chunks_upto(s, n);
    let z = [0.0f32; LANES];
    let (mut c00, mut c01, mut c02, mut c03) = (z, z, z, z);
    let (mut c10, mut c11, mut c12, mut c13) = (z, z, z, z);
    let ys = cut(b[0]).zip(cut(b[1])).zip(cut(b[2]).zip(cut(b[3])));
    for ((x0, x1), ((y0, y1), (y2, y3))) in cut(a0).zip(cut(a1)).zip(ys) {
        let (x0, x1) = (lanes(x0), lanes(x1));
        let (y0, y1, y2, y3) = (lanes(y0), lanes(y1), lanes(y2), lanes(y3));
        mac_lanes(&mut c00, x0, y0);
        mac_lanes(&mut c01, x0, y1);
        mac_lanes(&mut c02, x0, y2);
        mac_lanes(&mut c03, x0, y3);
        mac_lanes(&mut c10, x1, y0);
        mac_lanes(&mut c11, x1, y1);
        mac_lanes(&mut c12, x1, y2);
        mac_lanes(&mut c13, x1, y3);
    }
    let t = n / LANES * LANES;
    [
        [
            finish(c00, a0, b[0], t, n),
            finish(c01, a0, b[1], t, n),
            finish(c02, a0, b[2], t, n),
            finish(c03, a0, b[3], t, n),
        ],
        [
            finish(c10, a1, b[0], t, n),
            finish(c11, a1, b[1], t, n),
            finish(c12, a1, b[2], t, n),
            finish(c13, a1, b[3], t, n),
        ],
    ]
}

/// `C` dot products at once, `out[c] = Σ_j panel[j·C + c] · d[j]` over `j < n` with
/// `n = min(d.len(), panel.len() / C)`: the `C` columns of a row-major `n × C` panel against
/// one vector, each **bit-identical** to [`dot`] of that column with `d` (the same lanes,
/// per-lane order and combining tree). The lanes are vectorised across the `C` independent
/// columns instead of within one sum: `LANES` accumulator sets of `C` floats, so `LANES`
/// independent add chains per column block (a [`dot`] alone waits on its chain's add
/// latency), every loaded `d[j]` used `C` times. Used for the input gradient of a dense
/// layer from transposed, panel-packed weights ([`crate::bnn::mlp::PackedWeights`]).
///
/// ```
/// use consim_core::math::kernel::{dot, dot_panel};
/// let panel = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 3 × 2: columns [1, 3, 5] and [2, 4, 6]
/// let d = [1.0, -1.0, 0.5];
/// assert_eq!(dot_panel::<2>(&panel, &d), [dot(&[1.0, 3.0, 5.0], &d), dot(&[2.0, 4.0, 6.0], &d)]);
/// ```
#[inline(always)]
pub fn dot_panel<const C: usize>(panel: &[f32], d: &[f32]) -> [f32; C] {
    let n = d.len().min(panel.len() / C.max(1));
    let t = n / LANES * LANES;
    let (head, tail) = panel.split_at_checked(t * C).unwrap_or((&[], &[]));
    let (dh, dt) = d.split_at_checked(t).unwrap_or((&[], &[]));
    // Eight named accumulator sets (one per lane), so that they stay in registers.
    let z = [0.0f32; C];
    let (mut a0, mut a1, mut a2, mut a3, mut a4, mut a5, mut a6, mut a7) = (z, z, z, z, z, z, z, z);
    for (p8, d8) in head
        .chunks_exact((LANES * C).max(1))
        .zip(dh.chunks_exact(LANES))
    {
        let d8 = lanes(d8);
        mac_column(&mut a0, row_of::<C>(p8, 0), d8[0]);
        mac_column(&mut a1, row_of::<C>(p8, 1), d8[1]);
        mac_column(&mut a2, row_of::<C>(p8, 2), d8[2]);
        mac_column(&mut a3, row_of::<C>(p8, 3), d8[3]);
        mac_column(&mut a4, row_of::<C>(p8, 4), d8[4]);
        mac_column(&mut a5, row_of::<C>(p8, 5), d8[5]);
        mac_column(&mut a6, row_of::<C>(p8, 6), d8[6]);
        mac_column(&mut a7, row_of::<C>(p8, 7), d8[7]);
    }
    let mut acc = [a0, a1, a2, a3, a4, a5, a6, a7];
    for (l, (a, dv)) in acc
        .iter_mut()
        .zip(dt.get(..n - t).unwrap_or(&[]))
        .enumerate()
    {
        mac_column(a, row_of::<C>(tail, l), *dv);
    }
    // The combining tree of `combine`, element-wise over the columns.
    let [b0, b1, b2, b3, b4, b5, b6, b7] = acc;
    let mut out = [0.0f32; C];
    for c in 0..C {
        out[c] = ((b0[c] + b4[c]) + (b2[c] + b6[c])) + ((b1[c] + b5[c]) + (b3[c] + b7[c]));
    }
    out
}

/// `a[c] += w[c] · d` for every column (one vector multiply and add).
#[inline(always)]
fn mac_column<const C: usize>(a: &mut [f32; C], w: &[f32; C], d: f32) {
    for c in 0..C {
        a[c] += w[c] * d;
    }
}

/// Row `r` (`C` floats) of a row-major panel (zeros if out of range, which the callers rule
/// out; the fallback only keeps the kernel free of a panic path).
#[inline(always)]
fn row_of<const C: usize>(panel: &[f32], r: usize) -> &[f32; C] {
    match panel.get(r * C..r * C + C).map(<&[f32; C]>::try_from) {
        Some(Ok(c)) => c,
        _ => &[0.0; C],
    }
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
    fn dot_2x4_equals_the_eight_dots_bitwise_with_tails_and_unequal_lengths() {
        let v = |n: usize, s: f32| {
            (0..n)
                .map(|i| 1.0 / (i as f32 * s + 1.3))
                .collect::<Vec<_>>()
        };
        for n in 0..40usize {
            let (a0, a1) = (v(n, 0.7), v(n + 3, -0.3));
            let (b0, b1, b2, b3) = (v(n + 1, 1.1), v(n, 0.2), v(n + 9, -2.5), v(n + 2, 0.9));
            let t = dot_2x4(&a0, &a1, [&b0, &b1, &b2, &b3]);
            for (r, a) in [&a0, &a1].iter().enumerate() {
                for (k, b) in [&b0, &b1, &b2, &b3].iter().enumerate() {
                    // The shortest of all six slices decides (`n`, from a0 and b1).
                    let want = lane_order_reference(&a[..n], &b[..n]);
                    assert_eq!(t[r][k].to_bits(), want.to_bits(), "n={n} r={r} k={k}");
                    assert_eq!(t[r][k].to_bits(), dot(&a[..n], &b[..n]).to_bits());
                }
            }
        }
    }

    #[test]
    fn dot_panel_equals_the_column_dots_bitwise() {
        fn check<const C: usize>(n: usize) {
            let panel: Vec<f32> = (0..n * C).map(|i| 1.0 / (i as f32 * 0.37 - 11.3)).collect();
            let d: Vec<f32> = (0..n).map(|i| (i as f32 * 0.61 + 0.2).sin()).collect();
            let got = dot_panel::<C>(&panel, &d);
            for (c, g) in got.iter().enumerate() {
                let col: Vec<f32> = (0..n).map(|j| panel[j * C + c]).collect();
                assert_eq!(
                    g.to_bits(),
                    lane_order_reference(&col, &d).to_bits(),
                    "n={n} C={C} c={c}"
                );
                assert_eq!(g.to_bits(), dot(&col, &d).to_bits());
            }
            // A longer vector than the panel: the panel's rows decide.
            let mut d2 = d.clone();
            d2.push(7.0);
            assert_eq!(dot_panel::<C>(&panel, &d2), got);
        }
        for n in 0..41usize {
            check::<1>(n);
            check::<4>(n);
            check::<8>(n);
            check::<16>(n);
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
    fn axpy_adds() {
        let mut y = [1.0f32, 1.0];
        axpy(2.0, &[1.0, 3.0], &mut y);
        assert_eq!(y, [3.0, 7.0]);
    }
}

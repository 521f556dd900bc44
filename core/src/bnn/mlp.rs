//! The multilayer perceptron of the MC-dropout Bayesian neural network (thesis section 2.5,
//! Gal & Ghahramani): dense layers with ReLU on every hidden layer and Bernoulli dropout
//! applied to every hidden layer's output, i.e. before every weight layer but the first
//! (eq. 2.15: `W_i = M_i · diag(z_i)`, `z_{i,j} ~ Bernoulli(1 − p)`).
//!
//! The weights live in a caller `f32` slice. Layer `l` (input width `n_l`, output width
//! `m_l`) stores its weights **input-major** (`Wᵀ`, `n_l × m_l`: row `i` holds the weights from
//! input `i` to every output), followed by its `m_l` biases. Input-major storage lets the
//! batched forward kernel vectorise across outputs.
//!
//! **Summation order.** Every output of a layer is `b_j + Σ_i x_i W_ij` accumulated in index
//! order `i = 0, 1, …` starting from the bias, one accumulator per output. The kernel blocks
//! 4 rows × 8–32 outputs (per target; narrower blocks for the last outputs) so that LLVM
//! vectorises across *independent* outputs; no sum is re-associated, so the bits depend only
//! on the inputs — the same for any block size, batch size, SIMD width or target (DESIGN.md
//! section 3, invariant 3; checked by the tests against a plain scalar loop). The backward
//! pass sums every weight gradient over the batch in row order (register-blocked on vector
//! targets, same order) and uses [`kernel::dot`] for input gradients (with [`PackedWeights`],
//! transposed weights in column panels, [`kernel::dot_panel`]: the same bits, vectorised across
//! inputs — the policy gradient of thesis section 4.4 packs both nets once per pass). A build
//! for AVX2 (`-C target-cpu=x86-64-v3`) computes those packed input gradients in a wider form
//! of register tiles, chosen at compile time, with the same bits (`WIDE`).
//!
//! Dropout masks are `0` or `1/(1 − p)` ("inverted" dropout, so the mean activation is
//! unchanged) and are supplied by the caller: drawn once per particle and kept (PEGASUS,
//! Algorithm 2) or drawn per mini-batch row during training ([`draw_masks`]).

use crate::math::kernel;
use crate::rng::Rng;
use crate::{Error, Result};

/// Most hidden layers an [`MlpShape`] may have.
pub const MAX_HIDDEN: usize = 4;
/// Largest width of any layer (inputs, hidden units or outputs).
pub const MAX_WIDTH: usize = 1024;

/// Widths of an MLP: `n_in → hidden[0] → … → hidden[depth − 1] → n_out`.
///
/// `depth == 0` is a single affine layer (no hidden layer, no dropout).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MlpShape {
    /// Number of inputs.
    pub n_in: usize,
    /// Widths of the hidden layers; entries at `depth..` are ignored.
    pub hidden: [usize; MAX_HIDDEN],
    /// Number of hidden layers, `0..=MAX_HIDDEN`.
    pub depth: usize,
    /// Number of outputs.
    pub n_out: usize,
}

impl MlpShape {
    /// The shape `n_in → hidden… → n_out`. Widths beyond [`MAX_HIDDEN`] layers are dropped
    /// (and [`MlpShape::validate`] then fails because `depth` is too large).
    pub const fn new(n_in: usize, hidden: &[usize], n_out: usize) -> MlpShape {
        let mut h = [0usize; MAX_HIDDEN];
        let mut i = 0;
        while i < hidden.len() && i < MAX_HIDDEN {
            h[i] = hidden[i];
            i += 1;
        }
        MlpShape {
            n_in,
            hidden: h,
            depth: hidden.len(),
            n_out,
        }
    }

    /// Checks every width is in `1..=MAX_WIDTH` and `depth <= MAX_HIDDEN`.
    ///
    /// # Errors
    /// [`Error::InvalidArgument`] for a zero width; [`Error::CapacityExceeded`] for a width
    /// above [`MAX_WIDTH`] or a depth above [`MAX_HIDDEN`].
    pub fn validate(&self) -> Result<()> {
        if self.depth > MAX_HIDDEN {
            return Err(Error::CapacityExceeded);
        }
        let mut l = 0;
        while l <= self.depth {
            let (a, b) = self.layer_dims(l);
            if a == 0 || b == 0 {
                return Err(Error::InvalidArgument);
            }
            if a > MAX_WIDTH || b > MAX_WIDTH {
                return Err(Error::CapacityExceeded);
            }
            l += 1;
        }
        Ok(())
    }

    /// Number of weight layers, `depth + 1`.
    pub const fn layers(&self) -> usize {
        self.depth + 1
    }

    /// `(inputs, outputs)` of weight layer `l` (`0..layers()`); `(0, 0)` beyond the last.
    pub const fn layer_dims(&self, l: usize) -> (usize, usize) {
        if l > self.depth || self.depth > MAX_HIDDEN {
            return (0, 0);
        }
        // `l ≤ depth ≤ MAX_HIDDEN`, so the indices are in range; the explicit `< MAX_HIDDEN`
        // tests let the optimiser see it (no bounds-check panic path).
        let a = if l == 0 {
            self.n_in
        } else if l - 1 < MAX_HIDDEN {
            self.hidden[l - 1]
        } else {
            0
        };
        let b = if l == self.depth {
            self.n_out
        } else if l < MAX_HIDDEN {
            self.hidden[l]
        } else {
            0
        };
        (a, b)
    }

    /// Number of parameters `Σ_l (n_l + 1)·m_l` (weights and biases).
    pub const fn param_count(&self) -> usize {
        let mut s = 0;
        let mut l = 0;
        while l < self.layers() {
            let (a, b) = self.layer_dims(l);
            s += (a + 1) * b;
            l += 1;
        }
        s
    }

    /// Offset of layer `l`'s weights in the parameter slice (its biases follow `n_l·m_l`
    /// floats later).
    pub const fn param_offset(&self, l: usize) -> usize {
        let mut s = 0;
        let mut i = 0;
        while i < l && i < self.layers() {
            let (a, b) = self.layer_dims(i);
            s += (a + 1) * b;
            i += 1;
        }
        s
    }

    /// Number of hidden units `Σ hidden[..depth]`: the dropout-mask floats per row.
    pub const fn hidden_total(&self) -> usize {
        let mut s = 0;
        let mut l = 0;
        while l < self.depth && l < MAX_HIDDEN {
            s += self.hidden[l];
            l += 1;
        }
        s
    }

    /// Activation floats per row kept by [`forward`]: every layer's output,
    /// `hidden_total() + n_out`.
    pub const fn act_total(&self) -> usize {
        self.hidden_total() + self.n_out
    }

    /// Widest layer (inputs, hidden or outputs).
    pub const fn max_width(&self) -> usize {
        let mut m = if self.n_in > self.n_out {
            self.n_in
        } else {
            self.n_out
        };
        let mut l = 0;
        while l < self.depth && l < MAX_HIDDEN {
            if self.hidden[l] > m {
                m = self.hidden[l];
            }
            l += 1;
        }
        m
    }

    /// Offset of layer `l`'s output block within one batch's activation buffer of `rows`
    /// rows (layer blocks are `rows × m_l`, one after the other).
    const fn act_offset(&self, l: usize, rows: usize) -> usize {
        let mut s = 0;
        let mut i = 0;
        while i < l && i < self.layers() {
            s += rows * self.layer_dims(i).1;
            i += 1;
        }
        s
    }

    /// Offset of layer `l`'s mask within one row's mask (`hidden_total` floats per row).
    const fn mask_offset(&self, l: usize) -> usize {
        let mut s = 0;
        let mut i = 0;
        while i < l && i < self.depth && i < MAX_HIDDEN {
            s += self.hidden[i];
            i += 1;
        }
        s
    }
}

/// Fills `masks` with dropout multipliers: `0` with probability `p`, else `1/(1 − p)`
/// (one uniform draw per entry, in order).
///
/// # Errors
/// [`Error::InvalidArgument`] unless `0 ≤ p < 1`; nothing is drawn then.
pub fn draw_masks(rng: &mut Rng, p: f32, masks: &mut [f32]) -> Result<()> {
    if !(0.0..1.0).contains(&p) {
        return Err(Error::InvalidArgument);
    }
    let keep = 1.0 / (1.0 - p);
    for m in masks.iter_mut() {
        *m = if rng.uniform() < p { 0.0 } else { keep };
    }
    Ok(())
}

// Register blocking of the forward kernel: 4 rows × CB outputs, CB chosen per target so the
// 4 accumulators fit the vector registers; the `n_out mod CB` outputs left over are done in
// narrower blocks of 16, 8, 4 and 1 outputs (the bits do not depend on any of this: every
// output is summed in the same order).
#[cfg(target_feature = "avx512f")]
const CB: usize = 32;
#[cfg(all(target_feature = "avx", not(target_feature = "avx512f")))]
const CB: usize = 16;
#[cfg(not(target_feature = "avx"))]
const CB: usize = 8;
const RB: usize = 4;
// Narrower column blocks for the `n_out mod CB` tail, and the register-blocked `∂W`, only on
// vector targets: on scalar FPUs (Cortex-M) they buy nothing and cost flash (~11-15 kB).
#[cfg(any(
    target_feature = "sse2",
    target_feature = "neon",
    target_feature = "simd128"
))]
const TAIL_BLOCKS: [usize; 3] = [16, 8, 4];
#[cfg(not(any(
    target_feature = "sse2",
    target_feature = "neon",
    target_feature = "simd128"
)))]
const TAIL_BLOCKS: [usize; 0] = [];
const BLOCKED_GRAD_W: bool = !TAIL_BLOCKS.is_empty();
// Input-gradient dot tiles (2 rows × 4 inputs: eight 8-lane accumulators) only with 256-bit
// AVX, where they take 8 of the 16+ ymm registers: on 128-bit targets they need all 16 xmm
// registers and measured slower than one dot per entry (SSE2: 1.56–1.88 vs 1.49 ms per
// training step). The bits are the same either way; unit tests always take the tiles, so
// the bitwise test covers them on every host.
const DOT_TILES: bool = cfg!(any(target_feature = "avx", test));

#[inline(always)]
fn chunk<const C: usize>(s: &[f32], at: usize) -> &[f32; C] {
    match s.get(at..at + C).map(<&[f32; C]>::try_from) {
        Some(Ok(c)) => c,
        _ => &[0.0; C],
    }
}

/// Stores `a` at `y[at..at + C]` (nothing if out of range: sizes are validated by the
/// callers, the check only keeps the kernel free of a panic path).
#[inline(always)]
fn store<const C: usize>(y: &mut [f32], at: usize, a: &[f32; C]) {
    if let Some(d) = y.get_mut(at..at + C) {
        d.copy_from_slice(a);
    }
}

/// One 4 × C block of `y = b + x Wᵀ`: the 4 rows `xs` (`4 × n_in`) into `ys` (`4 × n_out`),
/// outputs `j0..j0+C`; four named accumulators so that they stay in registers.
#[inline(always)]
fn block4<const C: usize>(
    wt: &[f32],
    bias: &[f32],
    xs: &[f32],
    n_in: usize,
    n_out: usize,
    j0: usize,
    ys: &mut [f32],
) {
    let b = *chunk::<C>(bias, j0);
    let (mut a0, mut a1, mut a2, mut a3) = (b, b, b, b);
    let Some((x0, r)) = xs.split_at_checked(n_in) else {
        return;
    };
    let Some((x1, r)) = r.split_at_checked(n_in) else {
        return;
    };
    let Some((x2, x3)) = r.split_at_checked(n_in) else {
        return;
    };
    for ((wr, (v0, v1)), (v2, v3)) in wt
        .chunks_exact(n_out.max(1))
        .zip(x0.iter().zip(x1))
        .zip(x2.iter().zip(x3))
    {
        let w = chunk::<C>(wr, j0);
        for c in 0..C {
            a0[c] += v0 * w[c];
            a1[c] += v1 * w[c];
            a2[c] += v2 * w[c];
            a3[c] += v3 * w[c];
        }
    }
    for (r, a) in [a0, a1, a2, a3].iter().enumerate() {
        store(ys, r * n_out + j0, a);
    }
}

/// One 1 × C block (rows left over after the 4-row blocks): row `x0` (`n_in`) into `y0`
/// (`n_out`).
#[inline(always)]
fn block1<const C: usize>(
    wt: &[f32],
    bias: &[f32],
    x0: &[f32],
    n_out: usize,
    j0: usize,
    y0: &mut [f32],
) {
    let mut a0 = *chunk::<C>(bias, j0);
    for (wr, v0) in wt.chunks_exact(n_out.max(1)).zip(x0) {
        let w = chunk::<C>(wr, j0);
        for c in 0..C {
            a0[c] += v0 * w[c];
        }
    }
    store(y0, j0, &a0);
}

/// Calls the const-generic kernel `$f::<W>(args)` for the column-block width `$w` produced by
/// [`column_blocks`] (`CB`, 16, 8, 4 or 1). An `if` chain, not a `match`: `CB` equals 16 or 8
/// on some targets.
macro_rules! by_width {
    ($w:expr, $f:ident($($a:expr),*)) => {
        if $w == CB {
            $f::<CB>($($a),*)
        } else if $w == 16 {
            $f::<16>($($a),*)
        } else if $w == 8 {
            $f::<8>($($a),*)
        } else if $w == 4 {
            $f::<4>($($a),*)
        } else {
            $f::<1>($($a),*)
        }
    };
}

/// Calls `f(j0, width)` for consecutive column blocks covering `0..n_out`: blocks of `CB`,
/// then (vector targets) at most one each of 16 (if `CB > 16`), 8 (if `CB > 8`) and 4, then
/// single columns (at most 3 on vector targets, `CB − 1` otherwise). Bounded:
/// `n_out / CB + CB + 3` calls.
#[inline(always)]
fn column_blocks(n_out: usize, mut f: impl FnMut(usize, usize)) {
    let mut j = 0;
    while j + CB <= n_out {
        f(j, CB);
        j += CB;
    }
    for w in TAIL_BLOCKS {
        if w < CB && j + w <= n_out {
            f(j, w);
            j += w;
        }
    }
    while j < n_out {
        f(j, 1);
        j += 1;
    }
}

/// `y = b + x Wᵀ` for `rows` rows (`x`: `rows × n_in`, `y`: `rows × n_out`); each output
/// summed in index order starting from its bias. Sizes are validated by the callers (rows
/// beyond `min(x.len() / n_in, y.len() / n_out)` are not computed).
fn affine(wt: &[f32], bias: &[f32], x: &[f32], n_in: usize, n_out: usize, y: &mut [f32]) {
    let (ni, no) = (n_in.max(1), n_out.max(1));
    let mut xb = x.chunks_exact((RB * n_in).max(1));
    let mut yb = y.chunks_exact_mut((RB * n_out).max(1));
    for (xs, ys) in (&mut xb).zip(&mut yb) {
        column_blocks(n_out, |j, w| {
            by_width!(w, block4(wt, bias, xs, n_in, n_out, j, ys));
        });
    }
    for (x0, y0) in xb
        .remainder()
        .chunks_exact(ni)
        .zip(yb.into_remainder().chunks_exact_mut(no))
    {
        column_blocks(n_out, |j, w| {
            by_width!(w, block1(wt, bias, x0, n_out, j, y0));
        });
    }
}

fn check_forward(
    shape: &MlpShape,
    params: &[f32],
    x: &[f32],
    rows: usize,
    masks: Option<&[f32]>,
    acts: &[f32],
) -> Result<()> {
    shape.validate()?;
    if params.len() != shape.param_count()
        || rows.checked_mul(shape.n_in) != Some(x.len())
        || rows.checked_mul(shape.act_total()) != Some(acts.len())
    {
        return Err(Error::DimensionMismatch);
    }
    if let Some(m) = masks {
        if rows.checked_mul(shape.hidden_total()) != Some(m.len()) {
            return Err(Error::DimensionMismatch);
        }
    }
    Ok(())
}

/// Forward pass of `rows` inputs `x` (`rows × n_in`, row-major).
///
/// Writes every layer's output to `acts` (`rows × act_total()`: layer blocks of
/// `rows × m_l`, one after the other): hidden layers `mask ⊙ ReLU(b + x W)` (mask from
/// `masks`, `rows × hidden_total()`, per row the layers' masks in order; `None` = no
/// dropout, the deterministic network), the last layer affine (raw outputs). The raw outputs
/// of row `k` are `output(shape, acts, rows)[k·n_out..]`.
///
/// # Errors
/// [`MlpShape::validate`]'s errors; [`Error::DimensionMismatch`] if any slice length
/// disagrees with `shape` and `rows`. Nothing is written then.
pub fn forward(
    shape: &MlpShape,
    params: &[f32],
    x: &[f32],
    rows: usize,
    masks: Option<&[f32]>,
    acts: &mut [f32],
) -> Result<()> {
    check_forward(shape, params, x, rows, masks, acts)?;
    let ht = shape.hidden_total();
    for l in 0..shape.layers() {
        let (n_in, n_out) = shape.layer_dims(l);
        let (wt, bias) = layer_params(shape, params, l);
        let out_off = shape.act_offset(l, rows);
        let (before, rest) = acts
            .split_at_mut_checked(out_off)
            .unwrap_or((&mut [], &mut []));
        let y = rest.get_mut(..rows * n_out).unwrap_or(&mut []);
        let input: &[f32] = if l == 0 {
            x
        } else {
            let in_off = shape.act_offset(l - 1, rows);
            before.get(in_off..in_off + rows * n_in).unwrap_or(&[])
        };
        affine(wt, bias, input, n_in, n_out, y);
        if l < shape.depth {
            let mo = shape.mask_offset(l);
            match masks {
                Some(m) => {
                    for (yr, mrow) in y
                        .chunks_exact_mut(n_out.max(1))
                        .zip(m.chunks_exact(ht.max(1)))
                    {
                        let mr = mrow.get(mo..mo + n_out).unwrap_or(&[]);
                        // Branch-free select (same bits as `if v > 0 { v·m } else { 0 }`):
                        // ReLU signs are random, a branch here mispredicts half the time.
                        for (v, mv) in yr.iter_mut().zip(mr) {
                            let p = *v * mv;
                            *v = if *v > 0.0 { p } else { 0.0 };
                        }
                    }
                }
                None => {
                    for v in y.iter_mut() {
                        *v = if *v > 0.0 { *v } else { 0.0 };
                    }
                }
            }
        }
    }
    Ok(())
}

/// `(weights, biases)` of layer `l` inside `params` (empty if `params` is too short, which
/// the validated callers rule out).
pub(crate) fn layer_params<'p>(
    shape: &MlpShape,
    params: &'p [f32],
    l: usize,
) -> (&'p [f32], &'p [f32]) {
    let (a, b) = shape.layer_dims(l);
    let po = shape.param_offset(l);
    match params.get(po..po + (a + 1) * b) {
        Some(p) => p.split_at_checked(a * b).unwrap_or((&[], &[])),
        None => (&[], &[]),
    }
}

/// The raw outputs (`rows × n_out`) inside an activation buffer filled by [`forward`].
pub fn output<'b>(shape: &MlpShape, acts: &'b [f32], rows: usize) -> &'b [f32] {
    let off = shape.act_offset(shape.depth, rows);
    acts.get(off..off + rows * shape.n_out).unwrap_or(&[])
}

/// Scratch floats [`backward`] needs for `rows` rows: two `rows × max_width()` buffers.
pub const fn backward_scratch(shape: &MlpShape, rows: usize) -> usize {
    2 * rows * shape.max_width()
}

// Column panels of the transposed weights for the input gradient ([`PackedWeights`]): one
// panel of `PANEL` inputs keeps `kernel::LANES` accumulator sets of `PANEL` floats in
// registers (8 xmm with SSE2; 16 ymm with AVX: measured 1.3-1.5x faster than 4 or 8 wide,
// `benches/imitation.rs`, docs/bench-imitation.md); one input per panel on scalar FPUs.
// Every width divides `PANEL_PAD`, so the packed size is the same on every target, and the
// bits do not depend on the width (`kernel::dot_panel`).
#[cfg(target_feature = "avx")]
const PANEL: usize = 16;
#[cfg(all(
    any(
        target_feature = "sse2",
        target_feature = "neon",
        target_feature = "simd128"
    ),
    not(target_feature = "avx")
))]
const PANEL: usize = 4;
#[cfg(not(any(
    target_feature = "sse2",
    target_feature = "neon",
    target_feature = "simd128"
)))]
const PANEL: usize = 1;
/// The packed inputs of every layer are padded to a multiple of this (the widest panel).
const PANEL_PAD: usize = 16;

/// The form of the packed input gradient ([`backward`] with `packed`), chosen when the library
/// is compiled: `true` (the *wide* form, [`input_gradient_wide`]) when the build assumes AVX2
/// (`RUSTFLAGS="-C target-cpu=x86-64-v3"`, or `native` on an AVX2 host:
/// `scripts/build-x86-64-v3.sh`), else the *portable* form ([`input_gradient_packed`]:
/// [`kernel::dot_panel`] over `PANEL`-wide panels; SSE2, NEON, Cortex-M). No run-time CPU
/// dispatch: calling AVX2 code from a build without it needs `unsafe`, which lives in the
/// `ffi` crate alone (DESIGN.md section 3). Both forms give every entry [`kernel::dot`]'s
/// bits (test `wide_and_portable_input_gradients_agree_bitwise`, which runs both in any
/// build), so the choice only changes the speed (docs/bench-imitation.md).
const WIDE: bool = cfg!(target_feature = "avx2");
/// In the wide form, layers with fewer outputs than this take the packed lane tiles, the
/// others the 2 × 4 dot tiles.
const PACKED_BELOW: usize = 32;
// The wide form reads `PackedWeights` in panels of `PANEL_PAD` inputs.
const _: () = assert!(!WIDE || PANEL == PANEL_PAD);

/// Floats of [`PackedWeights`] for `shape`: `Σ_l ⌈n_l / 16⌉·16 · m_l` (saturating), the same
/// on every target.
pub const fn packed_floats(shape: &MlpShape) -> usize {
    let mut s = 0usize;
    let mut l = 0;
    while l < shape.layers() {
        let (a, b) = shape.layer_dims(l);
        s = s.saturating_add(
            a.div_ceil(PANEL_PAD)
                .saturating_mul(PANEL_PAD)
                .saturating_mul(b),
        );
        l += 1;
    }
    s
}

/// A copy of a network's weights transposed into column panels, for input gradients that are
/// matrix–matrix products at the arithmetic throughput ([`backward`] with `packed`): per
/// layer, panel `p` holds inputs `p·P .. p·P + P` (`P` = the target's panel width, zeros past
/// `n_l`) as an `m_l × P` row-major block (row `j` = the weights of those inputs into output
/// `j`). Packed once per set of weights (e.g. once per policy gradient, whose weights are
/// fixed for the whole pass), it turns every input-gradient entry into [`kernel::dot_panel`]
/// columns with the bits of [`kernel::dot`].
#[derive(Clone, Copy, Debug)]
pub struct PackedWeights<'a> {
    shape: MlpShape,
    data: &'a [f32],
}

impl<'a> PackedWeights<'a> {
    /// Packs the weights of `params` (layout of this module) into `buf`
    /// ([`packed_floats`] floats or more; only those are written).
    ///
    /// # Errors
    /// [`MlpShape::validate`]'s errors; [`Error::DimensionMismatch`] if
    /// `params.len() != param_count()` or `buf` is shorter than [`packed_floats`]. Nothing
    /// is written then.
    pub fn pack(shape: &MlpShape, params: &[f32], buf: &'a mut [f32]) -> Result<Self> {
        Self::pack_panels(shape, params, buf, PANEL)
    }

    /// [`PackedWeights::pack`] with panels of `panel` inputs (a divisor of `PANEL_PAD`; the
    /// tests pack 16-wide panels for the wide form in every build).
    fn pack_panels(
        shape: &MlpShape,
        params: &[f32],
        buf: &'a mut [f32],
        panel: usize,
    ) -> Result<Self> {
        shape.validate()?;
        if panel == 0 || PANEL_PAD % panel != 0 {
            return Err(Error::InvalidArgument);
        }
        let total = packed_floats(shape);
        if params.len() != shape.param_count() || buf.len() < total {
            return Err(Error::DimensionMismatch);
        }
        let (data, _) = buf
            .split_at_mut_checked(total)
            .ok_or(Error::DimensionMismatch)?;
        let mut rest: &mut [f32] = &mut *data;
        for l in 0..shape.layers() {
            let (n_in, n_out) = shape.layer_dims(l);
            let (wt, _) = layer_params(shape, params, l);
            let len = n_in.div_ceil(PANEL_PAD) * PANEL_PAD * n_out;
            let (block, r) = core::mem::take(&mut rest)
                .split_at_mut_checked(len)
                .ok_or(Error::DimensionMismatch)?;
            rest = r;
            for (p, pb) in block.chunks_exact_mut((n_out * panel).max(1)).enumerate() {
                for (j, prow) in pb.chunks_exact_mut(panel).enumerate() {
                    for (c, v) in prow.iter_mut().enumerate() {
                        let i = p * panel + c;
                        *v = if i < n_in {
                            wt.get(i * n_out + j).copied().unwrap_or(0.0)
                        } else {
                            0.0
                        };
                    }
                }
            }
        }
        Ok(PackedWeights {
            shape: *shape,
            data: &*data,
        })
    }

    /// The packed block of layer `l` (`⌈n_l / 16⌉·16 · m_l` floats).
    fn layer(&self, l: usize) -> &'a [f32] {
        let mut off = 0usize;
        for i in 0..l.min(self.shape.layers()) {
            let (a, b) = self.shape.layer_dims(i);
            off += a.div_ceil(PANEL_PAD) * PANEL_PAD * b;
        }
        let (a, b) = self.shape.layer_dims(l);
        let len = a.div_ceil(PANEL_PAD) * PANEL_PAD * b;
        self.data.get(off..off + len).unwrap_or(&[])
    }
}

/// Backward pass (reverse-mode, hand-written) of [`forward`] for the same `x`, `masks` and
/// `acts`: given `d_out = ∂L/∂(raw outputs)` (`rows × n_out`), **adds** `∂L/∂θ` to `grad`
/// (same layout as `params`) and, if `d_x` is given, writes `∂L/∂x` (`rows × n_in`).
///
/// Per layer with output gradient `δ` (after the mask and ReLU: `δ ← δ ⊙ mask ⊙ [a > 0]`):
/// `∂W_ij += Σ_k x_ki δ_kj` (rows in order), `∂b_j += Σ_k δ_kj`, `δ_in,ki = Σ_j W_ij δ_kj`
/// ([`kernel::dot`]).
///
/// # Errors
/// As [`forward`], plus [`Error::DimensionMismatch`] for `d_out`, `grad`, `d_x` or a
/// `scratch` shorter than [`backward_scratch`]. Nothing is written then.
#[allow(clippy::too_many_arguments)]
pub fn backward(
    shape: &MlpShape,
    params: &[f32],
    x: &[f32],
    rows: usize,
    masks: Option<&[f32]>,
    acts: &[f32],
    d_out: &[f32],
    grad: &mut [f32],
    d_x: Option<&mut [f32]>,
    scratch: &mut [f32],
    packed: Option<&PackedWeights>,
) -> Result<()> {
    backward_impl(
        shape,
        params,
        x,
        rows,
        masks,
        acts,
        d_out,
        Some(grad),
        d_x,
        scratch,
        packed,
    )
}

/// [`backward`] without the parameter gradient: only `∂L/∂x` is written to `d_x` (the
/// adjoint of a network whose weights are held fixed, e.g. the dynamics model inside the
/// policy gradient of thesis section 4.4). Same bits of `d_x` as [`backward`].
///
/// # Errors
/// As [`backward`] (without the `grad` check).
#[allow(clippy::too_many_arguments)]
pub fn backward_input(
    shape: &MlpShape,
    params: &[f32],
    x: &[f32],
    rows: usize,
    masks: Option<&[f32]>,
    acts: &[f32],
    d_out: &[f32],
    d_x: &mut [f32],
    scratch: &mut [f32],
    packed: Option<&PackedWeights>,
) -> Result<()> {
    backward_impl(
        shape,
        params,
        x,
        rows,
        masks,
        acts,
        d_out,
        None,
        Some(d_x),
        scratch,
        packed,
    )
}

#[allow(clippy::too_many_arguments)]
fn backward_impl(
    shape: &MlpShape,
    params: &[f32],
    x: &[f32],
    rows: usize,
    masks: Option<&[f32]>,
    acts: &[f32],
    d_out: &[f32],
    mut grad: Option<&mut [f32]>,
    d_x: Option<&mut [f32]>,
    scratch: &mut [f32],
    packed: Option<&PackedWeights>,
) -> Result<()> {
    check_forward(shape, params, x, rows, masks, acts)?;
    let w = shape.max_width();
    if rows.checked_mul(shape.n_out) != Some(d_out.len())
        || grad.as_deref().is_some_and(|g| g.len() != params.len())
        || scratch.len() < 2 * rows * w
        || packed.is_some_and(|p| p.shape != *shape)
    {
        return Err(Error::DimensionMismatch);
    }
    if let Some(d) = d_x.as_deref() {
        if d.len() != x.len() {
            return Err(Error::DimensionMismatch);
        }
    }
    let ht = shape.hidden_total();
    let (cur, next) = scratch
        .split_at_mut_checked(rows * w)
        .ok_or(Error::DimensionMismatch)?;
    let next = next.get_mut(..rows * w).ok_or(Error::DimensionMismatch)?;
    cur.get_mut(..d_out.len())
        .ok_or(Error::DimensionMismatch)?
        .copy_from_slice(d_out);
    let mut d_x = d_x;
    for l in (0..shape.layers()).rev() {
        let (n_in, n_out) = shape.layer_dims(l);
        let no = n_out.max(1);
        let po = shape.param_offset(l);
        let delta = cur.get_mut(..rows * n_out).unwrap_or(&mut []);
        if l < shape.depth {
            // Through the mask and the ReLU: a = m·max(z, 0), so ∂a/∂z = m where a > 0
            // (if m = 0 the gradient is 0 anyway).
            let mo = shape.mask_offset(l);
            let ao = shape.act_offset(l, rows);
            let a = acts.get(ao..ao + rows * n_out).unwrap_or(&[]);
            for (k, (dr, ar)) in delta
                .chunks_exact_mut(no)
                .zip(a.chunks_exact(no))
                .enumerate()
            {
                // Branch-free selects, as in the forward pass (they vectorise).
                match masks.and_then(|m| m.get(k * ht + mo..k * ht + mo + n_out)) {
                    Some(mr) => {
                        for ((dv, av), mv) in dr.iter_mut().zip(ar).zip(mr) {
                            let p = *dv * mv;
                            *dv = if *av > 0.0 { p } else { 0.0 };
                        }
                    }
                    None => {
                        for (dv, av) in dr.iter_mut().zip(ar) {
                            *dv = if *av > 0.0 { *dv } else { 0.0 };
                        }
                    }
                }
            }
        }
        let input: &[f32] = if l == 0 {
            x
        } else {
            let o = shape.act_offset(l - 1, rows);
            acts.get(o..o + rows * n_in).unwrap_or(&[])
        };
        if let Some(grad) = grad.as_deref_mut() {
            let g = grad.get_mut(po..po + (n_in + 1) * n_out).unwrap_or(&mut []);
            let (gw, gb) = g
                .split_at_mut_checked(n_in * n_out)
                .unwrap_or((&mut [], &mut []));
            if BLOCKED_GRAD_W {
                grad_weights(input, delta, n_in, n_out, gw);
            } else {
                // One axpy per row and input: the same order as `grad_weights`.
                for (dr, xr) in delta.chunks_exact(no).zip(input.chunks_exact(n_in.max(1))) {
                    for (xv, gr) in xr.iter().zip(gw.chunks_exact_mut(no)) {
                        kernel::axpy(*xv, dr, gr);
                    }
                }
            }
            for dr in delta.chunks_exact(no) {
                for (g, d) in gb.iter_mut().zip(dr) {
                    *g += d;
                }
            }
        }
        let need_dx = l > 0 || d_x.is_some();
        if need_dx {
            let (wt, _) = layer_params(shape, params, l);
            let out: &mut [f32] = if l == 0 {
                match d_x.as_deref_mut() {
                    Some(d) => d,
                    None => &mut [],
                }
            } else {
                next.get_mut(..rows * n_in).unwrap_or(&mut [])
            };
            match packed {
                Some(p) if WIDE => input_gradient_wide(wt, p.layer(l), delta, n_in, n_out, out),
                Some(p) => input_gradient_packed(p.layer(l), delta, n_in, n_out, out),
                None => input_gradient::<DOT_TILES>(wt, delta, n_in, n_out, out),
            }
        }
        if l > 0 {
            if let (Some(c), Some(nx)) = (cur.get_mut(..rows * n_in), next.get(..rows * n_in)) {
                c.copy_from_slice(nx);
            }
        }
    }
    Ok(())
}

/// Two rows of `∂x = Δ W` (`δ_in,ki = Σ_j W_ij δ_kj`, each a [`kernel::dot`] of weight row
/// `i` with `δ_k`): tiles of 2 rows × 4 inputs ([`kernel::dot_2x4`], the same bits), then
/// single inputs. `d` holds the two `δ` rows, `out` the two output rows.
#[inline(always)]
fn input_gradient_pair(wt: &[f32], d: &[f32], n_out: usize, out: &mut [f32]) {
    let no = n_out.max(1);
    let (Some((d0, d1)), Some((o0, o1))) = (
        d.split_at_checked(d.len() / 2),
        out.split_at_mut_checked(out.len() / 2),
    ) else {
        return;
    };
    let mut w4 = wt.chunks_exact(no.saturating_mul(4));
    let mut done = 0;
    for ((w, p0), p1) in (&mut w4)
        .zip(o0.chunks_exact_mut(4))
        .zip(o1.chunks_exact_mut(4))
    {
        let mut rows = w.chunks_exact(no);
        let (Some(w0), Some(w1), Some(w2), Some(w3)) =
            (rows.next(), rows.next(), rows.next(), rows.next())
        else {
            return;
        };
        let [t0, t1] = kernel::dot_2x4(d0, d1, [w0, w1, w2, w3]);
        for ((a, b), (ta, tb)) in p0.iter_mut().zip(p1.iter_mut()).zip(t0.iter().zip(&t1)) {
            (*a, *b) = (*ta, *tb);
        }
        done += 4;
    }
    for (i, wr) in w4.remainder().chunks_exact(no).enumerate() {
        if let (Some(p0), Some(p1)) = (o0.get_mut(done + i), o1.get_mut(done + i)) {
            *p0 = kernel::dot(wr, d0);
            *p1 = kernel::dot(wr, d1);
        }
    }
}

/// `∂x = Δ W` for every row of `delta` (`rows × n_out`) into `out` (`rows × n_in`), every
/// entry a [`kernel::dot`] of a weight row with a `δ` row (bit-identical): with `TILES`
/// ([`DOT_TILES`], and the wide form) pairs of rows in 2 × 4 tiles (eight independent
/// accumulators instead of one dependent chain per dot), else and for an odd last row one dot
/// per entry.
fn input_gradient<const TILES: bool>(
    wt: &[f32],
    delta: &[f32],
    n_in: usize,
    n_out: usize,
    out: &mut [f32],
) {
    let (ni, no) = (n_in.max(1), n_out.max(1));
    let mut pairs = 0usize;
    if TILES {
        let d2 = delta.chunks_exact(no.saturating_mul(2));
        for (d, o) in d2.zip(out.chunks_exact_mut(ni.saturating_mul(2))) {
            input_gradient_pair(wt, d, n_out, o);
            pairs += 1;
        }
    }
    let (rest_d, rest_o) = (
        delta
            .get(pairs.saturating_mul(no.saturating_mul(2))..)
            .unwrap_or(&[]),
        out.get_mut(pairs.saturating_mul(ni.saturating_mul(2))..)
            .unwrap_or(&mut []),
    );
    for (dr, or) in rest_d.chunks_exact(no).zip(rest_o.chunks_exact_mut(ni)) {
        for (o, wr) in or.iter_mut().zip(wt.chunks_exact(no)) {
            *o = kernel::dot(wr, dr);
        }
    }
}

/// `∂x = Δ W` from panel-packed transposed weights (`packed`: one layer's block of
/// [`PackedWeights`]) into `out` (`rows × n_in`), the same bits as [`input_gradient`]: every
/// entry is the [`kernel::dot`] order, by [`kernel::dot_panel`] over `PANEL` inputs at a
/// time. Panels outside, rows inside, so that one panel (`n_out × PANEL` floats, 6.4 kB for
/// 200 × 8) stays in L1 while the `δ` rows stream past. Bounded by the sizes.
fn input_gradient_packed(
    packed: &[f32],
    delta: &[f32],
    n_in: usize,
    n_out: usize,
    out: &mut [f32],
) {
    let (ni, no) = (n_in.max(1), n_out.max(1));
    // `max(1)`s and zips: no chunk-size or length-mismatch panic path (the firmware's
    // no-panic proof).
    for (p, panel) in packed
        .chunks_exact(no.saturating_mul(PANEL).max(1))
        .take(n_in.div_ceil(PANEL))
        .enumerate()
    {
        let i0 = p * PANEL;
        for (dr, or) in delta.chunks_exact(no).zip(out.chunks_exact_mut(ni)) {
            let v = kernel::dot_panel::<PANEL>(panel, dr);
            // Inputs past `n_in` (the zero padding of the last panel) are not written.
            for (o, x) in or.iter_mut().skip(i0).zip(v) {
                *o = x;
            }
        }
    }
}

/// The wide form of the packed input gradient ([`WIDE`]): layers of at least
/// [`PACKED_BELOW`] outputs by 2 × 4 dot tiles over the weight rows `wt`
/// ([`input_gradient`]), narrower ones (the heads, whose dots are mostly tail) by tiles of
/// 4 rows × 16 inputs from `packed` (one layer's block of [`PackedWeights`] in panels of
/// `PANEL_PAD` = 16 inputs, the AVX builds' `PANEL`, [`input_gradient_tiles`]). The same bits
/// as [`input_gradient_packed`]. Measured
/// with AVX2: the dot tiles take 8 ymm accumulators where `dot_panel`'s 16-wide lane sets
/// spill (docs/bench-imitation.md); with SSE2 both tiles spill, hence the portable form there.
#[inline(always)]
fn input_gradient_wide(
    wt: &[f32],
    packed: &[f32],
    delta: &[f32],
    n_in: usize,
    n_out: usize,
    out: &mut [f32],
) {
    if n_out >= PACKED_BELOW {
        input_gradient::<true>(wt, delta, n_in, n_out, out);
    } else {
        input_gradient_tiles::<4, 16, PANEL_PAD>(packed, delta, n_in, n_out, out);
    }
}

/// Lane `l` of [`kernel::dot`]'s order for `R` rows × `C` inputs: `Σ_{j ≡ l mod 8, j < n}
/// d_r[j] · panel[j·P + c0 + c]`, `j` ascending, from `0` — what `dot` accumulates in its
/// lane `l` (element `j` goes to lane `j mod 8`, the tail included). One accumulator per
/// entry, vectorised across the `C` inputs. Bounded by `n / 8 + 1` steps (`n` cut to the
/// shortest row).
#[inline(always)]
fn lane_sums<const R: usize, const C: usize, const P: usize>(
    panel: &[f32],
    c0: usize,
    d: [&[f32]; R],
    n: usize,
    l: usize,
) -> [[f32; C]; R] {
    let mut a = [[0.0f32; C]; R];
    // Every row cut to the common length: `min` proves the cuts, and the cuts let LLVM keep
    // the accumulators in registers (measured 1.6x faster than unchecked-length rows).
    let n = d.iter().fold(n, |m, s| m.min(s.len()));
    let d: [&[f32]; R] = core::array::from_fn(|r| d[r].get(..n).unwrap_or(&[]));
    let mut j = l;
    while j < n {
        let w = chunk::<C>(panel, j * P + c0);
        let v: [f32; R] = core::array::from_fn(|r| d[r].get(j).copied().unwrap_or(0.0));
        for r in 0..R {
            for c in 0..C {
                a[r][c] += v[r] * w[c];
            }
        }
        j += kernel::LANES;
    }
    a
}

/// Element-wise `a + b` of two tiles.
#[inline(always)]
fn add_tiles<const R: usize, const C: usize>(
    mut a: [[f32; C]; R],
    b: [[f32; C]; R],
) -> [[f32; C]; R] {
    for r in 0..R {
        for c in 0..C {
            a[r][c] += b[r][c];
        }
    }
    a
}

/// `∂x = Δ W` from panel-packed transposed weights (`packed`: one layer's block of
/// [`PackedWeights`] in panels of `P` inputs) into `out` (`rows × n_in`), every entry
/// bit-identical to the [`kernel::dot`] of its weight row with its `δ` row: the 8 lanes of
/// `dot`'s order ([`lane_sums`]) combined in `dot`'s tree
/// `((l0 + l4) + (l2 + l6)) + ((l1 + l5) + (l3 + l7))`, for tiles of `R` rows × `C` inputs
/// (`C` divides `P`). Panels outside, rows inside, so that one panel stays in L1 while the
/// `δ` rows stream past; a last partial tile repeats the last row and drops its copies.
/// Bounded by the sizes.
#[inline(always)]
fn input_gradient_tiles<const R: usize, const C: usize, const P: usize>(
    packed: &[f32],
    delta: &[f32],
    n_in: usize,
    n_out: usize,
    out: &mut [f32],
) {
    const { assert!(C > 0 && P % C == 0) };
    let (ni, no) = (n_in.max(1), n_out.max(1));
    let rows = (delta.len() / no).min(out.len() / ni);
    // `max(1)`s, `get`s and zips: no division, chunk-size or index panic path (the
    // firmware's no-panic proof).
    for (p, panel) in packed
        .chunks_exact(no.saturating_mul(P).max(1))
        .take(n_in.div_ceil(P))
        .enumerate()
    {
        let mut c0 = 0;
        while c0 < P && p * P + c0 < n_in {
            let i0 = p * P + c0;
            let mut k = 0;
            while k < rows {
                let d: [&[f32]; R] = core::array::from_fn(|r| {
                    let kr = (k + r).min(rows - 1);
                    delta.get(kr * no..kr * no + n_out).unwrap_or(&[])
                });
                let lane = |l| lane_sums::<R, C, P>(panel, c0, d, n_out, l);
                let t = add_tiles(
                    add_tiles(add_tiles(lane(0), lane(4)), add_tiles(lane(2), lane(6))),
                    add_tiles(add_tiles(lane(1), lane(5)), add_tiles(lane(3), lane(7))),
                );
                for (r, tr) in t.iter().enumerate().take(rows - k) {
                    let o = out
                        .get_mut((k + r) * ni..(k + r) * ni + n_in)
                        .unwrap_or(&mut []);
                    // Inputs past `n_in` (the zero padding of the last panel) are not written.
                    for (ov, x) in o.iter_mut().skip(i0).zip(tr) {
                        *ov = *x;
                    }
                }
                k += R;
            }
            c0 += C;
        }
    }
}

/// One 4 × C block of `∂W += Xᵀ Δ`: inputs `i0..i0+4`, outputs `j0..j0+C`, each entry summed
/// over the rows `k = 0, 1, …` in order from its current value (the order of one `axpy` per
/// row and input); four named accumulators so that they stay in registers.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn grad_w_block4<const C: usize>(
    input: &[f32],
    delta: &[f32],
    n_in: usize,
    n_out: usize,
    i0: usize,
    j0: usize,
    gw: &mut [f32],
) {
    let mut a0 = *chunk::<C>(gw, i0 * n_out + j0);
    let mut a1 = *chunk::<C>(gw, (i0 + 1) * n_out + j0);
    let mut a2 = *chunk::<C>(gw, (i0 + 2) * n_out + j0);
    let mut a3 = *chunk::<C>(gw, (i0 + 3) * n_out + j0);
    for (dr, xr) in delta
        .chunks_exact(n_out.max(1))
        .zip(input.chunks_exact(n_in.max(1)))
    {
        let d = chunk::<C>(dr, j0);
        let [v0, v1, v2, v3] = *chunk::<4>(xr, i0);
        for c in 0..C {
            a0[c] += v0 * d[c];
            a1[c] += v1 * d[c];
            a2[c] += v2 * d[c];
            a3[c] += v3 * d[c];
        }
    }
    for (r, a) in [a0, a1, a2, a3].iter().enumerate() {
        store(gw, (i0 + r) * n_out + j0, a);
    }
}

/// One 1 × C block of `∂W += Xᵀ Δ` (input `i0`), same order as [`grad_w_block4`].
#[inline(always)]
fn grad_w_block1<const C: usize>(
    input: &[f32],
    delta: &[f32],
    n_in: usize,
    n_out: usize,
    i0: usize,
    j0: usize,
    gw: &mut [f32],
) {
    let mut a0 = *chunk::<C>(gw, i0 * n_out + j0);
    for (dr, xr) in delta
        .chunks_exact(n_out.max(1))
        .zip(input.chunks_exact(n_in.max(1)))
    {
        let d = chunk::<C>(dr, j0);
        let v0 = xr.get(i0).copied().unwrap_or(0.0);
        for c in 0..C {
            a0[c] += v0 * d[c];
        }
    }
    store(gw, i0 * n_out + j0, &a0);
}

/// `∂W += Xᵀ Δ` (`X`: `rows × n_in`, `Δ`: `rows × n_out`, `∂W`: `n_in × n_out`), every entry
/// summed over the rows in order (bit-identical to one `axpy` per row and input, checked by
/// `blocked_backward_equals_plain_reference_bitwise`). Blocks of 4 inputs (then single inputs)
/// × [`column_blocks`] outputs; bounded by the sizes.
fn grad_weights(input: &[f32], delta: &[f32], n_in: usize, n_out: usize, gw: &mut [f32]) {
    let mut i = 0;
    while i < n_in {
        if i + RB <= n_in {
            column_blocks(n_out, |j, w| {
                by_width!(w, grad_w_block4(input, delta, n_in, n_out, i, j, gw));
            });
            i += RB;
        } else {
            column_blocks(n_out, |j, w| {
                by_width!(w, grad_w_block1(input, delta, n_in, n_out, i, j, gw));
            });
            i += 1;
        }
    }
}

/// Glorot/Xavier-normal initialisation with ReLU gain (`std = √2·√(2/(n_l + m_l))`) for the
/// weights and `U(−0.1, 0.1)` for the biases (the prob_mbrl anchor defaults), drawn layer by
/// layer in storage order from `rng`.
///
/// # Errors
/// [`MlpShape::validate`]'s errors; [`Error::DimensionMismatch`] if
/// `params.len() != param_count()`. Nothing is drawn then.
pub fn init_params(shape: &MlpShape, rng: &mut Rng, params: &mut [f32]) -> Result<()> {
    shape.validate()?;
    if params.len() != shape.param_count() {
        return Err(Error::DimensionMismatch);
    }
    let mut rest = params;
    for l in 0..shape.layers() {
        let (a, b) = shape.layer_dims(l);
        let std = libm::sqrtf(2.0) * libm::sqrtf(2.0 / (a + b) as f32);
        let (w, r) = rest
            .split_at_mut_checked(a * b)
            .ok_or(Error::DimensionMismatch)?;
        let (bias, r) = r.split_at_mut_checked(b).ok_or(Error::DimensionMismatch)?;
        rest = r;
        for v in w.iter_mut() {
            *v = std * rng.normal();
        }
        for v in bias.iter_mut() {
            *v = rng.uniform_in(-0.1, 0.1);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::StreamId;

    /// Plain scalar reference of the forward pass (same per-output order).
    fn reference_forward(shape: &MlpShape, p: &[f32], x: &[f32], mask: Option<&[f32]>) -> Vec<f32> {
        let mut cur = x.to_vec();
        let mut mo = 0;
        for l in 0..shape.layers() {
            let (a, b) = shape.layer_dims(l);
            let po = shape.param_offset(l);
            let mut out = vec![0.0f32; b];
            for j in 0..b {
                let mut acc = p[po + a * b + j];
                for i in 0..a {
                    acc += cur[i] * p[po + i * b + j];
                }
                out[j] = acc;
            }
            if l < shape.depth {
                for j in 0..b {
                    let m = mask.map_or(1.0, |m| m[mo + j]);
                    out[j] = if out[j] > 0.0 { out[j] * m } else { 0.0 };
                }
                mo += b;
            }
            cur = out;
        }
        cur
    }

    fn setup(shape: &MlpShape, rows: usize, seed: u64) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let mut r = Rng::stream(seed, StreamId::BNN_INIT);
        let mut p = vec![0.0; shape.param_count()];
        init_params(shape, &mut r, &mut p).unwrap();
        let mut x = vec![0.0; rows * shape.n_in];
        r.fill_normal(&mut x);
        let mut m = vec![0.0; rows * shape.hidden_total()];
        draw_masks(&mut r, 0.1, &mut m).unwrap();
        (p, x, m)
    }

    #[test]
    fn shape_bookkeeping() {
        let s = MlpShape::new(7, &[200, 200], 10);
        s.validate().unwrap();
        assert_eq!(s.param_count(), 8 * 200 + 201 * 200 + 201 * 10);
        assert_eq!(s.hidden_total(), 400);
        assert_eq!(s.max_width(), 200);
        assert_eq!(s.param_offset(2), 8 * 200 + 201 * 200);
        assert_eq!(MlpShape::new(3, &[], 2).param_count(), 8);
        assert_eq!(
            MlpShape::new(3, &[MAX_WIDTH + 1], 2).validate(),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(
            MlpShape::new(3, &[4, 4, 4, 4, 4], 2).validate(),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(
            MlpShape::new(0, &[4], 2).validate(),
            Err(Error::InvalidArgument)
        );
    }

    #[test]
    fn blocked_forward_equals_scalar_reference_bitwise() {
        // Widths that exercise full blocks, row tails and column tails.
        for (shape, rows) in [
            (MlpShape::new(7, &[37, 16], 10), 9usize),
            (MlpShape::new(5, &[32, 33], 2), 4),
            (MlpShape::new(3, &[], 17), 3),
        ] {
            let (p, x, m) = setup(&shape, rows, 11);
            let mut acts = vec![0.0; rows * shape.act_total()];
            forward(&shape, &p, &x, rows, Some(&m), &mut acts).unwrap();
            let out = output(&shape, &acts, rows);
            let ht = shape.hidden_total();
            for k in 0..rows {
                let want = reference_forward(
                    &shape,
                    &p,
                    &x[k * shape.n_in..(k + 1) * shape.n_in],
                    Some(&m[k * ht..(k + 1) * ht]),
                );
                for (a, b) in out[k * shape.n_out..(k + 1) * shape.n_out]
                    .iter()
                    .zip(&want)
                {
                    assert_eq!(a.to_bits(), b.to_bits());
                }
                // A single row computed alone gives the same bits as inside the batch.
                let mut a1 = vec![0.0; shape.act_total()];
                forward(
                    &shape,
                    &p,
                    &x[k * shape.n_in..(k + 1) * shape.n_in],
                    1,
                    Some(&m[k * ht..(k + 1) * ht]),
                    &mut a1,
                )
                .unwrap();
                assert_eq!(output(&shape, &a1, 1), &want[..]);
            }
        }
    }

    /// Backward vs central finite differences (in f64 of the f32 forward with a linear loss
    /// `L = Σ c ⊙ out`) for every layer's weights and biases and for the inputs.
    #[test]
    fn backward_matches_finite_differences_every_layer() {
        let shape = MlpShape::new(4, &[6, 5, 7], 3);
        let rows = 3;
        let (p, x, m) = setup(&shape, rows, 5);
        let mut c = vec![0.0f32; rows * shape.n_out];
        Rng::from_seed(9).fill_normal(&mut c);
        let loss = |p: &[f32], x: &[f32]| -> f64 {
            let mut acts = vec![0.0; rows * shape.act_total()];
            forward(&shape, p, x, rows, Some(&m), &mut acts).unwrap();
            output(&shape, &acts, rows)
                .iter()
                .zip(&c)
                .map(|(o, c)| *o as f64 * *c as f64)
                .sum()
        };
        let mut acts = vec![0.0; rows * shape.act_total()];
        forward(&shape, &p, &x, rows, Some(&m), &mut acts).unwrap();
        let mut grad = vec![0.0; p.len()];
        let mut dx = vec![0.0; x.len()];
        let mut scratch = vec![0.0; backward_scratch(&shape, rows)];
        backward(
            &shape,
            &p,
            &x,
            rows,
            Some(&m),
            &acts,
            &c,
            &mut grad,
            Some(&mut dx),
            &mut scratch,
            None,
        )
        .unwrap();
        let h = 2e-3f32;
        // Which ReLU units are off (exactly 0) at parameters `p`: central differences are
        // only valid where no unit switches within ±h, so such parameters are skipped.
        let off = |p: &[f32], x: &[f32]| -> Vec<bool> {
            let mut acts = vec![0.0; rows * shape.act_total()];
            forward(&shape, p, x, rows, Some(&m), &mut acts).unwrap();
            acts.iter().map(|v| *v == 0.0).collect()
        };
        let base = off(&p, &x);
        let (mut checked, mut skipped) = (0, 0);
        for l in 0..shape.layers() {
            let (a, b) = shape.layer_dims(l);
            let po = shape.param_offset(l);
            for idx in po..po + (a + 1) * b {
                let mut pp = p.clone();
                pp[idx] = p[idx] + h;
                let up = loss(&pp, &x);
                let kink = off(&pp, &x) != base;
                pp[idx] = p[idx] - h;
                let dn = loss(&pp, &x);
                if kink || off(&pp, &x) != base {
                    skipped += 1;
                    continue;
                }
                let fd = (up - dn) / (2.0 * h as f64);
                let g = grad[idx] as f64;
                assert!(
                    (fd - g).abs() <= 2e-3 * (1.0 + g.abs()),
                    "layer {l} param {idx}: fd {fd} vs {g}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked + skipped, shape.param_count());
        assert!(
            skipped * 10 <= shape.param_count(),
            "{skipped} parameters at a kink"
        );
        for i in 0..x.len() {
            let mut xx = x.clone();
            xx[i] = x[i] + h;
            let up = loss(&p, &xx);
            let kink = off(&p, &xx) != base;
            xx[i] = x[i] - h;
            let dn = loss(&p, &xx);
            if kink || off(&p, &xx) != base {
                continue;
            }
            let fd = (up - dn) / (2.0 * h as f64);
            assert!(
                (fd - dx[i] as f64).abs() <= 2e-3 * (1.0 + fd.abs()),
                "x {i}"
            );
        }
        // Gradients are not trivially zero.
        assert!(grad.iter().filter(|g| g.abs() > 1e-6).count() > p.len() / 2);
    }

    /// Plain reference of [`backward`] (one `axpy` per row and input for `∂W`, one `dot` per
    /// row and input for `∂x`), to check the blocked kernels bit for bit.
    #[allow(clippy::too_many_arguments)]
    fn reference_backward(
        shape: &MlpShape,
        p: &[f32],
        x: &[f32],
        rows: usize,
        m: &[f32],
        acts: &[f32],
        d_out: &[f32],
        grad: &mut [f32],
        d_x: &mut [f32],
    ) {
        let ht = shape.hidden_total();
        let mut cur = d_out.to_vec();
        for l in (0..shape.layers()).rev() {
            let (a, b) = shape.layer_dims(l);
            let po = shape.param_offset(l);
            if l < shape.depth {
                let (mo, ao) = (shape.mask_offset(l), shape.act_offset(l, rows));
                for k in 0..rows {
                    for j in 0..b {
                        let av = acts[ao + k * b + j];
                        let d = &mut cur[k * b + j];
                        *d = if av > 0.0 {
                            *d * m[k * ht + mo + j]
                        } else {
                            0.0
                        };
                    }
                }
            }
            let input: Vec<f32> = if l == 0 {
                x.to_vec()
            } else {
                let o = shape.act_offset(l - 1, rows);
                acts[o..o + rows * a].to_vec()
            };
            for k in 0..rows {
                for i in 0..a {
                    kernel::axpy(
                        input[k * a + i],
                        &cur[k * b..(k + 1) * b],
                        &mut grad[po + i * b..po + (i + 1) * b],
                    );
                }
                for j in 0..b {
                    grad[po + a * b + j] += cur[k * b + j];
                }
            }
            let mut next = vec![0.0f32; rows * a];
            for k in 0..rows {
                for i in 0..a {
                    next[k * a + i] =
                        kernel::dot(&p[po + i * b..po + (i + 1) * b], &cur[k * b..(k + 1) * b]);
                }
            }
            if l == 0 {
                d_x.copy_from_slice(&next);
            }
            cur = next;
        }
    }

    #[test]
    fn blocked_backward_equals_plain_reference_bitwise() {
        for (shape, rows) in [
            (MlpShape::new(7, &[200, 37], 10), 9usize),
            (MlpShape::new(5, &[33, 64], 2), 8),
            (MlpShape::new(3, &[], 17), 5),
        ] {
            let (p, x, m) = setup(&shape, rows, 21);
            let mut acts = vec![0.0; rows * shape.act_total()];
            forward(&shape, &p, &x, rows, Some(&m), &mut acts).unwrap();
            let mut c = vec![0.0f32; rows * shape.n_out];
            Rng::from_seed(4).fill_normal(&mut c);
            let mut g0 = vec![0.0f32; p.len()];
            Rng::from_seed(6).fill_normal(&mut g0);
            let (mut g1, mut g2) = (g0.clone(), g0.clone());
            let (mut dx1, mut dx2) = (vec![0.0; x.len()], vec![0.0; x.len()]);
            let mut scratch = vec![0.0; backward_scratch(&shape, rows)];
            backward(
                &shape,
                &p,
                &x,
                rows,
                Some(&m),
                &acts,
                &c,
                &mut g1,
                Some(&mut dx1),
                &mut scratch,
                None,
            )
            .unwrap();
            reference_backward(&shape, &p, &x, rows, &m, &acts, &c, &mut g2, &mut dx2);
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&g1), bits(&g2), "{shape:?}");
            assert_eq!(bits(&dx1), bits(&dx2), "{shape:?}");
            assert!(g1.iter().zip(&g0).filter(|(a, b)| a != b).count() > p.len() / 2);
            // The input-only adjoint gives the same bits of ∂x.
            let mut dx3 = vec![f32::NAN; x.len()];
            backward_input(
                &shape,
                &p,
                &x,
                rows,
                Some(&m),
                &acts,
                &c,
                &mut dx3,
                &mut scratch,
                None,
            )
            .unwrap();
            assert_eq!(bits(&dx3), bits(&dx2), "{shape:?}");
            // With panel-packed transposed weights: the same bits of ∂x and ∂θ.
            let mut buf = vec![f32::NAN; packed_floats(&shape) + 3];
            let packed = PackedWeights::pack(&shape, &p, &mut buf).unwrap();
            let mut dx4 = vec![f32::NAN; x.len()];
            backward_input(
                &shape,
                &p,
                &x,
                rows,
                Some(&m),
                &acts,
                &c,
                &mut dx4,
                &mut scratch,
                Some(&packed),
            )
            .unwrap();
            assert_eq!(bits(&dx4), bits(&dx2), "{shape:?}");
            let (mut g5, mut dx5) = (g0.clone(), vec![f32::NAN; x.len()]);
            backward(
                &shape,
                &p,
                &x,
                rows,
                Some(&m),
                &acts,
                &c,
                &mut g5,
                Some(&mut dx5),
                &mut scratch,
                Some(&packed),
            )
            .unwrap();
            assert_eq!(bits(&g5), bits(&g2), "{shape:?}");
            assert_eq!(bits(&dx5), bits(&dx2), "{shape:?}");
            // Weights packed for another shape are refused.
            let other = MlpShape::new(shape.n_in, &[4], shape.n_out);
            let po = vec![0.0; other.param_count()];
            let mut bo = vec![0.0; packed_floats(&other)];
            let wrong = PackedWeights::pack(&other, &po, &mut bo).unwrap();
            assert_eq!(
                backward_input(
                    &shape,
                    &p,
                    &x,
                    rows,
                    Some(&m),
                    &acts,
                    &c,
                    &mut dx4,
                    &mut scratch,
                    Some(&wrong),
                ),
                Err(Error::DimensionMismatch)
            );
            assert_eq!(
                PackedWeights::pack(&shape, &p, &mut buf[..packed_floats(&shape) - 1]).err(),
                Some(Error::DimensionMismatch)
            );
        }
    }

    /// The two forms of the packed input gradient ([`WIDE`]) run in every build — the wide
    /// one on 16-wide panels (what an AVX2 build packs), the portable one on this build's
    /// panels — and give the bits of a plain [`kernel::dot`] per entry: an AVX2 build and a
    /// default build compute the same gradient.
    #[test]
    fn wide_and_portable_input_gradients_agree_bitwise() {
        let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        for (rows, n_in, n_out) in [
            (100usize, 200usize, 200usize),
            (100, 200, 10),
            (100, 200, 2),
            (7, 37, 45),
            (9, 33, 31),
            (3, 5, 200),
            (1, 1, 1),
        ] {
            let mut rng = Rng::stream(5, StreamId::PRIOR);
            let mut v = |n: usize| {
                let mut x = vec![0.0f32; n];
                rng.fill_normal(&mut x);
                x
            };
            let (wt, bias, delta) = (v(n_in * n_out), v(n_out), v(rows * n_out));
            let mut reference = vec![0.0f32; rows * n_in];
            for k in 0..rows {
                for i in 0..n_in {
                    reference[k * n_in + i] = kernel::dot(
                        &wt[i * n_out..(i + 1) * n_out],
                        &delta[k * n_out..(k + 1) * n_out],
                    );
                }
            }
            let shape = MlpShape::new(n_in, &[], n_out);
            let params: Vec<f32> = wt.iter().chain(&bias).copied().collect();
            let mut buf = vec![f32::NAN; packed_floats(&shape)];
            let portable = PackedWeights::pack(&shape, &params, &mut buf).unwrap();
            let mut dx = vec![f32::NAN; rows * n_in];
            input_gradient_packed(portable.layer(0), &delta, n_in, n_out, &mut dx);
            assert_eq!(
                bits(&dx),
                bits(&reference),
                "portable {rows}x{n_in}x{n_out}"
            );
            let mut buf16 = vec![f32::NAN; packed_floats(&shape)];
            let wide = PackedWeights::pack_panels(&shape, &params, &mut buf16, PANEL_PAD).unwrap();
            let mut dx = vec![f32::NAN; rows * n_in];
            input_gradient_wide(&wt, wide.layer(0), &delta, n_in, n_out, &mut dx);
            assert_eq!(bits(&dx), bits(&reference), "wide {rows}x{n_in}x{n_out}");
            // Both branches of the wide form, whatever the layer's width.
            let mut dx = vec![f32::NAN; rows * n_in];
            input_gradient_tiles::<4, 16, PANEL_PAD>(wide.layer(0), &delta, n_in, n_out, &mut dx);
            assert_eq!(
                bits(&dx),
                bits(&reference),
                "lane tiles {rows}x{n_in}x{n_out}"
            );
            let mut dx = vec![f32::NAN; rows * n_in];
            input_gradient::<true>(&wt, &delta, n_in, n_out, &mut dx);
            assert_eq!(
                bits(&dx),
                bits(&reference),
                "dot tiles {rows}x{n_in}x{n_out}"
            );
        }
        // A panel width that does not divide the padding is refused.
        let shape = MlpShape::new(3, &[], 2);
        let params = vec![0.0f32; shape.param_count()];
        let mut buf = vec![0.0f32; packed_floats(&shape)];
        assert_eq!(
            PackedWeights::pack_panels(&shape, &params, &mut buf, 3).err(),
            Some(Error::InvalidArgument)
        );
    }

    #[test]
    fn masks_have_the_dropout_rate_and_bad_sizes_are_rejected() {
        let mut r = Rng::from_seed(1);
        let mut m = vec![0.0; 20_000];
        draw_masks(&mut r, 0.1, &mut m).unwrap();
        let zeros = m.iter().filter(|v| **v == 0.0).count() as f32 / m.len() as f32;
        assert!((zeros - 0.1).abs() < 0.01);
        assert!(m.iter().all(|v| *v == 0.0 || *v == 1.0 / 0.9));
        assert_eq!(draw_masks(&mut r, 1.0, &mut m), Err(Error::InvalidArgument));
        let shape = MlpShape::new(2, &[3], 1);
        let p = vec![0.0; shape.param_count()];
        let mut acts = vec![7.0; shape.act_total()];
        assert_eq!(
            forward(&shape, &p, &[1.0], 1, None, &mut acts),
            Err(Error::DimensionMismatch)
        );
        assert!(acts.iter().all(|v| *v == 7.0));
    }
}

//! A learned policy `π_θ` (thesis Algorithm 3's output) saved for deployment: its weights,
//! action bounds and input scaling in a versioned little-endian layout with a CRC-32
//! (`docs/policy-format.md`), so a policy optimised on a host drives the same on a
//! microcontroller.
//!
//! The buffer is a sequence of 32-bit little-endian words (`f32` as their IEEE bits):
//! 1. header: magic [`MAGIC`] (`"CSPL"`), [`VERSION`], total bytes;
//! 2. the shape: inputs `D`, depth `L`, the four hidden widths (entries at `L..` are 0),
//!    outputs `U`, then the parameter count `P`;
//! 3. the `U` lower then the `U` upper action bounds;
//! 4. the input scaling ([`InputScale`]): the `D` offsets then the `D` scales;
//! 5. the `P` parameters in the [`crate::bnn::mlp`] layout (per layer the weights
//!    input-major, then the biases);
//! 6. the CRC-32 ([`crc32`], zlib's) of every byte before it.
//!
//! [`load`] accepts only a buffer of the expected shape and writes nothing unless every check
//! passes.

use crate::bnn::mlp::{MlpShape, MAX_HIDDEN};
use crate::learn::crc32;
use crate::rollout::{InputScale, Policy};
use crate::{Error, Result};

/// First word of a saved policy: the bytes `"CSPL"`.
pub const MAGIC: u32 = u32::from_le_bytes(*b"CSPL");
/// Layout version written by [`save`] and the only one [`load`] reads.
pub const VERSION: u32 = 1;
/// Words before the bounds: magic, version, bytes, `D`, `L`, four widths, `U`, `P`.
pub const HEADER_WORDS: usize = 11;

/// Bytes of a saved policy of `shape` (saturating): `4·(11 + 2U + 2D + P + 1)`.
pub const fn saved_len(shape: &MlpShape) -> usize {
    let words = (HEADER_WORDS + 1)
        .saturating_add(shape.n_out.saturating_mul(2))
        .saturating_add(shape.n_in.saturating_mul(2))
        .saturating_add(shape.param_count());
    words.saturating_mul(4)
}

/// The shape words of the header (`D`, `L`, widths, `U`, `P`), or `None` if a size does not
/// fit 32 bits.
fn shape_words(shape: &MlpShape) -> Option<[u32; HEADER_WORDS - 3]> {
    let mut w = [0u32; HEADER_WORDS - 3];
    let word = |v: usize| u32::try_from(v).ok();
    let mut hidden = [0u32; MAX_HIDDEN];
    for (i, (o, h)) in hidden.iter_mut().zip(shape.hidden).enumerate() {
        if i < shape.depth {
            *o = word(h)?;
        }
    }
    let [h0, h1, h2, h3] = hidden;
    let vals = [
        word(shape.n_in)?,
        word(shape.depth)?,
        h0,
        h1,
        h2,
        h3,
        word(shape.n_out)?,
        word(shape.param_count())?,
    ];
    crate::math::copy_prefix(&mut w, &vals);
    Some(w)
}

fn word_at(buf: &[u8], i: usize) -> Result<u32> {
    match buf.get(4 * i..4 * i + 4) {
        Some(&[a, b, c, d]) => Ok(u32::from_le_bytes([a, b, c, d])),
        _ => Err(Error::BufferTooSmall),
    }
}

/// The parts of a policy that [`load`] writes: parameters (`P`), action bounds (`U` each)
/// and input scaling (`D` each).
pub struct PolicyParts<'a> {
    /// Parameters, [`crate::bnn::mlp`] layout.
    pub params: &'a mut [f32],
    /// Lower action bounds.
    pub low: &'a mut [f32],
    /// Upper action bounds.
    pub high: &'a mut [f32],
    /// Input offsets ([`InputScale::mean`]).
    pub mean: &'a mut [f32],
    /// Input scales ([`InputScale::std`]).
    pub std: &'a mut [f32],
}

/// Writes `policy` with its input scaling `scale` (module documentation) into `out` and
/// returns the bytes written ([`saved_len`]). The bytes are the same on every target.
///
/// # Errors
/// [`Error::BufferTooSmall`] if `out` is shorter than [`saved_len`] (nothing written then);
/// [`InputScale::validate`]'s errors; [`Error::CapacityExceeded`] for sizes beyond 32 bits
/// (impossible for a validated shape).
pub fn save(policy: &Policy<'_>, scale: &InputScale<'_>, out: &mut [u8]) -> Result<usize> {
    let shape = policy.shape();
    scale.validate(shape.n_in)?;
    let len = saved_len(shape);
    let header = shape_words(shape).ok_or(Error::CapacityExceeded)?;
    let total = u32::try_from(len).map_err(|_| Error::CapacityExceeded)?;
    let buf = out.get_mut(..len).ok_or(Error::BufferTooSmall)?;
    let (low, high) = policy.bounds();
    let values = low
        .iter()
        .chain(high)
        .chain(scale.mean)
        .chain(scale.std)
        .chain(policy.params());
    let words = [MAGIC, VERSION, total]
        .into_iter()
        .chain(header)
        .chain(values.map(|v| v.to_bits()));
    let (body, tail) = buf
        .split_at_mut_checked(len - 4)
        .ok_or(Error::BufferTooSmall)?;
    for (dst, w) in body.chunks_exact_mut(4).zip(words) {
        crate::math::copy_prefix(dst, &w.to_le_bytes());
    }
    crate::math::copy_prefix(tail, &crc32(body).to_le_bytes());
    Ok(len)
}

/// Reads a policy saved by [`save`] into `out`, for a policy of `shape`.
///
/// # Errors
/// Everything is checked before anything is written (the outputs are then unchanged):
/// [`Error::BufferTooSmall`] (shorter than header and checksum); [`Error::InvalidArgument`]
/// (wrong magic or version, CRC mismatch, a width word beyond the depth not 0, bounds not
/// increasing, a scale `≤ 0`); [`Error::DimensionMismatch`] (length differs from the
/// recorded one, a shape other than `shape`, or output lengths other than `P`, `U`, `U`,
/// `D`, `D`); [`Error::NonFinite`] (a NaN or infinite bound, scaling or parameter).
pub fn load(shape: &MlpShape, buf: &[u8], out: PolicyParts<'_>) -> Result<()> {
    if buf.len() < 4 * (HEADER_WORDS + 1) {
        return Err(Error::BufferTooSmall);
    }
    if word_at(buf, 0)? != MAGIC || word_at(buf, 1)? != VERSION {
        return Err(Error::InvalidArgument);
    }
    if word_at(buf, 2)? as usize != buf.len() || buf.len() % 4 != 0 {
        return Err(Error::DimensionMismatch);
    }
    let (body, tail) = buf
        .split_at_checked(buf.len() - 4)
        .ok_or(Error::BufferTooSmall)?;
    if crc32(body).to_le_bytes() != tail {
        return Err(Error::InvalidArgument);
    }
    // Width words beyond the recorded depth must be 0 (`save` writes 0 there).
    let depth = word_at(buf, 4)? as usize;
    for i in 0..MAX_HIDDEN {
        if i >= depth && word_at(buf, 5 + i)? != 0 {
            return Err(Error::InvalidArgument);
        }
    }
    let expect = shape_words(shape).ok_or(Error::CapacityExceeded)?;
    for (i, w) in expect.iter().enumerate() {
        if word_at(buf, 3 + i)? != *w {
            return Err(Error::DimensionMismatch);
        }
    }
    let (d, u, p) = (shape.n_in, shape.n_out, shape.param_count());
    let PolicyParts {
        params,
        low,
        high,
        mean,
        std,
    } = out;
    if buf.len() != saved_len(shape)
        || low.len() != u
        || high.len() != u
        || mean.len() != d
        || std.len() != d
        || params.len() != p
    {
        return Err(Error::DimensionMismatch);
    }
    let value = |i: usize| word_at(buf, HEADER_WORDS + i).map(f32::from_bits);
    for i in 0..2 * u + 2 * d + p {
        if !value(i)?.is_finite() {
            return Err(Error::NonFinite);
        }
    }
    for j in 0..u {
        if value(j)? >= value(u + j)? {
            return Err(Error::InvalidArgument);
        }
    }
    for j in 0..d {
        if value(2 * u + d + j)? <= 0.0 {
            return Err(Error::InvalidArgument);
        }
    }
    // Every check passed: write.
    let fill = |dst: &mut [f32], from: usize| -> Result<()> {
        for (i, v) in dst.iter_mut().enumerate() {
            *v = value(from + i)?;
        }
        Ok(())
    };
    fill(low, 0)?;
    fill(high, u)?;
    fill(mean, 2 * u)?;
    fill(std, 2 * u + d)?;
    fill(params, 2 * u + 2 * d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bnn::mlp;
    use crate::rng::{Rng, StreamId};

    /// Parameters, bounds, offsets and scales of a test policy.
    type Parts = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>);

    fn parts(shape: &MlpShape, seed: u64) -> Parts {
        let mut p = vec![0.0; shape.param_count()];
        mlp::init_params(shape, &mut Rng::stream(seed, StreamId::IMITATION), &mut p).unwrap();
        let low = (0..shape.n_out).map(|j| -1.0 - j as f32).collect();
        let high = (0..shape.n_out).map(|j| 0.5 + j as f32).collect();
        let mean = (0..shape.n_in).map(|j| 10.0 * j as f32).collect();
        let std = (0..shape.n_in).map(|j| 0.5 + j as f32).collect();
        (p, low, high, mean, std)
    }

    fn saved(shape: &MlpShape, seed: u64) -> Vec<u8> {
        let (p, lo, hi, m, sd) = parts(shape, seed);
        let pol = Policy::new(*shape, &p, &lo, &hi).unwrap();
        let sc = InputScale { mean: &m, std: &sd };
        let mut b = vec![0u8; saved_len(shape)];
        assert_eq!(save(&pol, &sc, &mut b), Ok(b.len()));
        b
    }

    fn load_into(shape: &MlpShape, b: &[u8], o: &mut Parts) -> Result<()> {
        let parts = PolicyParts {
            params: &mut o.0,
            low: &mut o.1,
            high: &mut o.2,
            mean: &mut o.3,
            std: &mut o.4,
        };
        load(shape, b, parts)
    }

    /// Rewrites the CRC after a deliberate change, so the checks behind it are reached.
    fn reseal(b: &mut [u8]) {
        let n = b.len();
        let c = crc32(&b[..n - 4]);
        b[n - 4..].copy_from_slice(&c.to_le_bytes());
    }

    fn put(b: &mut [u8], word: usize, v: f32) {
        b[4 * word..4 * word + 4].copy_from_slice(&v.to_bits().to_le_bytes());
        reseal(b);
    }

    const SHAPE: MlpShape = MlpShape::new(5, &[7, 3], 2);

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn layout_is_the_documented_one_and_round_trips_bit_for_bit() {
        let b = saved(&SHAPE, 3);
        let want = parts(&SHAPE, 3);
        let w = |i: usize| u32::from_le_bytes(b[4 * i..4 * i + 4].try_into().unwrap());
        let p_count = (5 + 1) * 7 + (7 + 1) * 3 + (3 + 1) * 2;
        assert_eq!(b.len(), 4 * (11 + 4 + 10 + p_count + 1));
        assert_eq!(&b[..4], b"CSPL");
        let header = [VERSION, b.len() as u32, 5, 2, 7, 3, 0, 0, 2, p_count as u32];
        for (i, h) in header.iter().enumerate() {
            assert_eq!(w(i + 1), *h, "header word {}", i + 1);
        }
        assert_eq!(f32::from_bits(w(11)), want.1[0]);
        assert_eq!(f32::from_bits(w(14)), want.2[1]);
        assert_eq!(f32::from_bits(w(15 + 4)), want.3[4]);
        assert_eq!(f32::from_bits(w(20)), want.4[0]);
        assert_eq!(w(25), want.0[0].to_bits());
        assert_eq!(w(b.len() / 4 - 1), crc32(&b[..b.len() - 4]));
        let mut got = (
            vec![0.0; p_count],
            vec![0.0; 2],
            vec![0.0; 2],
            vec![0.0; 5],
            vec![1.0; 5],
        );
        load_into(&SHAPE, &b, &mut got).unwrap();
        assert_eq!(bits(&got.0), bits(&want.0));
        assert_eq!(
            (&got.1, &got.2, &got.3, &got.4),
            (&want.1, &want.2, &want.3, &want.4)
        );
    }

    #[test]
    fn every_bad_buffer_is_rejected_and_nothing_is_written() {
        let good = saved(&SHAPE, 4);
        let w = |i: usize| 4 * i;
        let mut cases: Vec<(Vec<u8>, Error)> = vec![];
        cases.push((good[..good.len() - 4].to_vec(), Error::DimensionMismatch));
        cases.push((good[..20].to_vec(), Error::BufferTooSmall));
        let mut b = good.clone();
        b[w(30)] ^= 1; // a parameter, CRC not rewritten
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        b[w(1)] = 2; // version 2
        reseal(&mut b);
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        b[0] = b'X';
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        b[w(3)] = 6; // six inputs
        reseal(&mut b);
        cases.push((b, Error::DimensionMismatch));
        let mut b = good.clone();
        b[w(7)] = 9; // a width beyond the depth
        reseal(&mut b);
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        put(&mut b, 26, f32::NAN); // a parameter
        cases.push((b, Error::NonFinite));
        let mut b = good.clone();
        put(&mut b, 16, f32::INFINITY); // an input offset
        cases.push((b, Error::NonFinite));
        let mut b = good.clone();
        put(&mut b, 11, 9.0); // low ≥ high
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        put(&mut b, 21, 0.0); // a zero input scale
        cases.push((b, Error::InvalidArgument));
        // Another shape with as many parameters (5-9-2: 74, as 5-7-3-2), so the same length.
        let other = saved(&MlpShape::new(5, &[9], 2), 1);
        assert_eq!(other.len(), good.len());
        cases.push((other, Error::DimensionMismatch));
        for (i, (b, e)) in cases.iter().enumerate() {
            let n = SHAPE.param_count();
            let mut o = (
                vec![7.0; n],
                vec![7.0; 2],
                vec![8.0; 2],
                vec![9.0; 5],
                vec![3.0; 5],
            );
            let before = o.clone();
            assert_eq!(load_into(&SHAPE, b, &mut o), Err(*e), "case {i}");
            assert_eq!(o, before, "case {i} wrote");
        }
    }

    #[test]
    fn save_into_a_short_buffer_or_with_a_bad_scale_writes_nothing() {
        let (p, lo, hi, m, mut sd) = parts(&SHAPE, 5);
        let pol = Policy::new(SHAPE, &p, &lo, &hi).unwrap();
        let mut b = vec![0xAAu8; saved_len(&SHAPE) - 1];
        let sc = InputScale { mean: &m, std: &sd };
        assert_eq!(save(&pol, &sc, &mut b), Err(Error::BufferTooSmall));
        sd[2] = -1.0;
        let sc = InputScale { mean: &m, std: &sd };
        let mut b2 = vec![0xAAu8; saved_len(&SHAPE)];
        assert_eq!(save(&pol, &sc, &mut b2), Err(Error::InvalidArgument));
        assert!(b.iter().chain(&b2).all(|v| *v == 0xAA));
    }
}

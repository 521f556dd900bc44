//! A learned policy `π_θ` (thesis Algorithm 3's output) saved for deployment: its weights and
//! action bounds in a versioned little-endian layout with a CRC-32 (`docs/policy-format.md`),
//! so a policy optimised on a host drives the same on a microcontroller.
//!
//! The buffer is a sequence of 32-bit little-endian words (`f32` as their IEEE bits):
//! 1. header: magic [`MAGIC`] (`"CSPL"`), [`VERSION`], total bytes;
//! 2. the shape: inputs `D`, depth `L`, the four hidden widths (entries at `L..` are 0),
//!    outputs `U`, then the parameter count `P`;
//! 3. the `U` lower then the `U` upper action bounds;
//! 4. the `P` parameters in the [`crate::bnn::mlp`] layout (per layer the weights
//!    input-major, then the biases);
//! 5. the CRC-32 ([`crc32`], zlib's) of every byte before it.
//!
//! [`load`] accepts only a buffer of the expected shape and writes nothing unless every check
//! passes.

use crate::bnn::mlp::{MlpShape, MAX_HIDDEN};
use crate::learn::crc32;
use crate::rollout::Policy;
use crate::{Error, Result};

/// First word of a saved policy: the bytes `"CSPL"`.
pub const MAGIC: u32 = u32::from_le_bytes(*b"CSPL");
/// Layout version written by [`save`] and the only one [`load`] reads.
pub const VERSION: u32 = 1;
/// Words before the bounds: magic, version, bytes, `D`, `L`, four widths, `U`, `P`.
pub const HEADER_WORDS: usize = 11;

/// Bytes of a saved policy of `shape` (saturating): `4·(11 + 2U + P + 1)`.
pub const fn saved_len(shape: &MlpShape) -> usize {
    let words = (HEADER_WORDS + 1)
        .saturating_add(shape.n_out.saturating_mul(2))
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

/// Writes `policy` (shape, bounds, parameters; module documentation) into `out` and returns
/// the bytes written ([`saved_len`]). The bytes are the same on every target.
///
/// # Errors
/// [`Error::BufferTooSmall`] if `out` is shorter than [`saved_len`] (nothing written then);
/// [`Error::CapacityExceeded`] for sizes beyond 32 bits (impossible for a validated shape).
pub fn save(policy: &Policy<'_>, out: &mut [u8]) -> Result<usize> {
    let shape = policy.shape();
    let len = saved_len(shape);
    let header = shape_words(shape).ok_or(Error::CapacityExceeded)?;
    let total = u32::try_from(len).map_err(|_| Error::CapacityExceeded)?;
    let buf = out.get_mut(..len).ok_or(Error::BufferTooSmall)?;
    let (low, high) = policy.bounds();
    let words = [MAGIC, VERSION, total].into_iter().chain(header).chain(
        low.iter()
            .chain(high)
            .chain(policy.params())
            .map(|v| v.to_bits()),
    );
    let (body, tail) = buf
        .split_at_mut_checked(len - 4)
        .ok_or(Error::BufferTooSmall)?;
    for (dst, w) in body.chunks_exact_mut(4).zip(words) {
        crate::math::copy_prefix(dst, &w.to_le_bytes());
    }
    crate::math::copy_prefix(tail, &crc32(body).to_le_bytes());
    Ok(len)
}

/// Reads a policy saved by [`save`] into `params` (`P` floats), `low` and `high` (`U` floats
/// each), for a policy of `shape`.
///
/// # Errors
/// Everything is checked before anything is written (the outputs are then unchanged):
/// [`Error::BufferTooSmall`] (shorter than header and checksum); [`Error::InvalidArgument`]
/// (wrong magic or version, CRC mismatch, a width word beyond the depth not 0, bounds not
/// increasing); [`Error::DimensionMismatch`] (length differs from the recorded one, a shape
/// other than `shape`, or output lengths other than `P`, `U`, `U`); [`Error::NonFinite`]
/// (a NaN or infinite bound or parameter).
pub fn load(
    shape: &MlpShape,
    buf: &[u8],
    params: &mut [f32],
    low: &mut [f32],
    high: &mut [f32],
) -> Result<()> {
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
    let (u, p) = (shape.n_out, shape.param_count());
    if buf.len() != saved_len(shape) || low.len() != u || high.len() != u || params.len() != p {
        return Err(Error::DimensionMismatch);
    }
    let value = |i: usize| word_at(buf, HEADER_WORDS + i).map(f32::from_bits);
    for i in 0..2 * u + p {
        if !value(i)?.is_finite() {
            return Err(Error::NonFinite);
        }
    }
    for j in 0..u {
        if value(j)? >= value(u + j)? {
            return Err(Error::InvalidArgument);
        }
    }
    // Every check passed: write.
    for (j, (l, h)) in low.iter_mut().zip(high.iter_mut()).enumerate() {
        *l = value(j)?;
        *h = value(u + j)?;
    }
    for (i, v) in params.iter_mut().enumerate() {
        *v = value(2 * u + i)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bnn::mlp;
    use crate::rng::{Rng, StreamId};

    fn policy_parts(shape: &MlpShape, seed: u64) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let mut p = vec![0.0; shape.param_count()];
        mlp::init_params(shape, &mut Rng::stream(seed, StreamId::IMITATION), &mut p).unwrap();
        let low: Vec<f32> = (0..shape.n_out).map(|j| -1.0 - j as f32).collect();
        let high: Vec<f32> = (0..shape.n_out).map(|j| 0.5 + j as f32).collect();
        (p, low, high)
    }

    fn saved(shape: &MlpShape, seed: u64) -> Vec<u8> {
        let (p, lo, hi) = policy_parts(shape, seed);
        let pol = Policy::new(*shape, &p, &lo, &hi).unwrap();
        let mut b = vec![0u8; saved_len(shape)];
        assert_eq!(save(&pol, &mut b), Ok(b.len()));
        b
    }

    /// Rewrites the CRC after a deliberate change, so the checks behind it are reached.
    fn reseal(b: &mut [u8]) {
        let n = b.len();
        let c = crc32(&b[..n - 4]);
        b[n - 4..].copy_from_slice(&c.to_le_bytes());
    }

    const SHAPE: MlpShape = MlpShape::new(5, &[7, 3], 2);

    #[test]
    fn layout_is_the_documented_one_and_round_trips_bit_for_bit() {
        let b = saved(&SHAPE, 3);
        let (p, lo, hi) = policy_parts(&SHAPE, 3);
        let w = |i: usize| u32::from_le_bytes(b[4 * i..4 * i + 4].try_into().unwrap());
        let p_count = (5 + 1) * 7 + (7 + 1) * 3 + (3 + 1) * 2;
        assert_eq!(b.len(), 4 * (11 + 4 + p_count + 1));
        assert_eq!(&b[..4], b"CSPL");
        let header = [VERSION, b.len() as u32, 5, 2, 7, 3, 0, 0, 2, p_count as u32];
        for (i, h) in header.iter().enumerate() {
            assert_eq!(w(i + 1), *h, "header word {}", i + 1);
        }
        assert_eq!(f32::from_bits(w(11)), lo[0]);
        assert_eq!(f32::from_bits(w(14)), hi[1]);
        assert_eq!(f32::from_bits(w(15)).to_bits(), p[0].to_bits());
        assert_eq!(w(b.len() / 4 - 1), crc32(&b[..b.len() - 4]));
        let (mut p2, mut lo2, mut hi2) = (vec![0.0; p_count], vec![0.0; 2], vec![0.0; 2]);
        load(&SHAPE, &b, &mut p2, &mut lo2, &mut hi2).unwrap();
        assert!(p.iter().zip(&p2).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!((lo2, hi2), (lo, hi));
    }

    #[test]
    fn every_bad_buffer_is_rejected_and_nothing_is_written() {
        let good = saved(&SHAPE, 4);
        let n = SHAPE.param_count();
        let u = |i: usize| 4 * i;
        let mut cases: Vec<(Vec<u8>, Error)> = vec![];
        cases.push((good[..good.len() - 4].to_vec(), Error::DimensionMismatch));
        cases.push((good[..20].to_vec(), Error::BufferTooSmall));
        let mut b = good.clone();
        b[u(20)] ^= 1; // a parameter, CRC not rewritten
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        b[u(1)] = 2; // version 2
        reseal(&mut b);
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        b[0] = b'X';
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        b[u(3)] = 6; // six inputs
        reseal(&mut b);
        cases.push((b, Error::DimensionMismatch));
        let mut b = good.clone();
        b[u(7)] = 9; // a width beyond the depth
        reseal(&mut b);
        cases.push((b, Error::InvalidArgument));
        let mut b = good.clone();
        b[u(16)..u(17)].copy_from_slice(&f32::NAN.to_bits().to_le_bytes());
        reseal(&mut b);
        cases.push((b, Error::NonFinite));
        let mut b = good.clone();
        b[u(11)..u(12)].copy_from_slice(&9.0f32.to_bits().to_le_bytes()); // low ≥ high
        reseal(&mut b);
        cases.push((b, Error::InvalidArgument));
        // Another shape with as many parameters (5-9-2: 74, as 5-7-3-2), so the same length.
        let other = saved(&MlpShape::new(5, &[9], 2), 1);
        assert_eq!(other.len(), good.len());
        cases.push((other, Error::DimensionMismatch));
        for (i, (b, e)) in cases.iter().enumerate() {
            let (mut p, mut lo, mut hi) = (vec![7.0; n], vec![7.0; 2], vec![8.0; 2]);
            assert_eq!(
                load(&SHAPE, b, &mut p, &mut lo, &mut hi),
                Err(*e),
                "case {i}"
            );
            assert!(p.iter().all(|v| *v == 7.0), "case {i} wrote parameters");
            assert_eq!(
                (lo, hi),
                (vec![7.0; 2], vec![8.0; 2]),
                "case {i} wrote bounds"
            );
        }
    }

    #[test]
    fn save_into_a_short_buffer_writes_nothing() {
        let (p, lo, hi) = policy_parts(&SHAPE, 5);
        let pol = Policy::new(SHAPE, &p, &lo, &hi).unwrap();
        let mut b = vec![0xAAu8; saved_len(&SHAPE) - 1];
        assert_eq!(save(&pol, &mut b), Err(Error::BufferTooSmall));
        assert!(b.iter().all(|v| *v == 0xAA));
    }
}

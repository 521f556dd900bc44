//! Gradients of the acquisitions with respect to the query `ψ` (section 5.4, eq. 5.8–5.12),
//! the outer factor `dJ/dψ` of the adjoint of query synthesis ([`super::synthesis`]). The
//! information-gain gradient is [`super::information_gain_gradient`]; this file adds the two
//! others and [`Acquisition::gradient`], the dispatch of every objective's gradient:
//!
//! - **volume removal** `VR = min(A, B)`, `A = E[−expm1(min(z, 0))]`,
//!   `B = E[−expm1(min(−z, 0))]`, `z_m = β w_m·ψ`:
//!   `∂A/∂ψ = −β Σ_{z_m<0} π̂_m e^{z_m} w_m`, `∂B/∂ψ = β Σ_{z_m>0} π̂_m e^{−z_m} w_m`
//!   (`π̂ = π/Σπ`), the gradient of the smaller term (of `A` on a tie; VR is not
//!   differentiable there);
//! - **joint information** of `K` segment queries (eq. 5.12),
//!   `J = H(P(a)) − Σ_k Σ_m π̂_m H(σ(z_mk))` with `P(a) = Σ_m π̂_m Π_k q_mk(a_k)`:
//!   `∂J/∂z_mk = π̂_m [−Σ_a ln P(a) · Π_j q_mj(a_j) · s_mk(a) + z_mk σ(z_mk) σ(−z_mk)]`,
//!   `s_mk(a) = σ(−z_mk)` if `a_k = +1` else `−σ(z_mk)` (using `Σ_a ∂P(a) = 0` and
//!   `H'(p) = −logit p`), and `∂J/∂ψ_k = β Σ_m (∂J/∂z_mk) w_m`.
//!
//! Both are checked against central finite differences in the tests.

use super::acquisition::{
    information_gain_gradient, joint_information_in, volume_removal, Acquisition, JointBlocks,
    MAX_JOINT_SEGMENTS,
};
use crate::math::kernel::dot;
use crate::math::special::sigmoid;
use crate::reward::{SampleSet, MAX_DIM};
use crate::{Error, Result};
use libm::{expf, logf};

impl Acquisition {
    /// The value and the gradient `∂J/∂ψ` (written to `grad`, `psis.len()` floats) of the
    /// objective at `psis` (one `ψ`, or `K` segment queries for joint information): the
    /// outer factor of query synthesis (section 5.4).
    ///
    /// # Errors
    /// As [`super::information_gain_gradient`], [`volume_removal_gradient`],
    /// [`joint_information_gradient`]; [`Error::InvalidArgument`] for
    /// [`Acquisition::Random`] (no gradient).
    pub fn gradient(self, set: &SampleSet<'_>, psis: &[f32], grad: &mut [f32]) -> Result<f32> {
        match self {
            Acquisition::InformationGain => information_gain_gradient(set, psis, grad),
            Acquisition::VolumeRemoval => volume_removal_gradient(set, psis, grad),
            Acquisition::JointInformation => joint_information_gradient(set, psis, grad),
            Acquisition::Random => Err(Error::InvalidArgument),
        }
    }
}

/// Volume removal ([`super::volume_removal`]) and its gradient with respect to `ψ`, written
/// to `grad` (`dim` floats; module documentation). Returns `VR`.
///
/// # Errors
/// As [`super::volume_removal`]; [`Error::DimensionMismatch`] unless `grad.len() == dim`.
/// `grad` is written only on success.
pub fn volume_removal_gradient(set: &SampleSet<'_>, psi: &[f32], grad: &mut [f32]) -> Result<f32> {
    let value = volume_removal(set, psi)?;
    let (beta, total) = (set.beta(), set.total());
    if grad.len() != set.dim() {
        return Err(Error::DimensionMismatch);
    }
    let (mut plus, mut minus) = (0.0f32, 0.0f32);
    let mut ga = [0.0f32; MAX_DIM];
    let mut gb = [0.0f32; MAX_DIM];
    for (w, p) in set.iter() {
        let z = beta * dot(w, psi);
        if z < 0.0 {
            let e = expf(z);
            plus += p * (1.0 - e);
            for (g, &wj) in ga.iter_mut().zip(w) {
                *g -= p * e * wj;
            }
        } else if z > 0.0 {
            let e = expf(-z);
            minus += p * (1.0 - e);
            for (g, &wj) in gb.iter_mut().zip(w) {
                *g += p * e * wj;
            }
        }
    }
    let src = if plus <= minus { &ga } else { &gb };
    for (o, &g) in grad.iter_mut().zip(src.iter()) {
        *o = beta * g / total;
    }
    Ok(value)
}

/// The arrays of [`joint_information_gradient_in`] (its value's [`JointBlocks`], then
/// `P(a)`, `ln P(a)` and `∂J/∂ψ`: `2·256 + 8·MAX_DIM` floats more, 5.5 KiB in all), for
/// callers that keep them off the stack: query synthesis keeps them in its
/// [`super::SynthesisScratch`] (issue 14: the firmware's 4 KB stack). Content between calls
/// is scratch.
#[derive(Clone, Debug)]
pub struct JointScratch {
    blocks: JointBlocks,
    pa: [f32; 1 << MAX_JOINT_SEGMENTS],
    lnp: [f32; 1 << MAX_JOINT_SEGMENTS],
    g: [f32; MAX_JOINT_SEGMENTS * MAX_DIM],
}

impl JointScratch {
    /// All zero (writing it is a memset).
    pub const BLANK: JointScratch = JointScratch {
        blocks: JointBlocks::BLANK,
        pa: [0.0; 1 << MAX_JOINT_SEGMENTS],
        lnp: [0.0; 1 << MAX_JOINT_SEGMENTS],
        g: [0.0; MAX_JOINT_SEGMENTS * MAX_DIM],
    };
}

/// Joint information ([`super::joint_information`], eq. 5.12) of the `K = psis.len()/dim`
/// segment queries and its gradient with respect to every `ψ_k`, written to `grad`
/// (`K·dim` floats, row-major like `psis`; module documentation). Returns `J`. Its 5.5 KiB
/// of arrays ([`JointScratch`]) on the stack; [`joint_information_gradient_in`] takes them
/// from the caller (same bits).
///
/// Cost: `M·K·(2 dim + 2^K)` multiply-adds and `2^K` logarithms.
///
/// # Errors
/// As [`super::joint_information`]; [`Error::DimensionMismatch`] unless
/// `grad.len() == psis.len()`. `grad` is written only on success.
#[inline(never)]
pub fn joint_information_gradient(
    set: &SampleSet<'_>,
    psis: &[f32],
    grad: &mut [f32],
) -> Result<f32> {
    let mut scratch = JointScratch::BLANK;
    joint_information_gradient_in(set, psis, grad, &mut scratch)
}

/// [`joint_information_gradient`] with its arrays in `scratch`.
///
/// # Errors
/// As [`joint_information_gradient`].
pub fn joint_information_gradient_in(
    set: &SampleSet<'_>,
    psis: &[f32],
    grad: &mut [f32],
    scratch: &mut JointScratch,
) -> Result<f32> {
    let JointScratch { blocks, pa, lnp, g } = scratch;
    let value = joint_information_in(set, psis, blocks)?;
    let (beta, total) = (set.beta(), set.total());
    if grad.len() != psis.len() {
        return Err(Error::DimensionMismatch);
    }
    let d = set.dim();
    let k = psis.len() / d;
    let patterns = 1usize << k.min(MAX_JOINT_SEGMENTS);
    let inv = 1.0 / total;
    // Per-sample logits and answer probabilities.
    let logits = |w: &[f32], z: &mut [f32; MAX_JOINT_SEGMENTS]| {
        for (zk, psi) in z.iter_mut().zip(psis.chunks_exact(d)) {
            *zk = beta * dot(w, psi);
        }
    };
    let prod = |z: &[f32; MAX_JOINT_SEGMENTS], a: usize| {
        let mut q = 1.0f32;
        for (j, &zj) in z.iter().take(k).enumerate() {
            q *= if (a >> j) & 1 == 1 {
                sigmoid(zj)
            } else {
                sigmoid(-zj)
            };
        }
        q
    };
    // Pass 1: P(a).
    pa.fill(0.0);
    let mut z = [0.0f32; MAX_JOINT_SEGMENTS];
    for (w, p) in set.iter() {
        logits(w, &mut z);
        for (a, acc) in pa.iter_mut().enumerate().take(patterns) {
            *acc += p * inv * prod(&z, a);
        }
    }
    for (l, &p) in lnp.iter_mut().zip(pa.iter()).take(patterns) {
        *l = if p > 0.0 { logf(p) } else { 0.0 };
    }
    // Pass 2: ∂J/∂z_mk, accumulated into ∂J/∂ψ_k.
    g.fill(0.0);
    for (w, p) in set.iter() {
        logits(w, &mut z);
        let mut dz = [0.0f32; MAX_JOINT_SEGMENTS];
        for (a, &l) in lnp.iter().enumerate().take(patterns) {
            let q = prod(&z, a);
            for (j, (dzj, &zj)) in dz.iter_mut().zip(z.iter()).take(k).enumerate() {
                let s = if (a >> j) & 1 == 1 {
                    sigmoid(-zj)
                } else {
                    -sigmoid(zj)
                };
                *dzj -= l * q * s;
            }
        }
        for ((dzj, &zj), gk) in dz.iter().zip(z.iter()).take(k).zip(g.chunks_exact_mut(d)) {
            let c = p * inv * (dzj + zj * sigmoid(zj) * sigmoid(-zj));
            for (gi, &wi) in gk.iter_mut().zip(w) {
                *gi += c * wi;
            }
        }
    }
    for (o, &gi) in grad.iter_mut().zip(g.iter()) {
        *o = beta * gi;
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{check_gradient, Stencil};
    use crate::query::information_gain;
    use crate::rng::{Rng, StreamId};

    fn particles(m: usize, dim: usize, seed: u64) -> (std::vec::Vec<f32>, std::vec::Vec<f32>) {
        let mut rng = Rng::stream(seed, StreamId::USER_DEFINED);
        let s = (0..m * dim).map(|_| rng.uniform_in(-1.0, 1.0)).collect();
        let w = (0..m).map(|_| rng.uniform_in(0.2, 1.0)).collect();
        (s, w)
    }

    #[test]
    fn volume_removal_gradient_matches_finite_differences() {
        let (s, w) = particles(50, 5, 1);
        let mut rng = Rng::stream(2, StreamId::USER_DEFINED);
        let mut good = 0;
        for _ in 0..5 {
            let psi: std::vec::Vec<f32> = (0..5).map(|_| rng.uniform_in(-2.0, 2.0)).collect();
            let set = SampleSet::new(&s, &w, 5, 1.0).unwrap();
            let mut f = |x: &[f32], g: &mut [f32]| volume_removal_gradient(&set, x, g);
            // VR has kinks (z_m = 0, A = B): a short step keeps most samples on one side.
            let c = check_gradient::<5, _>(&mut f, &psi, 1e-3, Stencil::Central2).unwrap();
            good += usize::from(c.norm_rel_error < 1e-2);
        }
        assert!(good >= 4, "{good} of 5 points agree");
    }

    #[test]
    fn joint_gradient_matches_finite_differences_and_k1_is_information_gain() {
        let (s, w) = particles(40, 5, 3);
        let mut rng = Rng::stream(4, StreamId::USER_DEFINED);
        for k in 1..=3usize {
            let psis: std::vec::Vec<f32> = (0..5 * k).map(|_| rng.uniform_in(-1.5, 1.5)).collect();
            let set = SampleSet::new(&s, &w, 5, 1.0).unwrap();
            let mut f = |x: &[f32], g: &mut [f32]| joint_information_gradient(&set, x, g);
            let c = check_gradient::<15, _>(&mut f, &psis, 1e-2, Stencil::Central2).unwrap();
            assert!(c.norm_rel_error < 2e-2, "k={k} {c:?}");
            if k == 1 {
                let mut g1 = [0.0f32; 5];
                let mut g2 = [0.0f32; 5];
                let j = joint_information_gradient(&set, &psis, &mut g1).unwrap();
                let i = crate::query::information_gain_gradient(&set, &psis, &mut g2).unwrap();
                assert!((j - information_gain(&set, &psis).unwrap()).abs() < 1e-4);
                assert!((j - i).abs() < 1e-4);
                for (a, b) in g1.iter().zip(&g2) {
                    assert!((a - b).abs() < 1e-3 * (1.0 + b.abs()), "{g1:?} {g2:?}");
                }
            }
        }
    }

    #[test]
    fn joint_gradient_in_caller_scratch_has_the_same_bits_whatever_it_held() {
        // The scratch of an earlier call (other K, other ψ) must not leak into the next.
        let (s, w) = particles(37, 5, 6);
        let set = SampleSet::new(&s, &w, 5, 1.5).unwrap();
        let mut rng = Rng::stream(7, StreamId::USER_DEFINED);
        let mut scratch = JointScratch::BLANK;
        for k in [4usize, 1, 3, 8, 2] {
            let psis: std::vec::Vec<f32> = (0..5 * k).map(|_| rng.uniform_in(-1.0, 1.0)).collect();
            let (mut g1, mut g2) = (std::vec![0.0f32; 5 * k], std::vec![0.0f32; 5 * k]);
            let a = joint_information_gradient(&set, &psis, &mut g1).unwrap();
            let b = joint_information_gradient_in(&set, &psis, &mut g2, &mut scratch).unwrap();
            assert_eq!(a.to_bits(), b.to_bits(), "k={k}");
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<std::vec::Vec<_>>();
            assert_eq!(bits(&g1), bits(&g2), "k={k}");
            // And the value is the joint information's.
            let j = crate::query::joint_information(&set, &psis).unwrap();
            assert_eq!(a.to_bits(), j.to_bits(), "k={k}");
        }
    }

    #[test]
    fn bad_gradient_length_leaves_output_unchanged() {
        let (s, w) = particles(10, 5, 5);
        let set = SampleSet::new(&s, &w, 5, 1.0).unwrap();
        let mut g = [7.0f32; 4];
        let psi = [0.1f32; 5];
        assert_eq!(
            volume_removal_gradient(&set, &psi, &mut g),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(
            joint_information_gradient(&set, &psi, &mut g),
            Err(Error::DimensionMismatch)
        );
        assert_eq!(g, [7.0; 4]);
    }
}

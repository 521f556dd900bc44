//! Common segmentation of the `K` options of a K-way query (issue 20: the segmented form of
//! APReL's best-of-K query; thesis §5.7–5.8 with `K` trajectories instead of two).
//!
//! The `K` options of a synthesised K-way query are sampled at the same times, so, as for a
//! pair (§5.8), they are cut at *common* steps and the user can be asked about segment `k`
//! of every option. For `K = 2` the common segmentation is the pair's
//! ([`super::segment_pair`], bit for bit, in either [`super::PairMode`]). For `K > 2` it is
//! the **common refinement** of the pair segmentations of option 0 with each other option:
//! the union of the cut points of `segment_pair(o_0, o_c)`, `c = 1..K−1`. Every segment of
//! the union lies inside one segment of every pair's segmentation, and the range criteria
//! are decreasing monotone (a sub-window of a valid window is valid), so each segment
//! satisfies the criterion on all `K` options — with, per attribute, the loosest of the
//! pairs' (possibly relaxed) tolerances, which [`Segmentation::criterion`] reports. Each
//! pair respects the minimum length and the maximum count; the union can have segments
//! shorter than the minimum length (where two pairs cut close together) and up to
//! `(K − 1)·max_segments` segments. It is not the minimum number of common segments (a joint
//! scan over `K` trajectories would be); it reuses the pair's segmentation unchanged.
//!
//! Cost: `K − 1` pair segmentations (`K` is the caller's count: the learner's K-way calls
//! take at most 8) and a merge of `O(K·C)` cut points.

use super::segmentation::{segment_pair_into, validate_ends, SegmentConfig, Segmentation};
use super::State;
use crate::{Error, Result};

/// Common segmentation of `k ≥ 2` options of equal length, option `c`'s states given by
/// `option(c)` (module documentation), written to `seg` (its previous contents are
/// overwritten; on error they are unspecified): for `k = 2` exactly
/// [`super::segment_pair`]`(option(0), option(1), …)`.
///
/// `work` as for [`super::segment_pair`] (`work_len(n, cfg.min_length)` words). Stack:
/// `seg` is the caller's, and the call holds one more segmentation (the pair `(0, c)`'s)
/// while a pair is segmented; the union of the cut points is made in
/// a frame of its own ([`refine`]), so its ends array is never on the stack beside the pair
/// segmentation's frames (issue 20: the learner's segmented K-way question within 4 KB).
///
/// # Errors
/// As [`super::segment_pair`] for every pair `(0, c)` (and an error of `option` as is);
/// [`Error::CapacityExceeded`] for a union of more than `C` segments;
/// [`Error::InvalidArgument`] for `k < 2`.
pub fn segment_options<'s, const C: usize>(
    k: usize,
    option: impl Fn(usize) -> Result<&'s [State]>,
    dt: f32,
    cfg: &SegmentConfig,
    work: &mut [u32],
    seg: &mut Segmentation<C>,
) -> Result<()> {
    if k < 2 {
        return Err(Error::InvalidArgument);
    }
    let first = option(0)?;
    segment_pair_into(first, option(1)?, dt, cfg, work, seg)?;
    if k > 2 {
        let mut other: Segmentation<C> = Segmentation::empty();
        for c in 2..k {
            segment_pair_into(first, option(c)?, dt, cfg, work, &mut other)?;
            refine(seg, &other)?;
        }
    }
    Ok(())
}

/// `a` becomes the union of the ends of `a` and `b` (both of the same steps), with per
/// attribute the looser tolerance of the two criteria; `a` is unchanged on error. Not
/// inlined: its ends array and the new segmentation stay out of the frame that holds the
/// pair segmentations' calls.
#[inline(never)]
fn refine<const C: usize>(a: &mut Segmentation<C>, b: &Segmentation<C>) -> Result<()> {
    let (ea, eb) = (a.ends(), b.ends());
    let mut ends = [0u32; C];
    let (mut i, mut j, mut n) = (0usize, 0usize, 0usize);
    // Bounded: every pass consumes at least one end of `ea` or `eb`.
    while i < ea.len() || j < eb.len() {
        let (x, y) = (ea.get(i).copied(), eb.get(j).copied());
        let e = match (x, y) {
            (Some(x), Some(y)) => x.min(y),
            (Some(x), None) => x,
            (None, Some(y)) => y,
            (None, None) => break,
        };
        i += usize::from(x == Some(e));
        j += usize::from(y == Some(e));
        *ends.get_mut(n).ok_or(Error::CapacityExceeded)? = e;
        n += 1;
    }
    let ends = ends.get(..n).ok_or(Error::CapacityExceeded)?;
    validate_ends(ends, a.n_steps())?;
    let mut c = *a.criterion();
    for (e, f) in c.epsilon.iter_mut().zip(b.criterion().epsilon) {
        *e = match (*e, f) {
            (Some(x), Some(y)) => Some(x.max(y)),
            (x, y) => x.or(y),
        };
    }
    *a = Segmentation::from_ends(ends, a.n_steps(), c);
    Ok(())
}

//! The expert distribution (thesis section 4.3.1): `N` time-aligned demonstrations
//! `x_t^i` (`t = 0..=H`) represented per step by the Gaussian `N(μ̂_t, Σ̂_t)` of eq. 4.7 —
//! `μ̂_t = Σ_i x_t^i / N`, `Σ̂_t = Σ_i (x_t^i − μ̂_t)(x_t^i − μ̂_t)ᵀ / (N − 1)` — a centred
//! two-pass estimate (the anchor code's `Σ x xᵀ/(N−1) − μ μᵀ` is biased by `μ μᵀ/(N−1)`,
//! huge for positions in metres), plus a covariance floor `f·I` so that a step where all
//! demonstrations agree (every demonstration starts at the same position) is still a
//! proper Gaussian. Eq. 4.8 (no correlation between steps) is the product of these.
//!
//! Demonstrations come from the caller (arrays of states) or from a scenario's scripted
//! expert in ConSim ([`demonstrate`], thesis section 4.5: variability from noise injected
//! in the expert's acceleration).

use crate::bnn::model::MAX_STATE;
use crate::error::ensure_finite;
use crate::rollout::MAX_HORIZON;
use crate::sim::vehicle::ACTION_DIM;
use crate::sim::{Expert, ExpertStyle, World, WorldSource};
use crate::{Error, Result};

/// Most demonstrations one call accepts.
pub const MAX_DEMONSTRATIONS: usize = 1 << 16;
/// Largest state magnitude (and covariance floor) [`expert_moments`] accepts, so that no sum
/// of squares can overflow (`(2·10¹⁶)² · 2¹⁶ < f32::MAX`).
pub const MAX_STATE_MAGNITUDE: f32 = 1e16;

/// Per-step mean and floored centred covariance (eq. 4.7) of `n` demonstrations.
///
/// `states` holds `n × steps × d` floats, demonstration-major (demonstration `i`, step `t`,
/// dimension `j` at `(i·steps + t)·d + j`, state units); `means` receives `steps × d`,
/// `covs` `steps × d × d` (row-major, state units²) with `floor` added to every diagonal
/// entry. Sums run over the demonstrations in order. Work: `O(n·steps·d²)`.
///
/// # Errors
/// Checked before anything is written: [`Error::InvalidArgument`] for `n < 2`, `steps == 0`,
/// `d == 0`, a floor outside `[0, MAX_STATE_MAGNITUDE]` or a state beyond
/// `±MAX_STATE_MAGNITUDE`; [`Error::CapacityExceeded`] for
/// `n > MAX_DEMONSTRATIONS`, `steps > MAX_HORIZON + 1` or `d > MAX_STATE`;
/// [`Error::DimensionMismatch`] for wrong slice lengths; [`Error::NonFinite`] for NaN/∞
/// states.
pub fn expert_moments(
    states: &[f32],
    n: usize,
    steps: usize,
    d: usize,
    floor: f32,
    means: &mut [f32],
    covs: &mut [f32],
) -> Result<()> {
    if n < 2 || steps == 0 || d == 0 || !(0.0..=MAX_STATE_MAGNITUDE).contains(&floor) {
        return Err(Error::InvalidArgument);
    }
    if n > MAX_DEMONSTRATIONS || steps > MAX_HORIZON + 1 || d > MAX_STATE {
        return Err(Error::CapacityExceeded);
    }
    if states.len() != n * steps * d || means.len() != steps * d || covs.len() != steps * d * d {
        return Err(Error::DimensionMismatch);
    }
    ensure_finite(states)?;
    if states.iter().any(|v| v.abs() > MAX_STATE_MAGNITUDE) {
        return Err(Error::InvalidArgument);
    }
    let at = |i: usize, t: usize, j: usize| states.get((i * steps + t) * d + j).copied();
    let (inv_n, inv_n1) = (1.0 / n as f32, 1.0 / (n as f32 - 1.0));
    // Rows by index, not `chunks_exact_mut(..).zip(..)`: the zip of two chunk iterators keeps
    // a division-by-zero panic path the firmware's no-panic link proof rejects.
    for t in 0..steps {
        let (Some(mu), Some(cov)) = (
            means.get_mut(t * d..(t + 1) * d),
            covs.get_mut(t * d * d..(t + 1) * d * d),
        ) else {
            return Err(Error::DimensionMismatch);
        };
        for (j, m) in mu.iter_mut().enumerate() {
            let mut s = 0.0f32;
            for i in 0..n {
                s += at(i, t, j).unwrap_or(0.0);
            }
            *m = s * inv_n;
        }
        for a in 0..d {
            for b in 0..=a {
                let (ma, mb) = (
                    mu.get(a).copied().unwrap_or(0.0),
                    mu.get(b).copied().unwrap_or(0.0),
                );
                let mut s = 0.0f32;
                for i in 0..n {
                    s += (at(i, t, a).unwrap_or(0.0) - ma) * (at(i, t, b).unwrap_or(0.0) - mb);
                }
                let v = s * inv_n1 + if a == b { floor } else { 0.0 };
                for idx in [a * d + b, b * d + a] {
                    if let Some(c) = cov.get_mut(idx) {
                        *c = v;
                    }
                }
            }
        }
    }
    Ok(())
}

/// Records `n` demonstrations of `style`'s scripted expert in the world `cfg` describes (a
/// scenario's or a world's configuration; thesis
/// section 4.5): demonstration `i` resets the world with seed `seed + i` and drives an
/// expert whose acceleration noise is seeded with `seed + i`, for `H = cfg.horizon` steps.
/// `states` receives `n × (H + 1) × D` observations (`D = cfg.observation.len()`, the
/// thesis' state vector, e.g. `[x, y, θ, v, y_npc]`); `actions`, if given, `n × H × 2`
/// actions `[steer, accel]` (rad, m/s²). A demonstration that ends early (a collision)
/// keeps its last observation and a zero action for the remaining steps. Returns how many
/// demonstrations ended early. Work: `n·H` world steps.
///
/// # Errors
/// Checked first: the world source's errors ([`World::new`]) and [`ExpertStyle::validate`]'s;
/// [`Error::InvalidArgument`] for `n == 0`; [`Error::CapacityExceeded`] for
/// `n > MAX_DEMONSTRATIONS` or `H > MAX_HORIZON`; [`Error::DimensionMismatch`] for wrong
/// lengths. Nothing is written then.
pub fn demonstrate(
    cfg: &impl WorldSource,
    style: &ExpertStyle,
    n: usize,
    seed: u64,
    states: &mut [f32],
    mut actions: Option<&mut [f32]>,
) -> Result<usize> {
    // Built in place and its configuration read by reference: a moved world or a copied
    // configuration (~1.9 KB each) would sit on the stack beside it (issue 20, 4 KB).
    let mut world = World::BLANK;
    world.init(cfg)?;
    style.validate()?;
    let (h, d) = {
        let wc = world.config();
        (wc.horizon as usize, wc.observation.len())
    };
    if n == 0 {
        return Err(Error::InvalidArgument);
    }
    if n > MAX_DEMONSTRATIONS || h > MAX_HORIZON {
        return Err(Error::CapacityExceeded);
    }
    if states.len() != n * (h + 1) * d
        || actions
            .as_deref()
            .is_some_and(|a| a.len() != n * h * ACTION_DIM)
    {
        return Err(Error::DimensionMismatch);
    }
    let mut early = 0;
    for (i, demo) in states.chunks_exact_mut(((h + 1) * d).max(1)).enumerate() {
        let s = seed.wrapping_add(i as u64);
        world.reset(s);
        let mut expert = Expert::new(style, s)?;
        let mut rows = demo.chunks_exact_mut(d.max(1));
        let mut last = world.observe().0;
        if let Some(r0) = rows.next() {
            r0.iter_mut().zip(last).for_each(|(o, v)| *o = v);
        }
        let mut ended = false;
        for (t, r) in rows.enumerate() {
            let mut a = [0.0f32; ACTION_DIM];
            if !world.done() {
                let act = expert.act(&world);
                world.step(&act)?;
                a = act.to_array();
                last = world.observe().0;
            } else {
                ended = true;
            }
            r.iter_mut().zip(last).for_each(|(o, v)| *o = v);
            if let Some(acts) = actions.as_deref_mut() {
                let at = (i * h + t) * ACTION_DIM;
                if let Some(dst) = acts.get_mut(at..at + ACTION_DIM) {
                    dst.copy_from_slice(&a);
                }
            }
        }
        if ended || world.collided() {
            early += 1;
        }
    }
    Ok(early)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::scenario::Scenario;

    /// Direct two-pass computation in f64.
    fn reference(states: &[f32], n: usize, steps: usize, d: usize) -> (Vec<f64>, Vec<f64>) {
        let mut m = vec![0.0f64; steps * d];
        let mut c = vec![0.0f64; steps * d * d];
        for t in 0..steps {
            for j in 0..d {
                m[t * d + j] = (0..n)
                    .map(|i| states[(i * steps + t) * d + j] as f64)
                    .sum::<f64>()
                    / n as f64;
            }
            for a in 0..d {
                for b in 0..d {
                    c[(t * d + a) * d + b] = (0..n)
                        .map(|i| {
                            (states[(i * steps + t) * d + a] as f64 - m[t * d + a])
                                * (states[(i * steps + t) * d + b] as f64 - m[t * d + b])
                        })
                        .sum::<f64>()
                        / (n as f64 - 1.0);
                }
            }
        }
        (m, c)
    }

    #[test]
    fn moments_match_a_direct_two_pass_computation_with_the_floor_on_the_diagonal() {
        let (n, steps, d) = (7, 4, 3);
        let mut r = Rng::from_seed(3);
        let mut x = vec![0.0f32; n * steps * d];
        r.fill_normal(&mut x);
        // Large offsets: the uncentred formula would lose everything here.
        for (i, v) in x.iter_mut().enumerate() {
            *v = 1000.0 + 100.0 * (i % d) as f32 + 0.5 * *v;
        }
        let (mut m, mut c) = (vec![0.0; steps * d], vec![0.0; steps * d * d]);
        expert_moments(&x, n, steps, d, 1e-3, &mut m, &mut c).unwrap();
        let (rm, rc) = reference(&x, n, steps, d);
        for (a, b) in m.iter().zip(&rm) {
            assert!((*a as f64 - b).abs() < 1e-4 * b.abs());
        }
        for t in 0..steps {
            for a in 0..d {
                for b in 0..d {
                    let i = (t * d + a) * d + b;
                    let want = rc[i] + if a == b { 1e-3 } else { 0.0 };
                    assert!(
                        (c[i] as f64 - want).abs() < 2e-3 * (want.abs() + 0.01),
                        "{i}"
                    );
                }
            }
        }
    }

    #[test]
    fn bad_input_is_rejected_and_nothing_is_written() {
        let (n, steps, d) = (3, 2, 2);
        let x = vec![1.0f32; n * steps * d];
        let (mut m, mut c) = (vec![7.0; steps * d], vec![7.0; steps * d * d]);
        let mut nan = x.clone();
        nan[5] = f32::NAN;
        assert_eq!(
            expert_moments(&nan, n, steps, d, 0.0, &mut m, &mut c),
            Err(Error::NonFinite)
        );
        nan[5] = f32::INFINITY;
        assert_eq!(
            expert_moments(&nan, n, steps, d, 0.0, &mut m, &mut c),
            Err(Error::NonFinite)
        );
        nan[5] = 2e16; // finite, but its squares would overflow the sums
        assert_eq!(
            expert_moments(&nan, n, steps, d, 0.0, &mut m, &mut c),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            expert_moments(&x[..steps * d], 1, steps, d, 0.0, &mut m, &mut c),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            expert_moments(&x, n, steps, d, -1.0, &mut m, &mut c),
            Err(Error::InvalidArgument)
        );
        assert_eq!(
            expert_moments(&x, n, MAX_HORIZON + 2, d, 0.0, &mut m, &mut c),
            Err(Error::CapacityExceeded)
        );
        assert_eq!(
            expert_moments(&x[1..], n, steps, d, 0.0, &mut m, &mut c),
            Err(Error::DimensionMismatch)
        );
        assert!(m.iter().chain(&c).all(|v| *v == 7.0));
        // Identical demonstrations: the floor alone makes the covariance.
        expert_moments(&x, n, steps, d, 0.25, &mut m, &mut c).unwrap();
        assert_eq!(c, vec![0.25, 0.0, 0.0, 0.25, 0.25, 0.0, 0.0, 0.25]);
    }

    #[test]
    fn overtaking_demonstrations_are_deterministic_varied_and_collision_free() {
        let mut cfg = Scenario::Overtaking.config();
        cfg.horizon = 40;
        let style = ExpertStyle::default_for(Scenario::Overtaking);
        let (n, h, d) = (4, 40, 5);
        let mut a = vec![0.0; n * (h + 1) * d];
        let mut acts = vec![0.0; n * h * 2];
        assert_eq!(
            demonstrate(&cfg, &style, n, 9, &mut a, Some(&mut acts)).unwrap(),
            0
        );
        let mut b = vec![0.0; n * (h + 1) * d];
        demonstrate(&cfg, &style, n, 9, &mut b, None).unwrap();
        assert_eq!(a, b);
        // Start: the configured ego position; the replay of the actions reproduces the states.
        let e0 = cfg.ego_start;
        assert_eq!(&a[..3], &[e0.x, e0.y, e0.heading]);
        let mut w = World::new(&cfg).unwrap();
        w.reset(9 + 1);
        for t in 0..h {
            let act = crate::sim::vehicle::Action::new(acts[(h + t) * 2], acts[(h + t) * 2 + 1]);
            w.step(&act).unwrap();
        }
        assert_eq!(
            &w.observe().0[..d],
            &a[(2 * (h + 1) - 1) * d..2 * (h + 1) * d]
        );
        // The demonstrations differ (noise and start jitter).
        assert_ne!(
            &a[h * d..(h + 1) * d],
            &a[(2 * (h + 1) - 1) * d..2 * (h + 1) * d]
        );
        let mut short = vec![0.0; n * (h + 1) * d - 1];
        assert_eq!(
            demonstrate(&cfg, &style, n, 9, &mut short, None),
            Err(Error::DimensionMismatch)
        );
    }
}

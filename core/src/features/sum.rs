//! Trajectory and segment features: `Φ = Σ_t φ_t` (eq. 5.3) over any step range `[a, b)`
//! (a segment Φ_k, section 5.7), of a [`TrajectoryView`] (on the road it carries), of recorded
//! [`Step`]s or of caller arrays (logged data) on a [`Features`]' road. One loop serves them
//! all ([`sum_rows`], [`phi_rows`]): the same bits whichever shape the steps come in.

use super::config::FEATURES;
use super::step::{FeatureMap, Features};
use super::view::TrajectoryView;
use crate::road::Road;
use crate::sim::trajectory::Step;
use crate::sim::vehicle::{Action, State};
use crate::{Error, Result};

/// Checks `begin < end ≤ n`.
fn check_range(n: usize, begin: usize, end: usize) -> Result<()> {
    if n == 0 || begin == end {
        Err(Error::Empty)
    } else if begin > end || end > n {
        Err(Error::InvalidArgument)
    } else {
        Ok(())
    }
}

/// Step `t` of some storage: ego state after it, action, NPC state after it.
type Row = (State, Action, State);

/// Checks that every value of the rows is finite.
fn check_row((ego, action, npc): &Row) -> Result<()> {
    ego.validate()?;
    action.validate()?;
    npc.validate()
}

/// `Σ_{t ∈ [begin, end)} φ(row(t))` on `road`, summed in index order, after checking the
/// range and every row in it (nothing is summed unless all are finite).
fn sum_rows(
    map: &FeatureMap,
    road: &Road,
    n: usize,
    begin: usize,
    end: usize,
    row: impl Fn(usize) -> Option<Row>,
) -> Result<[f32; FEATURES]> {
    check_range(n, begin, end)?;
    for t in begin..end {
        check_row(&row(t).ok_or(Error::InvalidArgument)?)?;
    }
    let mut acc = [0.0f32; FEATURES];
    for t in begin..end {
        let (e, _, p) = row(t).ok_or(Error::InvalidArgument)?;
        for (a, v) in acc.iter_mut().zip(map.phi_on(road, &e, &p)) {
            *a += v;
        }
    }
    Ok(acc)
}

/// φ of rows `0..n` written to `out` (`5n` values, row-major), after checking every row.
fn phi_rows(
    map: &FeatureMap,
    road: &Road,
    n: usize,
    row: impl Fn(usize) -> Option<Row>,
    out: &mut [f32],
) -> Result<()> {
    if n == 0 {
        return Err(Error::Empty);
    }
    if out.len() / FEATURES < n {
        return Err(Error::BufferTooSmall);
    }
    for t in 0..n {
        check_row(&row(t).ok_or(Error::InvalidArgument)?)?;
    }
    for (t, o) in out.chunks_exact_mut(FEATURES).take(n).enumerate() {
        let (e, _, p) = row(t).ok_or(Error::InvalidArgument)?;
        o.copy_from_slice(&map.phi_on(road, &e, &p));
    }
    Ok(())
}

fn step_row(steps: &[Step], t: usize) -> Option<Row> {
    steps.get(t).map(|s| (s.ego, s.action, s.npc))
}

impl FeatureMap {
    /// `Φ = Σ_{t ∈ [begin, end)} φ_t` of `view` on the road it carries (eq. 5.3; a segment
    /// feature Φ_k for a sub-range, section 5.7), summed in step order.
    ///
    /// # Errors
    /// [`Error::Empty`] for `begin == end`, [`Error::InvalidArgument`] for `begin > end`,
    /// `end > view.len()` or a view without road or NPC states (given features: sum them with
    /// [`TrajectoryView::phi_total`]), [`Error::NonFinite`] for a non-finite value in the
    /// range.
    pub fn sum_view(
        &self,
        view: &TrajectoryView<'_>,
        begin: usize,
        end: usize,
    ) -> Result<[f32; FEATURES]> {
        let road = view.road().ok_or(Error::InvalidArgument)?;
        sum_rows(self, road, view.len(), begin, end, |t| view.step(t))
    }

    /// φ of every step of `view` on its road, written to `out` (`5·view.len()` values,
    /// row-major; give them back to the view with [`TrajectoryView::with_phi`]).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `out` is shorter than `5·view.len()`, [`Error::NonFinite`]
    /// for a non-finite value, [`Error::InvalidArgument`] for a view without road or NPC
    /// states. `out` is written only on success.
    pub fn phi_view(&self, view: &TrajectoryView<'_>, out: &mut [f32]) -> Result<()> {
        let road = view.road().ok_or(Error::InvalidArgument)?;
        phi_rows(self, road, view.len(), |t| view.step(t), out)
    }
}

/// Checks the lengths of flat arrays of `n` steps (`4n`, `2n`, `4n` floats) and returns the
/// reader of their rows.
fn flat_rows<'a>(
    ego: &'a [f32],
    actions: &'a [f32],
    npc: &'a [f32],
    n: usize,
) -> Result<impl Fn(usize) -> Option<Row> + 'a> {
    if n == 0 {
        return Err(Error::Empty);
    }
    let need4 = n.checked_mul(4).ok_or(Error::InvalidArgument)?;
    if ego.len() < need4 || npc.len() < need4 || actions.len() / 2 < n {
        return Err(Error::BufferTooSmall);
    }
    // Rows read with `get`: no iterator adapters whose length arithmetic could keep a panic
    // path in firmware builds.
    Ok(move |t: usize| -> Option<Row> {
        match (
            ego.get(4 * t..4 * t + 4),
            actions.get(2 * t..2 * t + 2),
            npc.get(4 * t..4 * t + 4),
        ) {
            (Some(&[x, y, h, v]), Some(&[d, a]), Some(&[nx, ny, nh, nv])) => Some((
                State::new(x, y, h, v),
                Action::new(d, a),
                State::new(nx, ny, nh, nv),
            )),
            _ => None,
        }
    })
}

impl FeatureMap {
    /// `Σ_{t ∈ [begin, end)} φ_t` on `road` of caller arrays of `n` steps: `ego` (`4n` values
    /// `[x, y, θ, v]` per step), `actions` (`2n`, `[δ, a]`), `npc` (`4n`); step `t` pairs
    /// `ego[t]`, `actions[t]`, `npc[t]` (the [`TrajectoryView`] convention; logged data).
    ///
    /// # Errors
    /// [`Error::Empty`] for `n == 0` or `begin == end`, [`Error::BufferTooSmall`] if an
    /// array is shorter than required, [`Error::InvalidArgument`] for a bad range or sizes
    /// that overflow, [`Error::NonFinite`] for a non-finite value in the range.
    #[allow(clippy::too_many_arguments)]
    pub fn sum_arrays(
        &self,
        road: &Road,
        ego: &[f32],
        actions: &[f32],
        npc: &[f32],
        n: usize,
        begin: usize,
        end: usize,
    ) -> Result<[f32; FEATURES]> {
        sum_rows(self, road, n, begin, end, flat_rows(ego, actions, npc, n)?)
    }

    /// φ on `road` of every step of caller arrays (as [`FeatureMap::sum_arrays`]), written
    /// to `out` (`5n` values, row-major).
    ///
    /// # Errors
    /// As [`FeatureMap::sum_arrays`] without the range errors, plus [`Error::BufferTooSmall`]
    /// if `out` is shorter than `5n`. `out` is written only on success.
    pub fn phi_arrays(
        &self,
        road: &Road,
        ego: &[f32],
        actions: &[f32],
        npc: &[f32],
        n: usize,
        out: &mut [f32],
    ) -> Result<()> {
        phi_rows(self, road, n, flat_rows(ego, actions, npc, n)?, out)
    }
}

impl Features {
    /// `Σ_{t ∈ [begin, end)} φ(steps[t])` on this road, summed in index order.
    ///
    /// # Errors
    /// [`Error::Empty`] for no steps or `begin == end`, [`Error::InvalidArgument`] for
    /// `begin > end` or `end > steps.len()`, [`Error::NonFinite`] for a non-finite value in
    /// the range.
    pub fn sum(&self, steps: &[Step], begin: usize, end: usize) -> Result<[f32; FEATURES]> {
        sum_rows(self.map(), self.road(), steps.len(), begin, end, |t| {
            step_row(steps, t)
        })
    }

    /// φ of every step, written to `out` (`5·steps.len()` values, row-major).
    ///
    /// # Errors
    /// [`Error::Empty`] for no steps, [`Error::BufferTooSmall`] if `out` is shorter than
    /// `5·steps.len()`, [`Error::NonFinite`] for a non-finite value. `out` is written only
    /// on success.
    pub fn phi_all(&self, steps: &[Step], out: &mut [f32]) -> Result<()> {
        phi_rows(
            self.map(),
            self.road(),
            steps.len(),
            |t| step_row(steps, t),
            out,
        )
    }

    /// As [`Features::sum`] over caller arrays of `n` steps on this road (see
    /// [`FeatureMap::sum_arrays`]).
    ///
    /// # Errors
    /// As [`FeatureMap::sum_arrays`].
    pub fn sum_arrays(
        &self,
        ego: &[f32],
        actions: &[f32],
        npc: &[f32],
        n: usize,
        begin: usize,
        end: usize,
    ) -> Result<[f32; FEATURES]> {
        self.map()
            .sum_arrays(self.road(), ego, actions, npc, n, begin, end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn steps(n: usize) -> Vec<Step> {
        (0..n)
            .map(|t| Step {
                ego: State::new(
                    t as f32 * 1.3,
                    0.1 * t as f32,
                    0.01 * t as f32,
                    10.0 + 0.1 * t as f32,
                ),
                action: Action::new(0.0, 0.1),
                npc: State::new(20.0 + t as f32 * 0.8, 0.0, 0.0, 8.0),
            })
            .collect()
    }

    #[test]
    fn sums_are_sums_of_phi_and_additive_over_segments() {
        let f = Features::new(&Scenario::Overtaking.config()).unwrap();
        let s = steps(40);
        let total = f.sum(&s, 0, 40).unwrap();
        let mut brute = [0.0f64; FEATURES];
        for st in &s {
            let p = f.phi(&st.ego, &st.action, &st.npc).unwrap();
            for i in 0..FEATURES {
                brute[i] += p[i] as f64;
            }
        }
        let a = f.sum(&s, 0, 13).unwrap();
        let b = f.sum(&s, 13, 40).unwrap();
        for i in 0..FEATURES {
            assert!((total[i] as f64 - brute[i]).abs() < 1e-4 * (1.0 + brute[i].abs()));
            assert!((a[i] + b[i] - total[i]).abs() < 1e-4 * (1.0 + total[i].abs()));
        }
        // Arrays agree bit for bit with steps.
        let ego: Vec<f32> = s.iter().flat_map(|x| x.ego.to_array()).collect();
        let act: Vec<f32> = s.iter().flat_map(|x| x.action.to_array()).collect();
        let npc: Vec<f32> = s.iter().flat_map(|x| x.npc.to_array()).collect();
        assert_eq!(
            f.sum_arrays(&ego, &act, &npc, 40, 5, 31).unwrap(),
            f.sum(&s, 5, 31).unwrap()
        );
        let mut out = vec![0.0; 5 * 40];
        f.phi_all(&s, &mut out).unwrap();
        assert_eq!(
            &out[5 * 7..5 * 8],
            &f.phi(&s[7].ego, &s[7].action, &s[7].npc).unwrap()
        );
    }

    #[test]
    fn bad_ranges_and_buffers() {
        let f = Features::new(&Scenario::Merge.config()).unwrap();
        let s = steps(10);
        assert_eq!(f.sum(&s, 3, 3), Err(Error::Empty));
        assert_eq!(f.sum(&[], 0, 1), Err(Error::Empty));
        assert_eq!(f.sum(&s, 4, 3), Err(Error::InvalidArgument));
        assert_eq!(f.sum(&s, 0, 11), Err(Error::InvalidArgument));
        let mut bad = s.clone();
        bad[2].npc.y = f32::INFINITY;
        assert_eq!(f.sum(&bad, 0, 10), Err(Error::NonFinite));
        assert!(f.sum(&bad, 3, 10).is_ok());
        let z = [0.0f32; 40];
        assert_eq!(
            f.sum_arrays(&z, &z[..19], &z, 10, 0, 10),
            Err(Error::BufferTooSmall)
        );
        assert_eq!(
            f.sum_arrays(&z[..39], &z, &z, 10, 0, 10),
            Err(Error::BufferTooSmall)
        );
        assert_eq!(f.sum_arrays(&z, &z, &z, 0, 0, 0), Err(Error::Empty));
        let mut out = [7.0f32; 49];
        assert_eq!(f.phi_all(&s, &mut out), Err(Error::BufferTooSmall));
        assert!(out.iter().all(|v| *v == 7.0));
    }
}

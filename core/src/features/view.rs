//! One view of a trajectory (DESIGN.md section 2, "the spine"): its states over time, the
//! actions, optionally the NPC's states and the road it was driven on, and optionally its
//! per-step features `φ_t` as rows of any dimension `d ≤` [`MAX_DIM`] (the five thesis
//! features are `d = 5`) — borrowed slices and a borrowed [`Road`], nothing copied.
//!
//! Two kinds of view, one type:
//! - **on a road** ([`TrajectoryView::new`]): ego and NPC states and the road, so the thesis
//!   features can be computed from them ([`super::FeatureMap::sum_view`],
//!   [`super::FeatureMap::phi_view`]); a simulator recording, or a synthesised query
//!   (`query::QueryPair::view`, which also carries its `φ_t`);
//! - **with given features** ([`TrajectoryView::from_features`]): the caller's own `d`-dimensional
//!   `φ_t` and no road — what the learner (`learn::Learner`) reads, and what the C layer
//!   builds over the caller's flat arrays.
//!
//! The segmentation (`segment::segment_views`, from the states), the features, query
//! synthesis and the learner all take or give this one shape.
//!
//! Step `t` holds the action `u_t` and the states it led to, `x_{t+1}` and `npc_{t+1}` (the
//! convention of [`crate::sim::trajectory`]): so `Φ = Σ_t φ(x_{t+1}, npc_{t+1})` (eq. 5.3).
//! A simulator recording ([`crate::sim::Trajectory`], one [`crate::sim::Step`] per step) is
//! split into these columns by [`ViewColumns::record`].

use crate::road::Road;
use crate::sim::trajectory::Step;
use crate::sim::vehicle::{Action, State, ACTION_DIM, STATE_DIM};
use crate::{Error, Result};

/// Largest dimension `d` of per-step feature rows (and of the reward weights `w`,
/// `reward::MAX_DIM` is this value).
pub const MAX_DIM: usize = 16;

/// A trajectory of `n` steps (module documentation). `Copy`: it only borrows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryView<'a> {
    road: Option<&'a Road>,
    states: &'a [[f32; STATE_DIM]],
    /// `2n` floats (`[δ, a]` per step).
    actions: &'a [f32],
    npc: &'a [[f32; STATE_DIM]],
    /// `dim·n` floats, row-major (empty when `dim == 0`).
    phi: &'a [f32],
    dim: usize,
}

impl<'a> TrajectoryView<'a> {
    /// A view of the first `n` rows of `states` (`[x, y, θ, v]`, m, m, rad, m/s), `actions`
    /// (`[δ, a]`, rad, m/s²) and `npc` (`[x, y, θ, v]`) on `road`; longer slices are fine.
    /// Values are checked by the functions that read them.
    ///
    /// # Errors
    /// [`Error::Empty`] for `n == 0`, [`Error::BufferTooSmall`] if a slice has fewer than `n`
    /// rows.
    pub fn new(
        road: &'a Road,
        states: &'a [[f32; STATE_DIM]],
        actions: &'a [[f32; ACTION_DIM]],
        npc: &'a [[f32; STATE_DIM]],
        n: usize,
    ) -> Result<TrajectoryView<'a>> {
        if n == 0 {
            return Err(Error::Empty);
        }
        match (states.get(..n), actions.get(..n), npc.get(..n)) {
            (Some(states), Some(actions), Some(npc)) => Ok(TrajectoryView {
                road: Some(road),
                states,
                actions: actions.as_flattened(),
                npc,
                phi: &[],
                dim: 0,
            }),
            _ => Err(Error::BufferTooSmall),
        }
    }

    /// A view without road of a caller trajectory of `n = states.len()` steps with given
    /// features: post-step states (`n` rows `[x, y, θ, v]`), actions (`2n` floats, `[δ, a]`
    /// per step) and per-step features (`dim·n` floats, row-major, eq. 5.3). Values are
    /// checked by the functions that read them.
    ///
    /// # Errors
    /// [`Error::Empty`] for no step; [`Error::DimensionMismatch`] unless
    /// `1 ≤ dim ≤ MAX_DIM` and the lengths are exactly `2n` and `dim·n`.
    pub fn from_features(
        states: &'a [[f32; STATE_DIM]],
        actions: &'a [f32],
        phi: &'a [f32],
        dim: usize,
    ) -> Result<TrajectoryView<'a>> {
        let n = states.len();
        if n == 0 {
            return Err(Error::Empty);
        }
        if n.checked_mul(ACTION_DIM) != Some(actions.len())
            || dim == 0
            || dim > MAX_DIM
            || n.checked_mul(dim) != Some(phi.len())
        {
            return Err(Error::DimensionMismatch);
        }
        Ok(TrajectoryView {
            road: None,
            states,
            actions,
            npc: &[],
            phi,
            dim,
        })
    }

    /// The same view with per-step features `phi` of dimension `dim` (at least `dim·n`
    /// floats, row-major; e.g. from [`super::FeatureMap::phi_view`] with `dim = 5`, or a
    /// synthesised query).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] unless `1 ≤ dim ≤ MAX_DIM`; [`Error::BufferTooSmall`] if
    /// `phi` has fewer than `dim·n` floats.
    pub fn with_phi(self, phi: &'a [f32], dim: usize) -> Result<TrajectoryView<'a>> {
        if dim == 0 || dim > MAX_DIM {
            return Err(Error::DimensionMismatch);
        }
        Ok(TrajectoryView {
            phi: phi.get(..self.len() * dim).ok_or(Error::BufferTooSmall)?,
            dim,
            ..self
        })
    }

    /// Number of steps `n` (≥ 1).
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// Never empty (a view has at least one step; for clippy's `len_without_is_empty`).
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// The road the trajectory was driven on (`None` for a view with given features).
    pub const fn road(&self) -> Option<&'a Road> {
        self.road
    }

    /// The ego states `x_1..x_n` as `[x, y, θ, v]` rows (the segmentation's input).
    pub const fn states(&self) -> &'a [[f32; STATE_DIM]] {
        self.states
    }

    /// The actions `u_0..u_{n−1}`, `[δ, a]` per step (`2n` floats).
    pub const fn actions(&self) -> &'a [f32] {
        self.actions
    }

    /// The NPC states `npc_1..npc_n` as `[x, y, θ, v]` rows (empty if not given).
    pub const fn npc(&self) -> &'a [[f32; STATE_DIM]] {
        self.npc
    }

    /// The same view with NPC states `npc` (at least `n` rows).
    ///
    /// # Errors
    /// [`Error::BufferTooSmall`] if `npc` has fewer than `n` rows.
    pub fn with_npc(self, npc: &'a [[f32; STATE_DIM]]) -> Result<TrajectoryView<'a>> {
        Ok(TrajectoryView {
            npc: npc.get(..self.len()).ok_or(Error::BufferTooSmall)?,
            ..self
        })
    }

    /// Per-step features `φ_0..φ_{n−1}`, `dim()·n` floats row-major; empty unless given
    /// ([`TrajectoryView::with_phi`], [`TrajectoryView::from_features`]).
    pub const fn phi(&self) -> &'a [f32] {
        self.phi
    }

    /// Dimension `d` of the given per-step features (0 if none).
    pub const fn dim(&self) -> usize {
        self.dim
    }

    /// `Φ = Σ_t φ_t` of the given per-step features (eq. 5.3), summed in step order, in the
    /// first `dim()` entries (zeros without features).
    pub fn phi_total(&self) -> [f32; MAX_DIM] {
        let mut s = [0.0f32; MAX_DIM];
        for row in self.phi.chunks_exact(self.dim.max(1)) {
            for (o, v) in s.iter_mut().zip(row) {
                *o += v;
            }
        }
        s
    }

    /// Step `t`: ego state after it, action, NPC state after it (`None` for `t ≥ n` or
    /// without NPC states).
    pub fn step(&self, t: usize) -> Option<(State, Action, State)> {
        let a = self.actions.get(ACTION_DIM * t..ACTION_DIM * (t + 1))?;
        let (e, p) = (self.states.get(t)?, self.npc.get(t)?);
        Some((
            State::from_array(*e),
            Action::new(a[0], a[1]),
            State::from_array(*p),
        ))
    }
}

/// Storage for the columns of a view of at most `N` steps, filled from a simulator recording
/// ([`ViewColumns::record`]): the one copy between the simulator's per-step records and the
/// view (about `40·N` bytes; `N = 148` is 5.9 KB, so keep it in an object or a static, not on
/// a microcontroller's stack).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewColumns<const N: usize> {
    states: [[f32; STATE_DIM]; N],
    actions: [[f32; ACTION_DIM]; N],
    npc: [[f32; STATE_DIM]; N],
    n: usize,
}

impl<const N: usize> Default for ViewColumns<N> {
    fn default() -> Self {
        ViewColumns {
            states: [[0.0; STATE_DIM]; N],
            actions: [[0.0; ACTION_DIM]; N],
            npc: [[0.0; STATE_DIM]; N],
            n: 0,
        }
    }
}

impl<const N: usize> ViewColumns<N> {
    /// Copies `steps` into the columns and returns the view of them on `road`.
    ///
    /// # Errors
    /// [`Error::Empty`] for no steps, [`Error::CapacityExceeded`] for more than `N`. Nothing
    /// changes on error.
    pub fn record<'a>(&'a mut self, road: &'a Road, steps: &[Step]) -> Result<TrajectoryView<'a>> {
        if steps.is_empty() {
            return Err(Error::Empty);
        }
        if steps.len() > N {
            return Err(Error::CapacityExceeded);
        }
        let cols = self
            .states
            .iter_mut()
            .zip(self.actions.iter_mut())
            .zip(self.npc.iter_mut());
        for (((s, a), p), step) in cols.zip(steps) {
            *s = step.ego.to_array();
            *a = step.action.to_array();
            *p = step.npc.to_array();
        }
        self.n = steps.len();
        Ok(TrajectoryView {
            road: Some(road),
            states: self.states.get(..self.n).ok_or(Error::CapacityExceeded)?,
            actions: self
                .actions
                .get(..self.n)
                .ok_or(Error::CapacityExceeded)?
                .as_flattened(),
            npc: self.npc.get(..self.n).ok_or(Error::CapacityExceeded)?,
            phi: &[],
            dim: 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{FeatureConfig, FeatureMap, Features, FEATURES};
    use crate::road::{Path, Piece};

    /// A two-lane straight road built by hand (y = 0 and 4, borders at −2 and 6).
    fn road() -> Road {
        let line = |a, b| Path::new(&[Piece::line(a, b)]).unwrap();
        Road::new(
            &[
                line([-50.0, -2.0], [500.0, -2.0]),
                line([500.0, 6.0], [-50.0, 6.0]),
            ],
            &[
                line([-50.0, 0.0], [500.0, 0.0]),
                line([-50.0, 4.0], [500.0, 4.0]),
            ],
            4.0,
        )
        .unwrap()
    }

    fn steps(n: usize) -> std::vec::Vec<Step> {
        (0..n)
            .map(|t| Step {
                ego: State::new(
                    1.2 * t as f32,
                    0.05 * t as f32,
                    0.02,
                    11.0 + 0.03 * t as f32,
                ),
                action: Action::new(0.01, 0.2),
                npc: State::new(25.0 + 0.8 * t as f32, 0.0, 0.0, 8.0),
            })
            .collect()
    }

    #[test]
    fn views_of_recordings_and_of_arrays_give_the_features_of_the_steps() {
        let r = road();
        let f = Features::with_road(r, FeatureConfig::with_speed_limit(15.0)).unwrap();
        let map = FeatureMap::new(FeatureConfig::with_speed_limit(15.0)).unwrap();
        let s = steps(30);
        let mut cols = ViewColumns::<32>::default();
        let v = cols.record(&r, &s).unwrap();
        assert_eq!(v.len(), 30);
        // Independent: φ summed by hand, step by step, in order.
        let mut want = [0.0f32; FEATURES];
        for st in &s[4..17] {
            let p = f.phi(&st.ego, &st.action, &st.npc).unwrap();
            for (w, x) in want.iter_mut().zip(p) {
                *w += x;
            }
        }
        assert_eq!(map.sum_view(&v, 4, 17).unwrap(), want);
        assert_eq!(map.sum_view(&v, 0, 30).unwrap(), f.sum(&s, 0, 30).unwrap());
        // Flat arrays: the same view.
        let ego: std::vec::Vec<[f32; 4]> = s.iter().map(|x| x.ego.to_array()).collect();
        let act: std::vec::Vec<[f32; 2]> = s.iter().map(|x| x.action.to_array()).collect();
        let npc: std::vec::Vec<[f32; 4]> = s.iter().map(|x| x.npc.to_array()).collect();
        let flat = TrajectoryView::new(&r, &ego, &act, &npc, 30).unwrap();
        assert_eq!(flat, v);
        let mut phi = std::vec![0.0f32; 5 * 30];
        map.phi_view(&flat, &mut phi).unwrap();
        let mut all = std::vec![0.0f32; 5 * 30];
        f.phi_all(&s, &mut all).unwrap();
        assert_eq!(phi, all);
        let with = flat.with_phi(&phi, 5).unwrap();
        assert_eq!(
            with.phi()[35..40],
            f.phi(&s[7].ego, &s[7].action, &s[7].npc).unwrap()
        );
        // Φ of the given rows, summed in step order, is the features' sum.
        let total = with.phi_total();
        assert_eq!(total[..5], map.sum_view(&flat, 0, 30).unwrap());
        assert!(total[5..].iter().all(|v| *v == 0.0));
        // Caller arrays with given features and no road: the same columns and rows.
        let given = TrajectoryView::from_features(&ego, act.as_flattened(), &phi, 5).unwrap();
        assert_eq!(given.road(), None);
        assert_eq!(
            (given.states(), given.actions()),
            (with.states(), with.actions())
        );
        assert_eq!((given.phi(), given.dim()), (with.phi(), 5));
        assert_eq!(given.step(0), None);
        assert_eq!(map.sum_view(&given, 0, 30), Err(Error::InvalidArgument));
        assert_eq!(given.with_npc(&npc).unwrap().step(7), with.step(7));
    }

    #[test]
    fn bad_views_are_errors() {
        let r = road();
        let z = [[0.0f32; 4]; 10];
        let u = [[0.0f32; 2]; 10];
        assert_eq!(TrajectoryView::new(&r, &z, &u, &z, 0), Err(Error::Empty));
        assert_eq!(
            TrajectoryView::new(&r, &z[..9], &u, &z, 10),
            Err(Error::BufferTooSmall)
        );
        assert_eq!(
            TrajectoryView::new(&r, &z, &u[..9], &z, 10),
            Err(Error::BufferTooSmall)
        );
        assert_eq!(
            TrajectoryView::new(&r, &z, &u, &z, 11),
            Err(Error::BufferTooSmall)
        );
        let v = TrajectoryView::new(&r, &z, &u, &z, 10).unwrap();
        let p = [0.0f32; 50];
        assert_eq!(v.with_phi(&p[..49], 5), Err(Error::BufferTooSmall));
        assert_eq!(v.with_phi(&p, 0), Err(Error::DimensionMismatch));
        assert_eq!(v.with_phi(&p, MAX_DIM + 1), Err(Error::DimensionMismatch));
        assert!(v.with_phi(&p, 5).is_ok());
        assert!(v.with_phi(&p[..30], 3).is_ok());
        let uf = u.as_flattened();
        assert_eq!(
            TrajectoryView::from_features(&[], &[], &[], 5),
            Err(Error::Empty)
        );
        for (s, a, f, d) in [
            (&z[..], &uf[..19], &p[..], 5),
            (&z[..9], uf, &p[..], 5),
            (&z[..], uf, &p[..49], 5),
            (&z[..], uf, &p[..0], 0),
            (&z[..], &uf[..18], &p[..], 5),
        ] {
            assert_eq!(
                TrajectoryView::from_features(s, a, f, d),
                Err(Error::DimensionMismatch)
            );
        }
        assert_eq!(v.with_npc(&z[..9]), Err(Error::BufferTooSmall));
        assert_eq!(v.step(10), None);
        let mut cols = ViewColumns::<4>::default();
        let before = cols.clone();
        assert_eq!(cols.record(&r, &steps(5)), Err(Error::CapacityExceeded));
        assert_eq!(cols.record(&r, &[]), Err(Error::Empty));
        assert_eq!(cols, before);
        // Non-finite values are caught by the functions that read them.
        let mut bad = z;
        bad[1][2] = f32::NAN;
        let v = TrajectoryView::new(&r, &bad, &u, &z, 10).unwrap();
        let map = FeatureMap::new(FeatureConfig::with_speed_limit(15.0)).unwrap();
        assert_eq!(map.sum_view(&v, 0, 10), Err(Error::NonFinite));
        assert!(map.sum_view(&v, 2, 10).is_ok());
    }
}

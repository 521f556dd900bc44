//! The goodness m (thesis eq. 6.1) of the grid user model's particle posterior
//! (`reward::misspecified::GridPosterior`, issue 17 item 6) against the exact posterior of
//! the same model enumerated on an `f64` grid of the unit ball (3-D `w`, 40 answers of a
//! myopic user, γ = 0.99, β = 1, on 148-step trajectories): for the γ model (five cells) and
//! the known-γ oracle (`UserModel::KnownGamma`), with the runner's 512 particles and with
//! 2048, over several posterior seeds — the particles' bias in m; and the experiment
//! runner's importance-sampling check (`core/examples/experiment/exact.rs`, `--exact-m`)
//! against the same grid, so that its figures on the 5-D experiment can be trusted.

#![allow(clippy::needless_range_loop)]

#[path = "../../core/examples/experiment/exact.rs"]
mod exact;
mod reward_common;

use consim_core::reward::misspecified::{
    discounted_difference, GammaCell, GridConfig, GridPosterior, UserModel, BETA_CELLS, GAMMAS,
    GAMMA_CELLS,
};
use consim_core::reward::{Answer, SimulatedUser, UserConfig};
use consim_core::rng::{Rng, StreamId};
use reward_common::{ll64, Grid};

const D: usize = 3;
const STEPS: usize = 148;
const ANSWERS: usize = 40;
const USER_GAMMA: f32 = 0.99;
const W_TRUE: [f32; D] = [0.5, -0.7, 0.3];

/// `ANSWERS` random pairs of per-step features (a per-trajectory drift plus noise), their `G`
/// discounted differences `ψ_γ` (row-major `G × D`) and the myopic user's answers.
fn data(seed: u64) -> Vec<(Vec<f32>, Answer)> {
    let mut r = Rng::stream(seed, StreamId(42));
    let cfg = UserConfig {
        myopic_gamma: USER_GAMMA,
        ..UserConfig::noisy(1.0)
    };
    let mut user = SimulatedUser::new(&W_TRUE, cfg, seed).unwrap();
    (0..ANSWERS)
        .map(|_| {
            let mut traj = || -> Vec<f32> {
                let drift: Vec<f32> = (0..D).map(|_| 0.01 * r.normal()).collect();
                (0..STEPS * D)
                    .map(|i| drift[i % D] + 0.05 * r.normal())
                    .collect()
            };
            let (a, b) = (traj(), traj());
            let mut psis = vec![0.0f32; GAMMA_CELLS * D];
            for (g, row) in GAMMAS.iter().zip(psis.chunks_exact_mut(D)) {
                discounted_difference(&a, &b, D, *g, row).unwrap();
            }
            let ans = user.answer_steps(&a, &b).unwrap();
            (psis, ans)
        })
        .collect()
}

/// The exact posterior of `model` (its cells are `s = 1`: γ alone or one γ), `n` cells per
/// axis: the mixture over the cells of `Π_i σ(I_i w·ψ_{γ,i})`.
fn exact(model: UserModel, ev: &[(Vec<f32>, Answer)], n: usize) -> Grid {
    let on = model.cells().unwrap();
    let gammas: Vec<usize> = (0..GAMMA_CELLS)
        .filter(|&g| on[g * BETA_CELLS + 1])
        .collect();
    Grid::with_log_likelihood(D, n, |w| {
        let cells: Vec<f64> = gammas
            .iter()
            .map(|&g| {
                ev.iter()
                    .map(|(psi, a)| {
                        let z: f64 = (0..D).map(|j| w[j] * psi[g * D + j] as f64).sum();
                        ll64(*a, z, 1.0)
                    })
                    .sum()
            })
            .collect();
        let top = cells.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        top + cells.iter().map(|c| (c - top).exp()).sum::<f64>().ln()
    })
}

fn goodness(g: &Grid) -> f64 {
    let nt = W_TRUE
        .iter()
        .map(|&x| (x as f64).powi(2))
        .sum::<f64>()
        .sqrt();
    g.points
        .chunks(D)
        .zip(&g.probs)
        .map(|(w, p)| {
            let nw = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            let dot: f64 = w.iter().zip(&W_TRUE).map(|(a, &b)| a * b as f64).sum();
            p * dot / (nw * nt)
        })
        .sum()
}

fn posterior<'a>(
    model: UserModel,
    samples: usize,
    ev: &[(Vec<f32>, Answer)],
    seed: u64,
    arena: &'a mut Vec<f32>,
) -> GridPosterior<'a> {
    let cfg = GridConfig {
        model,
        dim: D,
        samples,
        capacity: ANSWERS,
        beta: 1.0,
    };
    arena.resize(cfg.floats_needed(), 0.0);
    let mut p = GridPosterior::new(cfg, arena, seed).unwrap();
    for (psi, a) in ev {
        p.update(psi, *a).unwrap();
    }
    p
}

fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// The particles' m against the exact m of the same model (the bias is reported; asserted
/// small with room), and the importance-sampling check against the exact m (asserted
/// tight; for the γ model's posterior also its estimate of the known-γ posterior on the same
/// answers, against that grid). The grid is fine enough (its m moves by less than 0.002 from 60 to 80 cells per
/// axis), and the data discriminate: the γ model's exact m differs from the known-γ one.
#[test]
fn particle_goodness_against_the_exact_posterior() {
    const SEEDS: u64 = 4;
    for data_seed in [1u64, 2, 3] {
        let ev = data(data_seed);
        let models = [UserModel::Gamma, UserModel::KnownGamma(GammaCell::G099)];
        let exact_m = models.map(|model| {
            let m_grid = goodness(&exact(model, &ev, 80));
            let m_coarse = goodness(&exact(model, &ev, 60));
            assert!(
                (m_grid - m_coarse).abs() < 0.002,
                "grid resolution: {m_grid} at 80, {m_coarse} at 60"
            );
            m_grid
        });
        for (k, model) in models.into_iter().enumerate() {
            let m_grid = exact_m[k];
            // The γ model's check also estimates the known-γ posterior on the same answers
            // (the cell γ = 0.99, s = 1).
            let known = (k == 0).then_some(3 * BETA_CELLS + 1);
            for samples in [512usize, 2048] {
                let mut arena = Vec::new();
                let mut bias = Vec::new();
                let mut is_err = Vec::new();
                for seed in 0..SEEDS {
                    let p = posterior(model, samples, &ev, 100 + seed, &mut arena);
                    bias.push(p.goodness(&W_TRUE).unwrap() as f64 - m_grid);
                    if samples == 512 {
                        let (e, cell) = exact::goodness(&p, &W_TRUE, 40_000, seed, known).unwrap();
                        assert!(e.ess > 1000.0, "importance sampling ESS {}", e.ess);
                        is_err.push(e.m - m_grid);
                        assert_eq!(cell.is_some(), known.is_some());
                        if let Some(c) = cell {
                            assert!(c.ess > 200.0, "known-γ ESS {}", c.ess);
                            is_err.push(c.m - exact_m[1]);
                        }
                    }
                }
                let (b, se) = mean_se(&bias);
                let worst = bias.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
                eprintln!(
                    "data {data_seed} {:?} M={samples}: exact m {m_grid:.4}; particles − exact {b:+.4} ± {se:.4} (worst {worst:.4}){}",
                    model,
                    if is_err.is_empty() {
                        String::new()
                    } else {
                        let w = is_err.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
                        format!("; importance sampling − exact: worst {w:.4}")
                    }
                );
                assert!(
                    b.abs() < 0.02 && worst < 0.05,
                    "particle m bias {b} (worst {worst})"
                );
                for e in is_err {
                    assert!(e.abs() < 0.005, "importance-sampling m off by {e}");
                }
            }
        }
        eprintln!(
            "data {data_seed}: exact m, γ model {:.4}, known γ {:.4}",
            exact_m[0], exact_m[1]
        );
    }
}

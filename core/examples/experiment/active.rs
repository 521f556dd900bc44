//! The active preference-learning experiment of the thesis (chapter 6) for Rust: three
//! [`Learner`]s (one per method) against one simulated user. The loop itself — query choice
//! or synthesis, segmentation, what to ask, the update — is the library's
//! (`consim_core::learn`); this file makes the candidate sets, plays the user and records
//! the curves.
//!
//! `examples_c/consim_demo.c` runs the same experiment through the C ABI
//! (`consim_learner_t`) with the same random streams; `tests/tests/experiment_c_equals_rust.rs`
//! checks that both print the same curves bit for bit.
//!
//! Per run (scenario, seed): hidden weights [`W_TRUE`], three learners each with its own
//! posterior (seed `seed·4 + method + 1`) and simulated noisy-rational user (β = 1, seed
//! `seed·4 + 3`, the same for all methods; with `RunConfig::user_gamma` < 1 the user is
//! the B-Pref *myopic* teacher: it judges per-step features with the discount γ, eq. of
//! `SimulatedUser::answer_steps`, so a long trajectory's early steps count less — the
//! temporal credit-assignment problem that segmentation addresses, thesis section 5.5). Per
//! iteration:
//! 1. candidate set: a world seed and `n_cand` expert styles drawn from
//!    `Rng::stream(seed, StreamId(40))` (9 uniforms + one `u32` expert seed per candidate;
//!    see [`weave_of`]); every candidate drives from the same start
//!    (`World::reset(world_seed)`) to the end; or, with synthesised queries, one world seed,
//!    the synthesis of method `k` seeded by `world_seed·3 + k`;
//! 2. per method: the learner's next query (best candidate pair, or synthesised, with the
//!    segment-aware selective pair over [`SELECTIVE_CUTS`] cuts), the user's answers to its
//!    questions, [`Learner::answer`];
//! 3. goodness m (eq. 6.1) and alignment of each posterior.
#![allow(dead_code)]

#[path = "exact.rs"]
pub mod exact;

use consim_core::features::{Features, TrajectoryView, FEATURES};
pub use consim_core::learn::Method;
pub use consim_core::learn::SelectivePair;
use consim_core::learn::{Learner, LearnerConfig};
use consim_core::query::{self, Acquisition};
pub use consim_core::reward::misspecified::UserModel as Model;
use consim_core::reward::{Answer, PosteriorConfig, SimulatedUser, UserConfig};
use consim_core::rng::{Rng, StreamId};
use consim_core::scenario::{Scenario, ScenarioConfig};
use consim_core::segment::{Criterion, PairMode, SegmentConfig};
use consim_core::sim::{Expert, ExpertStyle, World};

/// Hidden reward weights of the simulated user (border, lane, speed, heading, collision).
pub const W_TRUE: [f32; FEATURES] = [-0.4, 0.6, -0.65, 0.15, -0.15];
/// Stream of the candidate generator (user-defined range).
pub const CAND_STREAM: u32 = 40;
/// Largest number of segments kept per query (relaxes ε by bisection above it).
pub const MAX_SEGMENTS: u32 = 8;
/// Minimum segment length (steps, 1 s at dt = 0.1 s).
pub const MIN_LENGTH: u32 = 10;
/// Evidence capacity of each posterior (answers).
pub const CAPACITY: usize = 1024;
/// Horizon of synthesised queries (steps; the scenarios' horizon).
pub const SYNTH_HORIZON: u32 = 148;
/// Equal frozen segments of the joint-information objective with which the selective
/// method's queries are synthesised (information gain only; see the module doc).
pub const SELECTIVE_CUTS: u32 = 3;
/// All methods in loop order.
pub const METHODS: [Method; 3] = Method::ALL;
/// Particles of the grid user model's posterior (`LearnerConfig::model_samples` of a grid
/// [`Model`]) unless a run says otherwise ([`RunConfig::model_samples`]).
pub const GRID_SAMPLES: usize = 512;
/// The iterations at which [`RunConfig::exact_samples`] checks the grid posterior's m.
pub const EXACT_EVERY: usize = 10;

/// Configuration of one run.
#[derive(Clone, Copy, Debug)]
pub struct RunConfig {
    pub scenario: Scenario,
    pub seed: u64,
    pub iterations: usize,
    pub samples: usize,
    pub candidates: usize,
    pub acquisition: Acquisition,
    pub mode: PairMode,
    /// Query source: `false` = candidate set, `true` = synthesised by L-BFGS (thesis section
    /// 5.4, `query::synthesize`; C: `consim_query_synthesize`).
    pub synth: bool,
    /// The simulated user's myopic discount γ ∈ (0, 1] per step (1 = judges the summed
    /// features ψ, the learner's own model; < 1 = B-Pref myopic teacher on per-step
    /// features).
    pub user_gamma: f32,
    /// How the selective method's pair is synthesised (synthesised queries with information
    /// gain only): [`SelectivePair::WholeInformation`] is the thesis' method (section 5.4),
    /// [`SelectivePair::JointInformation`] the segment-aware variant (the default; the only one
    /// `consim_demo` runs).
    pub selective_pair: SelectivePair,
    /// The learners' user model (`LearnerConfig::model`; [`Model::Summing`] = the thesis):
    /// with a grid model m and alignment are its posterior's.
    pub model: Model,
    /// With a grid model: queries chosen under the grid model (`true`,
    /// `LearnerConfig::model_queries`) or by the summing posterior (`false`: the same
    /// queries and answers as [`Model::Summing`]).
    pub model_queries: bool,
    /// Particles of a grid model's posterior (`LearnerConfig::model_samples`;
    /// [`GRID_SAMPLES`] in every table unless it says otherwise).
    pub model_samples: usize,
    /// With a grid model and `> 0`: every [`EXACT_EVERY`] iterations, m of the grid
    /// posterior's exact target by importance sampling with this many draws
    /// ([`exact::goodness`]), in [`Point::exact`]; reads the learner only (no bits change).
    pub exact_samples: usize,
    /// The simulated user's teacher (B-Pref zoo; [`Teacher::Stochastic`] with β = 1 is the
    /// thesis' user). The myopic teacher is `user_gamma`.
    pub teacher: Teacher,
}

/// The simulated user's teacher, B-Pref's scripted-teacher zoo (Lee et al. 2021;
/// `SimulatedUser`'s options), selected with `--teacher NAME[:param]`:
/// `stochastic[:β]` (noisy-rational, Bradley–Terry with β, default 1: the thesis' user),
/// `oracle` (the sign of `w_true·ψ`), `mistake[:ε]` (stochastic β = 1, each answer flipped
/// with probability ε, default 0.1), `skip:t` (stochastic; "can't tell" — the learner's
/// `skip`, no evidence, counted in `Point::skipped` — when both trajectories' returns
/// `w_true·Φ` are at most `t`), `equal:t` ("about equal" when `|w_true·ψ| < t`; the learners
/// then use the weak model with APReL's δ = 0.1), `myopic:γ` (per-step discount γ, the same as
/// `--user-gamma γ`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Teacher {
    /// Noisy-rational with rationality β.
    Stochastic(f32),
    /// Deterministic sign of the utility difference.
    Oracle,
    /// Stochastic (β = 1) with answers flipped at rate ε.
    Mistake(f32),
    /// Stochastic (β = 1), skipping pairs whose returns are both at most the threshold.
    Skip(f32),
    /// Stochastic (β = 1), "about equal" below the utility-difference threshold.
    Equal(f32),
}

impl Default for Teacher {
    fn default() -> Self {
        Teacher::Stochastic(1.0)
    }
}

/// Weak-preference margin δ of the learners under [`Teacher::Equal`] (APReL's default).
pub const EQUAL_DELTA: f32 = 0.1;

impl Teacher {
    /// Parses `NAME[:param]` (see [`Teacher`]); `myopic:γ` gives the default teacher and
    /// `Some(γ)`, the user's discount.
    pub fn parse(s: &str) -> Result<(Teacher, Option<f32>), String> {
        let (name, param) = match s.split_once(':') {
            Some((n, p)) => {
                let v: f32 = p
                    .parse()
                    .map_err(|_| format!("--teacher {name}: not a number: {p}", name = n))?;
                if !v.is_finite() {
                    return Err(format!("--teacher {n}: parameter must be finite, got {p}"));
                }
                (n, Some(v))
            }
            None => (s, None),
        };
        let in_unit = |v: f32, what: &str| {
            if (0.0..=1.0).contains(&v) {
                Ok(v)
            } else {
                Err(format!("--teacher {what}: must be in [0, 1], got {v}"))
            }
        };
        let need =
            |what: &str| param.ok_or(format!("--teacher {what} needs a threshold: {what}:T"));
        Ok(match name {
            "stochastic" | "noisy" => {
                let b = param.unwrap_or(1.0);
                if !(b > 0.0 && b <= 1000.0) {
                    return Err(format!("--teacher {name}: β must be in (0, 1000], got {b}"));
                }
                (Teacher::Stochastic(b), None)
            }
            "oracle" if param.is_none() => (Teacher::Oracle, None),
            "mistake" => (Teacher::Mistake(in_unit(param.unwrap_or(0.1), name)?), None),
            "skip" => (Teacher::Skip(need(name)?), None),
            "equal" => {
                let t = need(name)?;
                if t < 0.0 {
                    return Err(format!("--teacher equal: threshold must be ≥ 0, got {t}"));
                }
                (Teacher::Equal(t), None)
            }
            "myopic" => {
                let g = param.ok_or("--teacher myopic needs a discount: myopic:G")?;
                if !(g > 0.0 && g <= 1.0) {
                    return Err(format!("--teacher myopic: γ must be in (0, 1], got {g}"));
                }
                (Teacher::default(), Some(g))
            }
            _ => {
                return Err(format!(
                    "unknown teacher '{s}' (stochastic[:β], oracle, mistake[:ε], skip:T, equal:T, myopic:G)"
                ))
            }
        })
    }

    /// The short name of the teacher with its parameter (CSV and tables).
    pub fn label(self) -> String {
        match self {
            Teacher::Stochastic(b) => format!("stochastic:{b}"),
            Teacher::Oracle => "oracle".into(),
            Teacher::Mistake(e) => format!("mistake:{e}"),
            Teacher::Skip(t) => format!("skip:{t}"),
            Teacher::Equal(t) => format!("equal:{t}"),
        }
    }

    /// The simulated user's behaviour under this teacher with myopic discount `gamma`.
    pub fn user_config(self, gamma: f32) -> UserConfig {
        let base = UserConfig {
            myopic_gamma: gamma,
            ..UserConfig::noisy(1.0)
        };
        match self {
            Teacher::Stochastic(beta) => UserConfig { beta, ..base },
            Teacher::Oracle => UserConfig {
                deterministic: true,
                ..base
            },
            Teacher::Mistake(e) => UserConfig {
                mistake_rate: e,
                ..base
            },
            Teacher::Skip(t) => UserConfig {
                skip_threshold: t,
                ..base
            },
            Teacher::Equal(t) => UserConfig {
                equal_threshold: t,
                ..base
            },
        }
    }
}

/// One method's state after one iteration.
#[derive(Clone, Copy, Debug, Default)]
pub struct Point {
    pub m: f32,
    pub align: f32,
    pub answers: usize,
    /// Queries the teacher skipped so far ("can't tell", [`Teacher::Skip`]).
    pub skipped: usize,
    pub segments: usize,
    /// Wall time of this method's part of the iteration (s): acquisition over the candidate
    /// pairs, segmentation, answers, update, goodness; the shared candidate set excluded.
    pub secs: f64,
    /// m of the grid posterior's exact target and the effective sample size of its
    /// importance sampling ([`RunConfig::exact_samples`]), where it was checked; and, for a
    /// model with several cells, that of the posterior that knows the user's γ on the same
    /// answers ([`exact::goodness`] with the cell of `UserModel::known_gamma(user_gamma)`).
    pub exact: Option<(exact::Estimate, Option<exact::Estimate>)>,
}

/// A recorded candidate trajectory.
#[derive(Clone, Debug, Default)]
pub struct Traj {
    /// Post-step ego states `[x, y, θ, v]`.
    pub states: Vec<[f32; 4]>,
    pub actions: Vec<f32>,
    pub npc: Vec<f32>,
    pub n: usize,
    pub phi_sum: [f32; FEATURES],
    pub phi_steps: Vec<f32>,
}

/// What the observer sees after each method's iteration.
pub struct Step<'a> {
    pub iteration: usize,
    pub method: Method,
    pub point: Point,
    pub a: &'a Traj,
    pub b: &'a Traj,
    pub ends: &'a [u32],
    pub chosen: Option<usize>,
    pub samples: &'a [f32],
}

/// Segmentation settings of the experiments (thesis section 5.2): speed range 1 m/s,
/// heading range 0.1 rad, curvature off, at least [`MIN_LENGTH`] steps, at most
/// [`MAX_SEGMENTS`] segments.
pub fn segment_config(mode: PairMode) -> SegmentConfig {
    let criterion = Criterion::none()
        .with(consim_core::segment::Attribute::Speed, 1.0)
        .with(consim_core::segment::Attribute::Heading, 0.1);
    SegmentConfig {
        criterion,
        min_length: MIN_LENGTH as usize,
        max_segments: Some(MAX_SEGMENTS as usize),
        mode,
    }
}

/// Expert style of one candidate from six uniforms `u` (must match consim_demo.c).
pub fn style_of(scenario: Scenario, u: &[f32; 6]) -> ExpertStyle {
    let mut s = ExpertStyle::default_for(scenario);
    s.target_speed *= 0.6 + 0.6 * u[0];
    s.time_headway = 0.4 + 2.0 * u[1];
    s.lane_change_distance = 8.0 + 40.0 * u[2];
    s.return_gap = 4.0 + 20.0 * u[3];
    s.accel_noise = 1.0 * u[4];
    s.time_margin = 0.5 + 2.5 * u[5];
    s.merge_gap = 8.0 + 16.0 * u[5];
    s
}

/// Weaving of a candidate from three uniforms: with probability 0.7 a square-wave steering
/// offset of amplitude `0.01·u7` rad and period `10 + ⌊30·u8⌋` steps (must match consim_demo.c).
pub fn weave_of(u6: f32, u7: f32, u8: f32) -> (f32, usize) {
    if u6 < 0.3 {
        (0.0, 1)
    } else {
        (0.01 * u7, 10 + (30.0 * u8) as usize)
    }
}

/// Adds the square wave `±amp` (rad) to the steering of each action: `+` while
/// `⌊(t + P/2)/P⌋` is even, so the heading swings symmetrically around the expert's.
pub fn perturb(actions: &mut [f32], n: usize, amp: f32, period: usize) {
    for t in 0..n {
        let s = if ((t + period / 2) / period) & 1 == 0 {
            amp
        } else {
            -amp
        };
        actions[2 * t] += s;
    }
}

/// Replays `t.actions` from the world's state (as `consim_world_rollout`), replacing the
/// states, NPC states and features.
fn replay(world: &World, f: &Features, t: &mut Traj) -> Result<(), String> {
    let mut w = *world;
    let n = t.n;
    t.states.clear();
    t.npc.clear();
    let mut k = 0;
    for i in 0..n {
        let u = consim_core::sim::Action::from_slice(&t.actions[2 * i..2 * i + 2])
            .map_err(|e| format!("{e:?}"))?;
        let info = w.step(&u).map_err(|e| format!("world step: {e:?}"))?;
        t.states.push(w.ego().to_array());
        t.npc.extend_from_slice(&w.npc_state().to_array());
        k += 1;
        if info.done {
            break;
        }
    }
    t.actions.truncate(2 * k);
    finish(f, t, k)
}

fn finish(f: &Features, t: &mut Traj, k: usize) -> Result<(), String> {
    t.n = k;
    t.phi_sum = f
        .sum_arrays(t.states.as_flattened(), &t.actions, &t.npc, k, 0, k)
        .map_err(|e| format!("features: {e:?}"))?;
    t.phi_steps.clear();
    for i in 0..k {
        let x = consim_core::sim::State::from_slice(&t.states[i]).map_err(|e| format!("{e:?}"))?;
        let p = consim_core::sim::State::from_slice(&t.npc[4 * i..4 * i + 4])
            .map_err(|e| format!("{e:?}"))?;
        t.phi_steps.extend_from_slice(&f.phi_unchecked(&x, &p));
    }
    Ok(())
}

fn record(world: &World, expert: &mut Expert, f: &Features, t: &mut Traj) -> Result<(), String> {
    let mut w = *world;
    let left = w.steps_left() as usize;
    t.states.clear();
    t.actions.clear();
    t.npc.clear();
    let mut k = 0;
    for _ in 0..left {
        let u = expert.act(&w);
        let info = w.step(&u).map_err(|e| format!("world step: {e:?}"))?;
        t.states.push(w.ego().to_array());
        t.actions.extend_from_slice(&u.to_array());
        t.npc.extend_from_slice(&w.npc_state().to_array());
        k += 1;
        if info.done {
            break;
        }
    }
    finish(f, t, k)
}

/// Draws the iteration's candidate set (step 1 of the module doc).
pub fn candidates(
    sc: &ScenarioConfig,
    f: &Features,
    world: &mut World,
    rng: &mut Rng,
    out: &mut [Traj],
) -> Result<(), String> {
    let world_seed = u64::from(rng.next_u32());
    for t in out.iter_mut() {
        let mut u = [0.0f32; 9];
        for v in u.iter_mut() {
            *v = rng.uniform();
        }
        let expert_seed = u64::from(rng.next_u32());
        let style = style_of(sc.scenario, &[u[0], u[1], u[2], u[3], u[4], u[5]]);
        let mut e = Expert::new(&style, expert_seed).map_err(|e| format!("expert: {e:?}"))?;
        world.reset(world_seed);
        record(world, &mut e, f, t)?;
        let (amp, period) = weave_of(u[6], u[7], u[8]);
        if amp > 0.0 {
            perturb(&mut t.actions, t.n, amp, period);
            world.reset(world_seed);
            replay(world, f, t)?;
        }
    }
    Ok(())
}

/// The user's answer on the steps `range` of pair (a, b) with difference `psi`: on `psi`
/// (eq. 5.7) if the user is not myopic or the pair has unequal lengths, else on the per-step
/// features of the range (`SimulatedUser::answer_steps`).
fn answer(
    user: &mut SimulatedUser,
    a: &Traj,
    b: &Traj,
    range: (usize, usize),
    psi: &[f32],
) -> Result<Answer, String> {
    let (s, e) = (range.0 * FEATURES, range.1 * FEATURES);
    let r = if user.config().myopic_gamma < 1.0 && a.n == b.n && s < e {
        user.answer_steps(&a.phi_steps[s..e], &b.phi_steps[s..e])
    } else {
        user.answer(psi)
    };
    r.map_err(|e| format!("answer: {e:?}"))
}

/// The learner configuration of `method` in run `cfg` on scenario `sc` (module doc).
pub fn learner_config(cfg: &RunConfig, sc: &ScenarioConfig, method: Method) -> LearnerConfig {
    let mut synthesis = query::SynthesisConfig::for_vehicle(&sc.vehicle);
    synthesis.horizon = if cfg.synth { SYNTH_HORIZON } else { 0 };
    LearnerConfig {
        method,
        acquisition: cfg.acquisition,
        selective_pair: cfg.selective_pair,
        selective_cuts: SELECTIVE_CUTS,
        segmentation: segment_config(cfg.mode),
        dt: sc.vehicle.dt,
        posterior: PosteriorConfig {
            delta: match cfg.teacher {
                Teacher::Equal(_) => EQUAL_DELTA,
                _ => 0.0,
            },
            ..PosteriorConfig::particles(FEATURES, cfg.samples, CAPACITY)
        },
        seed: cfg.seed * 4 + method as u64 + 1,
        synthesis,
        max_steps: (sc.horizon.max(SYNTH_HORIZON)) as usize,
        max_candidates: cfg.candidates,
        model: cfg.model,
        model_samples: cfg.model_samples,
        model_queries: cfg.model_queries,
    }
}

/// The open query's trajectory `k` of `l` as a [`Traj`] (NPC states of a synthesised
/// query; none for candidates, whose [`Traj`] the caller has).
fn traj_of(l: &Learner<'_>, k: usize, out: &mut Traj) -> Result<(), String> {
    let t = l.trajectory(k).ok_or("no open query")?;
    out.n = t.len();
    out.states = t.states().to_vec();
    out.actions = t.actions().to_vec();
    out.npc = l.npc().to_vec();
    out.phi_steps = t.phi().to_vec();
    let mut sum = [0.0f32; FEATURES];
    sum.copy_from_slice(&t.phi_total()[..FEATURES]);
    out.phi_sum = sum;
    Ok(())
}

fn view(t: &Traj) -> Result<TrajectoryView<'_>, String> {
    TrajectoryView::from_features(&t.states, &t.actions, &t.phi_steps, FEATURES)
        .map_err(|e| format!("trajectory: {e:?}"))
}

/// Runs the loop; calls `observe` after each method's iteration (iteration 0 = prior, with
/// empty trajectories). Returns the curves `[method][iteration]` (iteration 0 = prior).
pub fn run(cfg: &RunConfig, mut observe: impl FnMut(&Step<'_>)) -> Result<Vec<Vec<Point>>, String> {
    let sc = cfg.scenario.config();
    let f = Features::new(&sc).map_err(|e| format!("features: {e:?}"))?;
    let mut world = World::new(&sc).map_err(|e| format!("world: {e:?}"))?;
    let configs: Vec<LearnerConfig> = METHODS
        .iter()
        .map(|&m| learner_config(cfg, &sc, m))
        .collect();
    let mut arenas: Vec<(Vec<[f32; 4]>, Vec<u32>)> = configs
        .iter()
        .map(|c| {
            (
                vec![[0.0f32; 4]; c.rows_needed()],
                vec![0u32; Learner::words_for(c)],
            )
        })
        .collect();
    let mut learners = Vec::new();
    for (c, (a, w)) in configs.iter().zip(arenas.iter_mut()) {
        learners.push(Learner::new(*c, a, w).map_err(|e| format!("learner: {e:?}"))?);
    }
    let mut users = Vec::new();
    for _ in 0..3 {
        users.push(
            SimulatedUser::new(
                &W_TRUE,
                cfg.teacher.user_config(cfg.user_gamma),
                cfg.seed * 4 + 3,
            )
            .map_err(|e| format!("user: {e:?}"))?,
        );
    }
    let measure = |l: &Learner<'_>| -> Result<(f32, f32), String> {
        Ok((
            l.goodness(&W_TRUE).map_err(|e| format!("{e:?}"))?,
            l.alignment(&W_TRUE).map_err(|e| format!("{e:?}"))?,
        ))
    };
    let mut rng = Rng::stream(cfg.seed, StreamId(CAND_STREAM));
    let mut cands = vec![Traj::default(); cfg.candidates];
    let mut curves: Vec<Vec<Point>> = (0..3)
        .map(|_| Vec::with_capacity(cfg.iterations + 1))
        .collect();
    let empty = Traj::default();
    for (k, l) in learners.iter().enumerate() {
        let (m, align) = measure(l)?;
        let point = Point {
            m,
            align,
            answers: 0,
            skipped: 0,
            segments: 0,
            secs: 0.0,
            exact: None,
        };
        curves[k].push(point);
        observe(&Step {
            iteration: 0,
            method: METHODS[k],
            point,
            a: &empty,
            b: &empty,
            ends: &[],
            chosen: None,
            samples: l.posterior().samples(),
        });
    }
    let mut pair_buf = [Traj::default(), Traj::default()];
    // The exact-m check's known cell: the user's γ (s = 1), for a model with several cells.
    let known_cell = match cfg.model {
        Model::Summing | Model::KnownGamma(_) => None,
        _ => Model::known_gamma(cfg.user_gamma)
            .and_then(|m| m.cells())
            .and_then(|c| c.iter().position(|&on| on))
            .filter(|&c| cfg.model.cells().is_some_and(|on| on[c])),
    };
    for it in 1..=cfg.iterations {
        let world_seed = if cfg.synth {
            u64::from(rng.next_u32())
        } else {
            0
        };
        if !cfg.synth {
            candidates(&sc, &f, &mut world, &mut rng, &mut cands)?;
        }
        for k in 0..3 {
            let t0 = std::time::Instant::now();
            let method = METHODS[k];
            let l = &mut learners[k];
            let user = &mut users[k];
            let (a, b) = if cfg.synth {
                world.reset(world_seed);
                l.next_query_synthesized(&world, world_seed * 3 + k as u64)
                    .map_err(|e| format!("synthesis: {e:?}"))?;
                let [pa, pb] = &mut pair_buf;
                traj_of(l, 0, pa)?;
                traj_of(l, 1, pb)?;
                (&pair_buf[0], &pair_buf[1])
            } else {
                let views: Vec<TrajectoryView<'_>> =
                    cands.iter().map(view).collect::<Result<_, _>>()?;
                let (i, j) = l
                    .next_query_from_candidates(&views)
                    .map_err(|e| format!("best pair: {e:?}"))?;
                (&cands[i], &cands[j])
            };
            // The skip teacher's "can't tell" on the whole pair: no answers, no evidence.
            let skipped = user
                .skips(&a.phi_sum, &b.phi_sum)
                .map_err(|e| format!("skip: {e:?}"))?;
            let mut ans = Vec::with_capacity(l.questions());
            for q in 0..if skipped { 0 } else { l.questions() } {
                let qn = l.question(q).ok_or("question")?;
                let range = (qn.steps.start, qn.steps.end);
                ans.push(answer(user, a, b, range, qn.psi)?);
            }
            let ends = l.segment_ends().to_vec();
            let segments = l.segments();
            let chosen = match method {
                Method::Selective => l.question_segment(0),
                _ => None,
            };
            if skipped {
                l.skip().map_err(|e| format!("skip: {e:?}"))?;
            } else {
                l.answer(&ans).map_err(|e| format!("update: {e:?}"))?;
            }
            let (m, align) = measure(l)?;
            let secs = t0.elapsed().as_secs_f64();
            let exact = match (l.grid(), it % EXACT_EVERY) {
                (Some(g), 0) if cfg.exact_samples > 0 => Some(exact::goodness(
                    g,
                    &W_TRUE,
                    cfg.exact_samples,
                    cfg.seed * 4 + k as u64 + 1,
                    known_cell,
                )?),
                _ => None,
            };
            let point = Point {
                m,
                align,
                answers: l.answers() as usize,
                skipped: l.skipped() as usize,
                segments,
                secs,
                exact,
            };
            curves[k].push(point);
            observe(&Step {
                iteration: it,
                method,
                point,
                a,
                b,
                ends: &ends,
                chosen,
                samples: l.posterior().samples(),
            });
        }
    }
    Ok(curves)
}

/// First iteration (= number of queries) with m ≥ `level`, if any.
pub fn queries_to(curve: &[Point], level: f32) -> Option<usize> {
    curve.iter().position(|p| p.m >= level)
}

/// The machine-readable line of one point, shared with consim_demo.c's `--bits` mode.
pub fn bits_line(it: usize, method: Method, p: &Point) -> String {
    format!(
        "{} {} {:08x} {:08x} {}",
        it,
        method.name(),
        p.m.to_bits(),
        p.align.to_bits(),
        p.answers
    )
}

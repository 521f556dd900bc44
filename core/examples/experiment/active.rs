//! The active preference-learning loop of the thesis (chapter 6), in ONE place for Rust.
//!
//! `examples_c/consim_demo.c` runs the same loop through the C ABI with the same order of
//! operations and the same random streams; `tests/tests/experiment_c_equals_rust.rs` checks
//! that both print the same curves bit for bit. Change one, change the other.
//!
//! Per run (scenario, seed): hidden weights [`W_TRUE`], three methods each with its own
//! posterior (seed `seed·4 + method + 1`) and simulated noisy-rational user (β = 1, seed
//! `seed·4 + 3`, the same for all methods; with `RunConfig::user_gamma` < 1 the user is
//! the B-Pref *myopic* teacher: it judges per-step features with the discount γ, eq. of
//! `SimulatedUser::answer_steps`, so a long trajectory's early steps count less — the
//! temporal credit-assignment problem that segmentation addresses, thesis section 5.5). Per
//! iteration:
//! 1. candidate set: a world seed and `n_cand` expert styles drawn from
//!    `Rng::stream(seed, StreamId(40))` (9 uniforms + one `u32` expert seed per candidate; see [`weave_of`]);
//!    every candidate drives from the same start (`World::reset(world_seed)`) to the end;
//! 2. per method: the pair maximising the acquisition (information gain or volume removal)
//!    over all candidate pairs of whole-trajectory features Φ; then
//!    (a) whole: one answer on ψ = Φ_A − Φ_B;
//!    (b) every segment: segment the pair (thesis section 5.2; joint or thesis rule), one
//!    answer per segment ψ_k, one multiple-evidence update (eq. 5.12);
//!    (c) selective: the segment with the largest information (section 5.10), one answer;
//!    with synthesised queries and information gain, the selective method's pair is
//!    synthesised for segment answers: the joint information (eq. 5.12) of
//!    [`SELECTIVE_CUTS`] equal frozen segments (`SynthesisObjective::JointInformation`),
//!    then segmented by the criterion as for (b);
//! 3. goodness m (eq. 6.1) and alignment of each posterior.
//!
//! Segments with ψ_k = 0 exactly are dropped (the posterior refuses them); a pair of unequal
//! length (an episode ended early) is one segment.
#![allow(dead_code)]

use consim_core::features::{Features, FEATURES};
use consim_core::query::{self, Acquisition};
use consim_core::reward::{Answer, Posterior, PosteriorConfig, SimulatedUser, UserConfig};
use consim_core::rng::{Rng, StreamId};
use consim_core::scenario::{Scenario, ScenarioConfig};
use consim_core::segment::{
    segment_pair, segment_psi, Criterion, PairMode, SegmentConfig, Segmentation, State,
};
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
/// Segments (ffi capacity, used as the `Segmentation` const).
const SEG_CAP: usize = 256;

/// The three methods of the thesis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// (a) preference over whole trajectories.
    Whole,
    /// (b) preference over every segment.
    Every,
    /// (c) preference over the most informative segment only.
    Selective,
}
/// All methods in loop order.
pub const METHODS: [Method; 3] = [Method::Whole, Method::Every, Method::Selective];
impl Method {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Whole => "whole",
            Method::Every => "every",
            Method::Selective => "selective",
        }
    }
}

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
}

/// One method's state after one iteration.
#[derive(Clone, Copy, Debug, Default)]
pub struct Point {
    pub m: f32,
    pub align: f32,
    pub answers: usize,
    pub segments: usize,
    /// Wall time of this method's part of the iteration (s): acquisition over the candidate
    /// pairs, segmentation, answers, update, goodness; the shared candidate set excluded.
    pub secs: f64,
}

/// A recorded candidate trajectory.
#[derive(Clone, Debug, Default)]
pub struct Traj {
    pub states: Vec<f32>,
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
        t.states.extend_from_slice(&w.ego().to_array());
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
        .sum_arrays(&t.states, &t.actions, &t.npc, k, 0, k)
        .map_err(|e| format!("features: {e:?}"))?;
    t.phi_steps.clear();
    for i in 0..k {
        let x = consim_core::sim::State::from_slice(&t.states[4 * i..4 * i + 4])
            .map_err(|e| format!("{e:?}"))?;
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
        t.states.extend_from_slice(&w.ego().to_array());
        t.actions.extend_from_slice(&u.to_array());
        t.npc.extend_from_slice(&w.npc_state().to_array());
        k += 1;
        if info.done {
            break;
        }
    }
    finish(f, t, k)
}

/// The synthesis objective of `method` for acquisition `acq` (module doc, step 2).
pub fn synthesis_objective(method: Method, acq: Acquisition) -> query::SynthesisObjective {
    match (method, acq) {
        (_, Acquisition::VolumeRemoval) => query::SynthesisObjective::VolumeRemoval,
        (Method::Selective, _) => query::SynthesisObjective::JointInformation,
        _ => query::SynthesisObjective::InformationGain,
    }
}

/// Synthesises the query of one method (thesis section 5.4): from the start of
/// `world.reset(world_seed)`, `objective` maximised over the controls of both trajectories
/// by multi-start L-BFGS (library defaults: 5 control intervals, 3 starts, 300 evaluations;
/// joint information over [`SELECTIVE_CUTS`] equal segments); the pair is returned as two
/// [`Traj`] (post-step states and features).
#[allow(clippy::too_many_arguments)]
pub fn synthesised(
    world: &mut World,
    world_seed: u64,
    p: &Posterior<'_>,
    objective: query::SynthesisObjective,
    seed: u64,
    arena: &mut [f32],
    qp: &mut query::QueryPair,
    out: &mut [Traj; 2],
) -> Result<(), String> {
    world.reset(world_seed);
    let mut cfg = query::SynthesisConfig::for_vehicle(&world.config().vehicle);
    cfg.objective = objective;
    if objective == query::SynthesisObjective::JointInformation {
        cfg.segments = SELECTIVE_CUTS;
        for (i, e) in cfg.segment_ends[..SELECTIVE_CUTS as usize]
            .iter_mut()
            .enumerate()
        {
            *e = SYNTH_HORIZON * (i as u32 + 1) / SELECTIVE_CUTS;
        }
    }
    cfg.seed = seed;
    cfg.horizon = SYNTH_HORIZON;
    let mut work =
        query::SynthesisWork::new(arena).map_err(|e| format!("synthesis work: {e:?}"))?;
    query::synthesize(
        world,
        p.samples(),
        p.weights(),
        p.config().beta,
        &cfg,
        &mut work,
        qp,
    )
    .map_err(|e| format!("synthesis: {e:?}"))?;
    let h = qp.horizon;
    for (k, t) in out.iter_mut().enumerate() {
        t.n = h;
        t.states = qp.states[k].as_flattened()[4..4 * (h + 1)].to_vec();
        t.actions = qp.controls[k].as_flattened()[..2 * h].to_vec();
        t.npc = qp.npc.as_flattened()[..4 * h].to_vec();
        t.phi_steps = qp.phi[k].as_flattened()[..FEATURES * h].to_vec();
        // Φ summed in step order (as consim_demo.c does from the per-step features).
        let mut sum = [0.0f32; FEATURES];
        for row in t.phi_steps.chunks_exact(FEATURES) {
            for (o, v) in sum.iter_mut().zip(row) {
                *o += v;
            }
        }
        t.phi_sum = sum;
    }
    Ok(())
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

/// Segment features ψ_k of pair (a, b) into `psis` (K·5 floats), the segment ends, and the
/// step range `[start, end)` of each kept segment into `ranges`; zero ψ_k dropped.
/// Returns K.
#[allow(clippy::too_many_arguments)]
pub fn pair_segments(
    a: &Traj,
    b: &Traj,
    dt: f32,
    seg: &SegmentConfig,
    work: &mut [u32],
    ends: &mut Vec<u32>,
    psis: &mut Vec<f32>,
    ranges: &mut Vec<(usize, usize)>,
) -> Result<usize, String> {
    ends.clear();
    psis.clear();
    ranges.clear();
    let mut raw = vec![0.0f32; SEG_CAP * FEATURES];
    if a.n == b.n {
        let sa: Vec<State> = a
            .states
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
        let sb: Vec<State> = b
            .states
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
        let s: Segmentation<SEG_CAP> =
            segment_pair(&sa, &sb, dt, seg, work).map_err(|e| format!("segment: {e:?}"))?;
        ends.extend_from_slice(s.ends());
        segment_psi(
            ends,
            &a.phi_steps,
            &b.phi_steps,
            FEATURES,
            &mut raw[..ends.len() * FEATURES],
        )
        .map_err(|e| format!("psi: {e:?}"))?;
    } else {
        ends.push(a.n.min(b.n) as u32);
        for (r, (x, y)) in raw.iter_mut().zip(a.phi_sum.iter().zip(&b.phi_sum)) {
            *r = x - y;
        }
    }
    let mut start = 0usize;
    for k in 0..ends.len() {
        let p = &raw[k * FEATURES..(k + 1) * FEATURES];
        if p.iter().any(|v| *v != 0.0) {
            psis.extend_from_slice(p);
            ranges.push((start, ends[k] as usize));
        }
        start = ends[k] as usize;
    }
    Ok(psis.len() / FEATURES)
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

/// Runs the loop; calls `observe` after each method's iteration (iteration 0 = prior, with
/// empty trajectories). Returns the curves `[method][iteration]` (iteration 0 = prior).
pub fn run(cfg: &RunConfig, mut observe: impl FnMut(&Step<'_>)) -> Result<Vec<Vec<Point>>, String> {
    let sc = cfg.scenario.config();
    let f = Features::new(&sc).map_err(|e| format!("features: {e:?}"))?;
    let mut world = World::new(&sc).map_err(|e| format!("world: {e:?}"))?;
    let dt = sc.vehicle.dt;
    let seg = segment_config(cfg.mode);
    let mut work =
        vec![
            0u32;
            consim_core::segment::segmentation::work_len(sc.horizon as usize, MIN_LENGTH as usize)
        ];
    let pcfg = PosteriorConfig::particles(FEATURES, cfg.samples, CAPACITY);
    let mut arenas: Vec<Vec<f32>> = (0..3).map(|_| vec![0.0f32; pcfg.floats_needed()]).collect();
    let mut posts = Vec::new();
    for (k, a) in arenas.iter_mut().enumerate() {
        posts.push(
            Posterior::new(pcfg, a, cfg.seed * 4 + k as u64 + 1)
                .map_err(|e| format!("posterior: {e:?}"))?,
        );
    }
    let mut users = Vec::new();
    for _ in 0..3 {
        users.push(
            SimulatedUser::new(
                &W_TRUE,
                UserConfig {
                    myopic_gamma: cfg.user_gamma,
                    ..UserConfig::noisy(pcfg.beta)
                },
                cfg.seed * 4 + 3,
            )
            .map_err(|e| format!("user: {e:?}"))?,
        );
    }
    let mut rng = Rng::stream(cfg.seed, StreamId(CAND_STREAM));
    let mut cands = vec![Traj::default(); cfg.candidates];
    let mut feats = vec![0.0f32; cfg.candidates * FEATURES];
    let mut curves: Vec<Vec<Point>> = (0..3)
        .map(|_| Vec::with_capacity(cfg.iterations + 1))
        .collect();
    let empty = Traj::default();
    let mut answers = [0usize; 3];
    for (k, p) in posts.iter().enumerate() {
        let point = Point {
            m: p.goodness(&W_TRUE).map_err(|e| format!("{e:?}"))?,
            align: p.alignment(&W_TRUE).map_err(|e| format!("{e:?}"))?,
            answers: 0,
            segments: 0,
            secs: 0.0,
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
            samples: p.samples(),
        });
    }
    let (mut ends, mut psis, mut ranges) = (Vec::new(), Vec::new(), Vec::new());
    let mut synth_arena = vec![
        0.0f32;
        if cfg.synth {
            query::SynthesisWork::floats_needed(SYNTH_HORIZON as usize)
        } else {
            0
        }
    ];
    let mut qp = Box::new(query::QueryPair::new());
    let mut pair_buf = [Traj::default(), Traj::default()];
    for it in 1..=cfg.iterations {
        let world_seed = if cfg.synth {
            u64::from(rng.next_u32())
        } else {
            0
        };
        if !cfg.synth {
            candidates(&sc, &f, &mut world, &mut rng, &mut cands)?;
        }
        for (c, t) in feats.chunks_exact_mut(FEATURES).zip(&cands) {
            c.copy_from_slice(&t.phi_sum);
        }
        for k in 0..3 {
            let t0 = std::time::Instant::now();
            let method = METHODS[k];
            let p = &mut posts[k];
            let user = &mut users[k];
            let (d, beta) = (p.config().dim, p.config().beta);
            let (a, b) = if cfg.synth {
                let seed = world_seed * 3 + k as u64;
                synthesised(
                    &mut world,
                    world_seed,
                    p,
                    synthesis_objective(method, cfg.acquisition),
                    seed,
                    &mut synth_arena,
                    &mut qp,
                    &mut pair_buf,
                )?;
                (&pair_buf[0], &pair_buf[1])
            } else {
                let mut qrng = p.query_rng().clone();
                let pair = query::best_pair(
                    p.samples(),
                    p.weights(),
                    d,
                    &feats,
                    beta,
                    cfg.acquisition,
                    &mut qrng,
                )
                .map_err(|e| format!("best pair: {e:?}"))?;
                *p.query_rng() = qrng;
                (&cands[pair.first], &cands[pair.second])
            };
            let mut chosen = None;
            let mut segments = 1;
            match method {
                Method::Whole => {
                    let psi: Vec<f32> = a
                        .phi_sum
                        .iter()
                        .zip(&b.phi_sum)
                        .map(|(x, y)| x - y)
                        .collect();
                    ends.clear();
                    ends.push(a.n.min(b.n) as u32);
                    let ans = answer(user, a, b, (0, a.n.min(b.n)), &psi)?;
                    p.update_many(&psi, &[ans])
                        .map_err(|e| format!("update: {e:?}"))?;
                    answers[k] += 1;
                }
                Method::Every | Method::Selective => {
                    let kk = pair_segments(
                        a,
                        b,
                        dt,
                        &seg,
                        &mut work,
                        &mut ends,
                        &mut psis,
                        &mut ranges,
                    )?;
                    segments = kk;
                    if kk > 0 {
                        if method == Method::Every {
                            let mut ans = vec![Answer::PreferA; kk];
                            for ((o, psi), r) in
                                ans.iter_mut().zip(psis.chunks_exact(FEATURES)).zip(&ranges)
                            {
                                *o = answer(user, a, b, *r, psi)?;
                            }
                            p.update_many(&psis, &ans)
                                .map_err(|e| format!("update: {e:?}"))?;
                            answers[k] += kk;
                        } else {
                            let (i, _) =
                                query::best_segment(p.samples(), p.weights(), d, &psis, beta)
                                    .map_err(|e| format!("best segment: {e:?}"))?;
                            let psi = &psis[i * FEATURES..(i + 1) * FEATURES];
                            let ans = answer(user, a, b, ranges[i], psi)?;
                            p.update_many(psi, &[ans])
                                .map_err(|e| format!("update: {e:?}"))?;
                            answers[k] += 1;
                            chosen = Some(i);
                        }
                    }
                }
            }
            let point = Point {
                m: p.goodness(&W_TRUE).map_err(|e| format!("{e:?}"))?,
                align: p.alignment(&W_TRUE).map_err(|e| format!("{e:?}"))?,
                answers: answers[k],
                segments,
                secs: t0.elapsed().as_secs_f64(),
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
                samples: p.samples(),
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

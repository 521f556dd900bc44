//! Thesis chapter 4 on ConSim: Algorithm 3 (model-based imitation by probabilistic
//! trajectory matching) over several seeds, printing per iteration the imitation cost
//! eq. 4.9 of the policy's ConSim episodes against the expert distribution, the cost on the
//! model after optimisation, and the share of completed / collided episodes.
//!
//! `cargo run --release -p consim-core --example imitation -- [--scenario overtaking|merge|
//! roundabout] [--seeds 5] [--first-seed 1] [--iterations 6] [--policy-iterations 100]
//! [--particles 20] [--csv out.csv] [--figures docs/img]`
//!
//! With `--reward learned|true` (thesis section 6.2.3), the policy is optimised on minus
//! the expected reward `w·φ` of the predicted particles instead ([`RewardCost`]): `w` the
//! posterior mean after `--answers N` (20) answers of the summing user (the chapter 6
//! experiment's candidate-set learner, whole-trajectory queries, seed = the run's seed), or
//! `w_true`. The NPC's start jitter is then off, so its trajectory (per step, recorded
//! under the scripted expert from the scenario's start) is the one the cost uses. Each seed
//! ends with the true return `Σ_t w_true·φ` of the final policy and of the scripted
//! expert over the same 10 ConSim episodes. `--termination collision` (the default) ends a
//! predicted particle's return at a collision as ConSim ends the episode
//! ([`Termination::Collision`]); `--termination none` is the plain expected reward. `--reward both` runs every seed with both and,
//! with `--figures DIR`, draws figure 6.4's comparison to
//! `DIR/imitation_<scenario>_reward_returns.svg` and, with `--table FILE`, writes the
//! comparison (per seed and mean ± standard error) as a Markdown table to `FILE`; without
//! `--reward`, `--table FILE` writes the Algorithm 3 table (KL(env) first and last,
//! position error, completed / collided per seed, means ± standard errors).
//!
//! With `--figures DIR`, writes figures 4.3–4.14 ([`imitation_plot`]) for the first,
//! middle and last measurement of every seed to `DIR/imitation_<scenario>[_reward-learned|_reward-true]_seed<s>_it<i>.svg`.

use consim_core::bnn::mlp::MlpShape;
use consim_core::bnn::{Bnn, BnnConfig, BnnState, Dataset, DatasetLayout};
use consim_core::imitation::optimise::AdamConfig;
use consim_core::imitation::{
    demonstrate, expert_moments, ImitationSystem, IterationReport, LearnConfig,
};
use consim_core::rollout::tape::{Tape, TapeConfig, TapeState};
use consim_core::rollout::{InputScale, Rollout, RolloutConfig, RolloutState};
use consim_core::scenario::Scenario;
use consim_core::sim::{ExpertStyle, World};
use std::io::Write;

#[path = "experiment/active.rs"]
mod active;
mod imitation_plot;
mod road_plot;
use consim_core::features::{Features, FEATURES};
use consim_core::imitation::{learn_with, RewardCost, Termination, TrajectoryCost};
use consim_core::learn::Method;
use consim_core::rollout::Policy;
use consim_core::sim::{Action, Expert};
use imitation_plot::{policy_action, Context, Figures};

/// Which reward the policy is optimised on (`--reward`).
#[derive(Clone, Copy, PartialEq)]
enum RewardSource {
    Learned,
    True,
}

#[derive(Clone)]
struct Args {
    scenario: Scenario,
    seeds: u64,
    iterations: usize,
    policy_iterations: usize,
    particles: usize,
    csv: Option<String>,
    figures: Option<String>,
    first_seed: u64,
    reward: Option<RewardSource>,
    /// `--reward both`: every seed with the learned and with the true reward.
    both: bool,
    answers: usize,
    /// `--termination`: whether a predicted particle's return ends at a collision.
    termination: Termination,
    /// `--table FILE` (with `--reward both`): figure 6.4's comparison as a Markdown table.
    table: Option<String>,
}

fn parse() -> Args {
    let mut a = Args {
        scenario: Scenario::Overtaking,
        seeds: 5,
        iterations: 6,
        policy_iterations: 100,
        particles: 20,
        csv: None,
        figures: None,
        first_seed: 1,
        reward: None,
        both: false,
        answers: 20,
        termination: Termination::Collision,
        table: None,
    };
    let v: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < v.len() {
        let val = v.get(i + 1).cloned().unwrap_or_default();
        match v[i].as_str() {
            "--scenario" => {
                a.scenario = match val.as_str() {
                    "merge" => Scenario::Merge,
                    "roundabout" => Scenario::Roundabout,
                    _ => Scenario::Overtaking,
                }
            }
            "--seeds" => a.seeds = val.parse().unwrap_or(5),
            "--iterations" => a.iterations = val.parse().unwrap_or(6),
            "--policy-iterations" => a.policy_iterations = val.parse().unwrap_or(100),
            "--particles" => a.particles = val.parse().unwrap_or(20),
            "--csv" => a.csv = Some(val),
            "--figures" => a.figures = Some(val),
            "--table" => a.table = Some(val),
            "--first-seed" => a.first_seed = val.parse().unwrap_or(1),
            "--answers" => a.answers = val.parse().unwrap_or(20),
            "--termination" => {
                a.termination = match val.as_str() {
                    "none" => Termination::None,
                    "collision" => Termination::Collision,
                    _ => {
                        eprintln!("--termination collision|none");
                        std::process::exit(2);
                    }
                }
            }
            "--reward" => {
                a.reward = match val.as_str() {
                    "learned" => Some(RewardSource::Learned),
                    "true" => Some(RewardSource::True),
                    "both" => {
                        a.both = true;
                        Some(RewardSource::Learned)
                    }
                    _ => {
                        eprintln!("--reward learned|true|both");
                        std::process::exit(2);
                    }
                }
            }
            _ => {
                eprintln!("unknown option {}", v[i]);
                std::process::exit(2);
            }
        }
        i += 2;
    }
    a
}

/// Pooled mean and standard deviation of every expert state (the policy's input scale).
fn pooled_scale(states: &[f32], d: usize) -> (Vec<f32>, Vec<f32>) {
    let n = states.len() / d;
    let mut m = vec![0.0f64; d];
    for r in states.chunks_exact(d) {
        for i in 0..d {
            m[i] += r[i] as f64 / n as f64;
        }
    }
    let mut s = vec![0.0f64; d];
    for r in states.chunks_exact(d) {
        for i in 0..d {
            s[i] += (r[i] as f64 - m[i]).powi(2) / n as f64;
        }
    }
    (
        m.iter().map(|v| *v as f32).collect(),
        s.iter().map(|v| (v.sqrt() as f32).max(0.1)).collect(),
    )
}

/// `/learned-reward`, `/true-reward` or nothing (imitation): the run's label.
fn reward_label(m: Option<RewardSource>) -> &'static str {
    match m {
        None => "",
        Some(RewardSource::Learned) => "/learned-reward",
        Some(RewardSource::True) => "/true-reward",
    }
}

/// The configuration of a `--reward both` run in words (the returns figure's title).
fn a_words(a: &Args) -> String {
    format!(
        "{}, {} iterations × {} policy steps, K = {}, ŵ after {} answers",
        a.scenario.name(),
        a.iterations,
        a.policy_iterations,
        a.particles,
        a.answers
    )
}

/// One run of a `--reward both` table: seed, learned (else `w_true`), `w`, the final
/// policy's true return, the expert's, and the last measurement.
type TableRow = (u64, bool, [f32; FEATURES], f64, f64, IterationReport);

/// Mean and standard error.
fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, (var / n).sqrt())
}

/// The Algorithm 3 table (docs/results.md): per seed the KL(env) of the first and the last
/// iteration, their factor, the position error first → last and the last iteration's
/// completed / collided episodes; then means ± standard errors over seeds (KL as log10).
fn imitation_table(all: &[Vec<IterationReport>], a: &Args) -> String {
    let factor = |v: f32| {
        if (0.1..1000.0).contains(&v) {
            format!("{v:.2}")
        } else {
            format!("{v:.1e}")
        }
    };
    let mut s = String::from("| scenario | seed | KL(env) iteration 0 | KL(env) last | factor | position error first → last | completed / collided (last, of 10) |\n|---|---|---|---|---|---|---|\n");
    let (mut lf, mut ll, mut pf, mut pl, mut done, mut coll) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), 0, 0);
    for (i, r) in all.iter().enumerate() {
        let (Some(f), Some(l)) = (r.first(), r.last()) else {
            continue;
        };
        let failed = if r.len() < a.iterations + 1 {
            format!(" (iteration {})", r.len() - 1)
        } else {
            String::new()
        };
        s += &format!(
            "| {} | {} | {:.2e} | {:.2e}{failed} | {} | {:.1} → {:.1} m | {} / {} |\n",
            a.scenario.name(),
            a.first_seed + i as u64,
            f.kl_env,
            l.kl_env,
            factor(f.kl_env / l.kl_env),
            f.position_error,
            l.position_error,
            l.completed,
            l.collided
        );
        lf.push((f.kl_env as f64).log10());
        ll.push((l.kl_env as f64).log10());
        pf.push(f.position_error as f64);
        pl.push(l.position_error as f64);
        done += l.completed;
        coll += l.collided;
    }
    let ms = |v: &[f64], p: usize| {
        let (m, e) = mean_se(v);
        format!("{m:.p$} ± {e:.p$}")
    };
    let drop: Vec<f64> = lf.iter().zip(&ll).map(|(f, l)| f - l).collect();
    s += &format!(
        "| **mean ± s.e.** | {} seeds | log10 {} | log10 {} | log10 {} | {} → {} m | {done} / {coll} (of {}) |\n",
        lf.len(),
        ms(&lf, 2),
        ms(&ll, 2),
        ms(&drop, 2),
        ms(&pf, 1),
        ms(&pl, 1),
        10 * lf.len()
    );
    s
}

/// Figure 6.4's comparison as a Markdown table (module docs): per seed `ŵ`, its cosine with
/// `w_true`, the true return, position error and completed / collided episodes of the
/// policies from `ŵ` and from `w_true`, and the scripted expert's return; then means ±
/// standard errors and the paired difference learned − true.
fn returns_table(rows: &[TableRow], a: &Args) -> String {
    let cos = |w: &[f32; FEATURES]| {
        let (mut d, mut n1, mut n2) = (0.0f64, 0.0f64, 0.0f64);
        for (x, y) in w.iter().zip(active::W_TRUE) {
            d += (*x as f64) * y as f64;
            n1 += (*x as f64).powi(2);
            n2 += (y as f64).powi(2);
        }
        d / (n1.sqrt() * n2.sqrt())
    };
    let mut s = format!(
        "{}; termination {}:\n\n| seed | learned ŵ ({} answers) | cos(ŵ, w_true) | policy from ŵ: true return | its position error, completed / collided (of 10) | policy from w_true: true return | its position error, completed / collided | scripted expert |\n|---|---|---|---|---|---|---|---|\n",
        a_words(a),
        match a.termination {
            Termination::Collision => "at a collision",
            Termination::None => "none",
        },
        a.answers
    );
    let (mut lv, mut tv, mut ev, mut dv) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut seeds: Vec<u64> = rows.iter().map(|r| r.0).collect();
    seeds.dedup();
    for seed in seeds {
        let l = rows.iter().find(|r| r.0 == seed && r.1);
        let t = rows.iter().find(|r| r.0 == seed && !r.1);
        let (Some(l), Some(t)) = (l, t) else { continue };
        let w: Vec<String> =
            l.2.iter()
                .map(|v| format!("{v:.3}").replace('-', "−"))
                .collect();
        let num = |v: f64| format!("{v:.1}").replace('-', "−");
        s += &format!(
            "| {seed} | [{}] | {:.3} | {} | {:.1} m, {} / {} | {} | {:.1} m, {} / {} | {} |\n",
            w.join(", "),
            cos(&l.2),
            num(l.3),
            l.5.position_error,
            l.5.completed,
            l.5.collided,
            num(t.3),
            t.5.position_error,
            t.5.completed,
            t.5.collided,
            num(l.4)
        );
        lv.push(l.3);
        tv.push(t.3);
        ev.push(l.4);
        dv.push(l.3 - t.3);
    }
    let ms = |v: &[f64]| {
        let (m, e) = mean_se(v);
        format!("{m:.1} ± {e:.1}").replace('-', "−")
    };
    s += &format!(
        "| **mean ± s.e.** | | | **{}** | | **{}** | | **{}** |\n\n(paired learned − true: {}; {} seeds.)\n",
        ms(&lv),
        ms(&tv),
        ms(&ev),
        ms(&dv),
        lv.len()
    );
    s
}

/// The posterior mean after `answers` answers of the summing user (module docs).
fn learned_w(scenario: Scenario, seed: u64, answers: usize) -> [f32; FEATURES] {
    let rc = active::RunConfig {
        scenario,
        seed,
        iterations: answers,
        samples: 256,
        candidates: 16,
        acquisition: consim_core::query::Acquisition::InformationGain,
        mode: consim_core::segment::PairMode::Joint,
        synth: false,
        user_gamma: 1.0,
        selective_pair: active::SelectivePair::JointInformation,
        model: active::Model::Summing,
        model_queries: true,
        model_samples: active::GRID_SAMPLES,
        exact_samples: 0,
        teacher: active::Teacher::default(),
    };
    let mut w = [0.0f32; FEATURES];
    active::run(&rc, |s| {
        if s.method == Method::Whole && s.iteration == answers {
            let m = s.samples.len() / FEATURES;
            for row in s.samples.chunks_exact(FEATURES) {
                for (o, v) in w.iter_mut().zip(row) {
                    *o += v / m as f32;
                }
            }
        }
    })
    .expect("preference learning");
    w
}

/// The NPC's states `[x, y, θ, v]` of steps `0..=H` under the scripted expert from the
/// scenario's start (world seed 0; the caller turned the NPC jitter off).
fn npc_trajectory(cfg: &consim_core::scenario::ScenarioConfig, style: &ExpertStyle) -> Vec<f32> {
    let mut w = World::new(cfg).unwrap();
    w.reset(0);
    let mut e = Expert::new(style, 0).unwrap();
    let mut out = w.npc_state().to_array().to_vec();
    for _ in 0..cfg.horizon {
        if !w.done() {
            let u = e.act(&w);
            w.step(&u).unwrap();
        }
        out.extend(w.npc_state().to_array());
    }
    out
}

/// Mean over `episodes` ConSim episodes (world seeds `base..`) of the true return
/// `Σ_{t=1..H} w_true·φ(x_t)` (steps until the episode ends), driven by `drive`.
fn true_return(
    cfg: &consim_core::scenario::ScenarioConfig,
    episodes: u64,
    base: u64,
    mut drive: impl FnMut(&World, u64) -> Action,
) -> f64 {
    let f = Features::new(cfg).unwrap();
    let mut w = World::new(cfg).unwrap();
    let mut total = 0.0f64;
    for ep in 0..episodes {
        w.reset(base + ep);
        for _ in 0..cfg.horizon {
            if w.done() {
                break;
            }
            let u = drive(&w, base + ep);
            w.step(&u).unwrap();
            let phi = f.phi(w.ego(), &u, &w.npc_state()).unwrap();
            let r: f32 = phi.iter().zip(active::W_TRUE).map(|(p, q)| p * q).sum();
            total += r as f64;
        }
    }
    total / episodes as f64
}

/// What one seed measured: the reports and, with `--reward`, `(w, policy return, expert
/// return)`.
type SeedResult = (Vec<IterationReport>, Option<([f32; FEATURES], f64, f64)>);

fn run_seed(a: &Args, seed: u64) -> SeedResult {
    let mut cfg = a.scenario.config();
    if a.reward.is_some() {
        cfg.npc_position_jitter = 0.0;
        cfg.npc_speed_jitter = 0.0;
    }
    let (h, d, u) = (cfg.horizon as usize, cfg.observation.len(), 2usize);
    let n_demo = 20;
    let style = ExpertStyle::default_for(a.scenario);
    let mut demos = vec![0.0f32; n_demo * (h + 1) * d];
    let mut demo_actions = vec![0.0f32; n_demo * h * u];
    demonstrate(
        &cfg,
        &style,
        n_demo,
        10_000 + seed,
        &mut demos,
        Some(&mut demo_actions),
    )
    .unwrap();
    let floor = 1e-3;
    let (mut em, mut ec) = (vec![0.0; (h + 1) * d], vec![0.0; (h + 1) * d * d]);
    expert_moments(&demos, n_demo, h + 1, d, floor, &mut em, &mut ec).unwrap();
    let (sm, ss) = pooled_scale(&demos, d);

    let mut mcfg = BnnConfig::with_hidden(d, u, 64, 2);
    mcfg.batch = 100;
    mcfg.max_samples = 8;
    mcfg.learning_rate = 1e-3;
    let mut mst = BnnState::new(mcfg, seed).unwrap();
    let mut marena = vec![0.0; mcfg.floats_needed()];
    let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
    let layout = DatasetLayout {
        state_dim: d,
        action_dim: u,
        capacity: 40_000,
    };
    let mut dbuf = vec![0.0; layout.floats_needed()];
    let mut data = Dataset::new(layout, &mut dbuf).unwrap();
    let shape = MlpShape::new(d, &[32, 32], u);
    let mut rcfg = RolloutConfig::new(&mcfg, shape, a.particles, h);
    rcfg.policy_dropout = 0.0;
    let mut rst = RolloutState::new(rcfg).unwrap();
    let mut rarena = vec![0.0; rcfg.floats_needed()];
    let mut rollout = Rollout::init(&mut rst, &mut rarena, seed).unwrap();
    let tcfg = TapeConfig::new(rcfg, h);
    let mut tst = TapeState::new(tcfg).unwrap();
    let mut tarena = vec![0.0; tcfg.floats_needed()];
    let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
    let mut world = World::new(&cfg).unwrap();
    let mut params = vec![0.0; shape.param_count()];
    let lc = LearnConfig {
        iterations: a.iterations,
        random_episodes: 10,
        random_fraction: 0.5,
        train_steps: 1000,
        policy_iterations: a.policy_iterations,
        eval_episodes: 10,
        floor,
        adam: AdamConfig {
            learning_rate: 3e-3,
            ..AdamConfig::DEFAULT
        },
        seed,
    };
    let mut work = vec![0.0; ImitationSystem::work_floats(&shape, h, lc.eval_episodes)];
    let mut sys = ImitationSystem {
        world: &mut world,
        model: &mut model,
        data: &mut data,
        rollout: &mut rollout,
        tape: &mut tape,
        shape,
        params: &mut params,
        expert_means: &em,
        expert_covs: &ec,
        scale: InputScale {
            mean: &sm,
            std: &ss,
        },
        work: &mut work,
    };
    let n = a.iterations;
    let chosen = if a.figures.is_some() {
        vec![0, n / 2, n]
    } else {
        Vec::new()
    };
    let mut fig = Figures::new(n + 1, chosen);
    let features = Features::new(&cfg).unwrap();
    let npc = npc_trajectory(&cfg, &style);
    let w = a.reward.map(|r| match r {
        RewardSource::Learned => learned_w(a.scenario, seed, a.answers),
        RewardSource::True => active::W_TRUE,
    });
    let objective = w.map(|w| RewardCost::new(&features, w, &npc, h + 1, a.termination).unwrap());
    let run = match objective {
        Some(c) => learn_with(&mut sys, &lc, Some(c), &mut fig),
        None => learn_with::<TrajectoryCost>(&mut sys, &lc, None, &mut fig),
    };
    if let Err(e) = run {
        eprintln!("seed {seed}: loop stopped: {e}");
    }
    let vp = cfg.vehicle;
    let (low, high) = ([-vp.max_steer, -vp.max_accel], [vp.max_steer, vp.max_accel]);
    let returns = w.map(|w| {
        let scale = InputScale {
            mean: &sm,
            std: &ss,
        };
        let policy = Policy::new(shape, &params, &low, &high).unwrap();
        let base = 5_000_000 + 100 * seed;
        let pol = true_return(&cfg, 10, base, |world, _| {
            let u = policy_action(&policy, &scale, &world.observe().0[..d]);
            Action::new(u[0], u[1])
        });
        let mut expert: Option<(u64, Expert)> = None;
        let exp = true_return(&cfg, 10, base, |world, ep| {
            if expert.as_ref().is_none_or(|e| e.0 != ep) {
                expert = Some((ep, Expert::new(&style, ep).unwrap()));
            }
            expert.as_mut().map(|e| e.1.act(world)).unwrap()
        });
        (w, pol, exp)
    });
    if let Some(dir) = a.figures.as_ref() {
        let vp = cfg.vehicle;
        let ctx = Context {
            scenario: a.scenario,
            seed,
            config: format!(
                "{}{} demos, BNN {d}+{u}-64-64-{}, policy {d}-32-32-{u}, K = {}, {} iterations × {} policy steps, 1000 training steps",
                match a.reward {
                    None => String::new(),
                    Some(RewardSource::True) => "cost −w_true·φ; ".into(),
                    Some(RewardSource::Learned) => format!("cost −ŵ·φ, ŵ after {} answers; ", a.answers),
                },
                n_demo,
                2 * d,
                a.particles,
                a.iterations,
                a.policy_iterations
            ),
            tag: match a.reward {
                None => "",
                Some(RewardSource::True) => "_reward-true",
                Some(RewardSource::Learned) => "_reward-learned",
            },
            demos: &demos,
            demo_actions: &demo_actions,
            expert_means: &em,
            expert_covs: &ec,
            shape,
            scale: InputScale {
                mean: &sm,
                std: &ss,
            },
            low: [-vp.max_steer, -vp.max_accel],
            high: [vp.max_steer, vp.max_accel],
            h,
            d,
            dt: vp.dt,
        };
        std::fs::create_dir_all(dir).expect("figure directory");
        imitation_plot::draw(&fig, &ctx, std::path::Path::new(dir)).expect("figures");
    }
    (fig.reports, returns)
}

fn main() {
    let a = parse();
    let mut csv = a
        .csv
        .as_ref()
        .map(|p| std::fs::File::create(p).expect("csv"));
    if let Some(f) = csv.as_mut() {
        writeln!(
            f,
            "scenario,seed,iteration,kl_env,kl_model,position_error,completed,collided,transitions"
        )
        .unwrap();
    }
    println!(
        "{}: {} seeds, {} iterations, {} policy steps, K = {}",
        a.scenario.name(),
        a.seeds,
        a.iterations,
        a.policy_iterations,
        a.particles
    );
    let mut all = Vec::new();
    let modes = if a.both {
        vec![Some(RewardSource::Learned), Some(RewardSource::True)]
    } else {
        vec![a.reward]
    };
    let mut returns_all = Vec::new();
    let mut table_rows = Vec::new();
    for seed in a.first_seed..a.first_seed + a.seeds {
        for mode in &modes {
            let am = Args {
                reward: *mode,
                ..a.clone()
            };
            let t = std::time::Instant::now();
            let (r, returns) = run_seed(&am, seed);
            if let Some((w, pol, exp)) = returns {
                println!(
                "seed {seed}: {} w = {w:.3?}; true return of the final policy {pol:.2}, of the scripted expert {exp:.2} (mean of 10 episodes)",
                reward_label(*mode)
            );
                returns_all.push((seed, *mode == Some(RewardSource::Learned), pol, exp));
                if let Some(last) = r.last() {
                    table_rows.push((
                        seed,
                        *mode == Some(RewardSource::Learned),
                        w,
                        pol,
                        exp,
                        *last,
                    ));
                }
            }
            for (i, x) in r.iter().enumerate() {
                println!(
                "seed {seed} it {i}: KL(env) {:12.1}  KL(model) {:10.1}  mean position error {:6.2} m  completed {:2}/10  collided {:2}/10  data {}{}",
                x.kl_env, x.kl_model, x.position_error, x.completed, x.collided, x.transitions,
                if x.optimisation_failed { "  (optimisation failed, policy kept)" } else { "" }
            );
                if let Some(f) = csv.as_mut() {
                    writeln!(
                        f,
                        "{}{},{seed},{i},{},{},{},{},{},{}",
                        a.scenario.name(),
                        reward_label(*mode),
                        x.kl_env,
                        x.kl_model,
                        x.position_error,
                        x.completed,
                        x.collided,
                        x.transitions
                    )
                    .unwrap();
                }
            }
            println!("seed {seed}: {:.1} s", t.elapsed().as_secs_f64());
            all.push(r);
        }
    }
    if let (true, Some(dir)) = (a.both, a.figures.as_ref()) {
        let file = std::path::Path::new(dir).join(format!(
            "imitation_{}_reward_returns.svg",
            a.scenario.name()
        ));
        imitation_plot::draw_returns(&returns_all, &a_words(&a), &file).expect("returns figure");
    }
    if let Some(path) = a.table.as_ref() {
        let table = if a.both {
            returns_table(&table_rows, &a)
        } else {
            imitation_table(&all, &a)
        };
        std::fs::write(path, table).expect("table");
    }
    let first: Vec<f64> = all.iter().map(|r| r[0].kl_env as f64).collect();
    let last: Vec<f64> = all.iter().map(|r| r[r.len() - 1].kl_env as f64).collect();
    let best: Vec<f64> = all
        .iter()
        .map(|r| {
            r.iter()
                .map(|x| x.kl_env as f64)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let pe_first: Vec<f64> = all.iter().map(|r| r[0].position_error as f64).collect();
    let pe_last: Vec<f64> = all
        .iter()
        .map(|r| r[r.len() - 1].position_error as f64)
        .collect();
    let done: u32 = all.iter().map(|r| r[r.len() - 1].completed).sum();
    let coll: u32 = all.iter().map(|r| r[r.len() - 1].collided).sum();
    let median = |v: &[f64]| {
        let mut s = v.to_vec();
        s.sort_by(|a, b| a.partial_cmp(b).unwrap());
        s[s.len() / 2]
    };
    println!(
        "median KL(env) first {:.1}, last {:.1}, best {:.1}; median position error first {:.2} m, last {:.2} m; final policy: {} of {} episodes completed, {} collided",
        median(&first),
        median(&last),
        median(&best),
        median(&pe_first),
        median(&pe_last),
        done,
        10 * all.len(),
        coll
    );
}

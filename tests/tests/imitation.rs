//! The imitation loop of thesis Algorithm 3 on ConSim (issue 16): deterministic from one
//! seed, bad input rejected before anything runs.

use consim_core::bnn::mlp::MlpShape;
use consim_core::bnn::{Bnn, BnnConfig, BnnState, Dataset, DatasetLayout};
use consim_core::imitation::optimise::AdamConfig;
use consim_core::imitation::{
    demonstrate, expert_moments, learn, CostWeights, ImitationSystem, IterationReport, LearnConfig,
    ReportSink, TrajectoryCost,
};
use consim_core::rollout::tape::{Tape, TapeConfig, TapeState};
use consim_core::rollout::{InputScale, Rollout, RolloutConfig, RolloutState};
use consim_core::scenario::Scenario;
use consim_core::sim::{ExpertStyle, World};
use consim_core::Error;

const H: usize = 30;

fn run(seed: u64, reports_len: usize) -> (Result<(), Error>, Vec<IterationReport>, Vec<f32>) {
    let mut reports = vec![IterationReport::default(); reports_len];
    let (r, params, _) = run_into(seed, &mut reports[..]);
    (r, reports, params)
}

/// Expert means and covariances.
type Moments = (Vec<f32>, Vec<f32>);

/// The loop into any sink; also returns the expert moments.
fn run_into(
    seed: u64,
    sink: &mut (impl ReportSink + ?Sized),
) -> (Result<(), Error>, Vec<f32>, Moments) {
    let mut cfg = Scenario::Overtaking.config();
    cfg.horizon = H as u32;
    let (d, u) = (5usize, 2usize);
    let style = ExpertStyle::default_for(Scenario::Overtaking);
    let n = 6;
    let mut demos = vec![0.0f32; n * (H + 1) * d];
    demonstrate(&cfg, &style, n, 77, &mut demos, None).unwrap();
    let (mut em, mut ec) = (vec![0.0; (H + 1) * d], vec![0.0; (H + 1) * d * d]);
    expert_moments(&demos, n, H + 1, d, 1e-3, &mut em, &mut ec).unwrap();
    let mut mcfg = BnnConfig::with_hidden(d, u, 16, 2);
    mcfg.batch = 32;
    mcfg.max_samples = 4;
    let mut mst = BnnState::new(mcfg, seed).unwrap();
    let mut marena = vec![0.0; mcfg.floats_needed()];
    let mut model = Bnn::init(&mut mst, &mut marena).unwrap();
    let layout = DatasetLayout {
        state_dim: d,
        action_dim: u,
        capacity: 2000,
    };
    let mut dbuf = vec![0.0; layout.floats_needed()];
    let mut data = Dataset::new(layout, &mut dbuf).unwrap();
    let shape = MlpShape::new(d, &[8, 8], u);
    let rcfg = RolloutConfig::new(&mcfg, shape, 8, H);
    let mut rst = RolloutState::new(rcfg).unwrap();
    let mut rarena = vec![0.0; rcfg.floats_needed()];
    let mut rollout = Rollout::init(&mut rst, &mut rarena, seed).unwrap();
    let tcfg = TapeConfig::new(rcfg, 7);
    let mut tst = TapeState::new(tcfg).unwrap();
    let mut tarena = vec![0.0; tcfg.floats_needed()];
    let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
    let mut world = World::new(&cfg).unwrap();
    let mut params = vec![0.0; shape.param_count()];
    let lc = LearnConfig {
        iterations: 2,
        random_episodes: 2,
        random_fraction: 0.5,
        train_steps: 20,
        policy_iterations: 5,
        eval_episodes: 3,
        floor: 1e-3,
        adam: AdamConfig::DEFAULT,
        seed,
    };
    let mut work = vec![0.0; ImitationSystem::work_floats(&shape, H, 3)];
    let (sm, ss) = (
        [50.0f32, 2.0, 0.0, 12.0, 0.0],
        [50.0f32, 2.0, 0.1, 2.0, 1.0],
    );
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
    let r = learn(&mut sys, &lc, sink);
    (r, params, (em, ec))
}

/// Keeps every report and what the figure hooks see.
#[derive(Default)]
struct Recorder {
    reports: Vec<IterationReport>,
    measured: Vec<(usize, Vec<f32>, Vec<f32>)>,
    predicted: Vec<(usize, Vec<f32>, Vec<f32>)>,
}

impl ReportSink for Recorder {
    fn capacity(&self) -> usize {
        self.reports.len()
    }
    fn record(&mut self, i: usize, report: IterationReport) {
        self.reports[i] = report;
    }
    fn measured(&mut self, i: usize, params: &[f32], episodes: &[f32]) {
        self.measured.push((i, params.to_vec(), episodes.to_vec()));
    }
    fn predicted(&mut self, i: usize, means: &[f32], covs: &[f32]) {
        self.predicted.push((i, means.to_vec(), covs.to_vec()));
    }
}

#[test]
fn the_figure_hooks_see_what_the_reports_measure() {
    let mut rec = Recorder {
        reports: vec![IterationReport::default(); 3],
        ..Default::default()
    };
    let (r, params, (em, ec)) = run_into(3, &mut rec);
    r.unwrap();
    let d = 5;
    let cost = TrajectoryCost::new(&em, &ec, H + 1, d, CostWeights::default()).unwrap();
    let mut work = vec![0.0; TrajectoryCost::work_floats(d)];
    assert_eq!(rec.measured.len(), 3);
    for (i, p, eps) in &rec.measured {
        // The episodes' eq. 4.7 moments give back the reported KL(env), bit for bit.
        let (mut m, mut c) = (vec![0.0; (H + 1) * d], vec![0.0; (H + 1) * d * d]);
        expert_moments(eps, 3, H + 1, d, 1e-3, &mut m, &mut c).unwrap();
        let kl = cost.evaluate(&m, &c, None, &mut work).unwrap();
        assert_eq!(kl.to_bits(), rec.reports[*i].kl_env.to_bits(), "it {i}");
        if *i == 2 {
            assert_eq!(p, &params, "the last measurement is of the final policy");
        }
    }
    assert_ne!(rec.measured[0].1, rec.measured[1].1);
    // The predicted moments give back the reported KL(model).
    assert!(!rec.predicted.is_empty());
    for (i, m, c) in &rec.predicted {
        let kl = cost.evaluate(m, c, None, &mut work).unwrap();
        assert_eq!(kl.to_bits(), rec.reports[*i].kl_model.to_bits(), "it {i}");
    }
}

#[test]
fn the_loop_is_deterministic_from_one_seed_and_counts_its_transitions() {
    let (r1, a, pa) = run(3, 3);
    r1.unwrap();
    let (r2, b, pb) = run(3, 3);
    r2.unwrap();
    assert_eq!(a, b);
    assert_eq!(
        pa.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        pb.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let (_, c, pc) = run(4, 3);
    assert_ne!(pa, pc);
    assert_ne!(a[0].kl_env, c[0].kl_env);
    // Two random episodes, then three measured episodes per report, H steps each (no
    // episode ends early unless it collides).
    for (i, r) in a.iter().enumerate() {
        assert!(r.transitions as usize <= (2 + 3 * (i + 1)) * H);
        assert!(r.kl_env.is_finite() && r.kl_env >= 0.0);
        assert!(r.completed + r.collided <= 3);
    }
    assert!(a[0].kl_model.is_finite() && a[0].kl_model > 0.0);
    assert_eq!(a[2].kl_model, 0.0);
}

#[test]
fn wrong_report_count_is_rejected_before_anything_runs() {
    let (r, reps, params) = run(3, 2);
    assert_eq!(r, Err(Error::DimensionMismatch));
    assert!(reps.iter().all(|x| *x == IterationReport::default()));
    assert!(params.iter().all(|v| *v == 0.0));
}

/// Section 6.2.3's cost through the whole rollout: the BPTT gradient of
/// `−Σ_t E[S_t w·φ(x_t)]` equals central finite differences of the cost (an untrained BNN
/// on overtaking, H = 10, K = 8, policy 5-6-2; every tenth parameter), with `S_t = 1` and
/// with the collision termination `S_t = Π_{s<t}(1 − φ_col)` beside a close NPC.
#[test]
fn reward_cost_gradient_through_the_rollout_matches_finite_differences() {
    use consim_core::features::Features;
    use consim_core::imitation::Termination;
    let h = 10;
    let mut cfg = Scenario::Overtaking.config();
    cfg.horizon = h as u32;
    let features = Features::new(&cfg).unwrap();
    // The NPC a car length ahead, slower: the collision hazard matters.
    let mut npc = Vec::new();
    for t in 0..=h {
        npc.extend([6.0 + 0.8 * t as f32, 0.5, 0.0, 8.0]);
    }
    for termination in [Termination::None, Termination::Collision] {
        reward_gradient_case(&features, &npc, termination, h);
    }
}

fn reward_gradient_case(
    features: &consim_core::features::Features,
    npc: &[f32],
    termination: consim_core::imitation::Termination,
    h: usize,
) {
    use consim_core::imitation::{PolicyOptimiser, RewardCost};
    use consim_core::rng::{Rng, StreamId};
    let (d, u) = (5usize, 2usize);
    let mut mcfg = BnnConfig::with_hidden(d, u, 16, 2);
    mcfg.max_samples = 4;
    let mut mst = BnnState::new(mcfg, 5).unwrap();
    let mut marena = vec![0.0; mcfg.floats_needed()];
    let model = Bnn::init(&mut mst, &mut marena).unwrap();
    let shape = MlpShape::new(d, &[6], u);
    let mut rcfg = RolloutConfig::new(&mcfg, shape, 8, h);
    rcfg.policy_dropout = 0.0;
    let mut rst = RolloutState::new(rcfg).unwrap();
    let mut rarena = vec![0.0; rcfg.floats_needed()];
    let mut rollout = Rollout::init(&mut rst, &mut rarena, 6).unwrap();
    let tcfg = TapeConfig::new(rcfg, h);
    let mut tst = TapeState::new(tcfg).unwrap();
    let mut tarena = vec![0.0; tcfg.floats_needed()];
    let mut tape = Tape::attach(&mut tst, &mut tarena).unwrap();
    let cost = RewardCost::new(
        features,
        [-0.4, 0.6, -0.65, 0.15, -0.15],
        npc,
        h + 1,
        termination,
    )
    .unwrap();
    let (em, ec) = (vec![0.0; (h + 1) * d], vec![1.0; (h + 1) * d * d]);
    let kl = TrajectoryCost::new(&em, &ec, h + 1, d, CostWeights::default()).unwrap();
    let (low, high) = ([-0.8f32, -5.0], [0.8f32, 5.0]);
    let (x0, mut x0c) = ([0.0f32, 0.0, 0.0, 12.0, 0.0], [0.0f32; 25]);
    for (i, v) in [0.5f32, 0.2, 0.01, 0.3, 0.01].iter().enumerate() {
        x0c[i * 6] = *v;
    }
    let (sm, ss) = (
        [50.0f32, 2.0, 0.0, 12.0, 0.0],
        [50.0f32, 2.0, 0.1, 2.0, 1.0],
    );
    let opt = PolicyOptimiser {
        model: &model,
        shape,
        low: &low,
        high: &high,
        scale: InputScale {
            mean: &sm,
            std: &ss,
        },
        x0_mean: &x0,
        x0_cov: &x0c,
        cost: kl,
    }
    .with_cost(cost);
    let p = shape.param_count();
    let mut params = vec![0.0f32; p];
    consim_core::bnn::mlp::init_params(
        &shape,
        &mut Rng::stream(7, StreamId::IMITATION),
        &mut params,
    )
    .unwrap();
    let mut grad = vec![0.0f32; p];
    let mut work = vec![0.0; consim_core::imitation::PolicyOptimiser::work_floats(p, d, h)];
    let j = opt
        .gradient(&mut rollout, &mut tape, &params, &mut grad, &mut work)
        .unwrap();
    assert!(j.is_finite() && j != 0.0);
    let mut checked = 0;
    let scale = grad.iter().fold(0.0f64, |m, g| m.max(g.abs() as f64));
    for i in (0..p).step_by(10) {
        // Central differences at steps 2e and e, Richardson-extrapolated (the O(e²) error
        // cancels; the hazard beside the NPC makes the cost strongly curved).
        let mut central = |e: f32| {
            let mut q = params.clone();
            q[i] += e;
            let jp = opt.cost_of(&mut rollout, &mut tape, &q, &mut work).unwrap() as f64;
            q[i] -= 2.0 * e;
            let jm = opt.cost_of(&mut rollout, &mut tape, &q, &mut work).unwrap() as f64;
            (jp - jm) / (2.0 * e as f64)
        };
        let (wide, narrow) = (central(1e-2), central(5e-3));
        let fd = (4.0 * narrow - wide) / 3.0;
        let g = grad[i] as f64;
        // f32 rounding of J limits the differences: an absolute floor of 1e-3 of the
        // largest gradient component.
        assert!(
            (fd - g).abs() <= 0.05 * g.abs().max(fd.abs()) + 1e-3 * scale,
            "{termination:?} param {i}: BPTT {g} vs FD {fd} (steps 1e-2: {wide}, 5e-3: {narrow})"
        );
        checked += 1;
    }
    assert!(checked >= 5);
    assert!(grad.iter().any(|g| *g != 0.0));
}

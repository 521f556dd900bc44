//! The experiment runner's teacher zoo (`--teacher NAME[:param]`, `active::Teacher`; B-Pref's
//! scripted teachers): the names parse to their definitions, bad ones are refused, and in the
//! loop the skip teacher's "can't tell" answers are recorded and carry no evidence — a
//! threshold above every return skips every query (no answers, every posterior keeps its
//! prior m bit for bit, the skip count is the iteration), one below every return never skips
//! (the default teacher's curves, bit for bit); a mistake rate of 0 is the default teacher;
//! the oracle gives other curves.
#[path = "../../core/examples/experiment/active.rs"]
mod active;

use active::Teacher;
use consim_core::query::Acquisition;
use consim_core::reward::UserConfig;
use consim_core::scenario::Scenario;
use consim_core::segment::PairMode;

fn config(teacher: Teacher) -> active::RunConfig {
    active::RunConfig {
        scenario: Scenario::Overtaking,
        seed: 3,
        iterations: 4,
        samples: 64,
        candidates: 4,
        acquisition: Acquisition::InformationGain,
        mode: PairMode::Joint,
        synth: false,
        user_gamma: 1.0,
        selective_pair: active::SelectivePair::JointInformation,
        model: active::Model::Summing,
        model_queries: true,
        model_samples: active::GRID_SAMPLES,
        exact_samples: 0,
        teacher,
    }
}

fn bits(curves: &[Vec<active::Point>]) -> Vec<(u32, u32, usize, usize)> {
    curves
        .iter()
        .flatten()
        .map(|p| (p.m.to_bits(), p.align.to_bits(), p.answers, p.skipped))
        .collect()
}

#[test]
fn teacher_names_parse_to_their_definitions() {
    let noisy = UserConfig::noisy(1.0);
    let cases: [(&str, Teacher, Option<f32>, UserConfig); 7] = [
        ("stochastic", Teacher::Stochastic(1.0), None, noisy),
        (
            "stochastic:2.5",
            Teacher::Stochastic(2.5),
            None,
            UserConfig { beta: 2.5, ..noisy },
        ),
        (
            "oracle",
            Teacher::Oracle,
            None,
            UserConfig {
                deterministic: true,
                ..noisy
            },
        ),
        (
            "mistake",
            Teacher::Mistake(0.1),
            None,
            UserConfig {
                mistake_rate: 0.1,
                ..noisy
            },
        ),
        (
            "skip:-2",
            Teacher::Skip(-2.0),
            None,
            UserConfig {
                skip_threshold: -2.0,
                ..noisy
            },
        ),
        (
            "equal:0.3",
            Teacher::Equal(0.3),
            None,
            UserConfig {
                equal_threshold: 0.3,
                ..noisy
            },
        ),
        ("myopic:0.9", Teacher::Stochastic(1.0), Some(0.9), noisy),
    ];
    for (s, t, g, u) in cases {
        assert_eq!(Teacher::parse(s), Ok((t, g)), "{s}");
        assert_eq!(t.user_config(1.0), u, "{s}");
        assert!(t.user_config(1.0).validate().is_ok());
    }
    for bad in [
        "skip",
        "equal",
        "equal:-1",
        "mistake:1.5",
        "stochastic:0",
        "myopic:0",
        "myopic",
        "oracle:3",
        "skip:nan",
        "skip:inf",
        "teacher",
    ] {
        assert!(Teacher::parse(bad).is_err(), "{bad} accepted");
    }
    // The equal teacher's learners use the weak model (their "about equal" is evidence).
    let sc = Scenario::Overtaking.config();
    let c = active::learner_config(&config(Teacher::Equal(0.3)), &sc, active::METHODS[0]);
    assert_eq!(c.posterior.delta, active::EQUAL_DELTA);
    let c = active::learner_config(&config(Teacher::default()), &sc, active::METHODS[0]);
    assert_eq!(c.posterior.delta, 0.0);
}

#[test]
fn skipped_queries_are_recorded_and_carry_no_evidence() {
    let run = |t| active::run(&config(t), |_| {}).expect("loop runs");
    let base = run(Teacher::default());
    let all = run(Teacher::Skip(1.0e9));
    for c in &all {
        for (it, p) in c.iter().enumerate() {
            assert_eq!(p.answers, 0, "a skipped query added evidence");
            assert_eq!(p.skipped, it, "skips not recorded");
            assert_eq!(p.m.to_bits(), c[0].m.to_bits(), "the posterior moved");
        }
    }
    // Returns of these trajectories are far above −10⁹: never skipped, the default's bits.
    assert_eq!(bits(&run(Teacher::Skip(-1.0e9))), bits(&base));
    assert_eq!(bits(&run(Teacher::Mistake(0.0))), bits(&base));
    assert!(base.iter().flatten().any(|p| p.answers > 0));
    assert_ne!(bits(&run(Teacher::Oracle)), bits(&base));
}

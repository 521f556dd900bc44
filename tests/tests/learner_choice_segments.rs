//! Segmented K-way questions (issue 20; `Learner::choice_segment`): three options of 30
//! steps cut at common steps, the segment of largest best-of-3 information asked, and its
//! answer, in 2-D against an exact grid posterior (f64, Plackett–Luce likelihood): every
//! common segment satisfies the criterion on all three options (brute force), the chosen
//! segment is the grid posterior's most informative one and its reported information the
//! grid's, and the posterior after the answer is the grid posterior with that answer.

#![allow(clippy::needless_range_loop)]

mod reward_common;
use consim_core::features::TrajectoryView;
use consim_core::learn::{Learner, LearnerConfig, Method};
use consim_core::query::ChoiceKind;
use consim_core::reward::PosteriorConfig;
use consim_core::rng::{Rng, StreamId};
use consim_core::segment::{Attribute, Criterion, PairMode, SegmentConfig};
use reward_common::*;

const D: usize = 2;
const N: usize = 30;
const EPS: f32 = 0.1;

type Traj = (Vec<[f32; 4]>, Vec<f32>, Vec<f32>);

/// A 30-step trajectory at 10 m/s whose heading is `turn` rad on the steps `turning`, with
/// per-step features drawn from `r`.
fn option(turning: std::ops::Range<usize>, turn: f32, r: &mut Rng) -> Traj {
    let mut t = (vec![], vec![0.0f32; 2 * N], vec![]);
    for s in 0..N {
        let h = if turning.contains(&s) { turn } else { 0.0 };
        t.0.push([s as f32, 0.0, h, 10.0]);
        t.2.extend([r.uniform_in(-0.4, 0.4), r.uniform_in(-0.4, 0.4)]);
    }
    t
}

fn view(t: &Traj) -> TrajectoryView<'_> {
    TrajectoryView::from_features(&t.0, &t.1, &t.2, D).unwrap()
}

/// Steps `r` of `t`.
fn part(t: &Traj, r: std::ops::Range<usize>) -> Traj {
    (
        t.0[r.clone()].to_vec(),
        t.1[2 * r.start..2 * r.end].to_vec(),
        t.2[D * r.start..D * r.end].to_vec(),
    )
}

#[test]
fn three_option_segment_question_matches_the_grid_posterior_2d() {
    let w_true = [0.6f32, -0.8];
    let seg = SegmentConfig {
        criterion: Criterion::none().with(Attribute::Heading, EPS),
        min_length: 3,
        max_segments: Some(8),
        mode: PairMode::Joint,
    };
    let mut cfg = LearnerConfig::experiment(Method::Selective, seg, 0.1, D);
    cfg.posterior = PosteriorConfig::particles(D, 4000, 64);
    cfg.synthesis.horizon = 0;
    cfg.max_steps = N;
    cfg.seed = 3;
    let mut rows = vec![[0.0f32; 4]; cfg.rows_needed()];
    let mut words = vec![0u32; Learner::words_for(&cfg)];
    let mut l = Learner::new(cfg, &mut rows, &mut words).unwrap();
    // Eight best-of-3 answers of a Plackett–Luce user about one-step options first.
    let mut ev = k_way_evidence(&w_true, 3, 8, false, 1.0, 11);
    let one = [[0.0f32, 0.0, 0.0, 1.0]];
    for (f, order, _) in &ev {
        let v: Vec<TrajectoryView<'_>> = f
            .chunks(D)
            .map(|p| TrajectoryView::from_features(&one, &[0.0, 0.0], p, D).unwrap())
            .collect();
        l.answer_choice(&v, order).unwrap();
    }
    let mut r = Rng::stream(12, StreamId(70));
    let opts = [
        option(6..14, 0.3, &mut r),
        option(18..26, -0.3, &mut r),
        option(0..0, 0.0, &mut r),
    ];
    let views: Vec<TrajectoryView<'_>> = opts.iter().map(view).collect();
    let mut work = vec![0u32; consim_core::segment::work_len(N, 3)];
    let mut ends = [0u32; 64];
    let s = l.choice_segment(&views, &mut work, &mut ends).unwrap();
    let ends = &ends[..s.segments];
    println!(
        "ends {ends:?}, chosen {} ({:?}), information {}",
        s.chosen, s.steps, s.information
    );
    // The cuts of both turns (pairs (0, 1) and (0, 2)): 6, 14, 18, 26.
    assert_eq!(ends, &[6, 14, 18, 26, 30]);
    // Brute force: every segment keeps the heading range within ε on every option.
    let mut start = 0;
    for &e in ends {
        for o in &opts {
            let h: Vec<f32> = o.0[start..e as usize].iter().map(|x| x[2]).collect();
            let range = h.iter().cloned().fold(f32::MIN, f32::max)
                - h.iter().cloned().fold(f32::MAX, f32::min);
            assert!(range <= EPS, "segment {start}..{e}: range {range}");
        }
        start = e as usize;
    }
    // The grid posterior of the eight answers: the best-of-3 information of each segment.
    let (pts, probs) = grid(D, 300, &ev);
    let gp: Vec<f32> = pts.iter().map(|&v| v as f32).collect();
    let gw: Vec<f32> = probs.iter().map(|&p| p as f32).collect();
    let totals = |r: std::ops::Range<usize>| -> Vec<f32> {
        opts.iter()
            .flat_map(|o| {
                let mut t = [0.0f32; D];
                for s in r.clone() {
                    for j in 0..D {
                        t[j] += o.2[s * D + j];
                    }
                }
                t
            })
            .collect()
    };
    let mut infos = vec![];
    let mut start = 0;
    for &e in ends {
        infos.push(info64(
            &gp,
            &gw,
            D,
            &totals(start..e as usize),
            ChoiceKind::BestOf,
            1.0,
        ));
        start = e as usize;
    }
    println!("grid information per segment {infos:?}");
    let best = infos.iter().cloned().fold(f64::MIN, f64::max);
    assert!(
        infos[s.chosen] >= best - 0.002,
        "{infos:?} chosen {}",
        s.chosen
    );
    assert!((s.information as f64 - infos[s.chosen]).abs() < 0.002);
    // The answer about the asked segment (the user's best option by w_true): the posterior
    // is the grid posterior with it.
    let f = totals(s.steps.clone());
    let score = |c: usize| f[c * D] * w_true[0] + f[c * D + 1] * w_true[1];
    let c = (0..3)
        .max_by(|&a, &b| score(a).total_cmp(&score(b)))
        .unwrap();
    let parts: Vec<Traj> = opts.iter().map(|o| part(o, s.steps.clone())).collect();
    let pv: Vec<TrajectoryView<'_>> = parts.iter().map(view).collect();
    l.answer_choice(&pv, &[c]).unwrap();
    ev.push((f, vec![c], 1.0));
    let (pts, probs) = grid(D, 300, &ev);
    let mut gm = [0.0f64; D];
    let mut g2 = [0.0f64; D];
    for (p, w) in probs.iter().zip(pts.chunks(D)) {
        for j in 0..D {
            gm[j] += p * w[j];
            g2[j] += p * w[j] * w[j];
        }
    }
    let mut mean = [0.0f32; D];
    l.mean(&mut mean).unwrap();
    for j in 0..D {
        let sd = (g2[j] - gm[j] * gm[j]).sqrt();
        let err = (mean[j] as f64 - gm[j]).abs() / sd;
        println!("mean {j}: {} vs grid {} (sd {sd:.3})", mean[j], gm[j]);
        assert!(err < 0.15, "mean {j}: {err} sd");
    }
}

//! How often the thesis' segmentation rule (§5.7: take the cuts of the trajectory with more
//! segments and apply them to both) produces a segment that breaks the criterion on the other
//! trajectory, compared with the joint greedy segmentation (always valid, minimum count) and
//! with the union of both trajectories' cuts (valid, MoveTK-style conjunction).
//!
//! Random pairs: speed and heading random walks integrated with simple kinematics
//! (dt = 0.1 s), speed criterion ε = 1 m/s (the research note's setting: n = 5–25, step
//! σ = 0.5), then longer trajectories and a heading criterion.
//!
//! Run: `cargo run -p consim-core --example thesis_rule_violations`.

use consim_core::rng::{Rng, StreamId};
use consim_core::segment::{
    count_invalid, segment, segment_pair, Attribute, Criterion, PairMode, SegmentConfig,
    Segmentation, State,
};

const DT: f32 = 0.1;
const CAP: usize = 256;

fn trajectory(rng: &mut Rng, n: usize, dv: f32, dh: f32) -> Vec<State> {
    let (mut x, mut y) = (0.0f32, 0.0f32);
    let mut v = rng.uniform_in(5.0, 25.0);
    let mut h = rng.uniform_in(-core::f32::consts::PI, core::f32::consts::PI);
    (0..n)
        .map(|_| {
            let s = [x, y, h, v];
            v += dv * rng.normal();
            h += dh * rng.normal();
            x += v * DT * libm::cosf(h);
            y += v * DT * libm::sinf(h);
            s
        })
        .collect()
}

fn run(label: &str, n_lo: usize, n_hi: usize, dv: f32, dh: f32, c: Criterion, trials: usize) {
    let mut rng = Rng::stream(2024, StreamId::USER_DEFINED);
    let (mut broken, mut broken_segments, mut thesis_segments) = (0usize, 0usize, 0usize);
    let (mut joint_more, mut union_more, mut joint_total) = (0usize, 0usize, 0usize);
    let joint = SegmentConfig::new(c);
    let thesis = SegmentConfig {
        mode: PairMode::ThesisRule,
        ..joint
    };
    for _ in 0..trials {
        let n = n_lo + rng.below((n_hi - n_lo + 1) as u32) as usize;
        let a = trajectory(&mut rng, n, dv, dh);
        let b = trajectory(&mut rng, n, dv, dh);
        let t: Segmentation<CAP> = segment_pair(&a, &b, DT, &thesis, &mut []).expect("thesis");
        let j: Segmentation<CAP> = segment_pair(&a, &b, DT, &joint, &mut []).expect("joint");
        let sa: Segmentation<CAP> = segment(&a, DT, &joint, &mut []).expect("A");
        let sb: Segmentation<CAP> = segment(&b, DT, &joint, &mut []).expect("B");
        let bad = count_invalid(&a, DT, &c, t.ends()).expect("A")
            + count_invalid(&b, DT, &c, t.ends()).expect("B");
        broken += usize::from(bad > 0);
        broken_segments += bad;
        thesis_segments += t.len();
        joint_total += j.len();
        joint_more += usize::from(j.len() > t.len());
        let mut union: Vec<u32> = sa.cuts().iter().chain(sb.cuts()).copied().collect();
        union.sort_unstable();
        union.dedup();
        union_more += usize::from(union.len() + 1 > j.len());
    }
    let pct = |k: usize| 100.0 * k as f64 / trials as f64;
    println!("{label}");
    println!(
        "  thesis rule breaks the criterion on the other trajectory: {broken}/{trials} pairs ({:.1}%), {broken_segments}/{thesis_segments} segments ({:.1}%)",
        pct(broken),
        100.0 * broken_segments as f64 / thesis_segments.max(1) as f64
    );
    println!(
        "  joint greedy needs more segments than the thesis rule: {joint_more} ({:.1}%); mean joint count {:.2}, thesis {:.2}",
        pct(joint_more),
        joint_total as f64 / trials as f64,
        thesis_segments as f64 / trials as f64
    );
    println!(
        "  union of cuts needs more segments than joint greedy: {union_more} ({:.1}%)",
        pct(union_more)
    );
}

fn main() {
    let speed = Criterion::none().with(Attribute::Speed, 1.0);
    run(
        "speed ε = 1 m/s, n = 5..25, σ_v = 0.5 m/s per step",
        5,
        25,
        0.5,
        0.02,
        speed,
        3000,
    );
    run(
        "speed ε = 1 m/s, n = 148, σ_v = 0.2 m/s per step",
        148,
        148,
        0.2,
        0.02,
        speed,
        1000,
    );
    let heading = Criterion::none().with(Attribute::Heading, 0.05);
    run(
        "heading ε = 0.05 rad, n = 148, σ_h = 0.01 rad per step",
        148,
        148,
        0.2,
        0.01,
        heading,
        1000,
    );
    let both = speed.with(Attribute::Heading, 0.05);
    run(
        "speed 1 m/s ∧ heading 0.05 rad, n = 50",
        50,
        50,
        0.3,
        0.01,
        both,
        1000,
    );
}

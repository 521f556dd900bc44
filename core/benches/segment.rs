//! Segmentation of a query pair (thesis §5.7): two 148-step trajectories (the thesis' horizon),
//! joint greedy, thesis rule, minimum-length DP and the bisection to a maximum segment count,
//! plus the segment features ψ_k.
//!
//! Run: `cargo bench -p consim-core --bench segment`.

use consim_core::rng::{Rng, StreamId};
use consim_core::segment::{
    segment_pair, segment_psi, work_len, Attribute, Criterion, PairMode, SegmentConfig,
    Segmentation, State,
};
use criterion::{criterion_group, criterion_main, Criterion as Bench};
use std::hint::black_box;

const N: usize = 148;
const DT: f32 = 0.1;

fn trajectory(rng: &mut Rng) -> Vec<State> {
    let (mut x, mut y, mut h, mut v) = (0.0f32, 0.0f32, 0.0f32, 20.0f32);
    (0..N)
        .map(|_| {
            let s = [x, y, h, v];
            v += 0.3 * rng.normal();
            h += 0.02 * rng.normal();
            x += v * DT * libm::cosf(h);
            y += v * DT * libm::sinf(h);
            s
        })
        .collect()
}

fn bench(c: &mut Bench) {
    let mut rng = Rng::stream(7, StreamId::USER_DEFINED);
    let a = trajectory(&mut rng);
    let b = trajectory(&mut rng);
    let crit = Criterion::none()
        .with(Attribute::Speed, 1.0)
        .with(Attribute::Heading, 0.05)
        .with(Attribute::Curvature, 0.05);
    let joint = SegmentConfig::new(crit);
    let thesis = SegmentConfig {
        mode: PairMode::ThesisRule,
        ..joint
    };
    let min_len = SegmentConfig {
        min_length: 4,
        max_segments: Some(64),
        ..joint
    };
    let max_seg = SegmentConfig {
        max_segments: Some(5),
        ..joint
    };
    let mut work = vec![0u32; work_len(N, 4)];
    let s: Segmentation<64> = segment_pair(&a, &b, DT, &joint, &mut []).unwrap();
    println!(
        "148-step pair: joint {} segments, thesis rule {}, min length 4 → {}, max 5 → {}",
        s.len(),
        segment_pair::<64>(&a, &b, DT, &thesis, &mut [])
            .unwrap()
            .len(),
        segment_pair::<64>(&a, &b, DT, &min_len, &mut work)
            .unwrap()
            .len(),
        segment_pair::<64>(&a, &b, DT, &max_seg, &mut [])
            .unwrap()
            .len()
    );
    let mut g = c.benchmark_group("segment_pair_148");
    g.bench_function("joint_greedy", |bn| {
        bn.iter(|| {
            segment_pair::<64>(black_box(&a), black_box(&b), DT, &joint, &mut []).map(|s| s.len())
        })
    });
    g.bench_function("thesis_rule", |bn| {
        bn.iter(|| {
            segment_pair::<64>(black_box(&a), black_box(&b), DT, &thesis, &mut []).map(|s| s.len())
        })
    });
    g.bench_function("joint_min_length_4_dp", |bn| {
        bn.iter(|| {
            segment_pair::<64>(black_box(&a), black_box(&b), DT, &min_len, &mut work)
                .map(|s| s.len())
        })
    });
    g.bench_function("joint_max_5_bisection", |bn| {
        bn.iter(|| {
            segment_pair::<64>(black_box(&a), black_box(&b), DT, &max_seg, &mut []).map(|s| s.len())
        })
    });
    let d = 5;
    let phi_a: Vec<f32> = (0..N * d).map(|i| (i % 11) as f32 * 0.1).collect();
    let phi_b: Vec<f32> = (0..N * d).map(|i| (i % 7) as f32 * 0.2).collect();
    let mut psi = vec![0.0f32; s.len() * d];
    g.bench_function("psi_d5", |bn| {
        bn.iter(|| segment_psi(black_box(s.ends()), &phi_a, &phi_b, d, &mut psi))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

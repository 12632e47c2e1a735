//! `cargo bench -p hephaestus-motion`: sampling and building trajectories.
// criterion's macros define public functions of their own.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hephaestus_motion::{MotionLimits, MotionState, PolynomialKind, PolynomialTrajectory, Trajectory};

fn bench(c: &mut Criterion) {
    let start = MotionState::at_rest([0.0, 0.2, -0.4]);
    let end = MotionState::at_rest([1.2, -0.3, 0.5]);
    let traj = PolynomialTrajectory::quintic(&start, &end, 1.7).expect("valid trajectory");
    let mut t = 0.0;
    c.bench_function("quintic_sample_3", |b| {
        b.iter(|| {
            t = if t > 1.7 { 0.0 } else { t + 0.013 };
            traj.sample(black_box(t))
        })
    });
    c.bench_function("quintic_new_3", |b| {
        b.iter(|| PolynomialTrajectory::quintic(black_box(&start), &end, 1.7))
    });
    let limits = MotionLimits {
        max_velocity: [2.6; 3],
        max_acceleration: [10.5; 3],
    };
    c.bench_function("quintic_within_limits_3", |b| {
        b.iter(|| {
            PolynomialTrajectory::within_limits(PolynomialKind::Quintic, black_box(&start), &end, &limits)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);

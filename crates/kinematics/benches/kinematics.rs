//! `cargo bench -p hephaestus-kinematics`: FK, frames, Jacobian and the three IK solvers.
// criterion's macros define public functions of their own.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hephaestus_kinematics::{ArmModel, IkSolver, JointVector, NumericOptions, SteppingOptions};
use nalgebra::Vector3;

/// Deterministic joint samples spread over the limits (a small xorshift: no rand dependency).
fn samples(arm: &ArmModel, n: usize) -> Vec<JointVector> {
    let l = arm.limits();
    let mut s = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| JointVector::from_fn(|i, _| l[i].min + next() * (l[i].max - l[i].min)))
        .collect()
}

fn bench(c: &mut Criterion) {
    let arm = ArmModel::hephaestus();
    let qs = samples(&arm, 1024);
    let targets: Vec<Vector3<f64>> = qs.iter().map(|q| arm.forward(q)).collect();
    let mut k = 0;
    let mut next = |n: usize| {
        k = (k + 1) % n;
        k
    };
    c.bench_function("fk_position", |b| {
        b.iter(|| arm.forward(black_box(&qs[next(1024)])))
    });
    c.bench_function("fk_frames", |b| b.iter(|| arm.frames(black_box(&qs[next(1024)]))));
    c.bench_function("jacobian", |b| {
        b.iter(|| arm.jacobian(black_box(&qs[next(1024)])))
    });
    let seed = arm.homing_pose();
    for (name, solver) in [
        ("ik_analytic", IkSolver::Analytic),
        ("ik_numeric", IkSolver::Numeric(NumericOptions::default())),
        ("ik_stepping", IkSolver::Stepping(SteppingOptions::default())),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| arm.solve_ik(black_box(&targets[next(1024)]), &seed, &solver))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

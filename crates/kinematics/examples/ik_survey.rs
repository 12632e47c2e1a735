//! Success rate and per-target time of each IK solver over random reachable targets:
//! `cargo run --release -p hephaestus-kinematics --example ik_survey [N]`.
//!
//! Targets are FK of joint angles drawn uniformly within the limits, so every one is reachable;
//! the seed is the homing pose, far from most targets, as a cold start.

use std::time::Instant;

use hephaestus_kinematics::{ArmModel, IkSolver, JointVector, NumericOptions, SteppingOptions};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000);
    let arm = ArmModel::hephaestus();
    let l = arm.limits();
    let mut s = 12345u64;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let targets: Vec<_> = (0..n)
        .map(|_| {
            arm.forward(&JointVector::from_fn(|i, _| {
                l[i].min + rnd() * (l[i].max - l[i].min)
            }))
        })
        .collect();
    println!("{n} random reachable targets, seed = homing pose");
    println!(
        "{:<10} {:>9} {:>12} {:>10} {:>10} {:>10}",
        "solver", "success", "worst (mm)", "median", "p99", "max"
    );
    for solver in [
        IkSolver::Analytic,
        IkSolver::Numeric(NumericOptions::default()),
        IkSolver::Stepping(SteppingOptions::default()),
    ] {
        let (mut ok, mut worst) = (0usize, 0.0f64);
        let mut times = Vec::with_capacity(n);
        for x in &targets {
            let t0 = Instant::now();
            let r = arm.solve_ik(x, &arm.homing_pose(), &solver);
            times.push(t0.elapsed().as_nanos() as f64);
            if let Ok(sol) = r
                && arm.within_limits(&sol.q)
            {
                ok += 1;
                worst = worst.max((arm.forward(&sol.q) - x).norm());
            }
        }
        times.sort_by(f64::total_cmp);
        let pct = |p: f64| times[((n - 1) as f64 * p) as usize] / 1000.0;
        println!(
            "{:<10} {:>8.3}% {:>12.2e} {:>8.2}µs {:>8.2}µs {:>8.2}µs",
            solver.name(),
            100.0 * ok as f64 / n as f64,
            worst,
            pct(0.5),
            pct(0.99),
            pct(1.0)
        );
    }
}

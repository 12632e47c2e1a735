use hephaestus_kinematics::*;
fn main() {
    let a = ArmModel::hephaestus();
    let l = a.limits();
    let mut state = 12345u64;
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = 200_000;
    let (mut fail_n, mut fail_s, mut fail_a) = (0, 0, 0);
    let mut worst: f64 = 0.0;
    let t0 = std::time::Instant::now();
    for _ in 0..n {
        let q = JointVector::from_fn(|i, _| l[i].min + rnd() * (l[i].max - l[i].min));
        let x = a.forward(&q);
        match a.solve_ik(
            &x,
            &a.homing_pose(),
            &IkSolver::Numeric(NumericOptions::default()),
        ) {
            Ok(s) => worst = worst.max(s.residual_mm),
            Err(e) => {
                fail_n += 1;
                if fail_n < 5 {
                    println!("{e}")
                }
            }
        }
        if a.solve_ik(
            &x,
            &a.homing_pose(),
            &IkSolver::Stepping(SteppingOptions::default()),
        )
        .is_err()
        {
            fail_s += 1
        }
        if a.solve_ik(&x, &a.homing_pose(), &IkSolver::Analytic)
            .is_err()
        {
            fail_a += 1
        }
    }
    println!(
        "numeric fail {fail_n}, stepping fail {fail_s}, analytic fail {fail_a} of {n}; worst numeric residual {worst:e}; {:?}",
        t0.elapsed()
    );
}

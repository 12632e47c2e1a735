//! Golden values derived by hand from the DH table, and property tests of FK, J and IK.

use hephaestus_kinematics::{
    ArmModel, Elbow, IkError, IkSolver, JointVector, NumericOptions, SteppingOptions,
};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn arm() -> ArmModel {
    ArmModel::hephaestus()
}

fn deg(a: f64, b: f64, c: f64) -> JointVector {
    JointVector::new(a.to_radians(), b.to_radians(), c.to_radians())
}

/// By hand: ρ = 100 sin q2 + 100 cos(q2 + q3), z = 95 + 100 cos q2 − 100 sin(q2 + q3),
/// p = (ρ cos q1, ρ sin q1, z).
fn hand_fk(q: &JointVector) -> Vector3<f64> {
    let rho = 100.0 * q[1].sin() + 100.0 * (q[1] + q[2]).cos();
    let z = 95.0 + 100.0 * q[1].cos() - 100.0 * (q[1] + q[2]).sin();
    Vector3::new(rho * q[0].cos(), rho * q[0].sin(), z)
}

#[test]
fn fk_golden_values() {
    let a = arm();
    for (q, p) in [
        (deg(0.0, 0.0, 0.0), Vector3::new(100.0, 0.0, 195.0)),
        (deg(0.0, 90.0, -90.0), Vector3::new(200.0, 0.0, 95.0)),
        (deg(90.0, 0.0, 0.0), Vector3::new(0.0, 100.0, 195.0)),
        (deg(0.0, 0.0, -90.0), Vector3::new(0.0, 0.0, 295.0)),
        (deg(-90.0, 90.0, 0.0), Vector3::new(0.0, -100.0, -5.0)),
    ] {
        assert!(
            (a.forward(&q) - p).norm() < 1e-9,
            "FK({q:?}) = {:?}, expected {p:?}",
            a.forward(&q)
        );
    }
}

#[test]
fn frames_golden_at_zero() {
    let f = arm().frames(&JointVector::zeros());
    let origins: Vec<Vector3<f64>> = f.0.iter().map(|t| t.translation.vector).collect();
    assert!((origins[0] - Vector3::new(0.0, 0.0, 55.0)).norm() < 1e-12);
    assert!((origins[1] - Vector3::new(0.0, 0.0, 95.0)).norm() < 1e-12);
    // Link 2 points straight up at q2 = 0 (θ = −90°).
    assert!((origins[2] - Vector3::new(0.0, 0.0, 195.0)).norm() < 1e-12);
    assert!((origins[3] - Vector3::new(100.0, 0.0, 195.0)).norm() < 1e-12);
    // Joint 1 turns about the vertical; joints 2 and 3 about +y at q1 = 0 (α1 = −90°), so a
    // positive q2 leans the arm forward.
    let z = |i: usize| f.0[i].rotation.matrix().column(2).into_owned();
    assert!((z(0) - Vector3::z()).norm() < 1e-12);
    assert!((z(1) - Vector3::y()).norm() < 1e-12);
    assert!((z(2) - Vector3::y()).norm() < 1e-12);
}

#[test]
fn jacobian_golden_at_zero() {
    let j = arm().jacobian(&JointVector::zeros());
    let expected = Matrix3::new(0.0, 100.0, 0.0, 100.0, 0.0, 0.0, 0.0, -100.0, -100.0);
    assert!((j - expected).norm() < 1e-9, "{j}");
    assert!((arm().manipulability(&JointVector::zeros()) - 1e6).abs() < 1e-3);
}

#[test]
fn singularities_are_measured() {
    let a = arm();
    // Arm straight up: on the base axis and fully stretched.
    let straight = deg(0.0, 0.0, -90.0);
    assert!(a.manipulability(&straight) < 1e-6);
    assert!(a.inverse_condition(&straight) < 1e-9);
    assert!(a.inverse_condition(&JointVector::zeros()) > 0.1);
}

#[test]
fn homing_pose_is_within_limits() {
    let a = arm();
    assert!(a.within_limits(&a.homing_pose()));
}

#[test]
fn sorting_home_is_reachable_by_every_solver() {
    let a = arm();
    let home = Vector3::new(100.0, 0.0, 140.0);
    for solver in solvers() {
        let s = a.solve_ik(&home, &JointVector::zeros(), &solver).unwrap();
        assert!(a.within_limits(&s.q));
        assert!((a.forward(&s.q) - home).norm() <= bound(&solver));
    }
}

#[test]
fn out_of_reach_reports_the_distance() {
    let a = arm();
    // The shoulder is at (0, 0, 95); reach is 200 mm.
    let target = Vector3::new(250.0, 0.0, 95.0);
    for solver in solvers() {
        match a.solve_ik(&target, &JointVector::zeros(), &solver) {
            Err(IkError::Unreachable {
                distance_mm,
                too_far: true,
                ..
            }) => assert!((distance_mm - 50.0).abs() < 1e-9),
            other => panic!("{}: expected Unreachable, got {other:?}", solver.name()),
        }
    }
}

#[test]
fn outside_joint_limits_names_the_joint() {
    let a = arm();
    // Elbow folded past its 63° limit; the mirrored elbow would need q3 far below −90°.
    let target = hand_fk(&deg(0.0, 30.0, 80.0));
    for solver in solvers() {
        match a.solve_ik(&target, &JointVector::zeros(), &solver) {
            Err(IkError::JointLimit {
                violation, excess, ..
            }) => {
                assert_eq!(violation.joint, 2, "{}", solver.name());
                assert_eq!(violation.name, "elbow");
                assert!(
                    (excess.to_degrees() - 17.0).abs() < 1e-6,
                    "{}",
                    excess.to_degrees()
                );
            }
            other => panic!("{}: expected JointLimit, got {other:?}", solver.name()),
        }
    }
    let msg = a
        .solve_ik(&target, &JointVector::zeros(), &IkSolver::Analytic)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("joint 3 (elbow)") && msg.contains("17.00°"), "{msg}");
}

#[test]
fn non_finite_target_is_an_error() {
    let t = Vector3::new(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        arm().solve_ik(&t, &JointVector::zeros(), &IkSolver::Analytic),
        Err(IkError::NotFinite { .. })
    ));
}

#[test]
fn reaching_back_over_the_base() {
    let a = arm();
    // Behind the base: only reachable with q1 turned half a turn and the shoulder leaning back.
    let q = deg(20.0, -40.0, -30.0);
    let target = a.forward(&q);
    assert!(target.x < 0.0);
    for solver in solvers() {
        let s = a.solve_ik(&target, &JointVector::zeros(), &solver).unwrap();
        assert!(
            (a.forward(&s.q) - target).norm() <= bound(&solver),
            "{}",
            solver.name()
        );
    }
}

#[test]
fn on_the_base_axis_keeps_the_seed_yaw() {
    let a = arm();
    let target = Vector3::new(0.0, 0.0, 250.0);
    let seed = deg(30.0, 0.0, 0.0);
    let s = a.solve_ik(&target, &seed, &IkSolver::Analytic).unwrap();
    assert!((s.q[0] - seed[0]).abs() < 1e-12);
    assert!(s.residual_mm < 1e-9);
}

fn solvers() -> [IkSolver; 3] {
    [
        IkSolver::Analytic,
        IkSolver::Numeric(NumericOptions::default()),
        IkSolver::Stepping(SteppingOptions::default()),
    ]
}

fn bound(solver: &IkSolver) -> f64 {
    match solver {
        IkSolver::Stepping(o) => o.error_bound_mm,
        _ => 1e-9,
    }
}

fn q_in_limits() -> impl Strategy<Value = JointVector> {
    let l = arm().limits();
    (l[0].min..=l[0].max, l[1].min..=l[1].max, l[2].min..=l[2].max)
        .prop_map(|(a, b, c)| JointVector::new(a, b, c))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn fk_matches_hand_derivation(q in q_in_limits()) {
        let a = arm();
        prop_assert!((a.forward(&q) - hand_fk(&q)).norm() < 1e-9);
        prop_assert!((a.frames(&q).tool().translation.vector - a.forward(&q)).norm() < 1e-9);
    }

    #[test]
    fn jacobian_matches_finite_differences(q in q_in_limits()) {
        let a = arm();
        let j = a.jacobian(&q);
        let h = 1e-6;
        for k in 0..3 {
            let mut dq = JointVector::zeros();
            dq[k] = h;
            let fd = (a.forward(&(q + dq)) - a.forward(&(q - dq))) / (2.0 * h);
            prop_assert!((fd - j.column(k)).norm() < 1e-5, "column {k}: fd {fd:?} vs {:?}", j.column(k));
        }
    }

    #[test]
    fn analytic_round_trips(q in q_in_limits(), seed in q_in_limits()) {
        let a = arm();
        let x = a.forward(&q);
        let s = a.solve_ik(&x, &seed, &IkSolver::Analytic).unwrap();
        prop_assert!(a.within_limits(&s.q));
        prop_assert!((a.forward(&s.q) - x).norm() < 1e-9, "residual {}", (a.forward(&s.q) - x).norm());
        // Within these limits the solution is unique, so IK(FK(q)) is q itself (off the base axis).
        if x.xy().norm() > 1e-3 {
            prop_assert!((s.q - q).norm() < 1e-6, "{:?} vs {:?}", s.q, q);
        }
        // Every branch, in limits or not, is a true solution.
        for b in a.ik_branches(&x, seed[0]).unwrap().iter() {
            prop_assert!((a.forward(&b.q) - x).norm() < 1e-9);
            prop_assert_eq!(b.violation.is_none(), a.within_limits(&b.q));
            // Elbow up means the elbow joint lies above the shoulder–tool line.
            let f = a.frames(&b.q);
            let (shoulder, elbow) = (f.0[1].translation.vector, f.0[2].translation.vector);
            let dir = (x - shoulder).normalize();
            let offset = (elbow - shoulder) - dir * (elbow - shoulder).dot(&dir);
            if offset.z.abs() > 1e-6 {
                prop_assert_eq!(b.elbow == Elbow::Up, offset.z > 0.0, "{:?}", b);
            }
        }
    }

    #[test]
    fn numeric_round_trips(q in q_in_limits()) {
        let a = arm();
        let x = a.forward(&q);
        let s = a.solve_ik(&x, &a.homing_pose(), &IkSolver::Numeric(NumericOptions::default())).unwrap();
        prop_assert!(a.within_limits(&s.q));
        prop_assert!((a.forward(&s.q) - x).norm() < 1e-9);
    }

    #[test]
    fn stepping_stops_inside_its_bound(q in q_in_limits()) {
        let a = arm();
        let x = a.forward(&q);
        let o = SteppingOptions::default();
        let s = a.solve_ik(&x, &JointVector::zeros(), &IkSolver::Stepping(o)).unwrap();
        prop_assert!(a.within_limits(&s.q));
        prop_assert!((a.forward(&s.q) - x).norm() < o.error_bound_mm);
    }

    #[test]
    fn actuator_mapping_round_trips(q in q_in_limits()) {
        let mut config = hephaestus_kinematics::ArmConfig::default();
        config.joints[1].offset_deg = 3.5;
        config.joints[2].direction = hephaestus_kinematics::Direction::Reversed;
        let a = config.to_model().unwrap();
        let act = a.to_actuator(&q);
        prop_assert!((act[2] + q[2]).abs() < 1e-12);
        prop_assert!((a.from_actuator(&act) - q).norm() < 1e-12);
    }
}

/// Found by CI: a target a micrometre off the base axis, where the homing pose's start stalls
/// against the base's limit 0.98 µm away; another start meets it exactly, and must be taken.
#[test]
fn numeric_meets_a_target_beside_the_base_axis_exactly() {
    let a = arm();
    let q = JointVector::new(1.5703679169492772, -0.02971460156576367, -1.4883648114697794);
    let x = a.forward(&q);
    let s = a
        .solve_ik(
            &x,
            &a.homing_pose(),
            &IkSolver::Numeric(NumericOptions::default()),
        )
        .unwrap();
    assert!(s.residual_mm < 1e-9, "{s:?}");
    assert!((a.forward(&s.q) - x).norm() < 1e-9);
}

#[test]
fn angles_and_lengths_far_outside_a_desk_arm_are_refused_by_key() {
    // 1e15° made `fk` spin in an angle-wrap loop; 1e308 mm overflowed.
    use hephaestus_kinematics::ArmConfig;
    /// A change that spoils one value of the configuration.
    type Spoil = fn(&mut ArmConfig);
    let cases: [(&str, Spoil); 5] = [
        ("arm.joints[0].max_deg", |c| c.joints[0].max_deg = 1e15),
        ("arm.joints[1].min_deg", |c| c.joints[1].min_deg = -1e308),
        ("arm.joints[2].dh.theta_deg", |c| c.joints[2].dh.theta_deg = 1e15),
        ("arm.joints[0].offset_deg", |c| c.joints[0].offset_deg = 361.0),
        ("arm.base.d_mm", |c| c.base.d_mm = 1e308),
    ];
    for (key, spoil) in cases {
        let mut config = ArmConfig::default();
        spoil(&mut config);
        match config.to_model() {
            Err(e @ hephaestus_kinematics::ModelError::OutOfRange { .. }) => {
                assert!(e.to_string().starts_with(key), "{e}")
            }
            other => panic!("{key}: expected OutOfRange, got {other:?}"),
        }
    }
    // A turn each way is still an arm.
    let mut config = ArmConfig::default();
    config.joints[0].min_deg = -360.0;
    config.joints[0].max_deg = 360.0;
    assert!(config.to_model().is_ok());
}

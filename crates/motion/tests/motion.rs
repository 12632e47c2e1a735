//! Boundary conditions, limits and continuity of the trajectories.

// Parallel per-joint arrays read clearest indexed.
#![allow(clippy::needless_range_loop)]

use hephaestus_kinematics::{ArmModel, IkSolver, JointVector};
use hephaestus_motion::*;
use nalgebra::Vector3;
use proptest::prelude::*;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

fn state3() -> impl Strategy<Value = MotionState<3>> {
    let v = || prop::array::uniform3(-2.0f64..2.0);
    (v(), v(), v()).prop_map(|(q, qd, qdd)| MotionState { q, qd, qdd })
}

fn limits() -> MotionLimits<3> {
    MotionLimits {
        max_velocity: [1.0, 2.0, 3.0],
        max_acceleration: [4.0, 5.0, 6.0],
    }
}

proptest! {
    #[test]
    fn quintic_meets_every_boundary_condition(a in state3(), b in state3(), t in 0.1f64..10.0) {
        let traj = PolynomialTrajectory::quintic(&a, &b, t).unwrap();
        let (s0, s1) = (traj.sample(0.0), traj.sample(t));
        for i in 0..3 {
            prop_assert!(close(s0.q[i], a.q[i], 1e-9) && close(s0.qd[i], a.qd[i], 1e-9) && close(s0.qdd[i], a.qdd[i], 1e-9));
            prop_assert!(close(s1.q[i], b.q[i], 1e-8) && close(s1.qd[i], b.qd[i], 1e-8) && close(s1.qdd[i], b.qdd[i], 1e-8));
        }
    }

    #[test]
    fn cubic_meets_position_and_velocity(a in state3(), b in state3(), t in 0.1f64..10.0) {
        let traj = PolynomialTrajectory::cubic(&a, &b, t).unwrap();
        let (s0, s1) = (traj.sample(0.0), traj.sample(t));
        for i in 0..3 {
            prop_assert!(close(s0.q[i], a.q[i], 1e-9) && close(s0.qd[i], a.qd[i], 1e-9));
            prop_assert!(close(s1.q[i], b.q[i], 1e-8) && close(s1.qd[i], b.qd[i], 1e-8));
        }
    }

    #[test]
    fn velocity_is_the_derivative_of_position(a in state3(), b in state3(), t in 0.5f64..5.0, f in 0.05f64..0.95) {
        let traj = PolynomialTrajectory::quintic(&a, &b, t).unwrap();
        let (tm, h) = (f * t, 1e-6);
        let (lo, mid, hi) = (traj.sample(tm - h), traj.sample(tm), traj.sample(tm + h));
        for i in 0..3 {
            prop_assert!(close((hi.q[i] - lo.q[i]) / (2.0 * h), mid.qd[i], 1e-5));
            prop_assert!(close((hi.qd[i] - lo.qd[i]) / (2.0 * h), mid.qdd[i], 1e-5));
        }
    }

    #[test]
    fn fitted_rest_to_rest_is_tight_and_within_limits(a in prop::array::uniform3(-2.0f64..2.0), b in prop::array::uniform3(-2.0f64..2.0), quintic in any::<bool>()) {
        let kind = if quintic { PolynomialKind::Quintic } else { PolynomialKind::Cubic };
        let l = limits();
        let traj = PolynomialTrajectory::within_limits(kind, &MotionState::at_rest(a), &MotionState::at_rest(b), &l).unwrap();
        let (v, acc) = traj.peaks();
        let mut tight = false;
        for i in 0..3 {
            prop_assert!(v[i] <= l.max_velocity[i] * (1.0 + 1e-9), "joint {i} speed {} > {}", v[i], l.max_velocity[i]);
            prop_assert!(acc[i] <= l.max_acceleration[i] * (1.0 + 1e-9));
            tight |= close(v[i], l.max_velocity[i], 1e-6) || close(acc[i], l.max_acceleration[i], 1e-6);
        }
        // The slowest joint sets the time: one limit is reached exactly, so it is the fastest.
        prop_assert!(tight || a == b);
        // All joints arrive together.
        prop_assert_eq!(traj.sample(traj.duration()).q, b);
    }

    #[test]
    fn fitted_with_moving_ends_stays_within_limits(a in prop::array::uniform3(-2.0f64..2.0), b in prop::array::uniform3(-2.0f64..2.0), v0 in prop::array::uniform3(-0.9f64..0.9)) {
        let l = limits();
        let start = MotionState { q: a, qd: v0, qdd: [0.0; 3] };
        let traj = PolynomialTrajectory::within_limits(PolynomialKind::Quintic, &start, &MotionState::at_rest(b), &l).unwrap();
        let (v, acc) = traj.peaks();
        for i in 0..3 {
            prop_assert!(v[i] <= l.max_velocity[i] * (1.0 + 1e-6));
            prop_assert!(acc[i] <= l.max_acceleration[i] * (1.0 + 1e-6));
        }
    }

    #[test]
    fn waypoints_are_visited_with_continuous_velocity(pts in prop::collection::vec(prop::array::uniform3(-1.5f64..1.5), 2..6)) {
        let l = limits();
        let traj = WaypointTrajectory::through(PolynomialKind::Quintic, &pts, &l).unwrap();
        let times = traj.waypoint_times();
        for (p, &t) in pts.iter().zip(&times) {
            let s = traj.sample(t);
            for i in 0..3 { prop_assert!(close(s.q[i], p[i], 1e-9)); }
        }
        for &t in &times[1..times.len() - 1] {
            let (before, after) = (traj.sample(t - 1e-9), traj.sample(t + 1e-9));
            for i in 0..3 { prop_assert!((before.qd[i] - after.qd[i]).abs() < 1e-6); }
        }
        for (_, seg) in traj.segments() {
            let (v, a) = seg.peaks();
            for i in 0..3 {
                prop_assert!(v[i] <= l.max_velocity[i] * (1.0 + 1e-6));
                prop_assert!(a[i] <= l.max_acceleration[i] * (1.0 + 1e-6));
            }
        }
    }
}

#[test]
fn sampling_outside_the_duration_clamps_to_the_ends() {
    let a = MotionState {
        q: [1.0],
        qd: [0.5],
        qdd: [0.0],
    };
    let b = MotionState {
        q: [2.0],
        qd: [0.0],
        qdd: [0.0],
    };
    let traj = PolynomialTrajectory::quintic(&a, &b, 2.0).unwrap();
    assert_eq!(traj.sample(-1.0), traj.sample(0.0));
    assert_eq!(traj.sample(0.0).q, [1.0]);
    assert_eq!(traj.sample(7.0), traj.sample(2.0));
    assert!((traj.sample(9.0).q[0] - 2.0).abs() < 1e-12);
}

#[test]
fn rest_to_rest_quintic_peaks_match_the_closed_form() {
    // h = 1 rad over 1 s: peak speed 15/8 rad/s at the middle, peak acceleration 10/√3 rad/s².
    let traj = PolynomialTrajectory::quintic(&MotionState::at_rest([0.0]), &MotionState::at_rest([1.0]), 1.0)
        .unwrap();
    let (v, a) = traj.peaks();
    assert!((v[0] - 15.0 / 8.0).abs() < 1e-12);
    assert!((a[0] - 10.0 / 3f64.sqrt()).abs() < 1e-9);
    assert!((traj.sample(0.5).qd[0] - 15.0 / 8.0).abs() < 1e-12);
}

#[test]
fn bad_inputs_are_errors() {
    let a = MotionState::at_rest([0.0]);
    let b = MotionState::at_rest([1.0]);
    assert_eq!(
        PolynomialTrajectory::quintic(&a, &b, 0.0),
        Err(MotionError::InvalidDuration(0.0))
    );
    assert!(PolynomialTrajectory::quintic(&a, &b, f64::NAN).is_err());
    assert!(PolynomialTrajectory::quintic(&a, &a, 0.0).is_ok());
    // Durations whose powers over- or underflow are refused, not turned into NaN samples.
    for d in [1e-300, 1e-9, 1e308, 1e7] {
        for kind in [PolynomialKind::Cubic, PolynomialKind::Quintic] {
            assert_eq!(
                PolynomialTrajectory::new(kind, &a, &b, d),
                Err(MotionError::InvalidDuration(d)),
                "{d}"
            );
        }
    }
    let crawl = MotionLimits {
        max_velocity: [1e-300],
        max_acceleration: [1e-300],
    };
    assert!(PolynomialTrajectory::within_limits(PolynomialKind::Quintic, &a, &b, &crawl).is_err());
    let edge = PolynomialTrajectory::quintic(&a, &b, MAX_DURATION_S).unwrap();
    assert!(edge.sample(MAX_DURATION_S).q[0].is_finite());
    let fast = MotionState {
        q: [0.0],
        qd: [5.0],
        qdd: [0.0],
    };
    let l = MotionLimits {
        max_velocity: [1.0],
        max_acceleration: [1.0],
    };
    assert_eq!(
        fit_duration(PolynomialKind::Quintic, &fast, &b, &l),
        Err(MotionError::BoundaryExceedsLimits { joint: 0 })
    );
    let zero = MotionLimits {
        max_velocity: [0.0],
        max_acceleration: [1.0],
    };
    assert_eq!(
        fit_duration(PolynomialKind::Cubic, &a, &b, &zero),
        Err(MotionError::InvalidLimits { joint: 0 })
    );
    assert_eq!(
        WaypointTrajectory::through(PolynomialKind::Cubic, &[[0.0]], &l),
        Err(MotionError::TooFewWaypoints(1))
    );
    assert_eq!(
        WaypointTrajectory::through_timed(PolynomialKind::Cubic, &[[0.0], [1.0]], &[0.0, 0.0]),
        Err(MotionError::TimesNotIncreasing)
    );
}

#[test]
fn arm_limits_follow_the_model() {
    let arm = ArmModel::hephaestus();
    let l = arm_limits(&arm);
    assert!((l.max_velocity[0] - 150f64.to_radians()).abs() < 1e-12);
    assert!((l.max_acceleration[2] - 600f64.to_radians()).abs() < 1e-12);
}

#[test]
fn task_line_stays_on_the_line() {
    let arm = ArmModel::hephaestus();
    let (from, to) = (Vector3::new(100.0, -80.0, 60.0), Vector3::new(150.0, 60.0, 30.0));
    let line = TaskLine::new(from, to, 2.0).unwrap();
    assert_eq!(line.position(0.0), from);
    assert!((line.position(2.0) - to).norm() < 1e-12);
    let traj = line
        .joint_trajectory(&arm, &JointVector::zeros(), 40, &IkSolver::Analytic)
        .unwrap();
    assert!((traj.duration() - 2.0).abs() < 1e-12);
    // Between the IK samples the tool deviates from the straight line by well under a millimetre.
    let dir = (to - from).normalize();
    for k in 0..=200 {
        let t = 2.0 * k as f64 / 200.0;
        let q: JointVector = traj.sample(t).q.into();
        let p = arm.forward(&q);
        let off = (p - from) - dir * (p - from).dot(&dir);
        assert!(off.norm() < 0.5, "t = {t}: {} mm off the line", off.norm());
    }
}

#[test]
fn task_line_through_an_unreachable_point_names_it() {
    let arm = ArmModel::hephaestus();
    let line = TaskLine::new(
        Vector3::new(100.0, 0.0, 100.0),
        Vector3::new(400.0, 0.0, 100.0),
        1.0,
    )
    .unwrap();
    let err = line
        .joint_waypoints(&arm, &JointVector::zeros(), 10, &IkSolver::Analytic)
        .unwrap_err();
    assert!(matches!(err, MotionError::Ik { .. }), "{err}");
    assert!(err.to_string().contains("out of reach"), "{err}");
}

#[test]
fn a_joint_that_barely_moves_on_one_side_barely_moves_through_the_waypoint() {
    // Joint 1 turns 1 rad, then 1 mrad; joint 2 turns 1 rad and again 1 rad.
    let pts = [[0.0, 0.0], [1.0, 1.0], [1.001, 2.0]];
    let l = MotionLimits {
        max_velocity: [2.0, 2.0],
        max_acceleration: [8.0, 8.0],
    };
    let traj = WaypointTrajectory::through(PolynomialKind::Quintic, &pts, &l).unwrap();
    let at = traj.sample(traj.waypoint_times()[1]);
    // Both legs take 15/16 s from rest to rest (1 rad at 2 rad/s peak, 15/8 of the mean), so
    // joint 1's slopes are 16/15 and 0.016/15 rad/s: their harmonic mean is 0.00213, the plain
    // mean would be 0.534.
    assert!((at.qd[0] - 0.002131).abs() < 1e-5, "{:?}", at.qd);
    // Joint 2 keeps going at its slopes' common speed, 1 / (15/16) rad/s.
    assert!((at.qd[1] - 16.0 / 15.0).abs() < 0.02, "{:?}", at.qd);
}

#[test]
fn waypoints_are_passed_with_the_velocities_given() {
    let l = limits();
    let pts = [[0.0, 0.0, 0.0], [0.5, -0.4, 0.2], [1.0, -0.2, 0.2]];
    let v = [[0.0; 3], [1.0, 0.0, -0.5], [0.0; 3]];
    let traj = WaypointTrajectory::through_with_velocities(PolynomialKind::Quintic, &pts, &v, &l).unwrap();
    let times = traj.waypoint_times();
    for k in 0..3 {
        let s = traj.sample(times[k]);
        for i in 0..3 {
            assert!(
                close(s.q[i], pts[k][i], 1e-9) && close(s.qd[i], v[k][i], 1e-9),
                "{k} {s:?}"
            );
        }
    }
    for (_, seg) in traj.segments() {
        let (peak_v, peak_a) = seg.peaks();
        for i in 0..3 {
            assert!(peak_v[i] <= l.max_velocity[i] * (1.0 + 1e-6));
            assert!(peak_a[i] <= l.max_acceleration[i] * (1.0 + 1e-6));
        }
    }
    // Faster than the same points with the velocities blended to nothing at the turn-backs.
    let stops =
        WaypointTrajectory::through_with_velocities(PolynomialKind::Quintic, &pts, &[[0.0; 3]; 3], &l)
            .unwrap();
    assert!(
        traj.duration() < stops.duration(),
        "{} vs {}",
        traj.duration(),
        stops.duration()
    );
    assert_eq!(
        WaypointTrajectory::through_with_velocities(PolynomialKind::Quintic, &pts, &v[..2], &l),
        Err(MotionError::VelocityCount {
            points: 3,
            velocities: 2
        })
    );
    let too_fast = [[0.0; 3], [l.max_velocity[0] * 2.0, 0.0, 0.0], [0.0; 3]];
    assert_eq!(
        WaypointTrajectory::through_with_velocities(PolynomialKind::Quintic, &pts, &too_fast, &l),
        Err(MotionError::BoundaryExceedsLimits { joint: 0 })
    );
}

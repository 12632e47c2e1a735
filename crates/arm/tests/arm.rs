//! The arm controller on the emulated firmware: in-process on virtual time (fast and exact),
//! and over UDP on wall time.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use hephaestus_arm::{Arm, ArmError, ArmSettings};
use hephaestus_kinematics::{ArmConfig, ArmModel, JointVector, LimitViolation};
use hephaestus_link::{ArmLink, LinkError, PacketLink, RetryPolicy, UdpTransport, VirtualClock, WallClock};
use hephaestus_sim::{Fault, FaultPlan, FirmwareServer, FirmwareTransport, VirtualFirmware};
use nalgebra::Vector3;

type SimArm = Arm<PacketLink<FirmwareTransport>>;

fn sim_arm(model: ArmModel, faults: &[Fault]) -> (SimArm, Arc<Mutex<VirtualFirmware>>, Arc<VirtualClock>) {
    let clock = Arc::new(VirtualClock::new());
    let start = model.to_actuator(&JointVector::zeros());
    let fw = Arc::new(Mutex::new(VirtualFirmware::new(
        model.limits(),
        start,
        Duration::ZERO,
        FaultPlan::new(faults, 11),
    )));
    let transport = FirmwareTransport::new(fw.clone(), clock.clone());
    let link = PacketLink::new(transport, model.limits(), RetryPolicy::default());
    (
        Arm::new(model, link, clock.clone(), ArmSettings::default()),
        fw,
        clock,
    )
}

#[test]
fn task_space_sequence_arrives_within_tolerance() {
    let (mut arm, fw, clock) = sim_arm(ArmModel::hephaestus(), &[]);
    let wall = std::time::Instant::now();
    // The last one is behind the base: reached with joint 1 turned back.
    let behind = ArmModel::hephaestus().forward(&JointVector::new(
        20f64.to_radians(),
        -40f64.to_radians(),
        -30f64.to_radians(),
    ));
    assert!(behind.x < 0.0);
    for target in [
        Vector3::new(100.0, 0.0, 140.0),
        Vector3::new(150.0, -80.0, 40.0),
        Vector3::new(60.0, 120.0, 60.0),
        behind,
    ] {
        let report = arm.move_cp(&target).unwrap();
        assert!(report.final_error <= 1f64.to_radians());
        let tool = arm.model().forward(&fw.lock().unwrap().true_position());
        assert!((tool - target).norm() < 4.0, "{target:?}: tool at {tool:?}");
        // Durations come from the joint limits: no joint faster than 150°/s in the plan.
        for w in report.samples.windows(2) {
            let v = w[1].planned.qd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(v <= 150f64.to_radians() + 1e-9);
        }
        assert!(report.samples.iter().all(|s| s.measured.is_some()));
    }
    // Virtual time: seconds of arm time, milliseconds of wall time.
    assert!(clock.now_secs() > 1.0);
    assert!(wall.elapsed() < Duration::from_secs(5));
    arm.home().unwrap();
    assert!((fw.lock().unwrap().true_position() - arm.model().homing_pose()).norm() < 2f64.to_radians());
}

trait NowSecs {
    fn now_secs(&self) -> f64;
}

impl NowSecs for VirtualClock {
    fn now_secs(&self) -> f64 {
        hephaestus_link::Clock::now(self).as_secs_f64()
    }
}

#[test]
fn straight_line_move_stays_on_the_line() {
    let (mut arm, _, _) = sim_arm(ArmModel::hephaestus(), &[]);
    arm.move_cp(&Vector3::new(120.0, -60.0, 50.0)).unwrap();
    let (from, to) = (Vector3::new(120.0, -60.0, 50.0), Vector3::new(120.0, 60.0, 50.0));
    let report = arm.move_line(&to, Duration::from_secs(2), 40).unwrap();
    let dir = (to - from).normalize();
    for s in &report.samples {
        let p = arm.model().forward(&JointVector::from(s.planned.q));
        let off = (p - from) - dir * (p - from).dot(&dir);
        assert!(off.norm() < 0.5, "{} mm off", off.norm());
    }
}

#[test]
fn offsets_are_applied_and_measured() {
    let mut config = ArmConfig::default();
    config.joints[1].offset_deg = 4.0;
    let model = config.to_model().unwrap();
    let (mut arm, fw, _) = sim_arm(model.clone(), &[]);
    let q = JointVector::new(0.2, 0.6, -0.3);
    arm.move_jp(&q).unwrap();
    // The firmware sees actuator angles: q2 + 4°.
    let actuator = fw.lock().unwrap().true_position();
    assert!((actuator[1] - (q[1] + 4f64.to_radians())).abs() < 1f64.to_radians());
    // Calibration: with the arm held at the known pose q, the offsets that explain the
    // actuator readings are the configured ones.
    let measured = arm.measure_offsets(&q, 20).unwrap();
    assert!(
        (measured[1] - 4f64.to_radians()).abs() < 0.2f64.to_radians(),
        "{:?}",
        measured.map(f64::to_degrees)
    );
    assert!(measured[0].abs() < 0.2f64.to_radians());
}

#[test]
fn unreachable_and_out_of_limit_targets_are_refused() {
    let (mut arm, fw, _) = sim_arm(ArmModel::hephaestus(), &[]);
    assert!(matches!(
        arm.move_cp(&Vector3::new(400.0, 0.0, 0.0)),
        Err(ArmError::Ik(_))
    ));
    assert!(matches!(
        arm.move_jp(&JointVector::new(0.0, 2.0, 0.0)),
        Err(ArmError::OutsideLimits(LimitViolation { joint: 1, .. }))
    ));
    assert!(fw.lock().unwrap().true_position().norm() < 1e-9, "nothing moved");
    // Refusals are not faults: the arm still moves.
    arm.move_cp(&Vector3::new(100.0, 0.0, 140.0)).unwrap();
}

#[test]
fn a_silent_servo_mid_move_ends_in_a_safe_stop() {
    let (mut arm, fw, _) = sim_arm(ArmModel::hephaestus(), &[]);
    arm.move_cp(&Vector3::new(100.0, 0.0, 140.0)).unwrap();
    // The loose wire: joint 2's servo stops hearing commands.
    fw.lock().unwrap().faults.add(Fault::Silent(2));
    let err = arm.move_cp(&Vector3::new(150.0, 80.0, 30.0)).unwrap_err();
    match &err {
        ArmError::Tracking { joint: 1, .. } | ArmError::NotArrived { joint: 1, .. } => {}
        other => panic!("expected a fault naming joint 2, got {other}"),
    }
    assert!(err.to_string().contains("joint 2 (shoulder)"), "{err}");
    // Stopped: nothing more is commanded until a new connection, and the refusal carries the
    // fault that stopped it as its source.
    let again = arm.move_cp(&Vector3::new(100.0, 0.0, 140.0)).unwrap_err();
    assert!(
        matches!(&again, ArmError::Stopped(why) if **why == err),
        "{again}"
    );
    let source = std::error::Error::source(&again).map(ToString::to_string);
    assert_eq!(source, Some(err.to_string()));
}

#[test]
fn an_arm_that_stops_answering_ends_in_a_safe_stop() {
    let (mut arm, fw, _) = sim_arm(ArmModel::hephaestus(), &[]);
    fw.lock().unwrap().faults.add(Fault::SilentAll);
    let err = arm.move_cp(&Vector3::new(100.0, 0.0, 140.0)).unwrap_err();
    assert!(matches!(err, ArmError::Link(LinkError::Timeout { .. })), "{err}");
    assert!(matches!(arm.open_gripper(), Err(ArmError::Stopped(_))));
}

#[test]
fn over_udp_on_wall_time() {
    let model = ArmModel::hephaestus();
    let clock = Arc::new(WallClock::new());
    let fw = Arc::new(Mutex::new(VirtualFirmware::new(
        model.limits(),
        JointVector::zeros(),
        Duration::ZERO,
        FaultPlan::default(),
    )));
    let server = FirmwareServer::spawn("127.0.0.1:0", fw.clone(), clock.clone()).unwrap();
    let link = PacketLink::new(
        UdpTransport::connect(&server.addr().to_string()).unwrap(),
        model.limits(),
        RetryPolicy::default(),
    );
    let mut arm = Arm::new(model, link, clock, ArmSettings::default());
    let target = Vector3::new(130.0, 40.0, 80.0);
    arm.move_cp(&target).unwrap();
    assert!((arm.measured_cp().unwrap() - target).norm() < 4.0);
    arm.close_gripper().unwrap();
    assert_eq!(fw.lock().unwrap().gripper(), 0);
}

#[test]
fn a_stop_asked_for_mid_move_holds_the_arm_where_it_is() {
    let (mut arm, _, clock) = sim_arm(ArmModel::hephaestus(), &[]);
    // Real time, so the stop comes part-way through the move, as a Ctrl-C would.
    clock.set_realtime(true);
    let flag = Arc::new(std::sync::atomic::AtomicBool::new(false));
    arm.stop_on(flag.clone());
    let start = arm.measured_cp().unwrap();
    let goal = Vector3::new(150.0, 80.0, 30.0);
    let stopper = {
        let flag = flag.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(300));
            flag.store(true, std::sync::atomic::Ordering::SeqCst);
        })
    };
    let err = arm.move_cp(&goal).unwrap_err();
    stopper.join().unwrap();
    assert_eq!(err, ArmError::Interrupted);
    // Stopped part-way, and the firmware's goal is where it stopped: it holds there.
    let here = arm.measured_cp().unwrap();
    assert!(
        (here - start).norm() > 5.0 && (here - goal).norm() > 5.0,
        "{here}"
    );
    let held = arm.link_mut().goal_js().unwrap();
    let measured = arm.link_mut().measured_js().unwrap().position;
    assert!(
        (held - measured).abs().max() < 0.05,
        "goal {held} measured {measured}"
    );
    // And nothing moves any more.
    assert!(matches!(arm.move_cp(&goal), Err(ArmError::Stopped(_))));
    assert!(matches!(arm.open_gripper(), Err(ArmError::Stopped(_))));
}

#[test]
fn a_timed_trajectory_passes_its_points_at_their_times_and_too_fast_or_out_of_limits_is_refused() {
    let (mut arm, fw, clock) = sim_arm(ArmModel::hephaestus(), &[]);
    let a = JointVector::new(0.3, 0.4, -0.2);
    let b = JointVector::new(0.6, 0.2, -0.4);
    let traj = arm.plan_timed(&[a, b], &[2.0, 3.5]).unwrap();
    assert_eq!(traj.waypoint_times(), vec![0.0, 2.0, 3.5]);
    let t0 = clock.now_secs();
    let report = arm.follow_timed(&traj).unwrap();
    assert!((report.via_s[0] - 2.0).abs() < 1e-9, "{:?}", report.via_s);
    assert!(clock.now_secs() - t0 >= 3.5);
    assert!((fw.lock().unwrap().true_position() - b).norm() < 1f64.to_radians());
    // Half a turn of the base in 0.1 s: far past its 150°/s.
    let fast = arm.plan_timed(&[JointVector::new(-1.5, 0.2, -0.4)], &[0.1]);
    assert!(
        matches!(
            fast,
            Err(ArmError::Motion(hephaestus_motion::MotionError::BeyondLimits {
                joint: 0,
                ..
            }))
        ),
        "{fast:?}"
    );
    let beyond = arm.plan_timed(&[JointVector::new(0.0, 0.0, 9.0)], &[5.0]);
    assert!(matches!(beyond, Err(ArmError::OutsideLimits(_))), "{beyond:?}");
    for times in [&[0.0][..], &[-1.0][..], &[f64::NAN][..]] {
        assert!(arm.plan_timed(&[a], times).is_err(), "{times:?}");
    }
    // Nothing refused moved the arm.
    assert!((fw.lock().unwrap().true_position() - b).norm() < 1f64.to_radians());
}

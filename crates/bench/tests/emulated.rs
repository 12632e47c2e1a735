//! The bench's real entry points — the arm opened from a link spec, the network camera, the
//! calibration from its frames, the sort — against the emulated workstation started in this
//! process (its firmware over UDP and its camera over HTTP on the loopback), judged by the
//! world's truth. The simulated sort (`hephaestus-scenario`) runs the same driver; this runs the
//! path a user's real bench takes.
#![allow(clippy::unwrap_used)]

mod common;

use common::{calibrate, http, post};

use std::time::Duration;

use hephaestus_bench::{Calibration, sort};
use hephaestus_config::Config;
use hephaestus_link::LinkSpec;
use hephaestus_sim::FaultPlan;
use hephaestus_webcam::CameraSource;
use hephaestus_workstation::{Workstation, WorkstationOptions};
use serde_json::Value;

#[test]
#[ignore = "the wall clock: about 15 s (run by CI with --include-ignored)"]
fn the_bench_sorts_the_emulated_workstation_through_its_real_entry_points() {
    let config = Config::default();
    let station = Workstation::spawn(WorkstationOptions {
        udp: "127.0.0.1:0".into(),
        http: "127.0.0.1:0".into(),
        seed: 5,
        model: config.arm_model().unwrap(),
        faults: FaultPlan::new(&[], 5),
        bins: config.sorter.bins_on_table(),
        board_to_robot: None,
        zero_error: Default::default(),
    })
    .unwrap();
    let http_addr = station.http_addr();
    let source = CameraSource::Url(format!("http://{http_addr}/frame.jpg"));
    let calibration = calibrate(http_addr, &source, &config);
    post(http_addr, "/balls?n=2&seed=3");
    let link: LinkSpec = format!("udp://{}", station.udp_addr()).parse().unwrap();
    let report = sort(&config, &link, &source, calibration, None, &mut ()).unwrap();
    assert!(report.success(), "{report:?}");
    assert_eq!((report.sorted, report.total), (2, 2), "{report:?}");
    // The world's word, not the sorter's: each ball in its own colour's bin.
    let (status, body) = http(http_addr, "GET", "/truth");
    assert_eq!(status, 200);
    let truth: Value = serde_json::from_slice(&body).unwrap();
    let balls = truth["balls"].as_array().unwrap();
    assert_eq!(balls.len(), 2);
    for b in balls {
        assert_eq!(b["in_bin"], b["color"], "{truth}");
    }
}

#[test]
fn a_bench_that_is_not_there_is_an_error_before_anything_moves() {
    let config = Config::default();
    let (camera, pose) = hephaestus_sim::mounted_camera(hephaestus_sim::FrameSize::Svga);
    let calibration = Calibration { camera, pose };
    // No camera answers here: the camera opens first, so the arm (nothing there either) is
    // never reached.
    let source = CameraSource::Url("http://127.0.0.1:9/frame.jpg".into());
    let link: LinkSpec = "udp://127.0.0.1:9".parse().unwrap();
    let err = sort(&config, &link, &source, calibration, None, &mut ()).unwrap_err();
    assert!(matches!(err, hephaestus_bench::BenchError::Camera(_)), "{err}");
    // The servo bus has no gripper by default: refused before the camera or the bus opens.
    let bus: LinkSpec = "lx224:/dev/null".parse().unwrap();
    let err = sort(&config, &bus, &source, calibration, None, &mut ()).unwrap_err();
    assert!(
        matches!(err, hephaestus_bench::BenchError::CannotGrasp { .. }),
        "{err}"
    );
}

/// The configured arm on its emulated firmware, in this process on virtual time.
fn emulated_arm(config: &Config) -> hephaestus_arm::Arm<impl hephaestus_link::ArmLink + use<>> {
    use hephaestus_link::{PacketLink, RetryPolicy, VirtualClock};
    use hephaestus_sim::{FirmwareTransport, VirtualFirmware};
    use std::sync::{Arc, Mutex};
    let model = config.arm_model().unwrap();
    let clock = Arc::new(VirtualClock::new());
    let firmware = Arc::new(Mutex::new(VirtualFirmware::new(
        model.limits(),
        model.to_actuator(&model.homing_pose()),
        Duration::ZERO,
        FaultPlan::new(&[], 1),
    )));
    let link = PacketLink::new(
        FirmwareTransport::new(firmware, clock.clone()),
        model.actuator_limits(),
        RetryPolicy::default(),
    );
    hephaestus_arm::Arm::new(model, link, clock, Default::default())
}

#[test]
fn a_jog_moves_the_tool_by_its_step_and_a_refused_one_leaves_the_arm() {
    use hephaestus_bench::{Jog, jog};
    let mut arm = emulated_arm(&Config::default());
    arm.move_cp(&nalgebra::Vector3::new(120.0, 0.0, 80.0)).unwrap();
    let before = arm.measured_cp().unwrap();
    jog(
        &mut arm,
        Jog::Tool {
            axis: 0,
            step_mm: 5.0,
        },
    )
    .unwrap();
    let after = arm.measured_cp().unwrap();
    assert!(
        (after - before - nalgebra::Vector3::new(5.0, 0.0, 0.0)).norm() < 0.3,
        "{before} → {after}"
    );
    // The base far past its limit: refused before anything moves.
    let q = arm.measured_jp().unwrap();
    let err = jog(
        &mut arm,
        Jog::Joint {
            joint: 0,
            step_rad: 4.0,
        },
    )
    .unwrap_err();
    assert!(err.is_refusal(), "{err}");
    let moved = (arm.measured_jp().unwrap() - q).norm();
    assert!(moved < 0.2_f64.to_radians(), "moved {moved} rad");
    // And the arm still moves afterwards.
    jog(
        &mut arm,
        Jog::Tool {
            axis: 2,
            step_mm: -5.0,
        },
    )
    .unwrap();
}

#[test]
fn teaching_writes_where_the_tool_is_into_the_config_keeping_its_comments() {
    use hephaestus_bench::{Taught, teach};

    let config = Config::default();
    let mut arm = emulated_arm(&config);
    arm.move_cp(&nalgebra::Vector3::new(120.0, -150.0, 75.0)).unwrap();

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hephaestus.toml");
    let text = format!("# my bench\n{}", config.to_toml_string());
    std::fs::write(&path, &text).unwrap();
    let lesson = teach(&mut arm, &path, &Taught::Bin("red".into())).unwrap();
    assert_eq!(lesson.key, "sorter.bins[red].drop_mm");
    assert_eq!(lesson.config, path);
    let p = lesson.position_mm;
    assert!(
        (p[0] - 120.0).abs() < 0.5 && (p[1] + 150.0).abs() < 0.5 && (p[2] - 75.0).abs() < 0.5,
        "{p:?}"
    );
    let written = std::fs::read_to_string(&path).unwrap();
    assert!(written.starts_with("# my bench\n"), "{written}");
    let loaded = Config::load(&path).unwrap();
    // Stored to the hundredth of a millimetre.
    let stored = loaded.sorter.bin("red").unwrap().drop_mm;
    assert!(
        (0..3).all(|i| (stored[i] - p[i]).abs() <= 0.005),
        "{stored:?} vs {p:?}"
    );
    // A home the loader would refuse is not written: the file stays as it was.
    arm.move_cp(&nalgebra::Vector3::new(100.0, 0.0, 140.0)).unwrap();
    let before = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, before.replace("timeout_s = 600.0", "timeout_s = -1.0")).unwrap();
    assert!(teach(&mut arm, &path, &Taught::Home).is_err());
    assert!(
        std::fs::read_to_string(&path)
            .unwrap()
            .contains("timeout_s = -1.0")
    );
}

//! The console's "Calibrate by the camera" step on the simulated bench: its person puts a ball
//! into the gripper when asked, the arm visits its poses, the fit goes into the configuration
//! file and is used from then on. A real bench's console asks for the ball held first.

#![allow(clippy::unwrap_used)]

mod common;

use common::{Setup, bench};

#[test]
#[ignore = "runs on the wall clock: about a minute"]
fn the_console_calibrates_the_arm_by_the_camera_and_saves_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hephaestus.toml");
    std::fs::write(&path, hephaestus_config::Config::default().to_commented_toml()).unwrap();
    let b = bench(Setup {
        config_path: Some(path.clone()),
        calibrate: true,
        ..Setup::default()
    });
    // Bad bodies are refused before the arm moves.
    assert_eq!(b.post("/api/board/camera", "a", r#"{"poses": 2}"#).status, 400);
    assert_eq!(
        b.post("/api/board/camera", "a", r#"{"colour": "red"}"#).status,
        400
    );
    let answer = b.post("/api/board/camera", "a", r#"{"offsets": true}"#);
    assert_eq!(answer.status, 200, "{}", answer.text());
    let r = answer.json();
    common::Documented::read().check("POST /api/board/camera", &answer);
    assert_eq!(r["poses"].as_array().unwrap().len(), 12, "{r}");
    assert_eq!(r["written"].as_str(), Some(path.to_str().unwrap()), "{r}");
    // This bench's board lies where the configuration says and its servos' zero is right: the
    // fit finds nothing much to change.
    let fit = &r["fit"];
    let moved: Vec<f64> = fit["board_moved_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(moved.iter().all(|m| m.abs() < 2.0), "{fit}");
    let zero: Vec<f64> = fit["offsets_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(zero.iter().all(|z| z.abs() < 0.4), "{fit}");
    let saved = hephaestus_config::Config::load(&path).unwrap();
    assert_eq!(
        saved.arm.joints[1].offset_deg,
        (zero[1] * 1000.0).round() / 1000.0
    );
    // The page was told as it went.
    let narrative = b.state()["sort"]["narrative"].to_string();
    assert!(narrative.contains("the board: moved"), "{narrative}");
}

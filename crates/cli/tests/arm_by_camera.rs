//! `calibrate arm-by-camera` across process boundaries: the emulated workstation with its board
//! put down elsewhere than the configuration says and its servos' zero off (as after a bad
//! re-homing), calibrated by the real commands, its person's hand putting a ball into the
//! gripper when asked; then the sort that the fit makes work, and the one that misses without
//! it. The world's `/truth` judges.
#![allow(clippy::unwrap_used)]

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::station::{Station, calibrate, post, station, truth, world};
use common::{bin, json, s, scratch};
use serde_json::Value;

/// The board moved by (12, −7) mm and 3°, the servos' zero off by (2°, −1.5°, 1°).
const FAULTS: [&str; 4] = ["--board-at", "12,-7,3", "--offsets-deg", "2,-1.5,1"];

/// `calibrate arm-by-camera` on `st` with the calibration in `dir` and the configuration
/// `config`: asked for a ball, the person puts one in (when `ball`) and presses Enter; as each
/// pose is announced `on_pose(pid, pose, [x, y, z])` runs. Its output, within bounded waits.
fn arm_by_camera(
    st: &Station,
    dir: &Path,
    config: &Path,
    extra: &[&str],
    ball: bool,
    mut on_pose: impl FnMut(u32, usize, [f64; 3]),
) -> Output {
    let frame = format!("{}/frame.jpg", st.http);
    let mut child = bin()
        .args([
            "--config",
            s(config),
            "calibrate",
            "arm-by-camera",
            "--link",
            &st.udp,
            "--camera-url",
            &frame,
        ])
        .args([
            "--camera",
            s(&dir.join("camera.toml")),
            "--extrinsics",
            s(&dir.join("extrinsics.toml")),
            "--json",
        ])
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let (lines, said) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = lines.send(line);
        }
    });
    let mut stdin = child.stdin.take();
    let mut text = String::new();
    let deadline = Instant::now() + Duration::from_secs(180);
    loop {
        match said.recv_timeout(Duration::from_millis(200)) {
            Ok(line) => {
                if line.contains("into the open gripper") {
                    if ball {
                        post(st, "/gripper/ball?color=red");
                    }
                    if let Some(mut i) = stdin.take() {
                        i.write_all(b"\n").unwrap();
                    }
                }
                if let Some((k, at)) = announced(&line) {
                    on_pose(pid, k, at);
                }
                text += &line;
                text.push('\n');
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        assert!(Instant::now() < deadline, "arm-by-camera did not end: {text}");
    }
    reader.join().unwrap();
    let mut out = child.wait_with_output().unwrap();
    out.stderr = text.into_bytes();
    out
}

/// `pose K of N…: (X, Y, Z) mm`: K and the point.
fn announced(line: &str) -> Option<(usize, [f64; 3])> {
    let rest = line.strip_prefix("pose ")?;
    let k = rest.split_whitespace().next()?.parse().ok()?;
    let inside = rest.split_once('(')?.1.rsplit_once(')')?.0;
    let inside = inside.strip_prefix("a probe): (").unwrap_or(inside);
    let v: Vec<f64> = inside.split(',').filter_map(|v| v.trim().parse().ok()).collect();
    Some((k, v.try_into().ok()?))
}

fn err(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The `[[arm.joints]]` offsets (degrees) of the configuration at `path`.
fn offsets(path: &Path) -> Vec<f64> {
    let v: toml::Value = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["arm"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j["offset_deg"].as_float().unwrap())
        .collect()
}

/// A sort on `st` with the configuration `config`, through the real link and camera client.
fn sort(st: &Station, dir: &Path, config: &Path) -> Output {
    let frame = format!("{}/frame.jpg", st.http);
    let (camera, extrinsics) = (dir.join("camera.toml"), dir.join("extrinsics.toml"));
    let args = [
        "--config",
        s(config),
        "sort",
        "--link",
        &st.udp,
        "--camera-url",
        &frame,
        "--camera",
        s(&camera),
        "--extrinsics",
        s(&extrinsics),
        "--json",
    ];
    common::run_within(&args, |_| (), Duration::from_secs(300))
}

#[test]
#[ignore = "runs on the wall clock: a few minutes"]
fn the_camera_calibrates_the_arm_and_the_sort_then_works() {
    let dir = scratch("arm-by-camera");
    let st = station(&FAULTS);
    calibrate(&st, &dir);
    let config = dir.join("hephaestus.toml");
    let out = bin().arg("config").output().unwrap();
    std::fs::write(&config, &out.stdout).unwrap();
    let before = std::fs::read(&config).unwrap();
    let unchanged = || assert_eq!(std::fs::read(&config).unwrap(), before, "nothing written");

    // No ball put in: said at the first poses, nothing written.
    let out = arm_by_camera(&st, &dir, &config, &[], false, |_, _, _| ());
    assert_eq!(out.status.code(), Some(3), "{}", err(&out));
    assert!(
        err(&out).contains("no red ball seen in the gripper"),
        "{}",
        err(&out)
    );
    unchanged();

    // The camera uncalibrated: its files are not there.
    let out = bin()
        .args([
            "--config",
            s(&config),
            "calibrate",
            "arm-by-camera",
            "--link",
            &st.udp,
            "--camera-url",
            "http://127.0.0.1:9/f.jpg",
        ])
        .args([
            "--camera",
            s(&dir.join("none.toml")),
            "--extrinsics",
            s(&dir.join("extrinsics.toml")),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", err(&out));
    assert!(err(&out).contains("none.toml"), "{}", err(&out));

    // Ctrl-C at the third pose: the arm stops, nothing written, 130.
    let out = arm_by_camera(&st, &dir, &config, &[], true, |pid, k, _| {
        if k == 3 {
            nix::sys::signal::kill(
                nix::unistd::Pid::from_raw(pid as i32),
                nix::sys::signal::Signal::SIGINT,
            )
            .unwrap();
        }
    });
    assert_eq!(out.status.code(), Some(130), "{}", err(&out));
    unchanged();
    post(&st, "/gripper/empty");

    // The ball taken out of the gripper midway: found gone, nothing written.
    let out = arm_by_camera(&st, &dir, &config, &["--offsets"], true, |_, k, _| {
        if k == 8 {
            post(&st, "/gripper/empty");
        }
    });
    assert_eq!(out.status.code(), Some(3), "{}", err(&out));
    assert!(err(&out).contains("gone from the gripper"), "{}", err(&out));
    unchanged();

    // A hand in view at pose 9, holding another red ball where the held one was: that sighting
    // is left out and named; the fit holds and is written.
    let out = arm_by_camera(
        &st,
        &dir,
        &config,
        &["--offsets"],
        true,
        |_, k, [x, y, z]| match k {
            9 => post(&st, &format!("/hand?x={x}&y={y}&z={z}&color=red")),
            10 => post(&st, "/hand?away"),
            _ => {}
        },
    );
    assert!(out.status.success(), "{}", err(&out));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let poses = report["poses"].as_array().unwrap();
    let left: Vec<u64> = poses
        .iter()
        .filter(|p| !p["left_out"].is_null())
        .map(|p| p["pose"].as_u64().unwrap())
        .collect();
    assert_eq!(left, [9], "{report}");
    post(&st, "/gripper/empty");
    // The shoulder's and elbow's zero within 0.2° of the truth (about three standard errors);
    // the base's, which the camera cannot tell from the board's yaw, as it was.
    let fitted = offsets(&config);
    assert_eq!(fitted[0], 0.0);
    assert!(
        (fitted[1] + 1.5).abs() < 0.2 && (fitted[2] - 1.0).abs() < 0.2,
        "{fitted:?}: {}",
        report["fit"]
    );

    // Balls on the board located through the fit where they are, in the arm's frame (the
    // truth turned by the base's zero error, which the fit gave to the board).
    post(&st, "/balls?n=4&seed=3");
    // The arm folded aside, out of the camera's view.
    json(&["arm", "--link", &st.udp, "home", "--json"]);
    let shot = dir.join("balls.png");
    json(&[
        "camera",
        "capture",
        "--camera-url",
        &format!("{}/frame.jpg", st.http),
        "--once",
        s(&shot),
        "--json",
    ]);
    let seen = json(&[
        "--config",
        s(&config),
        "detect",
        s(&shot),
        "--camera",
        s(&dir.join("camera.toml")),
        "--extrinsics",
        s(&dir.join("extrinsics.toml")),
        "--json",
    ]);
    let turn = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), 2f64.to_radians());
    let balls = truth(&st);
    assert_eq!(seen["balls"].as_array().unwrap().len(), 4, "{seen}");
    for b in seen["balls"].as_array().unwrap() {
        let at: Vec<f64> = b["robot_mm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let at = nalgebra::Vector3::new(at[0], at[1], at[2]);
        let nearest = balls
            .iter()
            .map(|t| {
                let p: Vec<f64> = t["position_mm"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                (turn * nalgebra::Vector3::new(p[0], p[1], p[2]) - at).norm()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 1.5,
            "a ball located {nearest:.2} mm from where it is: {b}"
        );
    }

    // The sort with the fitted configuration puts every ball in its bin.
    let out = sort(&st, &dir, &config);
    assert!(out.status.success(), "{}", err(&out));
    for b in truth(&st) {
        assert_eq!(b["in_bin"], b["color"], "{}", world(&st));
    }
    drop(st);

    // The same bench with the configuration as it came: the same sort misses.
    let st = station(&FAULTS);
    post(&st, "/balls?n=4&seed=3");
    let default = dir.join("default.toml");
    std::fs::write(&default, &before).unwrap();
    let out = sort(&st, &dir, &default);
    assert_eq!(out.status.code(), Some(3), "{}", err(&out));
    assert!(truth(&st).iter().any(|b| b["in_bin"] != b["color"]));
}

#[test]
fn bad_arguments_are_refused_before_anything_moves() {
    let dir = scratch("arm-by-camera-args");
    let config = dir.join("h.toml");
    std::fs::write(&config, bin().arg("config").output().unwrap().stdout).unwrap();
    let frames = [
        "--camera-url",
        "http://127.0.0.1:9/f.jpg",
        "--camera",
        "c.toml",
        "--extrinsics",
        "e.toml",
    ];
    let run = |args: &[&str]| bin().args(args).output().unwrap();
    let by_camera = [
        "--config",
        s(&config),
        "calibrate",
        "arm-by-camera",
        "--link",
        "udp://127.0.0.1:9",
    ];
    let no_camera: Vec<&str> = by_camera
        .iter()
        .copied()
        .chain(["--camera", "c.toml", "--extrinsics", "e.toml"])
        .collect();
    let few_poses: Vec<&str> = by_camera
        .iter()
        .copied()
        .chain(frames)
        .chain(["--poses", "3"])
        .collect();
    let world = [
        "emulate",
        "--udp",
        "127.0.0.1:0",
        "--world",
        "--camera-http",
        "127.0.0.1:0",
    ];
    let two: Vec<&str> = world.iter().copied().chain(["--offsets-deg", "1,2"]).collect();
    let nan: Vec<&str> = world.iter().copied().chain(["--board-at", "1,nan,3"]).collect();
    let cases: [(&[&str], &str); 5] = [
        (&no_camera, "--camera-"),
        (&few_poses, "--poses"),
        (
            &["emulate", "--udp", "127.0.0.1:0", "--board-at", "1,2,3"],
            "--world",
        ),
        (&two, "three numbers"),
        (&nan, "finite"),
    ];
    for (args, said) in cases {
        let out = run(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", err(&out));
        assert!(err(&out).contains(said), "{args:?}: {}", err(&out));
    }
    // Without --config there is no file to write the fit into: said before the arm is opened.
    let mut args = vec!["calibrate", "arm-by-camera", "--link", "udp://127.0.0.1:9"];
    args.extend(frames);
    let out = run(&args);
    assert_eq!(out.status.code(), Some(2), "{}", err(&out));
    assert!(err(&out).contains("--config"), "{}", err(&out));
}

//! The real path end to end: `emulate --world` in a child process is the workstation (firmware
//! over UDP, camera over HTTP), and the commands a user runs on a real bench run unchanged
//! against it, each in its own process: photos with `camera capture`, `calibrate intrinsics`
//! and `extrinsics`, then `sort --link udp://… --camera-url …`; the world's `/truth` judges.
#![allow(clippy::unwrap_used)]

mod common;

use common::station::{Station, calibrate, http, post, station, truth};
use common::{json, run, s, scratch};

use std::io::Write;
use std::path::Path;
use std::time::Duration;

use nix::sys::signal::Signal;
use serde_json::Value;

/// `sort` on `station` through the real link and camera client, with the calibration in `dir`.
fn sort_args(station: &Station, dir: &Path) -> Vec<String> {
    let frame = format!("{}/frame.jpg", station.http);
    [
        "sort",
        "--link",
        &station.udp,
        "--camera-url",
        &frame,
        "--camera",
        s(&dir.join("camera.toml")),
        "--extrinsics",
        s(&dir.join("extrinsics.toml")),
        "--json",
    ]
    .map(str::to_owned)
    .to_vec()
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

#[test]
#[ignore = "runs on the wall clock: about a minute"]
fn the_real_commands_sort_the_emulated_workstation() {
    let dir = scratch("workstation");
    let healthy = station(&[]);
    calibrate(&healthy, &dir);
    post(&healthy, "/balls?n=4&seed=3");
    assert!(truth(&healthy).iter().all(|b| b["in_bin"].is_null()));
    let args = sort_args(&healthy, &dir);
    let out = common::run_within(&strs(&args), |_| (), Duration::from_secs(240));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["sorted"], 4, "{report}");
    // The world's word, not the sorter's: every ball in its own colour's bin.
    let balls = truth(&healthy);
    assert_eq!(balls.len(), 4);
    for b in &balls {
        assert_eq!(b["in_bin"], b["color"], "{balls:?}");
    }

    // Ctrl-C part-way through a sort: the arm holds where it is, the report so far is printed,
    // and the command exits 130.
    post(&healthy, "/balls?n=2&seed=8");
    let out = common::signalled(
        &strs(&args),
        Duration::from_secs(4),
        Signal::SIGINT,
        Duration::from_secs(20),
    );
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        report["stop_reason"].as_str().unwrap().contains("interrupted"),
        "{report}"
    );
    let left = truth(&healthy).iter().filter(|b| b["in_bin"].is_null()).count();
    assert!(left >= 1, "a sort stopped after 4 s has not put both balls away");
    drop(healthy);

    // The same bench with the shoulder's servo gone silent: the first move stops the arm
    // where it is, with the reason, and no ball has moved.
    let faulty = station(&["--fault", "silent:2"]);
    post(&faulty, "/balls?n=2&seed=4");
    let before = truth(&faulty);
    let out = common::run_within(&strs(&sort_args(&faulty, &dir)), |_| (), Duration::from_secs(60));
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(said.contains("joint 2 (shoulder)"), "{said}");
    assert_eq!(truth(&faulty), before);
}

#[test]
fn the_workstation_serves_its_camera_and_controls() {
    let st = station(&[]);
    let (status, jpeg) = http(&st, "GET", "/frame.jpg");
    assert_eq!(status, 200);
    let table = image::load_from_memory(&jpeg).unwrap().to_rgb8();
    assert_eq!(table.dimensions(), (800, 600));
    // Held up, the board fills the view in gray; on the table again, the workspace is back.
    post(&st, "/board?pose=random");
    let held = image::load_from_memory(&http(&st, "GET", "/frame.jpg").1)
        .unwrap()
        .to_rgb8();
    let colourful = |img: &image::RgbImage| {
        img.pixels()
            .filter(|p| p[0].abs_diff(p[1]) > 25 || p[1].abs_diff(p[2]) > 25)
            .count()
    };
    assert!(colourful(&table) > 2000 && colourful(&held) < 200);
    // `camera capture` checks each shot for the board and says what is still uncovered.
    let dir = scratch("station-capture");
    let frame = format!("{}/frame.jpg", st.http);
    let shots = json(&[
        "camera",
        "capture",
        "--camera-url",
        &frame,
        "--out",
        s(&dir),
        "--count",
        "2",
        "--interval",
        "0",
        "--json",
    ]);
    assert_eq!(shots["with_board"], 2, "{shots}");
    assert_eq!(shots["photos"][0]["board"]["corners"], 54, "{shots}");
    assert!(!shots["uncovered"].as_array().unwrap().is_empty());
    assert!(dir.join("photo-002.png").is_file());
    // A second series into the same folder goes on from the last photo, overwriting none.
    let first = std::fs::read(dir.join("photo-001.png")).unwrap();
    let again = json(&[
        "camera",
        "capture",
        "--camera-url",
        &frame,
        "--out",
        s(&dir),
        "--count",
        "1",
        "--interval",
        "0",
        "--json",
    ]);
    assert!(
        again["photos"][0]["file"]
            .as_str()
            .unwrap()
            .ends_with("photo-003.png"),
        "{again}"
    );
    assert_eq!(std::fs::read(dir.join("photo-001.png")).unwrap(), first);
    // One photo per Enter, until q: two keys, two photos, numbered on.
    let mut child = common::bin()
        .args([
            "camera",
            "capture",
            "--camera-url",
            &frame,
            "--out",
            s(&dir),
            "--on-enter",
            "--json",
        ])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(b"\n\nq\n").unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let cued: Value = serde_json::from_slice(&out.stdout).unwrap();
    let files: Vec<_> = cued["photos"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["file"].as_str().unwrap())
        .collect();
    assert_eq!(files.len(), 2, "{cued}");
    assert!(
        files[0].ends_with("photo-004.png") && files[1].ends_with("photo-005.png"),
        "{cued}"
    );
    post(&st, "/board?pose=table");
    // Balls go down only when asked, clear of each other.
    assert!(truth(&st).is_empty());
    post(&st, "/balls?n=3&seed=2");
    post(&st, "/balls?n=2&seed=5");
    let balls = truth(&st);
    assert_eq!(balls.len(), 5);
    for (i, a) in balls.iter().enumerate() {
        for b in &balls[i + 1..] {
            let (p, q) = (&a["position_mm"], &b["position_mm"]);
            let d = (0..3)
                .map(|k| (p[k].as_f64().unwrap() - q[k].as_f64().unwrap()).powi(2))
                .sum::<f64>();
            assert!(d.sqrt() >= 24.0, "{balls:?}");
        }
    }
    // Wrong requests get the status that says so.
    assert_eq!(http(&st, "POST", "/balls?n=0").0, 400);
    assert_eq!(http(&st, "POST", "/balls?n=3&seed=x").0, 400);
    assert_eq!(http(&st, "POST", "/board?pose=sideways").0, 400);
    assert_eq!(http(&st, "GET", "/balls").0, 405);
    assert_eq!(http(&st, "GET", "/nothing").0, 404);
}

#[test]
fn cameras_that_are_not_there_are_one_clear_line() {
    // Whatever this machine has: one document listing the capture devices (each with its
    // formats), never a failure for having none.
    let listed = json(&["camera", "list", "--json"]);
    for camera in listed["cameras"].as_array().unwrap() {
        assert!(
            camera["path"].is_string() || camera["error"].is_string(),
            "{camera}"
        );
    }
    // Nothing listens on port 9 of this machine.
    let out = run(&[
        "camera",
        "capture",
        "--camera-url",
        "http://127.0.0.1:9/frame.jpg",
        "--once",
        "x.png",
    ]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("127.0.0.1:9") && err.lines().count() == 1, "{err}");
    // A file that is no webcam has no controls: one line, exit 3; a setting that is not
    // KEY=VALUE is bad input.
    let out = run(&["camera", "controls", "--camera-device", "/dev/null"]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/dev/null is not a video capture device") && err.lines().count() == 1,
        "{err}"
    );
    let out = run(&[
        "camera",
        "controls",
        "--camera-device",
        "/dev/null",
        "--set",
        "gain",
    ]);
    assert_eq!(out.status.code(), Some(2));
    // A malformed URL is bad input (2), not a camera that did not answer (3).
    for url in ["http://[::1", "http://127.0.0.1:99999/x", "ftp://camera/x"] {
        let out = run(&["camera", "capture", "--camera-url", url, "--once", "x.png"]);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{url}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let out = run(&[
        "camera",
        "capture",
        "--camera-device",
        "/dev/null/video9",
        "--once",
        "x.png",
    ]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(&[
        "camera",
        "capture",
        "--camera-url",
        "http://127.0.0.1:9/f.jpg",
        "--size",
        "0x600",
        "--once",
        "x.png",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

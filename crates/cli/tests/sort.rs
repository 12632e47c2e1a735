//! The main job from the command line: `sort` in simulation, and `sim-eval`.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

mod common;

use common::run;

use serde_json::Value;

#[test]
fn sort_in_simulation_puts_every_ball_in_its_bin() {
    let scratch = common::scratch("sort-plots");
    let plots = scratch.join("plots");
    let out = run(&[
        "sort",
        "--seed",
        "3",
        "--json",
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    // The plots of the sort, each a picture of the size reported.
    let files = v["plots"].as_array().unwrap();
    let names: Vec<&str> = files
        .iter()
        .map(|f| {
            std::path::Path::new(f["path"].as_str().unwrap())
                .file_name()
                .unwrap()
                .to_str()
                .unwrap()
        })
        .collect();
    assert_eq!(
        names,
        [
            "joints.png",
            "tool.png",
            "workspace.png",
            "camera.png",
            "time.png",
            "scene.png",
            "trajectory.csv"
        ]
    );
    // The data behind joints.png: a header and a row a sample, planned and measured.
    let csv = std::fs::read_to_string(files[6]["path"].as_str().unwrap()).unwrap();
    assert!(
        csv.lines().count() > 100 && csv.lines().next().unwrap().starts_with("t"),
        "{csv:.200}"
    );
    for f in &files[..6] {
        let img = image::open(f["path"].as_str().unwrap()).unwrap();
        assert_eq!(
            (img.width() as u64, img.height() as u64),
            (f["width"].as_u64().unwrap(), f["height"].as_u64().unwrap())
        );
        assert!(img.to_rgb8().pixels().any(|p| p.0 != [255, 255, 255]));
    }
    assert_eq!(v["seed"], 3);
    assert_eq!(v["total"], 4);
    assert_eq!(v["sorted"], 4);
    // The arm's time per ball, and the least the same decisions could take, by part.
    let (per_ball, bound) = (
        v["arm_time_per_ball_s"].as_f64().unwrap(),
        v["bound_s_per_ball"].as_f64().unwrap(),
    );
    assert!(
        bound > 0.5 && bound < per_ball,
        "{bound} s bound, {per_ball} s taken"
    );
    assert_eq!(v["time"]["balls"].as_array().unwrap().len(), 4);
    assert_eq!(v["time"]["bound"]["waiting_s"], 0.0);
    for b in v["balls"].as_array().unwrap() {
        assert_eq!(b["sorted"], true);
        assert_eq!(b["bin"], b["color"]);
        assert!(b["error"].is_null());
        assert_eq!(b["start_mm"].as_array().unwrap().len(), 2);
    }
    assert!(v["sim_time_s"].as_f64().unwrap() > v["wall_time_s"].as_f64().unwrap());
}

#[test]
fn sort_prints_a_line_per_ball() {
    let out = run(&[
        "sort",
        "--seed",
        "2",
        "--balls",
        "2",
        "--colors",
        "red,green",
        "--lighting",
        "dim",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("red     ball from") && text.contains("→ red bin"),
        "{text}"
    );
    assert!(text.contains("sorted 2/2"), "{text}");
}

#[test]
fn sort_with_1080p_frames_sees_them_whole() {
    let scratch = common::scratch("sort-1080");
    let plots = scratch.join("plots");
    let out = run(&[
        "sort",
        "--frame",
        "1920x1080",
        "--balls",
        "2",
        "--json",
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((v["total"].as_u64(), v["sorted"].as_u64()), (Some(2), Some(2)));
    // What the camera saw is a 1080p frame, its balls found with the filter mapped to it.
    let camera = image::open(plots.join("camera.png")).unwrap();
    assert_eq!((camera.width(), camera.height()), (1920, 1080));
    assert_eq!(run(&["sort", "--frame", "640x480"]).status.code(), Some(2));
}

/// A bin moved in the configuration is where the simulated world stands it and where the
/// sorter drops into it: one bin table (before, the world kept its built-in bins and yellow was
/// "never sorted").
#[test]
fn a_bin_moved_in_the_config_is_moved_in_the_world_too() {
    let dir = common::scratch("moved-bin");
    let config = dir.join("hephaestus.toml");
    let built_in = run(&["config"]);
    assert!(built_in.status.success());
    let text = String::from_utf8(built_in.stdout).unwrap();
    // The yellow bin from beside the red one to 50 mm further out along the table's edge.
    let moved = text.replacen(
        "drop_mm = [25.0, -140.0, 70.0]",
        "drop_mm = [25.0, -190.0, 70.0]",
        1,
    );
    assert_ne!(
        moved, text,
        "the built-in yellow bin is where this test expects it"
    );
    std::fs::write(&config, moved).unwrap();
    let out = run(&["--config", common::s(&config), "sort", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["sorted"].as_u64(), v["total"].as_u64()),
        (Some(4), Some(4)),
        "{v}"
    );
    let yellow = v["balls"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["color"] == "yellow")
        .unwrap();
    assert_eq!(yellow["bin"], "yellow", "{yellow}");
}

#[test]
fn bad_sort_requests_exit_2() {
    assert_eq!(run(&["sort", "--colors", "blue"]).status.code(), Some(2));
    assert_eq!(run(&["sort", "--balls", "0"]).status.code(), Some(2));
    assert_eq!(run(&["sim-eval", "--scenes", "0"]).status.code(), Some(2));
}

#[test]
fn sim_eval_reports_its_success_rate() {
    let out = run(&[
        "sim-eval", "--scenes", "3", "--seed", "9", "--jobs", "2", "--json",
    ]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["scenes"], 3);
    let (sorted, reachable) = (v["sorted"].as_f64().unwrap(), v["reachable"].as_f64().unwrap());
    assert!(reachable >= 1.0, "{v}");
    assert_eq!(v["success_rate"].as_f64().unwrap(), sorted / reachable);
    assert!(v["failures"].is_array());
    assert_eq!(out.status.success(), v["failures"].as_array().unwrap().is_empty());
}

/// A calibration for the real-arm mode's tests: a fisheye camera 390 mm above the board.
fn calibration_files(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf) {
    std::fs::create_dir_all(dir).unwrap();
    let cam = dir.join("camera.toml");
    std::fs::write(
        &cam,
        "model = \"fisheye\"\nimage_size = [800, 600]\nfx = 540.0\nfy = 540.0\ncx = 400.0\ncy = 300.0\ndistortion = [-0.05, 0.01, 0.0, 0.0]\n",
    )
    .unwrap();
    let ext = dir.join("extrinsics.toml");
    std::fs::write(
        &ext,
        "rotation = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]\ntranslation_mm = [-100.0, 60.0, 390.0]\ncamera_in_board_mm = [100.0, 60.0, 390.0]\nrms_px = 0.3\n",
    )
    .unwrap();
    (cam, ext)
}

#[test]
fn real_arm_mode_opens_the_webcam_before_the_arm_and_says_what_is_wrong() {
    let dir = common::scratch("sort-real");
    let (cam, ext) = calibration_files(&dir);
    let (cam, ext) = (cam.to_str().unwrap(), ext.to_str().unwrap());
    // Nothing listens on this link: reaching it would fail differently (exit 3, a link error).
    let link = "udp://127.0.0.1:9";
    let real = |device: &str| {
        run(&[
            "sort",
            "--link",
            link,
            "--camera-device",
            device,
            "--camera",
            cam,
            "--extrinsics",
            ext,
        ])
    };
    let out = real("/dev/null");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/dev/null is not a video capture device"), "{err}");
    let out = real("/dev/video-none");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot open the webcam /dev/video-none"));

    // The calibration files are read first, and a bad one is named.
    let missing = dir.join("nope.toml");
    let out = run(&[
        "sort",
        "--link",
        link,
        "--camera-device",
        "/dev/null",
        "--camera",
        missing.to_str().unwrap(),
        "--extrinsics",
        ext,
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.toml"));

    // The real mode needs all of its parts, and takes none of the simulation's.
    let out = run(&["sort", "--link", link, "--camera", cam, "--extrinsics", ext]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--camera-device"));
    let out = run(&[
        "sort",
        "--link",
        link,
        "--camera-device",
        "/dev/null",
        "--camera",
        cam,
        "--extrinsics",
        ext,
        "--seed",
        "4",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seed"));
    let out = run(&["sort", "--camera-device", "/dev/video0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--link"));
}

#[cfg(feature = "rerun")]
#[test]
fn sort_record_writes_a_recording() {
    let scratch = common::scratch("sort-record");
    let file = scratch.join("sort.rrd");
    let out = run(&[
        "sort",
        "--seed",
        "4",
        "--balls",
        "2",
        "--json",
        "--record",
        file.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let entities: Vec<&str> = v["recording"]["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_str().unwrap())
        .collect();
    for e in [
        "world/arm/links",
        "world/camera/image",
        "world/balls/true",
        "log/state",
        "joints/q2/measured",
    ] {
        assert!(entities.contains(&e), "{e}: {entities:?}");
    }
    assert!(std::fs::metadata(&file).unwrap().len() > 100_000);
    let _ = std::fs::remove_file(&file);
}

#[cfg(not(feature = "rerun"))]
#[test]
fn sort_record_without_the_feature_says_how_to_get_it() {
    let out = run(&["sort", "--record", "x.rrd"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--features rerun"), "{err}");
    assert!(!std::path::Path::new("x.rrd").exists());
}

#[test]
fn the_simulated_arm_is_the_configured_one() {
    let default = run(&["config"]);
    let text = String::from_utf8(default.stdout).unwrap();
    let slow = text.replace("max_velocity_deg_s = 150.0", "max_velocity_deg_s = 30.0");
    let scratch = common::scratch("slow-arm");
    let path = scratch.join("slow-arm.toml");
    std::fs::write(&path, slow).unwrap();
    let arm_time = |extra: &[&str]| {
        let mut args = extra.to_vec();
        args.extend(["sort", "--balls", "1", "--json"]);
        let out = run(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        v["sim_time_s"].as_f64().unwrap()
    };
    let (fast, slow) = (arm_time(&[]), arm_time(&["--config", path.to_str().unwrap()]));
    // A fifth of the speed on every joint: the moves take far longer.
    assert!(slow > 1.5 * fast, "default {fast} s, slow arm {slow} s");
    std::fs::remove_file(&path).unwrap();
}

/// SIGTERM or Ctrl-C during the simulated sort and the evaluation: the arm stops where it is,
/// the report of what was done is printed, and the exit is 130 (it was 143: no handler).
#[test]
fn a_signal_stops_the_simulated_sort_and_the_evaluation_with_their_reports() {
    use nix::sys::signal::Signal;
    use std::time::Duration;
    let out = common::signalled(
        &["sort", "--realtime", "--json"],
        Duration::from_secs(4),
        Signal::SIGTERM,
        Duration::from_secs(60),
    );
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["sorted"].as_u64().unwrap() < 4, "{v}");
    assert_eq!(v["final_state"], "stopped", "{v}");
    let out = common::signalled(
        &["sim-eval", "--scenes", "200", "--jobs", "1", "--json"],
        Duration::from_secs(3),
        Signal::SIGINT,
        Duration::from_secs(60),
    );
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["scenes"].as_u64().unwrap() < 200, "{v}");
}

#[test]
fn the_sorts_text_lists_the_pictures_it_wrote() {
    let dir = common::scratch("sort-text-plots");
    let plots = dir.join("plots");
    let out = run(&["sort", "--balls", "1", "--plots", plots.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    for name in [
        "joints.png",
        "tool.png",
        "workspace.png",
        "camera.png",
        "time.png",
        "scene.png",
    ] {
        let line = format!("wrote {}", plots.join(name).display());
        assert!(text.contains(&line), "{line} in {text}");
    }
}

#[test]
fn the_simulated_narrative_goes_to_stderr_as_on_the_bench() {
    let out = run(&["sort", "--balls", "2"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let (text, said) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    // stdout: the report (a line per ball, the count); stderr: each ball's end as it happened.
    assert!(text.contains("sorted 2/2"), "{text}");
    assert!(!text.contains("left the board"), "{text}");
    assert_eq!(said.matches("left the board").count(), 2, "{said}");
    assert!(said.lines().all(|l| l.starts_with('[')), "{said}");
}

#[test]
fn the_simulated_sort_runs_on_another_benchs_table() {
    for table in ["cork", "wood"] {
        let out = run(&["sort", "--table", table, "--balls", "3", "--seed", "4"]);
        assert!(
            out.status.success(),
            "{table}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("sorted 3/3"),
            "{table}"
        );
    }
    let out = run(&["sort", "--table", "marble"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cork"));
}

//! End-to-end tests of the `hephaestus` binary: JSON shapes, values and exit statuses.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

mod common;

use common::{json, run};

use std::process::Command;

use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

/// A file `name` holding `text` in a scratch folder of its own (removed with the folder).
fn temp_file(name: &str, text: &str) -> (common::Scratch, std::path::PathBuf) {
    let dir = common::scratch("cli-test");
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

#[test]
fn fk_at_zero_is_the_documented_pose() {
    let v = json(&["fk", "0", "0", "0", "--json"]);
    let p: Vec<f64> = v["position_mm"].as_array().unwrap().iter().map(f).collect();
    assert!((p[0] - 100.0).abs() < 1e-9 && p[1].abs() < 1e-9 && (p[2] - 195.0).abs() < 1e-9);
    assert_eq!(v["frames"].as_array().unwrap().len(), 4);
    assert_eq!(v["transform"], v["frames"][3]);
    assert!((f(&v["transform"][0][3]) - 100.0).abs() < 1e-9);
}

#[test]
fn radians_are_accepted() {
    let a = json(&["fk", "90", "0", "0", "--json"]);
    let b = json(&[
        "fk",
        "--rad",
        &std::f64::consts::FRAC_PI_2.to_string(),
        "0",
        "0",
        "--json",
    ]);
    assert!((f(&a["position_mm"][1]) - f(&b["position_mm"][1])).abs() < 1e-9);
    assert!((f(&a["position_mm"][1]) - 100.0).abs() < 1e-9);
}

#[test]
fn jacobian_at_zero() {
    let v = json(&["jacobian", "0", "0", "0", "--json"]);
    assert!((f(&v["jacobian"][0][1]) - 100.0).abs() < 1e-9);
    assert!((f(&v["jacobian"][2][2]) + 100.0).abs() < 1e-9);
    assert!((f(&v["manipulability"]) - 1e6).abs() < 1e-3);
}

#[test]
fn ik_round_trips_through_fk_for_every_solver() {
    for solver in ["analytic", "numeric", "stepping"] {
        let v = json(&["ik", "120", "-40", "60", "--solver", solver, "--json"]);
        assert_eq!(v["solver"], solver);
        let q: Vec<String> = v["q_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| f(x).to_string())
            .collect();
        let back = json(&["fk", &q[0], &q[1], &q[2], "--json"]);
        let p: Vec<f64> = back["position_mm"].as_array().unwrap().iter().map(f).collect();
        let err = ((p[0] - 120.0).powi(2) + (p[1] + 40.0).powi(2) + (p[2] - 60.0).powi(2)).sqrt();
        assert!(err < 0.02, "{solver}: {err} mm");
        assert!(f(&v["residual_mm"]) < 0.02);
        assert!(!v["solutions_deg"].as_array().unwrap().is_empty());
    }
}

#[test]
fn unreachable_exits_3_with_one_line() {
    let out = run(&["ik", "400", "0", "100", "--json"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("out of reach"), "{err}");
}

#[test]
fn joints_outside_limits_exit_3() {
    let out = run(&["fk", "0", "120", "0"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("joint 2 (shoulder)"));
}

#[test]
fn malformed_input_exits_2() {
    assert_eq!(run(&["fk", "0", "zero", "0"]).status.code(), Some(2));
    assert_eq!(run(&["ik", "1", "2"]).status.code(), Some(2));
    assert_eq!(
        run(&[
            "traj",
            "--from",
            "0",
            "0",
            "0",
            "--to",
            "10",
            "0",
            "0",
            "--duration",
            "-1"
        ])
        .status
        .code(),
        Some(2)
    );
    assert_eq!(
        run(&["ik", "--batch", "/nonexistent/targets.csv"]).status.code(),
        Some(2)
    );
}

#[test]
fn batch_prints_one_object_a_line() {
    let (_path_dir, path) = temp_file("targets.csv", "100,0,140\n\n# comment\n400,0,0\n150 20 50\n");
    let out = run(&["ik", "--batch", path.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(3), "one target is out of reach");
    let lines: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert!(lines[0]["q_deg"].is_array() && f(&lines[0]["residual_mm"]) < 1e-9);
    assert!(lines[1]["error"].as_str().unwrap().contains("out of reach"));
    assert_eq!(lines[2]["line"], 5);
    let (_good_dir, good) = temp_file("good.csv", "100,0,140\n120,30,40\n");
    assert!(
        run(&["ik", "--batch", good.to_str().unwrap(), "--json"])
            .status
            .success()
    );
}

#[test]
fn traj_meets_its_ends_and_limits() {
    let v = json(&[
        "traj",
        "--from",
        "0",
        "0",
        "0",
        "--to",
        "45",
        "30",
        "-20",
        "--samples",
        "101",
        "--json",
    ]);
    let t = v["t"].as_array().unwrap();
    assert_eq!(t.len(), 101);
    assert_eq!(f(&t[100]), f(&v["duration_s"]));
    for (got, want) in v["q_deg"][100]
        .as_array()
        .unwrap()
        .iter()
        .zip([45.0, 30.0, -20.0])
    {
        assert!((f(got) - want).abs() < 1e-12);
    }
    assert_eq!(v["qd_deg_s"][0], serde_json::json!([0.0, 0.0, 0.0]));
    // Durations come from the limits (150°/s, 600°/s²): no sample exceeds them, joint 1 reaches one.
    let peak = |key: &str| {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|s| s.as_array().unwrap().iter().map(|x| f(x).abs()))
            .fold(0.0, f64::max)
    };
    assert!(peak("qd_deg_s") <= 150.0 + 1e-6);
    assert!(peak("qdd_deg_s2") <= 600.0 + 1e-6);
    let cubic = json(&[
        "traj",
        "--from",
        "0",
        "0",
        "0",
        "--to",
        "45",
        "30",
        "-20",
        "--kind",
        "cubic",
        "--duration",
        "2",
        "--json",
    ]);
    assert_eq!(f(&cubic["duration_s"]), 2.0);
}

#[test]
fn config_round_trips_and_bad_keys_are_named() {
    let out = run(&["config"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let (_path_dir, path) = temp_file("hephaestus.toml", &text);
    let v = json(&["--config", path.to_str().unwrap(), "fk", "0", "0", "0", "--json"]);
    assert!((f(&v["position_mm"][2]) - 195.0).abs() < 1e-9);

    let (_bad_dir, bad) = temp_file("bad.toml", &text.replacen("max_deg", "maximum_deg", 1));
    let out = run(&["--config", bad.to_str().unwrap(), "fk", "0", "0", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    let line = text[..text.find("max_deg").unwrap()].matches('\n').count() + 1;
    assert!(
        err.contains("maximum_deg") && err.contains(&format!("line {line},")),
        "{err}"
    );

    let json_config = json(&["config", "--json"]);
    assert_eq!(json_config["arm"]["joints"].as_array().unwrap().len(), 3);
}

/// The painted frame as `name` in a scratch folder of its own; the folder, the path and the
/// balls' truth.
fn painted_frame(name: &str) -> (common::Scratch, std::path::PathBuf, Vec<(f64, f64, &'static str)>) {
    let (dir, path) = temp_file(name, "");
    let truth = common::painted_frame(&path);
    (dir, path, truth)
}

#[test]
fn detect_reports_every_ball_and_draws_an_overlay() {
    let (_dir, frame, truth) = painted_frame("frame.png");
    let overlay = frame.with_file_name("overlay.png");
    let v = json(&[
        "detect",
        frame.to_str().unwrap(),
        "--overlay",
        overlay.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64()),
        (Some(800), Some(600))
    );
    let balls = v["balls"].as_array().unwrap();
    assert_eq!(balls.len(), 4);
    for (x, y, color) in truth {
        let b = balls.iter().find(|b| b["color"] == color).unwrap();
        assert!((f(&b["pixel"][0]) - x).hypot(f(&b["pixel"][1]) - y) < 0.5);
        assert!((f(&b["radius_px"]) - 18.0).abs() < 1.5);
        assert!(
            f(&b["area_px"]) > 0.0 && f(&b["circularity"]) > 0.8 && b["bbox"].as_array().unwrap().len() == 4
        );
    }
    // The frame holds the four balls and nothing else to reject; detecting it is real work.
    assert_eq!(v["rejected"].as_array().unwrap().len(), 0, "{}", v["rejected"]);
    assert!(f(&v["elapsed_ms"]) > 0.0);
    let img = image::open(&overlay).unwrap();
    assert_eq!((img.width(), img.height()), (800, 600));
}

#[test]
fn the_overlay_of_a_cluttered_frame_draws_the_ball_like_rejections_unless_asked_for_all() {
    let Some(frame) = hephaestus_realdata::path("benches/cork-dim-1080p.png") else {
        return;
    };
    let (_dir, likely) = temp_file("ball-like.png", "");
    let all = likely.with_file_name("all.png");
    let f = frame.to_str().unwrap();
    let v = json(&["detect", f, "--overlay", likely.to_str().unwrap(), "--json"]);
    let rejected = v["rejected"].as_array().unwrap().len();
    json(&[
        "detect",
        f,
        "--overlay",
        all.to_str().unwrap(),
        "--rejected",
        "all",
        "--json",
    ]);
    // Pixels each overlay changed: every rejection's box drawn changes more of the frame.
    let original = image::open(&frame).unwrap().to_rgb8();
    let changed = |p: &std::path::Path| {
        let drawn = image::open(p).unwrap().to_rgb8();
        drawn
            .pixels()
            .zip(original.pixels())
            .filter(|(a, b)| a != b)
            .count()
    };
    let (few, many) = (changed(&likely), changed(&all));
    assert!(
        rejected > 20 && few > 0 && many > few + 1000,
        "{rejected} rejected: {few} vs {many} pixels"
    );
    // Which rejections to draw means nothing without an overlay; a name it does not know is refused.
    assert_eq!(run(&["detect", f, "--rejected", "all"]).status.code(), Some(2));
    let out = run(&[
        "detect",
        f,
        "--overlay",
        all.to_str().unwrap(),
        "--rejected",
        "some",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn detect_on_a_non_image_exits_2() {
    let (_path_dir, path) = temp_file("not-an-image.png", "hello");
    let out = run(&["detect", path.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read image"));
    assert_eq!(run(&["detect", "/nonexistent.png"]).status.code(), Some(2));
}

#[test]
fn vision_tune_writes_a_config_that_detects() {
    let (_dir, frame, _) = painted_frame("tune.png");
    let out_config = frame.with_file_name("tuned.toml");
    let v = json(&[
        "vision",
        "tune",
        frame.to_str().unwrap(),
        "--out",
        out_config.to_str().unwrap(),
        "--json",
    ]);
    let names: Vec<&str> = v["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["class"]["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["red", "orange", "yellow", "green"]);
    // The class recognised only to be rejected (pink) is kept, and stays no target.
    let written = std::fs::read_to_string(&out_config).unwrap();
    assert!(
        written.contains("name = \"pink\"") && written.contains("target = false"),
        "{written}"
    );
    let found = json(&[
        "--config",
        out_config.to_str().unwrap(),
        "detect",
        frame.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(found["balls"].as_array().unwrap().len(), 4);
}

#[test]
fn vision_tune_takes_several_images_and_names_what_one_lacks() {
    let (_dir, frame, _) = painted_frame("tune-halves.png");
    let whole = image::open(&frame).unwrap();
    let (left, right) = (
        frame.with_file_name("left.png"),
        frame.with_file_name("right.png"),
    );
    whole.crop_imm(0, 0, 400, 600).save(&left).unwrap();
    whole.crop_imm(400, 0, 400, 600).save(&right).unwrap();
    let v = json(&[
        "vision",
        "tune",
        left.to_str().unwrap(),
        right.to_str().unwrap(),
        "--json",
    ]);
    let classes = v["classes"].as_array().unwrap();
    let seen: Vec<(&str, u64)> = classes
        .iter()
        .map(|c| (c["class"]["name"].as_str().unwrap(), c["frame"].as_u64().unwrap()))
        .collect();
    assert_eq!(seen, [("red", 0), ("orange", 1), ("yellow", 0), ("green", 1)]);
    let out = run(&["vision", "tune", left.to_str().unwrap()]);
    // 3: a well-formed request that cannot be met.
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("found 2, need 4") && err.contains("no blob for orange, green"),
        "{err}"
    );
}

/// Every command and subcommand's `--help` shows an example, found by walking the help itself.
#[test]
fn every_command_has_an_example_in_its_help() {
    fn walk(path: &mut Vec<String>, missing: &mut Vec<String>, seen: &mut usize) {
        let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
        args.push("--help");
        let out = Command::new(env!("CARGO_BIN_EXE_hephaestus"))
            .args(&args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}");
        let help = String::from_utf8(out.stdout).unwrap();
        *seen += 1;
        if !path.is_empty() && !help.contains("Example") {
            missing.push(path.join(" "));
        }
        let subcommands: Vec<String> = help
            .lines()
            .skip_while(|l| !l.starts_with("Commands:"))
            .skip(1)
            .take_while(|l| !l.trim().is_empty())
            .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
            .filter(|c| c != "help")
            .collect();
        for c in subcommands {
            path.push(c);
            walk(path, missing, seen);
            path.pop();
        }
    }
    let (mut missing, mut seen) = (Vec::new(), 0);
    walk(&mut Vec::new(), &mut missing, &mut seen);
    assert!(seen > 30, "walked only {seen} commands");
    assert!(missing.is_empty(), "no example in the help of: {missing:?}");
}

#[test]
fn a_config_with_the_old_camera_section_works_and_says_to_rename_it() {
    let dir = common::scratch("renamed");
    let config = String::from_utf8(run(&["config"]).stdout).unwrap();
    let old = dir.join("old.toml");
    std::fs::write(&old, config.replace("[workspace", "[camera")).unwrap();
    let out = run(&["--config", common::s(&old), "fk", "0", "0", "0", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning:") && err.contains("`[camera]` is now `[workspace]`"),
        "{err}"
    );
    let new = dir.join("new.toml");
    std::fs::write(&new, &config).unwrap();
    let out = run(&["--config", common::s(&new), "fk", "0", "0", "0"]);
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
}

//! The camera commands end to end on rendered board photos with known truth.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

mod common;

use common::{json, run, s};

use std::path::PathBuf;

use hephaestus_camera::Board;
use hephaestus_camera::{Camera, pose_from};
use nalgebra::{Rotation3, Vector3};

fn truth() -> Camera {
    hephaestus_camera::synthetic::sample_webcam(true)
}

/// Ten rendered photos of a 9×6 board in a fresh folder.
fn photos() -> (common::Scratch, Vec<PathBuf>) {
    let dir = common::scratch("calib");
    std::fs::create_dir_all(dir.join("photos")).unwrap();
    let board = Board {
        cols: 9,
        rows: 6,
        square_mm: 25.0,
    };
    let cam = truth();
    let files = (0..10)
        .map(|k| {
            let a = k as f64 * 0.9;
            let r = Vector3::new(0.35 * a.sin(), 0.35 * (1.3 * a).cos(), 0.3 * (0.7 * a).sin());
            let t = Vector3::new(30.0 * (1.7 * a).sin(), 25.0 * (1.1 * a).cos(), 300.0)
                - Rotation3::new(r) * Vector3::new(100.0, 62.5, 0.0);
            let img = board.render(&cam, &pose_from(&r, &t), 30, 220, 128);
            let f = dir.join("photos").join(format!("view{k}.png"));
            img.save(&f).unwrap();
            f
        })
        .collect();
    (dir, files)
}

#[test]
fn calibrate_extrinsics_locate_undistort() {
    let (dir, files) = photos();
    let cam_file = dir.join("camera.toml");
    let report = dir.join("report");
    let cal = json(&[
        "calibrate",
        "intrinsics",
        s(&dir.join("photos")),
        "--square",
        "25",
        "--model",
        "fisheye",
        "--out",
        s(&cam_file),
        "--report",
        s(&report),
        "--json",
    ]);
    let t = truth();
    assert_eq!(cal["model"], "fisheye");
    assert_eq!(cal["image_size"], serde_json::json!([800, 600]));
    for (k, want) in [("fx", t.fx), ("fy", t.fy), ("cx", t.cx), ("cy", t.cy)] {
        let got = cal[k].as_f64().unwrap();
        assert!((got / want - 1.0).abs() < 0.003, "{k}: {got} vs {want}");
    }
    assert!(cal["rms_px"].as_f64().unwrap() < 0.15);
    assert!(cal.get("model_choice").is_none(), "{cal}");
    // --model auto says which and both models' errors on views left out: on these photos the
    // two place left-out boards within 2 % of each other, and a tie goes to the fisheye.
    let auto = json(&[
        "calibrate",
        "intrinsics",
        s(&dir.join("photos")),
        "--square",
        "25",
        "--model",
        "auto",
        "--json",
    ]);
    let choice = &auto["model_choice"];
    let (fisheye, pinhole) = (
        choice["fisheye_heldout_px"].as_f64().unwrap(),
        choice["pinhole_heldout_px"].as_f64().unwrap(),
    );
    assert!(fisheye < 0.1 && pinhole < 0.1, "{choice}");
    let expected = if fisheye <= 1.02 * pinhole {
        "fisheye"
    } else {
        "pinhole"
    };
    assert_eq!(choice["chosen"], expected, "{choice}");
    assert_eq!(auto["model"], expected, "{choice}");
    let views = cal["views"].as_array().unwrap();
    assert_eq!(views.len(), 10);
    assert!(
        views.iter().all(|v| v["used"] == true
            && v["board"] == serde_json::json!([9, 6])
            && v["corners"].as_u64().unwrap() >= 45),
        "{views:?}"
    );
    // The per-view error chart, and the best view with its corners drawn over it.
    let photo = image::open(&files[0]).unwrap();
    for (f, size) in [
        ("errors.png", (1000, 480)),
        ("reprojection.png", (photo.width(), photo.height())),
    ] {
        let img = image::open(report.join(f)).unwrap();
        assert_eq!((img.width(), img.height()), size, "{f}");
    }

    let ext_file = dir.join("extrinsics.toml");
    let ext = json(&[
        "calibrate",
        "extrinsics",
        s(&files[0]),
        "--camera",
        s(&cam_file),
        "--out",
        s(&ext_file),
        "--json",
    ]);
    let cz = ext["camera_in_board_mm"][2].as_f64().unwrap();
    assert!(cz < -200.0, "the camera is in front of the board: {cz}");
    assert!(ext["rms_px"].as_f64().unwrap() < 0.2);
    assert_eq!(ext["rotation"].as_array().unwrap().len(), 3);

    // The pixel of board corner (0, 0) is board (0, 0): through the files, to the robot frame.
    let cal_cam: Camera = Camera::from_toml(&std::fs::read_to_string(&cam_file).unwrap()).unwrap();
    let pose = {
        let e: hephaestus_camera::Extrinsics =
            toml::from_str(&std::fs::read_to_string(&ext_file).unwrap()).unwrap();
        e.pose().unwrap()
    };
    let px = cal_cam
        .project(&(pose * nalgebra::Point3::new(50.0, 25.0, 0.0)).coords)
        .unwrap();
    let loc = json(&[
        "locate",
        &px.x.to_string(),
        &px.y.to_string(),
        "--camera",
        s(&cam_file),
        "--extrinsics",
        s(&ext_file),
        "--json",
    ]);
    let b = loc["board_mm"].as_array().unwrap();
    assert!(
        (b[0].as_f64().unwrap() - 50.0).abs() < 0.01 && (b[1].as_f64().unwrap() - 25.0).abs() < 0.01,
        "{loc}"
    );
    // board (x, y) ↦ robot (y + 50, x − 100).
    assert!((loc["robot_mm"][0].as_f64().unwrap() - 75.0).abs() < 0.01);

    let flat = dir.join("flat.png");
    json(&[
        "undistort",
        s(&files[1]),
        "--camera",
        s(&cam_file),
        "--out",
        s(&flat),
        "--json",
    ]);
    assert_eq!(image::open(&flat).unwrap().width(), 800);

    // The top view of what `detect` located (a board photo: no balls, the board and the bins).
    let top = dir.join("top.png");
    let found = json(&[
        "detect",
        s(&files[1]),
        "--camera",
        s(&cam_file),
        "--extrinsics",
        s(&ext_file),
        "--top-view",
        s(&top),
        "--json",
    ]);
    // The square chart and its legend column.
    assert_eq!(found["top_view"]["width"], 1115);
    assert_eq!(image::open(&top).unwrap().height(), 900);
}

#[test]
fn bad_inputs_say_why() {
    let dir = common::scratch("calib-bad");
    let blank = dir.join("blank.png");
    image::GrayImage::from_pixel(640, 480, image::Luma([120]))
        .save(&blank)
        .unwrap();
    let junk = dir.join("junk.png");
    std::fs::write(&junk, "not a png").unwrap();
    let out = run(&[
        "calibrate",
        "intrinsics",
        s(&blank),
        s(&blank),
        s(&blank),
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("board was found in 0 of 3"));
    assert_eq!(run(&["calibrate", "intrinsics", s(&junk)]).status.code(), Some(2));
    let cam = dir.join("camera.toml");
    std::fs::write(&cam, truth().to_toml()).unwrap();
    // A photo of another size than the camera's is read against the wrong principal point:
    // refused, saying so (it was solved, 75 mm off).
    let out = run(&["calibrate", "extrinsics", s(&blank), "--camera", s(&cam)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("is 640×480, the camera was calibrated at 800×600"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let blank_svga = dir.join("blank-800x600.png");
    image::GrayImage::from_pixel(800, 600, image::Luma([120]))
        .save(&blank_svga)
        .unwrap();
    let out = run(&["calibrate", "extrinsics", s(&blank_svga), "--camera", s(&cam)]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no checkerboard found"));
    std::fs::write(&cam, "model = \"fisheye\"\n").unwrap();
    let out = run(&["calibrate", "extrinsics", s(&blank), "--camera", s(&cam)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing field"));
    assert_eq!(
        run(&["calibrate", "intrinsics", s(&blank), "--board", "nine"])
            .status
            .code(),
        Some(2)
    );
}

#[cfg(unix)]
#[test]
fn ctrl_c_during_a_calibration_exits_130_and_writes_nothing() {
    use nix::sys::signal::Signal;
    let Some(photos) = hephaestus_realdata::path("calib-hephaestus-a") else {
        return;
    };
    let dir = common::scratch("calib-interrupt");
    let out_file = dir.join("camera.toml");
    // The folder twenty times over: 800 photos, seconds of corner finding.
    let mut args = vec!["calibrate", "intrinsics"];
    args.extend(std::iter::repeat_n(s(&photos), 20));
    args.extend(["--square", "25", "--out", s(&out_file)]);
    let out = common::signalled(
        &args,
        std::time::Duration::from_millis(400),
        Signal::SIGINT,
        std::time::Duration::from_secs(60),
    );
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    assert!(!out_file.exists(), "nothing written");
}

#[test]
fn the_calibration_text_labels_its_errors_and_names_the_views_it_left_out() {
    let Some(photos) = hephaestus_realdata::path("calib-hephaestus-a") else {
        return;
    };
    let out = run(&["calibrate", "intrinsics", s(&photos), "--square", "25"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("standard errors: fx ±") && text.contains(" k4 ±"),
        "{text}"
    );
    assert!(
        text.contains("not used: ") && text.contains("Image6.png"),
        "{text}"
    );
    assert!(text.contains("poorly determined"), "{text}");
}

#[test]
fn boards_an_arm_s_base_plate_cuts_into_are_mended_and_every_view_used() {
    // The plate's edge and the squares' outer corners found as corners of the grid: each left
    // out, named, and the views fit one camera (4.79 px RMS before they were).
    let Some(photos) = hephaestus_realdata::path("benches/calib-jar-dev") else {
        return;
    };
    let out = run(&["calibrate", "intrinsics", s(&photos), "--square", "25", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let views = v["views"].as_array().unwrap();
    assert!(views.iter().all(|w| w["used"] == true), "{views:#?}");
    let mended: Vec<_> = views
        .iter()
        .filter(|w| !w["repaired"].as_array().unwrap().is_empty())
        .collect();
    assert!(mended.len() >= 4, "{views:#?}");
    assert!(
        mended
            .iter()
            .all(|w| w["repaired"][0].as_str().unwrap().contains("left out"))
    );
    let rms = v["rms_px"].as_f64().unwrap();
    assert!(rms < 0.7, "RMS {rms} px");
    let text = run(&["calibrate", "intrinsics", s(&photos), "--square", "25"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("grid mended: "));
}

//! Hostile input: the binary run on a corpus of bad numbers, files, configurations, camera
//! files and outputs. Every case must end with its exit status (2 bad input, 3 cannot be met),
//! a first stderr line naming the problem, no panic, within bounded time and memory, and with
//! no file in its folder changed, made or left behind.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{bin, painted_frame, run, scratch};

/// Longest a refused input may take (a debug build, a loaded CI machine).
const TIME_LIMIT: Duration = Duration::from_secs(60);
/// Address space a run may take (KiB): a runaway read reaches gigabytes in seconds.
const MEMORY_LIMIT_KIB: u64 = 3 << 20;

const CAMERA: &str = "model = \"fisheye\"\nimage_size = [800, 600]\nfx = 420.0\nfy = 420.0\ncx = 400.0\ncy = 300.0\ndistortion = [0.0, 0.0, 0.0, 0.0]\n";
const EXTRINSICS: &str = "rotation = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]\ntranslation_mm = [-100.0, 60.0, 390.0]\ncamera_in_board_mm = [100.0, 60.0, 390.0]\nrms_px = 0.3\n";

/// Every file under `dir` with its contents.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            let meta = std::fs::symlink_metadata(&path).unwrap();
            if meta.is_dir() {
                stack.push(path);
            } else if meta.is_file() {
                files.insert(path.clone(), std::fs::read(&path).unwrap());
            } else {
                files.insert(path, Vec::new()); // the FIFO: its presence is what counts
            }
        }
    }
    files
}

/// The folder every case runs in: an image, a camera and extrinsics file, the full default
/// configuration, a FIFO, a batch file.
fn fixtures(name: &str) -> common::Scratch {
    let dir = scratch(name);
    painted_frame(&dir.join("frame.png"));
    image::RgbImage::new(1600, 1200)
        .save(dir.join("big.png"))
        .unwrap();
    std::fs::write(dir.join("cam.toml"), CAMERA).unwrap();
    std::fs::write(dir.join("ext.toml"), EXTRINSICS).unwrap();
    std::fs::write(dir.join("targets.csv"), "100,0,140\n").unwrap();
    std::fs::write(dir.join("not-an-image.png"), "hello").unwrap();
    // Half of a real frame's JPEG: what a camera that hung up mid-frame leaves.
    let mut jpeg = Vec::new();
    image::open(dir.join("frame.png"))
        .unwrap()
        .write_to(&mut std::io::Cursor::new(&mut jpeg), image::ImageFormat::Jpeg)
        .unwrap();
    std::fs::write(dir.join("half.jpg"), &jpeg[..jpeg.len() / 2]).unwrap();
    let config = run(&["config"]);
    assert!(config.status.success());
    std::fs::write(dir.join("full.toml"), &config.stdout).unwrap();
    let status = Command::new("mkfifo").arg(dir.join("fifo")).status().unwrap();
    assert!(status.success());
    dir
}

/// The default configuration with `from` replaced by `to` (once), as `name` in `dir`.
fn config_with(dir: &Path, name: &str, from: &str, to: &str) {
    let text = std::fs::read_to_string(dir.join("full.toml")).unwrap();
    assert!(text.contains(from), "the default configuration has `{from}`");
    std::fs::write(dir.join(name), text.replacen(from, to, 1)).unwrap();
}

/// A camera file with `from` replaced by `to`.
fn camera_with(dir: &Path, name: &str, file: &str, from: &str, to: &str) {
    assert!(file.contains(from), "`{from}`");
    std::fs::write(dir.join(name), file.replacen(from, to, 1)).unwrap();
}

struct Ran {
    status: Option<i32>,
    stderr: String,
    elapsed: Duration,
}

/// Run the binary in `dir` within the time and memory limits, stdout to `stdout`.
fn run_bounded(dir: &Path, args: &[&str], stdout: Stdio) -> Ran {
    let t0 = Instant::now();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_LIMIT_KIB}; exec \"$0\" \"$@\""))
        .arg(bin().get_program())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if t0.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Ran {
        status,
        stderr: reader.join().unwrap(),
        elapsed: t0.elapsed(),
    }
}

/// Run each case (the command line, split at spaces; the exit status; what the first stderr
/// line after the live narrative must say) and check the contract.
fn check<S: AsRef<str>>(dir: &Path, cases: &[(S, i32, &str)]) {
    let mut failures = Vec::new();
    for (line, status, says) in cases {
        let args: Vec<&str> = line.as_ref().split_whitespace().collect();
        let before = snapshot(dir);
        let ran = run_bounded(dir, &args, Stdio::null());
        // A sort says each ball's end as it happens (`[  0.29 s] …`) before any error.
        let first = ran.stderr.lines().find(|l| !l.starts_with('[')).unwrap_or("");
        let after = snapshot(dir);
        let mut wrong = Vec::new();
        if ran.status.is_none() {
            wrong.push(format!("no exit within {TIME_LIMIT:?} (or killed)"));
        } else if ran.status != Some(*status) {
            wrong.push(format!("exit {:?}, expected {status}", ran.status));
        }
        if ran.stderr.contains("panicked") {
            wrong.push("panicked".into());
        }
        if !first.starts_with("error: ") || !first.contains(says) {
            wrong.push(format!("first stderr line `{first}` does not say `{says}`"));
        }
        if before != after {
            let changed: Vec<_> = before
                .keys()
                .chain(after.keys())
                .filter(|k| before.get(*k) != after.get(*k))
                .collect();
            wrong.push(format!("files changed or left: {changed:?}"));
        }
        if !wrong.is_empty() {
            failures.push(format!("{args:?} ({:.1?}): {}", ran.elapsed, wrong.join("; ")));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn bad_numbers_on_the_command_line() {
    let dir = fixtures("hostile-numbers");
    check(
        &dir,
        &[
            ("fk 0 30 -inf", 2, "`-inf` is not a finite number"),
            ("fk 0 nan 0", 2, "not a finite number"),
            ("ik inf 0 140", 2, "not a finite number"),
            (
                "traj --from 0 0 0 --to 1 1 1 --samples 5000000",
                2,
                "--samples must be 2–100000",
            ),
            (
                "traj --from 0 0 0 --to 1 1 1 --duration 1e-300",
                2,
                "duration must be between",
            ),
            (
                "traj --from 0 0 0 --to 1 1 1 --duration 1e308",
                2,
                "duration must be between",
            ),
            (
                "plot traj --from 0 0 0 --to 1 1 1 --duration 1e-300 --out plots",
                2,
                "duration must be between",
            ),
            (
                "locate 400 300 --camera cam.toml --extrinsics ext.toml --height 1e308",
                2,
                "--height must be 0–1000 mm",
            ),
            (
                "calibrate extrinsics frame.png --camera cam.toml --square 0",
                2,
                "--square: a square's side must be in (0, 1000] mm",
            ),
            (
                "calibrate extrinsics frame.png --camera cam.toml --square nan",
                2,
                "not a finite number",
            ),
            (
                "calibrate extrinsics frame.png --camera cam.toml --square 1e308",
                2,
                "--square: a square's side",
            ),
            (
                "calibrate intrinsics frame.png --square inf",
                2,
                "not a finite number",
            ),
            ("ik --batch fifo", 2, "not a regular file (it is a FIFO)"),
            (
                "ik --batch /dev/zero",
                2,
                "not a regular file (it is a character device)",
            ),
        ],
    );
}

#[test]
fn bad_files_are_refused_without_reading_them_whole() {
    let dir = fixtures("hostile-files");
    check(
        &dir,
        &[
            ("--config /dev/zero fk 0 0 0", 2, "not a regular file"),
            ("--config fifo fk 0 0 0", 2, "FIFO"),
            ("detect fifo", 2, "FIFO"),
            ("detect /dev/zero", 2, "character device"),
            ("detect not-an-image.png", 2, "cannot read image not-an-image.png"),
            ("detect half.jpg", 2, "cut short"),
            (
                "vision tune frame.png --out frame-tuned.png",
                2,
                "name it NAME.toml",
            ),
            (
                "calibrate extrinsics frame.png --camera cam.toml --out e.png",
                2,
                "name it NAME.toml",
            ),
            ("undistort half.jpg --camera cam.toml --out u.png", 2, "cut short"),
            (
                "locate 1 2 --camera /dev/zero --extrinsics ext.toml",
                2,
                "not a regular file",
            ),
            (
                "locate 1 2 --camera cam.toml --extrinsics /dev/zero",
                2,
                "not a regular file",
            ),
            (
                "undistort frame.png --camera missing.toml --out u.png",
                2,
                "cannot read missing.toml",
            ),
        ],
    );
}

#[test]
fn bad_configurations_name_the_key_and_line() {
    let dir = fixtures("hostile-config");
    let variants: &[(&str, &str, &str)] = &[
        ("timeout_s = 600.0", "timeout_s = 1e20", "sorter.timeout_s"),
        ("timeout_s = 600.0", "timeout_s = 1e308", "sorter.timeout_s"),
        ("timeout_s = 600.0", "timeout_s = 0", "sorter.timeout_s"),
        // A day was accepted; a match of 0 mm timed out in confirm after 135 s.
        ("timeout_s = 600.0", "timeout_s = 86400", "sorter.timeout_s"),
        ("match_mm = 10.0", "match_mm = 0.0", "sorter.match_mm"),
        ("match_mm = 10.0", "match_mm = 500.0", "sorter.match_mm"),
        ("confirm_s = 1.0", "confirm_s = 1e10", "sorter.confirm_s"),
        ("confirm_s = 1.0", "confirm_s = 1e20", "sorter.confirm_s"),
        ("gripper_s = 0.3", "gripper_s = -0.3", "sorter.gripper_s"),
        ("gripper_s = 0.3", "gripper_s = nan", "sorter.gripper_s"),
        (
            "hue_deg = [59.0, 170.0]",
            "hue_deg = [68.0, 100.0, 170.0]",
            "hue_deg: takes 2 values, 3 given",
        ),
        (
            "homing_pose_deg = [-90.0, 86.14, 33.71]",
            "homing_pose_deg = [-90.0, 86.14, 33.71, 4.0]",
            "arm.homing_pose_deg: takes 3 values",
        ),
        (
            "homing_pose_deg = [-90.0, 86.14, 33.71]",
            "homing_pose_deg = [-90.0, 120.0, 33.71]",
            "arm.homing_pose_deg[1]",
        ),
        (
            "look_deg = [-90.0, 86.14, 33.71]",
            "look_deg = [-190.0, 86.14, 33.71]",
            "sorter.look_deg[0]",
        ),
        (
            "[0.0, 0.0, 0.0, 1.0]]",
            "[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]]",
            "workspace.board_to_robot.matrix: takes 4 values",
        ),
        (
            "[0.0, 1.0, 0.0, 50.0]",
            "[0.0, nan, 0.0, 50.0]",
            "workspace.board_to_robot.matrix",
        ),
        (
            "min_circularity = 0.74",
            "min_circularity = nan",
            "vision.filter.min_circularity",
        ),
        (
            "min_circularity = 0.74",
            "min_circularity = -5.0",
            "vision.filter.min_circularity",
        ),
        (
            "max_aspect_ratio = 1.45",
            "max_aspect_ratio = 0.5",
            "vision.filter.max_aspect_ratio",
        ),
        (
            "name = \"orange\"",
            "name = \"red\"",
            "vision.classes[1].name: `red` is named twice",
        ),
        (
            "name = \"orange\"",
            "name = \"\"",
            "vision.classes[1].name: must name a colour",
        ),
        (
            "color = \"orange\"",
            "color = \"red\"",
            "sorter.bins[2].color: `red` has a bin already",
        ),
        (
            "max_velocity_deg_s = 150.0",
            "max_velocity_deg_s = 1e-300",
            "arm.joints[0].max_velocity_deg_s",
        ),
        (
            "home_mm = [100.0, 0.0, 140.0]",
            "home_mm = [400.0, 0.0, 140.0]",
            "sorter.home_mm",
        ),
        ("square_mm = 25.0", "square_mm = 1e308", "workspace.square_mm"),
        ("min_tool_z_mm = 0.0", "min_tool_z_mm = nan", "arm.min_tool_z_mm"),
        ("min_tool_z_mm = 0.0", "min_tool_z_mm = 1e9", "arm.min_tool_z_mm"),
    ];
    let mut cases = Vec::new();
    for (k, (from, to, says)) in variants.iter().enumerate() {
        let name = format!("bad{k}.toml");
        config_with(&dir, &name, from, to);
        cases.push((format!("--config {name} sort"), 2, *says));
    }
    check(&dir, &cases);
    // The line is named: the bad key's own line in the file.
    let out = run_bounded(
        &dir,
        &["--config", "bad0.toml", "fk", "0", "0", "0"],
        Stdio::null(),
    );
    let text = std::fs::read_to_string(dir.join("bad0.toml")).unwrap();
    let line = text.lines().position(|l| l.starts_with("timeout_s")).unwrap() + 1;
    assert!(
        out.stderr.contains(&format!("line {line}: sorter.timeout_s")),
        "{}",
        out.stderr
    );
}

#[test]
fn bad_camera_and_extrinsics_files() {
    let dir = fixtures("hostile-camera");
    for (k, (from, to)) in [
        ("image_size = [800, 600]", "image_size = [100000, 100000]"),
        ("image_size = [800, 600]", "image_size = [0, 0]"),
        ("image_size = [800, 600]", "image_size = [800, 600, 3]"),
        ("fx = 420.0", "fx = 1e308"),
        ("cx = 400.0", "cx = nan"),
        ("fx = 420.0", "fx = 1e-320"),
        ("image_size = [800, 600]", "image_size = [16384, 16384]"),
    ]
    .iter()
    .enumerate()
    {
        camera_with(&dir, &format!("cam{k}.toml"), CAMERA, from, to);
    }
    for (k, (from, to)) in [
        ("[0.0, -1.0, 0.0]", "[0.0, nan, 0.0]"),
        (
            "translation_mm = [-100.0, 60.0, 390.0]",
            "translation_mm = [nan, 60.0, 390.0]",
        ),
        (
            "translation_mm = [-100.0, 60.0, 390.0]",
            "translation_mm = [1e308, 60.0, 390.0]",
        ),
        (
            "translation_mm = [-100.0, 60.0, 390.0]",
            "translation_mm = [-100.0, 60.0, 500.0]",
        ),
        ("rms_px = 0.3", "rms_px = 0.3\nextra = 1"),
    ]
    .iter()
    .enumerate()
    {
        camera_with(&dir, &format!("ext{k}.toml"), EXTRINSICS, from, to);
    }
    let undistort = |cam: &str| format!("undistort frame.png --camera {cam} --out u.png");
    let locate = |ext: &str| format!("locate 400 300 --camera cam.toml --extrinsics {ext}");
    let detect = |ext: &str| format!("detect frame.png --camera cam.toml --extrinsics {ext}");
    let cases = [
        (
            undistort("cam0.toml"),
            2,
            "line 2: image_size: each side must be 1–16384 pixels",
        ),
        (undistort("cam1.toml"), 2, "image_size: each side"),
        (undistort("cam2.toml"), 2, "image_size: takes 2 values, 3 given"),
        (undistort("cam3.toml"), 2, "fx: must be in [1, 1e6]"),
        (undistort("cam5.toml"), 2, "line 3: fx: must be in [1, 1e6]"),
        // A camera file of the largest size and a frame of another: said before any map is made.
        (
            undistort("cam6.toml"),
            2,
            "the image is 800×600, the camera 16384×16384",
        ),
        (
            undistort("cam4.toml"),
            2,
            "line 5: cx: must lie within one image size",
        ),
        (
            locate("ext0.toml"),
            2,
            "rotation: every value must be a finite number",
        ),
        (
            detect("ext0.toml"),
            2,
            "rotation: every value must be a finite number",
        ),
        (locate("ext1.toml"), 2, "translation_mm: must be finite"),
        (
            locate("ext2.toml"),
            2,
            "translation_mm: must be finite and within",
        ),
        (locate("ext3.toml"), 2, "camera_in_board_mm"),
        (locate("ext4.toml"), 2, "unknown field `extra`"),
        (
            detect("ext.toml").replace("frame.png", "big.png"),
            2,
            "big.png is 1600×1200, the camera was calibrated at 800×600",
        ),
    ];
    check(&dir, &cases);
}

#[test]
fn outputs_never_overwrite_inputs_and_never_appear_half_written() {
    let dir = fixtures("hostile-outputs");
    std::fs::write(dir.join("a.toml"), "not a folder").unwrap();
    check(
        &dir,
        &[
            (
                "detect frame.png --overlay frame.png",
                2,
                "refusing to write frame.png over the input frame.png",
            ),
            ("detect frame.png --overlay ./frame.png", 2, "refusing to write"),
            (
                "undistort frame.png --camera cam.toml --out frame.png",
                2,
                "refusing to write",
            ),
            (
                "calibrate extrinsics frame.png --camera cam.toml --out cam.toml",
                2,
                "refusing to write cam.toml",
            ),
            ("vision tune frame.png --out frame.png", 2, "refusing to write"),
            (
                "--config full.toml vision tune frame.png --out full.toml",
                2,
                "refusing to write full.toml",
            ),
            (
                "undistort frame.png --camera cam.toml --out u.bmp",
                2,
                "images are written as .png or .jpg",
            ),
            (
                "detect frame.png --overlay no/such/dir/o.png",
                2,
                "no directory no/such/dir",
            ),
            (
                "calibrate intrinsics frame.png --out c.toml --report a.toml",
                2,
                "a.toml is not a directory",
            ),
            ("sort --plots /proc/nope", 2, "cannot write /proc/nope"),
            (
                "plot traj --from 0 0 0 --to 1 1 1 --out a.toml/x",
                2,
                "is not a directory",
            ),
            ("urdf --out no/such/dir/x.urdf", 2, "no directory"),
            // Never replaced by the rename that writes an output whole.
            ("urdf --out fifo", 2, "it is a FIFO"),
            ("urdf --out /dev/null", 2, "it is a character device"),
            (
                "calibrate extrinsics frame.png --camera cam.toml --out fifo",
                2,
                "it is a FIFO",
            ),
            // A typo for --config: the file named as the arm's device is never written to.
            (
                "arm --link hid:full.toml state",
                2,
                "full.toml is a regular file, not a hidraw device",
            ),
            (
                "arm --link hid:fifo state",
                2,
                "fifo is a FIFO, not a hidraw device",
            ),
            ("arm --link hid:/dev/null state", 2, "not a hidraw device"),
            ("arm --link udp://127.0.0.1:0 state", 2, "names port 0"),
        ],
    );
}

#[test]
fn requests_that_cannot_be_met_say_so() {
    let dir = fixtures("hostile-unmet");
    config_with(&dir, "far.toml", "approach_mm = 45.0", "approach_mm = 400.0");
    std::fs::write(dir.join("mixed.csv"), "100,0,140\n100,,0,140\n100,0,140,\n").unwrap();
    std::fs::write(dir.join("unreachable.csv"), "100,0,140\n900,0,0\n").unwrap();
    check(
        &dir,
        &[
            // Every ball out of reach: the sort runs, and fails with the reason.
            (
                "--config far.toml sort --balls 2",
                3,
                "sorted 0 of 2 balls: target",
            ),
            ("ik --batch mixed.csv", 2, "2 line(s) of mixed.csv are malformed"),
            (
                "ik --batch unreachable.csv",
                3,
                "1 target(s) of unreachable.csv cannot be met",
            ),
            (
                "vision tune frame.png --colors red,red",
                2,
                "colour `red` is listed twice",
            ),
        ],
    );
}

#[test]
fn a_closed_or_full_stdout_ends_cleanly() {
    let dir = fixtures("hostile-stdout");
    for args in [
        "fk 0 30 0 --json",
        "ik 100 0 140 --json",
        "config",
        "urdf",
        "traj --from 0 0 0 --to 1 1 1 --json",
        "ik --batch targets.csv --json",
    ] {
        let args: Vec<&str> = args.split_whitespace().collect();
        let args = args.as_slice();
        let full = std::fs::File::create("/dev/full").unwrap();
        let ran = run_bounded(&dir, args, Stdio::from(full));
        assert_eq!(ran.status, Some(1), "{args:?}: {}", ran.stderr);
        assert!(
            ran.stderr.starts_with("error: cannot write to standard output")
                && !ran.stderr.contains("panicked"),
            "{args:?}: {}",
            ran.stderr
        );
        // A reader that has gone: no message, no panic.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let ran = run_bounded(&dir, args, Stdio::from(writer));
        assert_eq!(ran.status, Some(0), "{args:?}: {}", ran.stderr);
        assert_eq!(ran.stderr, "", "{args:?}");
    }
}

#[test]
fn urdf_json_is_json_and_names_are_escaped() {
    let out = run(&["urdf", "--json", "--name", "\"><x/>"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    let xml = v["urdf"].as_str().unwrap();
    assert!(xml.contains("<robot name=\"&quot;&gt;&lt;x/&gt;\">"), "{xml}");
    let robot = urdf_rs::read_from_string(xml).expect("the URDF parses");
    assert_eq!(robot.name, "\"><x/>");
}

#[test]
fn a_target_on_the_edge_of_the_workspace_is_reached() {
    // FK of (0°, −45°, −90°), both joints at their limits, typed to four decimals.
    for solver in ["analytic", "numeric"] {
        let out = run(&[
            "ik",
            "--json",
            "--solver",
            solver,
            "--",
            "-141.4214",
            "0",
            "236.4214",
        ]);
        assert!(
            out.status.success(),
            "{solver}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let q: Vec<f64> = v["q_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(
            (q[1] + 45.0).abs() < 1e-3 && (q[2] + 90.0).abs() < 1e-3,
            "{solver}: {q:?}"
        );
        assert!(v["residual_mm"].as_f64().unwrap() < 1e-3);
    }
    // A hundredth of a millimetre beyond is beyond.
    let out = run(&["ik", "--", "-141.43", "0", "236.4214"]);
    assert_eq!(out.status.code(), Some(3));
}

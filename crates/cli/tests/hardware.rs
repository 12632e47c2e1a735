//! The hardware commands end to end: `emulate` in a child process, `arm` and `servo` talking to
//! it through the real drivers.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

mod common;

use common::{bin, json, run};

use std::process::Stdio;
use std::time::{Duration, Instant};

use serde_json::Value;

/// An emulator child process, ended when dropped, and its address.
struct Emulator {
    _child: common::Running,
    address: String,
}

fn emulate(args: &[&str]) -> Emulator {
    let (child, v) = common::emulator(args);
    let address = v["udp"].as_str().or(v["lx224"].as_str()).unwrap().to_owned();
    Emulator {
        _child: child,
        address,
    }
}

/// `servo scan --json` on `port`: the document and the ids found.
fn scan_ids(port: &str) -> (Value, Vec<u64>) {
    let scan = json(&["servo", "--port", port, "scan", "--json"]);
    let ids = scan["servos"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_u64().unwrap())
        .collect();
    (scan, ids)
}

#[test]
fn arm_over_udp_moves_to_a_target() {
    let emu = emulate(&["--udp", "127.0.0.1:0"]);
    let link = emu.address.clone();
    let state = json(&["arm", "--link", &link, "state", "--json"]);
    // The emulator powers up at the homing pose.
    assert!((state["q_deg"][1].as_f64().unwrap() - 86.14).abs() < 0.5);
    let moved = json(&["arm", "--link", &link, "move-to", "100", "0", "140", "--json"]);
    let p: Vec<f64> = moved["position_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        ((p[0] - 100.0).powi(2) + p[1].powi(2) + (p[2] - 140.0).powi(2)).sqrt() < 3.0,
        "{p:?}"
    );
    assert!(moved["final_error_deg"].as_f64().unwrap() <= 1.0);
    assert_eq!(
        json(&["arm", "--link", &link, "gripper", "close", "--json"])["gripper"],
        0
    );
    let out = run(&["arm", "--link", &link, "move-to", "400", "0", "0"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("out of reach"));
    assert_eq!(
        run(&["arm", "--link", &link, "gripper", "wide"]).status.code(),
        Some(2)
    );
}

#[test]
fn the_tool_never_goes_below_the_table_and_a_pose_at_a_limit_is_taught_inside_it() {
    let emu = emulate(&["--udp", "127.0.0.1:0"]);
    let link = emu.address.clone();
    // A target below the table is refused, exit 3, and the arm stays.
    let before = json(&["arm", "--link", &link, "state", "--json"]);
    let out = run(&["arm", "--link", &link, "move-to", "100", "0", "-20"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("below the table"),
        "{out:?}"
    );
    let after = json(&["arm", "--link", &link, "state", "--json"]);
    assert!((before["q_deg"][1].as_f64().unwrap() - after["q_deg"][1].as_f64().unwrap()).abs() < 0.5);
    // Jogging down 5 mm at a time from 20 mm over the table: the steps below it are refused.
    json(&["arm", "--link", &link, "move-to", "150", "0", "20", "--json"]);
    let out = run_with_keys(&["arm", "--link", &link, "jog", "--json"], &"f".repeat(8));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let jogged: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(jogged["moves"], 4, "{jogged}");
    assert_eq!(jogged["refused"], 4, "{jogged}");
    assert!(jogged["position_mm"][2].as_f64().unwrap() > -1.0, "{jogged}");
    // Base at −90° (its limit, read a hair past it): the home taught there loads again.
    json(&[
        "arm",
        "--link",
        &link,
        "move-joints",
        "-90",
        "30",
        "-10",
        "--json",
    ]);
    let dir = common::scratch("floor");
    let config = dir.join("hephaestus.toml");
    std::fs::write(&config, run(&["config"]).stdout).unwrap();
    let cfg = common::s(&config);
    let taught = json(&["--config", cfg, "arm", "--link", &link, "teach", "home", "--json"]);
    assert!(taught["position_mm"][2].as_f64().unwrap() > 0.0, "{taught}");
    // A bin of a colour no class produces is refused, and the file stays as it was.
    let kept = std::fs::read_to_string(&config).unwrap();
    for colour in ["purple", "Red"] {
        let out = run(&["--config", cfg, "arm", "--link", &link, "teach", "bin", colour]);
        assert_eq!(out.status.code(), Some(2), "{colour}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("is no [vision] class"),
            "{out:?}"
        );
    }
    assert_eq!(std::fs::read_to_string(&config).unwrap(), kept);
    // The offsets' whole configuration never over the one in use, nor over a photo.
    for out in [cfg, "photo.png"] {
        let ran = run(&[
            "--config",
            cfg,
            "arm",
            "--link",
            &link,
            "calibrate-offsets",
            "--out",
            out,
        ]);
        assert_eq!(ran.status.code(), Some(2), "{out}: {ran:?}");
    }
    assert_eq!(std::fs::read_to_string(&config).unwrap(), kept);
    assert_eq!(run(&["--config", cfg, "config"]).status.code(), Some(0));
    // A home below the table is refused by the loader, naming the key.
    let text = std::fs::read_to_string(&config).unwrap();
    let low = dir.join("low.toml");
    let home = text.lines().find(|l| l.starts_with("home_mm")).unwrap();
    std::fs::write(&low, text.replace(home, "home_mm = [150.0, 0.0, -5.0]")).unwrap();
    let out = run(&["--config", common::s(&low), "fk", "0", "0", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("sorter.home_mm") && err.contains("below the table"),
        "{err}"
    );
}

#[test]
fn a_silent_arm_is_a_clear_error_not_a_hang() {
    let emu = emulate(&["--udp", "127.0.0.1:0", "--fault", "silent"]);
    let t0 = Instant::now();
    let out = run(&["arm", "--link", &emu.address, "state"]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no reply from the arm"), "{err}");
    assert!(t0.elapsed() < Duration::from_secs(5));
}

#[test]
fn a_silent_joint_mid_move_is_a_safe_stop() {
    let emu = emulate(&["--udp", "127.0.0.1:0", "--fault", "silent:2"]);
    let out = run(&["arm", "--link", &emu.address, "move-to", "150", "60", "40"]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("joint 2 (shoulder)") && err.contains("arm stopped"),
        "{err}"
    );
}

#[test]
fn servo_commands_over_the_emulated_bus() {
    let emu = emulate(&["--lx224"]);
    let port = emu.address.clone();
    let (_, ids) = scan_ids(&port);
    assert_eq!(ids, [1, 2, 3]);
    assert_eq!(
        json(&["servo", "--port", &port, "read", "2", "--json"])["position"],
        500
    );
    json(&["servo", "--port", &port, "move", "1", "700", "100", "--json"]);
    std::thread::sleep(Duration::from_millis(250));
    assert_eq!(
        json(&["servo", "--port", &port, "read", "1", "--json"])["position"],
        700
    );
    assert_eq!(
        json(&["servo", "--port", &port, "limits", "3", "100", "900", "--json"])["max"],
        900
    );
    assert_eq!(
        json(&["servo", "--port", &port, "offset", "3", "-12", "--json"])["offset"],
        -12
    );
    assert_eq!(
        json(&["servo", "--port", &port, "torque", "3", "off", "--json"])["torque"],
        false
    );
    assert_eq!(
        json(&["servo", "--port", &port, "vin", "1", "--json"])["vin_mv"],
        7400
    );
    assert!(json(&["servo", "--port", &port, "temp", "1", "--json"])["temp_c"].is_u64());
    assert_eq!(
        json(&["servo", "--port", &port, "id", "3", "7", "--json"])["id"],
        7
    );
    let out = run(&["servo", "--port", &port, "read", "3"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("servo 3 does not answer"));
    assert_eq!(
        run(&["servo", "--port", &port, "move", "1", "1500", "100"])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn arm_over_the_bus_with_the_host_planner() {
    let emu = emulate(&["--lx224"]);
    let link = format!("lx224:{}", emu.address);
    let moved = json(&["arm", "--link", &link, "move-joints", "10", "20", "-10", "--json"]);
    let q: Vec<f64> = moved["q_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for (got, want) in q.iter().zip([10.0, 20.0, -10.0]) {
        assert!((got - want).abs() < 1.0, "{q:?}");
    }
    // The gripper is not on the bus: asked for, the answer says why and what to use instead.
    let out = run(&["arm", "--link", &link, "gripper", "close"]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("LX-224 bus cannot drive") && err.contains("--link hid"),
        "{err}"
    );
    // A sort grasps, so it is refused before the camera or the bus is opened (neither the
    // camera files nor the camera exist here).
    let out = run(&[
        "sort",
        "--link",
        &link,
        "--camera-url",
        "http://127.0.0.1:9/f.jpg",
        "--camera",
        "none.toml",
        "--extrinsics",
        "none.toml",
    ]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot sort over lx224:") && err.contains("--link hid"),
        "{err}"
    );
    let after = json(&["arm", "--link", &link, "state", "--json"]);
    assert!(
        (after["q_deg"][0].as_f64().unwrap() - 10.0).abs() < 1.0,
        "nothing moved: {after}"
    );
}

#[test]
fn a_gripper_servo_on_the_bus_grasps_when_the_configuration_names_it() {
    let emu = emulate(&["--lx224", "--gripper-servo", "4"]);
    let link = format!("lx224:{}", emu.address);
    let dir = common::scratch("bus-gripper");
    let config = dir.join("hephaestus.toml");
    let text = String::from_utf8(run(&["config"]).stdout).unwrap().replacen(
        "[[link.lx224]]",
        "[link.lx224_gripper]\nid = 4\nopen_ticks = 700.0\nclosed_ticks = 300.0\n\n[[link.lx224]]",
        1,
    );
    std::fs::write(&config, text).unwrap();
    let cfg = common::s(&config);
    for (opening, ticks) in [("close", 300), ("open", 700), ("90", 500)] {
        json(&[
            "--config", cfg, "arm", "--link", &link, "gripper", opening, "--json",
        ]);
        std::thread::sleep(Duration::from_millis(400));
        let read = json(&["servo", "--port", &emu.address, "read", "4", "--json"]);
        let at = read["position"].as_i64().unwrap();
        assert!((at - ticks).abs() <= 3, "{opening}: servo 4 at {at}, not {ticks}");
    }
    // A gripper id that is a joint's is refused, naming the key.
    let bad = std::fs::read_to_string(&config)
        .unwrap()
        .replace("id = 4\nopen", "id = 2\nopen");
    std::fs::write(&config, bad).unwrap();
    let out = run(&["--config", cfg, "arm", "--link", &link, "gripper", "close"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("link.lx224_gripper"));
}

#[test]
fn bad_fault_and_link_specs_exit_2() {
    assert_eq!(
        run(&["emulate", "--udp", "127.0.0.1:0", "--fault", "melt"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(
        run(&["arm", "--link", "carrier-pigeon", "state"]).status.code(),
        Some(2)
    );
}

#[test]
fn poisoned_datagrams_neither_kill_nor_poison_the_emulator() {
    use hephaestus_link::{Packet, command};
    let emu = emulate(&["--udp", "127.0.0.1:0"]);
    let addr = emu.address.trim_start_matches("udp://").to_owned();
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.set_read_timeout(Some(Duration::from_millis(500))).unwrap();
    for values in [
        [f32::INFINITY, 0.0, 10.0, 20.0, 30.0],
        [3.4e38, 0.0, 10.0, 20.0, 30.0],
        [100.0, 0.0, f32::NAN, 20.0, 30.0],
        [100.0, f32::NAN, 10.0, f32::NEG_INFINITY, 30.0],
    ] {
        let p = Packet::with_floats(command::SET_SETPOINT, &values);
        socket.send_to(&p.bytes, &addr).unwrap();
        let mut buf = [0u8; 64];
        let (n, _) = socket.recv_from(&mut buf).expect("the board still answers");
        assert_eq!(Packet::decode(&buf[..n]).unwrap().id(), command::SET_SETPOINT);
    }
    let state = json(&["arm", "--link", &emu.address, "state", "--json"]);
    let q = state["q_deg"].as_array().unwrap();
    assert!(
        q.iter().all(|v| v.as_f64().is_some_and(f64::is_finite)),
        "{state}"
    );
    let moved = json(&[
        "arm",
        "--link",
        &emu.address,
        "move-joints",
        "10",
        "20",
        "-10",
        "--json",
    ]);
    assert!(moved["final_error_deg"].as_f64().unwrap() <= 1.0, "{moved}");
}

#[test]
fn a_new_servo_id_that_is_taken_is_refused() {
    let emu = emulate(&["--lx224"]);
    let port = emu.address.clone();
    let out = run(&["servo", "--port", &port, "id", "1", "2"]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("id 2 is taken"), "{err}");
    let (_, ids) = scan_ids(&port);
    assert_eq!(ids, [1, 2, 3], "both servos keep their ids");
}

#[test]
fn scan_finds_every_servo_on_a_lossy_line() {
    let emu = emulate(&["--lx224", "--fault", "drop:0.4"]);
    let (scan, ids) = scan_ids(&emu.address);
    assert_eq!(ids, [1, 2, 3], "{scan}");
}

#[cfg(unix)]
#[test]
fn ctrl_c_mid_move_holds_the_arm_where_it_is() {
    use nix::sys::signal::Signal;
    let emu = emulate(&["--udp", "127.0.0.1:0"]);
    let before = json(&["arm", "--link", &emu.address, "state", "--json"]);
    let out = common::signalled(
        &["arm", "--link", &emu.address, "move-to", "150", "80", "30"],
        Duration::from_millis(500),
        Signal::SIGINT,
        Duration::from_secs(10),
    );
    assert_eq!(out.status.code(), Some(130));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("interrupted") && err.contains("stopped where it was"),
        "{err}"
    );
    // Part-way, and it stays there: its goal is where it stopped.
    std::thread::sleep(Duration::from_millis(300));
    let after = json(&["arm", "--link", &emu.address, "state", "--json"]);
    let at = |v: &Value, key: &str| -> Vec<f64> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (p0, p1) = (at(&before, "position_mm"), at(&after, "position_mm"));
    let moved = p0
        .iter()
        .zip(&p1)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    let to_target = [150.0, 80.0, 30.0]
        .iter()
        .zip(&p1)
        .map(|(a, b)| (a - b).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(moved > 5.0 && to_target > 5.0, "{p0:?} → {p1:?}");
    let (q, goal) = (at(&after, "q_deg"), at(&after, "goal_deg"));
    assert!(
        q.iter().zip(&goal).all(|(a, b)| (a - b).abs() < 1.0),
        "{q:?} vs goal {goal:?}"
    );
}

/// Run the binary with `args` and `keys` on its stdin, to its end.
fn run_with_keys(args: &[&str], keys: &str) -> std::process::Output {
    use std::io::Write;
    let mut child = bin()
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(keys.as_bytes()).unwrap();
    child.wait_with_output().unwrap()
}

#[test]
#[ignore = "runs on the wall clock: about 20 s of arm moves"]
fn jog_teach_and_measure_the_board_on_the_emulated_arm() {
    let emu = emulate(&["--udp", "127.0.0.1:0"]);
    let link = emu.address.as_str();
    let dir = common::scratch("teach");
    let config = dir.join("hephaestus.toml");
    let text = format!(
        "# my bench\n{}",
        String::from_utf8(run(&["config"]).stdout).unwrap()
    );
    std::fs::write(&config, &text).unwrap();
    let cfg = common::s(&config);

    // Jog: three steps of 5 mm along x, one up; a step past the reach is refused, not fatal.
    json(&["arm", "--link", link, "move-to", "120", "0", "60", "--json"]);
    let out = run_with_keys(&["arm", "--link", link, "jog", "--json"], "dddr]]]]]ddddddddddq");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let jogged: Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = &jogged["position_mm"];
    assert!(jogged["refused"].as_u64().unwrap() >= 1, "{jogged}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("refused, the arm stays"));
    assert!((p[2].as_f64().unwrap() - 65.0).abs() < 1.0, "{jogged}");

    // Teach home and a bin: the file keeps its comment, and reads back as taught.
    let taught = json(&["--config", cfg, "arm", "--link", link, "teach", "home", "--json"]);
    let home: Vec<f64> = taught["position_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    json(&[
        "--config", cfg, "arm", "--link", link, "teach", "bin", "red", "--json",
    ]);
    let written = std::fs::read_to_string(&config).unwrap();
    assert!(written.starts_with("# my bench\n"), "{written}");
    let shown = json(&["--config", cfg, "config", "--json"]);
    for k in 0..3 {
        assert!(
            (shown["sorter"]["home_mm"][k].as_f64().unwrap() - home[k]).abs() < 0.01,
            "{shown}"
        );
    }
    let red = shown["sorter"]["bins"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["color"] == "red")
        .unwrap()
        .clone();
    assert!(
        (red["drop_mm"][0].as_f64().unwrap() - home[0]).abs() < 0.5,
        "{red}"
    );
    assert_eq!(
        run(&["arm", "--link", link, "teach", "home"]).status.code(),
        Some(2)
    );

    // The board's corners (0,0), (8,0), (4,4) lie at robot (50,−100,0), (50,100,0), (150,0,0)
    // with the default transform: touch them in 25 mm steps and fit.
    json(&["arm", "--link", link, "move-to", "50", "-100", "0", "--json"]);
    let args = [
        "--config",
        cfg,
        "calibrate",
        "board-to-robot",
        "--link",
        link,
        "--corners",
        "0,0",
        "8,0",
        "4,4",
        "--step-mm",
        "25",
        "--json",
    ];
    let out = run_with_keys(&args, "\nwwwwwwww\nssssdddd\n");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Each prompt says where the present fit puts the corner: a place to start from.
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("from corner (0, 0), the grid's first inner corner"),
        "{said}"
    );
    assert!(said.contains("corner (8, 0) (now fitted near robot ("), "{said}");
    let fit: Value = serde_json::from_slice(&out.stdout).unwrap();
    let residuals: Vec<f64> = fit["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["residual_mm"].as_f64().unwrap())
        .collect();
    assert!(residuals.iter().all(|r| *r < 1.0), "{fit}");
    let shown = json(&["--config", cfg, "config", "--json"]);
    let m = &shown["workspace"]["board_to_robot"]["matrix"];
    let want = [
        [0.0, 1.0, 0.0, 50.0],
        [1.0, 0.0, 0.0, -100.0],
        [0.0, 0.0, -1.0, 0.0],
    ];
    for (r, row) in want.iter().enumerate() {
        for (c, w) in row.iter().enumerate() {
            let tol = if c == 3 { 1.0 } else { 0.01 };
            assert!((m[r][c].as_f64().unwrap() - w).abs() < tol, "{m}");
        }
    }

    // A corner named wrongly is caught by its residual, and nothing is written.
    json(&["arm", "--link", link, "move-to", "50", "-100", "0", "--json"]);
    let before = std::fs::read_to_string(&config).unwrap();
    let mut wrong = args;
    wrong[9] = "4,5";
    let out = run_with_keys(&wrong, "\nwwwwwwww\nssssdddd\n");
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nothing written"));
    assert_eq!(std::fs::read_to_string(&config).unwrap(), before);
    // Input that ends before the last corner writes nothing either.
    json(&["arm", "--link", link, "move-to", "50", "-100", "0", "--json"]);
    let out = run_with_keys(&args, "\nwww");
    assert_eq!(out.status.code(), Some(3));
    assert_eq!(std::fs::read_to_string(&config).unwrap(), before);
}

#[cfg(unix)]
#[test]
fn ctrl_c_on_the_bus_then_the_torque_policy() {
    use nix::sys::signal::Signal;
    // Ctrl-C for one, SIGTERM (a service manager's stop) for the other: the same safe stop.
    for (policy, torque_after, signal) in [
        ("hold", true, Signal::SIGINT),
        ("release", false, Signal::SIGTERM),
    ] {
        let emu = emulate(&["--lx224"]);
        let link = format!("lx224:{}", emu.address);
        let dir = common::scratch(&format!("on-stop-{policy}"));
        let config = dir.join("hephaestus.toml");
        let text = String::from_utf8(run(&["config"]).stdout).unwrap().replacen(
            "on_stop = \"hold\"",
            &format!("on_stop = \"{policy}\""),
            1,
        );
        std::fs::write(&config, text).unwrap();
        let cfg = common::s(&config);
        let args = [
            "--config",
            cfg,
            "arm",
            "--link",
            &link,
            "move-joints",
            "60",
            "50",
            "-40",
        ];
        let out = common::signalled(&args, Duration::from_millis(500), signal, Duration::from_secs(10));
        assert_eq!(out.status.code(), Some(130), "{policy}");
        for id in ["1", "2", "3"] {
            let read = json(&["servo", "--port", &emu.address, "read", id, "--json"]);
            assert_eq!(read["torque"], torque_after, "{policy}: servo {id}: {read}");
        }
        // Stopped part-way: the base is neither where it started (0°) nor at 60°.
        let base = json(&["servo", "--port", &emu.address, "read", "1", "--json"]);
        let deg = (base["position"].as_f64().unwrap() - 500.0) * 0.24;
        assert!(deg > 3.0 && deg < 57.0, "{policy}: base at {deg}°");
    }
}

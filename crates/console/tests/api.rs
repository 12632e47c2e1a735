//! The console's JSON API without a browser: every endpoint and every error status, the
//! security checks, STOP during a long move (checked in the emulator's truth), a page gone,
//! teaching and saving into a configuration file, and a whole sort.

#![allow(clippy::unwrap_used)]

mod common;

use std::time::{Duration, Instant};

use common::{Documented, Setup, ask, bench};
use hephaestus_config::Config;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// `PUT /api/vision` of `classes` from client `a`, saved or not.
/// The simulated bench's console over the built-in configuration written out, comments and
/// all, to a file of its own (kept while the directory lives).
fn bench_with_config_file() -> (tempfile::TempDir, std::path::PathBuf, common::Bench) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hephaestus.toml");
    std::fs::write(&path, Config::default().to_commented_toml()).unwrap();
    let b = bench(Setup {
        config_path: Some(path.clone()),
        ..Setup::default()
    });
    (dir, path, b)
}

fn put_classes(b: &common::Bench, classes: &serde_json::Value, save: bool) -> common::Answer {
    let body = serde_json::json!({ "classes": classes, "save": save }).to_string();
    b.send("PUT", "/api/vision", "a", &body)
}

/// The pixels the mask at `path` lights.
fn lit(b: &common::Bench, path: &str) -> usize {
    let mask = image::load_from_memory(&b.get(path).body).unwrap().to_rgb8();
    mask.pixels().filter(|p| p.0 != [0, 0, 0]).count()
}

#[test]
fn every_endpoint_answers_and_every_error_has_its_status() {
    let b = bench(Setup {
        balls: 4,
        ..Setup::default()
    });
    // The page and its parts.
    let page = b.get("/");
    assert_eq!(page.status, 200);
    assert!(page.text().contains("Hephaestus bench console"));
    assert_eq!(b.get("/app.js").status, 200);
    assert_eq!(b.get("/style.css").status, 200);

    let doc = Documented::read();
    // State and scene.
    doc.check("GET /api/state", &b.get("/api/state"));
    doc.check("GET /api/scene", &b.get("/api/scene"));
    let s = b.state();
    assert_eq!(s["joints_deg"].as_array().unwrap().len(), 3);
    assert_eq!(s["chain_mm"].as_array().unwrap().len(), 5);
    assert_eq!(s["calibrated"], false);
    assert_eq!(s["hands"], true);
    let scene = b.get("/api/scene").json();
    assert_eq!(scene["board_mm"].as_array().unwrap().len(), 4);
    assert_eq!(scene["bins"].as_array().unwrap().len(), 4);

    // The camera: frames (plain and drawn), detections, masks.
    for path in ["/api/frame.jpg", "/api/frame.jpg?overlay=1"] {
        let f = b.get(path);
        assert_eq!(f.status, 200, "{path}");
        assert!(f.head.contains("image/jpeg"));
        let img = image::load_from_memory(&f.body).unwrap();
        assert_eq!((img.width(), img.height()), (800, 600));
    }
    // The balls went down after the camera started: a frame after them.
    std::thread::sleep(Duration::from_millis(300));
    let detections = b.get("/api/detections");
    doc.check("GET /api/detections", &detections);
    let d = detections.json();
    assert_eq!(d["balls"].as_array().unwrap().len(), 4, "{d}");
    let red = b.get("/api/mask.png?class=red");
    assert_eq!(red.status, 200);
    assert!(red.head.contains("image/png"));
    let red = lit(&b, "/api/mask.png?class=red");
    assert!(red > 300, "a red ball of r ≈ 12 px lights {red} pixels");
    assert!(lit(&b, "/api/mask.png") > 3 * red);
    assert_eq!(b.get("/api/mask.png?class=purple").status, 400);

    // Vision: read, change live (a narrower red band lights fewer pixels), refuse bad bands.
    doc.check("GET /api/vision", &b.get("/api/vision"));
    let v = b.get("/api/vision").json();
    let mut classes = v["classes"].clone();
    // The four balls and pink, recognised only to be rejected.
    assert_eq!(classes.as_array().unwrap().len(), 5);
    assert_eq!(classes[4]["target"], false);
    classes[0]["min_saturation"] = 0.99.into();
    let put = put_classes(&b, &classes, false);
    doc.check("PUT /api/vision", &put);
    std::thread::sleep(Duration::from_millis(400));
    assert!(lit(&b, "/api/mask.png?class=red") < red / 2);
    let mut overlapping = classes.clone();
    overlapping[0]["hue_deg"] = serde_json::json!([335.0, 30.0]);
    let bad = put_classes(&b, &overlapping, false);
    assert_eq!(bad.status, 400, "{}", bad.text());
    assert!(
        bad.json()["error"].as_str().unwrap().contains("overlap"),
        "{}",
        bad.text()
    );
    let unsaved = put_classes(&b, &classes, true);
    assert_eq!(unsaved.status, 409, "no --config file: {}", unsaved.text());
    assert_eq!(b.send("PUT", "/api/vision", "a", "{not json").status, 400);

    // The arm: a jog moves the tool by its step, in the emulator's truth too.
    let before = b.tool();
    let jog = b.post("/api/jog", "a", &doc.body("POST /api/jog"));
    doc.check("POST /api/jog", &jog);
    let after = jog.json()["position_mm"].clone();
    assert!(
        close(after[0].as_f64().unwrap(), before[0] + 5.0, 0.5),
        "{before:?} → {after}"
    );
    let truth = b.truth();
    assert!(
        close(truth["arm"]["tool_mm"][0].as_f64().unwrap(), before[0] + 5.0, 0.5),
        "{truth}"
    );
    let joint = b.post("/api/jog", "a", r#"{"joint": 1, "step_deg": 2}"#);
    assert_eq!(joint.status, 200, "{}", joint.text());
    for bad in [
        r#"{"axis": "q", "step_mm": 5}"#,
        r#"{"joint": 4, "step_deg": 2}"#,
        r#"{"axis": "x", "step_mm": 1e9}"#,
        r#"{"axis": "x"}"#,
        r#"{"axis": "x", "step_mm": 5, "joint": 1}"#,
        "[]",
    ] {
        let a = b.post("/api/jog", "a", bad);
        assert_eq!(a.status, 400, "{bad}: {}", a.text());
        assert!(a.json()["error"].is_string());
    }
    // Refused moves say why, with 409, and leave the arm where it was.
    let far = b.post("/api/move", "a", r#"{"tool_mm": [1000, 0, 100]}"#);
    assert_eq!(far.status, 409, "{}", far.text());
    let low = b.post("/api/move", "a", r#"{"tool_mm": [100, 0, -50]}"#);
    assert_eq!(low.status, 409);
    assert!(
        low.json()["error"].as_str().unwrap().contains("below the table"),
        "{}",
        low.text()
    );
    assert_eq!(b.post("/api/move", "a", r#"{"tool_mm": [1, 2]}"#).status, 400);
    let moved = b.post("/api/move", "a", &doc.body("POST /api/move"));
    doc.check("POST /api/move", &moved);

    // The gripper, in the state and the truth.
    doc.check(
        "POST /api/gripper",
        &b.post("/api/gripper", "a", &doc.body("POST /api/gripper")),
    );
    assert_eq!(b.state()["gripper"], "closed");
    assert_eq!(b.truth()["arm"]["gripper"], 0);
    assert_eq!(b.post("/api/gripper", "a", r#"{"closed": "yes"}"#).status, 400);

    // Teaching needs a configuration file; a bad lesson is bad input.
    assert_eq!(b.post("/api/teach", "a", r#"{"what": "home"}"#).status, 409);
    assert_eq!(b.post("/api/teach", "a", r#"{"what": "moon"}"#).status, 400);

    // One client in control: another is refused (409) but may STOP.
    let other = b.post("/api/jog", "b", r#"{"axis": "x", "step_mm": 5}"#);
    assert_eq!(other.status, 409, "{}", other.text());
    assert!(
        other.json()["error"]
            .as_str()
            .unwrap()
            .contains("controls the arm")
    );
    doc.check("POST /api/stop", &b.post("/api/stop", "b", ""));
    let holder = b.state()["control"].as_str().unwrap().to_owned();
    assert!(holder.starts_with("a-"), "{holder}");

    // A sort before calibration is refused; the board's frame too.
    assert_eq!(b.post("/api/sort/start", "a", "").status, 409);
    let frame = b.get("/api/board").json();
    assert!(
        frame["origin"].is_null(),
        "no picture before calibration: {frame}"
    );
    let sort_stop = b.post("/api/sort/stop", "b", "");
    doc.check("POST /api/sort/stop", &sort_stop);
    assert_eq!(sort_stop.json()["stopping"], false);
    doc.check("GET /api/board", &b.get("/api/board"));
    doc.check("GET /api/corners", &b.get("/api/corners"));
    doc.check("GET /api/calibration", &b.get("/api/calibration"));

    // The simulated bench's hands.
    assert_eq!(b.post("/api/balls", "a", r#"{"n": 0}"#).status, 400);
    let put = b.post("/api/balls", "a", r#"{"n": 1, "seed": 9}"#);
    doc.check("POST /api/balls", &put);
    assert_eq!(put.json()["put"], 1);

    // Paths and methods.
    assert_eq!(b.get("/api/nothing").status, 404);
    assert_eq!(b.get("/api/jog").status, 405);
    assert_eq!(b.send("DELETE", "/api/state", "a", "").status, 405);

    // Control: released, taken again (the holder's own secret back), acknowledged.
    let secret = b.secret("a").unwrap();
    let again = ask(
        b.addr,
        "POST",
        "/api/control",
        &[&format!("X-Control: {secret}")],
        &doc.body("POST /api/control"),
    );
    doc.check("POST /api/control", &again);
    assert_eq!(again.json()["secret"], secret.as_str());
    let ack = b.post("/api/control/ack", "a", &doc.body("POST /api/control/ack"));
    doc.check("POST /api/control/ack", &ack);
    doc.check(
        "POST /api/control/release",
        &b.post("/api/control/release", "a", ""),
    );
    assert!(b.state()["control"].is_null());
    b.forget("a");

    // Streams: the first event (its id, then its data), the first MJPEG part.
    let events = first_bytes(b.addr, "/api/events", 64);
    assert!(
        events.contains("text/event-stream") && events.contains("id: ") && events.contains("data: {"),
        "{events}"
    );
    let stream = first_bytes(b.addr, "/api/stream", 64);
    assert!(
        stream.contains("--frame") && stream.contains("image/jpeg"),
        "{stream}"
    );
}

/// The head and the first bytes of a streamed answer.
fn first_bytes(addr: std::net::SocketAddr, path: &str, n: usize) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    while out.len() < n + 200 {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(k) => out.extend_from_slice(&buf[..k]),
        }
        let text = String::from_utf8_lossy(&out);
        if text.contains("\r\n\r\n") && text.split("\r\n\r\n").nth(1).is_some_and(|b| b.len() >= n) {
            break;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A token of 16 random bytes, as `openssl rand -hex 16` makes one.
const TOKEN: &str = "3f9c2a71e5d04b8f9a6c1e2d7b4f0a93";

#[test]
fn another_site_or_host_is_turned_away_and_a_token_guards_every_request() {
    let b = bench(Setup {
        token: Some(TOKEN.into()),
        ..Setup::default()
    });
    assert_eq!(b.get("/api/state").status, 401);
    assert_eq!(b.get("/").status, 401);
    assert_eq!(b.get("/api/state?token=wrong").status, 401);
    assert_eq!(b.get(&format!("/api/state?token={TOKEN}")).status, 200);
    let bearer_line = format!("Authorization: Bearer {TOKEN}");
    let bearer = ask(b.addr, "GET", "/api/state", &[&bearer_line], "");
    assert_eq!(bearer.status, 200);
    assert!(b.console.url().ends_with(&format!("/?token={TOKEN}")));
    // The page opened with the token trades it for a cookie and leaves it out of its address.
    let opened = b.get(&format!("/?token={TOKEN}"));
    assert_eq!(opened.status, 303, "{}", opened.head);
    let head = opened.head.to_ascii_lowercase();
    assert!(head.contains("location: /\r\n"), "{head}");
    let cookie = format!("hephaestus-token-{}={TOKEN}", b.addr.port());
    assert!(
        head.contains(&cookie) && head.contains("httponly") && head.contains("samesite=strict"),
        "{head}"
    );
    let with_cookie = format!("Cookie: {cookie}");
    assert_eq!(ask(b.addr, "GET", "/app.js", &[&with_cookie], "").status, 200);
    assert_eq!(ask(b.addr, "GET", "/api/state", &[&with_cookie], "").status, 200);
    let taken = ask(b.addr, "POST", "/api/control", &[&bearer_line], "");
    assert_eq!(taken.status, 200, "{}", taken.text());
    let control = format!("X-Control: {}", taken.json()["secret"].as_str().unwrap());
    // A page of another site in the same browser: its POST carries its Origin.
    let cross = ask(
        b.addr,
        "POST",
        "/api/jog",
        &[&bearer_line, "Origin: http://evil.example", &control],
        r#"{"axis": "x", "step_mm": 5}"#,
    );
    assert_eq!(cross.status, 403, "{}", cross.text());
    let own = format!("Origin: http://{}", b.addr);
    let same = ask(
        b.addr,
        "POST",
        "/api/jog",
        &[&bearer_line, &own, "Sec-Fetch-Site: same-origin", &control],
        r#"{"axis": "x", "step_mm": 5}"#,
    );
    assert_eq!(same.status, 200, "{}", same.text());
    // A name rebound to 127.0.0.1 by another site's DNS.
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(b.addr).unwrap();
    write!(
        s,
        "GET /api/state?token={TOKEN} HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut answer = String::new();
    s.read_to_string(&mut answer).unwrap();
    assert!(answer.starts_with("HTTP/1.1 403"), "{answer}");
    // A body past the server's limit, refused before it is read.
    let huge = ask(
        b.addr,
        "POST",
        &format!("/api/jog?token={TOKEN}"),
        &["Content-Length: 100000000000"],
        "",
    );
    assert!(huge.status == 413 || huge.status == 400, "{}", huge.status);
}

#[test]
fn beyond_loopback_a_token_is_made_up_and_needed() {
    let b = bench(Setup {
        listen: Some("0.0.0.0:0".into()),
        ..Setup::default()
    });
    let url = b.console.url();
    let token = url.split("token=").nth(1).unwrap();
    assert_eq!(token.len(), 32, "{url}");
    assert_eq!(b.get("/api/state").status, 401);
    assert_eq!(b.get(&format!("/api/state?token={token}")).status, 200);
}

/// The tool, as the emulator knows it.
fn true_tool(b: &common::Bench) -> [f64; 3] {
    let t = b.truth();
    [0, 1, 2].map(|i| t["arm"]["tool_mm"][i].as_f64().unwrap())
}

#[test]
fn stop_during_a_long_move_holds_the_arm_and_the_next_command_goes_through() {
    let b = bench(Setup::default());
    assert_eq!(
        b.post("/api/move", "a", r#"{"tool_mm": [60, 120, 60]}"#).status,
        200
    );
    let mover = {
        let addr = b.addr;
        let control = format!("X-Control: {}", b.secret("a").unwrap());
        std::thread::spawn(move || {
            ask(
                addr,
                "POST",
                "/api/move",
                &[&control],
                r#"{"tool_mm": [60, -120, 60]}"#,
            )
        })
    };
    // Under way: the tool has left where it was.
    let start = true_tool(&b);
    let t = Instant::now();
    while (true_tool(&b)[1] - start[1]).abs() < 20.0 && t.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let clicked = Instant::now();
    assert_eq!(b.post("/api/stop", "b", "").status, 200);
    // Halted: the truth stops changing (two readings 50 ms apart within 0.5 mm).
    let mut last = true_tool(&b);
    let halted = loop {
        std::thread::sleep(Duration::from_millis(50));
        let now = true_tool(&b);
        let still = (0..3).all(|i| (now[i] - last[i]).abs() < 0.5);
        last = now;
        if still || clicked.elapsed() > Duration::from_secs(3) {
            break clicked.elapsed();
        }
    };
    assert!(halted < Duration::from_secs(1), "halted {halted:?} after STOP");
    let answered = mover.join().unwrap();
    assert_eq!(answered.status, 409, "{}", answered.text());
    assert!(answered.text().contains("stopped"), "{}", answered.text());
    // Well short of the goal, and it stays there.
    assert!(last[1] > -100.0, "{last:?}");
    std::thread::sleep(Duration::from_millis(500));
    let later = true_tool(&b);
    assert!((later[1] - last[1]).abs() < 1.0, "{last:?} → {later:?}");
    // The next command goes through a new connection.
    let jog = b.post("/api/jog", "a", r#"{"axis": "z", "step_mm": 5}"#);
    assert_eq!(jog.status, 200, "{}", jog.text());
}

#[test]
fn the_controlling_page_gone_stops_the_arm_and_frees_control() {
    // Joints at 50°/s: the move outlasts the second a page's going takes to be sure of.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("slow-arm.toml");
    let text = Config::default().to_commented_toml();
    let slow = text.replace("max_velocity_deg_s = 150.0", "max_velocity_deg_s = 50.0");
    assert_ne!(slow, text);
    std::fs::write(&path, slow).unwrap();
    let b = bench(Setup {
        config_path: Some(path),
        ..Setup::default()
    });
    let (secret, mut events) = common::reading_page(&b);
    let mover = {
        let addr = b.addr;
        let control = format!("X-Control: {secret}");
        std::thread::spawn(move || {
            ask(
                addr,
                "POST",
                "/api/move",
                &[&control],
                r#"{"tool_mm": [60, -120, 60]}"#,
            )
        })
    };
    events.read_for(Duration::from_millis(300), true);
    // The tab closes.
    drop(events);
    let closed = Instant::now();
    let answered = mover.join().unwrap();
    let after = closed.elapsed();
    assert_eq!(answered.status, 409, "{}", answered.text());
    // Stopped (409), not arrived: the page's going cut the move short.
    assert!(
        after < Duration::from_millis(2500),
        "stopped {after:?} after the page went"
    );
    let s = b.state();
    assert!(s["control"].is_null(), "{s}");
    let narrative = s["sort"]["narrative"].to_string();
    assert!(narrative.contains("went away"), "{narrative}");
    // Another client may take over.
    assert_eq!(
        b.post("/api/jog", "other", r#"{"axis": "z", "step_mm": 5}"#)
            .status,
        200
    );
}

#[test]
fn teaching_and_saved_bands_go_into_the_configuration_file_keeping_its_comments() {
    let (_dir, path, b) = bench_with_config_file();
    assert_eq!(
        b.post("/api/move", "a", r#"{"tool_mm": [110, 10, 120]}"#).status,
        200
    );
    let taught = b.post("/api/teach", "a", r#"{"what": "home"}"#);
    assert_eq!(taught.status, 200, "{}", taught.text());
    assert_eq!(taught.json()["key"], "sorter.home_mm");
    let home = Config::load(&path).unwrap().sorter.home_mm;
    assert!(
        close(home[0], 110.0, 1.0) && close(home[2], 120.0, 1.0),
        "{home:?}"
    );
    // Used from now on: the console reads the file again (the next sort goes home there).
    let scene = b.get("/api/scene").json();
    assert!(
        close(scene["home_mm"][0].as_f64().unwrap(), home[0], 1e-9),
        "{scene}"
    );
    let bin = b.post("/api/teach", "a", r#"{"what": "bin", "color": "red"}"#);
    assert_eq!(bin.status, 200, "{}", bin.text());
    // A bin of no [vision] class makes no valid file: refused, nothing written.
    let before = std::fs::read_to_string(&path).unwrap();
    let purple = b.post("/api/teach", "a", r#"{"what": "bin", "color": "purple"}"#);
    assert_eq!(purple.status, 409, "{}", purple.text());
    assert_eq!(std::fs::read_to_string(&path).unwrap(), before);

    let mut classes = b.get("/api/vision").json()["classes"].clone();
    classes[2]["min_saturation"] = 0.5.into();
    let saved = put_classes(&b, &classes, true);
    assert_eq!(saved.status, 200, "{}", saved.text());
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("# Hue band [from, to]"), "the comments stay");
    assert_eq!(Config::load(&path).unwrap().vision.classes[2].min_saturation, 0.5);
}

#[test]
fn the_board_to_robot_assistant_fits_the_corners_touched_and_saves_a_fit_that_holds() {
    let (_dir, path, b) = bench_with_config_file();
    let frame = b.get("/api/board").json();
    let corners = frame["corners"].as_array().unwrap().clone();
    assert_eq!(corners.len(), 5);
    assert_eq!(corners[0]["index"], serde_json::json!([0, 0]));
    // Too few corners: no fit.
    assert_eq!(b.post("/api/board/fit", "a", "").status, 409);
    // The tip 2 mm above corner `k` where the present transform puts it, recorded as `named`.
    let touch = |k: &serde_json::Value, named: &serde_json::Value| {
        let p = &k["robot_mm"];
        let target = serde_json::json!({ "tool_mm": [p[0], p[1], p[2].as_f64().unwrap() + 2.0] });
        let moved = b.post("/api/move", "a", &target.to_string());
        assert_eq!(moved.status, 200, "{k}: {}", moved.text());
        let body = serde_json::json!({ "corner": named }).to_string();
        assert_eq!(b.post("/api/board/touch", "a", &body).status, 200);
    };
    for k in &corners[..4] {
        touch(k, &k["index"]);
    }
    assert_eq!(b.get("/api/board").json()["touched"].as_array().unwrap().len(), 4);
    let fit = b.post("/api/board/fit", "a", r#"{"save": true}"#);
    assert_eq!(fit.status, 200, "{}", fit.text());
    let fit = fit.json();
    assert!(fit["worst_mm"].as_f64().unwrap() < 1.0, "{fit}");
    let written = Config::load(&path).unwrap().workspace.board_to_robot;
    let default = Config::default().workspace.board_to_robot;
    // The board 2 mm lower in z, the rest as it was.
    for r in 0..3 {
        for c in 0..3 {
            assert!(
                close(written.matrix[r][c], default.matrix[r][c], 0.01),
                "{written:?}"
            );
        }
    }
    assert!(
        close(written.matrix[2][3], default.matrix[2][3] + 2.0, 0.5),
        "{written:?}"
    );
    // Used from now on: the board's frame follows the saved fit.
    let refitted = b.get("/api/board").json();
    let z = refitted["corners"][0]["robot_mm"][2].as_f64().unwrap();
    assert!(close(z, 2.0, 0.5), "{refitted}");
    // A corner named wrongly (the tip on (0, 0) called (1, 0)) leaves a residual: not saved.
    touch(&corners[0], &serde_json::json!([1, 0]));
    let before = std::fs::read_to_string(&path).unwrap();
    let refused = b.post("/api/board/fit", "a", r#"{"save": true, "max_residual_mm": 2}"#);
    assert_eq!(refused.status, 409, "{}", refused.text());
    assert!(refused.text().contains("nothing written"));
    assert_eq!(std::fs::read_to_string(&path).unwrap(), before);
    assert_eq!(
        b.post("/api/board/touch", "a", r#"{"corner": [500, 0]}"#).status,
        400
    );
    assert_eq!(b.post("/api/board/clear", "a", "").json()["touched"], 0);
}

/// A console over an emulated workstation whose firmware has `fault` (the console's start, or
/// why it did not), and the workstation.
fn faulty(
    fault: &str,
) -> (
    Result<hephaestus_console::Console, hephaestus_console::ConsoleError>,
    hephaestus_workstation::Workstation,
) {
    let config = Config::default();
    let workstation =
        hephaestus_workstation::Workstation::spawn(hephaestus_workstation::WorkstationOptions {
            udp: "127.0.0.1:0".into(),
            http: "127.0.0.1:0".into(),
            seed: 3,
            model: config.arm_model().unwrap(),
            faults: hephaestus_sim::FaultPlan::new(&[fault.parse().unwrap()], 1),
            bins: config.sorter.bins_on_table(),
            board_to_robot: None,
            zero_error: Default::default(),
        })
        .unwrap();
    let link = format!("udp://{}", workstation.udp_addr()).parse().unwrap();
    let mut options = hephaestus_console::ConsoleOptions::new(config, link);
    options.listen = "127.0.0.1:0".into();
    (hephaestus_console::Console::spawn(options), workstation)
}

#[test]
fn a_fault_holds_the_arm_until_a_new_connection_is_asked_for() {
    // The shoulder's servo stops answering (the paper's loose wire).
    let (console, _workstation) = faulty("silent:2");
    let console = console.unwrap();
    let addr = console.addr();
    let taken = ask(addr, "POST", "/api/control", &[], "");
    let control = format!("X-Control: {}", taken.json()["secret"].as_str().unwrap());
    let jog = || {
        ask(
            addr,
            "POST",
            "/api/jog",
            &[&control],
            r#"{"axis": "z", "step_mm": 5}"#,
        )
    };
    let first = jog();
    assert_eq!(first.status, 503, "{}", first.text());
    assert!(
        first.text().contains("shoulder"),
        "the fault names the joint: {}",
        first.text()
    );
    // It holds: the next move is refused for the earlier fault.
    let held = jog();
    assert_eq!(held.status, 503);
    assert!(held.text().contains("earlier fault"), "{}", held.text());
    // A new connection, asked for: the next jog meets the fault afresh (the wire is still loose).
    let again = ask(addr, "POST", "/api/reconnect", &[&control], "");
    Documented::read().check("POST /api/reconnect", &again);
    let after = jog();
    assert!(!after.text().contains("earlier fault"), "{}", after.text());

    // The whole arm silent: nothing answers the console's first reading, so it does not start,
    // and says why.
    let (refused, _workstation) = faulty("silent");
    let said = refused.err().expect("refused").to_string();
    assert!(said.contains("no arm answers over udp://"), "{said}");
}

#[test]
#[ignore = "a whole sort on the wall clock: about 30 s"]
fn a_calibrated_console_sorts_four_balls_and_tells_each_ones_state() {
    let dir = tempfile::tempdir().unwrap();
    let recording = dir.path().join("sort.mcap");
    let b = bench(Setup {
        calibrate: true,
        balls: 4,
        mcap: Some(recording.clone()),
        ..Setup::default()
    });
    assert_eq!(b.state()["calibrated"], true);
    let frame = b.get("/api/board").json();
    assert!(frame["origin"][0].as_f64().is_some(), "{frame}");
    assert_eq!(frame["corners"].as_array().unwrap().len(), 5);
    // Once calibrated, each ball seen is placed in the robot frame, where the world has it.
    std::thread::sleep(Duration::from_millis(300));
    let seen = b.get("/api/detections").json();
    let truth = b.truth();
    for ball in seen["balls"].as_array().unwrap() {
        let at = &ball["robot_mm"];
        let near = truth["balls"].as_array().unwrap().iter().any(|t| {
            let d = (0..2).map(|i| t["position_mm"][i].as_f64().unwrap() - at[i].as_f64().unwrap());
            d.map(|x| x * x).sum::<f64>().sqrt() < 5.0
        });
        assert!(near, "{ball} is nowhere near a ball of {truth}");
    }
    let started = b.post("/api/sort/start", "a", "");
    Documented::read().check("POST /api/sort/start", &started);
    // Another client cannot start one too, or move the arm meanwhile.
    assert_eq!(b.post("/api/sort/start", "b", "").status, 409);
    assert_eq!(
        b.post("/api/jog", "a", r#"{"axis": "x", "step_mm": 5}"#).status,
        409
    );
    let t = Instant::now();
    let s = loop {
        let s = b.state();
        if s["sort"]["running"] == false && s["sort"]["summary"].is_string() {
            break s;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "{s}");
        std::thread::sleep(Duration::from_millis(200));
    };
    assert_eq!(s["sort"]["sorted"], 4, "{s}");
    let balls = s["sort"]["balls"].as_array().unwrap();
    assert_eq!(balls.len(), 4, "{s}");
    assert!(balls.iter().all(|ball| ball["state"] == "in bin"), "{s}");
    assert_eq!(s["sort"]["summary"], "sorted 4 of 4");
    // The sort's pictures, served.
    let plots = s["sort"]["plots"].as_array().unwrap();
    assert!(plots.iter().any(|p| p == "joints.png"), "{plots:?}");
    for name in plots {
        let png = b.get(&format!("/api/plots/{}", name.as_str().unwrap()));
        assert_eq!(png.status, 200);
        assert!(image::load_from_memory(&png.body).is_ok());
    }
    assert_eq!(b.get("/api/plots/nothing.png").status, 404);
    let truth = b.truth();
    let in_bins = truth["balls"].as_array().unwrap().iter();
    assert!(
        in_bins.clone().all(|ball| ball["in_bin"] == ball["color"]),
        "{truth}"
    );
    // The session's recording holds the sort: each ball decided, the balls the looks found.
    let common::Bench { console, .. } = b;
    console.shutdown().unwrap().expect("a recording");
    let bytes = std::fs::read(&recording).unwrap();
    let mut decided = 0;
    let mut looks = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/hephaestus/state" => {
                let doc = hephaestus_ros2::msgs::StringMsg::from_cdr(&m.data).unwrap().data;
                let doc: serde_json::Value = serde_json::from_str(&doc).unwrap();
                decided += usize::from(doc["decides_a_ball"] == true);
            }
            "/hephaestus/balls" => looks += 1,
            _ => {}
        }
    }
    assert!(decided >= 4 && looks >= 4, "{decided} decided, {looks} looks");
}

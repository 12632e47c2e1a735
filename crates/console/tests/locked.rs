//! The console locked (issue #37): tried as a hostile or careless client would. Only the
//! controller moves the arm and a watcher cannot take or keep control with anything the state
//! publishes; a page that stops reading its events loses control whatever its socket holds;
//! another site's page can neither move, hold nor read; STOP is answered and acted on within
//! 100 ms whatever the other clients do; nothing sent becomes HTML in the page; colour bands are
//! edited whole or not at all; weak tokens are refused; the start-up calibration cannot be
//! spoiled by a client; a camera that stopped is said to be stale.

#![allow(clippy::unwrap_used)]

mod common;

use std::io::Write;
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use common::{EventReader, Setup, ask, bench};
use hephaestus_config::Config;
use serde_json::{Value, json};

fn true_tool(b: &common::Bench) -> [f64; 3] {
    let t = b.truth();
    [0, 1, 2].map(|i| t["arm"]["tool_mm"][i].as_f64().unwrap())
}

/// A long move by the controller `secret`, on a thread of its own, once under way (the truth's
/// tool 20 mm from where it was).
fn long_move(b: &common::Bench, secret: &str, y: f64) -> std::thread::JoinHandle<common::Answer> {
    let (addr, control) = (b.addr, format!("X-Control: {secret}"));
    let start = true_tool(b);
    let body = json!({ "tool_mm": [60, y, 60] }).to_string();
    let mover = std::thread::spawn(move || ask(addr, "POST", "/api/move", &[&control], &body));
    let t = Instant::now();
    while (true_tool(b)[1] - start[1]).abs() < 20.0 {
        assert!(t.elapsed() < Duration::from_secs(10), "the move did not start");
        std::thread::sleep(Duration::from_millis(10));
    }
    mover
}

/// The emulated arm's tool still (two readings 50 ms apart within 0.5 mm), within `limit`.
fn halts_within(b: &common::Bench, limit: Duration) -> Duration {
    let t = Instant::now();
    let mut last = true_tool(b);
    loop {
        std::thread::sleep(Duration::from_millis(50));
        let now = true_tool(b);
        if (0..3).all(|i| (now[i] - last[i]).abs() < 0.5) {
            return t.elapsed();
        }
        last = now;
        assert!(t.elapsed() < limit, "still moving {:?} after STOP", t.elapsed());
    }
}

#[test]
fn a_watcher_cannot_move_the_arm_nor_keep_control_with_what_the_state_publishes() {
    let b = bench(Setup::default());
    let secret = b.secret("page").unwrap();
    let label = b.state()["control"].as_str().unwrap().to_owned();
    assert!(!label.contains(&secret) && !b.state().to_string().contains(&secret));
    let before = true_tool(&b);
    // Everything the state says about the holder, tried as its credentials.
    for headers in [
        vec![format!("X-Control: {label}")],
        vec![format!("X-Client: {label}")],
        vec![format!("X-Control: {}", "0".repeat(32))],
        vec![],
    ] {
        let h: Vec<&str> = headers.iter().map(String::as_str).collect();
        let jog = ask(b.addr, "POST", "/api/jog", &h, r#"{"axis": "x", "step_mm": 5}"#);
        assert_eq!(jog.status, 409, "{headers:?}: {}", jog.text());
        assert!(jog.text().contains("controls the arm"), "{}", jog.text());
        let take = ask(b.addr, "POST", "/api/control", &h, "");
        assert_eq!(take.status, 409, "{headers:?}: {}", take.text());
    }
    let by_query = ask(
        b.addr,
        "POST",
        &format!("/api/jog?client={label}"),
        &[],
        r#"{"axis": "x", "step_mm": 5}"#,
    );
    assert_eq!(by_query.status, 409);
    std::thread::sleep(Duration::from_millis(300));
    let after = true_tool(&b);
    assert!(
        (0..3).all(|i| (after[i] - before[i]).abs() < 0.3),
        "{before:?} → {after:?}"
    );

    // The controller's page reads its events; a watcher holds streams open with the label.
    let mut page = EventReader::open(b.addr, Some(&secret));
    page.read_for(Duration::from_millis(500), true);
    let mut watchers = vec![EventReader::open(b.addr, Some(&label))];
    let mut by_client = TcpStream::connect(b.addr).unwrap();
    write!(
        by_client,
        "GET /api/events?client={label} HTTP/1.1\r\nHost: {}\r\n\r\n",
        b.addr
    )
    .unwrap();
    // The page stops reading (its socket stays open): control goes, though the watcher reads.
    let stalled = Instant::now();
    let lost = loop {
        watchers[0].read_for(Duration::from_millis(100), false);
        if b.state()["control"].is_null() {
            break stalled.elapsed();
        }
        assert!(
            stalled.elapsed() < Duration::from_secs(5),
            "the watcher kept control"
        );
    };
    assert!(lost < Duration::from_millis(2500), "{lost:?}");
    watchers.clear();
    drop((page, by_client));
}

#[test]
fn a_page_that_stops_reading_its_events_loses_control_and_the_arm_stops() {
    let b = bench(Setup::default());
    let (secret, events) = common::reading_page(&b);
    assert!(events.events > 5, "{} events", events.events);
    let mover = long_move(&b, &secret, -120.0);
    // The page freezes: no more reads, no more acknowledgements; its socket stays open and the
    // kernel's buffers take the events for a long while yet.
    let frozen = Instant::now();
    let answered = mover.join().unwrap();
    let after = frozen.elapsed();
    assert_eq!(answered.status, 409, "{}", answered.text());
    assert!(answered.text().contains("stopped"), "{}", answered.text());
    assert!(
        after < Duration::from_millis(2500),
        "stopped {after:?} after the page froze"
    );
    let s = b.state();
    assert!(s["control"].is_null(), "{s}");
    assert!(
        s["sort"]["narrative"].to_string().contains("stopped reading"),
        "{s}"
    );
    // Its secret moves nothing any more; another client may take over.
    let stale = format!("X-Control: {secret}");
    assert_eq!(
        ask(
            b.addr,
            "POST",
            "/api/jog",
            &[&stale],
            r#"{"axis": "z", "step_mm": 5}"#
        )
        .status,
        409
    );
    assert_eq!(
        b.post("/api/jog", "other", r#"{"axis": "z", "step_mm": 5}"#)
            .status,
        200
    );
    drop(events);
}

#[test]
fn another_sites_page_can_neither_move_nor_hold_nor_read() {
    let b = bench(Setup::default());
    let secret = b.secret("page").unwrap();
    let control = format!("X-Control: {secret}");
    let evil = "Origin: http://evil.example";
    // An EventSource from another site to the events with a client id: no secret, refused.
    for (method, path, headers) in [
        (
            "GET",
            "/api/events?client=page-1",
            vec![evil, "Sec-Fetch-Site: cross-site"],
        ),
        ("GET", "/api/state", vec!["Sec-Fetch-Site: cross-site"]),
        ("GET", "/api/frame.jpg", vec!["Sec-Fetch-Site: cross-site"]),
        ("POST", "/api/control", vec![evil]),
        ("POST", "/api/jog", vec![&control, "Sec-Fetch-Site: same-site"]),
        ("POST", "/api/jog", vec![&control, "Origin: null"]),
        ("PUT", "/api/vision", vec![&control, evil]),
    ] {
        let a = ask(b.addr, method, path, &headers, r#"{"axis": "x", "step_mm": 5}"#);
        assert_eq!(a.status, 403, "{method} {path} {headers:?}: {}", a.text());
    }
    // The page itself may be linked to; the console's own page and a typed address are served.
    assert_eq!(
        ask(b.addr, "GET", "/", &["Sec-Fetch-Site: cross-site"], "").status,
        200
    );
    let own = format!("Origin: http://{}", b.addr);
    let jog = ask(
        b.addr,
        "POST",
        "/api/jog",
        &[&control, &own, "Sec-Fetch-Site: same-origin"],
        r#"{"axis": "x", "step_mm": 5}"#,
    );
    assert_eq!(jog.status, 200, "{}", jog.text());
    assert_eq!(
        ask(b.addr, "GET", "/api/state", &["Sec-Fetch-Site: none"], "").status,
        200
    );
}

#[test]
fn stop_is_answered_and_acted_on_within_100_ms_whatever_the_other_clients_do() {
    let b = bench(Setup {
        balls: 4,
        ..Setup::default()
    });
    let secret = b.secret("a").unwrap();
    let mut y = 120.0;
    assert_eq!(
        b.post("/api/move", "a", r#"{"tool_mm": [60, -120, 60]}"#).status,
        200
    );
    for kind in common::flood::Kind::ALL {
        let flooded = common::flood::start(b.addr, kind);
        let mover = long_move(&b, &secret, y);
        // The first STOP halts the move; four more, timed, during the same flood.
        let mut took = Vec::new();
        for _ in 0..5 {
            let t = Instant::now();
            let stop = ask(b.addr, "POST", "/api/stop", &[], "");
            took.push(t.elapsed());
            assert_eq!(stop.status, 200, "{kind:?}: {}", stop.text());
        }
        took.sort();
        eprintln!("{kind:?}: STOP answered in {took:?}");
        assert!(
            took[2] < Duration::from_millis(100),
            "{kind:?}: STOP answered in {took:?}"
        );
        let answered = mover.join().unwrap();
        assert_eq!(answered.status, 409, "{kind:?}: {}", answered.text());
        assert!(
            answered.text().contains("stopped"),
            "{kind:?}: {}",
            answered.text()
        );
        halts_within(&b, Duration::from_secs(1));
        drop(flooded);
        y = -y;
        // The next command goes through, the flood gone.
        std::thread::sleep(Duration::from_millis(200));
        let back = b.post("/api/move", "a", &json!({ "tool_mm": [60, -y, 60] }).to_string());
        assert_eq!(back.status, 200, "{kind:?}: {}", back.text());
    }
}

#[test]
fn nothing_sent_to_the_page_becomes_html_and_it_runs_no_inline_script() {
    let b = bench(Setup::default());
    let page = b.get("/");
    let policy = page
        .head
        .lines()
        .find_map(|l| l.strip_prefix("content-security-policy: "))
        .unwrap_or_else(|| panic!("no Content-Security-Policy: {}", page.head))
        .to_owned();
    assert!(
        policy.contains("script-src 'self'") && !policy.contains("unsafe"),
        "{policy}"
    );
    assert!(policy.contains("default-src 'none'"), "{policy}");
    // The page's script builds no HTML from strings; its HTML has no inline script or handler.
    let app = b.get("/app.js").text();
    for sink in [
        "innerHTML",
        "outerHTML",
        "insertAdjacentHTML",
        "document.write",
        "eval(",
        "new Function",
    ] {
        assert!(!app.contains(sink), "app.js uses {sink}");
    }
    let html = page.text();
    assert_eq!(
        html.matches("<script").count(),
        html.matches("<script src=").count(),
        "an inline script"
    );
    assert!(!html.contains(" onclick=") && !html.contains(" onload=") && !html.contains(" style="));
    // A class named as HTML is taken (a name is text), and shown in a colour of its band's.
    let mut classes = b.get("/api/vision").json()["classes"].clone();
    classes[4]["name"] = json!("<img src=x onerror=alert(document.cookie)>");
    let put = b.send(
        "PUT",
        "/api/vision",
        "a",
        &json!({ "classes": classes }).to_string(),
    );
    assert_eq!(put.status, 200, "{}", put.text());
    let v = b.get("/api/vision").json();
    assert_eq!(v["classes"][4]["name"], classes[4]["name"]);
    let rgb = v["display_rgb"][4].as_array().unwrap();
    assert!(
        rgb.iter().all(|c| c.as_u64().is_some_and(|c| c <= 255)),
        "{rgb:?}"
    );
    for header in [
        "x-content-type-options: nosniff",
        "referrer-policy: no-referrer",
        "x-frame-options: DENY",
    ] {
        assert!(page.head.contains(header), "{header}: {}", page.head);
    }
}

/// The console over a configuration file of its own, and the file.
fn bench_with_config_file() -> (tempfile::TempDir, std::path::PathBuf, common::Bench) {
    // Under the target folder: a real file system, where a file can be made immutable.
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
    let path = dir.path().join("hephaestus.toml");
    std::fs::write(&path, Config::default().to_commented_toml()).unwrap();
    let b = bench(Setup {
        config_path: Some(path.clone()),
        ..Setup::default()
    });
    (dir, path, b)
}

fn lit(b: &common::Bench, class: &str) -> usize {
    let mask = image::load_from_memory(&b.get(&format!("/api/mask.png?class={class}")).body)
        .unwrap()
        .to_rgb8();
    mask.pixels().filter(|p| p.0 != [0, 0, 0]).count()
}

#[test]
fn colour_bands_are_checked_as_the_loader_checks_them_and_saved_whole_or_not_at_all() {
    let (dir, path, b) = bench_with_config_file();
    b.workstation.put_balls(4, 5);
    std::thread::sleep(Duration::from_millis(500));
    let good = b.get("/api/vision").json()["classes"].clone();
    let red = lit(&b, "red");
    assert!(red > 300, "{red}");
    let file = std::fs::read(&path).unwrap();
    let unchanged = |why: &str| {
        assert_eq!(
            b.get("/api/vision").json()["classes"],
            good,
            "{why}: the bands in use changed"
        );
        let now = lit(&b, "red");
        assert!(
            now > red / 2,
            "{why}: the red mask went from {red} to {now} pixels"
        );
    };
    let put = |classes: &Value, save: bool| {
        b.send(
            "PUT",
            "/api/vision",
            "a",
            &json!({ "classes": classes, "save": save }).to_string(),
        )
    };
    // As the configuration loader refuses them.
    let mut no_green = good.clone();
    no_green.as_array_mut().unwrap().remove(3);
    let mut red_no_target = good.clone();
    red_no_target[0]["target"] = json!(false);
    // Red is [347, 17): an orange from 16.9° overlaps it by a tenth of a degree, between the
    // hues a sampled check looks at.
    assert_eq!(good[0]["hue_deg"], json!([347.0, 17.0]));
    let mut sliver = good.clone();
    sliver[1]["hue_deg"] = json!([16.9, 37.5]);
    for (classes, says) in [
        (&no_green, "sorter.bins"),
        (&red_no_target, "sorter.bins"),
        (&sliver, "overlaps"),
    ] {
        let refused = put(classes, true);
        assert_eq!(refused.status, 400, "{says}: {}", refused.text());
        assert!(refused.text().contains(says), "{}", refused.text());
        unchanged(says);
    }
    assert_eq!(std::fs::read(&path).unwrap(), file);

    // A file that refuses the edit: nothing changes, in memory or on disk.
    let mut narrow = good.clone();
    narrow[0]["min_saturation"] = json!(0.99);
    let aside = dir.path().join("aside.toml");
    // Each case makes the file at its path refuse the edit (the second path: where to keep it).
    type Make = fn(&std::path::Path, &std::path::Path) -> bool;
    let cases: [(&str, Make); 8] = [
        ("read-only", |p, _| {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o444)).is_ok()
        }),
        ("immutable", |p, _| {
            let chattr = std::process::Command::new("chattr")
                .arg("+i")
                .arg(p)
                .stderr(std::process::Stdio::null())
                .status();
            chattr.is_ok_and(|s| s.success())
        }),
        ("gone", |p, aside| std::fs::rename(p, aside).is_ok()),
        ("a directory", |p, aside| {
            std::fs::rename(p, aside).is_ok() && std::fs::create_dir(p).is_ok()
        }),
        ("a dangling link", |p, aside| {
            std::fs::rename(p, aside).is_ok() && std::os::unix::fs::symlink("/no/such/file.toml", p).is_ok()
        }),
        ("a looping link", |p, aside| {
            std::fs::rename(p, aside).is_ok() && std::os::unix::fs::symlink(p, p).is_ok()
        }),
        ("/dev/null", |p, aside| {
            std::fs::rename(p, aside).is_ok() && std::os::unix::fs::symlink("/dev/null", p).is_ok()
        }),
        ("broken after start", |p, aside| {
            std::fs::copy(p, aside).is_ok() && std::fs::write(p, "[arm\nbroken = ").is_ok()
        }),
    ];
    let mut tried = 0;
    for (case, make) in cases {
        if !make(&path, &aside) {
            eprintln!("skipped `{case}`: this file system cannot make it");
            continue;
        }
        tried += 1;
        let before = std::fs::symlink_metadata(&path)
            .ok()
            .map(|m| (m.file_type(), m.len()));
        let refused = put(&narrow, true);
        assert_eq!(refused.status, 409, "{case}: {}", refused.text());
        unchanged(case);
        let after = std::fs::symlink_metadata(&path)
            .ok()
            .map(|m| (m.file_type(), m.len()));
        assert_eq!(before, after, "{case}: the file changed");
        // Put back as it was.
        // Only on the file itself: through a link this would change what the link names.
        if std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file()) {
            let _ = std::process::Command::new("chattr")
                .arg("-i")
                .arg(&path)
                .stderr(std::process::Stdio::null())
                .status();
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644));
        }
        if std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_dir()) {
            std::fs::remove_dir(&path).unwrap();
        } else if aside.exists() {
            let _ = std::fs::remove_file(&path);
        }
        if aside.exists() {
            std::fs::rename(&aside, &path).unwrap();
        }
        assert_eq!(std::fs::read(&path).unwrap(), file, "{case}: not put back");
    }
    // Immutable needs root and a file system with the attribute (CI has both).
    assert!(tried >= 7, "only {tried} cases could be made");
    // And a good edit goes through, saved and used.
    let saved = put(&narrow, true);
    assert_eq!(saved.status, 200, "{}", saved.text());
    std::thread::sleep(Duration::from_millis(400));
    assert!(lit(&b, "red") < red / 2);
    assert_eq!(
        Config::load(&path).unwrap().vision.classes[0].min_saturation,
        0.99
    );
}

#[test]
fn weak_tokens_are_refused_and_another_loopback_address_answers_its_own_host() {
    for weak in [
        "",
        "s3cret",
        "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa",
        "0123456789abcdef",
    ] {
        let mut options =
            hephaestus_console::ConsoleOptions::new(Config::default(), "udp://127.0.0.1:9".parse().unwrap());
        options.listen = "127.0.0.1:0".into();
        options.token = Some(weak.into());
        match hephaestus_console::Console::spawn(options) {
            Err(hephaestus_console::ConsoleError::WeakToken(e)) => {
                assert!(e.to_string().contains("16 random bytes"), "{e}")
            }
            Err(e) => panic!("{weak:?}: {e}"),
            Ok(_) => panic!("{weak:?} was taken"),
        }
    }
    let b = bench(Setup {
        listen: Some("127.0.0.2:0".into()),
        ..Setup::default()
    });
    assert_eq!(b.addr.ip().to_string(), "127.0.0.2");
    assert_eq!(b.get("/api/state").status, 200, "Host: {}", b.addr);
}

#[test]
fn a_client_cannot_spoil_the_start_up_calibration() {
    let b = bench(Setup::default());
    let meddling = Arc::new(AtomicBool::new(true));
    let meddler = {
        let (addr, on) = (b.addr, meddling.clone());
        std::thread::spawn(move || {
            let taken = ask(addr, "POST", "/api/control", &[], "");
            let control = format!("X-Control: {}", taken.json()["secret"].as_str().unwrap());
            let mut cleared = 0;
            while on.load(Ordering::SeqCst) {
                cleared +=
                    usize::from(ask(addr, "POST", "/api/calibration/clear", &[&control], "").status == 200);
                ask(
                    addr,
                    "POST",
                    "/api/calibration/capture",
                    &[&control],
                    r#"{"hold": false}"#,
                );
            }
            cleared
        })
    };
    let calibrated = b.console.calibrate_by_hand(8);
    meddling.store(false, Ordering::SeqCst);
    let cleared = meddler.join().unwrap();
    assert!(cleared > 3, "the client cleared the photos {cleared} times");
    let said = calibrated.unwrap();
    assert!(said.contains("calibrated from 8 photos"), "{said}");
    assert_eq!(b.state()["calibrated"], true);
}

#[test]
fn a_camera_that_stops_is_said_to_be_stale_not_shown_as_live() {
    // A camera that answers with frames, then with 503.
    let workstation =
        hephaestus_workstation::Workstation::spawn(hephaestus_workstation::WorkstationOptions {
            udp: "127.0.0.1:0".into(),
            http: "127.0.0.1:0".into(),
            seed: 3,
            model: Config::default().arm_model().unwrap(),
            faults: Default::default(),
            bins: Config::default().sorter.bins_on_table(),
            board_to_robot: None,
            zero_error: Default::default(),
        })
        .unwrap();
    let jpeg = ask(workstation.http_addr(), "GET", "/frame.jpg", &[], "").body;
    let live = Arc::new(AtomicBool::new(true));
    let on = live.clone();
    let camera = hephaestus_serve::Server::spawn("127.0.0.1:0", Default::default(), move |_| {
        if on.load(Ordering::SeqCst) {
            hephaestus_serve::Reply::bytes(200, "image/jpeg", jpeg.clone())
        } else {
            hephaestus_serve::Reply::text(503, "the phone's app is restarting")
        }
    })
    .unwrap();
    let link = format!("udp://{}", workstation.udp_addr()).parse().unwrap();
    let mut options = hephaestus_console::ConsoleOptions::new(Config::default(), link);
    options.listen = "127.0.0.1:0".into();
    options.camera = Some(hephaestus_webcam::CameraSource::Url(format!(
        "http://{}/frame.jpg",
        camera.addr()
    )));
    let console = hephaestus_console::Console::spawn(options).unwrap();
    let state = || ask(console.addr(), "GET", "/api/state", &[], "").json()["camera"].clone();
    let until = |what: &str, ok: &dyn Fn(&Value) -> bool| {
        let t = Instant::now();
        loop {
            let c = state();
            if ok(&c) {
                return c;
            }
            assert!(t.elapsed() < Duration::from_secs(10), "{what}: {c}");
            std::thread::sleep(Duration::from_millis(100));
        }
    };
    until("live", &|c| {
        c["fps"].as_f64().unwrap_or(0.0) > 0.0 && c["stale"] == false
    });
    live.store(false, Ordering::SeqCst);
    let stale = until("stale", &|c| c["stale"] == true && c["fps"] == 0.0);
    assert!(stale["age_s"].as_f64().unwrap() > 1.0, "{stale}");
    assert!(
        stale["fault"].as_str().unwrap_or("").contains("503"),
        "the status said: {stale}"
    );
    let frame = ask(console.addr(), "GET", "/api/frame.jpg", &[], "");
    let age: u64 = frame
        .head
        .lines()
        .find_map(|l| l.strip_prefix("x-frame-age-ms: "))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(age > 1000, "{age} ms");
    // Back: live again.
    live.store(true, Ordering::SeqCst);
    until("live again", &|c| c["stale"] == false);
}

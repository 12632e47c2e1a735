//! The bench console in a real browser (Debian's chromium, driven through chromedriver over
//! WebDriver), as a person at the bench uses it: `hephaestus console` on the simulated bench,
//! and `hephaestus console` against `hephaestus emulate --world --camera-http` in processes of
//! their own. The picture updates, jog +x moves the tool by the step, STOP during a long move
//! halts it (in the emulator's truth), a slider changes the mask, teach writes the config, a
//! sort runs 4/4 with its narrative on the page, and a second client cannot move the arm.
//! Ctrl-C ends the console with 130. Screenshots go to `$HEPHAESTUS_SCREENSHOTS` when set (the
//! README's are taken so), else to the target folder.
//!
//! Needs `/usr/bin/chromium` and `/usr/bin/chromedriver` (`.ci/run` installs them).

#![allow(clippy::unwrap_used)]

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::{Running, bin, emulator, scratch};
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};

/// A free loopback port (bound and let go).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// chromedriver in a process group of its own, with every browser it starts: the whole group
/// ended by its id when dropped (a test that fails leaves no browser behind).
struct Driver(std::process::Child);

impl Drop for Driver {
    fn drop(&mut self) {
        let group = nix::unistd::Pid::from_raw(-(self.0.id() as i32));
        let _ = nix::sys::signal::kill(group, nix::sys::signal::Signal::SIGKILL);
        let _ = self.0.wait();
    }
}

/// chromedriver on a port of its own.
fn chromedriver() -> (Driver, String) {
    use std::os::unix::process::CommandExt;
    let port = free_port();
    let child = std::process::Command::new("/usr/bin/chromedriver")
        .arg(format!("--port={port}"))
        .process_group(0)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromedriver: install Debian's chromium and chromium-driver (.ci/run does)");
    let running = Driver(child);
    let t = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "chromedriver did not start"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    (running, format!("http://127.0.0.1:{port}"))
}

/// A headless browser of its own (a fresh profile, no background traffic).
async fn browser(driver: &str, profile: &std::path::Path) -> Client {
    let args = [
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-dev-shm-usage",
        "--window-size=1500,1900",
    ]
    .iter()
    .map(|a| a.to_string())
    .chain([format!("--user-data-dir={}", profile.display())])
    .collect::<Vec<_>>();
    let mut caps = serde_json::Map::new();
    caps.insert(
        "goog:chromeOptions".into(),
        json!({ "binary": "/usr/bin/chromium", "args": args }),
    );
    ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(caps)
        .connect(driver)
        .await
        .expect("a chromium session")
}

/// `hephaestus [--config F] console --listen 127.0.0.1:0 ARGS`, its stderr read on, and its
/// page's address.
struct ConsoleProcess {
    running: Running,
    url: String,
    said: Arc<Mutex<Vec<String>>>,
}

fn console(config: Option<&std::path::Path>, args: &[&str]) -> ConsoleProcess {
    let mut cmd = bin();
    if let Some(c) = config {
        cmd.arg("--config").arg(c);
    }
    let mut child = cmd
        .arg("console")
        .args(["--listen", "127.0.0.1:0"])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let said = Arc::new(Mutex::new(Vec::new()));
    let (tx, rx) = std::sync::mpsc::channel();
    let lines = said.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(url) = line.split_whitespace().find(|w| w.starts_with("http://")) {
                let _ = tx.send(url.to_owned());
            }
            lines.lock().unwrap().push(line);
        }
    });
    let url = rx
        .recv_timeout(Duration::from_secs(60))
        .unwrap_or_else(|_| panic!("the console said no address: {:?}", said.lock().unwrap()));
    ConsoleProcess {
        running: Running(child),
        url,
        said,
    }
}

/// One plain HTTP request (host:port and path from `url`).
fn http(method: &str, url: &str, body: &str) -> (u16, Vec<u8>) {
    let rest = url.strip_prefix("http://").unwrap();
    let (host, path) = rest.split_at(rest.find('/').unwrap_or(rest.len()));
    let mut s = TcpStream::connect(host).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let status = String::from_utf8_lossy(&raw[..split])
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    (status, raw[split + 4..].to_vec())
}

fn get_json(url: &str) -> Value {
    let (status, body) = http("GET", url, "");
    assert_eq!(status, 200, "{url}: {}", String::from_utf8_lossy(&body));
    serde_json::from_slice(&body).unwrap()
}

fn base(url: &str) -> String {
    url.trim_end_matches('/').to_owned()
}

fn state(c: &ConsoleProcess) -> Value {
    get_json(&format!("{}/api/state", base(&c.url)))
}

fn lit_pixels(c: &ConsoleProcess, class: &str) -> usize {
    let (status, png) = http("GET", &format!("{}/api/mask.png?class={class}", base(&c.url)), "");
    assert_eq!(status, 200);
    let m = image::load_from_memory(&png).unwrap().to_rgb8();
    m.pixels().filter(|p| p.0 != [0, 0, 0]).count()
}

/// Wait (bounded) until `ok` holds of what `read` gives.
async fn until<T: std::fmt::Debug>(
    what: &str,
    limit: Duration,
    mut read: impl AsyncFnMut() -> T,
    ok: impl Fn(&T) -> bool,
) -> T {
    let t = Instant::now();
    loop {
        let v = read().await;
        if ok(&v) {
            return v;
        }
        assert!(t.elapsed() < limit, "{what}: still {v:?} after {limit:?}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn js(page: &Client, script: &str) -> Value {
    page.execute(script, vec![]).await.unwrap()
}

async fn text(page: &Client, id: &str) -> String {
    page.find(Locator::Id(id)).await.unwrap().text().await.unwrap()
}

async fn click(page: &Client, css: &str) {
    page.find(Locator::Css(css)).await.unwrap().click().await.unwrap();
}

fn screenshot_dir() -> PathBuf {
    std::env::var_os("HEPHAESTUS_SCREENSHOTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("console-screenshots"))
}

async fn screenshot(page: &Client, name: &str) {
    let dir = screenshot_dir();
    std::fs::create_dir_all(&dir).unwrap();
    let png = page.screenshot().await.unwrap();
    std::fs::write(dir.join(name), png).unwrap();
}

/// The picture updates: new frames keep being shown (the rate is the benchmark's; this
/// machine may be busy with the other tests).
async fn picture_updates(page: &Client) {
    let shown = || async {
        js(page, "return window.hephaestus.framesShown")
            .await
            .as_u64()
            .unwrap_or(0)
    };
    let first = until("the first frames", Duration::from_secs(30), shown, |n| *n >= 2).await;
    until("new frames", Duration::from_secs(20), shown, |n| *n >= first + 4).await;
}

/// One browser test at a time: each starts a console, a simulated world and browsers, and the
/// STOP case needs the machine's attention.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// Jog +x by the page's step (5 mm): the tool moves by it.
async fn jog_moves_by_the_step(page: &Client, tool: impl Fn() -> [f64; 3]) {
    let before = tool();
    click(page, "#jog-x").await;
    until(
        "the jog's answer",
        Duration::from_secs(20),
        || text(page, "arm-said"),
        |t| t.starts_with("tool at"),
    )
    .await;
    let after = tool();
    assert!((after[0] - before[0] - 5.0).abs() < 0.6, "{before:?} → {after:?}");
    assert!((after[1] - before[1]).abs() < 0.6 && (after[2] - before[2]).abs() < 0.6);
}

/// A second page cannot move the arm: its jog is refused, the tool stays.
async fn a_second_client_cannot_move_the_arm(second: &Client, url: &str, tool: impl Fn() -> [f64; 3]) {
    second.goto(url).await.unwrap();
    until(
        "the second page's state",
        Duration::from_secs(20),
        || js(second, "return window.hephaestus.events"),
        |n| n.as_u64().unwrap_or(0) > 2,
    )
    .await;
    let before = tool();
    click(second, "#jog-x").await;
    let said = until(
        "the refusal",
        Duration::from_secs(10),
        || text(second, "arm-said"),
        |t| !t.is_empty(),
    )
    .await;
    assert!(said.contains("controls the arm"), "{said}");
    let badge = text(second, "control").await;
    assert!(badge.starts_with("watching"), "{badge}");
    tokio::time::sleep(Duration::from_millis(500)).await;
    let after = tool();
    assert!(
        (0..3).all(|i| (after[i] - before[i]).abs() < 0.5),
        "{before:?} → {after:?}"
    );
}

fn tool_of(v: &Value) -> [f64; 3] {
    [0, 1, 2].map(|i| v["tool_mm"][i].as_f64().unwrap())
}

#[tokio::test(flavor = "current_thread")]
#[ignore = "a real browser: needs Debian's chromium and chromium-driver (.ci/run installs them)"]
async fn the_console_in_a_browser_on_the_simulated_bench() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = scratch("console-browser");
    let config = dir.join("hephaestus.toml");
    std::fs::write(&config, hephaestus_config::Config::default().to_commented_toml()).unwrap();
    let (_driver, driver_url) = chromedriver();
    let c = console(Some(&config), &[]);
    // Calibrated by the simulated person, balls put down.
    let t = Instant::now();
    while !(state(&c)["calibrated"] == true
        && c.said
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains("balls put down")))
    {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "{:?}",
            c.said.lock().unwrap()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let page = browser(&driver_url, &dir.join("profile-a")).await;
    page.goto(&c.url).await.unwrap();
    picture_updates(&page).await;

    // A slider changes the mask: red's least saturation up to 0.99 leaves few red pixels.
    until(
        "the bands",
        Duration::from_secs(20),
        // The four balls' classes and pink's, recognised to be rejected.
        || js(&page, "return document.querySelectorAll('.class-row').length"),
        |n| n.as_u64() == Some(5),
    )
    .await;
    let before = lit_pixels(&c, "red");
    assert!(before > 300, "{before}");
    js(&page, "const s = document.getElementById('band-red-min_saturation'); s.value = 0.99; s.dispatchEvent(new Event('input')); return true").await;
    until(
        "the bands applied",
        Duration::from_secs(10),
        || text(&page, "vision-said"),
        |t| t.contains("applied"),
    )
    .await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let after = lit_pixels(&c, "red");
    assert!(after < before / 2, "{before} → {after} red pixels");
    js(&page, "const s = document.getElementById('band-red-min_saturation'); s.value = 0.3; s.dispatchEvent(new Event('input')); return true").await;
    until(
        "the bands back",
        Duration::from_secs(10),
        || async { lit_pixels(&c, "red") },
        |n| *n > before / 2,
    )
    .await;

    // A class named as HTML is shown as its text, and runs nothing (the page builds no HTML
    // from what it is sent, and its Content-Security-Policy forbids inline script).
    js(
        &page,
        // The slider moves above said "applied" already: cleared first, so the wait is this one's.
        "document.getElementById('vision-said').textContent = ''; classes[4].name = '<img src=x onerror=\"window.pwned = 1\">'; pushBands(false); return true",
    )
    .await;
    until(
        "the HTML-named class applied",
        Duration::from_secs(10),
        || text(&page, "vision-said"),
        |t| t.contains("applied"),
    )
    .await;
    js(&page, "loadVision(); return true").await;
    let shown = until(
        "the class row with the name as text",
        Duration::from_secs(10),
        || {
            js(
                &page,
                "return [...document.querySelectorAll('.class-row')].map(r => r.textContent).join('|')",
            )
        },
        |t| t.as_str().is_some_and(|t| t.contains("<img src=x")),
    )
    .await;
    assert!(shown.as_str().unwrap().contains("onerror"), "{shown}");
    assert_eq!(
        js(&page, "return document.querySelectorAll('#classes img').length").await,
        0
    );
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert_eq!(
        js(&page, "return window.pwned === undefined").await,
        true,
        "the name ran as script"
    );
    js(&page, "classes[4].name = 'pink'; pushBands(false); return true").await;

    jog_moves_by_the_step(&page, || tool_of(&state(&c))).await;

    // Teach writes the config.
    let home_before = hephaestus_config::Config::load(&config).unwrap().sorter.home_mm;
    click(&page, "#teach-home").await;
    until(
        "the lesson",
        Duration::from_secs(20),
        || text(&page, "arm-said"),
        |t| t.contains("written to"),
    )
    .await;
    let home = hephaestus_config::Config::load(&config).unwrap().sorter.home_mm;
    let tool = tool_of(&state(&c));
    assert_ne!(home, home_before);
    assert!(
        (0..3).all(|i| (home[i] - tool[i]).abs() < 1.0),
        "{home:?} vs {tool:?}"
    );
    assert!(
        std::fs::read_to_string(&config).unwrap().contains("# Hue band"),
        "comments kept"
    );

    // The board's frame on the live picture.
    page.find(Locator::Id("show-board"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    until(
        "the board's corners",
        Duration::from_secs(10),
        || text(&page, "corner-said"),
        |t| t.starts_with("corner (0, 0)"),
    )
    .await;
    screenshot(&page, "console.png").await;

    a_second_client_cannot_move_the_arm(
        &browser(&driver_url, &dir.join("profile-b")).await,
        &c.url,
        || tool_of(&state(&c)),
    )
    .await;

    // A sort, 4/4, its narrative on the page.
    click(&page, "#sort-start").await;
    let counts = until(
        "the sort",
        Duration::from_secs(150),
        || text(&page, "sort-counts"),
        |t| t.contains("sorted 4 of 4") || t.contains("stopped"),
    )
    .await;
    assert!(counts.contains("4 sorted of 4 decided"), "{counts}");
    let narrative = text(&page, "narrative").await;
    assert!(narrative.matches("left the board").count() >= 3, "{narrative}");
    // Read in one go: the table is drawn again with every state event.
    let rows = js(
        &page,
        "return [...document.querySelectorAll('#balls tbody tr')].map(r => r.textContent)",
    )
    .await;
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 4, "{rows:?}");
    assert!(
        rows.iter().all(|r| r.as_str().unwrap().ends_with("in bin")),
        "{rows:?}"
    );
    screenshot(&page, "console-sorted.png").await;
    page.close().await.unwrap();

    // Ctrl-C: the arm stops, the console ends with 130.
    let ConsoleProcess { mut running, .. } = c;
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(running.0.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let t = Instant::now();
    let status = loop {
        if let Some(s) = running.0.try_wait().unwrap() {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "the console did not end on SIGINT"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(130));
}

#[tokio::test(flavor = "current_thread")]
#[ignore = "a real browser: needs Debian's chromium and chromium-driver (.ci/run installs them)"]
async fn the_console_in_a_browser_against_the_emulated_workstation() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = scratch("console-emulated");
    let (udp, http_port) = (free_port(), free_port());
    let (_emulator, _) = emulator(&[
        "--udp",
        &format!("127.0.0.1:{udp}"),
        "--world",
        "--camera-http",
        &format!("127.0.0.1:{http_port}"),
    ]);
    let camera = format!("http://127.0.0.1:{http_port}/frame.jpg");
    let truth_url = format!("http://127.0.0.1:{http_port}/truth");
    let truth_tool = || tool_of(&get_json(&truth_url)["arm"]);
    let (_driver, driver_url) = chromedriver();
    let c = console(
        None,
        &[
            "--link",
            &format!("udp://127.0.0.1:{udp}"),
            "--camera-url",
            &camera,
        ],
    );
    let page = browser(&driver_url, &dir.join("profile")).await;
    page.goto(&c.url).await.unwrap();
    picture_updates(&page).await;
    jog_moves_by_the_step(&page, truth_tool).await;

    // STOP during a long move: the emulator's arm halts well short of the goal, and stays.
    let fill = |id: &'static str, v: &'static str| {
        let page = &page;
        async move {
            let e = page.find(Locator::Id(id)).await.unwrap();
            e.clear().await.unwrap();
            e.send_keys(v).await.unwrap();
        }
    };
    fill("mx", "60").await;
    fill("my", "120").await;
    fill("mz", "60").await;
    click(&page, "#move").await;
    until(
        "the first move",
        Duration::from_secs(20),
        || text(&page, "arm-said"),
        |t| t.starts_with("arrived"),
    )
    .await;
    fill("my", "-120").await;
    let start = truth_tool();
    click(&page, "#move").await;
    until(
        "the long move under way",
        Duration::from_secs(10),
        || async { truth_tool() },
        |p| (p[1] - start[1]).abs() > 20.0,
    )
    .await;
    let clicked = Instant::now();
    click(&page, "#stop").await;
    let mut last = truth_tool();
    loop {
        tokio::time::sleep(Duration::from_millis(50)).await;
        let now = truth_tool();
        let still = (0..3).all(|i| (now[i] - last[i]).abs() < 0.5);
        last = now;
        if still {
            break;
        }
        assert!(
            clicked.elapsed() < Duration::from_secs(3),
            "still moving {:?} after STOP",
            clicked.elapsed()
        );
    }
    assert!(last[1] > -140.0, "halted at {last:?}, short of y = -150");
    tokio::time::sleep(Duration::from_millis(500)).await;
    let later = truth_tool();
    assert!((later[1] - last[1]).abs() < 1.0, "{last:?} → {later:?}");
    let said = until(
        "the move's end",
        Duration::from_secs(10),
        || text(&page, "arm-said"),
        |t| t.contains("stopped"),
    )
    .await;
    assert!(said.contains("stopped"), "{said}");
    screenshot(&page, "console-emulated.png").await;

    a_second_client_cannot_move_the_arm(
        &browser(&driver_url, &dir.join("profile-b")).await,
        &c.url,
        truth_tool,
    )
    .await;
    page.close().await.unwrap();
}

/// A client cannot end the console: clearing the photos (and taking some of its own) while the
/// simulated person calibrates at start-up spoils nothing — the calibration works on photos of
/// its own, and a failed one would be said, not end the console (it exited 3).
#[tokio::test(flavor = "current_thread")]
#[ignore = "a console started and calibrated on the wall clock: a few seconds"]
async fn a_client_meddling_with_the_start_up_calibration_cannot_end_the_console() {
    let c = console(None, &["--balls", "0"]);
    let base = base(&c.url);
    let (status, taken) = http("POST", &format!("{base}/api/control"), "");
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&taken));
    let secret: Value = serde_json::from_slice(&taken).unwrap();
    let control = secret["secret"].as_str().unwrap().to_owned();
    let t = Instant::now();
    let mut cleared = 0;
    while !c
        .said
        .lock()
        .unwrap()
        .iter()
        .any(|l| l.contains("calibrat") && l.contains("photos"))
    {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "{:?}",
            c.said.lock().unwrap()
        );
        let rest = base.strip_prefix("http://").unwrap();
        let mut s = TcpStream::connect(rest).unwrap();
        write!(
            s,
            "POST /api/calibration/clear HTTP/1.1\r\nHost: {rest}\r\nConnection: close\r\nX-Control: {control}\r\nContent-Length: 0\r\n\r\n"
        )
        .unwrap();
        let mut answer = String::new();
        let _ = s.read_to_string(&mut answer);
        cleared += usize::from(answer.starts_with("HTTP/1.1 200"));
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(cleared > 5, "{cleared} clears");
    let said = c.said.lock().unwrap().join("\n");
    assert!(said.contains("calibrated from 14 photos"), "{said}");
    std::thread::sleep(Duration::from_millis(500));
    let ConsoleProcess { mut running, .. } = c;
    assert!(
        running.0.try_wait().unwrap().is_none(),
        "the console ended: {said}"
    );
    assert_eq!(state_at(&base)["calibrated"], true);
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(running.0.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let t = Instant::now();
    while running.0.try_wait().unwrap().is_none() {
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "the console did not end on SIGINT"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn state_at(base: &str) -> Value {
    get_json(&format!("{base}/api/state"))
}

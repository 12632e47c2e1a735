//! What the CLI's end-to-end tests share: running the binary, reading its JSON, scratch folders.
#![allow(dead_code)] // each test file uses its own part
#![allow(clippy::unwrap_used)]

pub mod station;

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

/// The binary under test.
pub fn bin() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hephaestus"));
    // A ROS host's environment does not reach into the tests.
    cmd.env_remove("ROS_DOMAIN_ID");
    cmd
}

/// Run the binary with `args` to its end.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

/// Run with `env` set.
pub fn run_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = bin();
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("the binary runs")
}

/// Run, demand success, and parse stdout as one JSON document.
pub fn json(args: &[&str]) -> Value {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
}

/// A fresh, empty scratch folder, named after `name` and removed (with all in it) when dropped.
pub struct Scratch(tempfile::TempDir);

impl std::ops::Deref for Scratch {
    type Target = Path;

    fn deref(&self) -> &Path {
        self.0.path()
    }
}

/// A fresh scratch folder for a test of `name`.
pub fn scratch(name: &str) -> Scratch {
    Scratch(
        tempfile::Builder::new()
            .prefix(&format!("hephaestus-{name}-"))
            .tempdir()
            .unwrap(),
    )
}

/// A path as the `&str` an argument list wants.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("test paths are UTF-8")
}

/// The course's four balls painted on an 800 × 600 board, written to `path` as PNG; their
/// centres and colours.
pub fn painted_frame(path: &Path) -> Vec<(f64, f64, &'static str)> {
    use hephaestus_vision::synthetic::{GREEN, ORANGE, PaintedBall, RED, Scene, YELLOW};
    let truth = vec![
        (150.4, 140.2, "red"),
        (600.7, 150.1, "orange"),
        (220.2, 430.9, "yellow"),
        (560.3, 470.6, "green"),
    ];
    let mut s = Scene::new(800, 600);
    s.balls = truth
        .iter()
        .zip([RED, ORANGE, YELLOW, GREEN])
        .map(|(&(x, y, _), color)| PaintedBall {
            center: (x, y),
            radius: 18.0,
            color,
        })
        .collect();
    s.paint().save_with_format(path, image::ImageFormat::Png).unwrap();
    truth
}

/// A child process of a test, ended by its own id when dropped.
pub struct Running(pub std::process::Child);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Start `hephaestus emulate ARGS --json` and read the line it announces itself with.
pub fn emulator(args: &[&str]) -> (Running, Value) {
    use std::io::{BufRead, BufReader};
    let mut child = bin()
        .arg("emulate")
        .args(args)
        .arg("--json")
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let v: Value = serde_json::from_str(&line).unwrap_or_else(|_| panic!("first line is JSON: {line}"));
    (Running(child), v)
}

/// Run the binary with `args`, its output captured; `then` runs with the child's id (to signal
/// it, say), and the child is waited for at most `limit`, then ended by its id.
pub fn run_within(args: &[&str], then: impl FnOnce(u32), limit: std::time::Duration) -> Output {
    use std::process::Stdio;
    let mut child = bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    then(child.id());
    let deadline = std::time::Instant::now() + limit;
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?} did not end within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// [`run_within`], sending `signal` after `after`.
#[cfg(unix)]
pub fn signalled(
    args: &[&str],
    after: std::time::Duration,
    signal: nix::sys::signal::Signal,
    limit: std::time::Duration,
) -> Output {
    let send = |pid: u32| {
        std::thread::sleep(after);
        nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid as i32), signal).unwrap();
    };
    run_within(args, send, limit)
}

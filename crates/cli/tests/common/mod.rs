//! What the CLI's end-to-end tests share: running the binary, reading its JSON, scratch folders.
#![allow(dead_code)] // each test file uses its own part
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// The binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hephaestus"))
}

/// Run the binary with `args` to its end.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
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

/// A fresh, empty scratch folder of this test process named `name`.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hephaestus-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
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

//! The detector side by side with OpenCV's threshold-and-components chain, in one run, on noisy
//! 1920×1080 frames (σ 4 of noise in every channel): the painted board with four balls, and the
//! cork bench's real, cluttered frame (as `detect_real_cork_noisy_1920x1080` benches it) when the
//! real photos are beside the checkout. Rounds alternate the two so that neither gets a quieter
//! machine.
//!
//! ```text
//! python3 -m venv /tmp/cv && /tmp/cv/bin/pip install opencv-python-headless numpy
//! PYTHON=/tmp/cv/bin/python cargo run --release -p hephaestus-vision --example versus_opencv
//! ```
// An example's failures are its output: it unwraps.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::process::Command;
use std::time::Instant;

use hephaestus_vision::synthetic::{GREEN, ORANGE, PaintedBall, RED, Scene, YELLOW};
use hephaestus_vision::{Detector, VisionConfig};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

const ROUNDS: usize = 5;
const REPEAT: usize = 20;

/// `img` with σ 4 of uniform noise in every channel (seeded).
fn noisy(mut img: image::RgbImage) -> image::RgbImage {
    let mut rng = SmallRng::seed_from_u64(4);
    for v in img.iter_mut() {
        *v = (f64::from(*v) + rng.random_range(-6.9..6.9)).clamp(0.0, 255.0) as u8;
    }
    img
}

/// The frames compared: what each is, and the frame.
fn frames() -> Vec<(&'static str, image::RgbImage)> {
    let mut s = Scene::new(1920, 1080);
    s.square_px = 96.0;
    s.balls = [RED, ORANGE, YELLOW, GREEN]
        .iter()
        .enumerate()
        .map(|(k, &color)| PaintedBall {
            center: (420.0 + 360.0 * k as f64 + 0.3, 520.0 + 40.0 * k as f64 + 0.6),
            radius: 62.0,
            color,
        })
        .collect();
    let mut out = vec![("the painted 1080p board, four balls", noisy(s.paint()))];
    if let Some(p) = hephaestus_realdata::path("benches/cork-dim-1080p.png") {
        out.push((
            "the cork bench's real 1080p frame",
            noisy(image::open(p).unwrap().to_rgb8()),
        ));
    }
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn opencv(python: &str, script: &str, path: &str, blur: bool) -> Vec<f64> {
    let mut cmd = Command::new(python);
    cmd.arg(script).arg(path).arg("--repeat").arg(REPEAT.to_string());
    if blur {
        cmd.arg("--blur");
    }
    let out = cmd.output().expect("python runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    json["ms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

fn main() {
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/bench/opencv_chain.py");
    let dir = std::env::temp_dir().join(format!("versus-opencv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let detector = Detector::new(VisionConfig::default()).unwrap();
    for (k, (what, img)) in frames().into_iter().enumerate() {
        let path = dir.join(format!("noisy-{k}.png"));
        img.save(&path).unwrap();
        let path = path.to_str().unwrap().to_owned();
        let found = detector.detect(&img);
        println!("{what}, σ 4 noise: {} balls found", found.balls.len());
        let (mut ours, mut chain, mut blurred) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..ROUNDS {
            let mut round = Vec::new();
            for _ in 0..REPEAT {
                let t = Instant::now();
                black_box(detector.detect(black_box(&img)));
                round.push(t.elapsed().as_secs_f64() * 1e3);
            }
            ours.extend(round);
            chain.extend(opencv(&python, script, &path, false));
            blurred.extend(opencv(&python, script, &path, true));
        }
        let least = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let (a0, b0, c0) = (least(&ours), least(&chain), least(&blurred));
        let (a, b, c) = (median(ours), median(chain), median(blurred));
        println!(
            "  detector, median of {} (least): {a:.2} ms ({a0:.2})",
            ROUNDS * REPEAT
        );
        println!(
            "  OpenCV cvtColor → inRange → connectedComponentsWithStats: {b:.2} ms ({b0:.2}): {:.1}× ({:.1}×)",
            b / a,
            b0 / a0
        );
        println!(
            "  OpenCV with a 3×3 blur first: {c:.2} ms ({c0:.2}): {:.1}× ({:.1}×)",
            c / a,
            c0 / a0
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

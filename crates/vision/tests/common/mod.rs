//! What the detector's test files share: the default detector, a painted ball, the distance of a
//! found ball from a painted one.
#![allow(dead_code, clippy::unwrap_used)]

use hephaestus_vision::synthetic::PaintedBall;
use hephaestus_vision::{Ball, Detector, VisionConfig};

/// The detector of the default configuration.
pub fn detector() -> Detector {
    Detector::new(VisionConfig::default()).unwrap()
}

/// A ball of `color` and radius `r` painted at (`x`, `y`).
pub fn ball(x: f64, y: f64, r: f64, color: [u8; 3]) -> PaintedBall {
    PaintedBall {
        center: (x, y),
        radius: r,
        color,
    }
}

/// How far (px) a found ball's centre is from a painted one's.
pub fn dist(b: &Ball, t: &PaintedBall) -> f64 {
    (b.pixel[0] - t.center.0).hypot(b.pixel[1] - t.center.1)
}

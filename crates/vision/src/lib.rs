//! Finding the balls: HSV colour classes, one classifying pass over the (white-balanced,
//! smoothed when noisy) frame, 8-connected regions of ball material coloured afterwards by their
//! pixels' vote (a clipped pixel's by the range of colours it could truly have), region
//! properties (area, centroid, axes, orientation, eccentricity, perimeter, circularity, fill
//! ratio), hole filling and noise cleanup, filters from the config, splitting of touching balls,
//! and threshold tuning through the same regions. The image primitives it judges with (runs,
//! components, distances, denoising, white balance) are `hephaestus-imgproc`'s.
//!
//! Owns pixels only: it knows nothing of cameras' geometry, robots or millimetres. Its input is
//! an RGB frame; its output is balls in pixel coordinates and the regions it rejected, with why.

// Channel and lane loops index several parallel arrays at once; ranges read clearest there.
#![allow(clippy::needless_range_loop)]

// The image primitives, under the names the judging reads them by.
use hephaestus_imgproc::{denoise, distance, regions, white_balance};

mod ball_color;
mod carve;
mod clipping;
mod color;
mod config;
mod detect;
mod detections;
mod findings;
mod grow;
mod held;
mod join;
mod judge;
mod order;
mod region_color;
mod shape;
mod split;
#[cfg(test)]
mod strategy_tests;
#[cfg(any(test, feature = "test-support"))]
pub mod synthetic;
mod table;
mod tune;
mod verdict;

pub use ball_color::{BallColor, DefaultClass, KNOWN_COLORS, KnownColor};
pub use color::{ClassTable, rgb_to_hsv};
pub use config::{BallFilter, ColorClass, VisionConfig, WhiteBalance};
pub use detect::Detector;
pub use detections::{Ball, Detections, RejectReason, Rejected};
pub use held::{HeldCircle, OutlineSeen, held_ball_circle};
pub use hephaestus_imgproc::WhiteBalanceGains;
pub use order::{DISTINCT_DEG, MOVE_DEG};
pub use region_color::{COLOR_MARGIN, ColorScore};
pub use shape::BallSize;
pub use split::fit_circle;
pub use tune::{
    LOWER_EXPOSURE, OverExposure, TuneFrame, TunedClass, Tuning, propose_classes, propose_classes_from, tune,
    widened, with_untuned,
};

impl VisionError {
    /// A `[vision]` value out of its range.
    pub(crate) fn config(key: impl Into<String>, reason: impl Into<String>) -> VisionError {
        VisionError::Config {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// What can go wrong in vision.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VisionError {
    /// A `[vision]` value out of its range; `key` names it as the file spells it.
    #[error("{key}: {reason}")]
    Config {
        /// The key, e.g. `vision.classes[1].hue_deg`.
        key: String,
        /// What is wrong with its value.
        reason: String,
    },
    /// A tuning request names a colour the table does not know.
    #[error("unknown colour name `{0}` (known: {known})", known = BallColor::known_names())]
    UnknownColor(String),
    /// A tuning request names a colour twice.
    #[error("colour `{0}` is listed twice")]
    RepeatedColor(String),
    /// A frame buffer of the wrong length for its size.
    #[error("frame buffer holds {got} bytes, {expected} expected for its size")]
    BadFrame {
        /// Bytes a frame of its size holds.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
    /// Fewer ball-like blobs than colours to tune.
    #[error(
        "tuning needs one saturated ball-sized blob per colour; found {found}, need {need}: no blob for {}; looked for round regions of radius {:.0}–{:.0} px over the whole frame, {rejected} others rejected{}{}",
        .missing.iter().map(|c| c.as_str()).collect::<Vec<_>>().join(", "),
        .radius_px[0],
        .radius_px[1],
        .why.iter().map(|w| format!("; {w}")).collect::<String>(),
        .over_exposed.iter().map(|w| format!("; {w}")).collect::<String>()
    )]
    TooFewBlobs {
        /// Blobs found.
        found: usize,
        /// Colours asked for.
        need: usize,
        /// The colours no blob was found for (those whose nominal hue no found blob is nearest).
        missing: Vec<BallColor>,
        /// The radius range searched (px).
        radius_px: [f64; 2],
        /// Regions seen but not taken for balls.
        rejected: usize,
        /// Per missing colour, why the region of its colour most like a ball was not taken.
        why: Vec<String>,
        /// The frames whose balls clip, and which camera control to lower.
        over_exposed: Vec<String>,
    },
}

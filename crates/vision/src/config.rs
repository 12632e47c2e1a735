//! The `[vision]` section: colour classes and ball filters, in the units a user thinks in
//! (hue in degrees, saturation and value in 0–1, sizes in pixels).

use serde::{Deserialize, Serialize};

/// One colour class: a hue interval (degrees, counter-clockwise from `hue_deg[0]` to
/// `hue_deg[1]`, wrapping through 0° when the first is larger, as red does) and floors on
/// saturation and value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColorClass {
    pub name: String,
    pub hue_deg: [f64; 2],
    pub min_saturation: f64,
    pub min_value: f64,
}

/// Where the white point that normalises colour comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WhiteBalance {
    /// The brightest near-neutral pixels (the board's white squares), gray world as fallback.
    Board,
    /// The mean of the whole frame is taken as gray.
    GrayWorld,
    /// Use the frame as it is.
    Off,
}

/// Which regions count as balls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallFilter {
    /// Radius range of one ball in the image (pixels); areas follow as π r².
    pub radius_px: [f64; 2],
    /// 4πA/P² at least this (1 for a perfect disc).
    pub min_circularity: f64,
    /// Major/minor axis ratio at most this.
    pub max_aspect_ratio: f64,
    /// Area / bounding-box area at least this (π/4 ≈ 0.785 for a disc).
    pub min_fill_ratio: f64,
    /// Regions smaller than this are noise: dropped without a report (`bwareaopen`).
    pub noise_area_px: u32,
    /// Region of interest: a polygon of pixel vertices; a ball's centre must lie inside.
    /// Empty means the whole frame.
    #[serde(default)]
    pub roi: Vec<[f64; 2]>,
    /// Try to split regions that look like several touching balls.
    pub split_touching: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisionConfig {
    pub white_balance: WhiteBalance,
    pub classes: Vec<ColorClass>,
    pub filter: BallFilter,
}

impl Default for VisionConfig {
    /// The course's four balls. Hue bands sit between the balls' hues measured on the real
    /// workspace photo after white balance (orange ≈ 30°, yellow ≈ 57°, green (lime) ≈ 80°,
    /// red ≈ 355°); red's saturation floor is lowest because its highlight washes it out.
    fn default() -> Self {
        let class = |name: &str, hue_deg, min_saturation| ColorClass {
            name: name.to_owned(),
            hue_deg,
            min_saturation,
            min_value: 0.12,
        };
        VisionConfig {
            white_balance: WhiteBalance::Board,
            classes: vec![
                class("red", [335.0, 14.0], 0.3),
                class("orange", [14.0, 44.0], 0.4),
                class("yellow", [44.0, 68.0], 0.4),
                class("green", [68.0, 170.0], 0.35),
            ],
            filter: BallFilter {
                radius_px: [6.0, 40.0],
                min_circularity: 0.74,
                max_aspect_ratio: 1.45,
                min_fill_ratio: 0.62,
                noise_area_px: 25,
                roi: Vec::new(),
                split_touching: true,
            },
        }
    }
}

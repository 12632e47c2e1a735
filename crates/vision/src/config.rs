//! The `[vision]` section: colour classes and ball filters, in the units a user thinks in
//! (hue in degrees, saturation and value in 0–1, sizes in pixels).

pub use hephaestus_imgproc::WhiteBalance;
use serde::{Deserialize, Serialize};

use crate::VisionError;
use crate::ball_color::{BallColor, KNOWN_COLORS};

/// One colour class: a hue interval (degrees, counter-clockwise from `hue_deg[0]` to
/// `hue_deg[1]`, wrapping through 0° when the first is larger, as red does) and floors on
/// saturation and value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColorClass {
    /// The colour this class finds.
    pub name: BallColor,
    /// Hue band from–to (degrees, counter-clockwise; from > to wraps through 0°).
    pub hue_deg: [f64; 2],
    /// Least saturation (0–1) a pixel needs.
    pub min_saturation: f64,
    /// Least value (0–1) a pixel needs.
    pub min_value: f64,
    /// A ball to sort (the default). `false`: a colour recognised only to be rejected (a pink
    /// ball beside the red ones), reported as not a target rather than taken for its neighbour.
    #[serde(default = "yes", skip_serializing_if = "is_yes")]
    pub target: bool,
}

impl ColorClass {
    /// The colour this class is shown in: its known colour's, else the middle of its hue band
    /// at full saturation and value (never its name, which is the user's text).
    ///
    /// ```
    /// use hephaestus_vision::{BallColor, ColorClass};
    /// let class = |name: &str, hue_deg| ColorClass { name: BallColor::from(name), hue_deg, min_saturation: 0.5, min_value: 0.3, target: true };
    /// assert_eq!(class("<b>x</b>", [100.0, 140.0]).display_rgb(), [0, 255, 0]);
    /// assert_eq!(class("red", [340.0, 20.0]).display_rgb(), BallColor::from("red").display_rgb());
    /// assert_eq!(class("wrap", [350.0, 10.0]).display_rgb(), [255, 0, 0]);
    /// ```
    pub fn display_rgb(&self) -> [u8; 3] {
        if self.name.known().is_some() {
            return self.name.display_rgb();
        }
        let [h0, h1] = self.hue_deg;
        let width = (h1 - h0).rem_euclid(360.0);
        let hue = (h0 + width / 2.0).rem_euclid(360.0);
        // HSV with S = V = 1: each channel from its distance round the circle to the hue.
        let channel = |n: f64| {
            let k = (n + hue / 60.0).rem_euclid(6.0);
            let v = 1.0 - k.min(4.0 - k).clamp(0.0, 1.0);
            (v * 255.0).round() as u8
        };
        [channel(5.0), channel(3.0), channel(1.0)]
    }
}

fn yes() -> bool {
    true
}

fn is_yes(v: &bool) -> bool {
    *v
}

/// Which regions count as balls.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BallFilter {
    /// Radius range of one ball in a frame `reference_width_px` wide (pixels); areas follow as
    /// π r². Like `noise_area_px`, it scales with a wider frame's width: the same lens at a
    /// higher resolution (a 1920-wide frame sees a ball 2.4 times as wide as an 800-wide one).
    pub radius_px: [f64; 2],
    /// The frame width the pixel figures (`radius_px`, `noise_area_px`) are given at.
    #[serde(default = "reference_width")]
    pub reference_width_px: u32,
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

/// The `[vision]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VisionConfig {
    /// Where the white point comes from.
    pub white_balance: WhiteBalance,
    /// The colour classes; their hue bands may not overlap.
    pub classes: Vec<ColorClass>,
    /// Which regions count as balls.
    pub filter: BallFilter,
}

impl Default for VisionConfig {
    /// The course's four balls and the non-targets that pass for them, with their bands from
    /// [`KNOWN_COLORS`].
    fn default() -> Self {
        VisionConfig {
            white_balance: WhiteBalance::Board,
            classes: KNOWN_COLORS
                .iter()
                .filter_map(|k| {
                    let class = k.default_class?;
                    Some(ColorClass {
                        name: BallColor::from(k.name),
                        hue_deg: class.hue_deg,
                        min_saturation: class.min_saturation,
                        min_value: class.min_value,
                        target: k.target,
                    })
                })
                .collect(),
            filter: BallFilter {
                radius_px: [8.0, 40.0],
                reference_width_px: REFERENCE_WIDTH_PX,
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

/// The width of the course webcam's frame (800×600), which the built-in pixel figures are for.
pub const REFERENCE_WIDTH_PX: u32 = 800;

fn reference_width() -> u32 {
    REFERENCE_WIDTH_PX
}

impl BallFilter {
    /// Whether its figures are in range; an error names the bad key.
    pub fn check(&self) -> Result<(), VisionError> {
        let [r0, r1] = self.radius_px;
        if !(r0 > 0.0 && r1 >= r0 && r1 <= 10_000.0) {
            return Err(VisionError::config(
                "vision.filter.radius_px",
                format!("need 0 < min ≤ max ≤ 10000, got [{r0}, {r1}]"),
            ));
        }
        if !(16..=20_000).contains(&self.reference_width_px) {
            return Err(VisionError::config(
                "vision.filter.reference_width_px",
                format!("need 16–20000 pixels, got {}", self.reference_width_px),
            ));
        }
        let ranges = [
            ("min_circularity", self.min_circularity, 0.0, 1.0),
            ("max_aspect_ratio", self.max_aspect_ratio, 1.0, 100.0),
            ("min_fill_ratio", self.min_fill_ratio, 0.0, 1.0),
        ];
        for (key, v, min, max) in ranges {
            if !(v >= min && v <= max) {
                return Err(VisionError::config(
                    format!("vision.filter.{key}"),
                    format!("must be in [{min}, {max}], got {v}"),
                ));
            }
        }
        if self.roi.iter().flatten().any(|v| !v.is_finite()) {
            return Err(VisionError::config(
                "vision.filter.roi",
                "every vertex must be finite",
            ));
        }
        if self.roi.len() == 1 || self.roi.len() == 2 {
            return Err(VisionError::config(
                "vision.filter.roi",
                "a polygon needs at least 3 vertices",
            ));
        }
        Ok(())
    }

    /// Whether pixel (`u`, `v`) lies inside the region of interest (all of the frame when it has
    /// none): by the even–odd rule.
    pub fn in_roi(&self, (u, v): (f64, f64)) -> bool {
        let roi = &self.roi;
        if roi.is_empty() {
            return true;
        }
        let mut inside = false;
        let mut j = roi.len() - 1;
        for i in 0..roi.len() {
            let ([xi, yi], [xj, yj]) = (roi[i], roi[j]);
            if (yi > v) != (yj > v) && u < (xj - xi) * (v - yi) / (yj - yi) + xi {
                inside = !inside;
            }
            j = i;
        }
        inside
    }

    /// The filter with its pixel figures for a frame `width` pixels wide. A wider frame than
    /// the reference is the same view at a higher resolution: radii scale with the width and
    /// the noise area with its square. A narrower frame keeps the reference figures: it is as
    /// often a crop (a ball as large as ever) as a lower resolution. The region of interest is
    /// in the frame's own pixels.
    pub fn at_width(&self, width: u32) -> BallFilter {
        let k = (f64::from(width) / f64::from(self.reference_width_px.max(1))).max(1.0);
        BallFilter {
            radius_px: self.radius_px.map(|r| r * k),
            noise_area_px: (f64::from(self.noise_area_px) * k * k).round().max(1.0) as u32,
            ..self.clone()
        }
    }
}

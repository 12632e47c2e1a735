//! What the detector reports: each ball found (its colour and region properties), each region
//! rejected with the reason, and the frame's figures.

use std::fmt;

use serde::Serialize;

use crate::ball_color::BallColor;
use crate::region_color::ColorScore;
use crate::regions::{Component, Moments};

/// A ball found in the image.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ball {
    /// Its colour (the class's name).
    pub color: BallColor,
    /// Index into the configured classes.
    pub class: usize,
    /// Centre (u, v) in pixels, (0, 0) the centre of the top-left pixel.
    pub pixel: [f64; 2],
    /// Radius of the circle of its area (px).
    pub radius_px: f64,
    /// Area (px²).
    pub area_px: f64,
    /// 4πA/P² of its smoothed outline (1 for a disc).
    pub circularity: f64,
    /// x, y, width, height in pixels.
    pub bbox: [u32; 4],
    /// Major axis of the ellipse of its second moments (px).
    pub major_axis_px: f64,
    /// Minor axis of that ellipse (px).
    pub minor_axis_px: f64,
    /// Radians, from +u towards +v.
    pub orientation: f64,
    /// Eccentricity of that ellipse (0 for a circle).
    pub eccentricity: f64,
    /// Area over bounding-box area (π/4 for a disc).
    pub fill_ratio: f64,
    /// Carved out of a region holding several touching balls.
    pub split: bool,
    /// Cut by the frame's edge: its centre and radius are the circle through the arc in view.
    pub partial: bool,
    /// The median hue of its pixels after white balance (degrees).
    pub hue_deg: f64,
    /// Each class its pixels voted for, with the share of the votes, best first.
    pub color_scores: Vec<ColorScore>,
    /// Its colour was told from the frame's other balls, not its vote: its hue lies in a
    /// neighbour's band, but another ball of the frame, well apart from it, has that colour
    /// (cameras differ in how they render the warm hues; the order round the circle holds).
    pub color_from_frame: bool,
}

/// Why a region is not a ball.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RejectReason {
    /// Its centre lies outside the region of interest.
    OutsideRoi,
    /// Smaller than the smallest ball.
    TooSmall {
        /// Its area (px²).
        area_px: f64,
        /// The smallest ball's area (px²).
        min_px: f64,
    },
    /// Larger than the largest ball.
    TooLarge {
        /// Its area (px²).
        area_px: f64,
        /// The largest ball's area (px²).
        max_px: f64,
    },
    /// Too long for its width.
    Elongated {
        /// Major over minor axis.
        aspect_ratio: f64,
        /// The largest a ball may have.
        max: f64,
    },
    /// Its outline is not round enough.
    NotCircular {
        /// 4πA/P² of its smoothed outline.
        circularity: f64,
        /// The least a ball may have.
        min: f64,
    },
    /// It fills too little of its bounding box.
    Sparse {
        /// Area over bounding-box area.
        fill_ratio: f64,
        /// The least a ball may have.
        min: f64,
    },
    /// It is narrower than the smallest ball: its bounding box, or the rows it spans (fewer than
    /// `min_px` rows span `min_px` pixels).
    TooThin {
        /// The box's narrower side, or the widest `w` that `w` of its rows span (px).
        width_px: f64,
        /// The smallest ball's diameter (px), or the rows' share of it a ball's region has.
        min_px: f64,
    },
    /// Ball-shaped, but its pixels speak for two colours nearly as much (within
    /// [`crate::COLOR_MARGIN`]).
    AmbiguousColor {
        /// The colours its pixels voted for, best first.
        candidates: Vec<ColorScore>,
    },
    /// Ball-shaped, but far from a ball's size where it lies (the kit's balls are one size): an
    /// LED's glow, a drilled hole, a tool's tip; with a calibration, a bin's face too.
    WrongSize {
        /// Its radius (px).
        radius_px: f64,
        /// A ball's radius there (px): from the calibration when the detector has one, else the
        /// median of the frame's whole balls (which tells only the smaller things).
        ball_px: f64,
    },
    /// Ball-shaped, but of a colour recognised only to be rejected (a class with `target =
    /// false`: a pink ball beside the red ones).
    NotATarget {
        /// The colour its pixels voted for.
        color: BallColor,
        /// The median hue of its pixels after white balance (degrees).
        hue_deg: f64,
    },
    /// Over-exposed: most of its pixels are clipped (two channels at the sensor's ceiling), so
    /// their hue says nothing of the ball's; no class is stated.
    Clipped {
        /// The colours the clipped pixels voted for, best first: what it may be.
        candidates: Vec<ColorScore>,
    },
}

impl fmt::Display for RejectReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RejectReason::OutsideRoi => write!(f, "outside the region of interest"),
            RejectReason::TooSmall { area_px, min_px } => {
                write!(f, "too small: {area_px:.0} px < {min_px:.0} px")
            }
            RejectReason::TooLarge { area_px, max_px } => {
                write!(
                    f,
                    "too large: {area_px:.0} px > {max_px:.0} px and not separable into balls"
                )
            }
            RejectReason::Elongated { aspect_ratio, max } => {
                write!(f, "elongated: aspect {aspect_ratio:.2} > {max:.2}")
            }
            RejectReason::NotCircular { circularity, min } => {
                write!(f, "not round: circularity {circularity:.2} < {min:.2}")
            }
            RejectReason::Sparse { fill_ratio, min } => write!(f, "sparse: fill {fill_ratio:.2} < {min:.2}"),
            RejectReason::TooThin { width_px, min_px } => {
                write!(f, "too thin: {width_px:.0} px across < a ball's {min_px:.0} px")
            }
            RejectReason::Clipped { candidates } => {
                write!(
                    f,
                    "over-exposed (clipped), colour unknown; lower the exposure; maybe"
                )?;
                for (k, c) in candidates.iter().enumerate() {
                    let sep = if k == 0 { " " } else { " or " };
                    write!(f, "{sep}{}", c.color)?;
                }
                Ok(())
            }
            RejectReason::WrongSize { radius_px, ball_px } => write!(
                f,
                "not a ball's size here: radius {radius_px:.0} px, a ball's {ball_px:.0} px"
            ),
            RejectReason::NotATarget { color, hue_deg } => {
                write!(f, "not a target: {color} (hue {hue_deg:.0}°), no ball to sort")
            }
            RejectReason::AmbiguousColor { candidates } => {
                write!(f, "colour ambiguous:")?;
                for (k, c) in candidates.iter().enumerate() {
                    let sep = if k == 0 { " " } else { " or " };
                    write!(f, "{sep}{} ({:.2})", c.color, c.score)?;
                }
                Ok(())
            }
        }
    }
}

/// A region that looked like a colour but not like a ball. Serialised with its `reason` in
/// words beside `why`.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    /// The colour class it matched.
    pub color: BallColor,
    /// Its centroid (px).
    pub pixel: [f64; 2],
    /// Its area (px²).
    pub area_px: f64,
    /// x, y, width, height in pixels.
    pub bbox: [u32; 4],
    /// Why it was rejected, with the numbers.
    pub why: RejectReason,
}

/// Written by hand for the `reason` it adds: the words are formatted only when the rejection is
/// shown, not for each of a cluttered frame's hundreds of regions (about a microsecond each, a
/// few per cent of such a frame's detection).
impl Serialize for Rejected {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut s = serializer.serialize_struct("Rejected", 6)?;
        s.serialize_field("color", &self.color)?;
        s.serialize_field("pixel", &self.pixel)?;
        s.serialize_field("area_px", &self.area_px)?;
        s.serialize_field("bbox", &self.bbox)?;
        s.serialize_field("reason", &self.reason())?;
        s.serialize_field("why", &self.why)?;
        s.end()
    }
}

impl Rejected {
    /// Why it was rejected, in words.
    pub fn reason(&self) -> String {
        self.why.to_string()
    }

    /// Region `c` (or the part of it `m` measures) rejected for `why`.
    pub(crate) fn of(color: &BallColor, c: &Component, m: &Moments, why: RejectReason) -> Rejected {
        let (u, v) = m.centroid();
        Rejected {
            color: color.clone(),
            pixel: [u, v],
            area_px: m.n,
            bbox: c.bbox,
            why,
        }
    }
}

/// Everything one frame gave.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Detections {
    /// Frame width (px).
    pub width: u32,
    /// Frame height (px).
    pub height: u32,
    /// Best first.
    pub balls: Vec<Ball>,
    /// Regions of a class's colour that are not balls, with why.
    pub rejected: Vec<Rejected>,
    /// Regions below the noise area, dropped without a report.
    pub noise_regions: usize,
    /// The white-balance gains applied (R, G, B).
    pub white_balance: [f64; 3],
}

/// The detections in words: the frame, each ball, each rejected region and why.
impl std::fmt::Display for Detections {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "{} × {}: {} balls", self.width, self.height, self.balls.len())?;
        for b in &self.balls {
            writeln!(
                f,
                "  {:<7} at ({:.1}, {:.1}) px, radius {:.1} px{}",
                b.color.to_string(),
                b.pixel[0],
                b.pixel[1],
                b.radius_px,
                if b.partial {
                    " (partial: cut by the frame's edge)"
                } else {
                    ""
                }
            )?;
        }
        for r in &self.rejected {
            writeln!(
                f,
                "  rejected {} at ({:.0}, {:.0}): {}",
                r.color, r.pixel[0], r.pixel[1], r.why
            )?;
        }
        Ok(())
    }
}

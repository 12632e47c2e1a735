//! The objects on the table that every view of the workspace shares — the simulator's world, the
//! plots, the recording: the bins the balls are sorted into.
//!
//! It owns only their description (robot frame, millimetres). It must not know how a bin is
//! drawn, rendered or reached: each view does that with its own means.

use hephaestus_vision::BallColor;

/// A drop-off bin: an open box on the table that takes the balls of one colour.
///
/// ```
/// use hephaestus_workspace::Bin;
/// let bin = Bin::at_drop("red".into(), [75.0, -140.0, 60.0], 10.0);
/// assert_eq!(bin.center_mm, [75.0, -140.0]);
/// assert!(bin.contains_xy(80.0, -130.0));
/// assert!(!bin.contains_xy(75.0, -100.0));
/// assert_eq!(bin.distance_xy(75.0, -100.0), 20.0);
/// assert_eq!(bin.distance_xy(80.0, -130.0), 0.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Bin {
    /// The colour of the balls it takes.
    pub color: BallColor,
    /// Its own colour (as rendered or drawn).
    pub rgb: [u8; 3],
    /// Centre of its footprint on the table (robot frame, mm).
    pub center_mm: [f64; 2],
    /// Half its side (mm).
    pub half_size_mm: f64,
    /// Its height (mm).
    pub height_mm: f64,
}

impl Bin {
    /// The bin a `[sorter]` drop point stands for when nothing else is known of it: centred under
    /// the point, two balls across and as tall as half its side, in the colour's display colour.
    pub fn at_drop(color: BallColor, drop_mm: [f64; 3], ball_radius_mm: f64) -> Bin {
        let half = 2.0 * ball_radius_mm;
        Bin {
            rgb: color.display_rgb(),
            color,
            center_mm: [drop_mm[0], drop_mm[1]],
            half_size_mm: half,
            height_mm: half,
        }
    }

    /// How far the point (x, y) of the table (robot frame, mm) is from its footprint (0 inside).
    pub fn distance_xy(&self, x: f64, y: f64) -> f64 {
        let dx = ((x - self.center_mm[0]).abs() - self.half_size_mm).max(0.0);
        let dy = ((y - self.center_mm[1]).abs() - self.half_size_mm).max(0.0);
        dx.hypot(dy)
    }

    /// Whether the point (x, y) of the table (robot frame, mm) lies inside its footprint.
    pub fn contains_xy(&self, x: f64, y: f64) -> bool {
        (x - self.center_mm[0]).abs() < self.half_size_mm && (y - self.center_mm[1]).abs() < self.half_size_mm
    }
}

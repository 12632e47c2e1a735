//! The objects on the table that every view of the workspace shares — the simulator's world, the
//! plots, the recording: the bins the balls are sorted into.
//!
//! It owns only their description (robot frame, millimetres). It must not know how a bin is
//! drawn, rendered or reached: each view does that with its own means.

use hephaestus_vision::BallColor;

/// Half the side of the kit's bins (mm): boxes 44 mm square.
pub const BIN_HALF_SIZE_MM: f64 = 22.0;
/// The height of the kit's bins (mm).
pub const BIN_HEIGHT_MM: f64 = 30.0;

/// One team's layout on the real workstation, the built-in `[sorter] bins`: each colour's drop
/// point (robot frame, mm), 70 mm above the table, beside the board.
pub const COURSE_DROPS: [(&str, [f64; 3]); 4] = [
    ("yellow", [25.0, -140.0, 70.0]),
    ("orange", [75.0, 140.0, 70.0]),
    ("red", [75.0, -140.0, 70.0]),
    ("green", [25.0, 140.0, 70.0]),
];

/// The bins of the built-in layout ([`COURSE_DROPS`]), as [`Bin::at_drop`] stands them.
pub fn course_bins() -> Vec<Bin> {
    COURSE_DROPS
        .iter()
        .map(|&(color, drop)| Bin::at_drop(color.into(), drop))
        .collect()
}

/// A drop-off bin: an open box on the table that takes the balls of one colour.
///
/// ```
/// use hephaestus_workspace::Bin;
/// let bin = Bin::at_drop("red".into(), [75.0, -140.0, 70.0]);
/// assert_eq!(bin.center_mm, [75.0, -140.0]);
/// assert!(bin.contains_xy(80.0, -130.0));
/// assert!(!bin.contains_xy(75.0, -100.0));
/// assert_eq!(bin.distance_xy(75.0, -100.0), 18.0);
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
    /// The kit's box standing under a `[sorter]` drop point: the configuration knows where the
    /// tool lets go, and the boxes stand centred under it. Painted in the surface colour of its
    /// balls where the toolkit knows it (the simulator renders it so), else in their display colour.
    pub fn at_drop(color: BallColor, drop_mm: [f64; 3]) -> Bin {
        let rgb = color
            .known()
            .and_then(|k| k.surface_rgb)
            .unwrap_or_else(|| color.display_rgb());
        Bin {
            rgb,
            color,
            center_mm: [drop_mm[0], drop_mm[1]],
            half_size_mm: BIN_HALF_SIZE_MM,
            height_mm: BIN_HEIGHT_MM,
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

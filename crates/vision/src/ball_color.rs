//! A ball's colour, by name, and the one table of what the toolkit knows of each: its nominal
//! hue (for tuning), the colour it is drawn in (plots, overlays, recordings) and, for the
//! course's four balls, the default class band.

use std::fmt;

use serde::{Deserialize, Serialize};

/// A ball's colour as the configuration, the detector, the sorter's bins and the simulator
/// name it (`red`, `orange`, …; a kit may add its own names).
///
/// ```
/// use hephaestus_vision::BallColor;
/// let red = BallColor::from("red");
/// assert_eq!(red.nominal_hue_deg(), Some(0.0));
/// assert_eq!(red, "red");
/// assert_eq!(BallColor::from("teal").display_rgb(), [120, 120, 120]);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct BallColor(String);

/// What the toolkit knows of a colour name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KnownColor {
    /// Its name.
    pub name: &'static str,
    /// Where its hue lies (degrees, `rgb2hsv`): where tuning looks for it.
    pub nominal_hue_deg: f64,
    /// The colour it is drawn in.
    pub display_rgb: [u8; 3],
    /// The built-in class: the course's balls, and colours of other kits' balls that look
    /// like them.
    pub default_class: Option<DefaultClass>,
    /// One of the course's balls, sorted into its bin; a colour with a class that is not a
    /// target is recognised only to be rejected (a pink ball is not a red one).
    pub target: bool,
    /// The course's balls: the surface colour of the real ball (linear reflectance as 8-bit
    /// RGB), which the simulator paints.
    pub surface_rgb: Option<[u8; 3]>,
}

/// The one table. The bands' edges sit midway between the hues (after white balance) of
/// neighbouring colours as three cameras of the course see them: the course's own webcam (red ≈
/// 354°, orange ≈ 30°, yellow ≈ 57°, lime green ≈ 77°) and two other benches', whose response
/// reads the same balls lower (orange ≈ 9°, yellow ≈ 41–43°, red ≈ 356°; a pink foam ball at
/// 344°). Red's saturation floor is lowest because its highlight washes it out. Pink has a
/// band so that it is recognised and rejected: without one, its region would be held by its
/// reddest pixels and read as red.
pub const KNOWN_COLORS: [KnownColor; 8] = [
    course("red", 0.0, [200, 40, 45], band([347.0, 17.0], 0.3), [150, 28, 36]),
    course(
        "orange",
        30.0,
        [235, 130, 30],
        band([17.0, 37.5], 0.4),
        [160, 80, 28],
    ),
    course(
        "yellow",
        58.0,
        [220, 200, 30],
        band([37.5, 59.0], 0.4),
        [148, 132, 26],
    ),
    course(
        "green",
        110.0,
        [50, 160, 60],
        band([59.0, 170.0], 0.35),
        // Lime: hue 77°, S 0.77 under white light.
        [118, 150, 34],
    ),
    other("cyan", 180.0, [40, 170, 190], None),
    other("blue", 225.0, [40, 80, 200], None),
    other("purple", 275.0, [130, 60, 170], None),
    other("pink", 325.0, [225, 105, 170], Some(PINK)),
];

/// A built-in class's band (hue from–to, degrees, after white balance) and floors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultClass {
    /// Hue band from–to (degrees).
    pub hue_deg: [f64; 2],
    /// Least saturation (0–1).
    pub min_saturation: f64,
    /// Least value (0–1).
    pub min_value: f64,
}

/// A course ball's class: a dim ball's pixels still count (a value floor just above the
/// sensor's noise).
const fn band(hue_deg: [f64; 2], min_saturation: f64) -> DefaultClass {
    DefaultClass {
        hue_deg,
        min_saturation,
        min_value: 0.12,
    }
}

/// Pink: a bright foam ball's pixels only. Dark pixels of a warm table (cork in the shade,
/// value below 0.25) drift to purple-pink hues with the sensor's noise; they are no ball's.
const PINK: DefaultClass = DefaultClass {
    hue_deg: [300.0, 347.0],
    min_saturation: 0.35,
    min_value: 0.35,
};

/// One of the course's four balls.
const fn course(
    name: &'static str,
    nominal_hue_deg: f64,
    display_rgb: [u8; 3],
    default_class: DefaultClass,
    surface_rgb: [u8; 3],
) -> KnownColor {
    KnownColor {
        name,
        nominal_hue_deg,
        display_rgb,
        default_class: Some(default_class),
        target: true,
        surface_rgb: Some(surface_rgb),
    }
}

/// A colour other kits use: no target, with a class when it would pass for one.
const fn other(
    name: &'static str,
    nominal_hue_deg: f64,
    display_rgb: [u8; 3],
    default_class: Option<DefaultClass>,
) -> KnownColor {
    KnownColor {
        name,
        nominal_hue_deg,
        display_rgb,
        default_class,
        target: false,
        surface_rgb: None,
    }
}

/// Drawn for a name the table does not know.
const UNKNOWN_RGB: [u8; 3] = [120, 120, 120];

impl BallColor {
    /// A colour by name.
    pub fn new(name: impl Into<String>) -> Self {
        BallColor(name.into())
    }

    /// Its name.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// What the table knows of it.
    pub fn known(&self) -> Option<&'static KnownColor> {
        KNOWN_COLORS.iter().find(|k| k.name == self.0)
    }

    /// Where its hue lies (degrees), when the table knows it.
    pub fn nominal_hue_deg(&self) -> Option<f64> {
        self.known().map(|k| k.nominal_hue_deg)
    }

    /// The colour it is drawn in (gray for a name the table does not know).
    pub fn display_rgb(&self) -> [u8; 3] {
        self.known().map_or(UNKNOWN_RGB, |k| k.display_rgb)
    }

    /// The known names, for messages.
    pub fn known_names() -> String {
        KNOWN_COLORS.map(|k| k.name).join(", ")
    }
}

impl fmt::Display for BallColor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(&self.0)
    }
}

impl std::ops::Deref for BallColor {
    type Target = str;

    fn deref(&self) -> &str {
        &self.0
    }
}

impl From<&str> for BallColor {
    fn from(name: &str) -> Self {
        BallColor(name.to_owned())
    }
}

impl From<String> for BallColor {
    fn from(name: String) -> Self {
        BallColor(name)
    }
}

impl PartialEq<str> for BallColor {
    fn eq(&self, other: &str) -> bool {
        self.0 == other
    }
}

impl PartialEq<&str> for BallColor {
    fn eq(&self, other: &&str) -> bool {
        self.0 == *other
    }
}

impl PartialEq<BallColor> for &str {
    fn eq(&self, other: &BallColor) -> bool {
        *self == other.0
    }
}

impl PartialEq<BallColor> for str {
    fn eq(&self, other: &BallColor) -> bool {
        self == other.0
    }
}

impl std::str::FromStr for BallColor {
    type Err = std::convert::Infallible;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Ok(BallColor::from(name))
    }
}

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
    /// The course's balls: the built-in class band (hue from–to, degrees, after white balance)
    /// and saturation floor.
    pub default_class: Option<([f64; 2], f64)>,
    /// The course's balls: the surface colour of the real ball (linear reflectance as 8-bit
    /// RGB), which the simulator paints.
    pub surface_rgb: Option<[u8; 3]>,
}

/// The one table. The four course balls' bands sit between their hues measured on the real
/// workspace photo after white balance (orange ≈ 30°, yellow ≈ 57°, green (lime) ≈ 80°, red ≈
/// 355°); red's saturation floor is lowest because its highlight washes it out.
pub const KNOWN_COLORS: [KnownColor; 8] = [
    course("red", 0.0, [200, 40, 45], ([335.0, 17.0], 0.3), [150, 28, 36]),
    course("orange", 30.0, [235, 130, 30], ([17.0, 46.0], 0.4), [160, 80, 28]),
    course(
        "yellow",
        58.0,
        [220, 200, 30],
        ([46.0, 59.0], 0.4),
        [148, 132, 26],
    ),
    course(
        "green",
        110.0,
        [50, 160, 60],
        ([59.0, 170.0], 0.35),
        // Lime: hue 77°, S 0.77 under white light.
        [118, 150, 34],
    ),
    other("cyan", 180.0, [40, 170, 190]),
    other("blue", 225.0, [40, 80, 200]),
    other("purple", 275.0, [130, 60, 170]),
    other("pink", 325.0, [225, 105, 170]),
];

/// One of the course's four balls.
const fn course(
    name: &'static str,
    nominal_hue_deg: f64,
    display_rgb: [u8; 3],
    default_class: ([f64; 2], f64),
    surface_rgb: [u8; 3],
) -> KnownColor {
    KnownColor {
        name,
        nominal_hue_deg,
        display_rgb,
        default_class: Some(default_class),
        surface_rgb: Some(surface_rgb),
    }
}

/// A colour other kits use.
const fn other(name: &'static str, nominal_hue_deg: f64, display_rgb: [u8; 3]) -> KnownColor {
    KnownColor {
        name,
        nominal_hue_deg,
        display_rgb,
        default_class: None,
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

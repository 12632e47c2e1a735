//! Colour classes compiled for the per-pixel pass: the named classes over `hephaestus_imgproc`'s
//! hue bands (a class's label is its index + 1), which of them are balls to sort, and the
//! configuration's errors named by key.

use hephaestus_imgproc::bands::{Band, BandError, Bands};

use crate::VisionError;
use crate::ball_color::BallColor;
use crate::config::ColorClass;
use crate::white_balance::WhiteBalanceGains;

pub use hephaestus_imgproc::bands::rgb_to_hsv;
pub(crate) use hephaestus_imgproc::bands::{HUE_BINS, hue_of, quotient};

/// Colour classes compiled for the per-pixel pass: their names and whether each is a ball to
/// sort, over the hue bands that label a frame's pixels (see [`Bands`]).
#[derive(Debug, Clone)]
pub struct ClassTable {
    names: Vec<BallColor>,
    targets: Vec<bool>,
    bands: Bands,
}

impl ClassTable {
    /// Compile classes; hue bands may not overlap, so every pixel has at most one class.
    pub fn new(classes: &[ColorClass]) -> Result<ClassTable, VisionError> {
        let key = |i: usize, k: &str| format!("vision.classes[{i}].{k}");
        for (i, c) in classes.iter().enumerate() {
            if c.name.trim().is_empty() {
                return Err(VisionError::config(key(i, "name"), "must name a colour"));
            }
            if classes[..i].iter().any(|o| o.name == c.name) {
                return Err(VisionError::config(
                    key(i, "name"),
                    format!("`{}` is named twice", c.name),
                ));
            }
        }
        let bands: Vec<Band> = classes
            .iter()
            .map(|c| Band {
                hue_deg: c.hue_deg,
                min_saturation: c.min_saturation,
                min_value: c.min_value,
            })
            .collect();
        let bands = Bands::new(&bands).map_err(|e| match e {
            BandError::Count(n) => {
                VisionError::config("vision.classes", format!("need 1 to 254 classes, got {n}"))
            }
            BandError::Hue {
                band,
                hue_deg: [h0, h1],
            } => VisionError::config(
                key(band, "hue_deg"),
                format!("hues must be distinct, in 0–360°, got {h0}–{h1}"),
            ),
            BandError::Floor { band, field, value } => {
                VisionError::config(key(band, field), format!("must be in 0–1, got {value}"))
            }
            BandError::Overlap { band, other, at } => VisionError::config(
                key(band, "hue_deg"),
                format!(
                    "the hue band of `{}` overlaps `{}` over {:.2}–{:.2}°",
                    classes[band].name, classes[other].name, at[0], at[1]
                ),
            ),
        })?;
        Ok(ClassTable {
            names: classes.iter().map(|c| c.name.clone()).collect(),
            targets: classes.iter().map(|c| c.target).collect(),
            bands,
        })
    }

    /// The hue bands the classes label pixels by (class index `k`'s label is `k + 1`).
    pub fn bands(&self) -> &Bands {
        &self.bands
    }

    /// Whether regions of class labels `a` and `b` that touch are one region (see
    /// [`Bands::joinable`]).
    #[inline]
    pub fn joinable(&self, a: u8, b: u8) -> bool {
        self.bands.joinable(a, b)
    }

    /// The class of a frame's pixel (`raw`, before white balance `wb`), 0 for none (see
    /// [`Bands::classify_raw`]).
    #[inline(always)]
    pub fn classify_raw(&self, wb: &WhiteBalanceGains, raw: [u8; 3]) -> u8 {
        self.bands.classify_raw(wb, raw)
    }

    /// Class of a (white-balanced) pixel: index + 1, or 0 for none.
    #[inline(always)]
    pub fn classify(&self, r: u8, g: u8, b: u8) -> u8 {
        self.bands.classify(r, g, b)
    }

    /// The saturation floor (0–1) of class label `class` (index + 1).
    pub fn saturation_floor(&self, class: u8) -> f64 {
        self.bands.saturation_floor(class)
    }

    /// Whether class index `class` is a ball to sort (not one recognised to be rejected).
    pub fn is_target(&self, class: usize) -> bool {
        self.targets.get(class).copied().unwrap_or(false)
    }

    /// The hue band (from–to, degrees) of class index `class`.
    pub fn band(&self, class: usize) -> [f64; 2] {
        self.bands.band(class)
    }

    /// The classes' colours, in class order.
    pub fn names(&self) -> &[BallColor] {
        &self.names
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_errors_name_the_class_and_key() {
        let class = |name: &str, hue_deg| ColorClass {
            name: name.into(),
            hue_deg,
            min_saturation: 0.3,
            min_value: 0.1,
            target: true,
        };
        let Err(err) = ClassTable::new(&[class("red", [347.0, 17.0]), class("orange", [16.9, 37.5])]) else {
            panic!("an overlap of a tenth of a degree was taken");
        };
        let text = err.to_string();
        assert!(text.contains("vision.classes[1].hue_deg"), "{text}");
        assert!(
            text.contains("the hue band of `orange` overlaps `red` over 16.90–17.00°"),
            "{text}"
        );
        ClassTable::new(&[class("red", [347.0, 17.0]), class("orange", [17.0, 37.5])]).unwrap();
        let mut pale = class("red", [347.0, 17.0]);
        pale.min_value = 1.5;
        let text = ClassTable::new(&[pale]).unwrap_err().to_string();
        assert!(
            text.contains("vision.classes[0].min_value") && text.contains("must be in 0–1, got 1.5"),
            "{text}"
        );
        let text = ClassTable::new(&[class("red", [10.0, 10.0])])
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("vision.classes[0].hue_deg") && text.contains("distinct"),
            "{text}"
        );
        let text = ClassTable::new(&[class("red", [1.0, 9.0]), class("red", [20.0, 30.0])])
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("vision.classes[1].name") && text.contains("named twice"),
            "{text}"
        );
        let text = ClassTable::new(&[]).unwrap_err().to_string();
        assert!(text.contains("need 1 to 254 classes, got 0"), "{text}");
    }
}

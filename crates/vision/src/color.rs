//! Colour: HSV, the per-pixel class table, and white balance from the scene.
//!
//! HSV convention (MATLAB's `rgb2hsv`, hue in degrees): V = max(R, G, B) / 255,
//! S = (max − min) / max (0 for black), H ∈ [0°, 360°) with red at 0°, green at 120°, blue at 240°.

use crate::VisionError;
use crate::config::{ColorClass, WhiteBalance};

/// HSV of an 8-bit RGB pixel: (hue degrees, saturation 0–1, value 0–1).
///
/// ```
/// let (h, s, v) = hephaestus_vision::rgb_to_hsv([255, 128, 0]);
/// assert!((h - 30.1).abs() < 0.1 && s == 1.0 && v == 1.0);
/// ```
pub fn rgb_to_hsv([r, g, b]: [u8; 3]) -> (f64, f64, f64) {
    let (r, g, b) = (r as f64, g as f64, b as f64);
    let max = r.max(g).max(b);
    let chroma = max - r.min(g).min(b);
    let s = if max > 0.0 { chroma / max } else { 0.0 };
    (hue_of(r, g, b, max, chroma), s, max / 255.0)
}

/// Hue in degrees from channel values, their max and chroma (0 for grays).
#[inline(always)]
fn hue_of<T: Into<f64>>(r: T, g: T, b: T, max: T, chroma: T) -> f64 {
    let (r, g, b, max, c) = (r.into(), g.into(), b.into(), max.into(), chroma.into());
    if c <= 0.0 {
        return 0.0;
    }
    let h = if max == r {
        (g - b) / c
    } else if max == g {
        2.0 + (b - r) / c
    } else {
        4.0 + (r - g) / c
    };
    (h * 60.0).rem_euclid(360.0)
}

/// Hue resolution of the class table: 0.5° bins.
const HUE_BINS: usize = 720;

/// Colour classes compiled for the per-pixel pass: a hue → class table and integer floors.
#[derive(Debug, Clone)]
pub struct ClassTable {
    names: Vec<String>,
    /// Class index + 1 for each hue bin, 0 for none.
    hue_class: Box<[u8; HUE_BINS]>,
    /// Per class: saturation floor ×256 and value floor in 0–255.
    floors: Vec<(u32, u32)>,
    /// The lowest floors over all classes, for the early exit on gray pixels.
    min_sat_q8: u32,
    min_value: u32,
}

impl ClassTable {
    /// Compile classes; hue bands may not overlap, so every pixel has at most one class.
    pub fn new(classes: &[ColorClass]) -> Result<ClassTable, VisionError> {
        if classes.is_empty() || classes.len() > 254 {
            return Err(VisionError::Config(format!(
                "vision.classes: need 1 to 254 classes, got {}",
                classes.len()
            )));
        }
        let mut hue_class = Box::new([0u8; HUE_BINS]);
        let mut floors = Vec::new();
        for (i, c) in classes.iter().enumerate() {
            let key = |k: &str| format!("vision.classes[{i}].{k}");
            let [h0, h1] = c.hue_deg;
            if !(0.0..=360.0).contains(&h0) || !(0.0..=360.0).contains(&h1) || h0 == h1 {
                return Err(VisionError::Config(format!(
                    "{}: hues must be distinct, in 0–360°, got {h0}–{h1}",
                    key("hue_deg")
                )));
            }
            for (k, v) in [("min_saturation", c.min_saturation), ("min_value", c.min_value)] {
                if !(0.0..=1.0).contains(&v) {
                    return Err(VisionError::Config(format!(
                        "{}: must be in 0–1, got {v}",
                        key(k)
                    )));
                }
            }
            for bin in 0..HUE_BINS {
                let hue = (bin as f64 + 0.5) * 360.0 / HUE_BINS as f64;
                if hue_in(hue, h0, h1) {
                    if hue_class[bin] != 0 {
                        let other = &classes[hue_class[bin] as usize - 1].name;
                        return Err(VisionError::Config(format!(
                            "{}: the hue band of `{}` overlaps `{other}` at {hue:.1}°",
                            key("hue_deg"),
                            c.name
                        )));
                    }
                    hue_class[bin] = i as u8 + 1;
                }
            }
            floors.push((
                (c.min_saturation * 256.0).round() as u32,
                (c.min_value * 255.0).round() as u32,
            ));
        }
        let min_sat_q8 = floors.iter().map(|f| f.0).min().unwrap_or(0);
        let min_value = floors.iter().map(|f| f.1).min().unwrap_or(0);
        Ok(ClassTable {
            names: classes.iter().map(|c| c.name.clone()).collect(),
            hue_class,
            floors,
            min_sat_q8,
            min_value,
        })
    }

    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Class of a (white-balanced) pixel: index + 1, or 0 for none.
    #[inline(always)]
    pub fn classify(&self, r: u8, g: u8, b: u8) -> u8 {
        let (r, g, b) = (r as u32, g as u32, b as u32);
        let max = r.max(g).max(b);
        let chroma = max - r.min(g).min(b);
        // Most of the board is black or white: out before any division.
        if max < self.min_value || chroma * 256 < self.min_sat_q8 * max {
            return 0;
        }
        let hue = hue_of(r as f32, g as f32, b as f32, max as f32, chroma as f32);
        let bin = ((hue * (HUE_BINS as f64 / 360.0)) as usize).min(HUE_BINS - 1);
        let class = self.hue_class[bin];
        if class == 0 {
            return 0;
        }
        let (sat_q8, value) = self.floors[class as usize - 1];
        if max < value || chroma * 256 < sat_q8 * max {
            0
        } else {
            class
        }
    }
}

/// Whether `hue` lies in the band from `h0` counter-clockwise to `h1`.
pub(crate) fn hue_in(hue: f64, h0: f64, h1: f64) -> bool {
    if h0 <= h1 {
        hue >= h0 && hue < h1
    } else {
        hue >= h0 || hue < h1
    }
}

/// Per-channel gains that map the scene's white point to a fixed neutral level, as 8-bit
/// lookup tables (one multiply per channel per pixel becomes one load).
#[derive(Debug, Clone)]
pub struct WhiteBalanceGains {
    pub gains: [f64; 3],
    luts: [[u8; 256]; 3],
}

/// The level the white point is mapped to: below 255 so highlights keep some headroom.
const WHITE_LEVEL: f64 = 230.0;

impl WhiteBalanceGains {
    pub fn identity() -> Self {
        Self::from_gains([1.0; 3])
    }

    pub fn from_gains(gains: [f64; 3]) -> Self {
        let luts = gains.map(|g| std::array::from_fn(|v| (v as f64 * g).round().clamp(0.0, 255.0) as u8));
        WhiteBalanceGains { gains, luts }
    }

    #[inline(always)]
    pub fn apply(&self, r: u8, g: u8, b: u8) -> (u8, u8, u8) {
        (
            self.luts[0][r as usize],
            self.luts[1][g as usize],
            self.luts[2][b as usize],
        )
    }

    /// Estimate from a packed RGB frame.
    ///
    /// Board mode: a gray-world estimate first removes most of any colour cast, then the
    /// brightest near-neutral pixels under it (the white squares) give the white point. When
    /// too few such pixels exist the gray-world estimate stands. Samples every 4th pixel of
    /// every 4th row: plenty for a mean, a sixteenth of the cost.
    pub fn estimate(rgb: &[u8], width: usize, height: usize, mode: WhiteBalance) -> Self {
        if mode == WhiteBalance::Off || width == 0 || height == 0 {
            return Self::identity();
        }
        let samples: Vec<[u8; 3]> = (0..height)
            .step_by(4)
            .flat_map(|y| (0..width).step_by(4).map(move |x| (y * width + x) * 3))
            .map(|i| [rgb[i], rgb[i + 1], rgb[i + 2]])
            .collect();
        let mean = |px: &mut dyn Iterator<Item = &[u8; 3]>| {
            let (mut sum, mut n) = ([0.0f64; 3], 0usize);
            for p in px {
                for c in 0..3 {
                    sum[c] += p[c] as f64;
                }
                n += 1;
            }
            (n > 0).then(|| sum.map(|s| s / n as f64))
        };
        let Some(gray) = mean(&mut samples.iter()) else {
            return Self::identity();
        };
        let gray_gains = neutral_gains(gray, 128.0);
        if mode == WhiteBalance::GrayWorld {
            return Self::from_gains(gray_gains);
        }
        // Under the gray-world correction, keep near-neutral pixels, then the brightest tenth.
        let mut neutral: Vec<(f64, [u8; 3])> = samples
            .iter()
            .filter_map(|p| {
                let c = [0, 1, 2].map(|i| p[i] as f64 * gray_gains[i]);
                let (max, min) = (c[0].max(c[1]).max(c[2]), c[0].min(c[1]).min(c[2]));
                (max > 40.0 && max - min < 0.22 * max).then_some((c[0] + c[1] + c[2], *p))
            })
            .collect();
        let enough = samples.len() / 100 + 8;
        if neutral.len() < enough {
            return Self::from_gains(gray_gains);
        }
        neutral.sort_by(|a, b| b.0.total_cmp(&a.0));
        let top = &neutral[..neutral.len().div_ceil(10)];
        // A clipped white says only "at least 255": prefer the unclipped whites when they are
        // not a minority of the brightest.
        let unclipped: Vec<(f64, [u8; 3])> = top
            .iter()
            .copied()
            .filter(|(_, p)| p.iter().all(|&v| v < 250))
            .collect();
        let top = if 2 * unclipped.len() >= top.len() {
            &unclipped[..]
        } else {
            top
        };
        match mean(&mut top.iter().map(|(_, p)| p)) {
            Some(white) => Self::from_gains(neutral_gains(white, WHITE_LEVEL)),
            None => Self::from_gains(gray_gains),
        }
    }
}

/// Gains that map colour `c` to the gray `level` (bounded, so a black frame cannot explode).
fn neutral_gains(c: [f64; 3], level: f64) -> [f64; 3] {
    c.map(|v| (level / v.max(1.0)).clamp(0.1, 12.0))
}

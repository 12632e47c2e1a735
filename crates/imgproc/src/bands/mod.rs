//! Hue bands by label, compiled for a frame's single pass: HSV, each pixel's label (the band its
//! hue lies in, when it passes that band's saturation and value floors), which labels' regions
//! join, and the pass itself (`Bands::runs`), whose AVX2 lanes classify 16 pixels at once.
//!
//! HSV convention (MATLAB's `rgb2hsv`, hue in degrees): V = max(R, G, B) / 255,
//! S = (max − min) / max (0 for black), H ∈ [0°, 360°) with red at 0°, green at 120°, blue at 240°.
//!
//! ```
//! use hephaestus_imgproc::WhiteBalanceGains;
//! use hephaestus_imgproc::bands::{Band, Bands};
//! let band = |hue_deg| Band { hue_deg, min_saturation: 0.4, min_value: 0.2 };
//! // Label 1 wraps through red, label 2 is green.
//! let bands = Bands::new(&[band([340.0, 20.0]), band([90.0, 150.0])]).unwrap();
//! assert_eq!(bands.classify(200, 30, 40), 1);
//! assert_eq!(bands.classify(40, 180, 60), 2);
//! assert_eq!(bands.classify(90, 90, 90), 0); // gray: no band's
//! // A row of 20 pixels: 5 red, 10 gray, 5 green, as runs of one label.
//! let row: Vec<u8> = [[200, 30, 40]; 5].into_iter().chain([[90; 3]; 10]).chain([[40, 180, 60]; 5]).flatten().collect();
//! let runs = bands.runs(&row, 20, &WhiteBalanceGains::identity());
//! assert_eq!(runs.iter().map(|r| (r.x0, r.x1, r.class)).collect::<Vec<_>>(), [(0, 5, 1), (15, 20, 2)]);
//! ```

mod hue;
mod lanes;
mod pass;

use hue::hue_bin;
pub use hue::{hue_of, quotient, rgb_to_hsv};

use std::fmt;

use crate::white_balance::{WhiteBalanceGains, over_exposed_white};

/// Hue resolution of the table: 0.5° bins.
pub const HUE_BINS: usize = 720;

/// How far (degrees) beyond its band's edge the dark side of an object lit from one side may
/// drift in hue, where no other band lies ([`Bands::weakly`]). The shaded side is lit by the
/// room rather than the lamp, and it takes the room's colour (a dark green ball 150° lit is
/// 169–173° on its shaded rim, beyond a green band's 170°).
const SHADE_DEG: f64 = 30.0;

/// A band of hue (from–to, degrees, counter-clockwise: `[340, 20]` wraps through 0°) and the
/// floors a pixel must pass to take its label.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// From–to (degrees).
    pub hue_deg: [f64; 2],
    /// Least saturation (0–1).
    pub min_saturation: f64,
    /// Least value (0–1).
    pub min_value: f64,
}

/// Why bands cannot be compiled; `band` and `other` index the bands given.
#[derive(Debug, Clone, PartialEq)]
pub enum BandError {
    /// Labels are bytes, 0 for none: 1 to 254 bands.
    Count(usize),
    /// Hues must be distinct and in 0–360°.
    #[allow(missing_docs)]
    Hue { band: usize, hue_deg: [f64; 2] },
    /// A floor (`field`: `min_saturation` or `min_value`) outside 0–1.
    #[allow(missing_docs)]
    Floor {
        band: usize,
        field: &'static str,
        value: f64,
    },
    /// Two bands overlap (over `at`, degrees): a pixel would have two labels.
    #[allow(missing_docs)]
    Overlap { band: usize, other: usize, at: [f64; 2] },
}

impl fmt::Display for BandError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BandError::Count(n) => write!(f, "need 1 to 254 bands, got {n}"),
            BandError::Hue {
                band,
                hue_deg: [h0, h1],
            } => {
                write!(f, "band {band}: hues must be distinct, in 0–360°, got {h0}–{h1}")
            }
            BandError::Floor { band, field, value } => {
                write!(f, "band {band}: {field} must be in 0–1, got {value}")
            }
            BandError::Overlap { band, other, at } => {
                write!(
                    f,
                    "band {band} overlaps band {other} over {:.2}–{:.2}°",
                    at[0], at[1]
                )
            }
        }
    }
}

impl std::error::Error for BandError {}

/// Bands compiled for the per-pixel pass: a hue → label table and integer floors. Label `k + 1`
/// is band `k`'s; 0 is none.
#[derive(Debug, Clone)]
pub struct Bands {
    bands: Vec<[f64; 2]>,
    /// The label of each hue bin.
    pub(crate) hue_label: Box<[i32; HUE_BINS]>,
    /// The label of each hue bin for a ball's dark side ([`Bands::weakly`]): its own band's, and
    /// beyond a band's edges the nearest band's within [`SHADE_DEG`] where no other band lies.
    shade_label: Box<[i32; HUE_BINS]>,
    /// Per label: saturation floor ×256 and value floor in 0–255. Label 0 (and every unused
    /// one) has a value floor no pixel reaches.
    pub(crate) sat_floor: Box<[i32; 256]>,
    pub(crate) value_floor: Box<[i32; 256]>,
    /// The lowest floors over all bands, for the early exit on gray pixels.
    pub(crate) min_sat_q8: i32,
    pub(crate) min_value: i32,
    /// Per label, the labels whose regions join it (bit `b` of word `b / 64`): its own and
    /// those of the bands it shares an edge with.
    joins: Vec<[u64; 4]>,
}

impl Bands {
    /// Compile `bands`; they may not overlap, so every pixel has at most one label.
    pub fn new(bands: &[Band]) -> Result<Bands, BandError> {
        if bands.is_empty() || bands.len() > 254 {
            return Err(BandError::Count(bands.len()));
        }
        let mut hue_label = Box::new([0i32; HUE_BINS]);
        let (mut sat_floor, mut value_floor) = (Box::new([0i32; 256]), Box::new([256i32; 256]));
        for (i, c) in bands.iter().enumerate() {
            let [h0, h1] = c.hue_deg;
            if !(0.0..=360.0).contains(&h0) || !(0.0..=360.0).contains(&h1) || h0 == h1 {
                return Err(BandError::Hue {
                    band: i,
                    hue_deg: c.hue_deg,
                });
            }
            for (field, value) in [("min_saturation", c.min_saturation), ("min_value", c.min_value)] {
                if !(0.0..=1.0).contains(&value) {
                    return Err(BandError::Floor {
                        band: i,
                        field,
                        value,
                    });
                }
            }
            // Exact, on the bands as intervals: a sliver of overlap between the bins' hues is
            // an overlap all the same.
            if let Some((other, at)) = bands[..i]
                .iter()
                .enumerate()
                .find_map(|(k, o)| band_overlap(c.hue_deg, o.hue_deg).map(|at| (k, at)))
            {
                return Err(BandError::Overlap { band: i, other, at });
            }
            for (bin, label) in hue_label.iter_mut().enumerate() {
                let hue = (bin as f64 + 0.5) * 360.0 / HUE_BINS as f64;
                if hue_in(hue, h0, h1) {
                    *label = i as i32 + 1;
                }
            }
            sat_floor[i + 1] = (c.min_saturation * 256.0).round() as i32;
            value_floor[i + 1] = (c.min_value * 255.0).round() as i32;
        }
        let min_sat_q8 = sat_floor[1..=bands.len()].iter().copied().min().unwrap_or(0);
        let mut joins = vec![[0u64; 4]; bands.len() + 1];
        let touching = |a: f64, b: f64| (a - b).rem_euclid(360.0).min((b - a).rem_euclid(360.0)) <= 1.0;
        for (i, a) in bands.iter().enumerate() {
            for (j, b) in bands.iter().enumerate() {
                if i == j || touching(a.hue_deg[1], b.hue_deg[0]) || touching(b.hue_deg[1], a.hue_deg[0]) {
                    joins[i + 1][(j + 1) / 64] |= 1 << ((j + 1) % 64);
                }
            }
        }
        let min_value = value_floor[1..=bands.len()].iter().copied().min().unwrap_or(0);
        let reach = (SHADE_DEG * HUE_BINS as f64 / 360.0).round() as usize;
        let mut shade_label = hue_label.clone();
        for (bin, shade) in shade_label.iter_mut().enumerate() {
            if *shade == 0 {
                *shade = (1..=reach)
                    .flat_map(|d| {
                        [
                            hue_label[(bin + d) % HUE_BINS],
                            hue_label[(bin + HUE_BINS - d) % HUE_BINS],
                        ]
                    })
                    .find(|&c| c != 0)
                    .unwrap_or(0);
            }
        }
        Ok(Bands {
            bands: bands.iter().map(|b| b.hue_deg).collect(),
            hue_label,
            shade_label,
            sat_floor,
            value_floor,
            min_sat_q8,
            min_value,
            joins,
        })
    }

    /// Whether regions of labels `a` and `b` that touch are one region: the same label, or
    /// neighbouring bands (shading moves a ball's pixels into the next band, never two bands
    /// on; a yellow ball against a red bin stays apart from it).
    #[inline]
    pub fn joinable(&self, a: u8, b: u8) -> bool {
        self.joins
            .get(a as usize)
            .is_some_and(|w| w[b as usize / 64] >> (b % 64) & 1 == 1)
    }

    /// The label of a frame's pixel (`raw`, before white balance `wb`): [`Bands::classify`]
    /// of the balanced pixel, but 0 for an over-exposed white (`over_exposed_white`).
    #[inline(always)]
    pub fn classify_raw(&self, wb: &WhiteBalanceGains, raw: [u8; 3]) -> u8 {
        let (r, g, b) = wb.apply(raw[0], raw[1], raw[2]);
        self.classify_balanced(raw, (r, g, b))
    }

    /// [`Bands::classify_raw`] of a pixel whose balanced value `(r, g, b)` is at hand.
    #[inline(always)]
    pub fn classify_balanced(&self, raw: [u8; 3], (r, g, b): (u8, u8, u8)) -> u8 {
        match self.classify(r, g, b) {
            0 => 0,
            _ if over_exposed_white(raw) => 0,
            label => label,
        }
    }

    /// The label (0 for none) whose band holds hue `hue_deg`, by the table's bins.
    #[inline]
    pub fn hue_label(&self, hue_deg: f64) -> u8 {
        let bin = (hue_deg.rem_euclid(360.0) * HUE_BINS as f64 / 360.0) as usize;
        self.hue_label[bin.min(HUE_BINS - 1)] as u8
    }

    /// The saturation floor (0–1) of `label`.
    #[inline]
    pub fn saturation_floor(&self, label: u8) -> f64 {
        f64::from(self.sat_floor[label as usize]) / 256.0
    }

    /// The hue band (from–to, degrees) of band `index` (label `index + 1`).
    pub fn band(&self, index: usize) -> [f64; 2] {
        self.bands[index]
    }

    /// How many bands there are.
    pub fn len(&self) -> usize {
        self.bands.len()
    }

    /// Whether there are none (never, once compiled).
    pub fn is_empty(&self) -> bool {
        self.bands.is_empty()
    }

    /// Whether a (white-balanced) pixel is `label`'s by hue (or within [`SHADE_DEG`] beyond its
    /// band, where no other band lies) with half its floors: the dark side of an object lit
    /// from one side, which joins the object's region but starts none.
    #[inline]
    pub fn weakly(&self, label: u8, r: u8, g: u8, b: u8) -> bool {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        let max = r.max(g).max(b);
        let chroma = max - r.min(g).min(b);
        let c = label as usize;
        chroma > 0
            && self.shade_label[hue_bin(r, g, b, max, chroma)] == label as i32
            && 2 * max >= self.value_floor[c]
            && 2 * chroma * 256 >= self.sat_floor[c] * max
    }

    /// The label of a (white-balanced) pixel, 0 for none.
    #[inline(always)]
    pub fn classify(&self, r: u8, g: u8, b: u8) -> u8 {
        self.classify_binned(r, g, b).0
    }

    /// [`Bands::classify`], and the pixel's [`HUE_BINS`] bin when it has a label (0 when not).
    #[inline(always)]
    pub fn classify_binned(&self, r: u8, g: u8, b: u8) -> (u8, usize) {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        let max = r.max(g).max(b);
        let chroma = max - r.min(g).min(b);
        // Most of the board is black or white: out before the hue.
        if max < self.min_value || chroma * 256 < self.min_sat_q8 * max {
            return (0, 0);
        }
        let bin = hue_bin(r, g, b, max, chroma);
        let label = self.hue_label[bin] as usize;
        if max < self.value_floor[label] || chroma * 256 < self.sat_floor[label] * max {
            (0, 0)
        } else {
            (label as u8, bin)
        }
    }
}

/// A band `[from, to)` (degrees, wrapping through 0° when from > to) as at most two intervals
/// of `[0, 360)`.
fn band_intervals([h0, h1]: [f64; 2]) -> [[f64; 2]; 2] {
    if h0 <= h1 {
        [[h0, h1], [h1, h1]]
    } else {
        [[h0, 360.0], [0.0, h1]]
    }
}

/// Where two bands overlap (the first stretch, degrees), if they do: two half-open intervals
/// meet when each begins before the other ends; sharing an edge is no overlap.
pub fn band_overlap(a: [f64; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    band_intervals(a).into_iter().find_map(|[a0, a1]| {
        band_intervals(b).into_iter().find_map(|[b0, b1]| {
            let (from, to) = (a0.max(b0), a1.min(b1));
            (from < to).then_some([from, to])
        })
    })
}

/// Whether `hue` lies in the band from `h0` counter-clockwise to `h1` (`[from, to)`, wrapping
/// through 0° when from > to).
pub fn hue_in(hue: f64, h0: f64, h1: f64) -> bool {
    if h0 <= h1 {
        hue >= h0 && hue < h1
    } else {
        hue >= h0 || hue < h1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_overlap_by_their_intervals_not_by_sampled_hues() {
        // A tenth of a degree, between two bins' hues.
        assert_eq!(band_overlap([347.0, 17.0], [16.9, 37.5]), Some([16.9, 17.0]));
        assert_eq!(band_overlap([16.9, 37.5], [347.0, 17.0]), Some([16.9, 17.0]));
        // Sharing an edge is no overlap; neither is the wrap's seam.
        assert_eq!(band_overlap([347.0, 17.0], [17.0, 37.5]), None);
        assert_eq!(band_overlap([300.0, 347.0], [347.0, 17.0]), None);
        assert_eq!(band_overlap([350.0, 10.0], [355.0, 5.0]), Some([355.0, 360.0]));
        assert_eq!(band_overlap([10.0, 20.0], [20.0, 30.0]), None);
        assert_eq!(band_overlap([10.0, 20.0], [12.0, 13.0]), Some([12.0, 13.0]));
        let band = |hue_deg| Band {
            hue_deg,
            min_saturation: 0.3,
            min_value: 0.1,
        };
        assert_eq!(
            Bands::new(&[band([347.0, 17.0]), band([16.9, 37.5])]).err(),
            Some(BandError::Overlap {
                band: 1,
                other: 0,
                at: [16.9, 17.0]
            })
        );
        Bands::new(&[band([347.0, 17.0]), band([17.0, 37.5])]).unwrap();
    }
}

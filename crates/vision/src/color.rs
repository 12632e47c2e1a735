//! Colour: HSV, the per-pixel class table, and white balance from the scene.
//!
//! HSV convention (MATLAB's `rgb2hsv`, hue in degrees): V = max(R, G, B) / 255,
//! S = (max − min) / max (0 for black), H ∈ [0°, 360°) with red at 0°, green at 120°, blue at 240°.

use crate::VisionError;
use crate::ball_color::BallColor;
use crate::config::ColorClass;
use crate::white_balance::{WhiteBalanceGains, over_exposed_white};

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
pub(crate) fn hue_of<T: Into<f64>>(r: T, g: T, b: T, max: T, chroma: T) -> f64 {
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
    // h lies in (−1, 5]: only a negative one wraps (cheaper than `rem_euclid`'s fmod per pixel).
    let deg = h * 60.0;
    if deg < 0.0 { deg + 360.0 } else { deg }
}

/// Hue resolution of the class table: 0.5° bins.
pub(crate) const HUE_BINS: usize = 720;

/// How far (degrees) beyond its band's edge a ball's dark side may drift in hue, where no other
/// band lies. The shaded side is lit by the room rather than the lamp, and it takes the room's
/// colour: the cork bench's small dark green ball is 150° lit and 169–173° on its shaded rim,
/// beyond green's 170°. Its neighbours' bands bound red, orange and yellow; only green's upper
/// edge (towards cyan) and a non-target's lower edge have free hue beside them.
const SHADE_DEG: f64 = 30.0;

/// Colour classes compiled for the per-pixel pass: a hue → class table and integer floors.
#[derive(Debug, Clone)]
pub struct ClassTable {
    names: Vec<BallColor>,
    /// Per class index, whether it is a ball to sort, and its hue band.
    targets: Vec<bool>,
    bands: Vec<[f64; 2]>,
    /// Class index + 1 for each hue bin, 0 for none.
    pub(crate) hue_class: Box<[i32; HUE_BINS]>,
    /// The class of each hue bin for a ball's dark side ([`ClassTable::weakly`]): its own
    /// band's, and beyond a band's edges the nearest band's within [`SHADE_DEG`] where no other
    /// band lies.
    shade_class: Box<[i32; HUE_BINS]>,
    /// Per class label: saturation floor ×256 and value floor in 0–255. Label 0 (and every
    /// unused one) has a value floor no pixel reaches.
    pub(crate) sat_floor: Box<[i32; 256]>,
    pub(crate) value_floor: Box<[i32; 256]>,
    /// The lowest floors over all classes, for the early exit on gray pixels.
    pub(crate) min_sat_q8: i32,
    pub(crate) min_value: i32,
    /// Per class label, the labels whose regions join it (bit `b` of word `b / 64`): its own and
    /// those of the bands it shares an edge with.
    joins: Vec<[u64; 4]>,
}

impl ClassTable {
    /// Compile classes; hue bands may not overlap, so every pixel has at most one class.
    pub fn new(classes: &[ColorClass]) -> Result<ClassTable, VisionError> {
        if classes.is_empty() || classes.len() > 254 {
            return Err(VisionError::config(
                "vision.classes",
                format!("need 1 to 254 classes, got {}", classes.len()),
            ));
        }
        let mut hue_class = Box::new([0i32; HUE_BINS]);
        let (mut sat_floor, mut value_floor) = (Box::new([0i32; 256]), Box::new([256i32; 256]));
        for (i, c) in classes.iter().enumerate() {
            let key = |k: &str| format!("vision.classes[{i}].{k}");
            if c.name.trim().is_empty() {
                return Err(VisionError::config(key("name"), "must name a colour"));
            }
            if classes[..i].iter().any(|o| o.name == c.name) {
                return Err(VisionError::config(
                    key("name"),
                    format!("`{}` is named twice", c.name),
                ));
            }
            let [h0, h1] = c.hue_deg;
            if !(0.0..=360.0).contains(&h0) || !(0.0..=360.0).contains(&h1) || h0 == h1 {
                return Err(VisionError::config(
                    key("hue_deg"),
                    format!("hues must be distinct, in 0–360°, got {h0}–{h1}"),
                ));
            }
            for (k, v) in [("min_saturation", c.min_saturation), ("min_value", c.min_value)] {
                if !(0.0..=1.0).contains(&v) {
                    return Err(VisionError::config(key(k), format!("must be in 0–1, got {v}")));
                }
            }
            // Exact, on the bands as intervals: a sliver of overlap between the bins' hues is
            // an overlap all the same.
            if let Some((other, at)) = classes[..i]
                .iter()
                .find_map(|o| band_overlap(c.hue_deg, o.hue_deg).map(|at| (&o.name, at)))
            {
                return Err(VisionError::config(
                    key("hue_deg"),
                    format!(
                        "the hue band of `{}` overlaps `{other}` over {:.2}–{:.2}°",
                        c.name, at[0], at[1]
                    ),
                ));
            }
            for (bin, class) in hue_class.iter_mut().enumerate() {
                let hue = (bin as f64 + 0.5) * 360.0 / HUE_BINS as f64;
                if hue_in(hue, h0, h1) {
                    *class = i as i32 + 1;
                }
            }
            sat_floor[i + 1] = (c.min_saturation * 256.0).round() as i32;
            value_floor[i + 1] = (c.min_value * 255.0).round() as i32;
        }
        let min_sat_q8 = sat_floor[1..=classes.len()].iter().copied().min().unwrap_or(0);
        let mut joins = vec![[0u64; 4]; classes.len() + 1];
        let touching = |a: f64, b: f64| (a - b).rem_euclid(360.0).min((b - a).rem_euclid(360.0)) <= 1.0;
        for (i, a) in classes.iter().enumerate() {
            for (j, b) in classes.iter().enumerate() {
                if i == j || touching(a.hue_deg[1], b.hue_deg[0]) || touching(b.hue_deg[1], a.hue_deg[0]) {
                    joins[i + 1][(j + 1) / 64] |= 1 << ((j + 1) % 64);
                }
            }
        }
        let min_value = value_floor[1..=classes.len()].iter().copied().min().unwrap_or(0);
        let reach = (SHADE_DEG * HUE_BINS as f64 / 360.0).round() as usize;
        let mut shade_class = hue_class.clone();
        for (bin, shade) in shade_class.iter_mut().enumerate() {
            if *shade == 0 {
                *shade = (1..=reach)
                    .flat_map(|d| {
                        [
                            hue_class[(bin + d) % HUE_BINS],
                            hue_class[(bin + HUE_BINS - d) % HUE_BINS],
                        ]
                    })
                    .find(|&c| c != 0)
                    .unwrap_or(0);
            }
        }
        Ok(ClassTable {
            shade_class,
            names: classes.iter().map(|c| c.name.clone()).collect(),
            targets: classes.iter().map(|c| c.target).collect(),
            bands: classes.iter().map(|c| c.hue_deg).collect(),
            hue_class,
            sat_floor,
            value_floor,
            min_sat_q8,
            min_value,
            joins,
        })
    }

    /// Whether regions of class labels `a` and `b` that touch are one region: the same class, or
    /// neighbouring bands (shading moves a ball's pixels into the next band, never two bands
    /// on; a yellow ball against a red bin stays apart from it).
    #[inline]
    pub fn joinable(&self, a: u8, b: u8) -> bool {
        self.joins
            .get(a as usize)
            .is_some_and(|w| w[b as usize / 64] >> (b % 64) & 1 == 1)
    }

    /// The class of a frame's pixel (`raw`, before white balance `wb`): [`ClassTable::classify`]
    /// of the balanced pixel, but 0 for an over-exposed white (`over_exposed_white`).
    #[inline(always)]
    pub fn classify_raw(&self, wb: &WhiteBalanceGains, raw: [u8; 3]) -> u8 {
        let (r, g, b) = wb.apply(raw[0], raw[1], raw[2]);
        self.classify_balanced(raw, (r, g, b))
    }

    /// [`ClassTable::classify_raw`] of a pixel whose balanced value `(r, g, b)` is at hand.
    #[inline(always)]
    pub(crate) fn classify_balanced(&self, raw: [u8; 3], (r, g, b): (u8, u8, u8)) -> u8 {
        match self.classify(r, g, b) {
            0 => 0,
            _ if over_exposed_white(raw) => 0,
            class => class,
        }
    }

    /// The class label (index + 1, 0 for none) whose band holds hue `hue_deg`, by the table's bins.
    pub(crate) fn hue_label(&self, hue_deg: f64) -> i32 {
        let bin = (hue_deg.rem_euclid(360.0) * HUE_BINS as f64 / 360.0) as usize;
        self.hue_class[bin.min(HUE_BINS - 1)]
    }

    /// The saturation floor (0–1) of class label `class` (index + 1).
    pub fn saturation_floor(&self, class: u8) -> f64 {
        f64::from(self.sat_floor[class as usize]) / 256.0
    }

    /// Whether class index `class` is a ball to sort (not one recognised to be rejected).
    pub fn is_target(&self, class: usize) -> bool {
        self.targets.get(class).copied().unwrap_or(false)
    }

    /// The hue band (from–to, degrees) of class index `class`.
    pub fn band(&self, class: usize) -> [f64; 2] {
        self.bands[class]
    }

    /// The classes' colours, in class order.
    pub fn names(&self) -> &[BallColor] {
        &self.names
    }

    /// Whether a (white-balanced) pixel is class label `class`'s by hue (or within [`SHADE_DEG`]
    /// beyond its band, where no other band lies) with half its floors: the dark side of a ball
    /// lit from one side, which joins the ball's region but starts none.
    pub(crate) fn weakly(&self, class: u8, r: u8, g: u8, b: u8) -> bool {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        let max = r.max(g).max(b);
        let chroma = max - r.min(g).min(b);
        let c = class as usize;
        chroma > 0
            && self.shade_class[hue_bin(r, g, b, max, chroma)] == class as i32
            && 2 * max >= self.value_floor[c]
            && 2 * chroma * 256 >= self.sat_floor[c] * max
    }

    /// Class of a (white-balanced) pixel: index + 1, or 0 for none.
    #[inline(always)]
    pub fn classify(&self, r: u8, g: u8, b: u8) -> u8 {
        self.classify_binned(r, g, b).0
    }

    /// [`ClassTable::classify`], and the pixel's [`HUE_BINS`] bin when it has a class (0 when not).
    #[inline(always)]
    pub(crate) fn classify_binned(&self, r: u8, g: u8, b: u8) -> (u8, usize) {
        let (r, g, b) = (r as i32, g as i32, b as i32);
        let max = r.max(g).max(b);
        let chroma = max - r.min(g).min(b);
        // Most of the board is black or white: out before the hue.
        if max < self.min_value || chroma * 256 < self.min_sat_q8 * max {
            return (0, 0);
        }
        let bin = hue_bin(r, g, b, max, chroma);
        let class = self.hue_class[bin] as usize;
        if max < self.value_floor[class] || chroma * 256 < self.sat_floor[class] * max {
            (0, 0)
        } else {
            (class as u8, bin)
        }
    }
}

/// The [`HUE_BINS`] bin of a pixel's hue: exactly `⌊120·h⌋` for its sextant position `h`, by one
/// integer numerator times the chroma's reciprocal from [`RECIPROCALS`]. Exact, so the scalar
/// pass and the lanes (which compare with each edge's threshold, see `Lanes`) agree on every pixel.
/// Gray (chroma 0) is bin 0.
#[inline(always)]
fn hue_bin(r: i32, g: i32, b: i32, max: i32, chroma: i32) -> usize {
    let (num, sextant) = if max == r {
        (g - b, if g < b { 720 } else { 0 })
    } else if max == g {
        (b - r, 240)
    } else {
        (r - g, 480)
    };
    // 0 ≤ numerator ≤ 720 · 255.
    let numerator = (120 * num + sextant * chroma) as u32;
    (quotient(numerator, chroma as u8) as usize).min(HUE_BINS - 1)
}

/// `⌊a / c⌋` for `a · c < 2³¹` by [`RECIPROCALS`], without a division (0 for `c` = 0): the
/// classifying and the table's per-pixel work divides by a channel's value or chroma.
#[inline(always)]
pub(crate) fn quotient(a: u32, c: u8) -> u32 {
    ((u64::from(a) * u64::from(RECIPROCALS[c as usize])) >> 31) as u32
}

/// `⌈2³¹ / c⌉` for each chroma `c` (0 for 0): `⌊a · ⌈2³¹/c⌉ / 2³¹⌋ = ⌊a / c⌋` exactly whenever
/// `a · c < 2³¹`, far beyond any hue numerator (the excess `a·(⌈2³¹/c⌉·c − 2³¹)/(c·2³¹)` stays
/// under `1/c`, the least distance of `a/c` below the next integer).
const RECIPROCALS: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut c = 1;
    while c < 256 {
        t[c] = (1u32 << 31).div_ceil(c as u32);
        c += 1;
    }
    t
};

/// A conservative, vectorisable test over 16 pixels at a time: false only when no pixel of the
/// block can belong to any class, so the exact per-pixel test runs only on the few blocks with
/// saturated, bright pixels. Fixed-point gains (rounded up) and one level of slack on value and
/// two on chroma cover the rounding of the exact 8-bit white-balance tables.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BlockPrefilter {
    /// Gains in Q9, rounded up (gains are at most 12, so they fit an i16).
    gain_q9: [i16; 3],
    value_floor: i16,
    sat_q6: i16,
}

impl BlockPrefilter {
    pub const PIXELS: usize = 16;

    pub fn new(table: &ClassTable, wb: &WhiteBalanceGains) -> Self {
        BlockPrefilter {
            gain_q9: wb.gains.map(|g| (g * 512.0).ceil().min(i16::MAX as f64) as i16),
            value_floor: table.min_value as i16,
            // q8 → q6, rounded down.
            sat_q6: (table.min_sat_q8 / 4) as i16,
        }
    }

    /// `block` holds up to [`Self::PIXELS`] packed RGB pixels; a short tail block is always
    /// passed to the exact test.
    #[inline(always)]
    pub fn any(&self, block: &[u8]) -> bool {
        let Ok(block) = <&[u8; 48]>::try_from(block) else {
            return true;
        };
        // Deinterleave, then 16-bit signed lanes throughout (SSE2 has signed min/max and the
        // high-half multiply): v·g = ((v << 7) · g_q9) >> 16.
        let (mut r, mut g, mut b) = ([0i16; 16], [0i16; 16], [0i16; 16]);
        for i in 0..16 {
            r[i] = (block[3 * i] as i16) << 7;
            g[i] = (block[3 * i + 1] as i16) << 7;
            b[i] = (block[3 * i + 2] as i16) << 7;
        }
        let scale = |v: i16, gain: i16| (((v as i32 * gain as i32) >> 16) as i16).min(255);
        let mut hit = 0i16;
        for i in 0..16 {
            let (r, g, b) = (
                scale(r[i], self.gain_q9[0]),
                scale(g[i], self.gain_q9[1]),
                scale(b[i], self.gain_q9[2]),
            );
            let max = r.max(g).max(b);
            let chroma = max - r.min(g).min(b);
            let bright = (max + 1 >= self.value_floor) as i16;
            let saturated = ((chroma + 2) * 64 >= self.sat_q6 * (max - 1)) as i16;
            hit |= bright & saturated;
        }
        hit != 0
    }
}

/// Whether `hue` lies in the band from `h0` counter-clockwise to `h1`.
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
pub(crate) fn band_overlap(a: [f64; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    band_intervals(a).into_iter().find_map(|[a0, a1]| {
        band_intervals(b).into_iter().find_map(|[b0, b1]| {
            let (from, to) = (a0.max(b0), a1.min(b1));
            (from < to).then_some([from, to])
        })
    })
}

pub(crate) fn hue_in(hue: f64, h0: f64, h1: f64) -> bool {
    if h0 <= h1 {
        hue >= h0 && hue < h1
    } else {
        hue >= h0 || hue < h1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `⌊120·h⌋` by integer division alone: the reference for the bin.
    fn exact_bin(r: i32, g: i32, b: i32) -> usize {
        let max = r.max(g).max(b);
        let c = max - r.min(g).min(b);
        if c == 0 {
            return 0;
        }
        let (num, sextant) = if max == r {
            (g - b, 0)
        } else if max == g {
            (b - r, 2)
        } else {
            (r - g, 4)
        };
        (120 * (num + sextant * c)).div_euclid(c).rem_euclid(720) as usize
    }

    #[test]
    fn hue_bins_are_exact() {
        for r in (0..=255).step_by(5) {
            for g in (0..=255).step_by(3) {
                for b in 0..=255 {
                    let max = r.max(g).max(b);
                    let chroma = max - r.min(g).min(b);
                    assert_eq!(hue_bin(r, g, b, max, chroma), exact_bin(r, g, b), "{r} {g} {b}");
                }
            }
        }
        // Where a hue in floating degrees lands a bin low: 2 + 1/20 sextants is bin 246 exactly.
        assert_eq!(hue_bin(0, 20, 1, 20, 20), 246);
        assert_eq!(hue_bin(255, 0, 255, 255, 255), 600);
    }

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
        assert!(
            err.to_string().contains("overlaps `red` over 16.90–17.00°"),
            "{err}"
        );
        ClassTable::new(&[class("red", [347.0, 17.0]), class("orange", [17.0, 37.5])]).unwrap();
    }
}

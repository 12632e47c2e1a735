//! A pixel's hue: in degrees (HSV), and as the table's bin, exactly, without a division.

use super::HUE_BINS;

/// HSV of an 8-bit RGB pixel: (hue degrees, saturation 0–1, value 0–1).
///
/// ```
/// let (h, s, v) = hephaestus_imgproc::bands::rgb_to_hsv([255, 128, 0]);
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
pub fn hue_of<T: Into<f64>>(r: T, g: T, b: T, max: T, chroma: T) -> f64 {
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

/// The [`HUE_BINS`] bin of a pixel's hue: exactly `⌊120·h⌋` for its sextant position `h`, by one
/// integer numerator times the chroma's reciprocal from [`RECIPROCALS`]. Exact, so the scalar
/// pass and the lanes (which compare with each edge's threshold, see `Lanes`) agree on every pixel.
/// Gray (chroma 0) is bin 0.
#[inline(always)]
pub(super) fn hue_bin(r: i32, g: i32, b: i32, max: i32, chroma: i32) -> usize {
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
pub fn quotient(a: u32, c: u8) -> u32 {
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
}

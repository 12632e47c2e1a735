//! White balance: the scene's white point (the board's white squares, or gray world) taken to a
//! fixed neutral level by per-channel gains, applied as lookup tables; and what a clipped
//! channel says.

use serde::{Deserialize, Serialize};

/// Where the white point that normalises colour comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WhiteBalance {
    /// The brightest near-neutral pixels (the board's white squares), gray world as fallback.
    Board,
    /// The mean of the whole frame is taken as gray.
    GrayWorld,
    /// Use the frame as it is.
    Off,
}

/// Per-channel gains that map the scene's white point to a fixed neutral level, as 8-bit
/// lookup tables (one multiply per channel per pixel becomes one load).
#[derive(Debug, Clone)]
pub struct WhiteBalanceGains {
    /// Per-channel gains (R, G, B).
    pub gains: [f64; 3],
    /// The gains as 8-bit tables, one per channel.
    pub luts: [[u8; 256]; 3],
}

/// The level the white point is mapped to: below 255 so highlights keep some headroom.
const WHITE_LEVEL: f64 = 230.0;

/// A raw channel at or above this is clipped: it says "at least this bright", not how bright.
pub const CLIPPED: u8 = 250;

/// A raw pixel clipped in two channels whose third is above half scale: an over-exposed white,
/// whose balanced colour would be only the gains' (a clipped yellow ball keeps a low blue).
#[inline(always)]
pub fn over_exposed_white(raw: [u8; 3]) -> bool {
    raw.iter().filter(|&&v| v >= CLIPPED).count() >= 2 && raw.iter().all(|&v| v >= 128)
}

/// One channel balanced: `⌊v·gain + ½⌋` in `f32`, at most 255. In `f32` so that the detector's
/// lanes, which compute it eight at a time, give the tables' values exactly.
#[inline(always)]
pub fn balance(v: u8, gain: f32) -> u8 {
    (f32::from(v) * gain + 0.5).min(255.0) as u8
}

impl WhiteBalanceGains {
    /// Gains of one: the frame as it is.
    pub fn identity() -> Self {
        Self::from_gains([1.0; 3])
    }

    /// These gains.
    pub fn from_gains(gains: [f64; 3]) -> Self {
        let luts = gains.map(|g| std::array::from_fn(|v| balance(v as u8, g as f32)));
        WhiteBalanceGains { gains, luts }
    }

    /// The gains as the tables apply them.
    pub fn gains32(&self) -> [f32; 3] {
        self.gains.map(|g| g as f32)
    }

    /// A pixel with the gains applied (clipped at 255).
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
    /// Board mode: the board's white squares are the brightest large surface in the scene,
    /// under any light. The white point is the per-channel median of the brightest 5 % of the
    /// samples (the median shrugs off a bright ball or a highlight among them), unclipped
    /// samples preferred. A frame too dark to have a white gets the gray-world estimate. A
    /// sparse grid of at most ~4 000 samples is plenty and costs a small fraction of the frame
    /// pass; the brightest share and the medians come from histograms, not sorts.
    pub fn estimate(rgb: &[u8], width: usize, height: usize, mode: WhiteBalance) -> Self {
        if mode == WhiteBalance::Off || width == 0 || height == 0 {
            return Self::identity();
        }
        let step = (((width * height) as f64 / 4096.0).sqrt().ceil() as usize).max(2);
        let samples = || {
            (step / 2..height)
                .step_by(step)
                .flat_map(move |y| (step / 2..width).step_by(step).map(move |x| (y * width + x) * 3))
                .map(|i| [rgb[i], rgb[i + 1], rgb[i + 2]])
        };
        let (mut sum, mut n) = ([0.0f64; 3], 0usize);
        let mut brightness = [0u32; 766];
        for p in samples() {
            for c in 0..3 {
                sum[c] += p[c] as f64;
            }
            brightness[p.iter().map(|&v| v as usize).sum::<usize>()] += 1;
            n += 1;
        }
        if n == 0 {
            return Self::identity();
        }
        let gray_gains = neutral_gains(sum.map(|s| s / n as f64), 128.0);
        if mode == WhiteBalance::GrayWorld {
            return Self::from_gains(gray_gains);
        }
        // Brightness threshold of the top 5 %.
        let want = n.div_ceil(20);
        let (mut threshold, mut above) = (765usize, 0usize);
        while threshold > 0 && above + (brightness[threshold] as usize) < want {
            above += brightness[threshold] as usize;
            threshold -= 1;
        }
        // Per-channel histograms of the brightest, unclipped and all.
        let (mut unclipped, mut all) = ([[0u32; 256]; 3], [[0u32; 256]; 3]);
        let (mut n_unclipped, mut n_all) = (0usize, 0usize);
        for p in samples() {
            if p.iter().map(|&v| v as usize).sum::<usize>() < threshold {
                continue;
            }
            let clipped = p.iter().any(|&v| v >= CLIPPED);
            for c in 0..3 {
                all[c][p[c] as usize] += 1;
                if !clipped {
                    unclipped[c][p[c] as usize] += 1;
                }
            }
            n_all += 1;
            n_unclipped += usize::from(!clipped);
        }
        // A clipped white says only "at least 255": prefer the unclipped whites when they are
        // not a minority of the brightest.
        let (hist, count) = if 2 * n_unclipped >= n_all {
            (&unclipped, n_unclipped)
        } else {
            (&all, n_all)
        };
        let median = |h: &[u32; 256]| {
            let mut acc = 0usize;
            h.iter()
                .position(|&k| {
                    acc += k as usize;
                    2 * acc >= count
                })
                .unwrap_or(255) as f64
        };
        let white = [median(&hist[0]), median(&hist[1]), median(&hist[2])];
        if count < 8 || white.iter().cloned().fold(f64::MAX, f64::min) < 25.0 {
            return Self::from_gains(gray_gains);
        }
        if 2 * n_unclipped < n_all
            && white.iter().any(|&v| v < CLIPPED as f64)
            && let Some(cast) = gray_cast(samples())
            && agrees_with_whites(cast, white)
        {
            // The whites clip in some channels but not all (an over-exposed frame under a
            // cast): they still say how bright, but the colour of the light comes from the
            // unclipped grays (the dark squares). Whites clipped in every channel show no cast
            // at all, and the print's dark ink need not be neutral: those frames keep them.
            let scale = (0..3).map(|c| white[c] / cast[c]).fold(0.0, f64::max);
            return Self::from_gains(neutral_gains(cast.map(|v| v * scale), WHITE_LEVEL));
        }
        Self::from_gains(neutral_gains(white, WHITE_LEVEL))
    }
}

/// The light's colour from the dark samples that are gray under its cast (chroma under 0.55 of
/// the value: a strong cast tints the dark squares to about 0.45, the balls are above 0.6), not
/// black, and below [`DARK_GRAY`]: the board's dark squares, printed neutral. A table is not
/// among them however gray it looks under the cast (cork and light wood have a chroma of 0.42–0.5,
/// and cover more of the frame than the squares: the darkest quarter of all grays reached into a
/// wood table and read its colour as the light's). `None` when there are too few to tell.
fn gray_cast(samples: impl Iterator<Item = [u8; 3]>) -> Option<[f64; 3]> {
    let (mut sum, mut n) = ([0.0f64; 3], 0usize);
    for p in samples {
        let (max, min) = (p[0].max(p[1]).max(p[2]), p[0].min(p[1]).min(p[2]));
        if (20..DARK_GRAY).contains(&max) && 20 * (max - min) as u32 <= 11 * max as u32 {
            for c in 0..3 {
                sum[c] += p[c] as f64;
            }
            n += 1;
        }
    }
    (n >= 16).then(|| sum.map(|s| s / n as f64))
}

/// Whether the light's colour read from the grays (`cast`) is the whites' in their unclipped
/// channels: with two of them, the ratio of the one to the other within [`CAST_AGREES`] of the
/// whites'. Where the grays are no board's dark squares (a dim cork table in the shade passes for
/// gray under a cast) they say another colour, and the whites, one channel clipped, are nearer
/// the light than they are. With one channel unclipped, nothing tells: the grays are taken.
fn agrees_with_whites(cast: [f64; 3], white: [f64; 3]) -> bool {
    let open: Vec<usize> = (0..3).filter(|&c| white[c] < f64::from(CLIPPED)).collect();
    open.iter().all(|&a| {
        open.iter().all(|&b| {
            let ratio = (white[a] / white[b]) / (cast[a] / cast[b]);
            (1.0 / CAST_AGREES..=CAST_AGREES).contains(&ratio)
        })
    })
}

/// Two readings of the light's colour agree when their channels' ratios are within this factor.
const CAST_AGREES: f64 = 1.1;

/// The brightest a dark square gets in a frame whose whites clip: its ink reflects an eighth of
/// what the paper does, twice the light that clips the paper puts it below 0.3 of full scale,
/// and the palest table (light wood under the same light) is twice that.
const DARK_GRAY: u8 = 76;

/// Gains that map colour `c` to the gray `level` (bounded, so a black frame cannot explode).
fn neutral_gains(c: [f64; 3], level: f64) -> [f64; 3] {
    c.map(|v| (level / v.max(1.0)).clamp(0.1, 12.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gains estimated from a 100 × 100 frame whose pixels repeat every 20: `whites` (4 of
    /// them), `darks` (`n_dark`) and the table (the rest).
    fn gains_of(whites: [u8; 3], darks: [u8; 3], n_dark: usize, table: [u8; 3]) -> [f64; 3] {
        let rgb: Vec<u8> = (0..100 * 100)
            .flat_map(|k| match k % 20 {
                0..=3 => whites,
                k if k < 4 + n_dark => darks,
                _ => table,
            })
            .collect();
        WhiteBalanceGains::estimate(&rgb, 100, 100, WhiteBalance::Board).gains
    }

    /// Whites clipped in two channels under a cold cast, dark squares that show it, and a light
    /// wood table over most of the frame (chroma 0.45: gray enough to pass under a cast). The
    /// light's colour is the squares', not the table's: red is raised, not cut.
    #[test]
    fn a_wood_table_is_not_taken_for_the_dark_squares_cast() {
        let g = gains_of([255, 252, 246], [30, 36, 44], 3, [206, 156, 113]);
        // The squares' cast: blue 44, red 30.
        assert!((g[0] / g[2] - 44.0 / 30.0).abs() < 0.05, "{g:?}");
    }

    /// Whites clipped in blue alone under a cold cast, and a dim cork table in the shade over
    /// most of the frame, dark and gray enough under the cast to pass for the board's squares:
    /// the grays' colour (the cork's orange) is not the whites' in red and green, so the whites
    /// set the gains, blue's from its clipped level. (Taken from the grays, the gains were
    /// 0.55, 0.72, 0.90 where the whites say 1.19, 1.0, 0.90.)
    #[test]
    fn grays_that_are_not_the_whites_colour_do_not_set_the_light() {
        let g = gains_of([193, 230, 255], [26, 31, 37], 2, [70, 52, 40]);
        let whites = [193.0, 230.0, 255.0].map(|v| WHITE_LEVEL / v);
        assert!(
            g.iter().zip(whites).all(|(g, w)| (g - w).abs() < 0.01),
            "{g:?} vs {whites:?}"
        );
    }
}

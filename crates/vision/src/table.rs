//! Balls on a table of their own hue (cork, light wood): the table and the balls on it are one
//! region of a ball's colour, too large or of no ball's shape; the balls are its more saturated
//! pixels.

use crate::color::quotient;
use crate::detect::Detector;
use crate::detections::RejectReason;
use crate::distance::opened;
use crate::join::Piece;
use crate::judge::Pass;
use crate::region_color::Frame;
use crate::regions::{Component, Mask, components, holes, runs_where};
use crate::shape::{pixels_of, within};
use crate::split::{outline_circle, split};
use crate::verdict::{Part, Verdict};

impl Detector {
    /// A region too large for a ball, or of no ball's shape, is most often the table (cork, light
    /// wood) in a ball's hue band, with balls on it: they are the more saturated pixels of it.
    /// The region's saturations split in two at Otsu's threshold; when the upper part is well
    /// above the class's floor and not nearly all of the region, its pieces are judged as
    /// regions of their own (once: a piece is not lifted again). The pieces to judge (and those
    /// kept to be joined), or `why` given back when the region is no such table.
    pub(crate) fn lift(&self, frame: &Frame, c: &Component, why: &RejectReason) -> Verdict {
        const BINS: usize = 64;
        // The saturations' histogram and the summed colour of each bin, from every
        // `SAMPLE`-th pixel (integers: a table is hundreds of thousands of pixels, and most
        // tables hold no ball: the decision costs a quarter of a pass).
        let mut hist = [0u64; BINS];
        let mut colour = [[0u64; 3]; BINS];
        // Every `SAMPLE`-th pixel of the region in order: `offset` pixels lie in the runs before
        // this one.
        let mut offset = 0;
        for r in &c.runs {
            let first = (SAMPLE - offset % SAMPLE) % SAMPLE;
            for p in frame.run_pixels(*r).skip(first).step_by(SAMPLE) {
                let rgb = frame.balance(p);
                let k = saturation_bin(rgb, BINS);
                hist[k] += 1;
                for (sum, v) in colour[k].iter_mut().zip(rgb) {
                    *sum += u64::from(v);
                }
            }
            offset += (r.x1 - r.x0) as usize;
        }
        let Some(t) = otsu(&hist) else {
            return Verdict::Rejected(why.clone());
        };
        let (below, above): (u64, u64) = (hist[..t].iter().sum(), hist[t..].iter().sum());
        let mean = |range: std::ops::Range<usize>, n: u64| {
            range.clone().map(|k| k as f64 * hist[k] as f64).sum::<f64>() / n.max(1) as f64 / BINS as f64
        };
        let (low, high) = (mean(0..t, below), mean(t..BINS, above));
        let floor = self.table.saturation_floor(c.class);
        // Two populations, the upper well above the floor, apart from the lower (a bin's faces,
        // one saturation with noise, are one population) and not nearly the whole region (a
        // ball beside a strip of table is most of such a region; what is lifted must keep to a
        // circle, which a bin's lit face does not).
        if (t as f64 / BINS as f64) < floor + 0.1 || above * 4 > 3 * (below + above) || high - low < 0.15 {
            return Verdict::Rejected(why.clone());
        }
        let table = Colour::of_sums(
            colour[..t]
                .iter()
                .fold([0; 3], |acc, c| std::array::from_fn(|i| acc[i] + c[i])),
            below,
        );
        // The lifted pixels, every one, as runs.
        let runs = runs_where(&c.runs, |r| {
            frame.run_pixels(r).map(|p| saturated(frame.balance(p), t, BINS))
        });
        let noise = frame.filter.noise_area_px.max(1);
        let r_min = frame.filter.radius_px[0];
        let mut lifted = Vec::new();
        let parts = components(&runs, noise, |a, b| self.table.joinable(a, b)).0;
        // A part that cannot hold the smallest ball (too small for its box, too thin) holds
        // no ball after opening either: the table's grain and fringes, most of its parts.
        let hopeless = |p: &Component| {
            matches!(
                self.cheap_rejection(frame.filter, p, Pass::Lifted),
                Some(RejectReason::TooSmall { .. } | RejectReason::TooThin { .. })
            )
        };
        for part in parts {
            if hopeless(&part) {
                // Perhaps a ball's piece, a cable lying across the ball.
                if Piece::may_be(&part, None, frame.filter.radius_px) {
                    lifted.push(Part::Keep(part));
                }
                continue;
            }
            // Opened by half the smallest ball's radius, its holes filled first (a highlight,
            // the neighbouring band's pixels: opened around, they would eat the ball from
            // inside): the table's most saturated pixels (a shadow's rim under the ball, the
            // edge of a cable or a laptop) cling to it in strips thinner than any ball.
            let mut mask = Mask::of(&part);
            mask.fill(&holes(&part.runs));
            let core = opened(&mask, OPENING * r_min).runs(part.class);
            for piece in components(&core, noise, |a, b| a == b).0 {
                let own = Colour::of(frame, pixels_of(&piece.runs));
                if own.is_shadow_of(&table) {
                    continue;
                }
                if keeps_to_circles(&piece, frame.filter.radius_px, LIFTED_ON_CIRCLE) {
                    lifted.push(Part::Judge(piece, Pass::Lifted));
                    continue;
                }
                // The fringe is as wide as the camera's resolution makes it, the first opening
                // as the smallest ball: a piece of a ball's size that did not come out round is
                // opened again by a share of its own size.
                let r = (piece.moments.n / std::f64::consts::PI).sqrt();
                if REOPENING * r <= OPENING * r_min || r > frame.filter.radius_px[1] {
                    continue;
                }
                let core = opened(&Mask::of(&piece), REOPENING * r).runs(piece.class);
                for again in components(&core, noise, |a, b| a == b).0 {
                    if keeps_to_circles(&again, frame.filter.radius_px, LIFTED_ON_CIRCLE) {
                        lifted.push(Part::Judge(again, Pass::Lifted));
                    }
                }
            }
        }
        Verdict::Pieces(lifted)
    }
}

/// The table's saturations are read from every this many of its pixels.
const SAMPLE: usize = 4;

/// The lifted pieces are opened by this share of the smallest ball's radius.
const OPENING: f64 = 0.5;

/// A lifted piece of a ball's size that is not round after the first opening is opened again by
/// this share of its own radius (the radius of its area): a fringe a quarter of a ball wide at
/// a higher resolution than the radius range was set for (the light-wood frame taken at twice
/// its size kept its yellow ball's fringe through the first opening).
const REOPENING: f64 = 0.25;

/// Whether a lifted piece's outline keeps to one circle nearly all round (`on_circle` of it at
/// least), or the piece carves into round pieces (balls touching on the table, lifted as one; the
/// sliver where they meet is left over): a ball lifted off the table does; the lit face of a bin
/// (a square, as round as a ball by its area and perimeter) or a patch of the table's grain does
/// not.
pub(crate) fn keeps_to_circles(piece: &Component, [r_min, r_max]: [f64; 2], on_circle: f64) -> bool {
    let (u, v) = piece.moments.centroid();
    let r = (piece.moments.n / std::f64::consts::PI).sqrt();
    let smooth = Mask::of(piece).smoothed();
    let one = outline_circle(&smooth.outline(), (u, v), r).is_some_and(|fit| {
        fit.on_circle >= on_circle && fit.cover >= LIFTED_COVER && within(&piece.runs, &fit)
    });
    one || split(&smooth, r_min, r_max).is_some_and(|parts| parts.len() > 1 && parts.iter().any(|p| p.round))
}

/// Of a lifted piece's outline, the least share within 8 % of its circle, and the least share of
/// the way round it covers: a ball's, frayed where the table's fringe was opened off it (0.63 and
/// 0.72 for the yellow ball on light wood), not a square's (about 0.4 of a square's outline lies
/// within 8 % of one circle).
const LIFTED_ON_CIRCLE: f64 = 0.6;
const LIFTED_COVER: f64 = 0.6;

/// A mean colour after white balance.
#[derive(Debug, Clone, Copy)]
struct Colour {
    hue_deg: f64,
    value: f64,
}

impl Colour {
    /// The colour of summed channels over `n` pixels.
    fn of_sums(sums: [u64; 3], n: u64) -> Colour {
        let mean = sums.map(|s| (s / n.max(1)).min(255) as u8);
        let (hue_deg, _, value) = crate::rgb_to_hsv(mean);
        Colour { hue_deg, value }
    }

    /// The mean colour of `pixels`.
    fn of(frame: &Frame, pixels: impl Iterator<Item = (u32, u32)>) -> Colour {
        let (mut sums, mut n) = ([0u64; 3], 0);
        for (x, y) in pixels {
            for (sum, v) in sums.iter_mut().zip(frame.balanced(x, y)) {
                *sum += u64::from(v);
            }
            n += 1;
        }
        Colour::of_sums(sums, n)
    }

    /// A warm table in the shade is its own hue, darker, and more saturated than where it is
    /// lit: such a patch lifts off it as a ball would. A ball is not darker than the table
    /// *and* of its hue (a dark red ball on cork differs in hue; an orange one is as bright).
    fn is_shadow_of(&self, table: &Colour) -> bool {
        let d = (self.hue_deg - table.hue_deg).rem_euclid(360.0);
        self.value < SHADOW_VALUE * table.value && d.min(360.0 - d) < SHADOW_HUE_DEG
    }
}

/// A patch below this share of the table's mean value, and within [`SHADOW_HUE_DEG`] of its
/// hue, is the table in the shade.
const SHADOW_VALUE: f64 = 0.8;
const SHADOW_HUE_DEG: f64 = 6.0;

/// The saturation of a (balanced) pixel in `bins` bins of 0–1.
fn saturation_bin([r, g, b]: [u8; 3], bins: usize) -> usize {
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    // (max − min)·bins · max < 2³¹ for bins up to 33 000: `quotient` is exact.
    (quotient(u32::from(max - min) * bins as u32, max) as usize).min(bins - 1)
}

/// Whether a (balanced) pixel's saturation bin (of `bins`) is `t` or above: the same as
/// [`saturation_bin`]`(rgb, bins) >= t`, without its division (this runs on every pixel of a
/// table).
fn saturated([r, g, b]: [u8; 3], t: usize, bins: usize) -> bool {
    let (max, min) = (r.max(g).max(b) as usize, r.min(g).min(b) as usize);
    // `&`, not `&&`: no branch (see `runs_where`).
    (max > 0) & ((max - min) * bins >= t * max)
}

/// Otsu's threshold of a histogram: the bin that starts the upper of the two classes whose
/// between-class variance is largest; `None` for a histogram of one populated bin.
pub(crate) fn otsu(hist: &[u64]) -> Option<usize> {
    let total: u64 = hist.iter().sum();
    let sum: f64 = hist.iter().enumerate().map(|(i, &n)| i as f64 * n as f64).sum();
    let (mut below, mut below_sum, mut best) = (0u64, 0.0, None::<(f64, usize)>);
    for t in 1..hist.len() {
        below += hist[t - 1];
        below_sum += (t - 1) as f64 * hist[t - 1] as f64;
        let above = total - below;
        if below == 0 || above == 0 {
            continue;
        }
        let (m0, m1) = (below_sum / below as f64, (sum - below_sum) / above as f64);
        let between = below as f64 * above as f64 * (m0 - m1).powi(2);
        if best.is_none_or(|(b, _)| between > b) {
            best = Some((between, t));
        }
    }
    best.map(|(_, t)| t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_saturation_test_agrees_with_the_bins_everywhere() {
        for t in 1..64 {
            for max in [0u8, 1, 7, 64, 128, 200, 255] {
                for min in (0..=max).step_by(3) {
                    let rgb = [max, min + (max - min) / 2, min];
                    assert_eq!(saturated(rgb, t, 64), saturation_bin(rgb, 64) >= t, "{rgb:?} {t}");
                }
            }
        }
    }

    #[test]
    fn the_saturation_bin_is_the_exact_quotient() {
        for max in 0..=255u8 {
            for min in 0..=max {
                let exact = (usize::from(max - min) * 64)
                    .checked_div(usize::from(max))
                    .map_or(0, |k| k.min(63));
                assert_eq!(saturation_bin([min, max, min], 64), exact, "{max} {min}");
            }
        }
    }

    #[test]
    fn otsu_splits_two_populations_between_them() {
        let mut hist = [0u64; 64];
        hist[20..26].copy_from_slice(&[50, 200, 400, 400, 200, 50]);
        hist[44..47].copy_from_slice(&[30, 60, 30]);
        let t = otsu(&hist).unwrap();
        assert!((26..=44).contains(&t), "threshold {t}");
        // One populated bin has no threshold.
        let mut one = [0u64; 64];
        one[10] = 100;
        assert_eq!(otsu(&one), None);
    }
}

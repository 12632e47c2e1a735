//! Balls on a table of their own hue (cork, light wood): the table and the balls on it are one
//! region of a ball's colour, far too large for a ball; the balls are its more saturated
//! pixels.

use crate::detect::{Detector, Pass};
use crate::detections::{Ball, Rejected};
use crate::region_color::Frame;
use crate::regions::{Component, Run, components};
use crate::shape::pixels_of;

impl Detector {
    /// A region far too large for a ball is most often the table (cork, light wood) in a ball's
    /// hue band, with balls on it: they are the more saturated pixels of it. The region's
    /// saturations split in two at Otsu's threshold; when the upper part is a clear minority of
    /// pixels well above the class's floor, its pieces are judged as regions of their own (once:
    /// a piece is not lifted again).
    pub(crate) fn lift_from_table(
        &self,
        frame: &Frame,
        c: &Component,
        balls: &mut Vec<Ball>,
        rejected: &mut Vec<Rejected>,
    ) {
        const BINS: usize = 64;
        // Each pixel's saturation bin, in the runs' order (integers: this runs over the whole
        // table, hundreds of thousands of pixels).
        let bins: Vec<u8> = pixels_of(&c.runs)
            .map(|(x, y)| {
                let i = (y as usize * frame.width + x as usize) * 3;
                let (r, g, b) = frame.wb.apply(frame.rgb[i], frame.rgb[i + 1], frame.rgb[i + 2]);
                let (max, min) = (r.max(g).max(b) as usize, r.min(g).min(b) as usize);
                ((max - min) * BINS)
                    .checked_div(max)
                    .map_or(0, |k| k.min(BINS - 1) as u8)
            })
            .collect();
        let mut hist = [0u64; BINS];
        for &k in &bins {
            hist[k as usize] += 1;
        }
        let Some(t) = otsu(&hist) else { return };
        let (below, above): (u64, u64) = (hist[..t].iter().sum(), hist[t..].iter().sum());
        let mean = |range: std::ops::Range<usize>, n: u64| {
            range.clone().map(|k| k as f64 * hist[k] as f64).sum::<f64>() / n.max(1) as f64 / BINS as f64
        };
        let (low, high) = (mean(0..t, below), mean(t..BINS, above));
        let floor = self.table.saturation_floor(c.class);
        // Two populations, the upper a clear minority well above the floor and apart from the
        // lower (a bin's faces, one saturation with noise, are one population).
        if (t as f64 / BINS as f64) < floor + 0.1 || above * 4 > below + above || high - low < 0.15 {
            return;
        }
        let mut runs = Vec::new();
        let mut k = 0;
        for r in &c.runs {
            let mut start = None;
            for x in r.x0..=r.x1 {
                let lifted = x < r.x1 && bins[k] as usize >= t;
                if x < r.x1 {
                    k += 1;
                }
                match (lifted, start) {
                    (true, None) => start = Some(x),
                    (false, Some(x0)) => {
                        runs.push(Run {
                            y: r.y,
                            x0,
                            x1: x,
                            class: r.class,
                        });
                        start = None;
                    }
                    _ => {}
                }
            }
        }
        let noise = frame.filter.noise_area_px.max(1);
        for part in &components(&runs, noise, |a, b| a == b).0 {
            self.evaluate(frame, part, balls, rejected, Pass::Lifted);
        }
    }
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

//! A ball partly hidden by what holds it (the gripper's jaws, the forearm's end), measured by
//! the circle through the part of its outline that is its own.
//!
//! The detector's centre of such a ball is its visible pixels' centroid, pulled away from the
//! hidden part by a pixel or two: too much for a calibration that takes the ball's centre for
//! a point of the arm. Here the outline is found along rays from that centre (where the pixels
//! stop being the ball's colour, then to a fraction of a pixel where the colour is halfway to
//! what lies beyond), a circle is fitted through it, and the stretches of outline that lie
//! well inside the circle (something in front of the ball) are left out and the circle fitted
//! again. Which part of the outline the circle went through is told with it: off the lens's
//! axis a ball's outline is no circle, and whoever takes the circle's centre for the ball's
//! must know which part it was fitted to.

use crate::color::rgb_to_hsv;
use crate::split::fit_circle;

/// Rays cast from the centre.
const RAYS: usize = 128;

/// A pixel is the ball's while its hue is within this of the ball's (degrees) and its
/// saturation at least this share of the ball's.
const HUE_TOLERANCE_DEG: f64 = 30.0;
const SATURATION_SHARE: f64 = 0.45;

/// An outline point this far inside the fitted circle (px, or this share of its radius,
/// whichever is more) is where something hides the ball.
const HIDDEN_PX: f64 = 1.5;
const HIDDEN_SHARE: f64 = 0.06;

/// A held ball as its own outline shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldCircle {
    /// The centre of the circle through its own outline (px).
    pub centre: [f64; 2],
    /// Its radius (px).
    pub radius_px: f64,
    /// Which part of the outline the circle went through: a sphere seen off the lens's axis
    /// has no circle for an outline, and a circle through a part of it is centred elsewhere
    /// than one through another part, by up to a pixel or two.
    pub seen: OutlineSeen,
}

/// Directions about a circle's centre (image x right, y down): bit `k` stands for those within
/// half a bin of `k · 360° / BINS`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OutlineSeen(pub u128);

impl OutlineSeen {
    /// The bins a turn is cut into.
    pub const BINS: u32 = 128;
    /// Every direction.
    pub const ALL: OutlineSeen = OutlineSeen(u128::MAX);

    fn bin(angle: f64) -> u32 {
        let turn = angle.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
        (turn * f64::from(Self::BINS)).round() as u32 % Self::BINS
    }

    /// This with the direction `angle` (rad) added.
    pub fn with(self, angle: f64) -> Self {
        OutlineSeen(self.0 | 1 << Self::bin(angle))
    }

    /// Whether the direction `angle` (rad) is among these.
    pub fn contains(self, angle: f64) -> bool {
        self.0 & 1 << Self::bin(angle) != 0
    }

    /// How many of the bins are.
    pub fn count(self) -> u32 {
        self.0.count_ones()
    }

    /// This with every run of at most `gap` missing bins between two present ones filled: the
    /// rays an outline is found along fall unevenly into the bins about the circle's centre.
    fn closed(self, gap: u32) -> Self {
        let present = |i: u32| self.0 & 1 << (i % Self::BINS) != 0;
        let mut out = self.0;
        for k in (0..Self::BINS).filter(|&k| !present(k)) {
            // The nearest present bins before and after: the run missing between them is
            // `before + after - 1` long.
            let before = (1..=gap).find(|&d| present(k + Self::BINS - d));
            let after = (1..=gap).find(|&d| present(k + d));
            if let (Some(b), Some(a)) = (before, after)
                && a + b - 1 <= gap
            {
                out |= 1 << k;
            }
        }
        OutlineSeen(out)
    }
}

/// The ball seen near `centre` with radius about `radius_px` in `frame`, by the circle through
/// its own outline; `None` when too little of an outline is found (under a quarter of the
/// rays, or a circle far from the detector's).
pub fn held_ball_circle(frame: &image::RgbImage, centre: [f64; 2], radius_px: f64) -> Option<HeldCircle> {
    let (w, h) = (f64::from(frame.width()), f64::from(frame.height()));
    // Pixel (i, j) is centred at (i, j), as the detector's centres count.
    let pixel = |x: f64, y: f64| {
        let (x, y) = (x + 0.5, y + 0.5);
        (x >= 0.0 && y >= 0.0 && x < w && y < h).then(|| rgb_to_hsv(frame.get_pixel(x as u32, y as u32).0))
    };
    // The ball's own colour: the median hue and saturation of its inner disc.
    let mut inner: Vec<(f64, f64)> = Vec::new();
    for k in 0..RAYS {
        let a = k as f64 * std::f64::consts::TAU / RAYS as f64;
        for s in [0.2, 0.4] {
            if let Some((hue, sat, _)) = pixel(
                centre[0] + a.cos() * s * radius_px,
                centre[1] + a.sin() * s * radius_px,
            ) {
                inner.push((hue, sat));
            }
        }
    }
    if inner.len() < RAYS / 2 {
        return None;
    }
    let mid = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let hue = mid(inner.iter().map(|p| p.0).collect());
    let sat = mid(inner.iter().map(|p| p.1).collect());
    let own = |(h2, s2, _): (f64, f64, f64)| {
        let d = (h2 - hue).rem_euclid(360.0);
        d.min(360.0 - d) <= HUE_TOLERANCE_DEG && s2 >= SATURATION_SHARE * sat
    };
    // Along each ray, the last of the ball's pixels before the first that is not; then the
    // edge to a fraction of a pixel, where the colour is halfway from the ball's to what lies
    // beyond.
    let mut outline = Vec::with_capacity(RAYS);
    for k in 0..RAYS {
        let a = k as f64 * std::f64::consts::TAU / RAYS as f64;
        let (dx, dy) = (a.cos(), a.sin());
        let mut t = 0.3 * radius_px;
        let edge = loop {
            if t > 1.8 * radius_px {
                break None;
            }
            match pixel(centre[0] + dx * t, centre[1] + dy * t) {
                Some(p) if own(p) => t += 0.5,
                Some(_) => break Some(t - 0.25),
                None => break None,
            }
        };
        if let Some(t) = edge {
            let t = halfway(frame, centre, (dx, dy), t).unwrap_or(t);
            outline.push((centre[0] + dx * t, centre[1] + dy * t));
        }
    }
    if outline.len() < RAYS / 4 {
        return None;
    }
    let mut circle = fit_circle(&outline)?;
    let mut own_edge = outline.clone();
    for _ in 0..4 {
        let ((cx, cy), r) = circle;
        let hidden = (HIDDEN_SHARE * r).max(HIDDEN_PX);
        own_edge = outline
            .iter()
            .copied()
            .filter(|p| (p.0 - cx).hypot(p.1 - cy) > r - hidden)
            .collect();
        if own_edge.len() < RAYS / 4 {
            return None;
        }
        let next = fit_circle(&own_edge)?;
        if next == circle {
            break;
        }
        circle = next;
    }
    let ((cx, cy), r) = circle;
    let agrees =
        (cx - centre[0]).hypot(cy - centre[1]) < 0.5 * radius_px && (r - radius_px).abs() < 0.5 * radius_px;
    let seen = own_edge
        .iter()
        .fold(OutlineSeen::default(), |seen, p| {
            seen.with((p.1 - cy).atan2(p.0 - cx))
        })
        .closed(2);
    agrees.then_some(HeldCircle {
        centre: [cx, cy],
        radius_px: r,
        seen,
    })
}

/// Where along the ray from `centre` in direction `d` the colour is halfway from the ball's
/// (sampled [`EDGE_SPAN_PX`] inside `edge`, where the colour test put the edge) to what lies
/// beyond (as far outside): the edge of a blurred step, whichever colours meet there, where
/// the colour test alone puts it nearer a pale neighbour's side than a dark one's. `None` where
/// the two colours hardly differ or no crossing is found.
fn halfway(frame: &image::RgbImage, centre: [f64; 2], (dx, dy): (f64, f64), edge: f64) -> Option<f64> {
    let at = |t: f64| bilinear(frame, centre[0] + dx * t, centre[1] + dy * t);
    let (inside, outside) = (at(edge - EDGE_SPAN_PX)?, at(edge + EDGE_SPAN_PX)?);
    let step = [0, 1, 2].map(|c| outside[c] - inside[c]);
    let contrast = step.iter().map(|v| v * v).sum::<f64>();
    if contrast < MIN_CONTRAST * MIN_CONTRAST {
        return None;
    }
    // How far from the ball's colour towards the other's (0 the ball's, 1 the other's).
    let share = |t: f64| {
        let c = at(t)?;
        Some((0..3).map(|k| (c[k] - inside[k]) * step[k]).sum::<f64>() / contrast)
    };
    let mut t = edge - EDGE_SPAN_PX;
    let mut before = share(t)?;
    while t < edge + EDGE_SPAN_PX {
        let next = share(t + 0.25)?;
        if before < 0.5 && next >= 0.5 {
            return Some(t + 0.25 * (0.5 - before) / (next - before));
        }
        (t, before) = (t + 0.25, next);
    }
    None
}

/// How far either side of the colour test's edge the two colours are sampled (px).
const EDGE_SPAN_PX: f64 = 2.5;
/// The least difference of the two colours (RGB, 0–255) an edge is located by.
const MIN_CONTRAST: f64 = 30.0;

/// The colour at a point between pixel centres, by the four around it.
fn bilinear(frame: &image::RgbImage, x: f64, y: f64) -> Option<[f64; 3]> {
    let (x0, y0) = (x.floor(), y.floor());
    // Written so that a point that is not a number is outside too.
    let inside =
        x0 >= 0.0 && y0 >= 0.0 && x0 + 1.0 < f64::from(frame.width()) && y0 + 1.0 < f64::from(frame.height());
    if !inside {
        return None;
    }
    let (fx, fy) = (x - x0, y - y0);
    let (i, j) = (x0 as u32, y0 as u32);
    let mut out = [0.0; 3];
    for (di, dj, w) in [
        (0, 0, (1.0 - fx) * (1.0 - fy)),
        (1, 0, fx * (1.0 - fy)),
        (0, 1, (1.0 - fx) * fy),
        (1, 1, fx * fy),
    ] {
        let p = frame.get_pixel(i + di, j + dj).0;
        for c in 0..3 {
            out[c] += w * f64::from(p[c]);
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A red disc of radius 20 at (60, 50) on grey, its top cut by a dark bar.
    fn held(cut_from_top_px: f64) -> image::RgbImage {
        image::RgbImage::from_fn(120, 100, |x, y| {
            let (x, y) = (f64::from(x), f64::from(y));
            if y < 30.0 + cut_from_top_px && (x - 60.0).abs() < 12.0 {
                image::Rgb([40, 40, 48])
            } else if (x - 60.0).hypot(y - 50.0) <= 20.0 {
                image::Rgb([170, 30, 36])
            } else {
                image::Rgb([120, 118, 110])
            }
        })
    }

    #[test]
    fn the_circle_through_the_ball_s_own_outline_is_not_pulled_by_what_hides_it() {
        for cut in [0.0, 6.0, 10.0] {
            let frame = held(cut);
            // The centroid of the visible part lies below the centre; start from there.
            let start = [60.0, 50.0 + cut / 3.0];
            let held = held_ball_circle(&frame, start, 19.0).unwrap();
            let ([cx, cy], r) = (held.centre, held.radius_px);
            assert!(
                (cx - 60.0).abs() < 0.4 && (cy - 50.0).abs() < 0.4,
                "cut {cut}: ({cx}, {cy})"
            );
            assert!((r - 20.0).abs() < 0.8, "cut {cut}: r {r}");
            // The outline under the bar is not the ball's own; the rest is.
            let (up, down) = (-std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2);
            assert_eq!(
                held.seen.contains(up),
                cut == 0.0,
                "cut {cut}: {:0128b}",
                held.seen.0
            );
            assert!(held.seen.contains(down) && held.seen.contains(0.0), "cut {cut}");
        }
    }

    /// A red disc of radius 18 at (60.3, 50.6), its edge anti-aliased as a lens blurs it, on a
    /// background pale on the left and dark on the right.
    fn between_pale_and_dark() -> image::RgbImage {
        image::RgbImage::from_fn(120, 100, |x, y| {
            let back = if x < 60 {
                [235.0, 232.0, 225.0]
            } else {
                [25.0, 25.0, 30.0]
            };
            let mut inside = 0.0f64;
            for (i, j) in (0..8).flat_map(|i| (0..8).map(move |j| (i, j))) {
                let (u, v) = (
                    f64::from(x) - 0.5 + (f64::from(i) + 0.5) / 8.0,
                    f64::from(y) - 0.5 + (f64::from(j) + 0.5) / 8.0,
                );
                if (u - 60.3).hypot(v - 50.6) <= 18.0 {
                    inside += 1.0 / 64.0;
                }
            }
            let ball: [f64; 3] = [170.0, 30.0, 36.0];
            image::Rgb([0, 1, 2].map(|c| (inside * ball[c] + (1.0 - inside) * back[c]).round() as u8))
        })
    }

    #[test]
    fn the_edge_is_where_the_colour_is_halfway_whatever_lies_beyond() {
        let held = held_ball_circle(&between_pale_and_dark(), [61.0, 50.0], 17.0).unwrap();
        let [cx, cy] = held.centre;
        assert!(
            (cx - 60.3).abs() < 0.1 && (cy - 50.6).abs() < 0.1 && (held.radius_px - 18.0).abs() < 0.1,
            "({cx}, {cy}) r {}",
            held.radius_px
        );
        assert_eq!(held.seen, OutlineSeen::ALL);
    }

    #[test]
    fn directions_fall_in_their_bins() {
        let step = std::f64::consts::TAU / f64::from(OutlineSeen::BINS);
        let seen = OutlineSeen::default()
            .with(0.0)
            .with(-step)
            .with(std::f64::consts::TAU + 3.0 * step);
        assert_eq!(seen.count(), 3);
        assert!(seen.contains(0.4 * step) && seen.contains(-1.4 * step) && seen.contains(3.0 * step));
        assert!(!seen.contains(step) && !seen.contains(std::f64::consts::PI));
        // Bins 0, 1 and 3 and 4: the one between filled, not the two before.
        let holes = OutlineSeen(0b11011 | 0b1001 << 8);
        assert_eq!(holes.closed(2), OutlineSeen(0b11111 | 0b1111 << 8));
        assert_eq!(holes.closed(1), OutlineSeen(0b11111 | 0b1001 << 8));
        assert_eq!(OutlineSeen(1 | 1 << 127).closed(2), OutlineSeen(1 | 1 << 127));
    }

    #[test]
    fn no_ball_there_is_none() {
        let grey = image::RgbImage::from_pixel(80, 80, image::Rgb([120, 118, 110]));
        assert!(held_ball_circle(&grey, [40.0, 40.0], 15.0).is_none());
        assert!(held_ball_circle(&held(0.0), [f64::NAN, 50.0], 19.0).is_none());
        assert_eq!(bilinear(&grey, f64::NAN, 3.0), None);
        assert_eq!(bilinear(&grey, 79.5, 3.0), None);
        assert_eq!(bilinear(&grey, 2.5, 3.0), Some([120.0, 118.0, 110.0]));
    }
}

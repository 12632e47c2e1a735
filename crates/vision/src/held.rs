//! A ball partly hidden by what holds it (the gripper's jaws, the forearm's end), measured by
//! the circle through the part of its outline that is its own.
//!
//! The detector's centre of such a ball is its visible pixels' centroid, pulled away from the
//! hidden part by a pixel or two: too much for a calibration that takes the ball's centre for
//! a point of the arm. Here the outline is found along rays from that centre (where the pixels
//! stop being the ball's colour), a circle is fitted through it, and the stretches of outline
//! that lie well inside the circle (something in front of the ball) are left out and the
//! circle fitted again.

use crate::color::rgb_to_hsv;
use crate::split::fit_circle;

/// Rays cast from the centre.
const RAYS: usize = 96;

/// A pixel is the ball's while its hue is within this of the ball's (degrees) and its
/// saturation at least this share of the ball's.
const HUE_TOLERANCE_DEG: f64 = 30.0;
const SATURATION_SHARE: f64 = 0.45;

/// An outline point this far inside the fitted circle (px, or this share of its radius,
/// whichever is more) is where something hides the ball.
const HIDDEN_PX: f64 = 1.5;
const HIDDEN_SHARE: f64 = 0.06;

/// The centre and radius (px) of the ball seen near `centre` with radius about `radius_px` in
/// `frame`, by the circle through its own outline; `None` when too little of an outline is
/// found (under a quarter of the rays, or a circle far from the detector's).
pub fn held_ball_circle(
    frame: &image::RgbImage,
    centre: [f64; 2],
    radius_px: f64,
) -> Option<([f64; 2], f64)> {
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
    // Along each ray, the last of the ball's pixels before the first that is not.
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
            outline.push((centre[0] + dx * t, centre[1] + dy * t));
        }
    }
    if outline.len() < RAYS / 4 {
        return None;
    }
    let mut circle = fit_circle(&outline)?;
    for _ in 0..4 {
        let ((cx, cy), r) = circle;
        let hidden = (HIDDEN_SHARE * r).max(HIDDEN_PX);
        let own_edge: Vec<(f64, f64)> = outline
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
    agrees.then_some(([cx, cy], r))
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
            let ([cx, cy], r) = held_ball_circle(&frame, start, 19.0).unwrap();
            assert!(
                (cx - 60.0).abs() < 0.4 && (cy - 50.0).abs() < 0.4,
                "cut {cut}: ({cx}, {cy})"
            );
            assert!((r - 20.0).abs() < 0.8, "cut {cut}: r {r}");
        }
    }

    #[test]
    fn no_ball_there_is_none() {
        let grey = image::RgbImage::from_pixel(80, 80, image::Rgb([120, 118, 110]));
        assert!(held_ball_circle(&grey, [40.0, 40.0], 15.0).is_none());
    }
}

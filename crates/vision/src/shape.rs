//! A region's shape as the detector judges it: cheap tests on its runs, its ball (centroid or
//! the circle through its outline), the filters' verdict, a carved part's ball.

use std::f64::consts::PI;

use crate::ball_color::BallColor;
use crate::config::BallFilter;
use crate::detections::{Ball, RejectReason, Rejected};
use crate::regions::{Component, Mask, Moments, Run};
use crate::split::{OutlineCircle, Part, outline_circle};

/// Roundness first: a clean disc beats a ragged blob of the same size.
pub(crate) fn score(b: &Ball) -> f64 {
    let roundness = if b.major_axis_px > 0.0 {
        b.minor_axis_px / b.major_axis_px
    } else {
        0.0
    };
    b.circularity.min(1.0) * roundness
}

/// Whether a region of `runs` (sorted by row) might hold a disc `across` pixels wide: at least
/// `across` rows span that far (first pixel to last, so a highlight's hole does not count
/// against it). A bound from the runs alone that spares the masks and the distance transform
/// for a cable's pieces and a hand's speckles.
pub(crate) fn could_hold_a_ball(runs: &[Run], across: f64) -> bool {
    let mut rows = 0.0;
    for row in runs.chunk_by(|a, b| a.y == b.y) {
        if span(row) as f64 >= across {
            rows += 1.0;
        }
    }
    rows >= across
}

/// The widest whole `w` below `across` for which at least `w` rows of `runs` span `w` pixels
/// (what [`could_hold_a_ball`] asks of a ball's width): how wide a region too thin for a ball
/// is. By bisection, a pass over the rows each (no allocation: clutter's many thin regions each
/// say it).
pub(crate) fn rows_across(runs: &[Run], across: f64) -> f64 {
    let (mut holds, mut fails) = (0u32, across.ceil().max(1.0) as u32);
    while fails - holds > 1 {
        let mid = (holds + fails) / 2;
        if could_hold_a_ball(runs, mid as f64) {
            holds = mid;
        } else {
            fails = mid;
        }
    }
    holds as f64
}

/// A row's span, its first pixel to its last.
fn span(row: &[Run]) -> u32 {
    row[row.len() - 1].x1 - row[0].x0
}

/// Whether a region of `runs` might hold several touching balls `across` pixels wide: at least
/// `across` rows have a single run that long. Stricter than [`could_hold_a_ball`] (a speckled
/// hand spans far in a row but is solid nowhere), and only asked of regions that failed the
/// shape tests, before the distance transform.
pub(crate) fn could_be_touching_balls(runs: &[Run], across: f64) -> bool {
    let mut rows = 0.0;
    let mut last = u32::MAX;
    for r in runs {
        if (r.x1 - r.x0) as f64 >= across && r.y != last {
            rows += 1.0;
            last = r.y;
        }
    }
    rows >= across
}

/// Every pixel (x, y) of `runs`, row by row.
pub(crate) fn pixels_of(runs: &[Run]) -> impl Iterator<Item = (u32, u32)> + '_ {
    runs.iter().flat_map(|r| (r.x0..r.x1).map(move |x| (x, r.y)))
}

/// A whole region measured as a ball: its hole-filled `moments` and the perimeter of its smoothed
/// outline.
pub(crate) fn region_ball(c: &Component, moments: &Moments, perimeter: f64) -> Ball {
    let area = moments.n;
    let (major, minor, orientation) = moments.ellipse();
    let (u, v) = moments.centroid();
    Ball {
        color: BallColor::default(),
        class: c.class as usize - 1,
        pixel: [u, v],
        radius_px: (area / PI).sqrt(),
        area_px: area,
        circularity: if perimeter > 0.0 {
            4.0 * PI * area / (perimeter * perimeter)
        } else {
            0.0
        },
        bbox: c.bbox,
        major_axis_px: major,
        minor_axis_px: minor,
        orientation,
        eccentricity: (1.0 - (minor / major).powi(2)).max(0.0).sqrt(),
        fill_ratio: area / (c.bbox[2] as f64 * c.bbox[3] as f64),
        split: false,
        partial: false,
        hue_deg: f64::NAN,
        color_scores: Vec::new(),
        color_from_frame: false,
    }
}

/// Of a ball's outline, the share on its circle below which part of it is not the ball's own
/// edge (the 8 % band of [`outline_circle`]): a whole ball's region keeps all of its outline
/// there, the highlight's holes filled and its ragged noise smoothed.
const WHOLE_ON_CIRCLE: f64 = 0.95;
/// Of a partly hidden ball, the least share of its outline on the circle, and of the way round
/// it covers, for the circle to be trusted: most of the ball is in view.
const SEEN_ON_CIRCLE: f64 = 0.6;
const SEEN_COVER: f64 = 0.6;

/// A ball part of which is hidden (behind something in front of it that is not ball material,
/// a distractor or the gripper's jaw) is a disc with a part cut away: its pixels' centroid is
/// pulled away from the cut, the circle through the rest of its outline is not. Where its
/// outline keeps to one circle all round (a whole ball), the centroid of all its pixels stays
/// the better estimate.
pub(crate) fn located_by_outline(mut ball: Ball, smooth: &Mask) -> Ball {
    let centroid = (ball.pixel[0], ball.pixel[1]);
    if let Some(fit) = outline_circle(&smooth.outline(), centroid, ball.radius_px)
        && fit.on_circle < WHOLE_ON_CIRCLE
        && fit.on_circle >= SEEN_ON_CIRCLE
        && fit.cover >= SEEN_COVER
    {
        ball.pixel = [fit.center.0, fit.center.1];
    }
    ball
}

/// Of an edge-cut ball's outline in view (the frame's edge left out), the least share on the
/// circle fitted through it, and the least share of that circle's disc in view: an arc that is
/// most of a ball's edge, of a ball mostly in the frame.
const CUT_ON_CIRCLE: f64 = 0.85;
const CUT_IN_VIEW: f64 = 0.35;

/// A region cut by the frame's edge (`width` × `height`) that fails the shape tests for being
/// cut: the circle through its outline away from the edge, when that outline keeps to it, the
/// radius is a ball's, and enough of the disc is in view. Its centre and radius are the
/// circle's, and it is `partial`.
pub(crate) fn edge_cut_ball(
    ball: &Ball,
    smooth: &Mask,
    (width, height): (u32, u32),
    [r_min, r_max]: [f64; 2],
) -> Option<Ball> {
    let [x, y, w, h] = ball.bbox;
    if !(x == 0 || y == 0 || x + w >= width || y + h >= height) {
        return None;
    }
    let (fw, fh) = (f64::from(width), f64::from(height));
    let inside = |p: &(f64, f64)| p.0 > 1.5 && p.1 > 1.5 && p.0 < fw - 2.5 && p.1 < fh - 2.5;
    let arc: Vec<(f64, f64)> = smooth.outline().into_iter().filter(inside).collect();
    let ((cx, cy), r) = crate::split::fit_circle(&arc)?;
    if !(r >= r_min && r <= r_max) {
        return None;
    }
    let tol = (0.08 * r).max(1.5);
    let on = arc
        .iter()
        .filter(|p| ((p.0 - cx).hypot(p.1 - cy) - r).abs() <= tol)
        .count();
    let cut = cx - r < 0.0 || cy - r < 0.0 || cx + r > fw || cy + r > fh;
    if !cut || (on as f64) < CUT_ON_CIRCLE * arc.len() as f64 || ball.area_px < CUT_IN_VIEW * PI * r * r {
        return None;
    }
    Some(Ball {
        pixel: [cx, cy],
        radius_px: r,
        partial: true,
        ..ball.clone()
    })
}

/// The most share of a region's pixels outside the disc of the circle fitted to its outline
/// (beyond the fit's band) for it to be that disc, whole or less a part: a square's corners,
/// which stick out of any circle through most of its edges, are 4.6 % of it.
const OUTSIDE: f64 = 0.03;

/// Whether the pixels of `runs` lie within `fit`'s disc (but [`OUTSIDE`] of them).
pub(crate) fn within(runs: &[Run], fit: &OutlineCircle) -> bool {
    let ((cx, cy), r) = (fit.center, fit.radius);
    let reach = (r + (0.08 * r).max(1.5)).powi(2);
    let (mut outside, mut all) = (0usize, 0usize);
    for (x, y) in pixels_of(runs) {
        all += 1;
        outside += usize::from((f64::from(x) - cx).powi(2) + (f64::from(y) - cy).powi(2) > reach);
    }
    outside as f64 <= OUTSIDE * all as f64
}

/// The first of the filter's shape tests a region fails (size, aspect, circularity, fill), if any.
pub(crate) fn shape_failure(f: &BallFilter, max_area: f64, ball: &Ball) -> Option<RejectReason> {
    let (major, minor) = (ball.major_axis_px, ball.minor_axis_px);
    let aspect = if minor > 0.0 { major / minor } else { f64::INFINITY };
    if ball.area_px > max_area {
        Some(RejectReason::TooLarge {
            area_px: ball.area_px,
            max_px: max_area,
        })
    } else if aspect > f.max_aspect_ratio {
        Some(RejectReason::Elongated {
            aspect_ratio: aspect,
            max: f.max_aspect_ratio,
        })
    } else if ball.circularity < f.min_circularity {
        Some(RejectReason::NotCircular {
            circularity: ball.circularity,
            min: f.min_circularity,
        })
    } else if ball.fill_ratio < f.min_fill_ratio {
        Some(RejectReason::Sparse {
            fill_ratio: ball.fill_ratio,
            min: f.min_fill_ratio,
        })
    } else {
        None
    }
}

/// A ball carved out of a region by [`split`](crate::split::split) (`split` false when the region held one ball).
pub(crate) fn split_ball(c: &Component, p: &Part, split: bool) -> Ball {
    let (major, minor, orientation) = p.moments.ellipse();
    Ball {
        color: BallColor::default(),
        class: c.class as usize - 1,
        pixel: [p.center.0, p.center.1],
        radius_px: p.radius,
        area_px: p.moments.n,
        circularity: p.moments.n / (PI * p.radius * p.radius),
        bbox: [
            (p.center.0 - p.radius).max(0.0) as u32,
            (p.center.1 - p.radius).max(0.0) as u32,
            (2.0 * p.radius).round() as u32,
            (2.0 * p.radius).round() as u32,
        ],
        major_axis_px: major,
        minor_axis_px: minor,
        orientation,
        eccentricity: (1.0 - (minor / major).powi(2)).max(0.0).sqrt(),
        fill_ratio: p.moments.n / (4.0 * p.radius * p.radius),
        split,
        partial: false,
        hue_deg: f64::NAN,
        color_scores: Vec::new(),
        color_from_frame: false,
    }
}

/// A ball smaller than this share of a ball's radius where it lies is not one of the kit's.
/// The kit's balls are one size; a camera looking down at the table sees them differ by a third
/// at most from the nearest to the farthest (another kit's smaller ball on the cork bench is 0.65
/// of the others); an LED's glow, a drilled hole or a tool's tip is half a ball or less.
pub(crate) const UNDERSIZED: f64 = 0.6;

/// With a calibration, a ball larger than this share of a ball's radius where it lies is not one
/// either (a bin's face carved round); the frame's own balls cannot tell that (one of them may be
/// the bin's).
pub(crate) const OVERSIZED: f64 = 1.6;

/// Two balls' radii within this share of the larger agree on the kit's size: a kit's balls differ
/// by a third at most across the view (see [`UNDERSIZED`]), and a ball whose dark side is lost
/// looks smaller still (the light-wood bench's pink ball blurred: r 17.8 beside the yellow's 24.2).
const SAME_SIZE: f64 = 1.0 / 3.0;

/// The radius (px) a ball of the kit has when seen at a pixel, from the camera's calibration and
/// the board's pose; `None` where it cannot say (the ray misses the table).
pub type BallSize<'a> = &'a dyn Fn([f64; 2]) -> Option<f64>;

/// Move the balls of `balls` far from a ball's size where they lie to `rejected`
/// ([`RejectReason::WrongSize`]). A ball's size there is `expected`'s when it says, else the
/// frame's: the median radius of its whole (not partial) balls, and of the balls of another
/// kit's colour it rejected ([`RejectReason::NotATarget`]: a pink foam ball is a ball's size),
/// no smaller than [`UNDERSIZED`] of the largest one another agrees with ([`SAME_SIZE`]), which
/// tells only the small ones. A frame with no two balls of one size says nothing (a lone ball
/// among LEDs may be either, and one large false region must not make every ball look small).
pub(crate) fn reject_wrong_size(
    balls: &mut Vec<Ball>,
    rejected: &mut Vec<Rejected>,
    expected: Option<BallSize>,
) {
    let others = rejected
        .iter()
        .filter(|r| matches!(r.why, RejectReason::NotATarget { .. }))
        .map(|r| (r.area_px / PI).sqrt());
    let mut radii: Vec<f64> = balls
        .iter()
        .filter(|b| !b.partial)
        .map(|b| b.radius_px)
        .chain(others)
        .collect();
    radii.sort_by(|a, b| b.total_cmp(a));
    let agreed = radii.iter().enumerate().find(|&(k, &r)| {
        radii
            .iter()
            .enumerate()
            .any(|(j, &o)| j != k && (r - o).abs() <= SAME_SIZE * r.max(o))
    });
    let frame_px = agreed.map(|(_, &top)| {
        let kit: Vec<f64> = radii.iter().copied().filter(|&r| r >= UNDERSIZED * top).collect();
        let n = kit.len();
        (kit[(n - 1) / 2] + kit[n / 2]) / 2.0
    });
    // What no radius can be (a broken calibration's NaN) says nothing.
    let expected_at = |px: [f64; 2]| expected.and_then(|f| f(px)).filter(|r| r.is_finite() && *r > 0.0);
    let mut kept = Vec::with_capacity(balls.len());
    for b in balls.drain(..) {
        let (ball_px, fits) = match expected_at(b.pixel) {
            Some(px) => (px, (UNDERSIZED * px..=OVERSIZED * px).contains(&b.radius_px)),
            None => match frame_px {
                Some(px) => (px, b.radius_px >= UNDERSIZED * px),
                None => (f64::NAN, true),
            },
        };
        if fits {
            kept.push(b);
        } else {
            rejected.push(Rejected {
                why: RejectReason::WrongSize {
                    radius_px: b.radius_px,
                    ball_px,
                },
                color: b.color,
                pixel: b.pixel,
                area_px: b.area_px,
                bbox: b.bbox,
            });
        }
    }
    *balls = kept;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_region_too_thin_says_how_wide_its_rows_are() {
        let rows = |spans: &[(u32, u32)]| -> Vec<Run> {
            spans
                .iter()
                .enumerate()
                .map(|(y, &(x0, x1))| Run {
                    y: y as u32,
                    x0,
                    x1,
                    class: 1,
                })
                .collect()
        };
        // A bar 10 rows of 30: 10 across; a square 30 by 30: 30; a diagonal cable's 40 rows of
        // 8, set one pixel further each row: 8, however wide its box.
        assert_eq!(rows_across(&rows(&[(0, 30); 10]), 40.0), 10.0);
        assert_eq!(rows_across(&rows(&[(5, 35); 30]), 40.0), 30.0);
        let cable: Vec<(u32, u32)> = (0..40).map(|k| (k, k + 8)).collect();
        assert_eq!(rows_across(&rows(&cable), 40.0), 8.0);
        // Never the width asked for or more: the region failed it.
        assert_eq!(rows_across(&rows(&[(5, 35); 30]), 25.6), 25.0);
        assert!(could_hold_a_ball(&rows(&[(5, 35); 30]), 30.0));
        assert!(!could_hold_a_ball(&rows(&[(5, 35); 30]), 31.0));
    }

    fn ball(radius_px: f64, partial: bool) -> Ball {
        Ball {
            color: BallColor::from("red"),
            class: 0,
            pixel: [radius_px * 10.0, 0.0],
            radius_px,
            area_px: PI * radius_px * radius_px,
            circularity: 1.0,
            bbox: [0, 0, 1, 1],
            major_axis_px: 2.0 * radius_px,
            minor_axis_px: 2.0 * radius_px,
            orientation: 0.0,
            eccentricity: 0.0,
            fill_ratio: 0.785,
            split: false,
            partial,
            hue_deg: 0.0,
            color_scores: Vec::new(),
            color_from_frame: false,
        }
    }

    fn kept(radii: &[(f64, bool)]) -> (Vec<f64>, Vec<f64>) {
        sized(radii, None)
    }

    fn sized(radii: &[(f64, bool)], expected: Option<BallSize>) -> (Vec<f64>, Vec<f64>) {
        let mut balls: Vec<Ball> = radii.iter().map(|&(r, p)| ball(r, p)).collect();
        let mut rejected = Vec::new();
        reject_wrong_size(&mut balls, &mut rejected, expected);
        (
            balls.iter().map(|b| b.radius_px).collect(),
            rejected
                .iter()
                .map(|r| match r.why {
                    RejectReason::WrongSize { radius_px, .. } => radius_px,
                    _ => f64::NAN,
                })
                .collect(),
        )
    }

    #[test]
    fn a_glow_or_a_hole_beside_the_balls_is_too_small_for_one() {
        // Two balls of a size and three LEDs' glows.
        assert_eq!(
            kept(&[
                (22.0, false),
                (10.0, false),
                (23.0, false),
                (11.0, false),
                (12.0, false)
            ]),
            (vec![22.0, 23.0], vec![10.0, 11.0, 12.0])
        );
        // The cork bench: another kit's small green at 0.65 of the others stays.
        let cork = [
            (31.9, false),
            (30.8, false),
            (30.7, false),
            (26.4, false),
            (20.1, false),
        ];
        assert_eq!(kept(&cork).1, Vec::<f64>::new());
        // A bin's face carved as one large "ball" does not make the balls small.
        assert_eq!(
            kept(&[(41.0, false), (22.0, false), (21.0, false), (10.0, false)]).1,
            vec![10.0]
        );
    }

    #[test]
    fn no_two_balls_of_one_size_say_nothing_and_partial_balls_set_no_size() {
        assert_eq!(kept(&[(22.0, false), (10.0, false)]).1, Vec::<f64>::new());
        // The partial balls' radii are arcs' (a hidden ball's): they give no size, but are judged.
        assert_eq!(
            kept(&[(22.0, false), (22.0, true), (10.0, false)]).1,
            Vec::<f64>::new()
        );
        assert_eq!(kept(&[(22.0, false), (21.0, false), (9.0, true)]).1, vec![9.0]);
    }

    #[test]
    fn a_calibration_tells_a_lone_ball_from_a_glow_and_from_a_bins_face() {
        // A ball is 20 px across here, 24 px at the right (the test balls lie at x = 10 r).
        let expected = |p: [f64; 2]| Some(if p[0] > 200.0 { 24.0 } else { 20.0 });
        assert_eq!(
            sized(&[(22.0, false), (10.0, false)], Some(&expected)),
            (vec![22.0], vec![10.0])
        );
        // A bin's face of radius 41 where a ball would be 37: kept; where it would be 22: not.
        let flat = |_: [f64; 2]| Some(22.0);
        assert_eq!(sized(&[(41.0, false), (22.0, false)], Some(&flat)).1, vec![41.0]);
        // Where the calibration says nothing, or nothing a radius can be, the frame's own balls do.
        let blind = |_: [f64; 2]| None;
        assert_eq!(
            sized(&[(22.0, false), (21.0, false), (10.0, false)], Some(&blind)).1,
            vec![10.0]
        );
        for broken in [f64::NAN, f64::INFINITY, -3.0, 0.0] {
            let bad = move |_: [f64; 2]| Some(broken);
            assert_eq!(
                sized(&[(22.0, false), (21.0, false), (10.0, false)], Some(&bad)).1,
                vec![10.0]
            );
        }
    }
}

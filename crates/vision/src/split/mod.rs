//! Splitting a region of touching balls: distance-transform peaks give one circle per ball,
//! pixels go to the nearest circle, and each ball's centre is refined by a circle fit to its
//! share of the region's outline (the part of a ball hidden by its neighbour does not bias it).

use crate::distance::{column_distances, deepest_bound, exact_distances};
use crate::regions::{Mask, Moments};

/// One piece carved out of a region: a ball, or what is left beside one.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub center: (f64, f64),
    pub radius: f64,
    pub moments: Moments,
    /// Of a ball's size, its pixels fill a disc, and its share of the region's outline is mostly
    /// an arc of one circle: a ball among touching balls.
    pub disc: bool,
    /// A disc whose outline is nearly all on its circle, all round: a ball pressed against a
    /// bin keeps such an outline; no piece of a bin's straight sides has one.
    pub round: bool,
}

mod assign;

use assign::assign;
#[cfg(target_arch = "x86_64")]
use assign::assign_lanes;

/// Share of a disc's outline within 8 % of the radius (or 1.5 px) of its fitted circle, and the
/// share of the circumference (10° sectors) it must cover: a segment of a bar has straight sides
/// on a circle's radius, but covers only a third of the way round.
const DISC_ON_CIRCLE: f64 = 0.75;
const DISC_COVER: f64 = 0.5;
/// A round part covers more of the way round (a ball has lost only where it touches or hides
/// part of something), and is 1.2 times the smallest ball radius (12 px with the default 10): a
/// bin's rim breaks into small pieces with round-looking outlines.
const ROUND_COVER: f64 = 0.6;
const ROUND_MIN_RADIUS: f64 = 1.2;
/// Two neighbouring pieces are one bar, not two balls, when their peaks are within 15 % of each
/// other and the region is still 0.8 of the narrower one's radius wide where they meet: touching
/// balls pinch to a few pixels there, a tool's handle or a cable does not narrow at all (its end
/// cap is as round as a ball pressed against something).
const BAR_PEAKS: f64 = 0.15;
const BAR_NECK: f64 = 0.8;

/// What a part collects while pixels are handed out.
#[derive(Debug, Clone, Default, PartialEq)]
struct PartSums {
    moments: Moments,
    /// Region-outline pixels of this part, for its circle fit.
    outline: Vec<(f64, f64)>,
    count: usize,
    /// Pixels within its circle (plus slack): a disc has nearly all of them.
    inside: usize,
}

/// Carve `mask` into pieces around its distance peaks, each judged as a ball of radius within
/// `[r_min, r_max]` or not by a circle fit to its outline, or `None` when the peaks' sizes
/// already say no piece could be kept (or there are too many to be balls). One peak gives one piece: a single ball whose outline a highlight, a
/// shadow's edge or sensor noise made too ragged for the area-over-perimeter test.
pub fn split(mask: &Mask, r_min: f64, r_max: f64) -> Option<Vec<Part>> {
    // No piece is kept without a peak of at least `r_min` (see below), and no pixel is farther
    // from the background than along its row or its column: a cable or a strip thinner than a
    // ball is done with here, before the exact distances.
    let columns = column_distances(mask);
    let bound = deepest_bound(mask, &columns);
    if f64::from(bound) < r_min {
        return None;
    }
    let (w, h) = (mask.width, mask.height);
    let d2 = exact_distances(mask, columns, bound);
    // Local maxima of the distance, strongest first, each suppressing the others inside it
    // (compared squared: the root only for the maxima).
    let floor = (0.8 * r_min).powi(2).ceil() as u32;
    let mut peaks: Vec<(f64, usize, usize)> = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let v = d2[y * w + x];
            if v < floor {
                continue;
            }
            let is_max =
                (y - 1..=y + 1).all(|yy| d2[yy * w + x - 1..=yy * w + x + 1].iter().all(|&n| n <= v));
            if is_max {
                peaks.push((f64::from(v).sqrt(), x, y));
            }
        }
    }
    peaks.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut centers: Vec<(f64, f64, f64)> = Vec::new();
    for (v, x, y) in peaks {
        let (fx, fy) = (x as f64, y as f64);
        // Compared squared, as the peaks: the root only for the distance kept.
        if centers.iter().all(|&(cx, cy, r)| {
            let apart = 0.9 * r.max(v);
            (fx - cx).powi(2) + (fy - cy).powi(2) >= apart * apart
        }) {
            centers.push((fx, fy, v));
            if centers.len() > 8 {
                return None;
            }
        }
    }
    // Pieces are of use when all could be discs or one could be round (see `judge`), which
    // their peaks' sizes alone can rule out: a bottle, a hand.
    let all_ball_sized = centers.iter().all(|c| (r_min..=r_max).contains(&c.2));
    let one_round = centers
        .iter()
        .any(|c| (ROUND_MIN_RADIUS * r_min..=r_max).contains(&c.2));
    if centers.is_empty() || !(all_ball_sized || one_round) {
        return None;
    }
    // Nearest circle boundary wins each pixel; outline pixels feed each part's circle fit.
    let mut parts = vec![PartSums::default(); centers.len()];
    let mut owner = vec![u8::MAX; w * h];
    // As many distances a pixel as the next power of two above the centres' count (most
    // regions have one or two), or three to eight in `f32` lanes at once.
    match centers.len() {
        1 => assign::<1>(mask, &centers, &mut parts, &mut owner),
        2 => assign::<2>(mask, &centers, &mut parts, &mut owner),
        #[cfg(target_arch = "x86_64")]
        _ if std::arch::is_x86_feature_detected!("avx") && w * w + h * h < 1 << 24 => {
            // SAFETY: the CPU has just been checked to support AVX; the box's diagonal is short
            // enough.
            unsafe { assign_lanes(mask, &centers, &mut parts, &mut owner) }
        }
        3 | 4 => assign::<4>(mask, &centers, &mut parts, &mut owner),
        _ => assign::<8>(mask, &centers, &mut parts, &mut owner),
    }
    let barred = bars(&owner, &d2, w, &centers);
    let (ox, oy) = (mask.origin.0 as f64 - 1.0, mask.origin.1 as f64 - 1.0);
    let out = parts
        .into_iter()
        .zip(&centers)
        .zip(barred)
        .map(|((sums, &(cx, cy, r)), bar)| {
            let mut part = judge(sums, (cx + ox, cy + oy), r, r_min, r_max);
            if bar {
                (part.disc, part.round) = (false, false);
            }
            part
        })
        .collect();
    Some(out)
}

/// Which pieces are a piece of a bar (see [`BAR_NECK`]): for each pair of pieces that meet, the
/// widest point of the region where they meet (the distance `d2`, squared, over the pixels of one
/// piece beside the other) against their peaks.
fn bars(owner: &[u8], d2: &[u32], w: usize, centers: &[(f64, f64, f64)]) -> Vec<bool> {
    let n = centers.len();
    let mut neck = vec![0u32; n * n];
    for (k, &o) in owner.iter().enumerate() {
        if o == u8::MAX {
            continue;
        }
        for j in [k + 1, k + w] {
            if let Some(&p) = owner.get(j)
                && p != u8::MAX
                && p != o
            {
                let (a, b) = (usize::from(o), usize::from(p));
                let v = d2[k].max(d2[j]);
                neck[a * n + b] = neck[a * n + b].max(v);
                neck[b * n + a] = neck[b * n + a].max(v);
            }
        }
    }
    (0..n)
        .map(|a| {
            (0..n).any(|b| {
                let (ra, rb) = (centers[a].2, centers[b].2);
                let narrower = ra.min(rb);
                neck[a * n + b] > 0
                    && (ra - rb).abs() <= BAR_PEAKS * ra.max(rb)
                    && f64::from(neck[a * n + b]).sqrt() >= BAR_NECK * narrower
            })
        })
        .collect()
}

/// Decide what one piece is, and refine its centre by a circle fit to its outline.
fn judge(sums: PartSums, peak: (f64, f64), r: f64, r_min: f64, r_max: f64) -> Part {
    let PartSums {
        moments,
        outline,
        count,
        inside,
    } = sums;
    let disc_area = std::f64::consts::PI * r * r;
    let disc = (r_min..=r_max).contains(&r)
        && (count as f64) >= 0.55 * disc_area
        && (inside as f64) >= 0.9 * count as f64;
    let fit = outline_circle(&outline, peak, r);
    let (on_circle, cover) = fit.map_or((0.0, 0.0), |f| (f.on_circle, f.cover));
    let (center, radius) = fit.map_or((peak, r), |f| (f.center, f.radius));
    Part {
        center,
        radius,
        moments,
        disc: disc && on_circle >= DISC_ON_CIRCLE && cover >= DISC_COVER,
        round: disc && on_circle >= DISC_ON_CIRCLE && cover >= ROUND_COVER && r >= ROUND_MIN_RADIUS * r_min,
    }
}

/// The most fits of [`outline_circle`]'s circle to its inliers.
const REFITS: usize = 4;

/// The circle through an outline, and how well the outline keeps to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutlineCircle {
    pub center: (f64, f64),
    pub radius: f64,
    /// Share of the outline's points within 8 % of the radius (or 1.5 px) of the circle.
    pub on_circle: f64,
    /// Share of the way round (10° sectors) those points cover.
    pub cover: f64,
}

/// The circle through `outline`: fitted, then fitted again to the points on the first circle
/// (an edge that is not the ball's, a neighbour's or whatever hides part of it, pulls the first
/// fit, not the second), and again to its own while that keeps as many (up to [`REFITS`] fits);
/// accepted only when it agrees with the expected `center` and radius `r` (within half of `r`: a
/// short arc can fit anything).
pub fn outline_circle(outline: &[(f64, f64)], center: (f64, f64), r: f64) -> Option<OutlineCircle> {
    let agrees = |&(c, fr): &((f64, f64), f64)| {
        (c.0 - center.0).hypot(c.1 - center.1) < 0.5 * r && (fr - r).abs() < 0.5 * r
    };
    // Within the band when the squared distance lies between the band's squared edges: no root
    // per point.
    let on = |(c, fr): ((f64, f64), f64)| {
        let tol = (0.08 * fr).max(1.5);
        let (inner, outer) = ((fr - tol).max(0.0).powi(2), (fr + tol).powi(2));
        outline.iter().filter(move |p| {
            let d2 = (p.0 - c.0).powi(2) + (p.1 - c.1).powi(2);
            (inner..=outer).contains(&d2)
        })
    };
    let first = fit_circle(outline).filter(agrees)?;
    let refit = |c| fit_circle(&on(c).copied().collect::<Vec<_>>()).filter(agrees);
    let mut circle = refit(first).unwrap_or(first);
    // Refitted to its own inliers again while that loses none (a ragged stretch, a hidden
    // part's edge pulls each fit less than the one before).
    let mut held = on(circle).count();
    for _ in 1..REFITS {
        let Some(next) = refit(circle) else { break };
        let now = on(next).count();
        if now < held || next == circle {
            break;
        }
        (circle, held) = (next, now);
    }
    let (c, fr) = circle;
    let mut sectors = [false; 36];
    let mut near = 0usize;
    for p in on((c, fr)) {
        near += 1;
        let a = (p.1 - c.1).atan2(p.0 - c.0).to_degrees().rem_euclid(360.0);
        sectors[(a / 10.0) as usize % 36] = true;
    }
    Some(OutlineCircle {
        center: c,
        radius: fr,
        on_circle: near as f64 / outline.len() as f64,
        cover: sectors.iter().filter(|&&s| s).count() as f64 / 36.0,
    })
}

/// Least-squares (Kåsa) circle through points: centre and radius.
pub fn fit_circle(points: &[(f64, f64)]) -> Option<((f64, f64), f64)> {
    if points.len() < 8 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (mx / n, my / n);
    let (mut suu, mut suv, mut svv, mut suuu, mut svvv, mut suvv, mut svuu) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y) in points {
        let (u, v) = (x - mx, y - my);
        suu += u * u;
        suv += u * v;
        svv += v * v;
        suuu += u * u * u;
        svvv += v * v * v;
        suvv += u * v * v;
        svuu += v * u * u;
    }
    let det = suu * svv - suv * suv;
    if det.abs() < 1e-9 {
        return None;
    }
    let (bu, bv) = (0.5 * (suuu + suvv), 0.5 * (svvv + svuu));
    let uc = (bu * svv - bv * suv) / det;
    let vc = (suu * bv - suv * bu) / det;
    let r = (uc * uc + vc * vc + (suu + svv) / n).sqrt();
    Some(((uc + mx, vc + my), r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[cfg(target_arch = "x86_64")]
    proptest! {
        /// The lanes hand every pixel to the centre the `f64` loop does, with the same sums:
        /// centres at whole pixels with radii the roots of whole numbers (as the peaks are),
        /// some of them mirror images of each other, so that pixels lie at equal distances.
        #[test]
        fn the_lanes_assign_as_the_plain_loop(
            (w, data) in (4usize..40, 4usize..40).prop_flat_map(|(w, h)| {
                (Just(w), prop::collection::vec(prop::bool::weighted(0.7), w * h))
            }),
            centers in prop::collection::vec((0usize..40, 0usize..40, 1u32..500), 3..=8),
            mirrored in any::<bool>(),
        ) {
            if !std::arch::is_x86_feature_detected!("avx") {
                return Ok(());
            }
            let mask = Mask { width: w, height: data.len() / w, origin: (3, 5), data };
            let mut centers: Vec<(f64, f64, f64)> = centers
                .iter()
                .map(|&(x, y, v)| ((x % w) as f64, (y % mask.height) as f64, f64::from(v).sqrt()))
                .collect();
            if mirrored {
                // The first centre's mirror image across the box's middle, of its radius.
                let (x, y, r) = centers[0];
                centers[1] = ((w - 1) as f64 - x, y, r);
            }
            let run = |lanes: bool| {
                let mut parts = vec![PartSums::default(); centers.len()];
                let mut owner = vec![u8::MAX; mask.data.len()];
                if lanes {
                    // SAFETY: the CPU has just been checked to support AVX; the box is small.
                    unsafe { assign_lanes(&mask, &centers, &mut parts, &mut owner) };
                } else {
                    assign::<8>(&mask, &centers, &mut parts, &mut owner);
                }
                (parts, owner)
            };
            prop_assert_eq!(run(true), run(false));
        }
    }

    /// A mask of discs (centre x, centre y, radius) on a `w` × `h` box.
    fn discs(w: usize, h: usize, discs: &[(f64, f64, f64)]) -> Mask {
        let data = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                discs.iter().any(|&(cx, cy, r)| (x - cx).hypot(y - cy) <= r)
            })
            .collect();
        Mask {
            width: w,
            height: h,
            origin: (0, 0),
            data,
        }
    }

    #[test]
    fn pieces_only_where_a_ball_could_be() {
        // Two touching balls of radius 15: two discs.
        let pair = split(
            &discs(80, 50, &[(22.0, 25.0, 15.0), (51.0, 25.0, 15.0)]),
            10.0,
            40.0,
        )
        .expect("two balls");
        assert_eq!(pair.len(), 2);
        assert!(pair.iter().all(|p| p.disc), "{pair:?}");
        // A blob wider than any ball (radius 60 > 40), a sliver thinner than the smallest, and
        // nothing at all: no pieces, without handing out a pixel.
        assert_eq!(split(&discs(130, 130, &[(65.0, 65.0, 60.0)]), 10.0, 40.0), None);
        assert_eq!(split(&discs(40, 40, &[(20.0, 20.0, 5.0)]), 10.0, 40.0), None);
        assert_eq!(split(&discs(20, 20, &[]), 10.0, 40.0), None);
    }

    #[test]
    fn a_bar_is_no_row_of_balls_and_its_round_end_no_ball() {
        // A capsule of radius 14, 110 px long (a screwdriver's handle): its end caps are as round
        // as balls pressed against something, but the bar never narrows between its pieces.
        let (w, h) = (160usize, 40usize);
        let data = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64, (k / w) as f64);
                let along = x.clamp(25.0, 135.0);
                (x - along).hypot(y - 20.0) <= 14.0
            })
            .collect();
        let bar = Mask {
            width: w,
            height: h,
            origin: (0, 0),
            data,
        };
        let parts = split(&bar, 10.0, 40.0).expect("pieces");
        assert!(parts.len() >= 2, "{parts:?}");
        assert!(parts.iter().all(|p| !p.disc && !p.round), "{parts:?}");
        // Three balls of that radius in a row, touching: three discs.
        let row = discs(
            100,
            40,
            &[(20.0, 20.0, 14.0), (48.0, 20.0, 14.0), (76.0, 20.0, 14.0)],
        );
        let parts = split(&row, 10.0, 40.0).expect("three balls");
        assert_eq!(parts.len(), 3);
        assert!(parts.iter().all(|p| p.disc), "{parts:?}");
    }

    #[test]
    fn circle_fit_recovers_centre_and_radius() {
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.1; // a 4-radian arc only
                (10.0 + 7.0 * a.cos(), -3.0 + 7.0 * a.sin())
            })
            .collect();
        let ((x, y), r) = fit_circle(&pts).unwrap();
        assert!((x - 10.0).abs() < 1e-9 && (y + 3.0).abs() < 1e-9 && (r - 7.0).abs() < 1e-9);
    }

    #[test]
    fn the_outline_circle_keeps_to_the_arc_not_to_what_hides_the_rest() {
        // A ball r = 30 at (100, 100), its lower right hidden behind a ragged edge that cuts
        // 10 px into it (one point a pixel, as a traced outline has): 78 % of the outline is arc.
        let mut outline = Vec::new();
        for k in 0..360 {
            let a = f64::from(k).to_radians();
            let hidden = (20..110).contains(&k);
            let r = if hidden {
                20.0 + 3.0 * f64::from(k % 3)
            } else {
                30.0
            };
            let step = if hidden { 2 } else { 1 };
            if k % step == 0 {
                outline.push((100.0 + r * a.cos(), 100.0 + r * a.sin()));
            }
        }
        let arc = outline
            .iter()
            .filter(|p| ((p.0 - 100.0).hypot(p.1 - 100.0) - 30.0).abs() < 0.01)
            .count() as f64
            / outline.len() as f64;
        let fit = outline_circle(&outline, (98.0, 97.0), 27.0).unwrap();
        // Fitted once more to the first fit's inliers only (that fit pulled in towards the hidden
        // part), the circle stays 0.7 px off and 0.4 px small.
        assert!(
            (fit.center.0 - 100.0).hypot(fit.center.1 - 100.0) < 0.1,
            "{fit:?}"
        );
        assert!((fit.radius - 30.0).abs() < 0.1, "{fit:?}");
        assert!(fit.on_circle >= arc - 0.01, "{fit:?} vs {arc}");
    }
}

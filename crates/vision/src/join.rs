//! A ball parted by something thin lying across it (a bench's cable, a wire): each piece alone
//! is too small, too thin or of no ball's shape, and no growing reaches across the dark strip
//! between them. Two such pieces of neighbouring classes side by side are closed (dilated, then
//! eroded, by a disc as wide as the strip may be) and judged once more as one region.

use std::f64::consts::PI;

use crate::detect::Detector;
use crate::detections::{Ball, RejectReason};
use crate::distance::near_background;
use crate::findings::Findings;
use crate::judge::Pass;
use crate::region_color::Frame;
use crate::regions::{Component, Mask, Run, components};
use crate::split::outline_circle;
use crate::table::keeps_to_circles;

/// The strip between two pieces is closed by a disc of this share of the radius their common
/// box gives (the ball's: its two sides span it): a strip up to 0.6 of it wide (a 4 mm cable across a 24 mm ball is a third of its radius, its
/// blurred edges included; the cable across the cork bench's orange ball 9–12 px at r 31 px).
const CLOSING: f64 = 0.3;

/// A piece smaller than this share of the smallest ball's area is a speck, not a ball's part:
/// it is left as it is rather than closed with its neighbours.
const MIN_PIECE: f64 = 0.15;

/// The closing may add this share of the pieces' area at most: a strip across a ball, not the
/// space between two things.
const MAX_ADDED: f64 = 0.5;

/// A region that is no ball for its size or shape alone, and the entry of the frame's
/// rejections that says so (dropped when it turns out to be a ball's piece); a part lifted off a
/// table and not judged (see `Detector::lift`) has none. Or a ball found whose
/// outline is less round than a whole ball's ([`Piece::cut`]), and its index among the balls.
pub(crate) struct Piece {
    pub region: Component,
    pub reason: Option<usize>,
    pub ball: Option<usize>,
}

/// A ball found less round than this may have a sliver cut off by a cable (a whole ball's
/// smoothed outline gives 0.9 and more; the shape test lets 0.74 pass).
const CUT_BELOW: f64 = 0.88;

impl Piece {
    /// Whether `ball`, found in a region of `pass`, may be a ball with a sliver cut off it.
    pub fn cut(ball: &Ball, pass: Pass) -> bool {
        matches!(pass, Pass::Whole | Pass::Class | Pass::Lifted)
            && !ball.partial
            && ball.circularity < CUT_BELOW
    }

    /// Whether `n` pixels are of a piece's size: at least a speck's area, no larger than a ball.
    pub fn sized(n: f64, [r_min, r_max]: [f64; 2]) -> bool {
        n >= MIN_PIECE * PI * r_min * r_min && n <= PI * r_max * r_max
    }

    /// Whether region `c`, rejected for `why` (none for a lifted part not judged), may be a
    /// ball's piece: at least a speck's area, no larger than a ball, and no ball for its size or
    /// shape alone.
    pub fn may_be(c: &Component, why: Option<&RejectReason>, radius_px: [f64; 2]) -> bool {
        Piece::sized(c.moments.n, radius_px)
            && why.is_none_or(|why| {
                matches!(
                    why,
                    RejectReason::TooSmall { .. }
                        | RejectReason::TooThin { .. }
                        | RejectReason::Elongated { .. }
                        | RejectReason::NotCircular { .. }
                        | RejectReason::Sparse { .. }
                )
            })
    }
}

/// The least share of a joined region's outline on its circle, less than a lifted piece's
/// (`table::LIFTED_ON_CIRCLE`): the closing bridged it where the cable crossed, off the circle,
/// and the ball's rim beside the cable is in its shade (the cork bench's orange ball: 0.60 as
/// given, 0.58 at ¾ its size). A square closed across a strip keeps about 0.4 of its outline
/// to one circle.
const JOINED_ON_CIRCLE: f64 = 0.55;

/// Two pieces fill at least this share of their common box: a disc fills π/4 of it, less the
/// strip across it (a third of it at most, by [`MAX_ADDED`]).
const MIN_FILL: f64 = 0.5;

/// The share of region `c`'s smoothed outline on the circle fitted to it (0 when none fits).
fn roundness(c: &Component) -> f64 {
    let r = (c.moments.n / PI).sqrt();
    outline_circle(&Mask::of(c).smoothed().outline(), c.moments.centroid(), r)
        .map_or(0.0, |fit| fit.on_circle)
}

/// Pieces closer than this (px) are two classes of one region, or one region's fringe, not two
/// sides of something lying across a ball.
const MIN_GAP: u32 = 2;

/// Whether a pixel of `runs` lies within [`MIN_GAP`] (in either axis) of a set pixel of `mask`.
fn touches(mask: &Mask, runs: &[Run]) -> bool {
    let (ox, oy) = (mask.origin.0 as i64 - 1, mask.origin.1 as i64 - 1);
    let (w, h) = (mask.width as i64, mask.height as i64);
    let g = MIN_GAP as i64;
    runs.iter().any(|r| {
        let (x0, x1) = ((r.x0 as i64 - ox - g).max(0), (r.x1 as i64 - ox + g).min(w));
        (r.y as i64 - oy - g..=r.y as i64 - oy + g)
            .filter(|y| x0 < x1 && (0..h).contains(y))
            .any(|y| mask.data[(y * w + x0) as usize..(y * w + x1) as usize].contains(&true))
    })
}

/// `mask` closed by a disc of `radius`: grown by it, then eroded by it. A gap narrower than the
/// disc is filled; the outline elsewhere stays where it was (a ball is convex). The border stays
/// unset (it may be the frame's edge).
pub(crate) fn closed(mask: &Mask, radius: f64) -> Mask {
    let unset = mask.with(mask.data.iter().map(|&set| !set).collect());
    // An unset pixel within the disc of a set one is grown into.
    let grown = mask.with(
        mask.data
            .iter()
            .zip(near_background(&unset, radius))
            .map(|(&set, near)| set || near)
            .collect(),
    );
    let shrunk = near_background(&grown, radius);
    let (w, h) = (mask.width, mask.height);
    let mut data: Vec<bool> = mask
        .data
        .iter()
        .zip(&shrunk)
        .map(|(&set, &near)| set || !near)
        .collect();
    // The border unset, by its rows and columns (not a division a pixel).
    for (y, row) in data.chunks_exact_mut(w.max(1)).enumerate() {
        if y == 0 || y + 1 == h {
            row.fill(false);
        } else {
            row[0] = false;
            row[w - 1] = false;
        }
    }
    mask.with(data)
}

impl Detector {
    /// Join pairs of the frame's pieces that close into one ball: the ball goes to `balls` (or
    /// takes the place of the one found of them), the pieces' entries leave `rejected`. A piece
    /// joins one other at most.
    pub(crate) fn join(&self, frame: &Frame, found: &mut Findings) {
        let mut pieces = std::mem::take(&mut found.pieces);
        let Findings {
            balls,
            rejected,
            undecided,
            ..
        } = found;
        let r_max = frame.filter.radius_px[1];
        // The widest strip any pair may close: the sweep below stops at it.
        let widest = 2.0 * CLOSING * r_max * std::f64::consts::SQRT_2;
        pieces.sort_by_key(|p| p.region.bbox[0]);
        let mut dropped = Vec::new();
        let mut used = vec![false; pieces.len()];
        for i in 0..pieces.len() {
            if used[i] {
                continue;
            }
            let a = &pieces[i].region;
            let a_end = (a.bbox[0] + a.bbox[2]) as f64;
            for j in i + 1..pieces.len() {
                let b = &pieces[j].region;
                if b.bbox[0] as f64 > a_end + widest {
                    break;
                }
                // A ball found joins a piece, not another ball.
                let found = match (pieces[i].ball, pieces[j].ball) {
                    (Some(k), None) => Some((k, a)),
                    (None, Some(k)) => Some((k, b)),
                    (None, None) => None,
                    (Some(_), Some(_)) => continue,
                };
                if used[j] || !(a.class == b.class || self.table.joinable(a.class, b.class)) {
                    continue;
                }
                let Some(whole) = self.close(frame, a, b) else {
                    continue;
                };
                // Judged alone: a ball whose colour the frame's others decide waits with the
                // rest; the closed region's pieces are none of the pairs' (they were taken
                // before joining began).
                let mut alone = self.judged_alone(frame, &whole, Pass::Joined);
                undecided.append(&mut alone.undecided);
                let Ok([ball]) = <[Ball; 1]>::try_from(alone.balls) else {
                    continue;
                };
                // A ball found is replaced only by one more of whose outline keeps to its
                // circle: the cable's straight edge is gone, where a speck beside it would
                // have left a bump.
                match found {
                    Some((_, region)) if roundness(&whole) <= roundness(region) => continue,
                    Some((k, _)) => balls[k] = ball,
                    None => balls.push(ball),
                }
                used[i] = true;
                used[j] = true;
                dropped.extend([pieces[i].reason, pieces[j].reason].into_iter().flatten());
                break;
            }
        }
        let mut k = 0;
        rejected.retain(|_| {
            k += 1;
            !dropped.contains(&(k - 1))
        });
    }

    /// Pieces `a` and `b` closed into one region, if they close into one as round as a ball
    /// lifted off a table (for the judge to judge).
    pub(crate) fn close(&self, frame: &Frame, a: &Component, b: &Component) -> Option<Component> {
        let [r_min, r_max] = frame.filter.radius_px;
        let n = a.moments.n + b.moments.n;
        if n < PI * r_min * r_min {
            return None;
        }
        let ([ax, ay, aw, ah], [bx, by, bw, bh]) = (a.bbox, b.bbox);
        let gap = |a0: u32, a1: u32, b0: u32, b1: u32| (a0.max(b0) as f64 - a1.min(b1) as f64).max(0.0);
        let (gx, gy) = (gap(ax, ax + aw, bx, bx + bw), gap(ay, ay + ah, by, by + bh));
        let (x0, y0) = (ax.min(bx), ay.min(by));
        let (x1, y1) = ((ax + aw).max(bx + bw), (ay + ah).max(by + bh));
        // Two sides of one disc: their box is the disc's, nearly square and filled as a disc
        // less a strip is.
        let (long, short) = ((x1 - x0).max(y1 - y0) as f64, (x1 - x0).min(y1 - y0) as f64);
        let radius = CLOSING * long / 2.0;
        if gx.hypot(gy) > 2.0 * radius
            || long > 2.0 * r_max
            || short < 2.0 * r_min - 2.0
            || long > frame.filter.max_aspect_ratio * short
            || n < MIN_FILL * long * short
        {
            return None;
        }
        // Room for the disc around the pieces, so that growing never meets the box's border.
        let margin = radius.ceil() as u32 + 2;
        let (mx0, my0) = (x0.saturating_sub(margin), y0.saturating_sub(margin));
        let mx1 = (x1 + margin).min(frame.width as u32);
        let my1 = (y1 + margin).min(frame.height as u32);
        let (mw, mh) = ((mx1 - mx0) as usize, (my1 - my0) as usize);
        let mut mask = Mask {
            width: mw + 2,
            height: mh + 2,
            origin: (mx0, my0),
            data: vec![false; (mw + 2) * (mh + 2)],
        };
        mask.fill(&a.runs);
        if touches(&mask, &b.runs) {
            return None;
        }
        mask.fill(&b.runs);
        let class = if a.moments.n >= b.moments.n {
            a.class
        } else {
            b.class
        };
        let runs = closed(&mask, radius).runs(class);
        let (one, _) = components(&runs, 1, |p, q| p == q);
        let Ok([whole]) = <[Component; 1]>::try_from(one) else {
            return None;
        };
        // Round as a ball lifted off a table is (a square or a cable's bend, closed, is not).
        if whole.moments.n > (1.0 + MAX_ADDED) * n
            || !keeps_to_circles(&whole, [r_min, r_max], JOINED_ON_CIRCLE)
        {
            return None;
        }
        Some(whole)
    }
}

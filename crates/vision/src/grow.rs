//! A ball lit from one side: its lit half is a region of its class, its dark half falls below
//! the class's floors. The region is grown into the pixels beside it of the class's hue at half
//! its floors (hysteresis, as an edge detector keeps weak edges that touch strong ones), for the
//! judge to judge again.

use std::f64::consts::PI;

use crate::detect::Detector;
use crate::detections::RejectReason;
use crate::join::closed;
use crate::judge::Pass;
use crate::region_color::Frame;
use crate::regions::{Component, Mask, components};
use crate::shape::pixels_of;
use crate::verdict::{Part, Verdict};

/// A region is grown when it is at least this share of the smallest ball's area (a half-moon
/// of it is a half), fills its box as a half disc does (π/4; at least this share), and its box is
/// no longer than this across its width: a half-moon, not a cable's piece or a speck.
const GROW_MIN_AREA: f64 = 0.3;
const GROW_MIN_FILL: f64 = 0.6;
const GROW_MAX_ASPECT: f64 = 2.2;

/// Growing stops, and the region is left as it was, when it reaches this many times its area:
/// a ball's dark half doubles its lit half at most; more is the table or a shadow of its hue.
const GROW_MAX: f64 = 3.0;

/// A grown region is closed by a disc of this share of the smallest ball's radius before it is
/// judged: its dark side's pixels pass the half floors unevenly, and the inlets they leave in its
/// outline make a round ball look less round (the cork bench's large green ball under a warmer
/// light: circularity 0.68 grown, 0.82 closed).
const GROW_CLOSING: f64 = 0.2;

impl Detector {
    /// Grow region `c` (rejected as too small, too thin or of no ball's shape) into the pixels
    /// beside it that are its class's at half the floors, and judge the grown region once more
    /// (a grown region is not grown again). The grown region to judge, or `why` given back when
    /// `c` is no lit half of a ball beside its dark one.
    pub(crate) fn grow(&self, frame: &Frame, c: &Component, why: &RejectReason) -> Verdict {
        let declined = || Verdict::Rejected(why.clone());
        let r_min = frame.filter.radius_px[0];
        let [x0, y0, w, h] = c.bbox;
        let (long, short) = (w.max(h) as f64, w.min(h).max(1) as f64);
        let n = c.moments.n;
        if n < GROW_MIN_AREA * PI * r_min * r_min
            || n < GROW_MIN_FILL * long * short
            || long > GROW_MAX_ASPECT * short
        {
            return declined();
        }
        // A pixel it would grow into.
        let weak = |x: u32, y: u32| {
            let [r, g, b] = frame.balanced(x, y);
            self.table.bands().weakly(c.class, r, g, b)
        };
        // Its dark side lies beside it: a fifth of its rows' ends at least are next to such a
        // pixel (two tests a row, where the growing costs a search of its box).
        let width = frame.width as u32;
        let ends = c
            .runs
            .iter()
            .filter(|r| (r.x0 > 0 && weak(r.x0 - 1, r.y)) || (r.x1 < width && weak(r.x1, r.y)))
            .count();
        if 5 * ends < c.runs.len() {
            return declined();
        }
        // The box it may grow into: its own, a ball's diameter beyond it on every side, as a
        // mask (with its border) whose pixel (1, 1) is image pixel (`bx0`, `by0`).
        let reach = long.ceil() as u32;
        let (bx0, by0) = (x0.saturating_sub(reach), y0.saturating_sub(reach));
        let bx1 = (x0 + w + reach).min(width);
        let by1 = (y0 + h + reach).min(frame.height as u32);
        let mut grown = Mask {
            width: (bx1 - bx0) as usize + 2,
            height: (by1 - by0) as usize + 2,
            origin: (bx0, by0),
            data: Vec::new(),
        };
        grown.data = vec![false; grown.width * grown.height];
        let at = |x: u32, y: u32| (y - by0 + 1) as usize * grown.width + (x - bx0 + 1) as usize;
        let mut queue: Vec<(u32, u32)> = pixels_of(&c.runs).collect();
        for &(x, y) in &queue {
            grown.data[at(x, y)] = true;
        }
        let limit = (GROW_MAX * n) as usize;
        let mut head = 0;
        while head < queue.len() {
            let (x, y) = queue[head];
            head += 1;
            let around = [
                (x.wrapping_sub(1), y),
                (x + 1, y),
                (x, y.wrapping_sub(1)),
                (x, y + 1),
            ];
            for (nx, ny) in around {
                if !(bx0..bx1).contains(&nx) || !(by0..by1).contains(&ny) || grown.data[at(nx, ny)] {
                    continue;
                }
                if weak(nx, ny) {
                    grown.data[at(nx, ny)] = true;
                    queue.push((nx, ny));
                    if queue.len() > limit {
                        return declined();
                    }
                }
            }
        }
        if (queue.len() as f64) < 1.2 * n {
            return declined();
        }
        // The dark side passes the half floors unevenly: its inlets are closed before judging.
        let runs = closed(&grown, GROW_CLOSING * r_min).runs(c.class);
        let Some(grown) = components(&runs, 1, |a, b| a == b)
            .0
            .into_iter()
            .max_by(|a, b| a.moments.n.total_cmp(&b.moments.n))
        else {
            return declined();
        };
        Verdict::Pieces(vec![Part::Judge(grown, Pass::Grown)])
    }
}

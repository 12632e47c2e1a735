//! A ball lit from one side: its lit half is a region of its class, its dark half falls below
//! the class's floors. The region is grown into the pixels beside it of the class's hue at half
//! its floors (hysteresis, as an edge detector keeps weak edges that touch strong ones), and
//! judged again.

use std::f64::consts::PI;

use crate::detect::{Detector, Pass};
use crate::detections::{Ball, Rejected};
use crate::region_color::Frame;
use crate::regions::{Component, Run, components};

/// A region is grown when it is at least this share of the smallest ball's area (a half-moon
/// of it is a half), fills its box as a half disc does (π/4; at least this share), and its box is
/// no longer than this across its width: a half-moon, not a cable's piece or a speck.
const GROW_MIN_AREA: f64 = 0.3;
const GROW_MIN_FILL: f64 = 0.6;
const GROW_MAX_ASPECT: f64 = 2.2;

/// Growing stops, and the region is left as it was, when it reaches this many times its area:
/// a ball's dark half doubles its lit half at most; more is the table or a shadow of its hue.
const GROW_MAX: f64 = 3.0;

impl Detector {
    /// Grow region `c` (rejected as too small, too thin or of no ball's shape) into the pixels
    /// beside it that are its class's at half the floors, and judge the grown region once more
    /// (a grown region is not grown again). Whether a ball was found.
    pub(crate) fn grow(
        &self,
        frame: &Frame,
        c: &Component,
        balls: &mut Vec<Ball>,
        rejected: &mut Vec<Rejected>,
    ) -> bool {
        let r_min = frame.filter.radius_px[0];
        let [x0, y0, w, h] = c.bbox;
        let (long, short) = (w.max(h) as f64, w.min(h).max(1) as f64);
        let n = c.moments.n;
        if n < GROW_MIN_AREA * PI * r_min * r_min
            || n < GROW_MIN_FILL * long * short
            || long > GROW_MAX_ASPECT * short
        {
            return false;
        }
        // Its dark side lies beside it: a fifth of its rows' ends at least are next to a pixel
        // it would grow into (two tests a row, where the growing costs a search of its box).
        let weak_at = |x: i64, y: u32| {
            (0..frame.width as i64).contains(&x) && {
                let i = (y as usize * frame.width + x as usize) * 3;
                let (r, g, b) = frame.wb.apply(frame.rgb[i], frame.rgb[i + 1], frame.rgb[i + 2]);
                self.table.weakly(c.class, r, g, b)
            }
        };
        let ends = c
            .runs
            .iter()
            .filter(|r| weak_at(i64::from(r.x0) - 1, r.y) || weak_at(i64::from(r.x1), r.y))
            .count();
        if 5 * ends < c.runs.len() {
            return false;
        }
        // The box it may grow into: its own, a ball's diameter beyond it on every side.
        let reach = long.ceil() as i64;
        let (bx0, by0) = ((x0 as i64 - reach).max(0), (y0 as i64 - reach).max(0));
        let bx1 = (i64::from(x0 + w) + reach).min(frame.width as i64);
        let by1 = (i64::from(y0 + h) + reach).min(frame.height as i64);
        let (bw, bh) = ((bx1 - bx0) as usize, (by1 - by0) as usize);
        let mut inside = vec![false; bw * bh];
        let mut queue: Vec<(usize, usize)> = Vec::new();
        for r in &c.runs {
            for x in r.x0..r.x1 {
                let (u, v) = ((i64::from(x) - bx0) as usize, (i64::from(r.y) - by0) as usize);
                inside[v * bw + u] = true;
                queue.push((u, v));
            }
        }
        let limit = (GROW_MAX * n) as usize;
        let mut count = queue.len();
        let mut head = 0;
        while head < queue.len() {
            let (u, v) = queue[head];
            head += 1;
            let around = [
                (u.wrapping_sub(1), v),
                (u + 1, v),
                (u, v.wrapping_sub(1)),
                (u, v + 1),
            ];
            for (nu, nv) in around {
                if nu >= bw || nv >= bh || inside[nv * bw + nu] {
                    continue;
                }
                let (x, y) = (bx0 as usize + nu, by0 as usize + nv);
                let i = (y * frame.width + x) * 3;
                let (r, g, b) = frame.wb.apply(frame.rgb[i], frame.rgb[i + 1], frame.rgb[i + 2]);
                if self.table.weakly(c.class, r, g, b) {
                    inside[nv * bw + nu] = true;
                    queue.push((nu, nv));
                    count += 1;
                    if count > limit {
                        return false;
                    }
                }
            }
        }
        if (count as f64) < 1.2 * n {
            return false;
        }
        let mut runs = Vec::new();
        for v in 0..bh {
            let row = &inside[v * bw..(v + 1) * bw];
            let mut u = 0;
            while u < bw {
                if !row[u] {
                    u += 1;
                    continue;
                }
                let start = u;
                while u < bw && row[u] {
                    u += 1;
                }
                runs.push(Run {
                    y: (by0 as usize + v) as u32,
                    x0: (bx0 as usize + start) as u32,
                    x1: (bx0 as usize + u) as u32,
                    class: c.class,
                });
            }
        }
        let Some(grown) = components(&runs, 1, |a, b| a == b)
            .0
            .into_iter()
            .max_by(|a, b| a.moments.n.total_cmp(&b.moments.n))
        else {
            return false;
        };
        // Judged apart: a grown region that is no ball leaves only the region's own reason.
        let (mut found, mut why) = (Vec::new(), Vec::new());
        self.evaluate(frame, &grown, &mut found, &mut why, Pass::Grown);
        if found.is_empty() {
            return false;
        }
        balls.append(&mut found);
        rejected.append(&mut why);
        true
    }
}

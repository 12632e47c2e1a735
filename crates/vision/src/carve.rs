//! Touching balls carved apart: a region whose pieces are each a disc of a ball's size is cut into
//! them, each with its pixels' vote, and what is left of it rejected (and kept, when it may be a
//! ball's piece, to be joined).

use crate::config::BallFilter;
use crate::detect::Detector;
use crate::detections::RejectReason;
use crate::distance::opened;
use crate::join::Piece;
use crate::region_color::{Frame, vote};
use crate::regions::{Component, Mask, Moments, components, runs_where};
use crate::shape::{pixels_of, split_ball};
use crate::split::{self, split};
use crate::verdict::{Candidate, Part, Verdict};

impl Detector {
    /// Several balls touching look large, elongated or pinched: carve region `c` into `parts`
    /// when every piece is a disc of a ball's size. A ball pressed against something else (a bin)
    /// is kept when its piece is round; the rest is rejected with the region's reason `why`, and
    /// kept to be joined when it may be a ball's piece. `why` given back when `c` is not carved
    /// (it is left whole).
    pub(crate) fn carve(
        &self,
        frame: &Frame,
        c: &Component,
        parts: Vec<split::Part>,
        why: &RejectReason,
    ) -> Verdict {
        let (all_discs, pieces) = (parts.iter().all(|p| p.disc), parts.len());
        if !(all_discs || parts.iter().any(|p| p.round)) {
            return Verdict::Rejected(why.clone());
        }
        let mut rest = Moments::default();
        let (mut kept, mut carved) = (Vec::new(), Vec::new());
        for p in parts {
            if !(all_discs || p.round) {
                rest.merge(&p.moments);
            } else if !self.config().filter.in_roi(p.center) {
                carved.push(Part::Rejected(p.moments, RejectReason::OutsideRoi));
            } else {
                kept.push((p.center, p.radius));
                let (cx, cy, r2) = (p.center.0, p.center.1, p.radius * p.radius);
                let inside = pixels_of(&c.runs)
                    .filter(|&(x, y)| (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r2)
                    .map(|(x, y)| frame.pixel(x, y));
                carved.push(Part::Ball(Box::new(Candidate {
                    ball: split_ball(c, &p, pieces > 1),
                    vote: vote(frame, &self.table, inside),
                    moments: p.moments,
                })));
            }
        }
        if rest.n > 0.0 {
            carved.push(Part::Rejected(rest, why.clone()));
            // A rest no larger than a ball may be a ball's piece (a bin's rest is far larger).
            if !kept.is_empty() && Piece::sized(rest.n, frame.filter.radius_px) {
                carved.extend(self.rest(frame, c, &kept).into_iter().map(Part::Keep));
            }
        }
        Verdict::Pieces(carved)
    }

    /// The parts of region `c` outside the balls carved out of it (`kept`: centre, radius) that
    /// may be pieces to be joined (see `join`): a ball that touches another and that a cable
    /// parts leaves its half beside the other ball there.
    fn rest(&self, frame: &Frame, c: &Component, kept: &[((f64, f64), f64)]) -> Vec<Component> {
        let outside = |x: u32, y: u32| {
            let (fx, fy) = (x as f64, y as f64);
            kept.iter()
                .all(|&((cx, cy), r)| (fx - cx).powi(2) + (fy - cy).powi(2) > (r + 1.0).powi(2))
        };
        let runs = runs_where(&c.runs, |r| (r.x0..r.x1).map(move |x| outside(x, r.y)));
        let noise = frame.filter.noise_area_px.max(1);
        components(&runs, noise, |a, b| self.table.joinable(a, b))
            .0
            .into_iter()
            .filter(|part| Piece::may_be(part, None, frame.filter.radius_px))
            .collect()
    }

    /// The pieces of a region that failed the shape tests (see [`split`]). One piece is judged
    /// again on the outline opened by a third of the smallest ball: sensor noise in a dark frame
    /// (amplified by the white balance) frays a single ball's edge with speckles. Several pieces
    /// are not: opening would cut a bin's faces apart into disc-like blobs.
    pub(crate) fn pieces(&self, f: &BallFilter, smooth: &Mask) -> Option<Vec<split::Part>> {
        let [r_min, r_max] = f.radius_px;
        match split(smooth, r_min, r_max) {
            Some(one) if one.len() == 1 => split(&opened(smooth, (r_min / 3.0).max(1.5)), r_min, r_max)
                .filter(|p| p.len() == 1)
                .or(Some(one)),
            several => several,
        }
    }
}

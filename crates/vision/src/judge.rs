//! The judge: each region of ball material found in a frame judged a ball (or several touching),
//! or handed to the strategy its failure calls for — lifted off a table of its hue, grown into
//! its shaded half, carved into touching balls, kept as a piece to join across a cable — or
//! rejected with why. What it finds goes to the frame's `Findings`.

use std::f64::consts::{PI, SQRT_2};

use crate::config::BallFilter;
use crate::detect::Detector;
use crate::detections::{Ball, RejectReason};
use crate::findings::Findings;
use crate::region_color::{Frame, vote};
use crate::regions::{Component, Mask, Moments, Run, components, holes};
use crate::shape::{
    could_be_touching_balls, could_hold_a_ball, edge_cut_ball, located_by_outline, region_ball, rows_across,
    shape_failure,
};
use crate::verdict::{Candidate, Part, Verdict};

/// Which pass judges a region: a connected region as found (its classes may be mixed), one
/// class's part of it, or a piece lifted off the table (see `Detector::lift`) or of
/// a table already searched whole: neither is lifted again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Pass {
    Whole,
    Class,
    Lifted,
    /// A region grown into its class's dark side (see `Detector::grow`): not grown or lifted
    /// again.
    Grown,
    /// Two pieces of one ball parted by something thin across it, closed into one (see
    /// `Detector::join`): neither grown nor lifted.
    Joined,
}

/// A region this many times a largest ball's area is rejected from its box alone, never carved
/// (carving a table-sized region costs a distance transform of its box, a third of a frame's
/// pass at 1080p): three of the largest balls touching, a dozen balls of the usual size (the
/// radius range's top is about twice a ball's), more than a sort ever has side by side.
const CHEAP_TOO_LARGE: f64 = 3.0;

/// The rows a region must have, as a share of the smallest ball's radius (see
/// `Detector::cheap_rejection`): at least this many spanning this far.
const ROWS_ACROSS: f64 = 1.6;

/// Whether a region rejected for `why` is searched for balls lifted off it by saturation: a
/// ball joined to a table of its hue makes a region too large or of no ball's shape (a strip
/// of table beside it). A lifted piece is not lifted again.
fn lifts(pass: Pass, why: &RejectReason) -> bool {
    !matches!(pass, Pass::Lifted | Pass::Grown | Pass::Joined)
        && matches!(
            why,
            RejectReason::TooLarge { .. }
                | RejectReason::Elongated { .. }
                | RejectReason::NotCircular { .. }
                | RejectReason::Sparse { .. }
        )
}

/// Whether a region of `pass` rejected for `why` is grown into its class's dark side (see
/// `Detector::grow`): one too small, too thin or of no ball's shape, neither a grown region nor a
/// piece lifted off a table (the table around it is of its hue). One too large for a ball grown
/// larger is no ball either.
fn grows(pass: Pass, why: &RejectReason) -> bool {
    matches!(pass, Pass::Whole | Pass::Class) && !matches!(why, RejectReason::TooLarge { .. })
}

/// Whether region `c`, judged in `pass`, is of several classes as found.
fn mixed(c: &Component, pass: Pass) -> bool {
    pass == Pass::Whole && c.runs.iter().any(|r| r.class != c.class)
}

impl Detector {
    /// Judge region `c`: a ball (or several touching), or rejected with why. A region of several
    /// classes that is no ball as a whole is judged again class by class (`by_class`): a ball
    /// that touches a bin of the neighbouring colour is one region with it, and apart from it a
    /// ball again. Each strategy's verdict is settled here (see `Detector::settle`).
    pub(crate) fn evaluate(&self, frame: &Frame, c: &Component, found: &mut Findings, pass: Pass) {
        let f = frame.filter;
        let [r_min, r_max] = f.radius_px;
        let (min_area, max_area) = (PI * r_min * r_min, PI * r_max * r_max);
        if !self.config().filter.in_roi(c.moments.centroid()) {
            return self.reject(frame, (c, &c.moments), pass, RejectReason::OutsideRoi, found);
        }
        if let Some(why) = self.cheap_rejection(f, c, pass) {
            if matches!(why, RejectReason::TooLarge { .. }) {
                return self.no_ball(frame, (c, &c.moments), pass, why, found);
            }
            return self.grow_or_reject(frame, (c, &c.moments), pass, why, found);
        }
        let (mask, moments) = self.holes_filled(frame, c);
        if moments.n < min_area {
            let why = RejectReason::TooSmall {
                area_px: moments.n,
                min_px: min_area,
            };
            return self.reject(frame, (c, &moments), pass, why, found);
        }
        let mixed = mixed(c, pass);
        // Too large or too long, and no touching balls: the reason needs no outline, so a cable's
        // piece is not smoothed and traced for nothing.
        let may_split =
            f.split_touching && moments.n >= 1.5 * min_area && could_be_touching_balls(&c.runs, 1.6 * r_min);
        let size = (frame.width as u32, frame.height as u32);
        // A ball cut by the frame's edge fails the shape tests for being cut, not for its shape.
        let cut_by_edge = |why: &RejectReason, ball: &Ball, smooth: &Mask| match why {
            RejectReason::Elongated { .. }
            | RejectReason::NotCircular { .. }
            | RejectReason::Sparse { .. } => edge_cut_ball(ball, smooth, size, f.radius_px),
            _ => None,
        };
        let candidate = |ball: Ball| {
            let vote = vote(frame, &self.table, frame.runs_pixels(&c.runs));
            Verdict::Ball(Box::new(Candidate { ball, vote, moments }))
        };
        if !may_split
            && let Some(why @ (RejectReason::TooLarge { .. } | RejectReason::Elongated { .. })) =
                shape_failure(f, max_area, &region_ball(c, &moments, f64::NAN))
        {
            if !mixed {
                let smooth = mask.smoothed();
                if let Some(ball) = cut_by_edge(&why, &region_ball(c, &moments, smooth.perimeter()), &smooth)
                {
                    return self.settle(frame, (c, &moments), pass, candidate(ball), found);
                }
            }
            return self.no_ball(frame, (c, &moments), pass, why, found);
        }
        // Measured on a majority-smoothed outline: sensor noise at a dim limb makes the raw outline
        // ragged and its perimeter long, which would make a ball look less round than it is.
        let smooth = mask.smoothed();
        let ball = region_ball(c, &moments, smooth.perimeter());
        let Some(why) = shape_failure(f, max_area, &ball) else {
            // Round enough even though the frame's edge cuts it: its circle, not its centroid.
            let ball = edge_cut_ball(&ball, &smooth, size, f.radius_px)
                .unwrap_or_else(|| located_by_outline(ball, &smooth));
            return self.settle(frame, (c, &moments), pass, candidate(ball), found);
        };
        // A lone ball's outline frayed by a dark frame's noise is not round either: its piece is
        // judged on the opened outline (see `pieces`).
        let frayed = matches!(why, RejectReason::NotCircular { .. }) && ball.fill_ratio >= f.min_fill_ratio;
        if (may_split || frayed)
            && let Some(parts) = self.pieces(f, &smooth)
            && let carved @ Verdict::Pieces(_) = self.carve(frame, c, parts, &why)
        {
            return self.settle(frame, (c, &moments), pass, carved, found);
        }
        if !mixed && let Some(ball) = cut_by_edge(&why, &ball, &smooth) {
            return self.settle(frame, (c, &moments), pass, candidate(ball), found);
        }
        self.no_ball(frame, (c, &moments), pass, why, found);
    }

    /// Region `c`'s mask with its holes filled, and its moments so: holes (a highlight, a label)
    /// belong to the ball. Not a stretch of a non-target's pixels: the region rings another
    /// kit's ball (its limb, where it blurs with the table, of the region's hue: a pink ball's
    /// red rim on cork).
    fn holes_filled(&self, frame: &Frame, c: &Component) -> (Mask, Moments) {
        let foreign = |x: u32, y: u32| {
            let k = frame.class_at(&self.table, x, y);
            k != 0 && !self.table.is_target(k as usize - 1)
        };
        let holes: Vec<Run> = holes(&c.runs)
            .into_iter()
            .filter(|r| 2 * (r.x0..r.x1).filter(|&x| foreign(x, r.y)).count() <= (r.x1 - r.x0) as usize)
            .collect();
        let mut mask = Mask::of(c);
        mask.fill(&holes);
        // By runs: the sums are whole numbers, exact in any order.
        let mut moments = c.moments;
        for r in &holes {
            moments.add_run(r.y as f64, r.x0 as f64, r.x1 as f64);
        }
        (mask, moments)
    }

    /// Region `c` (moments `m`) is no ball as a whole, for `why`: the balls lifted off it when it
    /// is a table of their hue, else (of several classes) its classes judged apart, else grown
    /// into its shade, else rejected for `why`.
    fn no_ball(
        &self,
        frame: &Frame,
        (c, m): (&Component, &Moments),
        pass: Pass,
        why: RejectReason,
        found: &mut Findings,
    ) {
        let (tried, before) = (lifts(pass, &why), found.balls.len());
        if tried && let Verdict::Pieces(parts) = self.lift(frame, c, &why) {
            self.take_parts(frame, c, parts, found);
        }
        let lifted = found.balls.len() > before;
        let mixed = mixed(c, pass);
        if mixed && !lifted {
            // A table searched whole is not searched again class by class.
            let pass = if tried { Pass::Lifted } else { Pass::Class };
            let parts = self
                .by_class(frame, &c.runs)
                .into_iter()
                .map(|part| Part::Judge(part, pass))
                .collect();
            return self.take_parts(frame, c, parts, found);
        }
        if mixed {
            // What the lift took is the more saturated part of the table and of what lies on
            // it. A ball of a class that no shade of the table's reaches (a green ball on cork,
            // joined to it by the yellow fringe where the two blur together) may be no more
            // saturated than the table: its class's part is judged alone (grown, lifted) where
            // no lifted ball lies.
            let lifted_at: Vec<[f64; 2]> = found.balls[before..].iter().map(|b| b.pixel).collect();
            let far = |p: &Component| {
                let [x, y, w, h] = p.bbox.map(f64::from);
                !lifted_at
                    .iter()
                    .any(|&[u, v]| (x..x + w).contains(&u) && (y..y + h).contains(&v))
            };
            // Only its runs of such a class (a part's runs are of one class): the table's own
            // are most of its hundreds of thousands of pixels.
            let runs: Vec<Run> = c
                .runs
                .iter()
                .filter(|r| !self.table.joinable(r.class, c.class))
                .copied()
                .collect();
            let parts = self
                .by_class(frame, &runs)
                .into_iter()
                .filter(far)
                .map(|part| Part::Judge(part, Pass::Class))
                .collect();
            self.take_parts(frame, c, parts, found);
        }
        if lifted || !grows(pass, &why) {
            return self.reject(frame, (c, m), pass, why, found);
        }
        self.grow_or_reject(frame, (c, m), pass, why, found);
    }

    /// Region `c` (moments `m`, rejected for `why`) grown into its shade and judged apart: the
    /// grown region taken when it holds a ball, else `c` rejected for `why` (what waits of the
    /// grown region for the rest of the frame stays all the same).
    fn grow_or_reject(
        &self,
        frame: &Frame,
        (c, m): (&Component, &Moments),
        pass: Pass,
        why: RejectReason,
        found: &mut Findings,
    ) {
        if !grows(pass, &why) {
            return self.reject(frame, (c, m), pass, why, found);
        }
        let Verdict::Pieces(parts) = self.grow(frame, c, &why) else {
            return self.reject(frame, (c, m), pass, why, found);
        };
        let mut apart = Findings::default();
        self.take_parts(frame, c, parts, &mut apart);
        if apart.balls.is_empty() {
            found.adopt_waiting(apart);
            return self.reject(frame, (c, m), pass, why, found);
        }
        found.adopt(apart);
    }

    /// Region `c`, judged in `pass` apart from the frame's findings.
    pub(crate) fn judged_alone(&self, frame: &Frame, c: &Component, pass: Pass) -> Findings {
        let mut alone = Findings::default();
        self.evaluate(frame, c, &mut alone, pass);
        alone
    }

    /// The parts of `runs` of one class each, not noise.
    fn by_class(&self, frame: &Frame, runs: &[Run]) -> Vec<Component> {
        let noise = frame.filter.noise_area_px.max(1);
        components(runs, noise, |a, b| a == b).0
    }

    /// What rejects region `c` (judged in `pass`) from its box and runs alone, before any mask is
    /// built: so that a frame's clutter (cable pieces, a hand's speckles) costs a few comparisons
    /// per region. Far beyond any group of touching balls; smaller than a ball even with its holes
    /// filled (they cannot grow it beyond its box); too thin to hold the smallest ball.
    pub(crate) fn cheap_rejection(&self, f: &BallFilter, c: &Component, pass: Pass) -> Option<RejectReason> {
        let [r_min, r_max] = f.radius_px;
        let (min_area, max_area) = (PI * r_min * r_min, PI * r_max * r_max);
        let [bw, bh] = [c.bbox[2] as f64, c.bbox[3] as f64];
        // The rows a ball's region has: 1.6·r of them spanning 1.6·r, which a disc a little above
        // the floor has (from 1.13 of it) and a bracket's corner or a cable's bend at the floor
        // does not. A region grown into its dark side beside a lit half is asked only for what a
        // disc at the floor has: the square inscribed in it, √2·r rows spanning √2·r (the cork
        // bench's small green ball, r 20 px at 1920, where the floor is 19.2).
        let across = if pass == Pass::Grown { SQRT_2 } else { ROWS_ACROSS } * r_min;
        if c.moments.n > CHEAP_TOO_LARGE * max_area {
            Some(RejectReason::TooLarge {
                area_px: c.moments.n,
                max_px: max_area,
            })
        } else if bw * bh < min_area {
            Some(RejectReason::TooSmall {
                area_px: c.moments.n,
                min_px: min_area,
            })
        } else if bw.min(bh) < 2.0 * r_min - 2.0 {
            Some(RejectReason::TooThin {
                width_px: bw.min(bh),
                min_px: 2.0 * r_min,
            })
        } else if !could_hold_a_ball(&c.runs, across) {
            // Its box is wide enough, its rows are not (a cable's bend, a hand's speckles).
            Some(RejectReason::TooThin {
                width_px: rows_across(&c.runs, across),
                min_px: across,
            })
        } else {
            None
        }
    }
}

//! What a strategy makes of a region, and the judge's settling of it into the frame's
//! `Findings`. A strategy (lift off a table, grow into shade, carve, join across a cable) reads
//! the frame and returns a [`Verdict`]; it adds nothing to the findings and judges nothing
//! itself: the regions it hands back are the judge's to judge in their turn.

use crate::detect::Detector;
use crate::detections::{Ball, RejectReason, Rejected};
use crate::findings::Findings;
use crate::join::Piece;
use crate::judge::Pass;
use crate::region_color::{ColorVote, Frame};
use crate::regions::{Component, Moments};

/// What a strategy makes of a region.
pub(crate) enum Verdict {
    /// One ball, its colour still to be decided by its pixels' vote.
    Ball(Box<Candidate>),
    /// The region in parts, in order: regions to judge in their turn, balls, parts of it that are
    /// no ball, pieces kept to be joined.
    Pieces(Vec<Part>),
    /// No ball, for this reason; a strategy that finds nothing in the region gives back the
    /// reason it was handed.
    Rejected(RejectReason),
}

/// A ball before its colour is decided.
pub(crate) struct Candidate {
    pub ball: Ball,
    /// Its pixels' vote (none when no pixel votes, see `Detector::colored`).
    pub vote: Option<ColorVote>,
    /// The moments of the pixels it was found from (what a rejection of it reports).
    pub moments: Moments,
}

/// A part of a region a strategy hands back (see [`Verdict::Pieces`]).
pub(crate) enum Part {
    /// A region to judge in its turn, in this pass.
    Judge(Component, Pass),
    /// A ball found in the region.
    Ball(Box<Candidate>),
    /// A part of the region (its moments) that is no ball, and why.
    Rejected(Moments, RejectReason),
    /// A region kept as a ball's piece, to be joined once every region is judged.
    Keep(Component),
}

impl Detector {
    /// Settle region `c`, judged in `pass` (its moments `m`, holes filled), by `verdict`.
    pub(crate) fn settle(
        &self,
        frame: &Frame,
        (c, m): (&Component, &Moments),
        pass: Pass,
        verdict: Verdict,
        found: &mut Findings,
    ) {
        match verdict {
            Verdict::Ball(candidate) => self.take_ball(c, candidate, pass, found),
            Verdict::Pieces(parts) => self.take_parts(frame, c, parts, found),
            Verdict::Rejected(why) => self.reject(frame, (c, m), pass, why, found),
        }
    }

    /// Region `c`'s ball, coloured by its vote. One round enough but less round than a whole
    /// ball is kept as a piece too: perhaps a cable cuts a sliver off it, which it is joined
    /// with if that makes it rounder.
    fn take_ball(&self, c: &Component, candidate: Box<Candidate>, pass: Pass, found: &mut Findings) {
        let (before, cut) = (found.balls.len(), Piece::cut(&candidate.ball, pass));
        self.colored(candidate.ball, candidate.vote, (c, &candidate.moments), found);
        if cut && found.balls.len() > before {
            found.pieces.push(Piece {
                region: c.clone(),
                reason: None,
                ball: Some(before),
            });
        }
    }

    /// The parts of region `c`, in their order: each region judged, each ball coloured.
    pub(crate) fn take_parts(&self, frame: &Frame, c: &Component, parts: Vec<Part>, found: &mut Findings) {
        for part in parts {
            match part {
                Part::Judge(region, pass) => self.evaluate(frame, &region, found, pass),
                Part::Ball(candidate) => {
                    self.colored(candidate.ball, candidate.vote, (c, &candidate.moments), found)
                }
                Part::Rejected(m, why) => found.rejected.push(Rejected::of(self.color_of(c), c, &m, why)),
                Part::Keep(region) => found.pieces.push(Piece {
                    region,
                    reason: None,
                    ball: None,
                }),
            }
        }
    }

    /// Region `c` (moments `m`), judged in `pass`, rejected for `why`; perhaps a ball's piece,
    /// kept to be joined. A grown or joined region's rejections are its judge's to keep or drop.
    pub(crate) fn reject(
        &self,
        frame: &Frame,
        (c, m): (&Component, &Moments),
        pass: Pass,
        why: RejectReason,
        found: &mut Findings,
    ) {
        if matches!(pass, Pass::Whole | Pass::Class | Pass::Lifted)
            && Piece::may_be(c, Some(&why), frame.filter.radius_px)
        {
            found.pieces.push(Piece {
                region: c.clone(),
                reason: Some(found.rejected.len()),
                ball: None,
            });
        }
        found.rejected.push(Rejected::of(self.color_of(c), c, m, why));
    }

    /// The colour of region `c`'s class.
    pub(crate) fn color_of(&self, c: &Component) -> &crate::BallColor {
        &self.table.names()[c.class as usize - 1]
    }
}

//! What the judging of one frame has found so far: its balls, its rejected regions, and what
//! waits for the rest of the frame to be judged (pieces of balls to join in pairs, balls whose
//! colour the frame's other balls decide). Owned by the detection and handed to each strategy
//! (lift off a table, grow into shade, carve, join) that adds to it.

use crate::detections::{Ball, Rejected};
use crate::join::Piece;
use crate::order::Undecided;

/// A frame's findings as its judging goes.
#[derive(Default)]
pub(crate) struct Findings {
    /// The balls found.
    pub balls: Vec<Ball>,
    /// The regions rejected, with why.
    pub rejected: Vec<Rejected>,
    /// The regions found no ball for their size or shape alone, kept to be joined in pairs once
    /// every region is judged (see `Detector::join`).
    pub pieces: Vec<Piece>,
    /// The balls whose votes could not decide their colour, kept for the frame's other balls to
    /// decide once every region is judged (see `order::decide_by_order`).
    pub undecided: Vec<Undecided>,
}

impl Findings {
    /// Take in `other`, judged apart: its balls and rejections after these (its pieces' indices
    /// into them moved with them), and what waits.
    pub fn adopt(&mut self, mut other: Findings) {
        let (balls, rejected) = (self.balls.len(), self.rejected.len());
        for p in &mut other.pieces {
            p.ball = p.ball.map(|k| k + balls);
            p.reason = p.reason.map(|k| k + rejected);
        }
        self.balls.append(&mut other.balls);
        self.rejected.append(&mut other.rejected);
        self.pieces.append(&mut other.pieces);
        self.undecided.append(&mut other.undecided);
    }

    /// Take in only what waits of `other`, judged apart and dropped: its pieces that are no
    /// ball and point at nothing dropped, and the balls whose colour the frame decides.
    pub fn adopt_waiting(&mut self, other: Findings) {
        self.pieces.extend(
            other
                .pieces
                .into_iter()
                .filter(|p| p.ball.is_none() && p.reason.is_none()),
        );
        self.undecided.extend(other.undecided);
    }
}

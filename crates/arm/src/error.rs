//! Why the arm refused a move or stopped.

use std::time::Duration;

use hephaestus_kinematics::{BelowFloor, IkError, LimitViolation};
use hephaestus_link::LinkError;
use hephaestus_motion::MotionError;

/// Why the arm refused a move or stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArmError {
    /// The target has no IK solution.
    #[error(transparent)]
    Ik(#[from] IkError),
    /// No trajectory fits (limits, durations).
    #[error(transparent)]
    Motion(#[from] MotionError),
    /// The link failed: the arm stopped commanding motion.
    #[error("link fault, arm stopped: {0}")]
    Link(#[from] LinkError),
    /// A joint did not reach its goal in time after the move: the arm stopped.
    #[error("joint {} ({name}) did not arrive: {:.2}° from its goal {:.2} s after the move ended; arm stopped", .joint + 1, hephaestus_kinematics::units::degrees(*.error), .after.as_secs_f64())]
    NotArrived {
        /// Index of the joint (0-based).
        joint: usize,
        /// Its name.
        name: String,
        /// How far from the goal it was (rad).
        error: f64,
        /// How long after the planned end.
        after: Duration,
    },
    /// A joint fell behind its setpoint mid-move (index, name, lag in rad): the arm stopped.
    #[error("joint {} ({name}) stopped following: {:.2}° behind its setpoint; arm stopped", .joint + 1, hephaestus_kinematics::units::degrees(*.error))]
    Tracking {
        /// Index of the joint (0-based).
        joint: usize,
        /// Its name.
        name: String,
        /// How far behind it was (rad).
        error: f64,
    },
    /// A goal outside a joint's limits, refused before anything moved.
    #[error(transparent)]
    OutsideLimits(#[from] LimitViolation),
    /// A move that would take the tool below the table, refused before anything moved.
    #[error(transparent)]
    BelowTable(#[from] BelowFloor),
    /// The user asked to stop (Ctrl-C, SIGTERM): the arm stopped where it was (then the link's
    /// stop policy: hold, or release the torque).
    #[error("interrupted: the arm stopped where it was")]
    Interrupted,
    /// An earlier fault (or a stop asked for) stopped the arm; this is why.
    #[error("the arm is stopped after an earlier fault ({0}); make a new connection to go on")]
    Stopped(#[source] Box<ArmError>),
}

impl ArmError {
    /// A move refused before anything moved — out of reach, outside the limits, no plan that
    /// keeps to them: the arm is fine and the next command may be met. Any other error is a
    /// fault or a stop.
    pub fn is_refusal(&self) -> bool {
        matches!(
            self,
            ArmError::Ik(_) | ArmError::OutsideLimits(_) | ArmError::BelowTable(_) | ArmError::Motion(_)
        )
    }
}

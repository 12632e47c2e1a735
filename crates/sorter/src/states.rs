//! What the state machine speaks in: the ball it works on, its states, the actions it asks of
//! the driver, the events the driver answers with, and the outcomes it records.

use hephaestus_vision::BallColor;
use nalgebra::Vector3;

use crate::perception::Located;

/// The ball being worked on.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Its colour.
    pub color: BallColor,
    /// Where it was last seen (robot frame, mm).
    pub position: Vector3<f64>,
    /// Where it was first seen: its identity in the report.
    pub first_seen: Vector3<f64>,
    /// Grasps tried so far.
    pub attempts: u32,
}

/// Where the sort is.
#[derive(Debug, Clone, PartialEq)]
pub enum State {
    /// Look for balls (the arm folded out of view).
    Search {
        /// Looks in a row that saw nothing.
        empty_looks: u32,
    },
    /// Wait, look again: the same ball must still be there.
    Confirm {
        /// The ball.
        target: Target,
        /// Waited for it so far (s): the direct sequence looks again while consecutive looks
        /// disagree, up to `confirm_s` in all.
        waited_s: f64,
    },
    /// Above the ball, gripper open.
    Approach {
        /// The ball.
        target: Target,
    },
    /// Down around it.
    Descend {
        /// The ball.
        target: Target,
    },
    /// Gripper closing on it.
    Grasp {
        /// The ball.
        target: Target,
    },
    /// Up with it.
    Lift {
        /// The ball.
        target: Target,
    },
    /// Out of view again: is the ball still on the board? (In the direct sequence, after the
    /// drop.)
    Verify {
        /// The ball.
        target: Target,
    },
    /// Over the bin, the ball let go: what the looks taken on the carry saw (the direct
    /// sequence). Whether the grasp held is read from the last that had the ball's place in
    /// view; the next ball is chosen from the last of all, and confirmed by one taken at least
    /// [`DIRECT_CONFIRM_S`](crate::DIRECT_CONFIRM_S) before it that saw it too.
    Recall {
        /// The ball.
        target: Target,
    },
    /// Carrying it home first.
    CarryHome {
        /// The ball.
        target: Target,
    },
    /// Over its bin.
    ToBin {
        /// The ball.
        target: Target,
    },
    /// Letting go.
    Release {
        /// The ball.
        target: Target,
    },
    /// Back home, then search again.
    ReturnHome,
    /// No ball left.
    Done,
    /// A fault stopped the sort.
    Stopped {
        /// Why.
        reason: String,
    },
}

impl State {
    /// Its name in logs and reports (`search`, `approach`, …).
    pub fn name(&self) -> &'static str {
        match self {
            State::Search { .. } => "search",
            State::Confirm { .. } => "confirm",
            State::Approach { .. } => "approach",
            State::Descend { .. } => "descend",
            State::Grasp { .. } => "grasp",
            State::Lift { .. } => "lift",
            State::Verify { .. } => "verify",
            State::Recall { .. } => "recall",
            State::CarryHome { .. } => "carry-home",
            State::ToBin { .. } => "to-bin",
            State::Release { .. } => "release",
            State::ReturnHome => "return-home",
            State::Done => "done",
            State::Stopped { .. } => "stopped",
        }
    }

    /// Done or stopped.
    pub fn is_final(&self) -> bool {
        matches!(self, State::Done | State::Stopped { .. })
    }

    /// The ball it is about, if any.
    pub fn target(&self) -> Option<&Target> {
        match self {
            State::Confirm { target, .. }
            | State::Approach { target }
            | State::Descend { target }
            | State::Grasp { target }
            | State::Lift { target }
            | State::CarryHome { target }
            | State::ToBin { target }
            | State::Release { target }
            | State::Verify { target }
            | State::Recall { target } => Some(target),
            State::Search { .. } | State::ReturnHome | State::Done | State::Stopped { .. } => None,
        }
    }
}

/// One move of the tool through points, stopping only at the last where it is safe to flow
/// (the driver's [`move_through`](crate::move_through) decides).
#[derive(Debug, Clone, PartialEq)]
pub struct Passage {
    /// Where the tool goes, in order (robot frame, mm); the first is above `ball`.
    pub points: Vec<Vector3<f64>>,
    /// The ball picked up (the last point) or carried away (where the tool is when the passage
    /// begins), robot frame, mm: between it and the point above it, while the tool is lower
    /// than that point, it keeps within [`CORRIDOR_MM`](crate::CORRIDOR_MM) of the vertical
    /// through the ball.
    pub ball: Vector3<f64>,
    /// Past the first point, keep the tool above [`SAFE_HEIGHT_MM`](crate::SAFE_HEIGHT_MM) (by
    /// way of home if the path would pass lower).
    pub clear: bool,
}

/// What the driver is asked to do on entering a state, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Fold the arm out of the camera's view.
    MoveToLook,
    /// Fold the arm out of the camera's view, unless where it is it hides neither this ball
    /// (robot frame, mm) nor any ball the last look saw.
    ClearView(Vector3<f64>),
    /// Fold the arm out of the camera's view, unless where it is it hides no place on the
    /// table a ball could be sorted from (but those the looks on the last carry had in view,
    /// when the arm has not moved since).
    ClearBoard,
    /// Move the tool to this point (robot frame, mm).
    MoveTo(Vector3<f64>),
    /// Move the tool along a passage: through its points without stopping where that is safe.
    MoveThrough(Passage),
    /// Open the gripper.
    OpenGripper,
    /// Close the gripper.
    CloseGripper,
    /// Wait this long (s).
    Wait(f64),
    /// Take a frame and locate the balls in it.
    Look,
    /// Hand over the looks taken on the last carry (a carry is a passage that keeps clear: up
    /// from a ball and over to its bin), taken without stopping wherever the camera had a
    /// frame ready.
    RecallLooks,
}

/// A look taken while the arm moved, without stopping for it.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingLook {
    /// When the frame was taken (arm time since the sort began, s).
    pub t: f64,
    /// The balls it showed where the arm, as it then stood, hid none (a ball behind the arm,
    /// or the one in the gripper, is not located on the table).
    pub seen: Vec<Located>,
    /// Whether the arm left in view the place the carried ball was taken from.
    pub place_in_view: bool,
}

/// What happened when the actions ran.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The sort begins.
    Start,
    /// The actions ran; the last was a look that saw these.
    Seen(Vec<Located>),
    /// The actions ran (no look among them).
    ActionsDone,
    /// The looks taken on the last carry, in the order taken.
    LookedOnTheMove(Vec<MovingLook>),
    /// A move was refused (unreachable, outside the joint limits): the arm is fine.
    Refused(String),
    /// The link or the arm failed: stop.
    Fault(String),
    /// The state took longer than its bound.
    Timeout,
}

/// A ball's fate, recorded by the transition that decides it.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Dropped in its bin.
    Sorted {
        /// The ball.
        target: Target,
        /// The bin it went into.
        bin: BallColor,
    },
    /// Given up on.
    Skipped {
        /// The ball.
        target: Target,
        /// Why.
        reason: String,
        /// Refused by the kinematics (out of reach, joint limits), not a failure of the sort.
        out_of_reach: bool,
    },
}

/// One transition.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The state to enter.
    pub state: State,
    /// What to do on entering it.
    pub actions: Vec<Action>,
    /// A ball's fate, when this step decides one.
    pub outcome: Option<Outcome>,
    /// Why, for the log.
    pub why: String,
}

//! The main job: perception (frames → balls in the robot frame) and the sorting state machine
//! (explicit states, a pure transition function, timeouts and recovery), and its driver.
//!
//! Talks to hardware only through the arm (and so the link trait) and a frame source; knows
//! nothing of the simulator (the simulated sort is `hephaestus-scenario`'s).

mod config;
mod driver;
mod machine;
mod observe;
mod passage;
mod perception;
mod report;
mod states;
mod timing;

pub use config::{BinConfig, MAX_GRIPPER_S, Sequence, SorterConfig, SorterError};
pub use driver::sort;
pub use machine::{
    Action, BIN_KEEP_OUT_MM, DIRECT_CONFIRM_S, Event, MovingLook, Outcome, Passage, State, Step, Target,
    entry, transition,
};
pub use observe::{FrameSource, Observer, SortEvent};
pub use passage::{
    CORRIDOR_MM, REACH_SLACK_MM, SAFE_HEIGHT_MM, move_clear, move_through, move_through_watched,
    move_within_slack,
};
pub use perception::{Located, Perception, Unsure};
pub use report::{BallReport, Fate, SortLog, SortReport, Transition, TransitionBall};
pub use timing::{Activity, BallTime, Spent, TimeParts, TimeReport};

//! The main job: perception (frames → balls in the robot frame) and the sorting state machine
//! (explicit states, a pure transition function, timeouts and recovery), and its driver.
//!
//! Talks to hardware only through the arm (and so the link trait) and a frame source; knows
//! nothing of the simulator (the simulated sort is `hephaestus-scenario`'s).

mod config;
mod driver;
mod machine;
mod perception;

pub use config::{BinConfig, Sequence, SorterConfig, SorterError};
pub use driver::{
    CORRIDOR_MM, FrameSource, LoggedBall, Observer, REACH_SLACK_MM, SAFE_HEIGHT_MM, SortEvent, SortLog,
    Transition, move_clear, move_through, move_within_slack, run, run_observed,
};
pub use machine::{
    Action, BIN_KEEP_OUT_MM, DIRECT_CONFIRM_S, Event, Outcome, Passage, State, Step, Target, entry,
    transition,
};
pub use perception::{Located, Perception};

//! The main job: perception (frames → balls in the robot frame) and the sorting state machine
//! (explicit states, a pure transition function, timeouts and recovery), its driver, and the
//! simulated sort.
//!
//! Talks to hardware only through the arm (and so the link trait) and a frame source.

mod config;
mod driver;
mod machine;
mod perception;
mod simulate;

pub use config::{BinConfig, SorterConfig};
pub use driver::{FrameSource, LoggedBall, Observer, SortEvent, SortLog, Transition, run, run_observed};
pub use machine::{Action, Event, Outcome, State, Step, Target, entry, transition};
pub use perception::{Located, Perception};
pub use simulate::{
    BallReport, SimCamera, SimReport, SimSetup, calibrate_sim, evaluation_scene, renderer, simulate,
    simulate_world,
};

//! Motion planning in joint space: cubic and quintic polynomial trajectories for any number of
//! joints, polled at any time; durations from per-joint velocity and acceleration limits;
//! multi-waypoint chains with continuous velocity; straight task-space lines through IK.
//!
//! Owns time laws only. Knows nothing of servos, links or clocks: callers poll
//! [`Trajectory::sample`] at whatever rate their loop runs.

mod poly;
mod task;
mod trajectory;
mod waypoints;

use hephaestus_kinematics::{ArmModel, IkError};

pub use task::TaskLine;
pub use trajectory::{
    MAX_DURATION_S, MIN_DURATION_S, MotionLimits, MotionState, PolynomialKind, PolynomialTrajectory,
    Trajectory, fit_duration,
};
pub use waypoints::WaypointTrajectory;

/// Why a trajectory cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("duration must be between 1e-6 and 1e6 seconds, got {0}")]
    InvalidDuration(f64),
    #[error("boundary states must be finite numbers")]
    NotFinite,
    #[error("joint {}: velocity and acceleration limits must be positive", .joint + 1)]
    InvalidLimits { joint: usize },
    #[error("joint {}: a boundary velocity or acceleration already exceeds the joint's limit", .joint + 1)]
    BoundaryExceedsLimits { joint: usize },
    #[error("no duration keeps these boundary states within the limits")]
    NoFeasibleDuration,
    #[error("a trajectory needs at least 2 waypoints (and one time each), got {0}")]
    TooFewWaypoints(usize),
    #[error("waypoint times must start at 0 and strictly increase")]
    TimesNotIncreasing,
    #[error("no IK solution at t = {t:.3} s on the line: {source}")]
    Ik { t: f64, source: IkError },
}

/// The arm's joint limits as motion limits.
pub fn arm_limits(model: &ArmModel) -> MotionLimits<3> {
    let j = model.joints();
    MotionLimits {
        max_velocity: j.each_ref().map(|j| j.max_velocity),
        max_acceleration: j.each_ref().map(|j| j.max_acceleration),
    }
}

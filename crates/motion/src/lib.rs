//! Motion planning in joint space: cubic and quintic polynomial trajectories for any number of
//! joints, polled at any time; durations from per-joint velocity and acceleration limits;
//! multi-waypoint chains with continuous velocity; straight task-space lines through IK; the least
//! time any path allows within the limits (`least_time`), the bound a planned move is measured by.
//!
//! Owns time laws only. Knows nothing of servos, links or clocks: callers poll
//! [`Trajectory::sample`] at whatever rate their loop runs.

mod fastest;
mod poly;
mod samples;
mod task;
mod trajectory;
mod waypoints;

use hephaestus_kinematics::{ArmModel, IkError};

pub use fastest::{FastestTrajectory, least_time};
pub use samples::{MAX_SAMPLES, PlanError, Samples, plan_joint_move};
pub use task::TaskLine;
pub use trajectory::{
    MAX_DURATION_S, MIN_DURATION_S, MotionLimits, MotionState, PolynomialKind, PolynomialTrajectory,
    Trajectory, fit_duration,
};
pub use waypoints::WaypointTrajectory;

/// Why a trajectory cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionError {
    /// A duration outside [10⁻⁶, 10⁶] s, or not a number.
    #[error("duration must be between 1e-6 and 1e6 seconds, got {0}")]
    InvalidDuration(f64),
    /// A boundary state or coefficient is not a finite number.
    #[error("boundary states must be finite numbers")]
    NotFinite,
    /// A joint's velocity or acceleration limit is not positive.
    #[error("joint {}: velocity and acceleration limits must be positive", .joint + 1)]
    InvalidLimits {
        /// The joint (0-based).
        joint: usize,
    },
    /// A boundary velocity or acceleration is already beyond the joint's limit.
    #[error("joint {}: a boundary velocity or acceleration already exceeds the joint's limit", .joint + 1)]
    BoundaryExceedsLimits {
        /// The joint (0-based).
        joint: usize,
    },
    /// No duration keeps the motion within the limits.
    #[error("no duration keeps these boundary states within the limits")]
    NoFeasibleDuration,
    /// A duration shorter than the joints' speed and acceleration limits allow.
    #[error("{duration} s is faster than the joints' limits allow (at least {shortest:.3} s)")]
    TooFast {
        /// The duration asked for (s).
        duration: f64,
        /// The shortest within the limits (s).
        shortest: f64,
    },
    /// Fewer than two waypoints (or times).
    #[error("a trajectory needs at least 2 waypoints (and one time each), got {0}")]
    TooFewWaypoints(usize),
    /// Not one velocity for each waypoint.
    #[error("{velocities} velocities for {points} waypoints: give one for each")]
    VelocityCount {
        /// Waypoints given.
        points: usize,
        /// Velocities given.
        velocities: usize,
    },
    /// A timed segment asks more speed or acceleration of a joint than its limit allows.
    #[error(
        "segment {} (to waypoint {}): joint {} would need {needed:.3} {unit}, more than its limit {limit:.3}",
        .segment + 1, .segment + 1, .joint + 1
    )]
    BeyondLimits {
        /// The segment (0-based; segment k ends at waypoint k + 1 of the chain).
        segment: usize,
        /// The joint (0-based).
        joint: usize,
        /// What it would need.
        needed: f64,
        /// Its limit.
        limit: f64,
        /// `rad/s` or `rad/s²`.
        unit: &'static str,
    },
    /// Waypoint times that do not start at 0 and increase.
    #[error("waypoint times must start at 0 and strictly increase")]
    TimesNotIncreasing,
    /// A point of a task-space line has no IK solution (time along the line, why).
    #[error("no IK solution at t = {t:.3} s on the line: {source}")]
    Ik {
        /// Time along the line (s).
        t: f64,
        /// Why IK failed there.
        source: IkError,
    },
}

/// The arm's joint limits as motion limits.
pub fn arm_limits(model: &ArmModel) -> MotionLimits<3> {
    let j = model.joints();
    MotionLimits {
        max_velocity: j.each_ref().map(|j| j.max_velocity),
        max_acceleration: j.each_ref().map(|j| j.max_acceleration),
    }
}

//! How the arm plans, follows and judges its moves: the settings a caller picks.

use std::time::Duration;

use hephaestus_kinematics::units::radians;
use hephaestus_kinematics::{IkSolver, NumericOptions};
use hephaestus_link::StopPolicy;
use hephaestus_motion::PolynomialKind;

/// How moves are followed and judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmSettings {
    /// Setpoint streaming rate.
    pub rate_hz: f64,
    /// Arrived when every joint is within this of the goal (rad)…
    pub arrival_tolerance: f64,
    /// …continuously for this long.
    pub settle_time: Duration,
    /// Give up waiting for arrival after this, past the trajectory's end.
    pub arrival_timeout: Duration,
    /// A joint lagging its setpoint by more than this (rad) mid-move is a fault.
    pub tracking_limit: f64,
    /// Polynomial of every planned move.
    pub kind: PolynomialKind,
    /// Solver for task-space targets.
    pub solver: IkSolver,
    /// Read the measured state at every setpoint (for plots); off saves link round trips.
    pub record_measured: bool,
    /// What the servos do after a stop the user asked for has held the arm.
    pub on_stop: StopPolicy,
    /// The time law of a move planned from the limits (not of a straight task-space line, nor
    /// of one timed by its caller).
    pub profile: Profile,
    /// Each setpoint sent this far ahead along the planned velocity (s): the servos' own lag
    /// fed forward, so that they are where the plan is rather than that far behind it (0: the
    /// plan as it is). Within the joint limits; a move still ends at its goal, at rest.
    pub lead_s: f64,
}

/// How long a move's acceleration ramps by default (s): jerk bounded at a cost of at most
/// this much time a move.
pub const DEFAULT_SMOOTHING_S: f64 = 0.03;

/// How far ahead setpoints are sent by default (s): the emulated LX-224's lag — its
/// first-order response (30 ms) behind the firmware's 15 ms interpolation period — which a
/// lead of 35 ms cancels best (a real servo's is to be measured on the bench).
pub const DEFAULT_LEAD_S: f64 = 0.035;

/// The time law of a move along the path its polynomials plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// The polynomials' own (the paper's quintics): at the limits only at their peak.
    Polynomial,
    /// Along the same path as fast as the joints' limits allow, an s-curve whose acceleration
    /// ramps over `smoothing_s` (`hephaestus_motion::FastestTrajectory`).
    Fastest {
        /// The ramp (s).
        smoothing_s: f64,
    },
}

impl Default for ArmSettings {
    fn default() -> Self {
        ArmSettings {
            rate_hz: 100.0,
            arrival_tolerance: radians(1.0),
            settle_time: Duration::from_millis(60),
            arrival_timeout: Duration::from_millis(1500),
            tracking_limit: radians(20.0),
            kind: PolynomialKind::Quintic,
            solver: IkSolver::Numeric(NumericOptions::default()),
            record_measured: true,
            on_stop: StopPolicy::Hold,
            profile: Profile::Fastest {
                smoothing_s: DEFAULT_SMOOTHING_S,
            },
            lead_s: DEFAULT_LEAD_S,
        }
    }
}

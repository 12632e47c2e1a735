//! Kinematics of the Hephaestus arm: the DH chain, forward kinematics (every frame and the tool),
//! the position Jacobian and singularity measures, and position inverse kinematics by three
//! solvers (closed form, Levenberg–Marquardt, the paper's task-space stepping).
//!
//! Owns the arm model and its configuration ([`ArmConfig`], degrees at the edge, radians and
//! millimetres inside). Pure math: no I/O, no knowledge of servos, cameras or time.
//!
//! ```
//! use hephaestus_kinematics::{ArmModel, IkSolver, JointVector};
//! let arm = ArmModel::hephaestus();
//! let q = JointVector::new(0.3, 0.4, -0.2);
//! let x = arm.forward(&q);
//! let back = arm.solve_ik(&x, &JointVector::zeros(), &IkSolver::Analytic).unwrap();
//! assert!((back.q - q).norm() < 1e-9);
//! ```

mod config;
mod forward;
mod inverse;
mod model;
mod report;
mod shape;
pub mod units;

pub use config::{ArmConfig, DhConfig, Direction, JointConfig, MAX_ANGLE_DEG, MAX_LENGTH_MM};
pub use forward::Frames;
pub use inverse::{
    BaseSide, Elbow, IkBranch, IkBranches, IkError, IkSolution, IkSolver, NumericOptions, SteppingOptions,
};
pub use model::{
    ArmModel, BelowFloor, DhRow, FLOOR_SLACK_MM, Joint, JointLimits, JointVector, LimitViolation, ModelError,
};
pub use report::{ForwardReport, IkReport, JacobianReport};
pub use shape::{GRIPPER_LENGTH_MM, LinkShape};

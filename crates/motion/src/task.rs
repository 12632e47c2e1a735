//! Straight lines in task space, sampled through inverse kinematics.

use hephaestus_kinematics::{ArmModel, IkSolver, JointVector};
use nalgebra::Vector3;

use crate::MotionError;
use crate::trajectory::{MotionState, PolynomialKind, PolynomialTrajectory, Trajectory};
use crate::waypoints::WaypointTrajectory;

/// The tool moving along the segment `from → to` (mm) over `duration` seconds, with a quintic
/// time law so it starts and stops at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskLine {
    /// Start of the line (robot frame, mm).
    pub from: Vector3<f64>,
    /// End of the line (robot frame, mm).
    pub to: Vector3<f64>,
    /// Time from start to end (s).
    pub duration: f64,
}

impl TaskLine {
    /// A line from `from` to `to` over `duration` seconds.
    pub fn new(from: Vector3<f64>, to: Vector3<f64>, duration: f64) -> Result<Self, MotionError> {
        if !(from.iter().chain(to.iter()).all(|v| v.is_finite())) {
            return Err(MotionError::NotFinite);
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(MotionError::InvalidDuration(duration));
        }
        Ok(TaskLine { from, to, duration })
    }

    /// Tool position at `t` (clamped to the line's ends).
    pub fn position(&self, t: f64) -> Vector3<f64> {
        let s = self.progress().sample(t).q[0];
        self.from + (self.to - self.from) * s
    }

    fn progress(&self) -> PolynomialTrajectory<1> {
        PolynomialTrajectory::quintic(
            &MotionState::at_rest([0.0]),
            &MotionState::at_rest([1.0]),
            self.duration,
        )
        .expect("a validated duration and finite ends make a valid time law")
    }

    /// `samples + 1` evenly timed points of the line solved by IK, each seeded by the one
    /// before so the arm stays on one branch. Fails naming the first point that has no solution.
    pub fn joint_waypoints(
        &self,
        model: &ArmModel,
        seed: &JointVector,
        samples: usize,
        solver: &IkSolver,
    ) -> Result<Vec<(f64, JointVector)>, MotionError> {
        let samples = samples.max(1);
        let mut q = *seed;
        (0..=samples)
            .map(|k| {
                let t = self.duration * k as f64 / samples as f64;
                let x = self.position(t);
                q = model
                    .solve_ik(&x, &q, solver)
                    .map_err(|source| MotionError::Ik { t, source })?
                    .q;
                Ok((t, q))
            })
            .collect()
    }

    /// A joint trajectory following the line through `samples` IK waypoints.
    pub fn joint_trajectory(
        &self,
        model: &ArmModel,
        seed: &JointVector,
        samples: usize,
        solver: &IkSolver,
    ) -> Result<WaypointTrajectory<3>, MotionError> {
        let points = self.joint_waypoints(model, seed, samples, solver)?;
        let times: Vec<f64> = points.iter().map(|(t, _)| *t).collect();
        let qs: Vec<[f64; 3]> = points.iter().map(|(_, q)| (*q).into()).collect();
        WaypointTrajectory::through_timed(PolynomialKind::Cubic, &qs, &times)
    }
}

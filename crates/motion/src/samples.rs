//! A trajectory sampled evenly from its start to its end inclusive: what `traj` prints, what a
//! plot draws and what the Python package returns as arrays.

use std::fmt;

use hephaestus_kinematics::units::deg;
use serde::Serialize;
use serde::ser::SerializeStruct;

use hephaestus_kinematics::{ArmModel, JointVector, LimitViolation};

use crate::{MotionError, MotionState, PolynomialKind, PolynomialTrajectory, Trajectory, arm_limits};

/// Most samples taken: 100 s at 1 kHz, a few megabytes of JSON.
pub const MAX_SAMPLES: usize = 100_000;

/// A trajectory's states at evenly spaced times (radians inside).
#[derive(Debug, Clone, PartialEq)]
pub struct Samples<const N: usize> {
    /// `cubic` or `quintic`.
    pub kind: &'static str,
    /// The trajectory's duration (s).
    pub duration_s: f64,
    /// The sample times (s), from 0 to the duration.
    pub t: Vec<f64>,
    /// The state at each time.
    pub states: Vec<MotionState<N>>,
}

impl PolynomialKind {
    /// `cubic` or `quintic`.
    pub fn name(self) -> &'static str {
        match self {
            PolynomialKind::Cubic => "cubic",
            PolynomialKind::Quintic => "quintic",
        }
    }
}

impl<const N: usize> PolynomialTrajectory<N> {
    /// `n` samples (clamped to 2–[`MAX_SAMPLES`]) from the start to the end inclusive.
    ///
    /// ```
    /// use hephaestus_motion::{MotionState, PolynomialTrajectory};
    /// let traj = PolynomialTrajectory::quintic(&MotionState::at_rest([0.0]), &MotionState::at_rest([1.0]), 2.0).unwrap();
    /// let s = traj.samples(5);
    /// assert_eq!(s.t, [0.0, 0.5, 1.0, 1.5, 2.0]);
    /// assert_eq!(s.states[2].q, [0.5]);
    /// ```
    pub fn samples(&self, n: usize) -> Samples<N> {
        let n = n.clamp(2, MAX_SAMPLES);
        let duration_s = self.duration();
        let t: Vec<f64> = (0..n).map(|k| duration_s * (k as f64 / (n - 1) as f64)).collect();
        Samples {
            kind: self.kind().name(),
            duration_s,
            states: t.iter().map(|&t| self.sample(t)).collect(),
            t,
        }
    }
}

/// Why a joint move cannot be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// An end outside the joints' limits.
    #[error(transparent)]
    Limits(#[from] LimitViolation),
    /// No trajectory between the ends (a duration out of range, none within the limits).
    #[error(transparent)]
    Motion(#[from] MotionError),
}

/// A move of `model`'s joints from rest at `from` to rest at `to` (rad), `kind`, in `duration`
/// s or by default the shortest within the joints' speed and acceleration limits; both ends
/// checked against the joints' limits. What `traj` plans and the Python package samples.
pub fn plan_joint_move(
    model: &ArmModel,
    kind: PolynomialKind,
    from: &JointVector,
    to: &JointVector,
    duration: Option<f64>,
) -> Result<PolynomialTrajectory<3>, PlanError> {
    model.check_limits(from)?;
    model.check_limits(to)?;
    let (start, end) = (
        MotionState::at_rest((*from).into()),
        MotionState::at_rest((*to).into()),
    );
    Ok(match duration {
        Some(d) => PolynomialTrajectory::new(kind, &start, &end, d)?,
        None => PolynomialTrajectory::within_limits(kind, &start, &end, &arm_limits(model))?,
    })
}

/// Angles, speeds and accelerations in degrees, one row a sample.
impl<const N: usize> Serialize for Samples<N> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let rows = |f: fn(&MotionState<N>) -> [f64; N]| {
            self.states.iter().map(|m| deg(f(m)).to_vec()).collect::<Vec<_>>()
        };
        let mut out = s.serialize_struct("Samples", 6)?;
        out.serialize_field("duration_s", &self.duration_s)?;
        out.serialize_field("kind", self.kind)?;
        out.serialize_field("t", &self.t)?;
        out.serialize_field("q_deg", &rows(|m| m.q))?;
        out.serialize_field("qd_deg_s", &rows(|m| m.qd))?;
        out.serialize_field("qdd_deg_s2", &rows(|m| m.qdd))?;
        out.end()
    }
}

/// A table of time and joint angles.
impl<const N: usize> fmt::Display for Samples<N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "duration {:.4} s", self.duration_s)?;
        write!(f, "     t (s)")?;
        (1..=N).try_for_each(|j| write!(f, "        q{j}"))?;
        writeln!(f, "  (deg)")?;
        for (t, s) in self.t.iter().zip(&self.states) {
            write!(f, "{t:10.4}")?;
            deg(s.q).iter().try_for_each(|q| write!(f, "{q:10.3}"))?;
            writeln!(f)?;
        }
        Ok(())
    }
}

//! The firmware's move interpolation, shared by the host-side LX-224 planner and the emulated
//! firmware so both move exactly as the real board does.

use std::time::Duration;

use hephaestus_kinematics::JointVector;

/// How a firmware move goes from start to goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Constant speed.
    Linear,
    /// u = (1 − cos(π t / T)) / 2: starts and ends at rest.
    Sinusoidal,
}

impl Interpolation {
    /// The firmware's encoding: mode < 1 is linear, anything else sinusoidal.
    pub fn from_wire(mode: f32) -> Self {
        if mode < 1.0 {
            Interpolation::Linear
        } else {
            Interpolation::Sinusoidal
        }
    }

    /// Its value in a set-setpoint packet.
    pub fn to_wire(self) -> f32 {
        match self {
            Interpolation::Linear => 0.0,
            Interpolation::Sinusoidal => 1.0,
        }
    }

    /// Progress in [0, 1] at fraction `s` of the move.
    pub fn progress(self, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        match self {
            Interpolation::Linear => s,
            Interpolation::Sinusoidal => (1.0 - (std::f64::consts::PI * s).cos()) / 2.0,
        }
    }
}

/// One move: from `start` at time `t0` to `goal` over `duration`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// Where the move starts (rad).
    pub start: JointVector,
    /// Where it ends (rad).
    pub goal: JointVector,
    /// When it starts.
    pub t0: Duration,
    /// How long it takes.
    pub duration: Duration,
    /// Linear or sinusoidal.
    pub mode: Interpolation,
}

impl Move {
    /// Holding still at `q`.
    pub fn hold(q: JointVector, t0: Duration) -> Self {
        Move {
            start: q,
            goal: q,
            t0,
            duration: Duration::ZERO,
            mode: Interpolation::Linear,
        }
    }

    /// The setpoint and its velocity at time `t`.
    pub fn setpoint(&self, t: Duration) -> (JointVector, JointVector) {
        let total = self.duration.as_secs_f64();
        if total <= 0.0 || t >= self.t0 + self.duration {
            return (self.goal, JointVector::zeros());
        }
        let s = t.saturating_sub(self.t0).as_secs_f64() / total;
        let u = self.mode.progress(s);
        let du = match self.mode {
            Interpolation::Linear => 1.0 / total,
            Interpolation::Sinusoidal => {
                std::f64::consts::PI / (2.0 * total) * (std::f64::consts::PI * s).sin()
            }
        };
        let delta = self.goal - self.start;
        (self.start + delta * u, delta * du)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinusoidal_starts_and_ends_at_rest() {
        let m = Move {
            start: JointVector::zeros(),
            goal: JointVector::new(1.0, -2.0, 0.5),
            t0: Duration::from_secs(1),
            duration: Duration::from_secs(2),
            mode: Interpolation::Sinusoidal,
        };
        let (q0, v0) = m.setpoint(Duration::from_secs(1));
        assert_eq!((q0, v0.norm()), (JointVector::zeros(), 0.0));
        let (mid, vmid) = m.setpoint(Duration::from_secs(2));
        assert!((mid - JointVector::new(0.5, -1.0, 0.25)).norm() < 1e-12);
        assert!((vmid[0] - std::f64::consts::PI / 4.0).abs() < 1e-12);
        assert_eq!(m.setpoint(Duration::from_secs(9)).0, m.goal);
        assert_eq!(Interpolation::from_wire(0.5), Interpolation::Linear);
        assert_eq!(Interpolation::from_wire(1.0), Interpolation::Sinusoidal);
    }
}

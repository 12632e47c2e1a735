//! Joint-space time series: what the trajectory plots draw, from a planned trajectory or from
//! the moves of a sort (planned and measured).

use hephaestus_arm::MoveReport;
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_motion::{MotionState, Trajectory};
use nalgebra::Vector3;

/// Joint states against time (s, rad), with the measured positions where they were read.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointSeries {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// The planned state at each time.
    pub planned: Vec<MotionState<3>>,
    /// The measured angles at each time, where read (rad).
    pub measured: Vec<Option<[f64; 3]>>,
    /// When a move passed a via point without stopping (s).
    pub vias: Vec<f64>,
}

impl JointSeries {
    /// `traj` sampled at `samples` (≥ 2) evenly spaced times from 0 to its end.
    pub fn from_trajectory(traj: &impl Trajectory<3>, samples: usize) -> Self {
        let n = samples.max(2);
        let d = traj.duration();
        let t: Vec<f64> = (0..n).map(|k| d * k as f64 / (n - 1) as f64).collect();
        JointSeries {
            planned: t.iter().map(|&t| traj.sample(t)).collect(),
            measured: vec![None; n],
            vias: Vec::new(),
            t,
        }
    }

    /// The setpoints streamed by consecutive moves, each starting at its time (s).
    pub fn from_moves<'a>(moves: impl IntoIterator<Item = (f64, &'a MoveReport)>) -> Self {
        let mut s = JointSeries::default();
        for (t0, m) in moves {
            s.vias.extend(m.via_s.iter().map(|v| t0 + v));
            for sample in &m.samples {
                s.t.push(t0 + sample.t);
                s.planned.push(sample.planned);
                s.measured.push(sample.measured.map(|q| [q.x, q.y, q.z]));
            }
        }
        s
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The tool's path, planned and (where measured) measured, in the robot frame (mm).
    pub fn tool_path(&self, model: &ArmModel) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let planned = self
            .planned
            .iter()
            .map(|s| model.forward(&JointVector::from(s.q)))
            .collect();
        let measured = self
            .measured
            .iter()
            .flatten()
            .map(|q| model.forward(&JointVector::from(*q)))
            .collect();
        (planned, measured)
    }

    /// Rows of `t, q1..3, qd1..3, qdd1..3[, measured q1..3]` in degrees: the data the plots draw.
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "t_s,q1_deg,q2_deg,q3_deg,qd1_deg_s,qd2_deg_s,qd3_deg_s,qdd1_deg_s2,qdd2_deg_s2,qdd3_deg_s2,measured_q1_deg,measured_q2_deg,measured_q3_deg\n",
        );
        for ((t, p), m) in self.t.iter().zip(&self.planned).zip(&self.measured) {
            let deg = |v: &[f64; 3]| v.map(f64::to_degrees);
            let (q, qd, qdd) = (deg(&p.q), deg(&p.qd), deg(&p.qdd));
            let m = m.map_or([String::new(), String::new(), String::new()], |m| {
                deg(&m).map(|v| format!("{v:.6}"))
            });
            out += &format!(
                "{t:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{},{}\n",
                q[0], q[1], q[2], qd[0], qd[1], qd[2], qdd[0], qdd[1], qdd[2], m[0], m[1], m[2]
            );
        }
        out
    }
}

//! `traj`: a sampled joint trajectory.

use clap::{Args, ValueEnum};
use hephaestus_kinematics::ArmModel;
use hephaestus_motion::{MotionState, PolynomialKind, PolynomialTrajectory, Trajectory, arm_limits};
use serde_json::json;

use crate::kinematics::{check_limits, three};
use crate::output::{CommandResult, Failure, Report};
use crate::units::{deg, joints_in};

/// Most samples `traj` prints: 100 s at 1 kHz, a few megabytes of JSON.
const MAX_SAMPLES: usize = 100_000;

#[derive(Clone, Copy, ValueEnum)]
pub enum Kind {
    Cubic,
    Quintic,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Cubic => "cubic",
            Kind::Quintic => "quintic",
        }
    }
}

#[derive(Args)]
pub struct TrajArgs {
    /// Start joint angles Q1 Q2 Q3.
    #[arg(long, num_args = 3, value_names = ["Q1", "Q2", "Q3"], allow_negative_numbers = true, value_parser = crate::units::finite, required = true)]
    pub from: Vec<f64>,
    /// End joint angles Q1 Q2 Q3.
    #[arg(long, num_args = 3, value_names = ["Q1", "Q2", "Q3"], allow_negative_numbers = true, value_parser = crate::units::finite, required = true)]
    pub to: Vec<f64>,
    /// Seconds; by default the shortest within the joints' speed and acceleration limits.
    #[arg(long, value_parser = crate::units::finite)]
    pub duration: Option<f64>,
    #[arg(long, value_enum, default_value = "quintic")]
    pub kind: Kind,
    /// Number of samples, evenly spaced from start to end inclusive (2–100000).
    #[arg(long, default_value_t = 50)]
    pub samples: usize,
}

/// The trajectory the arguments describe, checked against the arm's limits.
pub fn build(arm: &ArmModel, args: &TrajArgs, rad: bool) -> Result<PolynomialTrajectory<3>, Failure> {
    if !(2..=MAX_SAMPLES).contains(&args.samples) {
        return Err(Failure::BadInput(format!(
            "--samples must be 2–{MAX_SAMPLES}, got {}",
            args.samples
        )));
    }
    let from = joints_in(&three(&args.from)?, rad);
    let to = joints_in(&three(&args.to)?, rad);
    check_limits(arm, &from)?;
    check_limits(arm, &to)?;
    let kind = match args.kind {
        Kind::Cubic => PolynomialKind::Cubic,
        Kind::Quintic => PolynomialKind::Quintic,
    };
    let (start, end) = (MotionState::at_rest(from.into()), MotionState::at_rest(to.into()));
    match args.duration {
        Some(d) => PolynomialTrajectory::new(kind, &start, &end, d).map_err(Failure::bad_input),
        None => PolynomialTrajectory::within_limits(kind, &start, &end, &arm_limits(arm))
            .map_err(Failure::bad_input),
    }
}

pub fn traj(arm: &ArmModel, args: &TrajArgs, rad: bool) -> CommandResult {
    let traj = build(arm, args, rad)?;
    let t_end = traj.duration();
    let times: Vec<f64> = (0..args.samples)
        .map(|k| t_end * (k as f64 / (args.samples - 1) as f64))
        .collect();
    let states: Vec<MotionState<3>> = times.iter().map(|&t| traj.sample(t)).collect();
    let json = json!({
        "duration_s": t_end,
        "kind": match args.kind { Kind::Cubic => "cubic", Kind::Quintic => "quintic" },
        "t": times,
        "q_deg": states.iter().map(|s| deg(s.q)).collect::<Vec<_>>(),
        "qd_deg_s": states.iter().map(|s| deg(s.qd)).collect::<Vec<_>>(),
        "qdd_deg_s2": states.iter().map(|s| deg(s.qdd)).collect::<Vec<_>>(),
    });
    let mut human = format!("duration {t_end:.4} s\n     t (s)        q1        q2        q3  (deg)\n");
    for (t, s) in times.iter().zip(&states) {
        let q = deg(s.q);
        human += &format!("{t:10.4}{:10.3}{:10.3}{:10.3}\n", q[0], q[1], q[2]);
    }
    Ok(Report::new(json, human))
}

//! `traj`: a sampled joint trajectory.

use clap::{Args, ValueEnum};
use hephaestus_kinematics::ArmModel;
use hephaestus_motion::{MAX_SAMPLES, PlanError, PolynomialKind, PolynomialTrajectory, plan_joint_move};

use crate::kinematics::three;
use crate::output::{CommandResult, Failure, Report};
use crate::units::joints_in;

#[derive(Clone, Copy, ValueEnum)]
pub enum Kind {
    Cubic,
    Quintic,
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
    /// Cubic (velocities continuous) or quintic (accelerations continuous too).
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
    let kind = match args.kind {
        Kind::Cubic => PolynomialKind::Cubic,
        Kind::Quintic => PolynomialKind::Quintic,
    };
    plan_joint_move(arm, kind, &from, &to, args.duration).map_err(|e| match e {
        PlanError::Limits(v) => Failure::unmet(v),
        e => Failure::bad_input(e),
    })
}

pub fn traj(arm: &ArmModel, args: &TrajArgs, rad: bool) -> CommandResult {
    Report::of(&build(arm, args, rad)?.samples(args.samples))
}

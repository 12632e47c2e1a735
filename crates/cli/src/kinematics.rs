//! `fk`, `jacobian` and `ik`.

use std::io::{BufRead, Write};

use hephaestus_config::targets::{Target, Targets};
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use hephaestus_kinematics::{ArmModel, IkError, IkSolver, JointVector, NumericOptions, SteppingOptions};
use nalgebra::Vector3;
use serde_json::json;

use crate::output::{CommandResult, Failure, Report, stdout_failure};
use crate::units::{deg, joints_in};

#[derive(Args)]
pub struct JointArgs {
    /// Joint angles q1 q2 q3.
    #[arg(num_args = 3, value_names = ["Q1", "Q2", "Q3"], allow_negative_numbers = true, value_parser = crate::units::finite, required = true)]
    q: Vec<f64>,
}

impl JointArgs {
    fn joints(&self, arm: &ArmModel, rad: bool) -> Result<JointVector, Failure> {
        let q = joints_in(&three(&self.q)?, rad);
        check_limits(arm, &q)?;
        Ok(q)
    }
}

pub fn three(v: &[f64]) -> Result<[f64; 3], Failure> {
    let a: [f64; 3] = v
        .try_into()
        .map_err(|_| Failure::BadInput(format!("expected 3 values, got {}", v.len())))?;
    if a.iter().all(|x| x.is_finite()) {
        Ok(a)
    } else {
        Err(Failure::BadInput("values must be finite numbers".into()))
    }
}

/// Refuse joint angles outside the limits, naming the joint.
pub fn check_limits(arm: &ArmModel, q: &JointVector) -> Result<(), Failure> {
    arm.check_limits(q).map_err(Failure::unmet)
}

pub fn fk(arm: &ArmModel, args: &JointArgs, rad: bool) -> CommandResult {
    Report::of(&arm.forward_report(&args.joints(arm, rad)?))
}

pub fn jacobian(arm: &ArmModel, args: &JointArgs, rad: bool) -> CommandResult {
    Report::of(&arm.jacobian_report(&args.joints(arm, rad)?))
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SolverKind {
    Analytic,
    Numeric,
    Stepping,
}

#[derive(Args)]
pub struct IkArgs {
    /// Tool position X Y Z (mm, robot base frame).
    #[arg(num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true, value_parser = crate::units::finite, required_unless_present = "batch", conflicts_with = "batch")]
    target: Vec<f64>,
    /// analytic (the closed form, the branch nearest the seed), numeric (projected
    /// Levenberg–Marquardt from several starts) or stepping (the paper's Jacobian steps).
    #[arg(long, value_enum, default_value = "analytic")]
    solver: SolverKind,
    /// Starting guess / preferred solution Q1 Q2 Q3 (default: all zero).
    #[arg(long, num_args = 3, value_names = ["Q1", "Q2", "Q3"], allow_negative_numbers = true, value_parser = crate::units::finite)]
    seed: Option<Vec<f64>>,
    /// File with one target `x,y,z` a line (`-` for stdin); prints one JSON object a line.
    /// Exit status 0 when every line is solved, 3 when some target cannot be met, 2 when a line
    /// is malformed.
    #[arg(long, value_name = "FILE")]
    batch: Option<PathBuf>,
}

impl SolverKind {
    fn solver(self) -> IkSolver {
        match self {
            SolverKind::Analytic => IkSolver::Analytic,
            SolverKind::Numeric => IkSolver::Numeric(NumericOptions::default()),
            SolverKind::Stepping => IkSolver::Stepping(SteppingOptions::default()),
        }
    }
}

pub fn ik(arm: &ArmModel, args: &IkArgs, rad: bool, json_out: bool) -> CommandResult {
    let seed = match &args.seed {
        Some(s) => joints_in(&three(s)?, rad),
        None => JointVector::zeros(),
    };
    let solver = args.solver.solver();
    if let Some(path) = &args.batch {
        return batch(arm, path, &seed, &solver, json_out);
    }
    let target = Vector3::from(three(&args.target)?);
    Report::of(&arm.ik_report(&target, &seed, &solver).map_err(ik_failure)?)
}

fn ik_failure(e: IkError) -> Failure {
    match e {
        IkError::NotFinite { .. } | IkError::UnsupportedGeometry(_) => Failure::bad_input(e),
        _ => Failure::unmet(e),
    }
}

fn batch(
    arm: &ArmModel,
    path: &Path,
    seed: &JointVector,
    solver: &IkSolver,
    json_out: bool,
) -> CommandResult {
    let reader: Box<dyn BufRead> = if path.as_os_str() == "-" {
        Box::new(std::io::stdin().lock())
    } else {
        // Streamed, so no size limit; but a regular file (a FIFO blocks, a device never ends).
        let file = hephaestus_config::files::open_regular(path, u64::MAX).map_err(Failure::bad_input)?;
        Box::new(std::io::BufReader::new(file))
    };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let (mut unmet, mut malformed) = (0usize, 0usize);
    for read in Targets::new(reader) {
        let (n, target) = read.map_err(|e| Failure::BadInput(format!("{}: {e}", path.display())))?;
        let record = match target {
            Target::Malformed(why) => {
                malformed += 1;
                json!({ "line": n, "error": why })
            }
            Target::At(t) => match arm.solve_ik(&Vector3::from(t), seed, solver) {
                Ok(sol) => json!({ "line": n, "q_deg": deg(sol.q), "residual_mm": sol.residual_mm }),
                Err(e) => {
                    unmet += 1;
                    json!({ "line": n, "error": format!("line {n}: {e}") })
                }
            },
        };
        let written = if json_out {
            writeln!(out, "{record}")
        } else {
            match (&record["q_deg"], &record["error"]) {
                (serde_json::Value::Array(q), _) => writeln!(
                    out,
                    "line {n}: q = {:?}°",
                    q.iter().filter_map(|v| v.as_f64()).collect::<Vec<_>>()
                ),
                (_, e) => writeln!(out, "{}", e.as_str().unwrap_or_default()),
            }
        };
        written.map_err(stdout_failure)?;
    }
    out.flush().map_err(stdout_failure)?;
    let partial = |status, why| Failure::Partial {
        report: Report::printed(),
        status,
        why,
    };
    match (malformed, unmet) {
        (0, 0) => Ok(Report::printed()),
        (0, k) => Err(partial(
            3,
            format!("{k} target(s) of {} cannot be met", path.display()),
        )),
        (k, _) => Err(partial(
            2,
            format!("{k} line(s) of {} are malformed", path.display()),
        )),
    }
}

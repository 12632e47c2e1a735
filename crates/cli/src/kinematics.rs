//! `fk`, `jacobian` and `ik`.

use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use hephaestus_kinematics::{ArmModel, IkError, IkSolver, JointVector, NumericOptions, SteppingOptions};
use nalgebra::{IsometryMatrix3, Vector3};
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

fn matrix4(t: &IsometryMatrix3<f64>) -> [[f64; 4]; 4] {
    let m = t.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

pub fn fk(arm: &ArmModel, args: &JointArgs, rad: bool) -> CommandResult {
    let q = args.joints(arm, rad)?;
    let frames = arm.frames(&q);
    let p = arm.forward(&q);
    let json = json!({
        "q_deg": deg(q),
        "position_mm": [p.x, p.y, p.z],
        "transform": matrix4(frames.tool()),
        "frames": frames.0.iter().map(matrix4).collect::<Vec<_>>(),
    });
    let mut human = format!("tool at ({:.3}, {:.3}, {:.3}) mm\n", p.x, p.y, p.z);
    for (i, f) in frames.0.iter().enumerate() {
        let o = f.translation.vector;
        human += &format!("  T_0^{} origin ({:.3}, {:.3}, {:.3})\n", i + 1, o.x, o.y, o.z);
    }
    Ok(Report::new(json, human))
}

pub fn jacobian(arm: &ArmModel, args: &JointArgs, rad: bool) -> CommandResult {
    let q = args.joints(arm, rad)?;
    let j = arm.jacobian(&q);
    let rows: [[f64; 3]; 3] = std::array::from_fn(|r| std::array::from_fn(|c| j[(r, c)]));
    let m = arm.manipulability(&q);
    let human = format!("J (mm/rad) ={j}manipulability {m:.6e} mm³/rad³\n");
    Ok(Report::new(
        json!({ "jacobian": rows, "manipulability": m }),
        human,
    ))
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
    let sol = arm.solve_ik(&target, &seed, &solver).map_err(ik_failure)?;
    let solutions: Vec<[f64; 3]> = match solver {
        IkSolver::Analytic => arm
            .ik_branches(&target, seed[0])
            .map_err(ik_failure)?
            .feasible()
            .map(|b| deg(b.q))
            .collect(),
        _ => vec![deg(sol.q)],
    };
    let q = deg(sol.q);
    let json = json!({
        "q_deg": q,
        "solutions_deg": solutions,
        "residual_mm": sol.residual_mm,
        "iterations": sol.iterations,
        "solver": solver.name(),
    });
    let human = format!(
        "q = ({:.4}°, {:.4}°, {:.4}°), residual {:.2e} mm ({} solver)\n",
        q[0],
        q[1],
        q[2],
        sol.residual_mm,
        solver.name()
    );
    Ok(Report::new(json, human))
}

fn ik_failure(e: IkError) -> Failure {
    match e {
        IkError::NotFinite { .. } | IkError::UnsupportedGeometry(_) => Failure::bad_input(e),
        _ => Failure::unmet(e),
    }
}

/// Longest line `ik --batch` reads (bytes): a target is three numbers.
const BATCH_LINE_LIMIT: u64 = 4096;

/// A target line: `x,y,z` or `x y z`, exactly three finite numbers.
fn parse_target(text: &str) -> Option<[f64; 3]> {
    let fields: Vec<&str> = if text.contains(',') {
        text.split(',').map(str::trim).collect()
    } else {
        text.split_whitespace().collect()
    };
    let values: Vec<f64> = fields
        .iter()
        .map(|f| f.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()?;
    values.try_into().ok()
}

/// The next line of `reader` into `buf` (without its newline), at most `BATCH_LINE_LIMIT`
/// bytes; `Ok(false)` at the end.
fn next_line(reader: &mut dyn BufRead, buf: &mut Vec<u8>) -> std::io::Result<bool> {
    buf.clear();
    let n = reader.take(BATCH_LINE_LIMIT + 1).read_until(b'\n', buf)?;
    if buf.last() == Some(&b'\n') {
        buf.pop();
    } else if n as u64 > BATCH_LINE_LIMIT {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("longer than {BATCH_LINE_LIMIT} bytes"),
        ));
    }
    Ok(n > 0)
}

fn batch(
    arm: &ArmModel,
    path: &Path,
    seed: &JointVector,
    solver: &IkSolver,
    json_out: bool,
) -> CommandResult {
    let mut reader: Box<dyn BufRead> = if path.as_os_str() == "-" {
        Box::new(std::io::stdin().lock())
    } else {
        // Streamed, so no size limit; but a regular file (a FIFO blocks, a device never ends).
        let file = hephaestus_config::files::open_regular(path, u64::MAX).map_err(Failure::bad_input)?;
        Box::new(std::io::BufReader::new(file))
    };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let (mut unmet, mut malformed) = (0usize, 0usize);
    let mut buf = Vec::new();
    let mut n = 0;
    loop {
        n += 1;
        let more = next_line(&mut reader, &mut buf)
            .map_err(|e| Failure::BadInput(format!("{}: line {n}: {e}", path.display())))?;
        if !more {
            break;
        }
        let line = String::from_utf8_lossy(&buf);
        let text = line.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let record = match parse_target(text) {
            None => {
                malformed += 1;
                json!({ "line": n, "error": format!("line {n}: expected three finite numbers `x,y,z`, got `{text}`") })
            }
            Some(t) => match arm.solve_ik(&Vector3::from(t), seed, solver) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_are_exactly_three_finite_numbers() {
        assert_eq!(parse_target("100,0,140"), Some([100.0, 0.0, 140.0]));
        assert_eq!(parse_target(" 100 , 0 , 140 "), Some([100.0, 0.0, 140.0]));
        assert_eq!(parse_target("100 0\t140"), Some([100.0, 0.0, 140.0]));
        for bad in [
            "100,,0,140",
            "100,0,140,",
            "100,0",
            "1,2,3,4",
            "1,nan,3",
            "1,inf,3",
            "a,b,c",
            ",1,2",
        ] {
            assert_eq!(parse_target(bad), None, "{bad}");
        }
    }

    #[test]
    fn an_endless_line_is_refused_not_buffered() {
        let mut zeros = std::io::BufReader::new(std::io::repeat(0).take(1 << 30));
        let mut buf = Vec::new();
        let err = next_line(&mut zeros, &mut buf).unwrap_err();
        assert!(err.to_string().contains("longer than"), "{err}");
        assert!(buf.len() as u64 <= BATCH_LINE_LIMIT + 1);
    }
}

//! The answers a person asks the model for — where the tool is, the Jacobian, the joint angles
//! for a point — as values that serialise (angles in degrees, lengths in millimetres: the JSON
//! the command line prints and the Python package returns) and print themselves.

use std::fmt;

use nalgebra::{IsometryMatrix3, Matrix3, Vector3};
use serde::Serialize;

use crate::units::deg;
use crate::{ArmModel, IkError, IkSolver, JointVector};

/// A homogeneous transform as rows.
type Rows4 = [[f64; 4]; 4];

fn rows(t: &IsometryMatrix3<f64>) -> Rows4 {
    let m = t.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

/// Forward kinematics at one pose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForwardReport {
    /// The joint angles (°).
    pub q_deg: [f64; 3],
    /// The tool's position (robot frame, mm).
    pub position_mm: [f64; 3],
    /// The tool pose `T_0^4`.
    pub transform: Rows4,
    /// Every DH frame, the base's first.
    pub frames: Vec<Rows4>,
}

impl fmt::Display for ForwardReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.position_mm;
        writeln!(f, "tool at ({x:.3}, {y:.3}, {z:.3}) mm")?;
        for (i, t) in self.frames.iter().enumerate() {
            let (x, y, z) = (t[0][3], t[1][3], t[2][3]);
            writeln!(f, "  T_0^{} origin ({x:.3}, {y:.3}, {z:.3})", i + 1)?;
        }
        Ok(())
    }
}

/// The position Jacobian at one pose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JacobianReport {
    /// ∂(tool position)/∂q, rows x y z (mm/rad).
    pub jacobian: [[f64; 3]; 3],
    /// Yoshikawa's manipulability, |det J| (mm³/rad³).
    pub manipulability: f64,
}

impl fmt::Display for JacobianReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let j = Matrix3::from_fn(|r, c| self.jacobian[r][c]);
        writeln!(
            f,
            "J (mm/rad) ={j}manipulability {:.6e} mm³/rad³",
            self.manipulability
        )
    }
}

/// Inverse kinematics for one point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IkReport {
    /// The solution (°).
    pub q_deg: [f64; 3],
    /// Every solution within the limits (the closed form's branches; the one found otherwise).
    pub solutions_deg: Vec<[f64; 3]>,
    /// |FK(q) − target| (mm).
    pub residual_mm: f64,
    /// Solver iterations.
    pub iterations: u32,
    /// The solver's name.
    pub solver: &'static str,
}

impl fmt::Display for IkReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let q = self.q_deg;
        writeln!(
            f,
            "q = ({:.4}°, {:.4}°, {:.4}°), residual {:.2e} mm ({} solver)",
            q[0], q[1], q[2], self.residual_mm, self.solver
        )
    }
}

impl ArmModel {
    /// Forward kinematics at `q`, with every frame.
    pub fn forward_report(&self, q: &JointVector) -> ForwardReport {
        let frames = self.frames(q);
        ForwardReport {
            q_deg: deg(*q),
            position_mm: self.forward(q).into(),
            transform: rows(frames.tool()),
            frames: frames.0.iter().map(rows).collect(),
        }
    }

    /// The Jacobian and manipulability at `q`.
    pub fn jacobian_report(&self, q: &JointVector) -> JacobianReport {
        let j = self.jacobian(q);
        JacobianReport {
            jacobian: std::array::from_fn(|r| std::array::from_fn(|c| j[(r, c)])),
            manipulability: self.manipulability(q),
        }
    }

    /// The joint angles that put the tool at `target` by `solver` from `seed`, with the other
    /// solutions (the closed form's feasible branches).
    pub fn ik_report(
        &self,
        target: &Vector3<f64>,
        seed: &JointVector,
        solver: &IkSolver,
    ) -> Result<IkReport, IkError> {
        let sol = self.solve_ik(target, seed, solver)?;
        let solutions_deg = match solver {
            IkSolver::Analytic => self
                .ik_branches(target, seed[0])?
                .feasible()
                .map(|b| deg(b.q))
                .collect(),
            _ => vec![deg(sol.q)],
        };
        Ok(IkReport {
            q_deg: deg(sol.q),
            solutions_deg,
            residual_mm: sol.residual_mm,
            iterations: sol.iterations,
            solver: solver.name(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reports_say_the_models_numbers() {
        let arm = ArmModel::hephaestus();
        let q = JointVector::new(0.0, 0.5, -0.3);
        let fk = arm.forward_report(&q);
        let p = arm.forward(&q);
        assert_eq!(fk.position_mm, [p.x, p.y, p.z]);
        let origin = [fk.transform[0][3], fk.transform[1][3], fk.transform[2][3]];
        assert!(
            (0..3).all(|i| (origin[i] - fk.position_mm[i]).abs() < 1e-9),
            "{origin:?} vs {fk}"
        );
        assert_eq!(fk.frames.len(), 4);
        let ik = arm
            .ik_report(&p, &JointVector::zeros(), &IkSolver::Analytic)
            .unwrap();
        assert!(ik.residual_mm < 1e-6, "{ik}");
        assert!(
            ik.solutions_deg
                .iter()
                .any(|s| (0..3).all(|i| (s[i] - fk.q_deg[i]).abs() < 1e-6))
        );
        let jr = arm.jacobian_report(&q);
        assert_eq!(jr.jacobian[2][1], arm.jacobian(&q)[(2, 1)]);
        assert!(jr.to_string().contains("manipulability"));
    }
}

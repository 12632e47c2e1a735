//! Position inverse kinematics: three solvers behind [`ArmModel::solve_ik`].
//!
//! - [`IkSolver::Analytic`]: the closed-form geometric solution, every branch (base front/back ×
//!   elbow up/down), choosing the in-limit branch nearest the seed.
//! - [`IkSolver::Numeric`]: projected Levenberg–Marquardt on the FK residual, multi-start.
//! - [`IkSolver::Stepping`]: the paper's task-space proportional stepping `q += h·J⁻¹(x* − x)`,
//!   stopping once the error is inside its bound.
//!
//! A failure says why: out of reach (by how far), outside a joint's limits (which joint, by how
//! much), or no convergence.

/// How far outside the workspace a target may lie and still be met on its edge (mm): far
/// below any servo's resolution, far above the rounding of a target typed to four decimals.
pub const EDGE_TOLERANCE_MM: f64 = 1e-3;

use std::f64::consts::{PI, TAU};

use nalgebra::{Matrix3, Point3, Vector3};

use crate::model::{ArmModel, JointLimits, JointVector, LimitViolation};

/// Which solver [`ArmModel::solve_ik`] runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkSolver {
    /// The closed form: every branch, the one nearest the seed within limits.
    Analytic,
    /// Projected Levenberg–Marquardt from several starts.
    Numeric(NumericOptions),
    /// The paper's task-space stepping with the Jacobian.
    Stepping(SteppingOptions),
}

impl IkSolver {
    /// Its name in reports (`analytic`, `numeric`, `stepping`).
    pub fn name(&self) -> &'static str {
        match self {
            IkSolver::Analytic => "analytic",
            IkSolver::Numeric(_) => "numeric",
            IkSolver::Stepping(_) => "stepping",
        }
    }
}

/// Levenberg–Marquardt settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NumericOptions {
    /// Converged when |FK(q) − x| is below this (mm).
    pub tolerance_mm: f64,
    /// Iterations per start before trying the next start.
    pub max_iterations: u32,
}

impl Default for NumericOptions {
    fn default() -> Self {
        NumericOptions {
            tolerance_mm: 1e-10,
            max_iterations: 60,
        }
    }
}

/// Task-space proportional stepping settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteppingOptions {
    /// Fraction of the Newton step taken each iteration (the paper's h), in (0, 1].
    pub gain: f64,
    /// Stop once |FK(q) − x| is below this (mm); the answer's error is about this big.
    pub error_bound_mm: f64,
    /// Most iterations per start.
    pub max_iterations: u32,
    /// Largest joint change per iteration (rad), for stability near singularities.
    pub max_step_rad: f64,
}

impl Default for SteppingOptions {
    fn default() -> Self {
        SteppingOptions {
            gain: 0.5,
            error_bound_mm: 0.01,
            max_iterations: 400,
            max_step_rad: 0.3,
        }
    }
}

/// A solved target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint angles (rad), within the joint limits.
    pub q: JointVector,
    /// |FK(q) − target| (mm).
    pub residual_mm: f64,
    /// Solver iterations over all starts (0 for the closed form).
    pub iterations: u32,
}

/// Which side of the base joint 1 faces the target from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseSide {
    /// The arm's reach direction points at the target.
    Front,
    /// Joint 1 turned half a turn; the arm reaches back over the base.
    Back,
}

/// Elbow above or below the shoulder–tool line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Elbow {
    /// Elbow above the line.
    Up,
    /// Elbow below the line.
    Down,
}

/// One geometric solution of the closed form, within limits or not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkBranch {
    /// Joint angles (rad).
    pub q: JointVector,
    /// Reaching forward or back over the base.
    pub base: BaseSide,
    /// Elbow up or down.
    pub elbow: Elbow,
    /// Largest limit violation: (joint index, rad outside), `None` when within limits.
    pub violation: Option<(usize, f64)>,
}

/// Every closed-form branch for a target (up to four), without allocating.
#[derive(Debug, Clone, Copy)]
pub struct IkBranches {
    items: [IkBranch; 4],
    len: usize,
}

impl IkBranches {
    /// The branches.
    pub fn iter(&self) -> impl Iterator<Item = &IkBranch> {
        self.items[..self.len].iter()
    }

    /// Branches within the joint limits.
    pub fn feasible(&self) -> impl Iterator<Item = &IkBranch> {
        self.iter().filter(|b| b.violation.is_none())
    }

    /// How many branches.
    pub fn len(&self) -> usize {
        self.len
    }

    /// No branch.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Why a target has no solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The target is not a finite point.
    #[error("target {target:?} mm is not a finite point")]
    NotFinite {
        /// The target (mm).
        target: [f64; 3],
    },
    #[error(
        "target ({:.2}, {:.2}, {:.2}) mm is out of reach: {distance_mm:.2} mm {} the arm's reach",
        .target[0], .target[1], .target[2], if *.too_far { "beyond" } else { "inside" }
    )]
    /// The target is beyond the arm's reach (or inside its dead zone).
    Unreachable {
        /// The target (mm).
        target: [f64; 3],
        /// How far outside the reachable shell (mm).
        distance_mm: f64,
        /// Beyond the reach (not inside the dead zone).
        too_far: bool,
    },
    #[error(
        "target ({:.2}, {:.2}, {:.2}) mm needs {violation}, {:.2}° beyond them",
        .target[0], .target[1], .target[2], crate::units::degrees(*.excess)
    )]
    /// Every solution puts a joint outside its limits.
    JointLimit {
        /// The target (mm).
        target: [f64; 3],
        /// The worst joint of the solution nearest the limits.
        #[source]
        violation: LimitViolation,
        /// How far outside its limits that is (rad).
        excess: f64,
    },
    #[error(
        "{solver} IK did not converge to ({:.2}, {:.2}, {:.2}) mm: residual {residual_mm:.3e} mm after {iterations} iterations",
        .target[0], .target[1], .target[2]
    )]
    /// An iterative solver did not converge.
    NoConvergence {
        /// The solver.
        solver: &'static str,
        /// The target (mm).
        target: [f64; 3],
        /// The smallest residual reached (mm).
        residual_mm: f64,
        /// Iterations used.
        iterations: u32,
    },
    /// The closed form cannot solve this arm (the reason).
    #[error("the closed-form solver does not fit this arm's geometry: {0}")]
    UnsupportedGeometry(&'static str),
}

/// The representative of angle `q` (mod 2π) nearest the middle of `limits`. Inputs within a few
/// turns step by whole turns (exact, where a floating-point remainder is not); anything farther
/// (or not finite) is reduced by the remainder first, so no input loops for long.
fn wrap_near(mut q: f64, limits: &JointLimits) -> f64 {
    let c = limits.center();
    if !(q - c).is_finite() {
        return q;
    }
    if (q - c).abs() > 4.0 * TAU {
        q = c + (q - c).rem_euclid(TAU);
    }
    while q - c > PI {
        q -= TAU;
    }
    while q - c < -PI {
        q += TAU;
    }
    q
}

impl ArmModel {
    /// Solve for the joint angles that put the tool at `target` (mm, base frame).
    ///
    /// `seed` picks among several solutions and starts the iterative solvers.
    ///
    /// ```
    /// use hephaestus_kinematics::{ArmModel, IkSolver, JointVector};
    /// let arm = ArmModel::hephaestus();
    /// let target = nalgebra::Vector3::new(100.0, 0.0, 140.0);
    /// let sol = arm.solve_ik(&target, &JointVector::zeros(), &IkSolver::Analytic).unwrap();
    /// assert!((arm.forward(&sol.q) - target).norm() < 1e-9);
    /// ```
    pub fn solve_ik(
        &self,
        target: &Vector3<f64>,
        seed: &JointVector,
        solver: &IkSolver,
    ) -> Result<IkSolution, IkError> {
        if !target.iter().all(|v| v.is_finite()) {
            return Err(IkError::NotFinite {
                target: (*target).into(),
            });
        }
        match solver {
            IkSolver::Analytic => self.solve_analytic(target, seed),
            IkSolver::Numeric(o) => self.solve_numeric(target, seed, o),
            IkSolver::Stepping(o) => self.solve_stepping(target, seed, o),
        }
    }

    fn check_closed_form_geometry(&self) -> Result<(), IkError> {
        let [j1, j2, j3] = &self.joints;
        if j1.dh.cos_alpha().abs() > 1e-9 {
            return Err(IkError::UnsupportedGeometry("joint 1 must have α = ±90°"));
        }
        if j2.dh.sin_alpha().abs() > 1e-9 || j2.dh.cos_alpha() < 0.0 {
            return Err(IkError::UnsupportedGeometry(
                "joint 2 must have α = 0 (joints 2 and 3 parallel)",
            ));
        }
        if j2.dh.d.abs() > 1e-9 || j3.dh.d.abs() > 1e-9 {
            return Err(IkError::UnsupportedGeometry("joints 2 and 3 must have d = 0"));
        }
        if j2.dh.a <= 0.0 || j3.dh.a <= 0.0 {
            return Err(IkError::UnsupportedGeometry("links 2 and 3 must have a > 0"));
        }
        Ok(())
    }

    /// Every closed-form solution for `target`, in or out of the joint limits.
    ///
    /// On the base axis joint 1 is free; `seed_q1` is used there. Errors when the target is
    /// out of reach of every branch.
    pub fn ik_branches(&self, target: &Vector3<f64>, seed_q1: f64) -> Result<IkBranches, IkError> {
        self.check_closed_form_geometry()?;
        let [j1, j2, j3] = &self.joints;
        let (a1, a2, a3) = (j1.dh.a, j2.dh.a, j3.dh.a);
        let sa1 = j1.dh.sin_alpha();
        // Target in the frame joint 1 turns in.
        let p = self
            .base_transform
            .inverse_transform_point(&Point3::from(*target));
        // Planar coordinates in the plane of links 2–3: v from the joint-1 row's height.
        let v = (p.z - j1.dh.d) * sa1;
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        let azimuth = if rho > 1e-12 {
            p.y.atan2(p.x)
        } else {
            seed_q1 + j1.dh.theta
        };

        let reach_max = a2 + a3;
        let reach_min = (a2 - a3).abs();
        let mut items = [IkBranch {
            q: JointVector::zeros(),
            base: BaseSide::Front,
            elbow: Elbow::Up,
            violation: None,
        }; 4];
        let mut len = 0;
        let mut nearest_miss: Option<(f64, bool)> = None;
        // Elbow angle magnitude depends only on the planar distance, shared by both elbows.
        for (base, theta1, u) in [
            (BaseSide::Front, azimuth, rho - a1),
            (BaseSide::Back, azimuth + PI, -rho - a1),
        ] {
            let r2 = u * u + v * v;
            let r = r2.sqrt();
            let miss = if r > reach_max {
                Some((r - reach_max, true))
            } else if r < reach_min {
                Some((reach_min - r, false))
            } else {
                None
            };
            if let Some((d, far)) = miss {
                // A target typed to a few decimals on the very edge of the workspace must not
                // be unreachable: within a micrometre, take the edge.
                if d > EDGE_TOLERANCE_MM {
                    if nearest_miss.is_none_or(|(best, _)| d < best) {
                        nearest_miss = Some((d, far));
                    }
                    continue;
                }
            }
            let cos_phi3 = ((r2 - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)).clamp(-1.0, 1.0);
            let phi3 = cos_phi3.acos();
            let sin_phi3 = phi3.sin();
            let line = v.atan2(u);
            let tilt = (a3 * sin_phi3).atan2(a2 + a3 * cos_phi3);
            for sign in [1.0, -1.0] {
                let phi2 = line - sign * tilt;
                let q = JointVector::new(
                    wrap_near(theta1 - j1.dh.theta, &j1.limits),
                    wrap_near(phi2 - j2.dh.theta, &j2.limits),
                    wrap_near(sign * phi3 - j3.dh.theta, &j3.limits),
                );
                // The elbow sits on the side of the shoulder–tool line given by −sign (it is
                // rotated by −sign·tilt from the line); that side points up in the base frame
                // when u·sin α1 agrees with it.
                let up = -sign * u * sa1 >= 0.0;
                items[len] = IkBranch {
                    q,
                    base,
                    elbow: if up { Elbow::Up } else { Elbow::Down },
                    violation: self.limit_violation(&q),
                };
                len += 1;
            }
        }
        if len == 0 {
            let (distance_mm, too_far) = nearest_miss.unwrap_or((0.0, true));
            return Err(IkError::Unreachable {
                target: (*target).into(),
                distance_mm,
                too_far,
            });
        }
        Ok(IkBranches { items, len })
    }

    fn solve_analytic(&self, target: &Vector3<f64>, seed: &JointVector) -> Result<IkSolution, IkError> {
        let branches = self.ik_branches(target, seed[0])?;
        let best = branches.feasible().min_by(|a, b| {
            (a.q - seed)
                .norm_squared()
                .total_cmp(&(b.q - seed).norm_squared())
        });
        match best {
            Some(b) => Ok(IkSolution {
                q: b.q,
                residual_mm: (self.forward(&b.q) - target).norm(),
                iterations: 0,
            }),
            None => Err(self.limit_error(target, &branches)),
        }
    }

    /// The branch that misses the limits by the least, reported by its worst joint.
    fn limit_error(&self, target: &Vector3<f64>, branches: &IkBranches) -> IkError {
        let (b, (joint, excess)) = branches
            .iter()
            .filter_map(|b| b.violation.map(|v| (b, v)))
            .min_by(|a, b| a.1.1.total_cmp(&b.1.1))
            .expect("limit_error is only called when every branch violates a limit");
        IkError::JointLimit {
            target: (*target).into(),
            violation: LimitViolation {
                joint,
                name: self.joints[joint].name.clone(),
                angle: b.q[joint],
                limits: self.joints[joint].limits,
            },
            excess,
        }
    }

    /// After an iterative solver fails, say why in geometric terms when the closed form can.
    fn diagnose(
        &self,
        target: &Vector3<f64>,
        solver: &'static str,
        residual_mm: f64,
        iterations: u32,
    ) -> IkError {
        let no_convergence = IkError::NoConvergence {
            solver,
            target: (*target).into(),
            residual_mm,
            iterations,
        };
        match self.ik_branches(target, 0.0) {
            Err(IkError::UnsupportedGeometry(_)) => no_convergence,
            Err(e) => e,
            Ok(b) if b.feasible().next().is_none() => self.limit_error(target, &b),
            Ok(_) => no_convergence,
        }
    }

    /// Starting points for the iterative solvers: the caller's seed, then the target's azimuth
    /// from the front and from the back (reaching over the base), each with the shoulder and
    /// elbow mid-range and leaning either way.
    fn starts(&self, target: &Vector3<f64>, seed: &JointVector) -> impl Iterator<Item = JointVector> + '_ {
        let [j1, j2, j3] = &self.joints;
        let p = self
            .base_transform
            .inverse_transform_point(&Point3::from(*target));
        let azimuth = p.y.atan2(p.x) - j1.dh.theta;
        let seed = self.clamp_to_limits(seed);
        let span2 = j2.limits.max - j2.limits.min;
        let shoulders = [
            j2.limits.center(),
            j2.limits.min + 0.2 * span2,
            j2.limits.max - 0.2 * span2,
        ];
        std::iter::once(seed).chain([0.0, PI].into_iter().flat_map(move |flip| {
            let q1 = j1.limits.clamp(wrap_near(azimuth + flip, &j1.limits));
            shoulders.map(|q2| JointVector::new(q1, q2, j3.limits.center()))
        }))
    }

    fn solve_numeric(
        &self,
        target: &Vector3<f64>,
        seed: &JointVector,
        o: &NumericOptions,
    ) -> Result<IkSolution, IkError> {
        let mut iterations = 0;
        let mut best = f64::INFINITY;
        let mut best_q = *seed;
        for start in self.starts(target, seed) {
            let mut q = start;
            let mut e = target - self.forward(&q);
            let mut err = e.norm();
            let mut lambda = 1e-3;
            for _ in 0..o.max_iterations {
                if err < o.tolerance_mm {
                    break;
                }
                iterations += 1;
                let lm = |j: &Matrix3<f64>| {
                    let jtj = j.transpose() * j;
                    let damped = jtj
                        + Matrix3::from_diagonal(&(jtj.diagonal() * lambda))
                        + Matrix3::identity() * (lambda * 1e-6);
                    damped.cholesky().map(|c| c.solve(&(j.transpose() * e)))
                };
                let Some(step) = self.active_set_step(&q, self.jacobian(&q), lm) else {
                    lambda *= 10.0;
                    continue;
                };
                let candidate = self.clamp_to_limits(&(q + step));
                let e_new = target - self.forward(&candidate);
                let err_new = e_new.norm();
                if err_new < err {
                    (q, e, err) = (candidate, e_new, err_new);
                    lambda = (lambda * 0.2).max(1e-12);
                } else {
                    lambda *= 8.0;
                    if lambda > 1e8 {
                        break; // stuck against a limit or in a local minimum: next start
                    }
                }
            }
            if err < o.tolerance_mm {
                return Ok(IkSolution {
                    q,
                    residual_mm: err,
                    iterations,
                });
            }
            if err < best {
                (best, best_q) = (err, q);
            }
        }
        // Stuck within a micrometre from every start: a target on the workspace's edge, met as
        // closely as the arm can (the residual says how closely). Only after every start, since
        // one start can stall a micrometre off against a limit where another meets the target.
        if best < EDGE_TOLERANCE_MM {
            return Ok(IkSolution {
                q: best_q,
                residual_mm: best,
                iterations,
            });
        }
        Err(self.diagnose(target, "numeric", best, iterations))
    }

    /// A step `solve(J)`, with the joints already at a limit and pushed further left out (their
    /// columns of J zeroed) so the free joints take up the motion instead of stalling.
    fn active_set_step(
        &self,
        q: &JointVector,
        mut j: Matrix3<f64>,
        solve: impl Fn(&Matrix3<f64>) -> Option<JointVector>,
    ) -> Option<JointVector> {
        let mut dq = solve(&j)?;
        for _ in 0..2 {
            let mut blocked = false;
            for i in 0..3 {
                let l = &self.joints[i].limits;
                let pushing = (q[i] <= l.min && dq[i] < 0.0) || (q[i] >= l.max && dq[i] > 0.0);
                if pushing && j.column(i).norm_squared() > 0.0 {
                    j.set_column(i, &Vector3::zeros());
                    blocked = true;
                }
            }
            if !blocked {
                break;
            }
            dq = solve(&j)?;
        }
        Some(dq)
    }

    fn solve_stepping(
        &self,
        target: &Vector3<f64>,
        seed: &JointVector,
        o: &SteppingOptions,
    ) -> Result<IkSolution, IkError> {
        let mut iterations = 0;
        let mut best = f64::INFINITY;
        for start in self.starts(target, seed) {
            let mut q = start;
            for _ in 0..o.max_iterations {
                let e = target - self.forward(&q);
                let err = e.norm();
                if err < o.error_bound_mm {
                    return Ok(IkSolution {
                        q,
                        residual_mm: err,
                        iterations,
                    });
                }
                best = best.min(err);
                iterations += 1;
                // q̇ = J⁻¹ e; a whisker of damping keeps the step finite at a singularity.
                let newton = |j: &Matrix3<f64>| {
                    Some(j.transpose() * (j * j.transpose() + Matrix3::identity() * 1e-6).try_inverse()? * e)
                };
                let Some(mut dq) = self.active_set_step(&q, self.jacobian(&q), newton) else {
                    break;
                };
                dq *= o.gain;
                let n = dq.norm();
                if n > o.max_step_rad {
                    dq *= o.max_step_rad / n;
                }
                let next = self.clamp_to_limits(&(q + dq));
                if (next - q).norm() < 1e-15 {
                    break; // pinned against a limit
                }
                q = next;
            }
        }
        Err(self.diagnose(target, "stepping", best, iterations))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_many_turns_away_wrap_at_once_near_the_middle() {
        let limits = JointLimits::new(-1.0, 1.0);
        // Within a few turns: by whole turns, exactly.
        assert_eq!(wrap_near(0.5 + 3.0 * TAU, &limits), 0.5 + 3.0 * TAU - 3.0 * TAU);
        // 1e15 rad stepped turn by turn would take 1.6e14 steps.
        for q in [1e15, -1e15, 1e300] {
            let w = wrap_near(q, &limits);
            assert!((w - limits.center()).abs() <= PI, "{q} → {w}");
        }
        assert!(wrap_near(f64::NAN, &limits).is_nan());
    }
}

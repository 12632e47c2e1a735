//! The board's place in the robot's frame, and the shoulder's and elbow's zero, fitted to what
//! the calibrated camera sees of a ball held in the gripper at several poses.
//!
//! Each sighting is a ray (from the camera through the ball's image centre, in the board's
//! frame); the arm says where the ball's centre is in the robot's frame (the tool point, by
//! forward kinematics of the joints read). The fit moves the robot → board transform (and the
//! joints' zero) until every predicted centre lies on its ray: the residual of a sighting is
//! the predicted centre's distance from its ray (mm), so no height above the board is assumed.
//!
//! The base's zero is not fitted: turning joint 1's zero turns every pose about the base's
//! axis, exactly as turning the board about that axis does, so no camera can tell them apart;
//! the board's fitted yaw takes it, and every pose the arm reaches lands where the camera says
//! it does.

use hephaestus_camera::{BoardPose, BoardToRobot, Camera, camera_in_board};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_vision::{OutlineSeen, fit_circle};
use nalgebra::{DMatrix, DVector, Matrix4, Rotation3, Vector2, Vector3};
use serde::Serialize;

mod design;
mod solver;
#[cfg(test)]
pub(crate) mod tests;

pub use design::choose_poses;
use solver::{Model, Ray, condition, initial_guess, least_squares};

/// The joints whose zero the camera can tell (0-based): the shoulder and the elbow.
pub const FITTED_JOINTS: [usize; 2] = [1, 2];

/// Above this, the fit's scaled Jacobian is too ill-conditioned to determine the parameters
/// (the poses lie on a line, or too few differ).
pub const MAX_CONDITION: f64 = 1e3;

/// One look at the held ball: the joints as the arm read them, and where the camera saw the
/// ball's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    /// The joints read (rad), under the configured offsets.
    pub q: JointVector,
    /// The ball's centre in the image (px): the centre of the circle through the part of its
    /// outline `seen`.
    pub pixel: Vector2<f64>,
    /// Which part of the outline the circle went through ([`OutlineSeen::ALL`]: the whole).
    pub seen: OutlineSeen,
}

/// What is fitted and against what.
#[derive(Debug, Clone, Copy)]
pub struct FitProblem<'a> {
    /// The arm, with the configured offsets.
    pub model: &'a ArmModel,
    /// The calibrated camera.
    pub camera: &'a Camera,
    /// The board's pose seen from it (board → camera).
    pub pose: &'a BoardPose,
    /// Where the configuration puts the board: where the fit starts.
    pub start: BoardToRobot,
    /// Fit the shoulder's and elbow's zero too.
    pub offsets: bool,
    /// The held ball's radius (mm): a sphere's outline is not centred on its centre's image
    /// (it lies outward of it, the more so the nearer the ball), nor is the circle through a
    /// part of it, and each sighting is corrected for the part it saw. 0: no correction.
    pub ball_radius_mm: f64,
    /// The height of the table the board lies on (robot frame, mm), if it does: a board on a
    /// table is flat to about [`TILT_PRIOR_DEG`] and at its height to about
    /// [`HEIGHT_PRIOR_MM`], which the fit is told. Without it, a tilt of the board and a change
    /// of the shoulder's zero move the sightings nearly alike.
    pub table_z_mm: Option<f64>,
}

/// How flat a board lying on the table is taken to be (degrees, one standard deviation).
pub const TILT_PRIOR_DEG: f64 = 1.0;
/// How near the table's height a board lying on it is taken to be (mm, one standard deviation).
pub const HEIGHT_PRIOR_MM: f64 = 2.0;
/// A sighting's error the priors are weighed against (mm, one standard deviation).
pub(crate) const SIGHTING_MM: f64 = 0.3;

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// Fewer sightings than the parameters need.
    #[error("{kept} sightings kept, the fit needs at least {need}")]
    TooFew {
        /// Kept.
        kept: usize,
        /// Needed.
        need: usize,
    },
    /// The sightings do not determine the fit.
    #[error(
        "the poses do not determine the board's place (condition {condition:.0}, above {MAX_CONDITION:.0}): poses on a line, or too few that differ"
    )]
    Undetermined {
        /// The scaled Jacobian's condition number.
        condition: f64,
    },
    /// A sighting's pixel gives no ray through the lens.
    #[error("sighting {index}: pixel ({u:.1}, {v:.1}) is outside the lens's view")]
    OutsideLens {
        /// Its index.
        index: usize,
        /// Its pixel.
        u: f64,
        /// Its pixel.
        v: f64,
    },
}

/// A sighting's part in the fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Residual {
    /// Its index among the sightings given.
    pub index: usize,
    /// The fitted centre's distance from its ray (mm).
    pub residual_mm: f64,
    /// Why it was left out of the fit, if it was.
    pub left_out: Option<String>,
}

/// How well the fit is known: one standard error each.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StandardErrors {
    /// The board's place, at the poses' centre (mm).
    pub position_mm: f64,
    /// The board's turn (degrees).
    pub rotation_deg: f64,
    /// The shoulder's and elbow's zero (degrees), when fitted.
    pub offsets_deg: Option<[f64; 2]>,
}

/// The fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmFit {
    /// The board's place in the robot's frame.
    #[serde(skip)]
    pub board_to_robot: BoardToRobot,
    /// The joints' new offsets (degrees, the `[arm]` section's `offset_deg`), when fitted:
    /// joint 1's as configured.
    pub offsets_deg: Option<[f64; 3]>,
    /// How far the board's origin moved from where the configuration put it (robot frame, mm).
    pub board_moved_mm: [f64; 3],
    /// How far the board turned from the configuration's (degrees).
    pub board_turned_deg: f64,
    /// How the offsets changed (degrees), when fitted.
    pub offsets_changed_deg: Option<[f64; 3]>,
    /// One standard error each.
    pub standard_errors: StandardErrors,
    /// The scaled Jacobian's condition number.
    pub condition: f64,
    /// Each sighting's residual, and the left-out ones' reasons.
    pub residuals: Vec<Residual>,
    /// The root mean square of the kept residuals (mm).
    pub rms_mm: f64,
}

impl ArmFit {
    /// The largest kept residual (mm).
    pub fn worst_kept_mm(&self) -> f64 {
        self.residuals
            .iter()
            .filter(|r| r.left_out.is_none())
            .map(|r| r.residual_mm)
            .fold(0.0, f64::max)
    }
}

/// Fit `problem` to `sightings`, leaving out (one at a time, the worst first, at most a quarter
/// of them) any sighting off by more than four times the others' median and more than
/// `outlier_floor_mm`: a ball misread, or something else taken for it.
pub fn fit(problem: &FitProblem, sightings: &[Sighting], outlier_floor_mm: f64) -> Result<ArmFit, FitError> {
    let first = fit_pixels(problem, sightings, outlier_floor_mm)?;
    if problem.ball_radius_mm <= 0.0 {
        return Ok(first);
    }
    // Each outline's centre moved to where the ball's centre would be seen, by where the first
    // fit puts the ball; then fitted again.
    let to_board = first
        .board_to_robot
        .to_matrix()
        .try_inverse()
        .unwrap_or_else(Matrix4::identity);
    let changes = first.offsets_changed_deg.unwrap_or([0.0; 3]);
    let corrected: Vec<Sighting> = sightings
        .iter()
        .map(|s| {
            let mut q = s.q;
            for j in FITTED_JOINTS {
                q[j] -= problem.model.joints()[j].actuator_direction * changes[j].to_radians();
            }
            let centre = (to_board * problem.model.forward(&q).push(1.0)).xyz();
            let shift = silhouette_shift(
                problem.camera,
                problem.pose,
                &centre,
                problem.ball_radius_mm,
                s.seen,
            );
            Sighting {
                pixel: s.pixel + shift.unwrap_or_default(),
                ..*s
            }
        })
        .collect();
    fit_pixels(problem, &corrected, outlier_floor_mm)
}

/// How far a ball of radius `r` centred at board point `centre` is seen from the centre of the
/// circle through the part `seen` of its outline (the rim of the cone from the camera that
/// touches it, through the lens): off the lens's axis the outline is no circle, so the circle
/// through a part of it is centred elsewhere than through the whole; `seen` too little of it
/// (under a quarter), the whole.
fn silhouette_shift(
    camera: &Camera,
    pose: &BoardPose,
    centre: &Vector3<f64>,
    r: f64,
    seen: OutlineSeen,
) -> Option<Vector2<f64>> {
    let p = pose.transform_point(&nalgebra::Point3::from(*centre)).coords;
    let d = p.norm();
    if d <= r {
        return None;
    }
    let u = p / d;
    let (sin, cos) = ((r / d).asin().sin(), (r / d).asin().cos());
    let other = if u.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = u.cross(&other).normalize();
    let e2 = u.cross(&e1);
    const RIM: usize = 256;
    let rim: Vec<(f64, f64)> = (0..RIM)
        .map(|k| {
            let a = k as f64 * std::f64::consts::TAU / RIM as f64;
            camera
                .project(&(u * cos + (e1 * a.cos() + e2 * a.sin()) * sin))
                .map(|px| (px.x, px.y))
        })
        .collect::<Option<_>>()?;
    // The seen directions are about the circle through the seen part itself, as measured:
    // found from the whole's centre, and again from the part's.
    let whole = fit_circle(&rim)?.0;
    let mut at = whole;
    for _ in 0..3 {
        let own: Vec<(f64, f64)> = rim
            .iter()
            .copied()
            .filter(|(x, y)| seen.contains((y - at.1).atan2(x - at.0)))
            .collect();
        if own.len() * 4 < RIM {
            at = whole;
            break;
        }
        at = fit_circle(&own)?.0;
    }
    Some(camera.project(&p)? - Vector2::new(at.0, at.1))
}

/// [`fit`] of the sightings as their pixels stand.
fn fit_pixels(
    problem: &FitProblem,
    sightings: &[Sighting],
    outlier_floor_mm: f64,
) -> Result<ArmFit, FitError> {
    let c = camera_in_board(problem.pose);
    let mut rays = Vec::with_capacity(sightings.len());
    for (index, s) in sightings.iter().enumerate() {
        let d = problem.camera.unproject(&s.pixel).ok_or(FitError::OutsideLens {
            index,
            u: s.pixel.x,
            v: s.pixel.y,
        })?;
        rays.push(Ray::new(c, problem.pose.rotation.inverse_transform_vector(&d)));
    }
    let configured = problem
        .start
        .to_matrix()
        .try_inverse()
        .unwrap_or_else(Matrix4::identity);
    // From the configuration or the guess, whichever leaves the sightings nearer their rays.
    let looks_all: Vec<(Ray, JointVector)> =
        rays.iter().copied().zip(sightings.iter().map(|s| s.q)).collect();
    let cost_from = |start: Matrix4<f64>| {
        let model = Model {
            problem,
            start,
            pivot: Vector3::zeros(),
        };
        model
            .residuals(&DVector::zeros(model.len()), &looks_all)
            .rows(0, 2 * looks_all.len())
            .norm_squared()
    };
    let start = match initial_guess(problem, sightings) {
        Some(guess) if cost_from(guess) < cost_from(configured) => guess,
        _ => configured,
    };
    let params = if problem.offsets { 8 } else { 6 };
    // Two residuals a sighting, and some to spare for the errors' estimate.
    let need = params / 2 + 1;
    let mut left_out: Vec<Option<String>> = vec![None; sightings.len()];
    loop {
        let kept: Vec<usize> = (0..sightings.len()).filter(|&i| left_out[i].is_none()).collect();
        if kept.len() < need {
            return Err(FitError::TooFew {
                kept: kept.len(),
                need,
            });
        }
        let all: Vec<(Ray, JointVector)> = rays.iter().copied().zip(sightings.iter().map(|s| s.q)).collect();
        // The fit to the sightings `kept`: its model, parameters, cost and each sighting's
        // distance from its ray.
        let solve = |kept: &[usize]| {
            let pivot = kept
                .iter()
                .map(|&i| (start * problem.model.forward(&sightings[i].q).push(1.0)).xyz())
                .sum::<Vector3<f64>>()
                / kept.len() as f64;
            let model = Model {
                problem,
                start,
                pivot,
            };
            let looks: Vec<(Ray, JointVector)> = kept.iter().map(|&i| all[i]).collect();
            let (x, cost) = least_squares(&model, &looks);
            let off: Vec<f64> = model.residuals(&x, &all).as_slice()[..2 * all.len()]
                .chunks(2)
                .map(|c| c[0].hypot(c[1]))
                .collect();
            (model, x, cost, looks, off)
        };
        let (model, x, cost, looks, off) = solve(&kept);
        let j = model.jacobian(&x, &looks);
        // The sightings must determine the fit: the priors only steady it.
        let cond = condition(&j.rows(0, 2 * looks.len()).into_owned());
        if cond.is_nan() || cond > MAX_CONDITION {
            return Err(FitError::Undetermined { condition: cond });
        }
        // The worst sighting judged by the fit to the others (a wrong one pulls the fit to all
        // towards itself): left out when the others put it far off their rays.
        let worst = kept.iter().copied().max_by(|&a, &b| off[a].total_cmp(&off[b]));
        let may_leave = sightings.len() - kept.len() < sightings.len().div_ceil(4) && kept.len() > need;
        if let Some(w) = worst
            && may_leave
        {
            let others: Vec<usize> = kept.iter().copied().filter(|&i| i != w).collect();
            let (.., off_others) = solve(&others);
            let mut spread: Vec<f64> = others.iter().map(|&i| off_others[i]).collect();
            spread.sort_by(f64::total_cmp);
            let bound = (4.0 * spread[spread.len() / 2]).max(outlier_floor_mm);
            if off_others[w] > bound {
                left_out[w] = Some(format!(
                    "off by {:.1} mm from the fit to the others, over {bound:.1} mm (4 × their median, or the floor): misread, or something else taken for the ball",
                    off_others[w]
                ));
                continue;
            }
        }
        return Ok(finish(problem, &model, &x, cost, &j, cond, &off, left_out));
    }
}

/// The fit's report from its parameters.
#[allow(clippy::too_many_arguments)]
fn finish(
    problem: &FitProblem,
    model: &Model,
    x: &DVector<f64>,
    cost: f64,
    j: &DMatrix<f64>,
    cond: f64,
    off: &[f64],
    left_out: Vec<Option<String>>,
) -> ArmFit {
    let board_to_robot = model.board_to_robot(x);
    let dof = (j.nrows() as f64 - j.ncols() as f64).max(1.0);
    let sigma2 = cost / dof;
    let covariance = (j.transpose() * j)
        .try_inverse()
        .unwrap_or_else(|| DMatrix::zeros(j.ncols(), j.ncols()))
        * sigma2;
    let var = |k: usize| covariance[(k, k)].max(0.0);
    let standard_errors = StandardErrors {
        position_mm: (var(3) + var(4) + var(5)).sqrt(),
        rotation_deg: (var(0) + var(1) + var(2)).sqrt().to_degrees(),
        offsets_deg: problem
            .offsets
            .then(|| [var(6).sqrt().to_degrees(), var(7).sqrt().to_degrees()]),
    };
    let configured: Vec<f64> = problem
        .model
        .joints()
        .iter()
        .map(|j| j.actuator_offset.to_degrees())
        .collect();
    let changes = problem
        .offsets
        .then(|| [0.0, x[6].to_degrees(), x[7].to_degrees()]);
    let offsets_deg = changes.map(|d| [configured[0] + d[0], configured[1] + d[1], configured[2] + d[2]]);
    let (before, after) = (problem.start.to_matrix(), board_to_robot.to_matrix());
    let moved = after.fixed_view::<3, 1>(0, 3) - before.fixed_view::<3, 1>(0, 3);
    let turn = Rotation3::from_matrix(
        &(after.fixed_view::<3, 3>(0, 0) * before.fixed_view::<3, 3>(0, 0).transpose()),
    );
    let residuals: Vec<Residual> = off
        .iter()
        .zip(left_out)
        .enumerate()
        .map(|(index, (&residual_mm, left_out))| Residual {
            index,
            residual_mm,
            left_out,
        })
        .collect();
    let kept: Vec<f64> = residuals
        .iter()
        .filter(|r| r.left_out.is_none())
        .map(|r| r.residual_mm)
        .collect();
    let rms_mm = (kept.iter().map(|r| r * r).sum::<f64>() / kept.len().max(1) as f64).sqrt();
    ArmFit {
        board_to_robot,
        offsets_deg,
        board_moved_mm: [moved.x, moved.y, moved.z],
        board_turned_deg: turn.angle().to_degrees(),
        offsets_changed_deg: changes,
        standard_errors,
        condition: cond,
        residuals,
        rms_mm,
    }
}

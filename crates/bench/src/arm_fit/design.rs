//! Which poses to visit: the D-optimal choice among candidates.

use hephaestus_camera::camera_in_board;
use hephaestus_kinematics::JointVector;
use nalgebra::{DMatrix, DVector, Matrix4, Vector3};

use super::FitProblem;
use super::solver::{Model, Ray};

/// The `n` of `candidates` (joints, each with where `problem.start` says the held ball would
/// be seen) that, with the poses `taken` already, determine the fit best: chosen one by one,
/// each the one that most raises the determinant of the fit's information (D-optimal design),
/// so the poses spread over the directions the fit must tell apart.
pub fn choose_poses(
    problem: &FitProblem,
    candidates: &[JointVector],
    taken: &[JointVector],
    n: usize,
) -> Vec<usize> {
    let c = camera_in_board(problem.pose);
    let start = problem
        .start
        .to_matrix()
        .try_inverse()
        .unwrap_or_else(Matrix4::identity);
    let predicted: Vec<Vector3<f64>> = candidates
        .iter()
        .map(|q| (start * problem.model.forward(q).push(1.0)).xyz())
        .collect();
    if predicted.is_empty() {
        return Vec::new();
    }
    let pivot = predicted.iter().sum::<Vector3<f64>>() / predicted.len() as f64;
    let model = Model {
        problem,
        start,
        pivot,
    };
    let x = DVector::zeros(model.len());
    // Each candidate's rows, its ray through where it would be seen; columns scaled alike.
    let seen = |q: &JointVector| {
        let p = (start * problem.model.forward(q).push(1.0)).xyz();
        // The sightings' rows only, not the priors'.
        model
            .jacobian(&x, &[(Ray::new(c, p - c), *q)])
            .rows(0, 2)
            .into_owned()
    };
    let rows: Vec<DMatrix<f64>> = candidates.iter().map(seen).collect();
    let mut scale = DVector::<f64>::zeros(model.len());
    for r in &rows {
        for k in 0..model.len() {
            scale[k] += r.column(k).norm_squared();
        }
    }
    let scale = scale.map(|s| if s > 0.0 { 1.0 / s.sqrt() } else { 0.0 });
    let scaled: Vec<DMatrix<f64>> = rows.iter().map(|r| r * DMatrix::from_diagonal(&scale)).collect();
    let mut information = DMatrix::<f64>::identity(model.len(), model.len()) * 1e-6;
    for q in taken {
        let r = seen(q) * DMatrix::from_diagonal(&scale);
        information += r.transpose() * &r;
    }
    let mut chosen = Vec::new();
    while chosen.len() < n.min(candidates.len()) {
        let gain = |i: usize| (&information + scaled[i].transpose() * &scaled[i]).determinant();
        let best = (0..candidates.len())
            .filter(|i| !chosen.contains(i))
            .max_by(|&a, &b| gain(a).total_cmp(&gain(b)));
        let Some(best) = best else { break };
        information += scaled[best].transpose() * &scaled[best];
        chosen.push(best);
    }
    chosen
}

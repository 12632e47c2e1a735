//! The Levenberg–Marquardt refinement of a calibration: every intrinsic, the distortion and each
//! view's pose at once. Written here rather than taken from a crate because its normal equations
//! have a block-arrow structure (a few intrinsics shared by all views, six pose parameters
//! private to each): solving them through the Schur complement of the pose blocks costs a 9×9
//! solve per iteration instead of a (9 + 6n)² one, which is what makes 20 views calibrate in
//! milliseconds.

use nalgebra::{DMatrix, DVector, SMatrix, SVector, Vector3};

use crate::calibrate::{Calibration, CalibrationError, View};
use crate::geometry::{BoardPose, pose_from};
use crate::model::{Camera, Distortion};

/// Number of intrinsic parameters: fx, fy, cx, cy and the distortion coefficients.
pub(crate) fn n_intrinsics(d: &Distortion) -> usize {
    4 + d.coefficients().len()
}

pub(crate) fn camera_from(params: &[f64], base: &Camera) -> Camera {
    Camera {
        image_size: base.image_size,
        fx: params[0],
        fy: params[1],
        cx: params[2],
        cy: params[3],
        distortion: base.distortion.with_coefficients(&params[4..]),
    }
}

pub(crate) fn camera_params(c: &Camera) -> Vec<f64> {
    let mut p = vec![c.fx, c.fy, c.cx, c.cy];
    p.extend(c.distortion.coefficients());
    p
}

/// Residuals (predicted − observed) of one view, or a large penalty where a point does not
/// project (behind the camera).
pub(crate) fn view_residuals(cam: &Camera, pose: &[f64; 6], view: &View, out: &mut Vec<f64>) {
    let p = pose_from(
        &Vector3::new(pose[0], pose[1], pose[2]),
        &Vector3::new(pose[3], pose[4], pose[5]),
    );
    for (b, i) in view.board.iter().zip(&view.image) {
        let x = p * nalgebra::Point3::new(b.x, b.y, 0.0);
        match cam.project(&x.coords) {
            Some(px) => out.extend([px.x - i.x, px.y - i.y]),
            None => out.extend([1e3, 1e3]),
        }
    }
}

pub(crate) fn pose_params(p: &BoardPose) -> [f64; 6] {
    let r = p.rotation.scaled_axis();
    let t = p.translation.vector;
    [r.x, r.y, r.z, t.x, t.y, t.z]
}

/// One view's share of the normal equations: its pose block `U = JpᵀJp`, the coupling
/// `W = JiᵀJp` (intrinsics × 6) and the pose gradient `gp = Jpᵀr`.
struct ViewBlock {
    u: SMatrix<f64, 6, 6>,
    w: DMatrix<f64>,
    gp: SVector<f64, 6>,
}

/// Levenberg–Marquardt over intrinsics and poses, solved through the Schur complement.
pub(crate) fn refine(
    views: &[View],
    base: Camera,
    mut poses: Vec<[f64; 6]>,
) -> Result<Calibration, CalibrationError> {
    let ni = n_intrinsics(&base.distortion);
    let mut intr = camera_params(&base);
    let cost = |intr: &[f64], poses: &[[f64; 6]]| {
        let cam = camera_from(intr, &base);
        let mut r = Vec::new();
        for (v, p) in views.iter().zip(poses) {
            view_residuals(&cam, p, v, &mut r);
        }
        r.iter().map(|x| x * x).sum::<f64>()
    };
    let mut current = cost(&intr, &poses);
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut last_s = DMatrix::<f64>::identity(ni, ni);
    for _ in 0..100 {
        iterations += 1;
        let (s_ii, g_i, blocks) = normal_equations(views, &intr, &base, &poses);
        last_s = schur_complement(&s_ii, &blocks);
        let mut improved = false;
        for _ in 0..10 {
            let Some((new_intr, new_poses)) = damped_step(&s_ii, &g_i, &blocks, lambda, &intr, &poses) else {
                lambda *= 10.0;
                continue;
            };
            let c = cost(&new_intr, &new_poses);
            if c.is_finite() && c < current {
                let rel = (current - c) / current.max(1e-300);
                (intr, poses, current) = (new_intr, new_poses, c);
                lambda = (lambda * 0.3).max(1e-9);
                improved = rel > 1e-10;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Ok(calibration_at(
        views,
        camera_from(&intr, &base),
        &poses,
        &last_s,
        iterations,
    ))
}

/// The normal equations at the current estimate, block by block, with forward-difference
/// Jacobians: the intrinsics block `JiᵀJi`, its gradient `Jiᵀr`, and each view's blocks.
fn normal_equations(
    views: &[View],
    intr: &[f64],
    base: &Camera,
    poses: &[[f64; 6]],
) -> (DMatrix<f64>, DVector<f64>, Vec<ViewBlock>) {
    let ni = intr.len();
    let cam = camera_from(intr, base);
    let mut s_ii = DMatrix::<f64>::zeros(ni, ni);
    let mut g_i = DVector::<f64>::zeros(ni);
    let mut blocks = Vec::with_capacity(views.len());
    for (v, p) in views.iter().zip(poses) {
        let mut r0 = Vec::new();
        view_residuals(&cam, p, v, &mut r0);
        let m = r0.len();
        let mut ji = DMatrix::<f64>::zeros(m, ni);
        for k in 0..ni {
            let mut q = intr.to_vec();
            let h = 1e-6 * q[k].abs().max(1e-3);
            q[k] += h;
            let mut r = Vec::with_capacity(m);
            view_residuals(&camera_from(&q, base), p, v, &mut r);
            for row in 0..m {
                ji[(row, k)] = (r[row] - r0[row]) / h;
            }
        }
        let mut jp = DMatrix::<f64>::zeros(m, 6);
        for k in 0..6 {
            let mut q = *p;
            let h = if k < 3 { 1e-7 } else { 1e-5 * q[k].abs().max(1.0) };
            q[k] += h;
            let mut r = Vec::with_capacity(m);
            view_residuals(&cam, &q, v, &mut r);
            for row in 0..m {
                jp[(row, k)] = (r[row] - r0[row]) / h;
            }
        }
        let r0 = DVector::from_vec(r0);
        s_ii += ji.transpose() * &ji;
        g_i += ji.transpose() * &r0;
        blocks.push(ViewBlock {
            u: (jp.transpose() * &jp).fixed_view::<6, 6>(0, 0).into_owned(),
            w: ji.transpose() * &jp,
            gp: (jp.transpose() * &r0).fixed_rows::<6>(0).into_owned(),
        });
    }
    (s_ii, g_i, blocks)
}

/// The undamped Schur complement of the pose blocks: its inverse is the intrinsics' covariance
/// block (up to σ²).
fn schur_complement(s_ii: &DMatrix<f64>, blocks: &[ViewBlock]) -> DMatrix<f64> {
    let mut s = s_ii.clone();
    for b in blocks {
        if let Some(ui) = b.u.try_inverse() {
            let wu = &b.w * DMatrix::from_column_slice(6, 6, ui.as_slice());
            s -= &wu * b.w.transpose();
        }
    }
    s
}

/// One damped step: the reduced system `S δi = g_i − Σ W U⁻¹ g_p` for the intrinsics, then each
/// pose from its own block. `None` when the reduced system is singular.
fn damped_step(
    s_ii: &DMatrix<f64>,
    g_i: &DVector<f64>,
    blocks: &[ViewBlock],
    lambda: f64,
    intr: &[f64],
    poses: &[[f64; 6]],
) -> Option<(Vec<f64>, Vec<[f64; 6]>)> {
    let mut s = s_ii.clone();
    for k in 0..intr.len() {
        s[(k, k)] *= 1.0 + lambda;
    }
    let mut rhs = g_i.clone();
    let mut uinv = Vec::with_capacity(blocks.len());
    for b in blocks {
        let mut ud = b.u;
        for k in 0..6 {
            ud[(k, k)] = ud[(k, k)] * (1.0 + lambda) + 1e-12;
        }
        let ui = ud.try_inverse().unwrap_or_else(SMatrix::<f64, 6, 6>::zeros);
        let wu = &b.w * DMatrix::from_column_slice(6, 6, ui.as_slice());
        s -= &wu * b.w.transpose();
        rhs -= &wu * DVector::from_column_slice(b.gp.as_slice());
        uinv.push(ui);
    }
    let di = s.lu().solve(&rhs)?;
    let new_intr = intr.iter().zip(di.iter()).map(|(a, d)| a - d).collect();
    let new_poses = poses
        .iter()
        .zip(blocks)
        .zip(&uinv)
        .map(|((p, b), ui)| {
            let rhs = b.gp - SVector::<f64, 6>::from_column_slice((b.w.transpose() * &di).as_slice());
            let dp = ui * rhs;
            std::array::from_fn(|k| p[k] - dp[k])
        })
        .collect();
    Some((new_intr, new_poses))
}

/// The calibration at the final estimate: residuals per view and overall, and standard errors
/// σ² (JᵀJ)⁻¹, whose intrinsics block is the inverse of the Schur complement `s` of the pose
/// blocks (so pose uncertainty is accounted for).
fn calibration_at(
    views: &[View],
    camera: Camera,
    poses: &[[f64; 6]],
    s: &DMatrix<f64>,
    iterations: usize,
) -> Calibration {
    let ni = s.nrows();
    let mut view_rms = Vec::with_capacity(views.len());
    let mut total = (0.0, 0usize);
    for (v, p) in views.iter().zip(poses) {
        let mut r = Vec::new();
        view_residuals(&camera, p, v, &mut r);
        let ss: f64 = r.iter().map(|x| x * x).sum();
        view_rms.push((ss / v.board.len() as f64).sqrt());
        total = (total.0 + ss, total.1 + v.board.len());
    }
    let rms = (total.0 / total.1 as f64).sqrt();
    let dof = (2 * total.1).saturating_sub(ni + 6 * views.len()).max(1) as f64;
    let sigma2 = total.0 / dof;
    let std_errors = s
        .clone()
        .try_inverse()
        .map(|inv| (0..ni).map(|k| (sigma2 * inv[(k, k)]).max(0.0).sqrt()).collect())
        .unwrap_or_else(|| vec![f64::NAN; ni]);
    Calibration {
        camera,
        poses: poses
            .iter()
            .map(|p| pose_from(&Vector3::new(p[0], p[1], p[2]), &Vector3::new(p[3], p[4], p[5])))
            .collect(),
        view_rms,
        rms,
        std_errors,
        iterations,
    }
}

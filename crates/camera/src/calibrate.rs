//! Intrinsic calibration (Zhang's closed form from homographies, then Levenberg–Marquardt over
//! intrinsics, distortion and every view's pose, for either model), automatic view rejection,
//! and extrinsics of one view. The refinement itself is [`crate::refine`]'s.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector2, Vector3};
use serde::Serialize;

use crate::geometry::{BoardPose, pose_from};
use crate::model::{Camera, Distortion};
use crate::refine::{pose_params, refine, view_residuals};

/// One view's correspondences: board points (mm, on z = 0) and where they were seen (pixels).
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Board points (mm, on z = 0).
    pub board: Vec<Vector2<f64>>,
    /// Where each was seen (pixels).
    pub image: Vec<Vector2<f64>>,
}

impl View {
    /// The correspondences of a detected board with squares of `square_mm`.
    pub fn from_detection(d: &crate::corners::BoardDetection, square_mm: f64) -> View {
        View {
            board: d
                .corners
                .iter()
                .map(|c| Vector2::new(c.index.0 as f64, c.index.1 as f64) * square_mm)
                .collect(),
            image: d.corners.iter().map(|c| c.pixel).collect(),
        }
    }
}

/// Why calibration could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// Too few views with enough corners.
    #[error("need at least {need} usable views, have {have}")]
    TooFewViews {
        /// Views with enough corners.
        have: usize,
        /// Views needed.
        need: usize,
    },
    /// The views do not determine a camera (say, all boards parallel).
    #[error("the closed-form estimate failed: {0}")]
    Degenerate(String),
    /// Every fit landed where no lens is (a local minimum of the fit, or too few views).
    #[error("no plausible camera: {0}")]
    Implausible(String),
}

/// A calibrated camera with its evidence.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The calibrated camera.
    pub camera: Camera,
    /// Board → camera of each view used.
    pub poses: Vec<BoardPose>,
    /// RMS reprojection error of each view used (px).
    pub view_rms: Vec<f64>,
    /// Over all views used (px).
    pub rms: f64,
    /// Standard errors of fx, fy, cx, cy and the distortion coefficients.
    pub std_errors: Vec<f64>,
    /// Levenberg–Marquardt iterations of the refinement.
    pub iterations: usize,
}

/// Homography mapping board points to image points (normalised DLT).
pub fn homography(board: &[Vector2<f64>], image: &[Vector2<f64>]) -> Option<Matrix3<f64>> {
    if board.len() < 4 || board.len() != image.len() {
        return None;
    }
    let norm = |pts: &[Vector2<f64>]| {
        let n = pts.len() as f64;
        let c = pts.iter().fold(Vector2::zeros(), |a, p| a + p) / n;
        let d = pts.iter().map(|p| (p - c).norm()).sum::<f64>() / n;
        let s = if d > 1e-12 { 2f64.sqrt() / d } else { 1.0 };
        Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
    };
    let (tb, ti) = (norm(board), norm(image));
    let mut a = DMatrix::<f64>::zeros(2 * board.len(), 9);
    for (k, (b, i)) in board.iter().zip(image).enumerate() {
        let b = tb * b.push(1.0);
        let i = ti * i.push(1.0);
        let (x, y, u, v) = (b.x / b.z, b.y / b.z, i.x / i.z, i.y / i.z);
        a.row_mut(2 * k)
            .copy_from_slice(&[-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u]);
        a.row_mut(2 * k + 1)
            .copy_from_slice(&[0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]);
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let (k, _) = svd
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    let h = svd.eigenvectors.column(k);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let hm = ti.try_inverse()? * hn * tb;
    Some(hm / hm[(2, 2)])
}

/// Pose of a plane from its homography in normalised coordinates (K⁻¹ H).
pub fn pose_from_homography(hn: &Matrix3<f64>) -> BoardPose {
    let (h1, h2, h3) = (
        hn.column(0).into_owned(),
        hn.column(1).into_owned(),
        hn.column(2).into_owned(),
    );
    let mut lambda = 2.0 / (h1.norm() + h2.norm());
    // The board is in front of the camera.
    if h3.z * lambda < 0.0 {
        lambda = -lambda;
    }
    let (r1, r2) = (h1 * lambda, h2 * lambda);
    let r = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    let svd = r.svd(true, true);
    let (u, vt) = (
        svd.u.unwrap_or_else(Matrix3::identity),
        svd.v_t.unwrap_or_else(Matrix3::identity),
    );
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    pose_from(
        &Rotation3::from_matrix_unchecked(rot).scaled_axis(),
        &(h3 * lambda),
    )
}

/// Zhang's closed form for fx, fy, cx, cy (zero skew) from per-view homographies.
fn zhang(hs: &[Matrix3<f64>]) -> Option<(f64, f64, f64, f64)> {
    let v = |h: &Matrix3<f64>, i: usize, j: usize| {
        let (hi, hj) = (h.column(i), h.column(j));
        [
            hi[0] * hj[0],
            hi[0] * hj[1] + hi[1] * hj[0],
            hi[1] * hj[1],
            hi[2] * hj[0] + hi[0] * hj[2],
            hi[2] * hj[1] + hi[1] * hj[2],
            hi[2] * hj[2],
        ]
    };
    let mut rows: Vec<[f64; 6]> = Vec::new();
    for h in hs {
        rows.push(v(h, 0, 1));
        let (a, b) = (v(h, 0, 0), v(h, 1, 1));
        rows.push(std::array::from_fn(|k| a[k] - b[k]));
    }
    rows.push([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]); // zero skew
    let m = DMatrix::from_fn(rows.len(), 6, |r, c| rows[r][c]);
    let eig = (m.transpose() * &m).symmetric_eigen();
    let (k, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    let b = eig.eigenvectors.column(k);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let v0 = (b12 * b13 - b11 * b23) / (b11 * b22 - b12 * b12);
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha = (lambda / b11).sqrt();
    let beta = (lambda * b11 / (b11 * b22 - b12 * b12)).sqrt();
    let u0 = -b13 * alpha * alpha / lambda;
    [alpha, beta, u0, v0]
        .iter()
        .all(|x| x.is_finite() && *x != 0.0)
        .then_some((alpha, beta, u0, v0))
}

/// Where a fit starts: focal lengths and principal point (px).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Focal length along x (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point x (px).
    pub cx: f64,
    /// Principal point y (px).
    pub cy: f64,
}

/// Calibrate `model`'s intrinsics from `views` (each with ≥ 6 points), from Zhang's closed form.
///
/// A fisheye fit is checked against a pinhole fit of the same views and, where their principal
/// points disagree, started again from the pinhole one (a fisheye model's error surface has
/// local minima far off centre that a pinhole start avoids); the better plausible result is
/// kept (see [`calibrate_from`]).
pub fn calibrate(
    views: &[View],
    image_size: [u32; 2],
    model: Distortion,
) -> Result<Calibration, CalibrationError> {
    calibrate_from(views, image_size, model, None)
}

/// As [`calibrate`], with `start` (a guess, good or bad) among the starts. Of the fits, the one
/// with the least error whose principal point lies within a quarter of the image of its centre
/// and whose focal length is 0.2–20 image widths is kept; when none is, the calibration is
/// refused with the reason.
pub fn calibrate_from(
    views: &[View],
    image_size: [u32; 2],
    model: Distortion,
    start: Option<Start>,
) -> Result<Calibration, CalibrationError> {
    let usable: Vec<View> = views.iter().filter(|v| v.board.len() >= 6).cloned().collect();
    if usable.len() < 3 {
        return Err(CalibrationError::TooFewViews {
            have: usable.len(),
            need: 3,
        });
    }
    let hs: Vec<Matrix3<f64>> = usable
        .iter()
        .map(|v| {
            homography(&v.board, &v.image)
                .ok_or_else(|| CalibrationError::Degenerate("a view's homography".into()))
        })
        .collect::<Result<_, _>>()?;
    let closed = closed_form(&hs, image_size);
    // The best plausible fit so far, and why the first implausible one was.
    let mut best: Option<Calibration> = None;
    let mut implausible = None;
    let mut keep = |fit: Calibration, best: &mut Option<Calibration>| match implausibility(&fit.camera) {
        Some(why) => {
            implausible.get_or_insert(why);
        }
        None if best.as_ref().is_none_or(|b| fit.rms < b.rms) => *best = Some(fit),
        None => {}
    };
    for s in start.into_iter().chain([closed]) {
        keep(fit_from(&usable, &hs, image_size, model, s)?, &mut best);
    }
    // A fisheye fit is checked against a pinhole fit of the same views; where their principal
    // points disagree (by 2 % of the width) the fisheye may sit in a local minimum, and is fitted
    // again from the pinhole's intrinsics.
    if matches!(model, Distortion::Fisheye { .. }) {
        let c = fit_from(&usable, &hs, image_size, Distortion::none_pinhole(), closed)?.camera;
        let agrees = best.as_ref().is_some_and(|b| {
            (b.camera.cx - c.cx).hypot(b.camera.cy - c.cy) < 0.02 * f64::from(image_size[0])
        });
        if !agrees {
            let from_pinhole = Start {
                fx: c.fx,
                fy: c.fy,
                cx: c.cx,
                cy: c.cy,
            };
            keep(
                fit_from(&usable, &hs, image_size, model, from_pinhole)?,
                &mut best,
            );
        }
    }
    best.ok_or_else(|| CalibrationError::Implausible(implausible.unwrap_or_default()))
}

/// Zhang's estimate, which ignores distortion: with a strong lens it still lands near the
/// truth; an implausible one is replaced by the image centre and a focal length of 0.8 widths.
fn closed_form(hs: &[Matrix3<f64>], image_size: [u32; 2]) -> Start {
    let (w, h) = (image_size[0] as f64, image_size[1] as f64);
    match zhang(hs) {
        Some((fx, fy, cx, cy))
            if cx > 0.0
                && cx < w
                && cy > 0.0
                && cy < h
                && fx >= 0.1 * w
                && fx <= 20.0 * w
                && (fx / fy - 1.0).abs() <= 0.5 =>
        {
            Start { fx, fy, cx, cy }
        }
        _ => Start {
            fx: 0.8 * w,
            fy: 0.8 * w,
            cx: w / 2.0,
            cy: h / 2.0,
        },
    }
}

/// Why a calibrated camera cannot be the lens's: a principal point far off centre or a focal
/// length no webcam has (the marks of a local minimum).
fn implausibility(c: &Camera) -> Option<String> {
    let (w, h) = (c.image_size[0] as f64, c.image_size[1] as f64);
    if (c.cx - w / 2.0).abs() > 0.25 * w || (c.cy - h / 2.0).abs() > 0.25 * h {
        return Some(format!(
            "principal point ({:.0}, {:.0}) px is far from the image centre ({:.0}, {:.0}): add views with the board over the whole image",
            c.cx,
            c.cy,
            w / 2.0,
            h / 2.0
        ));
    }
    if !(c.fx >= 0.2 * w && c.fx <= 20.0 * w && c.fy >= 0.2 * w && c.fy <= 20.0 * w) {
        return Some(format!(
            "focal length {:.0}×{:.0} px is implausible for a {w:.0}-wide image",
            c.fx, c.fy
        ));
    }
    None
}

/// Refine `model` from `start`: each view's pose from its homography, then LM on everything.
fn fit_from(
    views: &[View],
    hs: &[Matrix3<f64>],
    image_size: [u32; 2],
    model: Distortion,
    start: Start,
) -> Result<Calibration, CalibrationError> {
    let base = Camera {
        image_size,
        fx: start.fx,
        fy: start.fy,
        cx: start.cx,
        cy: start.cy,
        distortion: model.with_coefficients(&vec![0.0; model.coefficients().len()]),
    };
    let kinv = base
        .matrix()
        .try_inverse()
        .ok_or_else(|| CalibrationError::Degenerate("K".into()))?;
    let poses: Vec<[f64; 6]> = hs
        .iter()
        .map(|h| pose_params(&pose_from_homography(&(kinv * h))))
        .collect();
    refine(views, base, poses)
}

/// A view left out of the calibration, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rejection {
    /// The view (index into the views given).
    pub view: usize,
    /// Why it was left out.
    pub reason: String,
}

/// Fewest corners a view needs to take part: fewer hold its pose too loosely.
pub const MIN_VIEW_CORNERS: usize = 12;

/// A calibration with outlying views left out.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustCalibration {
    /// The calibration of the views kept.
    pub calibration: Calibration,
    /// The views kept (indices into the views given), in the calibration's order.
    pub used: Vec<usize>,
    /// The views left out, and why.
    pub rejected: Vec<Rejection>,
}

/// Calibrate, then drop views whose error is far above the rest (median + 3 robust standard
/// deviations, 2.5× the median and 0.25 px) and calibrate again without them: the paper's
/// manual reading of the error histogram made a rule. Views with fewer than
/// [`MIN_VIEW_CORNERS`] corners are left out from the start.
pub fn calibrate_robust(
    views: &[View],
    image_size: [u32; 2],
    model: Distortion,
) -> Result<RobustCalibration, CalibrationError> {
    let min_corners = MIN_VIEW_CORNERS;
    let mut rejected = Vec::new();
    let mut used: Vec<usize> = Vec::new();
    for (i, v) in views.iter().enumerate() {
        if v.board.len() < min_corners {
            rejected.push(Rejection {
                view: i,
                reason: format!("too few corners ({} < {min_corners})", v.board.len()),
            });
        } else {
            used.push(i);
        }
    }
    for _ in 0..3 {
        let subset: Vec<View> = used.iter().map(|&i| views[i].clone()).collect();
        let cal = calibrate(&subset, image_size, model)?;
        let mut sorted = cal.view_rms.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let mut dev: Vec<f64> = sorted.iter().map(|e| (e - median).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let mad = 1.4826 * dev[dev.len() / 2];
        // Far above: beyond 3 robust deviations and 2.5× the median, and never under a quarter
        // pixel (a view at 0.14 px among 0.05 px ones is no outlier in any practical sense).
        let limit = (median + 3.0 * mad).max(2.5 * median).max(0.25);
        let outliers: Vec<usize> = used
            .iter()
            .zip(&cal.view_rms)
            .filter(|(_, e)| **e > limit)
            .map(|(i, _)| *i)
            .collect();
        if outliers.is_empty() || used.len() - outliers.len() < 3 {
            return Ok(RobustCalibration {
                calibration: cal,
                used,
                rejected,
            });
        }
        for (i, e) in used.iter().zip(&cal.view_rms) {
            if *e > limit {
                rejected.push(Rejection { view: *i, reason: format!("reprojection error {e:.2} px far above the others (median {median:.2} px, limit {limit:.2} px)") });
            }
        }
        used.retain(|i| !outliers.contains(i));
    }
    let subset: Vec<View> = used.iter().map(|&i| views[i].clone()).collect();
    Ok(RobustCalibration {
        calibration: calibrate(&subset, image_size, model)?,
        used,
        rejected,
    })
}

/// The board's pose in one view with a known camera: homography of the undistorted points,
/// then LM on the six pose parameters. Returns the pose and its RMS reprojection error.
pub fn extrinsics(camera: &Camera, view: &View) -> Option<(BoardPose, f64)> {
    let normalized: Vec<Vector2<f64>> = view
        .image
        .iter()
        .map(|p| camera.normalize(p))
        .collect::<Option<_>>()?;
    let h = homography(&view.board, &normalized)?;
    let mut pose = pose_params(&pose_from_homography(&h));
    let residuals = |p: &[f64; 6]| {
        let mut r = Vec::new();
        view_residuals(camera, p, view, &mut r);
        DVector::from_vec(r)
    };
    let mut r = residuals(&pose);
    let mut lambda = 1e-3;
    for _ in 0..50 {
        let mut j = DMatrix::<f64>::zeros(r.len(), 6);
        for k in 0..6 {
            let mut q = pose;
            let h = if k < 3 { 1e-7 } else { 1e-5 * q[k].abs().max(1.0) };
            q[k] += h;
            j.set_column(k, &((residuals(&q) - &r) / h));
        }
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj.clone();
            for k in 0..6 {
                a[(k, k)] *= 1.0 + lambda;
            }
            let Some(d) = a.lu().solve(&g) else { break };
            let cand: [f64; 6] = std::array::from_fn(|k| pose[k] - d[k]);
            let rc = residuals(&cand);
            if rc.norm_squared() < r.norm_squared() {
                improved = (r.norm_squared() - rc.norm_squared()) > 1e-14 * r.norm_squared();
                (pose, r) = (cand, rc);
                lambda = (lambda * 0.3).max(1e-9);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let rms = (r.norm_squared() / view.board.len() as f64).sqrt();
    Some((
        pose_from(
            &Vector3::new(pose[0], pose[1], pose[2]),
            &Vector3::new(pose[3], pose[4], pose[5]),
        ),
        rms,
    ))
}

//! From pixels to millimetres: board poses, the pixel → board-plane intersection, the paper's
//! ball-height correction, and the board → robot transform.

use nalgebra::{IsometryMatrix3, Matrix4, Point3, Rotation3, Translation3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::CameraError;
use crate::model::Camera;

/// Board → camera: a board point X_b (mm, z = 0 on the board, z into the board) is at
/// X_c = R X_b + t in the camera frame.
pub type BoardPose = IsometryMatrix3<f64>;

/// A pose from axis-angle (rad) and translation (mm).
pub fn pose_from(rvec: &Vector3<f64>, t: &Vector3<f64>) -> BoardPose {
    IsometryMatrix3::from_parts(Translation3::from(*t), Rotation3::new(*rvec))
}

/// The camera's position in the board frame.
pub fn camera_in_board(pose: &BoardPose) -> Vector3<f64> {
    pose.inverse_transform_point(&Point3::origin()).coords
}

/// Where the ray through pixel `px` meets the board plane, in board millimetres
/// (MATLAB's `pointsToWorld`). `None` when the ray misses it (parallel, or behind the camera).
pub fn pixel_to_board(camera: &Camera, pose: &BoardPose, px: &Vector2<f64>) -> Option<Vector2<f64>> {
    let ray_c = camera.unproject(px)?;
    let origin = camera_in_board(pose);
    let dir = pose.rotation.inverse_transform_vector(&ray_c);
    if dir.z.abs() < 1e-12 {
        return None;
    }
    let lambda = -origin.z / dir.z;
    (lambda > 0.0).then(|| (origin + dir * lambda).xy())
}

/// The centre of a ball of radius `r` (mm) resting on the board, seen at board point `p` (the
/// ray through its image centre meets the board there) by a camera at `c` (board frame): it
/// lies on the segment from p towards the camera, r above the board:
/// B = P + (r / |C_z|)(C − P), the paper's correction.
pub fn ball_center(p: &Vector2<f64>, c: &Vector3<f64>, r: f64) -> Vector3<f64> {
    let p3 = Vector3::new(p.x, p.y, 0.0);
    p3 + (c - p3) * (r / c.z.abs())
}

/// Farthest a camera or the board may be from what it is measured against (mm): 10 m.
pub const MAX_DISTANCE_MM: f64 = 1e4;

/// `r` is orthonormal within `tol` (NaN is not).
fn is_rotation(r: &nalgebra::Matrix3<f64>, tol: f64) -> bool {
    (r * r.transpose() - nalgebra::Matrix3::identity()).norm() <= tol
}

/// The rigid transform from the checkerboard frame to the robot base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardToRobot {
    /// Row-major 4×4 homogeneous matrix.
    pub matrix: [[f64; 4]; 4],
}

impl Default for BoardToRobot {
    /// The transform several of the course's teams used: checker (x, y) ↦ robot
    /// (y + 50, x − 100, 0), board z (into the table) ↦ robot −z.
    fn default() -> Self {
        BoardToRobot {
            matrix: [
                [0.0, 1.0, 0.0, 50.0],
                [1.0, 0.0, 0.0, -100.0],
                [0.0, 0.0, -1.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ],
        }
    }
}

impl BoardToRobot {
    /// The 4×4 homogeneous matrix.
    pub fn to_matrix(&self) -> Matrix4<f64> {
        Matrix4::from_fn(|r, c| self.matrix[r][c])
    }

    /// Check the matrix is a rigid transform: finite, the rotation part orthonormal (det ±1),
    /// the translation within 10 m, the last row 0 0 0 1.
    pub fn validate(&self) -> Result<(), CameraError> {
        const KEY: &str = "workspace.board_to_robot.matrix";
        let m = self.to_matrix();
        if !m.iter().all(|v| v.is_finite()) {
            return Err(CameraError::invalid(KEY, "every value must be a finite number"));
        }
        if !is_rotation(&m.fixed_view::<3, 3>(0, 0).into_owned(), 1e-6)
            || (m.row(3) - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0)).norm() > 1e-12
        {
            return Err(CameraError::invalid(
                KEY,
                "not a rigid transform (rotation rows must be orthonormal, last row 0 0 0 1)",
            ));
        }
        if m.fixed_view::<3, 1>(0, 3).norm() > MAX_DISTANCE_MM {
            return Err(CameraError::invalid(
                KEY,
                format!("the translation is farther than {MAX_DISTANCE_MM} mm"),
            ));
        }
        Ok(())
    }

    /// The rigid transform that best takes board points `board` (mm, on the board's plane) to
    /// the robot-frame points `robot` (mm) where the tool tip was put on them (least squares:
    /// Kabsch), with each point's residual (mm). At least three points, not all on one line.
    ///
    /// ```
    /// use hephaestus_camera::BoardToRobot;
    /// use nalgebra::{Vector2, Vector3};
    /// let truth = BoardToRobot::default();
    /// let board = [Vector2::new(0.0, 0.0), Vector2::new(200.0, 0.0), Vector2::new(100.0, 100.0)];
    /// let robot: Vec<Vector3<f64>> = board.iter().map(|b| truth.apply(&b.push(0.0))).collect();
    /// let (fit, residuals) = BoardToRobot::fit(&board, &robot).unwrap();
    /// assert!(residuals.iter().all(|r| *r < 1e-9));
    /// assert!((fit.to_matrix() - truth.to_matrix()).norm() < 1e-9);
    /// ```
    pub fn fit(
        board: &[Vector2<f64>],
        robot: &[Vector3<f64>],
    ) -> Result<(BoardToRobot, Vec<f64>), CameraError> {
        const KEY: &str = "board-to-robot points";
        if board.len() != robot.len() || board.len() < 3 {
            return Err(CameraError::invalid(
                KEY,
                "need three or more board points, each with its robot point",
            ));
        }
        if !board.iter().all(|b| b.iter().all(|v| v.is_finite()))
            || !robot.iter().all(|r| r.iter().all(|v| v.is_finite()))
        {
            return Err(CameraError::invalid(
                KEY,
                "every coordinate must be a finite number",
            ));
        }
        let n = board.len() as f64;
        let b: Vec<Vector3<f64>> = board.iter().map(|p| p.push(0.0)).collect();
        let (bc, rc) = (
            b.iter().sum::<Vector3<f64>>() / n,
            robot.iter().sum::<Vector3<f64>>() / n,
        );
        // The board points must span the plane: the spread's second singular value.
        let spread: nalgebra::Matrix3<f64> = b.iter().map(|p| (p - bc) * (p - bc).transpose()).sum();
        let mut extent = spread.symmetric_eigenvalues();
        extent.as_mut_slice().sort_by(|x, y| y.total_cmp(x));
        if extent[1] < 1.0 {
            return Err(CameraError::invalid(
                KEY,
                "the board points lie on one line: take corners that span the board",
            ));
        }
        let h: nalgebra::Matrix3<f64> = b
            .iter()
            .zip(robot)
            .map(|(p, r)| (p - bc) * (r - rc).transpose())
            .sum();
        let svd = h.svd(true, true);
        let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
            return Err(CameraError::invalid(KEY, "the fit did not converge"));
        };
        let v = v_t.transpose();
        // A proper rotation, not a mirror (coplanar points leave the sign to choose).
        let d = (v * u.transpose()).determinant().signum();
        let rotation = v * nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
        let fit = BoardToRobot::from_parts(&rotation, &(rc - rotation * bc));
        let residuals = b
            .iter()
            .zip(robot)
            .map(|(p, r)| (fit.apply(p) - r).norm())
            .collect();
        Ok((fit, residuals))
    }

    /// The fit to board corners touched with the tool tip: `corners` named (column, row) on a
    /// board of `square_mm` squares, `touched` where the tip was on each (robot frame, mm).
    pub fn fit_corners(
        corners: &[[u32; 2]],
        touched: &[Vector3<f64>],
        square_mm: f64,
    ) -> Result<CornerFit, CameraError> {
        let board: Vec<Vector2<f64>> = corners
            .iter()
            .map(|&[c, r]| Vector2::new(f64::from(c), f64::from(r)) * square_mm)
            .collect();
        let (fit, residuals) = BoardToRobot::fit(&board, touched)?;
        let points = corners
            .iter()
            .zip(touched.iter().zip(residuals))
            .map(|(&corner, (p, residual_mm))| TouchedCorner {
                corner,
                robot_mm: (*p).into(),
                residual_mm,
            })
            .collect();
        Ok(CornerFit { fit, points })
    }

    /// The transform p ↦ `rotation` · p + `translation` (board → robot, mm).
    pub fn from_parts(rotation: &nalgebra::Matrix3<f64>, translation: &Vector3<f64>) -> BoardToRobot {
        let mut matrix = [[0.0; 4]; 4];
        for r in 0..3 {
            for c in 0..3 {
                matrix[r][c] = rotation[(r, c)];
            }
            matrix[r][3] = translation[r];
        }
        matrix[3][3] = 1.0;
        BoardToRobot { matrix }
    }

    /// The board turned by `yaw` (rad) about the robot's vertical through the board's origin
    /// (its grid's first inner corner) and then moved by (`dx`, `dy`) mm in the robot's frame:
    /// where a board lies that was put down elsewhere.
    ///
    /// ```
    /// use hephaestus_camera::BoardToRobot;
    /// use nalgebra::Vector3;
    /// let moved = BoardToRobot::default().moved(12.0, -7.0, 3f64.to_radians());
    /// let origin = BoardToRobot::default().apply(&Vector3::zeros());
    /// assert!((moved.apply(&Vector3::zeros()) - origin - Vector3::new(12.0, -7.0, 0.0)).norm() < 1e-12);
    /// ```
    pub fn moved(&self, dx: f64, dy: f64, yaw: f64) -> BoardToRobot {
        let m = self.to_matrix();
        let origin = m.fixed_view::<3, 1>(0, 3).into_owned();
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
        let rotation = turn.matrix() * m.fixed_view::<3, 3>(0, 0);
        BoardToRobot::from_parts(&rotation, &(origin + Vector3::new(dx, dy, 0.0)))
    }

    /// A board-frame point in the robot frame (mm).
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let m = self.to_matrix();
        (m * p.push(1.0)).xyz()
    }

    /// A robot-frame point in the board frame (mm).
    pub fn inverse_apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let m = self.to_matrix().try_inverse().unwrap_or_else(Matrix4::identity);
        (m * p.push(1.0)).xyz()
    }
}

/// A board corner touched with the tool tip, and how far the fit leaves it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TouchedCorner {
    /// Its (column, row) on the board's grid.
    pub corner: [u32; 2],
    /// Where the tip was (robot frame, mm).
    pub robot_mm: [f64; 3],
    /// Its distance from the fitted board (mm).
    pub residual_mm: f64,
}

/// A board-to-robot transform fitted to touched corners ([`BoardToRobot::fit_corners`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CornerFit {
    /// The transform.
    #[serde(skip)]
    pub fit: BoardToRobot,
    /// Each corner, in the order touched.
    pub points: Vec<TouchedCorner>,
}

impl CornerFit {
    /// The largest residual (mm).
    pub fn worst_mm(&self) -> f64 {
        self.points.iter().map(|p| p.residual_mm).fold(0.0, f64::max)
    }
}

impl std::fmt::Display for CornerFit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for p in &self.points {
            let ([c, r], [x, y, z]) = (p.corner, p.robot_mm);
            writeln!(
                f,
                "corner ({c}, {r}) at ({x:.1}, {y:.1}, {z:.1}) mm: residual {:.2} mm",
                p.residual_mm
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn board_to_robot_fit_recovers_a_pose_and_flags_a_wrong_corner() {
        // A board turned 30° about the vertical, flipped under the robot's z, and moved.
        let (a, t) = (30f64.to_radians(), Vector3::new(40.0, -90.0, 2.0));
        let r = nalgebra::Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0)
            * nalgebra::Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
        let board: Vec<Vector2<f64>> = [(0.0, 0.0), (200.0, 0.0), (0.0, 125.0), (100.0, 100.0)]
            .map(|(x, y)| Vector2::new(x, y))
            .to_vec();
        // Where a tool tip put on each corner by hand reads: a few tenths of a millimetre off.
        let jitter = [
            Vector3::new(0.2, -0.1, 0.0),
            Vector3::new(-0.3, 0.2, 0.1),
            Vector3::new(0.1, 0.3, -0.2),
            Vector3::new(0.0, -0.2, 0.1),
        ];
        let robot: Vec<Vector3<f64>> = board
            .iter()
            .zip(&jitter)
            .map(|(b, j)| r * b.push(0.0) + t + j)
            .collect();
        let (fit, residuals) = BoardToRobot::fit(&board, &robot).unwrap();
        assert!(residuals.iter().all(|e| *e < 0.5), "{residuals:?}");
        fit.validate().unwrap();
        let m = fit.to_matrix();
        assert!(
            (m.fixed_view::<3, 3>(0, 0) - r).norm() < 0.01 && (m.fixed_view::<3, 1>(0, 3) - t).norm() < 0.5,
            "{m}"
        );
        // One corner named wrongly (a square off): its residual gives it away.
        let mut wrong = board.clone();
        wrong[3].x += 25.0;
        let (_, residuals) = BoardToRobot::fit(&wrong, &robot).unwrap();
        assert!(
            residuals.iter().copied().fold(0.0, f64::max) > 5.0,
            "{residuals:?}"
        );
        // Too few, or all on one line: refused.
        assert!(BoardToRobot::fit(&board[..2], &robot[..2]).is_err());
        let line = [
            Vector2::new(0.0, 0.0),
            Vector2::new(50.0, 0.0),
            Vector2::new(100.0, 0.0),
        ];
        let err = BoardToRobot::fit(&line, &robot[..3]).unwrap_err();
        assert!(err.to_string().contains("one line"), "{err}");
    }

    #[test]
    fn default_transform_matches_hardware_md() {
        let t = BoardToRobot::default();
        t.validate().unwrap();
        assert_eq!(
            t.apply(&Vector3::new(10.0, 20.0, 0.0)),
            Vector3::new(70.0, -90.0, 0.0)
        );
        // A ball 12 mm above the board (board z is into the table) is 12 mm up in the robot frame.
        assert_eq!(t.apply(&Vector3::new(0.0, 0.0, -12.0)).z, 12.0);
        assert!(
            (t.inverse_apply(&t.apply(&Vector3::new(1.0, 2.0, 3.0))) - Vector3::new(1.0, 2.0, 3.0)).norm()
                < 1e-12
        );
    }

    #[test]
    fn height_correction_moves_towards_the_camera() {
        let c = Vector3::new(100.0, -200.0, -300.0);
        let b = ball_center(&Vector2::new(50.0, 50.0), &c, 12.0);
        assert!((b.z + 12.0).abs() < 1e-12);
        // On the line from P to C.
        let d = (c - Vector3::new(50.0, 50.0, 0.0)).normalize();
        assert!(((b - Vector3::new(50.0, 50.0, 0.0)).normalize() - d).norm() < 1e-12);
    }
}

/// The `[camera]` section: the workspace's geometry as the camera pipeline needs it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceGeometry {
    /// Checkerboard square size (mm).
    pub square_mm: f64,
    /// Radius of a ball (mm): the height of its centre above the board.
    pub ball_radius_mm: f64,
    /// Where the board lies in the robot frame.
    pub board_to_robot: BoardToRobot,
}

impl Default for WorkspaceGeometry {
    fn default() -> Self {
        WorkspaceGeometry {
            square_mm: 25.0,
            ball_radius_mm: 12.0,
            board_to_robot: BoardToRobot::default(),
        }
    }
}

impl WorkspaceGeometry {
    /// Where the point seen at pixel `px` is, given that it lies `height_mm` above the board (a
    /// ball's centre: its radius; the board itself: 0): in the board frame and in the robot
    /// frame (mm). `None` when the ray through the pixel does not meet the board in front of
    /// the camera.
    pub fn locate(
        &self,
        camera: &Camera,
        pose: &BoardPose,
        px: &Vector2<f64>,
        height_mm: f64,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let on_board = pixel_to_board(camera, pose, px)?;
        let point = ball_center(&on_board, &camera_in_board(pose), height_mm);
        Some((point, self.board_to_robot.apply(&point)))
    }

    /// The radius (px) of a ball resting on the board whose image is centred at pixel `px`: its
    /// silhouette's, as the equal-area circle of the widths across and along its ray's tilt (a
    /// ball away from the image centre is seen as an ellipse). `None` when the ray through the
    /// pixel misses the board.
    ///
    /// ```
    /// use hephaestus_camera::{Camera, Distortion, WorkspaceGeometry, pose_from};
    /// use nalgebra::{Vector2, Vector3};
    /// let (k1, k2, k3, p1, p2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    /// let distortion = Distortion::Pinhole { k1, k2, p1, p2, k3 };
    /// let camera = Camera { image_size: [800, 600], fx: 600.0, fy: 600.0, cx: 400.0, cy: 300.0, distortion };
    /// // Looking straight down at the board from 300 mm (board z points away from the camera).
    /// let pose = pose_from(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 300.0));
    /// let geometry = WorkspaceGeometry::default(); // balls of radius 12 mm
    /// let r = geometry.ball_radius_px(&camera, &pose, &Vector2::new(400.0, 300.0)).unwrap();
    /// // The ball's centre is 288 mm away: 600 px · asin(12 / 288) ≈ 25 px.
    /// assert!((r - 25.0).abs() < 0.1, "{r}");
    /// ```
    pub fn ball_radius_px(&self, camera: &Camera, pose: &BoardPose, px: &Vector2<f64>) -> Option<f64> {
        let (centre, _) = self.locate(camera, pose, px, self.ball_radius_mm)?;
        let c = pose.transform_point(&Point3::from(centre)).coords;
        let (u, distance) = (c.normalize(), c.norm());
        if distance <= self.ball_radius_mm {
            return None;
        }
        let half_angle = (self.ball_radius_mm / distance).asin();
        let across = u
            .cross(&Vector3::z())
            .try_normalize(1e-9)
            .unwrap_or_else(Vector3::x);
        let along = u.cross(&across);
        let rim = |e: Vector3<f64>| camera.project(&(u * half_angle.cos() + e * half_angle.sin()));
        let width = |e: Vector3<f64>| Some((rim(e)? - rim(-e)?).norm() / 2.0);
        Some((width(across)? * width(along)?).sqrt())
    }

    /// [`WorkspaceGeometry::ball_radius_px`] as a function of the pixel (u, v) alone, as the
    /// detector takes a ball's size (`hephaestus_vision::Detector::detect_expecting`).
    pub fn ball_size<'a>(
        &'a self,
        camera: &'a Camera,
        pose: &'a BoardPose,
    ) -> impl Fn([f64; 2]) -> Option<f64> + 'a {
        move |[u, v]| self.ball_radius_px(camera, pose, &Vector2::new(u, v))
    }

    /// Check the section; errors name the key.
    pub fn validate(&self) -> Result<(), CameraError> {
        check_square_mm("workspace.square_mm", self.square_mm)?;
        if !(self.ball_radius_mm > 0.0 && self.ball_radius_mm < 100.0) {
            return Err(CameraError::invalid(
                "workspace.ball_radius_mm",
                format!("must be in (0, 100), got {}", self.ball_radius_mm),
            ));
        }
        self.board_to_robot.validate()
    }
}

/// A checkerboard square's side (mm), given as `key`, must be a finite number in (0, 1000].
pub fn check_square_mm(key: &str, square_mm: f64) -> Result<(), CameraError> {
    if square_mm > 0.0 && square_mm <= 1000.0 {
        Ok(())
    } else {
        Err(CameraError::invalid(
            key,
            format!("a square's side must be in (0, 1000] mm, got {square_mm}"),
        ))
    }
}

/// A board pose as stored in `extrinsics.toml` (board → camera), with its evidence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Extrinsics {
    /// Rows of R in X_c = R X_b + t.
    pub rotation: [[f64; 3]; 3],
    /// t in X_c = R X_b + t (mm).
    pub translation_mm: [f64; 3],
    /// Where the camera is in the board frame.
    pub camera_in_board_mm: [f64; 3],
    /// RMS reprojection error of the board's corners under this pose (px).
    pub rms_px: f64,
}

impl std::fmt::Display for Extrinsics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y, z] = self.camera_in_board_mm;
        writeln!(
            f,
            "camera at ({x:.1}, {y:.1}, {z:.1}) mm in the board frame, RMS {:.3} px",
            self.rms_px
        )
    }
}

impl Extrinsics {
    /// The file's record of `pose`, found with RMS error `rms_px`.
    pub fn new(pose: &BoardPose, rms_px: f64) -> Self {
        let r = pose.rotation.matrix();
        Extrinsics {
            rotation: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])),
            translation_mm: pose.translation.vector.into(),
            camera_in_board_mm: camera_in_board(pose).into(),
            rms_px,
        }
    }

    /// Check a file's values: a finite rotation matrix, a translation within 10 m, the
    /// camera's position consistent with both (within 1 mm), a finite RMS. Errors name the key.
    pub fn validate(&self) -> Result<(), CameraError> {
        let m = nalgebra::Matrix3::from_fn(|i, j| self.rotation[i][j]);
        if !m.iter().all(|v| v.is_finite()) {
            return Err(CameraError::invalid(
                "rotation",
                "every value must be a finite number",
            ));
        }
        if !is_rotation(&m, 1e-3) || m.determinant() < 0.0 {
            return Err(CameraError::invalid(
                "rotation",
                "not a rotation matrix (rows orthonormal, det +1)",
            ));
        }
        let t = Vector3::from(self.translation_mm);
        if !t.iter().all(|v| v.is_finite()) || t.norm() > MAX_DISTANCE_MM {
            return Err(CameraError::invalid(
                "translation_mm",
                format!(
                    "must be finite and within {MAX_DISTANCE_MM} mm, got {:?}",
                    self.translation_mm
                ),
            ));
        }
        let c = Vector3::from(self.camera_in_board_mm);
        let mismatch = (c + m.transpose() * t).norm();
        if mismatch.is_nan() || mismatch > 1.0 {
            return Err(CameraError::invalid(
                "camera_in_board_mm",
                format!(
                    "{:?} does not follow from rotation and translation_mm (−Rᵀt = {:?})",
                    self.camera_in_board_mm,
                    <[f64; 3]>::from(-(m.transpose() * t))
                ),
            ));
        }
        if !(self.rms_px.is_finite() && self.rms_px >= 0.0) {
            return Err(CameraError::invalid(
                "rms_px",
                format!("must be a non-negative number, got {}", self.rms_px),
            ));
        }
        Ok(())
    }

    /// The pose, with the rotation re-orthonormalised (files hold rounded numbers).
    pub fn pose(&self) -> Result<BoardPose, CameraError> {
        self.validate()?;
        let m = nalgebra::Matrix3::from_fn(|i, j| self.rotation[i][j]);
        Ok(IsometryMatrix3::from_parts(
            Translation3::from(Vector3::from(self.translation_mm)),
            Rotation3::from_matrix(&m),
        ))
    }
}

//! The fit's model: rays in the board frame, the parameters' effect on the predicted ball,
//! Levenberg–Marquardt, the condition number, and a first guess that needs no configuration.

use hephaestus_camera::camera_in_board;
use hephaestus_kinematics::JointVector;
use nalgebra::{DMatrix, DVector, Matrix4, Rotation3, Vector2, Vector3};

use super::{FITTED_JOINTS, FitProblem, HEIGHT_PRIOR_MM, SIGHTING_MM, Sighting, TILT_PRIOR_DEG};
use hephaestus_camera::BoardToRobot;

/// A ray in the board frame, with two unit vectors across it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Ray {
    origin: Vector3<f64>,
    across: [Vector3<f64>; 2],
}

impl Ray {
    pub(super) fn new(origin: Vector3<f64>, direction: Vector3<f64>) -> Ray {
        let d = direction.normalize();
        let other = if d.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = d.cross(&other).normalize();
        Ray {
            origin,
            across: [e1, d.cross(&e1)],
        }
    }

    /// How far `p` lies off the ray, along the two directions across it (mm).
    pub(super) fn off(&self, p: &Vector3<f64>) -> Vector2<f64> {
        let v = p - self.origin;
        Vector2::new(self.across[0].dot(&v), self.across[1].dot(&v))
    }
}

/// The parameters: the robot → board correction (a rotation vector about `pivot`, rad, and a
/// shift, mm) and, when fitted, the changes of the shoulder's and elbow's zero (rad).
pub(super) struct Model<'a> {
    pub(super) problem: &'a FitProblem<'a>,
    /// Robot → board as configured.
    pub(super) start: Matrix4<f64>,
    /// The point the correction turns about (board frame): the sightings' centroid, so the
    /// rotation and the shift are nearly independent.
    pub(super) pivot: Vector3<f64>,
}

impl Model<'_> {
    pub(super) fn len(&self) -> usize {
        if self.problem.offsets { 8 } else { 6 }
    }

    /// The joints as they truly are under the zero changes in `x`.
    pub(super) fn joints(&self, x: &DVector<f64>, q: &JointVector) -> JointVector {
        let mut q = *q;
        if self.problem.offsets {
            for (k, &j) in FITTED_JOINTS.iter().enumerate() {
                q[j] -= self.problem.model.joints()[j].actuator_direction * x[6 + k];
            }
        }
        q
    }

    /// The held ball's centre in the board frame at joints `q` under `x`.
    pub(super) fn predict(&self, x: &DVector<f64>, q: &JointVector) -> Vector3<f64> {
        let p = self.problem.model.forward(&self.joints(x, q));
        let b = (self.start * p.push(1.0)).xyz();
        Rotation3::new(Vector3::new(x[0], x[1], x[2])) * (b - self.pivot)
            + self.pivot
            + Vector3::new(x[3], x[4], x[5])
    }

    /// Two residuals a sighting (mm), then, with a table, the board's tilt and height off it,
    /// weighed as a sighting's error is to the prior's.
    pub(super) fn residuals(&self, x: &DVector<f64>, looks: &[(Ray, JointVector)]) -> DVector<f64> {
        let priors = if self.problem.table_z_mm.is_some() { 3 } else { 0 };
        let mut r = DVector::zeros(2 * looks.len() + priors);
        for (i, (ray, q)) in looks.iter().enumerate() {
            let off = ray.off(&self.predict(x, q));
            r[2 * i] = off.x;
            r[2 * i + 1] = off.y;
        }
        if let Some(table) = self.problem.table_z_mm {
            // Robot → board: the board's normal (into the table) and origin in the robot frame.
            let rotation =
                Rotation3::new(Vector3::new(x[0], x[1], x[2])).matrix() * self.start.fixed_view::<3, 3>(0, 0);
            let normal = rotation.transpose() * Vector3::z();
            let origin = self.board_origin(x);
            let n = 2 * looks.len();
            r[n] = normal.x * SIGHTING_MM / TILT_PRIOR_DEG.to_radians();
            r[n + 1] = normal.y * SIGHTING_MM / TILT_PRIOR_DEG.to_radians();
            r[n + 2] = (origin.z - table) * SIGHTING_MM / HEIGHT_PRIOR_MM;
        }
        r
    }

    /// The board's origin in the robot frame under `x`.
    pub(super) fn board_origin(&self, x: &DVector<f64>) -> Vector3<f64> {
        let m = self.board_to_robot(x).to_matrix();
        m.fixed_view::<3, 1>(0, 3).into_owned()
    }

    /// The residuals' Jacobian by central differences (eight parameters: cheaper and surer
    /// than differentiating forward kinematics by hand).
    pub(super) fn jacobian(&self, x: &DVector<f64>, looks: &[(Ray, JointVector)]) -> DMatrix<f64> {
        let rows = 2 * looks.len() + if self.problem.table_z_mm.is_some() { 3 } else { 0 };
        let mut j = DMatrix::zeros(rows, self.len());
        for c in 0..self.len() {
            let h = if (3..6).contains(&c) { 1e-4 } else { 1e-7 };
            let (mut up, mut down) = (x.clone(), x.clone());
            up[c] += h;
            down[c] -= h;
            let col = (self.residuals(&up, looks) - self.residuals(&down, looks)) / (2.0 * h);
            j.set_column(c, &col);
        }
        j
    }

    /// The fitted board → robot transform.
    pub(super) fn board_to_robot(&self, x: &DVector<f64>) -> BoardToRobot {
        let r = Rotation3::new(Vector3::new(x[0], x[1], x[2])).to_homogeneous();
        let mut shift = Matrix4::identity();
        shift
            .fixed_view_mut::<3, 1>(0, 3)
            .copy_from(&(self.pivot + Vector3::new(x[3], x[4], x[5])));
        let mut back = Matrix4::identity();
        back.fixed_view_mut::<3, 1>(0, 3).copy_from(&(-self.pivot));
        let robot_to_board = shift * r * back * self.start;
        let m = robot_to_board.try_inverse().unwrap_or_else(Matrix4::identity);
        // Exactly rigid: the rotation re-orthonormalised against rounding.
        let rotation = Rotation3::from_matrix(&m.fixed_view::<3, 3>(0, 0).into_owned());
        BoardToRobot::from_parts(rotation.matrix(), &m.fixed_view::<3, 1>(0, 3).into_owned())
    }
}

/// The condition number of `j` with its columns scaled to unit length (so millimetres and
/// radians weigh alike); infinite when a column is zero.
pub(super) fn condition(j: &DMatrix<f64>) -> f64 {
    let mut scaled = j.clone();
    for mut col in scaled.column_iter_mut() {
        let n = col.norm();
        if n < 1e-12 {
            return f64::INFINITY;
        }
        col /= n;
    }
    let s = scaled.singular_values();
    let (max, min) = (s.max(), s.min());
    if min <= 0.0 { f64::INFINITY } else { max / min }
}

/// Levenberg–Marquardt from `x`: the parameters and the sum of squared residuals.
pub(super) fn least_squares(model: &Model, looks: &[(Ray, JointVector)]) -> (DVector<f64>, f64) {
    let mut x = DVector::zeros(model.len());
    let mut r = model.residuals(&x, looks);
    let mut cost = r.norm_squared();
    let mut lambda: f64 = 1e-3;
    for _ in 0..100 {
        let j = model.jacobian(&x, looks);
        let a = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut stepped = false;
        while lambda < 1e12 {
            let mut damped = a.clone();
            for i in 0..damped.nrows() {
                damped[(i, i)] += lambda * (a[(i, i)] + 1e-9);
            }
            let Some(chol) = damped.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = chol.solve(&(-&g));
            let tried = &x + &step;
            let r_tried = model.residuals(&tried, looks);
            let c_tried = r_tried.norm_squared();
            if c_tried < cost {
                let small = step.norm() < 1e-10 || cost - c_tried < 1e-14 * (1.0 + cost);
                (x, r, cost) = (tried, r_tried, c_tried);
                lambda = (lambda / 3.0).max(1e-12);
                stepped = !small;
                break;
            }
            lambda *= 4.0;
        }
        if !stepped {
            break;
        }
    }
    (x, cost)
}

/// A first guess of robot → board that needs no configuration: each sighting's ball put where
/// its ray meets its height above the board (the tool's height above the table, the board
/// lying on it), and the rigid transform that best takes those points to the tool's (Kabsch).
/// Whatever corner of the board its extrinsics took for its origin, this starts the fit near
/// the truth. `None` when fewer than three rays meet the board.
pub(super) fn initial_guess(problem: &FitProblem, sightings: &[Sighting]) -> Option<Matrix4<f64>> {
    let c = camera_in_board(problem.pose);
    let pairs: Vec<(Vector3<f64>, Vector3<f64>)> = sightings
        .iter()
        .filter_map(|s| {
            let robot = problem.model.forward(&s.q);
            let on_board = hephaestus_camera::pixel_to_board(problem.camera, problem.pose, &s.pixel)?;
            Some((hephaestus_camera::ball_center(&on_board, &c, robot.z), robot))
        })
        .collect();
    if pairs.len() < 3 {
        return None;
    }
    let n = pairs.len() as f64;
    let rc = pairs.iter().map(|p| p.1).sum::<Vector3<f64>>() / n;
    let bc = pairs.iter().map(|p| p.0).sum::<Vector3<f64>>() / n;
    // Robot → board: the rotation taking the robot points' spread onto the board points'.
    let h: nalgebra::Matrix3<f64> = pairs.iter().map(|(b, r)| (r - rc) * (b - bc).transpose()).sum();
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let rotation = v * nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&rotation);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&(bc - rotation * rc));
    Some(m)
}

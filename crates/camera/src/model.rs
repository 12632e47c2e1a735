//! Camera models: pinhole with Brown–Conrady distortion, and Kannala–Brandt fisheye (OpenCV's
//! `fisheye` model). Project camera-frame points to pixels, and unproject pixels to rays.

use nalgebra::{Matrix2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::CameraError;

/// Lens distortion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum Distortion {
    /// Brown–Conrady: radial k1, k2, k3 and tangential p1, p2 (OpenCV's order k1 k2 p1 p2 k3).
    Pinhole {
        /// Radial, r².
        k1: f64,
        /// Radial, r⁴.
        k2: f64,
        /// Tangential.
        p1: f64,
        /// Tangential.
        p2: f64,
        /// Radial, r⁶.
        k3: f64,
    },
    /// Kannala–Brandt: θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸), θ the angle off the axis.
    Fisheye {
        /// θ³ coefficient.
        k1: f64,
        /// θ⁵ coefficient.
        k2: f64,
        /// θ⁷ coefficient.
        k3: f64,
        /// θ⁹ coefficient.
        k4: f64,
    },
}

impl Distortion {
    /// A pinhole lens with no distortion (the start of a calibration).
    pub fn none_pinhole() -> Self {
        Distortion::Pinhole {
            k1: 0.0,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        }
    }

    /// A fisheye lens with no distortion (the start of a calibration).
    pub fn none_fisheye() -> Self {
        Distortion::Fisheye {
            k1: 0.0,
            k2: 0.0,
            k3: 0.0,
            k4: 0.0,
        }
    }

    /// The coefficients in OpenCV's order.
    pub fn coefficients(&self) -> Vec<f64> {
        match *self {
            Distortion::Pinhole { k1, k2, p1, p2, k3 } => vec![k1, k2, p1, p2, k3],
            Distortion::Fisheye { k1, k2, k3, k4 } => vec![k1, k2, k3, k4],
        }
    }

    /// The coefficients' names, in [`Distortion::coefficients`] order.
    pub fn coefficient_names(&self) -> &'static [&'static str] {
        match self {
            Distortion::Pinhole { .. } => &["k1", "k2", "p1", "p2", "k3"],
            Distortion::Fisheye { .. } => &["k1", "k2", "k3", "k4"],
        }
    }

    /// The same model with coefficients `c` (in [`Distortion::coefficients`] order).
    pub fn with_coefficients(&self, c: &[f64]) -> Self {
        match self {
            Distortion::Pinhole { .. } => Distortion::Pinhole {
                k1: c[0],
                k2: c[1],
                p1: c[2],
                p2: c[3],
                k3: c[4],
            },
            Distortion::Fisheye { .. } => Distortion::Fisheye {
                k1: c[0],
                k2: c[1],
                k3: c[2],
                k4: c[3],
            },
        }
    }

    /// `pinhole` or `fisheye`, as camera files name it.
    pub fn name(&self) -> &'static str {
        match self {
            Distortion::Pinhole { .. } => "pinhole",
            Distortion::Fisheye { .. } => "fisheye",
        }
    }

    /// Distort a point of the ideal image plane (z = 1): (x, y) → (x_d, y_d).
    #[inline]
    pub fn distort(&self, p: Vector2<f64>) -> Vector2<f64> {
        match *self {
            Distortion::Pinhole { k1, k2, p1, p2, k3 } => {
                let (x, y) = (p.x, p.y);
                let r2 = x * x + y * y;
                let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
                Vector2::new(
                    x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                    y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
                )
            }
            Distortion::Fisheye { k1, k2, k3, k4 } => {
                let r = p.norm();
                if r < 1e-12 {
                    return p;
                }
                let theta = r.atan();
                let t2 = theta * theta;
                let theta_d = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))));
                p * (theta_d / r)
            }
        }
    }

    /// Invert [`Distortion::distort`] by Newton's method from the distorted point itself, with
    /// step halving so it converges out to the image corners of a strong wide-angle lens.
    pub fn undistort(&self, pd: Vector2<f64>) -> Option<Vector2<f64>> {
        match *self {
            Distortion::Fisheye { k1, k2, k3, k4 } => {
                let rd = pd.norm();
                if rd < 1e-12 {
                    return Some(pd);
                }
                // Solve θ (1 + k1 θ² + …) = r_d for θ in [0, π/2).
                let f = |t: f64| {
                    let t2 = t * t;
                    (
                        t * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))),
                        1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4))),
                    )
                };
                let mut theta = rd.min(1.5);
                for _ in 0..50 {
                    let (v, d) = f(theta);
                    if d.abs() < 1e-12 {
                        return None;
                    }
                    let step = (v - rd) / d;
                    theta = (theta - step).clamp(0.0, 1.55);
                    if step.abs() < 1e-15 {
                        break;
                    }
                }
                ((f(theta).0 - rd).abs() < 1e-9).then(|| pd * (theta.tan() / rd))
            }
            Distortion::Pinhole { .. } => {
                let mut p = pd;
                let mut err = (self.distort(p) - pd).norm();
                for _ in 0..100 {
                    if err < 1e-14 {
                        break;
                    }
                    let j = self.jacobian_numeric(p);
                    let step = j.try_inverse()? * (self.distort(p) - pd);
                    let mut t = 1.0;
                    loop {
                        let cand = p - step * t;
                        let e = (self.distort(cand) - pd).norm();
                        if e < err {
                            (p, err) = (cand, e);
                            break;
                        }
                        t *= 0.5;
                        if t < 1e-6 {
                            return (err < 1e-9).then_some(p);
                        }
                    }
                }
                (err < 1e-9).then_some(p)
            }
        }
    }

    fn jacobian_numeric(&self, p: Vector2<f64>) -> Matrix2<f64> {
        let h = 1e-7;
        let dx =
            (self.distort(p + Vector2::new(h, 0.0)) - self.distort(p - Vector2::new(h, 0.0))) / (2.0 * h);
        let dy =
            (self.distort(p + Vector2::new(0.0, h)) - self.distort(p - Vector2::new(0.0, h))) / (2.0 * h);
        Matrix2::from_columns(&[dx, dy])
    }
}

/// Largest image side a camera file may describe (pixels): 16K.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// A calibrated camera: focal lengths and principal point (pixels), distortion, image size.
///
/// On disk (TOML or JSON) it is one flat record:
/// `model = "fisheye"`, `image_size = [w, h]`, `fx`, `fy`, `cx`, `cy`, `distortion = [k1, …]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CameraFile", into = "CameraFile")]
pub struct Camera {
    /// Width and height (pixels) the calibration holds for.
    pub image_size: [u32; 2],
    /// Focal length along x (pixels).
    pub fx: f64,
    /// Focal length along y (pixels).
    pub fy: f64,
    /// Principal point, x (pixels).
    pub cx: f64,
    /// Principal point, y (pixels).
    pub cy: f64,
    /// The lens model and its coefficients.
    pub distortion: Distortion,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    model: String,
    image_size: [u32; 2],
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    distortion: Vec<f64>,
}

impl TryFrom<CameraFile> for Camera {
    type Error = CameraError;

    fn try_from(f: CameraFile) -> Result<Camera, CameraError> {
        let distortion = match (f.model.as_str(), f.distortion.len()) {
            ("pinhole", 5) => Distortion::none_pinhole().with_coefficients(&f.distortion),
            ("fisheye", 4) => Distortion::none_fisheye().with_coefficients(&f.distortion),
            ("pinhole", n) => {
                return Err(CameraError::invalid(
                    "distortion",
                    format!("a pinhole camera has 5 coefficients (k1 k2 p1 p2 k3), got {n}"),
                ));
            }
            ("fisheye", n) => {
                return Err(CameraError::invalid(
                    "distortion",
                    format!("a fisheye camera has 4 coefficients (k1 k2 k3 k4), got {n}"),
                ));
            }
            (m, _) => {
                return Err(CameraError::invalid(
                    "model",
                    format!("`{m}` is not pinhole or fisheye"),
                ));
            }
        };
        let camera = Camera {
            image_size: f.image_size,
            fx: f.fx,
            fy: f.fy,
            cx: f.cx,
            cy: f.cy,
            distortion,
        };
        camera.validate()?;
        Ok(camera)
    }
}

impl From<Camera> for CameraFile {
    fn from(c: Camera) -> CameraFile {
        CameraFile {
            model: c.distortion.name().to_owned(),
            image_size: c.image_size,
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            distortion: c.distortion.coefficients(),
        }
    }
}

impl Camera {
    /// Pixel of a camera-frame point (mm, z forward), or `None` behind the camera.
    #[inline]
    pub fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
        if p.z <= 1e-9 {
            return None;
        }
        let d = self.distortion.distort(Vector2::new(p.x / p.z, p.y / p.z));
        Some(Vector2::new(self.fx * d.x + self.cx, self.fy * d.y + self.cy))
    }

    /// Pixel → point on the ideal image plane z = 1 (undistorted, normalised).
    pub fn normalize(&self, px: &Vector2<f64>) -> Option<Vector2<f64>> {
        let pd = Vector2::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy);
        self.distortion.undistort(pd)
    }

    /// Pixel → unit ray in the camera frame.
    pub fn unproject(&self, px: &Vector2<f64>) -> Option<Vector3<f64>> {
        self.normalize(px)
            .map(|n| Vector3::new(n.x, n.y, 1.0).normalize())
    }

    /// The camera matrix K.
    pub fn matrix(&self) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// As TOML (`camera.toml`).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a camera serialises to TOML")
    }

    /// From TOML; errors name the key.
    pub fn from_toml(text: &str) -> Result<Camera, CameraError> {
        toml::from_str(text).map_err(|e| CameraError::toml(text, e))
    }

    /// Check the values are those of a real camera: an image 1–16384 pixels a side, focal
    /// lengths in (0, 10⁶] px, the principal point within one image size of the image,
    /// distortion coefficients below 10³. Errors name the key.
    pub fn validate(&self) -> Result<(), CameraError> {
        let [w, h] = self.image_size;
        if !(1..=MAX_IMAGE_SIDE).contains(&w) || !(1..=MAX_IMAGE_SIDE).contains(&h) {
            return Err(CameraError::invalid(
                "image_size",
                format!("each side must be 1–{MAX_IMAGE_SIDE} pixels, got [{w}, {h}]"),
            ));
        }
        // A focal length below a pixel is no camera (1e-320 once loaded, and divided by).
        for (key, f) in [("fx", self.fx), ("fy", self.fy)] {
            if !(1.0..=1e6).contains(&f) {
                return Err(CameraError::invalid(
                    key,
                    format!("must be in [1, 1e6] pixels, got {f}"),
                ));
            }
        }
        for (key, c, side) in [("cx", self.cx, w), ("cy", self.cy, h)] {
            let side = f64::from(side);
            if !(c >= -side && c <= 2.0 * side) {
                return Err(CameraError::invalid(
                    key,
                    format!("must lie within one image size of the image, got {c}"),
                ));
            }
        }
        let k = self.distortion.coefficients();
        if !k.iter().all(|k| k.abs() < 1e3) {
            return Err(CameraError::invalid(
                "distortion",
                format!("coefficients must be finite and below 1000, got {k:?}"),
            ));
        }
        Ok(())
    }
}

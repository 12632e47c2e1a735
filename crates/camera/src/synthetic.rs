//! Rendering a checkerboard through a camera model, with exact truth: the test bed of the
//! detector and the calibration (and the simulator's calibration views).

use image::GrayImage;
use nalgebra::{Point3, Vector2};

use crate::board::Board;
use crate::geometry::{BoardPose, pixel_to_board};
use crate::model::{Camera, Distortion};

/// A webcam like the course's, 800×600, of either lens model (`fisheye` or `pinhole`, with
/// radial and tangential terms): the true camera the tests and benchmarks render boards through
/// and calibrate back.
pub fn sample_webcam(fisheye: bool) -> Camera {
    let distortion = if fisheye {
        Distortion::Fisheye {
            k1: -0.05,
            k2: 0.01,
            k3: -0.002,
            k4: 0.0,
        }
    } else {
        Distortion::Pinhole {
            k1: -0.3,
            k2: 0.08,
            p1: 0.001,
            p2: -0.0005,
            k3: 0.0,
        }
    };
    Camera {
        image_size: [800, 600],
        fx: 520.0,
        fy: 515.0,
        cx: 405.0,
        cy: 297.0,
        distortion,
    }
}

impl Board {
    /// The exact pixel of every inner corner visible in `camera` from `pose`, with its index.
    pub fn project_corners(&self, camera: &Camera, pose: &BoardPose) -> Vec<((usize, usize), Vector2<f64>)> {
        let (w, h) = (camera.image_size[0] as f64, camera.image_size[1] as f64);
        let mut out = Vec::new();
        for j in 0..self.rows {
            for i in 0..self.cols {
                let b = self.corner(i, j);
                let p = pose * Point3::new(b.x, b.y, 0.0);
                if let Some(px) = camera.project(&p.coords)
                    && px.x >= 0.0
                    && px.y >= 0.0
                    && px.x < w
                    && px.y < h
                {
                    out.push(((i, j), px));
                }
            }
        }
        out
    }

    /// Render the board as seen by `camera` from `pose`: 3×3 supersampling per pixel, dark
    /// squares at `dark`, paper at `light`, anything off the board at `background`.
    pub fn render(
        &self,
        camera: &Camera,
        pose: &BoardPose,
        dark: u8,
        light: u8,
        background: u8,
    ) -> GrayImage {
        self.render_over(camera, pose, dark, light, |_, _| background)
    }

    /// [`Board::render`] over a background that varies: anything off the board takes
    /// `background(x, y)` (image pixels, fractional under the supersampling) — a desk's wood
    /// grain, a keyboard, cables.
    pub fn render_over(
        &self,
        camera: &Camera,
        pose: &BoardPose,
        dark: u8,
        light: u8,
        background: impl Fn(f64, f64) -> u8,
    ) -> GrayImage {
        let [w, h] = camera.image_size;
        let margin = self.square_mm * 1.5;
        GrayImage::from_fn(w, h, |x, y| {
            let mut sum = 0.0;
            for sy in 0..3 {
                for sx in 0..3 {
                    let px = Vector2::new(
                        x as f64 + (sx as f64 - 1.0) / 3.0,
                        y as f64 + (sy as f64 - 1.0) / 3.0,
                    );
                    let v = match pixel_to_board(camera, pose, &px) {
                        Some(b) => {
                            let on_paper = b.x > -margin
                                && b.y > -margin
                                && b.x < (self.cols - 1) as f64 * self.square_mm + margin
                                && b.y < (self.rows - 1) as f64 * self.square_mm + margin;
                            if !on_paper {
                                background(px.x, px.y)
                            } else if self.is_dark(b.x, b.y) {
                                dark
                            } else {
                                light
                            }
                        }
                        None => background(px.x, px.y),
                    };
                    sum += v as f64;
                }
            }
            image::Luma([(sum / 9.0).round() as u8])
        })
    }
}

//! Rendering a checkerboard through a camera model, with exact truth: the test bed of the
//! detector and the calibration (and the simulator's calibration views).

use image::GrayImage;
use nalgebra::{Point3, Vector2};

use crate::board::Board;
use crate::geometry::{BoardPose, pixel_to_board};
use crate::model::Camera;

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

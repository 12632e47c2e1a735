//! Undistorting whole images with a precomputed map: the geometry (a distortion evaluation per
//! pixel) is done once per camera; each frame is then only a bilinear gather.

use image::RgbImage;
use nalgebra::Vector2;

use crate::model::Camera;

/// Source offsets and bilinear weights for every output pixel of an undistorted image seen
/// through the same K without distortion.
#[derive(Debug, Clone)]
pub struct UndistortMap {
    width: u32,
    height: u32,
    src_width: u32,
    /// Per output pixel: the byte offset of the top-left source pixel (`u32::MAX` when it
    /// maps outside) and the four neighbours' weights in 1/256ths (summing to 256).
    taps: Vec<(u32, [u16; 4])>,
}

impl UndistortMap {
    /// The remap table of `camera` (its image size).
    pub fn new(camera: &Camera) -> Self {
        let [w, h] = camera.image_size;
        let mut taps = Vec::with_capacity((w * h) as usize);
        for v in 0..h {
            for u in 0..w {
                let n = Vector2::new(
                    (u as f64 - camera.cx) / camera.fx,
                    (v as f64 - camera.cy) / camera.fy,
                );
                let d = camera.distortion.distort(n);
                let (x, y) = (camera.fx * d.x + camera.cx, camera.fy * d.y + camera.cy);
                if x >= 0.0 && y >= 0.0 && x < (w - 1) as f64 && y < (h - 1) as f64 {
                    let (x0, y0) = (x.floor(), y.floor());
                    let (fx, fy) = (
                        ((x - x0) * 256.0).round() as u32,
                        ((y - y0) * 256.0).round() as u32,
                    );
                    let (w00, w10, w01) = (
                        (256 - fx) * (256 - fy) / 256,
                        fx * (256 - fy) / 256,
                        (256 - fx) * fy / 256,
                    );
                    let w11 = 256 - w00 - w10 - w01;
                    taps.push((
                        (y0 as u32 * w + x0 as u32) * 3,
                        [w00, w10, w01, w11].map(|v| v as u16),
                    ));
                } else {
                    taps.push((u32::MAX, [0; 4]));
                }
            }
        }
        UndistortMap {
            width: w,
            height: h,
            src_width: w,
            taps,
        }
    }

    /// Undistort `image` (which must be the camera's size).
    pub fn apply(&self, image: &RgbImage) -> Option<RgbImage> {
        let mut out = RgbImage::new(self.width, self.height);
        self.apply_into(image, &mut out).then_some(out)
    }

    /// Undistort into an existing buffer of the right size (no allocation per frame); false
    /// when a size does not match.
    pub fn apply_into(&self, image: &RgbImage, out: &mut RgbImage) -> bool {
        if image.width() != self.src_width
            || image.height() != self.height
            || out.dimensions() != (self.width, self.height)
        {
            return false;
        }
        let src = image.as_raw();
        let stride = self.src_width as usize * 3;
        for (o, &(offset, wt)) in out.chunks_exact_mut(3).zip(&self.taps) {
            if offset == u32::MAX {
                o.fill(0);
                continue;
            }
            let base = offset as usize;
            // Two rows of two pixels: fixed-size views, one bounds check each.
            let (Some(top), Some(bottom)) =
                (src.get(base..base + 6), src.get(base + stride..base + stride + 6))
            else {
                continue;
            };
            for c in 0..3 {
                let acc = top[c] as u32 * wt[0] as u32
                    + top[c + 3] as u32 * wt[1] as u32
                    + bottom[c] as u32 * wt[2] as u32
                    + bottom[c + 3] as u32 * wt[3] as u32;
                o[c] = ((acc + 128) >> 8) as u8;
            }
        }
        true
    }
}

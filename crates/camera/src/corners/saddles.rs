//! Stage 1: saddle-point candidates, the local maxima of −det H on the blurred coarse image.

use image::GrayImage;
use nalgebra::Vector2;

use super::CornerParams;
use super::planes::{Coarse, Plane, scratch};

/// Downsample, blur, saddle response: the whole-image work, compiled a second time for CPUs
/// with AVX2 and FMA (twice the lanes) and picked at run time; results are identical.
pub(super) fn coarse_stage(img: &GrayImage, params: &CornerParams) -> (Coarse, Vec<Vector2<f64>>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has just been checked for AVX2 and FMA.
        return unsafe { coarse_stage_avx2(img, params) };
    }
    coarse_stage_portable(img, params)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(super) fn coarse_stage_avx2(img: &GrayImage, params: &CornerParams) -> (Coarse, Vec<Vector2<f64>>) {
    coarse_stage_portable(img, params)
}

#[inline(always)]
pub(super) fn coarse_stage_portable(img: &GrayImage, params: &CornerParams) -> (Coarse, Vec<Vector2<f64>>) {
    // Corners are large features: find them at half resolution (a quarter of the work), refine
    // them at full resolution on the 8-bit image itself.
    let scale = if img.width().min(img.height()) >= 480 {
        2.0
    } else {
        1.0
    };
    let coarse_plane = if scale > 1.0 {
        Plane::downsample2(img)
    } else {
        Plane::from_gray(img)
    };
    let coarse = Coarse {
        plane: coarse_plane.blur(params.sigma / scale as f32),
        scale,
    };
    let raw: Vec<Vector2<f64>> = saddles(&coarse.plane, params)
        .into_iter()
        .map(|p| (p.add_scalar(0.5)) * scale - Vector2::repeat(0.5))
        .collect();
    (coarse, raw)
}

/// Local maxima of −det H above the threshold.
#[inline(always)]
pub(super) fn saddles(s: &Plane, params: &CornerParams) -> Vec<Vector2<f64>> {
    let (w, h) = (s.w, s.h);
    let mut resp = scratch::take(w * h);
    // Row slices of one length, so the loop runs without bounds checks and vectorises.
    for y in 1..h - 1 {
        let [up, row, down] = [y - 1, y, y + 1].map(|r| &s.data[r * w..(r + 1) * w]);
        let out = &mut resp[y * w + 1..(y + 1) * w - 1];
        for (x, o) in out.iter_mut().enumerate() {
            let c = row[x + 1];
            let ixx = row[x + 2] - 2.0 * c + row[x];
            let iyy = down[x + 1] - 2.0 * c + up[x + 1];
            let ixy = (down[x + 2] - up[x + 2] - down[x] + up[x]) / 4.0;
            *o = ixy * ixy - ixx * iyy;
        }
    }
    // The largest response, compared as integers: a positive float's bits order as the float
    // does and every negative one's below them, and an integer maximum vectorises where the
    // float one (with its NaN rule) does not. The plane is finite.
    let max_bits = resp.iter().fold(0i32, |m, v| m.max(v.to_bits() as i32));
    let max = f32::from_bits(max_bits as u32);
    let thresh = max * params.min_response;
    let r = 3usize;
    let mut out = Vec::new();
    for y in r..h - r {
        for x in r..w - r {
            let v = resp[y * w + x];
            if v <= thresh {
                continue;
            }
            // Most pixels above the threshold sit on a peak's flank: the 3×3 check ends them.
            let around = [
                y * w + x - w - 1,
                y * w + x - w,
                y * w + x - w + 1,
                y * w + x - 1,
                y * w + x + 1,
                y * w + x + w - 1,
                y * w + x + w,
                y * w + x + w + 1,
            ];
            if around.iter().any(|&k| resp[k] > v) {
                continue;
            }
            let mut is_max = true;
            'win: for yy in y - r..=y + r {
                for xx in x - r..=x + r {
                    let o = resp[yy * w + xx];
                    if o > v || (o == v && (yy, xx) < (y, x)) {
                        is_max = false;
                        break 'win;
                    }
                }
            }
            if is_max {
                out.push(Vector2::new(x as f64, y as f64));
            }
        }
    }
    scratch::give(resp);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corners::fixture::view;

    #[test]
    fn every_corner_has_a_saddle_candidate_and_flat_paper_none() {
        let (img, truth) = view();
        let (_, raw) = coarse_stage(&img, &CornerParams::default());
        for (index, p) in &truth {
            let nearest = raw.iter().map(|c| (c - p).norm()).fold(f64::INFINITY, f64::min);
            assert!(
                nearest < 1.5,
                "corner {index:?}: nearest candidate {nearest:.2} px away"
            );
        }
        let flat = GrayImage::from_pixel(640, 480, image::Luma([200]));
        assert!(coarse_stage(&flat, &CornerParams::default()).1.is_empty());
    }
}

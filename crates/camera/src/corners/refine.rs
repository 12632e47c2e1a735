//! Stage 3: sub-pixel refinement by the gradient-orthogonality condition (`cornerSubPix`).

use image::GrayImage;
use nalgebra::{Matrix2, Vector2};

/// Half-width of the refinement window (px).
pub(super) const REFINE_HALF: i32 = 7;

/// Gaussian weights along one axis of the window, centred on the current estimate's
/// sub-pixel offset `o` from the window's central pixel (centring them on the rounded pixel
/// instead biases the answer by a few hundredths of a pixel).
pub(super) fn axis_weights(half: i32, o: f64, out: &mut [f64]) {
    for (k, w) in out.iter_mut().enumerate() {
        let d = k as f64 - half as f64 - o;
        *w = (-(d * d) / (half as f64 * half as f64)).exp();
    }
}

/// Sub-pixel corner: the point p with every gradient g at q in the window orthogonal to q − p,
/// solved in least squares: p = (Σ w g gᵀ)⁻¹ Σ w g gᵀ q, iterated (at most `iterations` times)
/// as the window follows p.
pub(super) fn refine(
    img: &GrayImage,
    start: Vector2<f64>,
    half: i32,
    iterations: usize,
) -> Option<Vector2<f64>> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let px = img.as_raw();
    let at = |x: usize, y: usize| px[y * w + x] as f64;
    let mut p = start;
    let n = (2 * half + 1) as usize;
    let (mut wx, mut wy) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..iterations {
        let (cx, cy) = (p.x.round() as i64, p.y.round() as i64);
        if cx - (half as i64) < 1
            || cy - (half as i64) < 1
            || cx + half as i64 >= w as i64 - 1
            || cy + half as i64 >= h as i64 - 1
        {
            return None;
        }
        axis_weights(half, p.x - cx as f64, &mut wx);
        axis_weights(half, p.y - cy as f64, &mut wy);
        let mut a = Matrix2::<f64>::zeros();
        let mut b = Vector2::<f64>::zeros();
        for dy in -half..=half {
            for dx in -half..=half {
                let (x, y) = ((cx + dx as i64) as usize, (cy + dy as i64) as usize);
                let g1 = (at(x + 1, y) - at(x - 1, y)) * 0.5;
                let g2 = (at(x, y + 1) - at(x, y - 1)) * 0.5;
                let wgt = wx[(dx + half) as usize] * wy[(dy + half) as usize];
                let (gxx, gxy, gyy) = (g1 * g1 * wgt, g1 * g2 * wgt, g2 * g2 * wgt);
                a += Matrix2::new(gxx, gxy, gxy, gyy);
                b += Vector2::new(gxx * x as f64 + gxy * y as f64, gxy * x as f64 + gyy * y as f64);
            }
        }
        let next = a.try_inverse()? * b;
        let moved = (next - p).norm();
        if moved > half as f64 {
            return None;
        }
        p = next;
        if moved < 0.005 {
            break;
        }
    }
    ((p - start).norm() <= half as f64 + 1.0).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corners::fixture::view;

    #[test]
    fn refinement_lands_on_the_true_corner_from_pixels_away() {
        let (img, truth) = view();
        let mut total = 0.0;
        for (index, p) in &truth {
            let start = p + Vector2::new(1.7, -1.2);
            let got = refine(&img, start, REFINE_HALF, 8).unwrap_or_else(|| panic!("corner {index:?} lost"));
            let off = (got - p).norm();
            assert!(off < 0.1, "corner {index:?}: {off:.3} px off");
            total += off;
        }
        // The render's 3×3 supersampling leaves a few hundredths of a pixel.
        let mean = total / truth.len() as f64;
        assert!(mean < 0.05, "mean {mean:.3} px");
    }
}

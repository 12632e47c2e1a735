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

/// How far (px) the window may follow the estimate before its gradients are computed again.
const MARGIN: i32 = 2;

/// The image's gradient over a square patch, by the 5×5 Sobel kernel (a binomial's derivative
/// across, the binomial along: the Gaussian derivative of σ ≈ 1 px in integers). The plain
/// central difference reads every pixel's aliasing straight into the edge directions (the
/// figures either way are in docs/BENCHMARKS.md).
struct Gradients {
    /// Pixel of the patch's first sample.
    x0: i64,
    y0: i64,
    /// Samples per side.
    n: usize,
    gx: Vec<f64>,
    gy: Vec<f64>,
}

impl Gradients {
    /// The gradients at every pixel within `reach` of (cx, cy); `None` if the kernel would
    /// leave the image.
    fn around(img: &GrayImage, cx: i64, cy: i64, reach: i32) -> Option<Gradients> {
        let (w, h) = (img.width() as i64, img.height() as i64);
        let reach = reach as i64;
        if cx - reach < 2 || cy - reach < 2 || cx + reach + 2 >= w || cy + reach + 2 >= h {
            return None;
        }
        let n = (2 * reach + 1) as usize;
        let rows = n + 4;
        let (x0, y0) = (cx - reach, cy - reach);
        let px = img.as_raw();
        // Along each row first (the derivative and the smoothing, each five taps), then down.
        let mut along_d = vec![0.0; rows * n];
        let mut along_s = vec![0.0; rows * n];
        for r in 0..rows {
            let start = (y0 - 2 + r as i64) as usize * w as usize + (x0 - 2) as usize;
            let line = &px[start..start + n + 4];
            for (c, t) in line.windows(5).enumerate() {
                let t: [f64; 5] = std::array::from_fn(|k| f64::from(t[k]));
                along_d[r * n + c] = 2.0 * (t[3] - t[1]) + (t[4] - t[0]);
                along_s[r * n + c] = t[0] + t[4] + 4.0 * (t[1] + t[3]) + 6.0 * t[2];
            }
        }
        let (mut gx, mut gy) = (vec![0.0; n * n], vec![0.0; n * n]);
        for r in 0..n {
            for c in 0..n {
                let d = |k: usize| along_d[(r + k) * n + c];
                let s = |k: usize| along_s[(r + k) * n + c];
                gx[r * n + c] = (d(0) + d(4) + 4.0 * (d(1) + d(3)) + 6.0 * d(2)) / 128.0;
                gy[r * n + c] = (2.0 * (s(3) - s(1)) + (s(4) - s(0))) / 128.0;
            }
        }
        Some(Gradients { x0, y0, n, gx, gy })
    }

    /// Whether the window of half-width `half` around (cx, cy) lies within the patch.
    fn covers(&self, cx: i64, cy: i64, half: i32) -> bool {
        let (lo, hi) = (half as i64, self.n as i64 - 1 - half as i64);
        (lo..=hi).contains(&(cx - self.x0)) && (lo..=hi).contains(&(cy - self.y0))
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
    let mut p = start;
    let n = (2 * half + 1) as usize;
    let (mut wx, mut wy) = (vec![0.0; n], vec![0.0; n]);
    let mut grad: Option<Gradients> = None;
    for _ in 0..iterations {
        let (cx, cy) = (p.x.round() as i64, p.y.round() as i64);
        let g = match grad.take() {
            Some(g) if g.covers(cx, cy, half) => g,
            // Near the image's edge, the window alone (recomputed as it moves).
            _ => Gradients::around(img, cx, cy, half + MARGIN)
                .or_else(|| Gradients::around(img, cx, cy, half))?,
        };
        axis_weights(half, p.x - cx as f64, &mut wx);
        axis_weights(half, p.y - cy as f64, &mut wy);
        // Sums relative to the window's centre pixel, which keeps their terms small.
        let (mut sxx, mut sxy, mut syy, mut bx, mut by) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (ox, oy) = (
            (cx - g.x0) as usize - half as usize,
            (cy - g.y0) as usize - half as usize,
        );
        for (j, &wj) in wy.iter().enumerate() {
            let row = (oy + j) * g.n + ox;
            let (gxs, gys) = (&g.gx[row..row + n], &g.gy[row..row + n]);
            let dy = j as f64 - half as f64;
            for ((&g1, &g2), (i, &wi)) in gxs.iter().zip(gys).zip(wx.iter().enumerate()) {
                let dx = i as f64 - half as f64;
                let wgt = wi * wj;
                let (gxx, gxy, gyy) = (g1 * g1 * wgt, g1 * g2 * wgt, g2 * g2 * wgt);
                sxx += gxx;
                sxy += gxy;
                syy += gyy;
                bx += gxx * dx + gxy * dy;
                by += gxy * dx + gyy * dy;
            }
        }
        let offset = Matrix2::new(sxx, sxy, sxy, syy).try_inverse()? * Vector2::new(bx, by);
        let next = Vector2::new(cx as f64, cy as f64) + offset;
        grad = Some(g);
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

//! A flat painter of test frames for the detector: a checkerboard, shaded balls with
//! anti-aliased edges, a light of any brightness and colour, sensor noise. Used by the tests and
//! benchmarks of this crate and by `vision` examples; the simulator renders the real 3-D scene.

use image::RgbImage;

/// One ball as painted: centre and radius in pixels, base colour under neutral light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaintedBall {
    /// Centre (px).
    pub center: (f64, f64),
    /// Radius (px).
    pub radius: f64,
    /// Base colour under neutral light.
    pub color: [u8; 3],
}

/// A frame to paint.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Checker square size in pixels.
    pub square_px: f64,
    /// The balls, painted in order.
    pub balls: Vec<PaintedBall>,
    /// Per-channel light gain: brightness × colour cast.
    pub light: [f64; 3],
    /// Standard deviation of the Gaussian sensor noise (8-bit levels).
    pub noise: f64,
    /// Seed of the noise.
    pub seed: u64,
}

/// Base colours of the course's balls under neutral light, exposed so that a bright light
/// (×1.6) stays below clipping, as a camera's auto-exposure would keep it.
pub const RED: [u8; 3] = [150, 28, 36];
/// The orange ball.
pub const ORANGE: [u8; 3] = [155, 78, 28];
/// The yellow ball.
pub const YELLOW: [u8; 3] = [145, 135, 26];
/// The (lime) green ball.
pub const GREEN: [u8; 3] = [62, 135, 48];

impl Scene {
    /// An empty board of `width` × `height`, neutral light, a little noise.
    pub fn new(width: u32, height: u32) -> Scene {
        Scene {
            width,
            height,
            square_px: 40.0,
            balls: Vec::new(),
            light: [1.0; 3],
            noise: 2.0,
            seed: 1,
        }
    }

    /// The frame: board, balls with shading, light and noise.
    pub fn paint(&self) -> RgbImage {
        let mut rng = self.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        let mut gauss = move || {
            // Box–Muller on a xorshift stream: enough for sensor noise.
            let mut uniform = || {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                ((rng >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            };
            let (u1, u2) = (uniform(), uniform());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let light_dir = {
            let l = [-0.4f64, -0.5, 0.77];
            let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
            l.map(|v| v / n)
        };
        RgbImage::from_fn(self.width, self.height, |x, y| {
            let (cx, cy) = (x as f64 + 0.5, y as f64 + 0.5);
            let checker =
                ((cx / self.square_px).floor() as i64 + (cy / self.square_px).floor() as i64) % 2 == 0;
            let board = if checker {
                [176.0, 176.0, 176.0]
            } else {
                [34.0, 34.0, 34.0]
            };
            let mut rgb = board;
            // 4×4 supersampling of ball coverage, with Lambertian shading per sample.
            for b in &self.balls {
                let (dx, dy) = (cx - 0.5 - b.center.0, cy - 0.5 - b.center.1);
                if dx.abs() > b.radius + 1.0 || dy.abs() > b.radius + 1.0 {
                    continue;
                }
                let (mut cover, mut shade) = (0.0, 0.0);
                for sy in 0..4 {
                    for sx in 0..4 {
                        let (px, py) = (dx + (sx as f64 - 1.5) / 4.0, dy + (sy as f64 - 1.5) / 4.0);
                        let d2 = px * px + py * py;
                        if d2 <= b.radius * b.radius {
                            let nz = (b.radius * b.radius - d2).sqrt();
                            let ndotl =
                                (px * light_dir[0] + py * light_dir[1] + nz * light_dir[2]) / b.radius;
                            cover += 1.0 / 16.0;
                            shade += (0.62 + 0.38 * ndotl.max(0.0)) / 16.0;
                        }
                    }
                }
                if cover > 0.0 {
                    let k = shade / cover;
                    for c in 0..3 {
                        rgb[c] = rgb[c] * (1.0 - cover) + b.color[c] as f64 * k * cover;
                    }
                }
            }
            image::Rgb(std::array::from_fn(|c| {
                (rgb[c] * self.light[c] + self.noise * gauss())
                    .round()
                    .clamp(0.0, 255.0) as u8
            }))
        })
    }
}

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
    /// How the balls look beyond flat shading (all off by default).
    pub appearance: BallAppearance,
    /// Seed of the noise.
    pub seed: u64,
}

/// What makes a painted ball look like one in a real webcam frame, measured on the course's
/// frames: a near-white specular spot, a darker limb whose hue drifts, a cast shadow on the
/// board, a matte texture. [`BallAppearance::flat`] is none of it; [`BallAppearance::real`] all of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallAppearance {
    /// Share of the light that reaches every point (1 − the limb's darkening); 0.62 is flat.
    pub ambient: f64,
    /// Strength of the specular spot (0 for none; 1 clips it to white).
    pub specular: f64,
    /// The spot's radius as a share of the ball's.
    pub specular_size: f64,
    /// Hue drift from the lit centre to the limb (degrees, + towards yellow).
    pub limb_hue_deg: f64,
    /// How much the cast shadow darkens the board (0 for none).
    pub shadow: f64,
    /// Matte texture: standard deviation of the albedo's per-pixel variation (share of it).
    pub texture: f64,
}

impl BallAppearance {
    /// Flat Lambertian balls, no shadow: the painter as it always was.
    pub const fn flat() -> BallAppearance {
        BallAppearance {
            ambient: 0.62,
            specular: 0.0,
            specular_size: 0.0,
            limb_hue_deg: 0.0,
            shadow: 0.0,
            texture: 0.0,
        }
    }

    /// Balls as a webcam sees them under a desk lamp.
    pub const fn real() -> BallAppearance {
        BallAppearance {
            ambient: 0.35,
            specular: 1.0,
            specular_size: 0.18,
            limb_hue_deg: 8.0,
            shadow: 0.45,
            texture: 0.05,
        }
    }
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
            appearance: BallAppearance::flat(),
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
            for b in &self.balls {
                rgb = self.shadow_on(rgb, b, light_dir, cx - 0.5, cy - 0.5);
            }
            // 4×4 supersampling of ball coverage, shaded per sample.
            for b in &self.balls {
                let (dx, dy) = (cx - 0.5 - b.center.0, cy - 0.5 - b.center.1);
                if dx.abs() > b.radius + 1.0 || dy.abs() > b.radius + 1.0 {
                    continue;
                }
                let (mut cover, mut sum) = (0.0, [0.0; 3]);
                for sy in 0..4 {
                    for sx in 0..4 {
                        let (px, py) = (dx + (sx as f64 - 1.5) / 4.0, dy + (sy as f64 - 1.5) / 4.0);
                        if px * px + py * py <= b.radius * b.radius {
                            cover += 1.0 / 16.0;
                            let c = self.shade(b, px, py, light_dir);
                            for k in 0..3 {
                                sum[k] += c[k] / 16.0;
                            }
                        }
                    }
                }
                if cover > 0.0 {
                    let grain = 1.0 + self.appearance.texture * texture(x, y, self.seed);
                    for c in 0..3 {
                        rgb[c] = rgb[c] * (1.0 - cover) + sum[c] * grain;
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

    /// A ball's colour at offset (px, py) from its centre: Lambertian shading over `ambient`,
    /// the hue drifting towards the limb, and the specular spot where the surface mirrors the
    /// light towards a camera straight above.
    fn shade(&self, b: &PaintedBall, px: f64, py: f64, l: [f64; 3]) -> [f64; 3] {
        let r = b.radius;
        let nz = (r * r - px * px - py * py).max(0.0).sqrt();
        let n = [px / r, py / r, nz / r];
        let ndotl = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
        let look = &self.appearance;
        let k = look.ambient + (1.0 - look.ambient) * ndotl;
        let base = rotate_hue(b.color, look.limb_hue_deg * (1.0 - n[2]));
        let mut c = base.map(|v| v * k);
        if look.specular > 0.0 {
            // Half vector of the light and the view (0, 0, 1): the spot's centre.
            let h = [l[0], l[1], l[2] + 1.0];
            let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
            let cos = (n[0] * h[0] + n[1] * h[1] + n[2] * h[2]) / hn;
            let size = look.specular_size.max(1e-3);
            let spot = (-(1.0 - cos) / (size * size * 0.5)).exp() * look.specular;
            c = c.map(|v| v + (255.0 - v) * spot.min(1.0));
        }
        c
    }

    /// The board under ball `b`'s cast shadow: a soft disc on the table pushed away from the
    /// light, touching the ball.
    fn shadow_on(&self, rgb: [f64; 3], b: &PaintedBall, l: [f64; 3], x: f64, y: f64) -> [f64; 3] {
        if self.appearance.shadow <= 0.0 {
            return rgb;
        }
        let reach = b.radius * 0.9;
        let len = (l[0] * l[0] + l[1] * l[1]).sqrt().max(1e-9);
        let (sx, sy) = (b.center.0 - l[0] / len * reach, b.center.1 - l[1] / len * reach);
        let d = (x - sx).hypot(y - sy) / (b.radius * 1.05);
        let dark = self.appearance.shadow * (1.0 - ((d - 0.8) / 0.4).clamp(0.0, 1.0));
        rgb.map(|v| v * (1.0 - dark))
    }
}

/// `rgb` with its hue turned by `deg` (towards yellow for a red), saturation and value kept.
///
/// ```
/// let [r, g, b] = hephaestus_vision::synthetic::rotate_hue([200, 100, 40], -10.0);
/// let (h, _, _) = hephaestus_vision::rgb_to_hsv([r, g, b].map(|v| v.round() as u8));
/// assert!((h - 12.5).abs() < 0.5, "{h}");
/// ```
pub fn rotate_hue(rgb: [u8; 3], deg: f64) -> [f64; 3] {
    let [r, g, b] = rgb.map(|v| v as f64);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let c = max - min;
    if c <= 0.0 || deg == 0.0 {
        return [r, g, b];
    }
    let (h, _, _) = crate::rgb_to_hsv(rgb);
    let h = (h + deg).rem_euclid(360.0) / 60.0;
    let x = c * (1.0 - (h % 2.0 - 1.0).abs());
    let (r1, g1, b1) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    [r1 + min, g1 + min, b1 + min]
}

/// A matte surface's grain at pixel (x, y): zero-mean, unit-variance-ish, fixed per seed.
fn texture(x: u32, y: u32, seed: u64) -> f64 {
    let mut h = (x as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (y as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
        ^ seed;
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    // Uniform in [−√3, √3): unit variance.
    ((h >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 3f64.sqrt()
}

/// Clutter a real workspace frame holds beside the balls, painted over `img`: a hand reaching in
/// (skin, a ball colour's hue at lower saturation, textured so it frays into many regions), a
/// yellow bottle with a highlight, green cables crossing the board, and a red bin. Several
/// hundred candidate regions, none a ball; `balls` are left uncovered (with a few pixels'
/// margin). Sizes scale with the frame's height.
pub fn paint_clutter(img: &mut RgbImage, balls: &[PaintedBall], seed: u64) {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let k = h / 600.0;
    let clear = |x: f64, y: f64| {
        balls
            .iter()
            .all(|b| (x - b.center.0).hypot(y - b.center.1) > b.radius + 4.0 * k)
    };
    let put = |img: &mut RgbImage, x: f64, y: f64, rgb: [f64; 3]| {
        if x >= 0.0 && y >= 0.0 && x < w && y < h && clear(x, y) {
            img.put_pixel(
                x as u32,
                y as u32,
                image::Rgb(rgb.map(|v| v.clamp(0.0, 255.0) as u8)),
            );
        }
    };
    // The hand: a palm and four fingers from the right edge, skin with a coarse texture.
    let hand = |x: f64, y: f64| {
        let palm = ((x - 0.86 * w) / (90.0 * k)).powi(2) + ((y - 0.45 * h) / (70.0 * k)).powi(2) <= 1.0;
        let finger = (0..4).any(|f| {
            let fy = 0.45 * h + (f as f64 - 1.5) * 32.0 * k;
            (y - fy).abs() < 12.0 * k && x > 0.86 * w - 190.0 * k && x < 0.86 * w
        });
        palm || finger
    };
    for y in 0..img.height() {
        for x in 0..img.width() {
            let (fx, fy) = (x as f64, y as f64);
            if hand(fx, fy) {
                let grain = texture(x / 3, y / 3, seed);
                let s = 0.4 + 0.08 * grain;
                let v = 200.0 + 12.0 * texture(x, y, seed ^ 1);
                put(img, fx, fy, [v, v * (1.0 - s * 0.55), v * (1.0 - s)]);
            }
        }
    }
    // The bottle: an upright yellow rectangle with a rounded shoulder and a white highlight.
    let (bx, by, bw, bh) = (0.1 * w, 0.15 * h, 60.0 * k, 200.0 * k);
    for y in (by - 30.0 * k) as i64..(by + bh) as i64 {
        for x in bx as i64..(bx + bw) as i64 {
            let (fx, fy) = (x as f64, y as f64);
            let shoulder = fy < by && (fx - bx - bw / 2.0).hypot((fy - by) * 2.0) > bw / 2.0;
            if shoulder {
                continue;
            }
            let highlight = (fx - bx - 0.3 * bw).abs() < 5.0 * k;
            let rgb = if highlight {
                [245.0, 240.0, 210.0]
            } else {
                [200.0, 175.0, 40.0]
            };
            put(img, fx, fy, rgb);
        }
    }
    // Cables: green curves across the board, their insulation broken into glints and shadows.
    for c in 0..6 {
        let (y0, amp, phase) = (h * (0.2 + 0.12 * c as f64), 40.0 * k, c as f64 * 1.3);
        let mut t = 0.0;
        while t < w {
            let y = y0 + amp * (t / (90.0 * k) + phase).sin();
            let lit = texture((t / (6.0 * k)) as u32, c, seed) > -0.6;
            for d in -3..=3 {
                if lit {
                    put(img, t, y + d as f64 * k.max(1.0), [40.0, 150.0, 60.0]);
                }
            }
            t += 0.5;
        }
    }
    // A red bin on the table beside the board.
    for y in (0.7 * h) as u32..(0.7 * h + 140.0 * k) as u32 {
        for x in (0.4 * w) as u32..(0.4 * w + 140.0 * k) as u32 {
            put(img, x as f64, y as f64, [170.0, 38.0, 32.0]);
        }
    }
}

//! The sensor's part of a frame: defocus, the light's gain, noise, 8 bits and MJPEG.

use image::RgbImage;
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

use crate::light::Lighting;

/// Standard normal samples, drawn once: sensor noise needs many and no exactness.
pub(crate) fn normal_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut rng = SmallRng::seed_from_u64(0x5eed);
        (0..65536)
            .map(|_| {
                let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-12), rng.random());
                ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
            })
            .collect()
    })
}

pub(crate) fn blur3(c: &[[f32; 3]], w: usize, h: usize) -> Vec<[f32; 3]> {
    let mut out = c.to_vec();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let k = y * w + x;
            let mut acc = [0.0f32; 3];
            for (dk, wt) in [(k - w, 1.0), (k - 1, 1.0), (k, 4.0), (k + 1, 1.0), (k + w, 1.0)] {
                for ch in 0..3 {
                    acc[ch] += c[dk][ch] * wt;
                }
            }
            out[k] = acc.map(|a| a / 8.0);
        }
    }
    out
}

/// `img` as a webcam's MJPEG stream delivers it: compressed at `quality` and decoded again.
pub(crate) fn jpeg(img: RgbImage, quality: u8) -> RgbImage {
    let mut bytes = Vec::new();
    let encoded = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality).encode_image(&img);
    match encoded.ok().and_then(|()| image::load_from_memory(&bytes).ok()) {
        Some(decoded) => decoded.to_rgb8(),
        // Encoding into memory cannot fail for an RGB image; keep the raw frame if it ever does.
        None => img,
    }
}

/// The sensor's part: the scene's radiance `color` (`w` × `h`) through the lens's defocus, the
/// light's gain, noise (`seed`), 8 bits and, when the look says so, JPEG.
pub(crate) fn expose(color: &[[f32; 3]], w: usize, h: usize, lighting: &Lighting, seed: u64) -> RgbImage {
    let look = &lighting.appearance;
    let mut blurred = blur3(color, w, h);
    for _ in 1..look.blur {
        blurred = blur3(&blurred, w, h);
    }
    let noise = lighting.noise as f32;
    let normals = normal_table();
    let mut state = (seed as u32).wrapping_mul(2_654_435_761) | 1;
    let gain = lighting.tint.map(|t| (t * lighting.intensity) as f32 * 255.0);
    let mut img = RgbImage::new(w as u32, h as u32);
    for (k, px) in img.pixels_mut().enumerate() {
        px.0 = std::array::from_fn(|c| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let n = normals[(state & 0xffff) as usize];
            (blurred[k][c] * gain[c] + noise * n + 0.5).clamp(0.0, 255.0) as u8
        });
    }
    match look.jpeg_quality {
        Some(quality) => jpeg(img, quality),
        None => img,
    }
}

//! Calibration reports as PNG: the per-view error histogram (the paper's Fig. 8) and a view's
//! detected and reprojected corners (Fig. 9). Plain bitmaps drawn directly: two charts do not
//! justify a plotting stack in the geometry crate (the `viz` crate's plots take over there).

use image::{Rgb, RgbImage};
use nalgebra::Vector2;

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, c: Rgb<u8>) {
    for (k, ch) in s.chars().enumerate() {
        let glyph = font8x8::legacy::BASIC_LEGACY[(ch as usize).min(127)];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    put(img, x + k as i64 * 8 + col, y + row as i64, c);
                }
            }
        }
    }
}

/// Bar per view (its RMS error), used views blue, rejected red, with the mean as a line.
pub fn error_histogram(errors: &[(String, f64, bool)]) -> RgbImage {
    let (w, h) = (900u32, 420u32);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let (left, bottom, top) = (60i64, h as i64 - 50, 40i64);
    let max = errors.iter().map(|e| e.1).fold(0.0f64, f64::max).max(1e-6) * 1.1;
    let n = errors.len().max(1) as i64;
    let bar = ((w as i64 - left - 20) / n).max(2);
    let black = Rgb([0, 0, 0]);
    for x in left..w as i64 - 10 {
        put(&mut img, x, bottom, black);
    }
    for y in top..=bottom {
        put(&mut img, left, y, black);
    }
    for k in 0..=4 {
        let v = max * k as f64 / 4.0;
        let y = bottom - ((bottom - top) as f64 * k as f64 / 4.0) as i64;
        text(&mut img, 4, y - 4, &format!("{v:.2}"), black);
        for x in left - 4..left {
            put(&mut img, x, y, black);
        }
    }
    for (k, (_, e, used)) in errors.iter().enumerate() {
        let x0 = left + 2 + k as i64 * bar;
        let height = ((bottom - top) as f64 * e / max) as i64;
        let c = if *used {
            Rgb([60, 110, 200])
        } else {
            Rgb([210, 60, 60])
        };
        for x in x0..x0 + (bar - 2).max(1) {
            for y in bottom - height..bottom {
                put(&mut img, x, y, c);
            }
        }
    }
    let used: Vec<f64> = errors.iter().filter(|e| e.2).map(|e| e.1).collect();
    if !used.is_empty() {
        let mean = used.iter().sum::<f64>() / used.len() as f64;
        let y = bottom - ((bottom - top) as f64 * mean / max) as i64;
        for x in (left..w as i64 - 10).step_by(2) {
            put(&mut img, x, y, Rgb([0, 150, 0]));
        }
        text(
            &mut img,
            w as i64 - 260,
            y - 12,
            &format!("mean of used views {mean:.3} px"),
            Rgb([0, 120, 0]),
        );
    }
    text(
        &mut img,
        left,
        12,
        "reprojection error per view (px); red = rejected",
        black,
    );
    text(&mut img, left, bottom + 20, "views", black);
    img
}

/// `image` with detected corners (green +) and their reprojection (red ×), origin circled.
pub fn reprojection(image: &RgbImage, detected: &[Vector2<f64>], reprojected: &[Vector2<f64>]) -> RgbImage {
    let mut img = image.clone();
    for p in detected {
        for d in -5..=5 {
            put(
                &mut img,
                p.x.round() as i64 + d,
                p.y.round() as i64,
                Rgb([0, 220, 0]),
            );
            put(
                &mut img,
                p.x.round() as i64,
                p.y.round() as i64 + d,
                Rgb([0, 220, 0]),
            );
        }
    }
    for p in reprojected {
        for d in -4..=4 {
            put(
                &mut img,
                p.x.round() as i64 + d,
                p.y.round() as i64 + d,
                Rgb([255, 0, 0]),
            );
            put(
                &mut img,
                p.x.round() as i64 + d,
                p.y.round() as i64 - d,
                Rgb([255, 0, 0]),
            );
        }
    }
    if let Some(o) = detected.first() {
        for k in 0..64 {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            put(
                &mut img,
                (o.x + 9.0 * a.cos()).round() as i64,
                (o.y + 9.0 * a.sin()).round() as i64,
                Rgb([255, 200, 0]),
            );
        }
    }
    img
}

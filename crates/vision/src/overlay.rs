//! The detection overlay (the paper's Fig. 11): each ball's box and centre in its colour with
//! its name, each rejected region's box in gray with the reason.

use image::{Rgb, RgbImage};

use crate::config::VisionConfig;
use crate::detect::Detections;

/// A copy of `image` with `detections` drawn on it.
pub fn draw_overlay(image: &RgbImage, detections: &Detections, config: &VisionConfig) -> RgbImage {
    let mut out = image.clone();
    for r in &detections.rejected {
        let gray = Rgb([160, 160, 160]);
        draw_box(&mut out, r.bbox, gray, 1);
        let label = format!("x {}", r.why_short());
        draw_text(
            &mut out,
            r.bbox[0] as i64,
            r.bbox[1] as i64 + r.bbox[3] as i64 + 2,
            &label,
            gray,
        );
    }
    for b in &detections.balls {
        let color = config
            .classes
            .get(b.class)
            .map_or(Rgb([255, 255, 255]), |c| display_color(c.hue_deg));
        draw_box(&mut out, b.bbox, color, 2);
        let (u, v) = (b.pixel[0].round() as i64, b.pixel[1].round() as i64);
        for d in -5..=5 {
            put(&mut out, u + d, v, color);
            put(&mut out, u, v + d, color);
        }
        draw_text(&mut out, b.bbox[0] as i64, b.bbox[1] as i64 - 10, &b.color, color);
    }
    out
}

impl crate::detect::Rejected {
    /// A few words for a label.
    fn why_short(&self) -> &'static str {
        use crate::detect::RejectReason::*;
        match self.why {
            OutsideRoi => "outside roi",
            TooSmall { .. } => "too small",
            TooLarge { .. } => "too large",
            Elongated { .. } => "elongated",
            NotCircular { .. } => "not round",
            Sparse { .. } => "sparse",
        }
    }
}

/// A saturated colour at the middle of a class's hue band.
fn display_color([h0, h1]: [f64; 2]) -> Rgb<u8> {
    let span = (h1 - h0).rem_euclid(360.0);
    let h = (h0 + span / 2.0).rem_euclid(360.0) / 60.0;
    let x = 1.0 - ((h % 2.0) - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    Rgb([(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8])
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn draw_box(img: &mut RgbImage, [x, y, w, h]: [u32; 4], c: Rgb<u8>, thickness: i64) {
    let (x0, y0, x1, y1) = (x as i64, y as i64, (x + w) as i64 - 1, (y + h) as i64 - 1);
    for t in 0..thickness {
        for xx in x0 - t..=x1 + t {
            put(img, xx, y0 - t, c);
            put(img, xx, y1 + t, c);
        }
        for yy in y0 - t..=y1 + t {
            put(img, x0 - t, yy, c);
            put(img, x1 + t, yy, c);
        }
    }
}

/// ASCII text in the public-domain 8×8 font, with a dark shadow so it reads on any board.
fn draw_text(img: &mut RgbImage, x: i64, y: i64, text: &str, c: Rgb<u8>) {
    for (i, ch) in text.chars().enumerate() {
        let glyph = font8x8::legacy::BASIC_LEGACY[(ch as usize).min(127)];
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    let (px, py) = (x + i as i64 * 8 + col, y + row as i64);
                    put(img, px + 1, py + 1, Rgb([0, 0, 0]));
                    put(img, px, py, c);
                }
            }
        }
    }
}

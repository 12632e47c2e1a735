//! The detection overlay (the paper's Fig. 11): each ball's box and centre in its colour with
//! its name, each rejected region's box in gray with the reason. Drawn with imageproc, text in
//! the bundled font.

use ab_glyph::PxScale;
use hephaestus_vision::{Detections, RejectReason, Rejected};
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_hollow_rect_mut, draw_line_segment_mut, draw_text_mut, text_size};
use imageproc::rect::Rect;

use crate::{PlotError, font};

/// Label height (px).
const TEXT_PX: f32 = 13.0;
const REJECTED: Rgb<u8> = Rgb([160, 160, 160]);
const SHADOW: Rgb<u8> = Rgb([0, 0, 0]);

/// A copy of `image` with `detections` drawn on it.
pub fn detection_overlay(image: &RgbImage, detections: &Detections) -> Result<RgbImage, PlotError> {
    let font = font::face()?;
    let mut out = image.clone();
    let mut placed: Vec<Rect> = Vec::new();
    // A label with a dark shadow, so it reads on both shades of the board; moved off any label
    // already drawn (up or down a line at a time) so that none covers another.
    let mut label = |img: &mut RgbImage, x: i32, y: i32, text: &str, color: Rgb<u8>| {
        let (w, h) = text_size(PxScale::from(TEXT_PX), &font, text);
        let line = TEXT_PX as i32 + 2;
        let at = [0, 1, -1, 2, -2, 3, -3]
            .into_iter()
            .map(|k| Rect::at(x, y + k * line).of_size(w.max(1) + 1, h.max(1) + 1))
            .find(|r| placed.iter().all(|p| p.intersect(*r).is_none()))
            .unwrap_or_else(|| Rect::at(x, y).of_size(w.max(1) + 1, h.max(1) + 1));
        placed.push(at);
        draw_text_mut(
            img,
            SHADOW,
            at.left() + 1,
            at.top() + 1,
            PxScale::from(TEXT_PX),
            &font,
            text,
        );
        draw_text_mut(
            img,
            color,
            at.left(),
            at.top(),
            PxScale::from(TEXT_PX),
            &font,
            text,
        );
    };
    // The balls' names first: they keep their place above their box.
    for b in &detections.balls {
        let color = Rgb(b.color.display_rgb());
        outline(&mut out, b.bbox, color, 2);
        let (u, v) = (b.pixel[0] as f32, b.pixel[1] as f32);
        draw_line_segment_mut(&mut out, (u - 5.0, v), (u + 5.0, v), color);
        draw_line_segment_mut(&mut out, (u, v - 5.0), (u, v + 5.0), color);
        let above = b.bbox[1] as i32 - TEXT_PX as i32 - 1;
        label(&mut out, b.bbox[0] as i32, above, b.color.as_str(), color);
    }
    for r in &detections.rejected {
        outline(&mut out, r.bbox, REJECTED, 1);
        let below = (r.bbox[1] + r.bbox[3]) as i32 + 2;
        label(
            &mut out,
            r.bbox[0] as i32,
            below,
            &format!("x {}", short_reason(r)),
            REJECTED,
        );
    }
    Ok(out)
}

/// A box `thickness` pixels wide, growing outwards.
fn outline(img: &mut RgbImage, [x, y, w, h]: [u32; 4], color: Rgb<u8>, thickness: u32) {
    for t in 0..thickness {
        let rect =
            Rect::at(x as i32 - t as i32, y as i32 - t as i32).of_size(w.max(1) + 2 * t, h.max(1) + 2 * t);
        draw_hollow_rect_mut(img, rect, color);
    }
}

/// A few words for a label.
fn short_reason(r: &Rejected) -> &'static str {
    match r.why {
        RejectReason::OutsideRoi => "outside roi",
        RejectReason::TooSmall { .. } => "too small",
        RejectReason::TooThin { .. } => "too thin",
        RejectReason::TooLarge { .. } => "too large",
        RejectReason::Elongated { .. } => "elongated",
        RejectReason::NotCircular { .. } => "not round",
        RejectReason::Sparse { .. } => "sparse",
        RejectReason::AmbiguousColor { .. } => "which colour?",
        RejectReason::Clipped { .. } => "over-exposed",
        RejectReason::NotATarget { .. } => "not a target",
        RejectReason::WrongSize { .. } => "wrong size",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hephaestus_vision::synthetic::{ORANGE, PaintedBall, Scene};
    use hephaestus_vision::{Detector, VisionConfig};

    #[test]
    fn boxes_and_names_are_drawn_in_the_balls_colour() {
        let mut scene = Scene::new(320, 240);
        scene.balls = vec![PaintedBall {
            center: (160.0, 130.0),
            radius: 18.0,
            color: ORANGE,
        }];
        let img = scene.paint();
        let found = Detector::new(VisionConfig::default()).unwrap().detect(&img);
        assert_eq!(found.balls.len(), 1);
        let drawn = detection_overlay(&img, &found).unwrap();
        let b = &found.balls[0];
        let orange = Rgb(b.color.display_rgb());
        let [x, y, w, h] = b.bbox;
        // The box's left edge and the centre cross.
        assert!((y..y + h).all(|yy| drawn.get_pixel(x, yy) == &orange));
        let cross_row = [b.pixel[1].floor(), b.pixel[1].round()].map(|v| v as u32);
        assert!(
            cross_row
                .iter()
                .any(|&v| drawn.get_pixel(b.pixel[0].round() as u32 + 3, v) == &orange),
            "no cross at {:?}",
            b.pixel
        );
        // The label above the box: text drawn there (antialiased), much of it near the colour.
        let band: Vec<(u32, u32)> = (x..x + w + 40)
            .flat_map(|xx| (y.saturating_sub(15)..y).map(move |yy| (xx, yy)))
            .collect();
        let changed = band
            .iter()
            .filter(|&&(xx, yy)| drawn.get_pixel(xx, yy) != img.get_pixel(xx, yy))
            .count();
        let near = |p: &Rgb<u8>| p.0.iter().zip(orange.0).all(|(a, b)| a.abs_diff(b) < 50);
        let coloured = band
            .iter()
            .filter(|&&(xx, yy)| near(drawn.get_pixel(xx, yy)))
            .count();
        assert!(
            changed > 40 && coloured > 10,
            "{changed} pixels changed, {coloured} near the colour"
        );
        // Outside the drawing the image is untouched.
        assert_eq!(drawn.get_pixel(5, 235), img.get_pixel(5, 235));
    }
}

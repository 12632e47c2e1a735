//! The detection overlay (the paper's Fig. 11): each ball boldly, its box, centre and name in its
//! colour; the rejected regions a person could take for a ball faintly, in gray with the reason
//! (or every one, when asked); no label over another. Drawn with imageproc, text in the bundled
//! font.

use ab_glyph::PxScale;
use hephaestus_vision::{BallFilter, Detections, RejectReason, Rejected, VisionConfig};
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_line_segment_mut, draw_text_mut, text_size};
use imageproc::rect::Rect;

use crate::{PlotError, font};

/// Label heights (px): a ball's, a rejected region's.
const BALL_TEXT_PX: f32 = 15.0;
const REJECTED_TEXT_PX: f32 = 12.0;
const REJECTED: Rgb<u8> = Rgb([175, 175, 175]);
const SHADOW: Rgb<u8> = Rgb([0, 0, 0]);
/// How much of a rejected region's box colour covers the frame (the rest shows through).
const FAINT: f32 = 0.45;
/// A ball's box is this thick (px).
const BOLD_PX: u32 = 3;

/// Which rejected regions an overlay draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShownRejections {
    /// Those a person could take for a ball: at least half the smallest ball's area.
    #[default]
    BallLike,
    /// Every one.
    All,
}

impl ShownRejections {
    /// Each, in the order a command line lists them.
    pub const ALL: [ShownRejections; 2] = [ShownRejections::BallLike, ShownRejections::All];

    /// Its name on a command line.
    pub fn name(self) -> &'static str {
        match self {
            ShownRejections::BallLike => "ball-like",
            ShownRejections::All => "all",
        }
    }
}

/// How an overlay is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Overlay {
    /// Which rejected regions are drawn.
    pub rejected: ShownRejections,
    /// The smallest ball's area (px²) at this frame's size, as the detector's filter gives it:
    /// without one, the smallest ball found (whole), or the default filter's.
    pub smallest_ball_px: Option<f64>,
}

impl Overlay {
    /// The smallest ball's area the ball filter `filter` allows at `width` pixels wide.
    pub fn with_filter(rejected: ShownRejections, filter: &BallFilter, width: u32) -> Overlay {
        let r = filter.at_width(width).radius_px[0];
        Overlay {
            rejected,
            smallest_ball_px: Some(std::f64::consts::PI * r * r),
        }
    }
}

/// A copy of `image` with `detections` drawn on it, the rejected regions a person could take for
/// a ball among them ([`Overlay::default`]).
pub fn detection_overlay(image: &RgbImage, detections: &Detections) -> Result<RgbImage, PlotError> {
    detection_overlay_with(image, detections, &Overlay::default())
}

/// [`detection_overlay`] drawn as `how` says.
pub fn detection_overlay_with(
    image: &RgbImage,
    detections: &Detections,
    how: &Overlay,
) -> Result<RgbImage, PlotError> {
    Ok(draw(image, detections, how)?.0)
}

/// The overlay and the places of its labels.
fn draw(
    image: &RgbImage,
    detections: &Detections,
    how: &Overlay,
) -> Result<(RgbImage, Vec<Rect>), PlotError> {
    let font = font::face()?;
    let mut out = image.clone();
    let mut placed: Vec<Rect> = Vec::new();
    // A label at a free place near (x, y): up or down a line at a time, then beside; left out
    // when every place near is taken (labels never cover one another).
    let mut label =
        |img: &mut RgbImage, x: i32, y: i32, text: &str, color: Rgb<u8>, px: f32, shadow: bool| {
            let scale = PxScale::from(px);
            let (w, h) = text_size(scale, &font, text);
            let (w, h) = (w.max(1) + 1, h.max(1) + 1);
            let line = px as i32 + 2;
            let beside = [0, -(w as i32) - 4, w as i32 + 4];
            let Some(at) = beside
                .iter()
                .flat_map(|&dx| [0, 1, -1, 2, -2, 3, -3, 4, -4].map(|k| (dx, k)))
                .map(|(dx, k)| Rect::at(x + dx, y + k * line).of_size(w, h))
                .find(|r| placed.iter().all(|p| p.intersect(*r).is_none()))
            else {
                return;
            };
            placed.push(at);
            if shadow {
                draw_text_mut(img, SHADOW, at.left() + 1, at.top() + 1, scale, &font, text);
            }
            draw_text_mut(img, color, at.left(), at.top(), scale, &font, text);
        };
    let least = least_area(detections, how) / 2.0;
    let shown: Vec<&Rejected> = detections
        .rejected
        .iter()
        .filter(|r| how.rejected == ShownRejections::All || r.area_px >= least)
        .collect();
    // The faint boxes under the balls' bold ones; the balls' names placed first, so that they
    // keep their place above their box.
    for r in &shown {
        outline(&mut out, r.bbox, REJECTED, 1, FAINT);
    }
    for b in &detections.balls {
        let color = Rgb(b.color.display_rgb());
        outline(&mut out, b.bbox, color, BOLD_PX, 1.0);
        let (u, v) = (b.pixel[0] as f32, b.pixel[1] as f32);
        for d in [-1.0, 0.0, 1.0] {
            draw_line_segment_mut(&mut out, (u - 7.0, v + d), (u + 7.0, v + d), color);
            draw_line_segment_mut(&mut out, (u + d, v - 7.0), (u + d, v + 7.0), color);
        }
        let above = b.bbox[1] as i32 - BALL_TEXT_PX as i32 - BOLD_PX as i32 - 1;
        label(
            &mut out,
            b.bbox[0] as i32,
            above,
            b.color.as_str(),
            color,
            BALL_TEXT_PX,
            true,
        );
    }
    for r in &shown {
        let below = (r.bbox[1] + r.bbox[3]) as i32 + 2;
        let text = format!("x {}", short_reason(r));
        label(
            &mut out,
            r.bbox[0] as i32,
            below,
            &text,
            REJECTED,
            REJECTED_TEXT_PX,
            false,
        );
    }
    Ok((out, placed))
}

/// The smallest ball's area (px²): given, else the smallest whole ball found, else the default
/// filter's at the frame's width.
fn least_area(detections: &Detections, how: &Overlay) -> f64 {
    how.smallest_ball_px.unwrap_or_else(|| {
        let found = detections
            .balls
            .iter()
            .filter(|b| !b.partial)
            .map(|b| b.area_px)
            .fold(f64::INFINITY, f64::min);
        if found.is_finite() {
            found
        } else {
            let r = VisionConfig::default()
                .filter
                .at_width(detections.width)
                .radius_px[0];
            std::f64::consts::PI * r * r
        }
    })
}

/// A box `thickness` pixels wide, growing outwards, its colour over the frame at `alpha`.
fn outline(img: &mut RgbImage, [x, y, w, h]: [u32; 4], color: Rgb<u8>, thickness: u32, alpha: f32) {
    let (width, height) = img.dimensions();
    let mut put = |px: i64, py: i64| {
        if (0..i64::from(width)).contains(&px) && (0..i64::from(height)).contains(&py) {
            let p = img.get_pixel_mut(px as u32, py as u32);
            for c in 0..3 {
                let mixed = f32::from(p[c]) * (1.0 - alpha) + f32::from(color[c]) * alpha;
                p[c] = mixed.round() as u8;
            }
        }
    };
    for t in 0..i64::from(thickness) {
        let (x0, y0) = (i64::from(x) - t, i64::from(y) - t);
        let (x1, y1) = (
            i64::from(x) + i64::from(w.max(1)) - 1 + t,
            i64::from(y) + i64::from(h.max(1)) - 1 + t,
        );
        for px in x0..=x1 {
            put(px, y0);
            if y1 != y0 {
                put(px, y1);
            }
        }
        for py in y0 + 1..y1 {
            put(x0, py);
            if x1 != x0 {
                put(x1, py);
            }
        }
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
    use hephaestus_vision::Detector;
    use hephaestus_vision::synthetic::{ORANGE, PaintedBall, Scene};

    /// A 320 × 240 board with one orange ball, and what the detector finds in it.
    fn one_ball() -> (RgbImage, Detections) {
        let mut scene = Scene::new(320, 240);
        scene.balls = vec![PaintedBall {
            center: (160.0, 130.0),
            radius: 18.0,
            color: ORANGE,
        }];
        let img = scene.paint();
        let found = Detector::new(VisionConfig::default()).unwrap().detect(&img);
        (img, found)
    }

    #[test]
    fn boxes_and_names_are_drawn_in_the_balls_colour() {
        let (img, found) = one_ball();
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

    /// A frame with one ball, and regions rejected around it: small specks, and ball-sized ones
    /// stacked where their labels would fall on one another.
    fn cluttered() -> (RgbImage, Detections) {
        let (img, mut found) = one_ball();
        found.rejected.clear();
        let region = |x: u32, y: u32, area_px: f64| Rejected {
            color: "red".into(),
            pixel: [f64::from(x) + 5.0, f64::from(y) + 5.0],
            area_px,
            bbox: [x, y, 30, 20],
            why: RejectReason::Elongated {
                aspect_ratio: 2.0,
                max: 1.45,
            },
        };
        for k in 0..6 {
            found.rejected.push(region(20, 20 + 4 * k, 900.0));
            found.rejected.push(region(250, 20 + 40 * k, 12.0));
        }
        (img, found)
    }

    #[test]
    fn a_cluttered_frame_shows_its_balls_boldly_and_only_ball_like_rejections_faintly() {
        let (img, found) = cluttered();
        let (drawn, labels) = draw(&img, &found, &Overlay::default()).unwrap();
        // The ball's box is three pixels thick, in its colour.
        let b = &found.balls[0];
        let orange = Rgb(b.color.display_rgb());
        let [x, y, _, h] = b.bbox;
        for t in 0..3 {
            assert_eq!(drawn.get_pixel(x - t, y + h / 2), &orange, "ring {t}");
        }
        // The top edges of the ball-like rejections' boxes (900 px², the ball's about 1000) and of
        // the specks' (12 px²).
        let edge = |x0: u32| (x0..x0 + 30).map(move |x| (x, 20));
        let changed = |drawn: &RgbImage, x0: u32| {
            edge(x0)
                .filter(|&(x, y)| drawn.get_pixel(x, y) != img.get_pixel(x, y))
                .count()
        };
        // Drawn faintly: changed, and never the gray itself where the frame is dark.
        assert!(changed(&drawn, 20) > 20, "{}", changed(&drawn, 20));
        assert!(edge(20).all(|(x, y)| img.get_pixel(x, y)[0] > 100 || drawn.get_pixel(x, y) != &REJECTED));
        // The specks not at all.
        assert_eq!(changed(&drawn, 250), 0);
        // No label lies over another, though six regions share one place.
        for (i, a) in labels.iter().enumerate() {
            for b in &labels[i + 1..] {
                assert!(a.intersect(*b).is_none(), "{a:?} and {b:?}");
            }
        }
        // Asked for every one, the specks are drawn too.
        let all = Overlay {
            rejected: ShownRejections::All,
            ..Overlay::default()
        };
        let (drawn, _) = draw(&img, &found, &all).unwrap();
        assert!(changed(&drawn, 250) > 20);
        // The filter's least ball given (π·40² here): the 900 px² regions are no longer ball-like.
        let filter = VisionConfig::default().filter;
        let big = Overlay::with_filter(
            ShownRejections::BallLike,
            &BallFilter {
                radius_px: [40.0, 80.0],
                ..filter
            },
            800,
        );
        let (drawn, _) = draw(&img, &found, &big).unwrap();
        assert_eq!(changed(&drawn, 20), 0);
    }
}

//! Balls as real webcam frames show them (the figures measured on the course's frames): hues that
//! straddle two classes across a ball, a specular spot and a cast shadow, a lime green next to
//! yellow, an over-exposed orange whose red channel clips, JPEG artefacts.
#![allow(clippy::unwrap_used)]

mod common;
use common::{ball, detector, dist};

use hephaestus_vision::synthetic::{BallAppearance, Scene};
use hephaestus_vision::{Detections, Detector, RejectReason, VisionConfig, rgb_to_hsv};

/// Real balls' colours (rgb2hsv hue in degrees): red 5, orange 36, yellow 53, lime green 65, a
/// dark green 140; S 160–200, V 150–200.
const RED: [u8; 3] = [190, 40, 28];
const ORANGE: [u8; 3] = [200, 132, 30];
const YELLOW: [u8; 3] = [190, 171, 40];
const LIME: [u8; 3] = [178, 190, 40];
const DARK_GREEN: [u8; 3] = [40, 150, 95];

/// Every painted ball found once with its colour (`names`, in the scene's order), within 1.5 px.
fn expect(scene: &Scene, found: &Detections, names: &[&str]) {
    assert_eq!(
        found.balls.len(),
        scene.balls.len(),
        "balls: {:#?}\nrejected: {:#?}",
        found.balls,
        found.rejected
    );
    for (truth, name) in scene.balls.iter().zip(names) {
        let b = found
            .balls
            .iter()
            .min_by(|a, b| dist(a, truth).total_cmp(&dist(b, truth)))
            .unwrap();
        assert_eq!(b.color, *name, "{b:#?}");
        assert!(
            dist(b, truth) < 1.5,
            "{name} off by {:.2} px: {b:#?}",
            dist(b, truth)
        );
    }
}

fn four(width: u32, height: u32, r: f64) -> Scene {
    let mut s = Scene::new(width, height);
    let (w, h) = (width as f64, height as f64);
    s.balls = vec![
        ball(0.23 * w + 0.3, 0.31 * h + 0.7, r, RED),
        ball(0.71 * w + 0.8, 0.27 * h + 0.2, r * 1.05, ORANGE),
        ball(0.36 * w + 0.6, 0.72 * h + 0.4, r * 0.95, YELLOW),
        ball(0.66 * w + 0.2, 0.69 * h + 0.9, r, LIME),
    ];
    s.appearance = BallAppearance::real();
    s
}

const NAMES: [&str; 4] = ["red", "orange", "yellow", "green"];

#[test]
fn the_painted_colours_are_the_measured_ones() {
    for (rgb, lo, hi) in [
        (RED, 3.0, 7.0),
        (ORANGE, 34.0, 38.0),
        (YELLOW, 50.0, 57.0),
        (LIME, 60.0, 70.0),
    ] {
        let (h, s, _) = rgb_to_hsv(rgb);
        assert!((lo..hi).contains(&h) && s > 0.6, "{rgb:?}: hue {h}, s {s}");
    }
}

#[test]
fn a_red_ball_whose_hue_runs_into_orange_is_one_red_ball() {
    // Under cool light the limb reads 5° → 22°: past the red/orange boundary.
    let mut s = Scene::new(800, 600);
    s.balls = vec![ball(300.4, 260.7, 22.0, RED)];
    s.appearance = BallAppearance {
        limb_hue_deg: 17.0,
        ..BallAppearance::real()
    };
    let found = detector().detect(&s.paint());
    expect(&s, &found, &["red"]);
    assert!(found.rejected.is_empty(), "{:#?}", found.rejected);
}

#[test]
fn a_highlight_and_a_shadow_leave_the_ball_round() {
    for specular_size in [0.12, 0.2, 0.3] {
        let mut s = Scene::new(800, 600);
        s.balls = vec![ball(420.6, 300.2, 24.0, YELLOW), ball(200.2, 180.9, 18.0, ORANGE)];
        s.appearance = BallAppearance {
            specular_size,
            ..BallAppearance::real()
        };
        let found = detector().detect(&s.paint());
        expect(&s, &found, &["yellow", "orange"]);
    }
}

#[test]
fn lime_green_is_green_and_yellow_is_yellow() {
    let mut s = Scene::new(800, 600);
    s.balls = vec![
        ball(250.3, 300.8, 20.0, YELLOW),
        ball(330.5, 300.1, 20.0, LIME),
        ball(520.7, 200.4, 20.0, DARK_GREEN),
    ];
    s.appearance = BallAppearance::real();
    let found = detector().detect(&s.paint());
    expect(&s, &found, &["yellow", "green", "green"]);
}

#[test]
fn an_over_exposed_orange_whose_red_clips_stays_orange() {
    let mut s = four(800, 600, 20.0);
    s.light = [1.5; 3];
    let img = s.paint();
    // The orange ball's red channel does clip, over more than a highlight.
    let o = s.balls[1];
    let clipped = (0..img.height())
        .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .filter(|&(x, y)| (x as f64 - o.center.0).hypot(y as f64 - o.center.1) < o.radius)
        .filter(|&(x, y)| img.get_pixel(x, y)[0] == 255)
        .count();
    assert!(
        clipped as f64 > 0.3 * std::f64::consts::PI * o.radius * o.radius,
        "{clipped}"
    );
    expect(&s, &detector().detect(&img), &NAMES);
}

#[test]
fn every_effect_at_both_frame_sizes() {
    for (w, h, r) in [(800, 600, 19.0), (1920, 1080, 30.0)] {
        for light in [
            [0.6, 0.6, 0.6],
            [1.0, 1.0, 1.0],
            [1.3, 1.3, 1.3],
            [0.9, 1.0, 1.15],
            [1.15, 1.0, 0.85],
        ] {
            let mut s = four(w, h, r);
            s.light = light;
            s.noise = 3.0;
            let found = detector().detect(&s.paint());
            expect(&s, &found, &NAMES);
        }
    }
}

#[test]
fn jpeg_artefacts() {
    let s = four(800, 600, 19.0);
    for quality in [60, 80] {
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality)
            .encode_image(&s.paint())
            .unwrap();
        let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
        expect(&s, &detector().detect(&img), &NAMES);
    }
}

#[test]
fn a_ball_half_red_half_orange_is_reported_with_both_candidates() {
    // A disc whose left half reads 8° and right half 22° (12° and 32° after the gray frame's white
    // balance, whose gain clips red): no colour can be told.
    let (w, h) = (200u32, 160u32);
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([128, 128, 128]));
    for y in 0..h {
        for x in 0..w {
            let (dx, dy) = (x as f64 + 0.5 - 100.0, y as f64 + 0.5 - 80.0);
            if dx.hypot(dy) <= 20.0 {
                let rgb = if dx < 0.0 { [190, 52, 30] } else { [190, 90, 30] };
                img.put_pixel(x, y, image::Rgb(rgb));
            }
        }
    }
    let found = detector().detect(&img);
    assert!(found.balls.is_empty(), "{:#?}", found.balls);
    let [r] = &found.rejected[..] else {
        panic!("{:#?}", found.rejected)
    };
    let RejectReason::AmbiguousColor { candidates } = &r.why else {
        panic!("{r:#?}")
    };
    let names: Vec<&str> = candidates.iter().map(|c| c.color.as_str()).collect();
    assert_eq!(names, ["red", "orange"], "{candidates:#?}");
    assert!(
        candidates.iter().all(|c| (c.score - 0.5).abs() < 0.1),
        "{candidates:#?}"
    );
    assert!(
        r.reason().contains("red") && r.reason().contains("orange"),
        "{}",
        r.why
    );
}

#[test]
fn a_ball_against_a_bin_of_another_colour_is_kept() {
    let mut s = Scene::new(800, 600);
    // Two balls side by side against a red bin, as a sort leaves them beside the bins.
    s.balls = vec![ball(300.4, 300.3, 20.0, YELLOW), ball(300.6, 340.2, 20.0, LIME)];
    s.appearance = BallAppearance::real();
    let mut img = s.paint();
    for (x0, y0, w, h, rgb) in [(320u32, 250u32, 90u32, 140u32, [170u8, 40u8, 30u8])] {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                img.put_pixel(x, y, image::Rgb(rgb));
            }
        }
    }
    let found = detector().detect(&img);
    expect(&s, &found, &["yellow", "green"]);
    assert!(
        found.rejected.iter().any(|r| r.area_px > 5000.0),
        "{:#?}",
        found.rejected
    );
}

#[test]
fn over_exposed_white_squares_under_a_cast_are_not_balls() {
    // A cold cast and too much light: the board's white clips in green and blue only.
    let mut s = four(800, 600, 19.0);
    s.light = [1.1, 1.6, 2.2];
    let img = s.paint();
    assert!(img.pixels().any(|p| p[1] == 255 && p[2] == 255 && p[0] < 240));
    let found = detector().detect(&img);
    assert!(found.balls.len() <= 4, "{:#?}", found.balls);
    for b in &found.balls {
        assert!(
            s.balls.iter().any(|t| dist(b, t) < 1.5),
            "a ball where none is: {b:#?}"
        );
    }
}

#[test]
fn tuning_works_on_real_looking_balls_and_the_classes_find_them() {
    let s = four(800, 600, 20.0);
    let img = s.paint();
    let base = VisionConfig::default();
    let tuned =
        hephaestus_vision::propose_classes(img.as_raw(), img.width(), img.height(), &NAMES, &base).unwrap();
    let mut config = base;
    config.classes = tuned.into_iter().map(|t| t.class).collect();
    let found = Detector::new(config).unwrap().detect(&img);
    expect(&s, &found, &NAMES);
}

#[test]
fn tuning_names_the_colour_it_could_not_find() {
    let mut s = four(800, 600, 20.0);
    s.balls.pop();
    let img = s.paint();
    let e = hephaestus_vision::propose_classes(
        img.as_raw(),
        img.width(),
        img.height(),
        &NAMES,
        &VisionConfig::default(),
    )
    .unwrap_err();
    let hephaestus_vision::VisionError::TooFewBlobs { found, missing, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!((*found, missing.as_slice()), (3, &["green".into()][..]), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("no blob for green") && text.contains("radius 8–40 px"),
        "{text}"
    );
    assert!(
        text.contains("green: no region of its colour in any frame"),
        "{text}"
    );

    // The yellow ball over-exposed (red and green at the ceiling): tuning says so, and which of
    // the camera's controls to lower.
    let mut s = four(800, 600, 20.0);
    let (cx, cy, r) = (s.balls[2].center.0, s.balls[2].center.1, s.balls[2].radius);
    s.balls.remove(2);
    let mut img = s.paint();
    for (x, y, p) in img.enumerate_pixels_mut() {
        if (f64::from(x) - cx).hypot(f64::from(y) - cy) <= r {
            *p = image::Rgb([255, 255, 70]);
        }
    }
    let e = hephaestus_vision::propose_classes(img.as_raw(), 800, 600, &NAMES, &VisionConfig::default())
        .unwrap_err();
    let text = e.to_string();
    // Which name goes missing is the detector's call (the painted orange reads 37.7°, yellow's
    // band); the ball not taken is the clipped one, and why.
    assert!(text.contains("found 3, need 4"), "{text}");
    assert!(
        text.contains("the region of its colour most like a ball, at (289, 432), over-exposed (clipped)"),
        "{text}"
    );
    assert!(
        text.contains("frame 0 is over-exposed: 1 ball(s) clipped") && text.contains("exposure_absolute"),
        "{text}"
    );
}

#[test]
fn tuning_takes_several_frames_when_one_shows_only_some_colours() {
    // A warm lamp over red and orange, a cold one over yellow and green.
    let mut warm = four(800, 600, 20.0);
    warm.balls.truncate(2);
    warm.light = [1.1, 1.0, 0.85];
    let mut cold = four(800, 600, 20.0);
    cold.balls.drain(..2);
    cold.light = [0.9, 1.0, 1.15];
    let (a, b) = (warm.paint(), cold.paint());
    let base = VisionConfig::default();
    let one = hephaestus_vision::propose_classes(a.as_raw(), a.width(), a.height(), &NAMES, &base);
    assert!(one.is_err(), "one frame holds two balls");
    let frames = [
        (a.as_raw().as_slice(), a.width(), a.height()),
        (b.as_raw().as_slice(), b.width(), b.height()),
    ];
    let tuned = hephaestus_vision::propose_classes_from(&frames, &NAMES, &base).unwrap();
    let in_frames: Vec<usize> = tuned.iter().map(|t| t.frame).collect();
    assert_eq!(in_frames, [0, 0, 1, 1]);
    let mut config = base;
    config.classes = tuned.into_iter().map(|t| t.class).collect();
    let detector = Detector::new(config).unwrap();
    expect(&warm, &detector.detect(&a), &NAMES[..2]);
    expect(&cold, &detector.detect(&b), &NAMES[2..]);
}

//! The detector on painted frames with known truth, under changed light, with touching balls,
//! and on the real workspace photo.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

mod common;
use common::{ball, detector, dist};

use hephaestus_vision::synthetic::{GREEN, ORANGE, RED, Scene, YELLOW};
use hephaestus_vision::{Detections, Detector, VisionConfig, propose_classes, rgb_to_hsv};

/// Eight balls, two of each colour, over squares of both shades and off-grid centres.
fn scene() -> Scene {
    let mut s = Scene::new(800, 600);
    s.balls = vec![
        ball(123.3, 141.7, 17.0, RED),
        ball(612.8, 401.2, 19.5, RED),
        ball(301.6, 92.4, 16.0, ORANGE),
        ball(455.1, 498.9, 18.2, ORANGE),
        ball(520.4, 160.7, 18.0, YELLOW),
        ball(180.9, 460.3, 15.5, YELLOW),
        ball(690.2, 100.5, 17.5, GREEN),
        ball(330.7, 310.1, 20.0, GREEN),
    ];
    s
}

fn name(c: [u8; 3]) -> &'static str {
    match c {
        RED => "red",
        ORANGE => "orange",
        YELLOW => "yellow",
        _ => "green",
    }
}

/// Every painted ball found once, with its colour, centre within `tol` px; nothing else found.
fn check(scene: &Scene, found: &Detections, tol: f64) {
    assert_eq!(
        found.balls.len(),
        scene.balls.len(),
        "balls: {:#?}\nrejected: {:#?}",
        found.balls,
        found.rejected
    );
    for truth in &scene.balls {
        let b = found
            .balls
            .iter()
            .min_by(|a, b| dist(a, truth).total_cmp(&dist(b, truth)))
            .expect("balls were found");
        assert_eq!(b.color, name(truth.color), "ball at {:?}", truth.center);
        assert!(
            dist(b, truth) <= tol,
            "ball at {:?} found at {:?}: {:.3} px off",
            truth.center,
            b.pixel,
            dist(b, truth)
        );
        assert!(
            (b.radius_px - truth.radius).abs() < 1.5,
            "radius {} vs {}",
            b.radius_px,
            truth.radius
        );
    }
}

#[test]
fn every_ball_found_within_half_a_pixel() {
    let s = scene();
    check(&s, &detector().detect(&s.paint()), 0.5);
}

#[test]
fn full_hd_frame() {
    // The same view at 2.4 times the resolution: balls 2.4 times as large (radius 37–48 px,
    // beyond the 800-wide view's range, within this frame's).
    let mut s = scene();
    s.width = 1920;
    s.height = 1080;
    s.square_px *= 2.4;
    for b in &mut s.balls {
        b.center = (b.center.0 * 2.4, b.center.1 * 1.8);
        b.radius *= 2.4;
    }
    s.balls.push(ball(1500.5, 900.2, 45.0, ORANGE));
    check(&s, &detector().detect(&s.paint()), 0.5);
}

#[test]
fn no_false_positives_on_a_noisy_board() {
    for seed in 0..4 {
        let mut s = Scene::new(800, 600);
        s.noise = 6.0;
        s.seed = seed;
        let found = detector().detect(&s.paint());
        assert!(found.balls.is_empty(), "{:?}", found.balls);
    }
}

#[test]
fn lighting_from_dim_to_bright_and_warm_to_cold() {
    let d = detector();
    let casts = [
        ("neutral", [1.0, 1.0, 1.0]),
        ("warm", [1.15, 1.0, 0.72]),
        ("cold", [0.8, 1.0, 1.22]),
    ];
    for brightness in [0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6] {
        for (cast_name, cast) in casts {
            let mut s = scene();
            s.light = cast.map(|c| c * brightness);
            let found = d.detect(&s.paint());
            assert_eq!(
                found.balls.len(),
                8,
                "brightness {brightness}, {cast_name}: {:#?}",
                found.balls
            );
            for truth in &s.balls {
                let b = found
                    .balls
                    .iter()
                    .min_by(|a, b| dist(a, truth).total_cmp(&dist(b, truth)))
                    .unwrap();
                assert_eq!(
                    b.color,
                    name(truth.color),
                    "brightness {brightness}, {cast_name}, ball at {:?}",
                    truth.center
                );
                assert!(
                    dist(b, truth) < 1.0,
                    "brightness {brightness}, {cast_name}: {:.2} px off",
                    dist(b, truth)
                );
            }
        }
    }
}

#[test]
fn without_white_balance_dim_light_loses_balls() {
    // The control for the test above: the normalisation is what makes dim light work.
    let config = VisionConfig {
        white_balance: hephaestus_vision::WhiteBalance::Off,
        ..VisionConfig::default()
    };
    let mut s = scene();
    s.light = [0.15; 3];
    let found = Detector::new(config).unwrap().detect(&s.paint());
    assert!(found.balls.len() < 8);
}

#[test]
fn touching_balls_are_split() {
    for (a, b) in [
        (RED, RED),
        (GREEN, GREEN),
        (YELLOW, YELLOW),
        (RED, ORANGE),
        (YELLOW, GREEN),
    ] {
        let mut s = Scene::new(800, 600);
        let r = 18.0;
        s.balls = vec![ball(300.3, 250.6, r, a), ball(300.3 + 2.0 * r, 250.6 + 0.4, r, b)];
        // And a touching triple of one colour, in a row with a kink.
        s.balls.push(ball(500.0, 400.0, r, ORANGE));
        s.balls.push(ball(500.0 + 2.0 * r, 400.0, r, ORANGE));
        s.balls.push(ball(500.0 + r, 400.0 + 1.8 * r, r, ORANGE));
        let found = detector().detect(&s.paint());
        check(&s, &found, 1.0);
    }
}

#[test]
fn overlapping_pair_seen_in_perspective_is_split() {
    // One ball partly behind the other: their discs overlap by a fifth of a diameter.
    let mut s = Scene::new(640, 480);
    s.balls = vec![ball(300.0, 240.0, 20.0, YELLOW), ball(332.0, 240.0, 20.0, YELLOW)];
    let found = detector().detect(&s.paint());
    assert_eq!(found.balls.len(), 2, "{:#?} {:#?}", found.balls, found.rejected);
    assert!(found.balls.iter().all(|b| b.split));
    let mut xs: Vec<f64> = found.balls.iter().map(|b| b.pixel[0]).collect();
    xs.sort_by(f64::total_cmp);
    assert!(
        (xs[0] - 300.0).abs() < 1.5 && (xs[1] - 332.0).abs() < 1.5,
        "{xs:?}"
    );
}

#[test]
fn a_ball_partly_hidden_is_located_by_the_rest_of_its_outline() {
    // An orange ball with a purple one (no class's colour) in front of its lower left: a fifth
    // of its disc is hidden, which pulls its pixels' centroid 1.5 px up and right.
    let mut s = Scene::new(640, 480);
    s.balls = vec![
        ball(300.0, 240.0, 20.0, ORANGE),
        ball(284.0, 259.0, 13.0, [120, 40, 160]),
    ];
    let found = detector().detect(&s.paint());
    assert_eq!(found.balls.len(), 1, "{:#?} {:#?}", found.balls, found.rejected);
    let b = &found.balls[0];
    assert_eq!(b.color, "orange");
    let off = dist(b, &s.balls[0]);
    assert!(off < 0.6, "{off:.2} px off: {b:#?}");
}

#[test]
fn region_of_interest_rejects_outside_balls() {
    let mut config = VisionConfig::default();
    config.filter.roi = vec![[0.0, 0.0], [400.0, 0.0], [400.0, 600.0], [0.0, 600.0]];
    let s = scene();
    let found = Detector::new(config).unwrap().detect(&s.paint());
    assert!(found.balls.iter().all(|b| b.pixel[0] < 400.0));
    assert_eq!(
        found.balls.len(),
        s.balls.iter().filter(|b| b.center.0 < 400.0).count()
    );
    assert!(
        found
            .rejected
            .iter()
            .any(|r| r.reason().contains("region of interest"))
    );
}

#[test]
fn elongated_and_oversized_regions_are_rejected_with_reasons() {
    let mut s = Scene::new(800, 600);
    s.balls = vec![ball(200.0, 200.0, 18.0, RED)];
    let mut img = s.paint();
    // A red bar (a bin's edge), a green cable narrower than any ball and a large orange block
    // (a bin).
    for y in 400..424 {
        for x in 100..300 {
            img.put_pixel(x, y, image::Rgb([150, 28, 36]));
        }
    }
    for y in 480..488 {
        for x in 100..400 {
            img.put_pixel(x, y, image::Rgb([40, 150, 60]));
        }
    }
    for y in 50..200 {
        for x in 500..620 {
            img.put_pixel(x, y, image::Rgb([155, 78, 28]));
        }
    }
    let found = detector().detect(&img);
    assert_eq!(found.balls.len(), 1);
    let reasons: Vec<String> = found.rejected.iter().map(|r| r.reason()).collect();
    assert!(reasons.iter().any(|r| r.starts_with("elongated")), "{reasons:?}");
    assert!(reasons.iter().any(|r| r.starts_with("too large")), "{reasons:?}");
    assert!(reasons.iter().any(|r| r.starts_with("too thin")), "{reasons:?}");
}

/// Paint a flat block (a bin seen from above, with a bevelled corner) onto `img`, behind the
/// painted balls of `scene`.
fn paint_block(img: &mut image::RgbImage, scene: &Scene, x0: u32, y0: u32, w: u32, h: u32, color: [u8; 3]) {
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            let hidden = scene
                .balls
                .iter()
                .any(|b| (x as f64 + 0.5 - b.center.0).hypot(y as f64 + 0.5 - b.center.1) <= b.radius + 0.5);
            if (x - x0) + (y - y0) > 12 && !hidden {
                img.put_pixel(x, y, image::Rgb(color));
            }
        }
    }
}

#[test]
fn ball_pressed_against_a_bin_of_its_colour_is_kept() {
    // The ball's edge meets the block's side or hides a little of it: one region in the mask.
    // (Hiding much more of it hands the ball's piece a strip of the block: not separated.)
    for (color, overlap) in [(ORANGE, 1.0), (RED, 1.0), (GREEN, 1.0), (RED, 2.0), (YELLOW, 2.0)] {
        let mut s = Scene::new(800, 600);
        let r = 17.0;
        let x = 400.0 - r + overlap;
        s.balls = vec![ball(x, 300.0, r, color)];
        let mut img = s.paint();
        paint_block(&mut img, &s, 400, 262, 70, 66, color);
        let found = detector().detect(&img);
        assert_eq!(found.balls.len(), 1, "{:#?} {:#?}", found.balls, found.rejected);
        let b = &found.balls[0];
        assert_eq!(b.color, name(color));
        assert!(
            (b.pixel[0] - x).abs() < 1.5 && (b.pixel[1] - 300.0).abs() < 1.5,
            "{b:?}"
        );
        assert!(!found.rejected.is_empty(), "the block is rejected");
    }
}

#[test]
fn bins_alone_are_never_balls() {
    // Blocks of bins' sizes, squares and bars: none has a round piece (a square of a ball's size is
    // round enough to pass as one: bins are larger).
    for (w, h) in [(90, 90), (36, 80), (50, 120), (80, 140)] {
        let s = Scene::new(800, 600);
        let mut img = s.paint();
        paint_block(&mut img, &s, 300, 200, w, h, ORANGE);
        let found = detector().detect(&img);
        assert!(found.balls.is_empty(), "{w}×{h}: {:#?}", found.balls);
    }
}

#[test]
fn tuning_proposes_classes_that_detect_every_ball() {
    let mut s = Scene::new(800, 600);
    s.balls = vec![
        ball(150.0, 150.0, 18.0, GREEN),
        ball(600.0, 140.0, 18.0, RED),
        ball(200.0, 420.0, 18.0, YELLOW),
        ball(560.0, 450.0, 18.0, ORANGE),
    ];
    let img = s.paint();
    let base = VisionConfig::default();
    let tuned = propose_classes(
        img.as_raw(),
        800,
        600,
        &["red", "orange", "yellow", "green"],
        &base,
    )
    .unwrap();
    let names: Vec<&str> = tuned.iter().map(|t| t.class.name.as_str()).collect();
    assert_eq!(names, ["red", "orange", "yellow", "green"]);
    // Each measured blob is the painted ball of that name.
    for t in &tuned {
        let truth = s.balls.iter().find(|b| name(b.color) == t.class.name).unwrap();
        assert!((t.pixel[0] - truth.center.0).hypot(t.pixel[1] - truth.center.1) < 1.0);
    }
    let mut config = base.clone();
    config.classes = tuned.into_iter().map(|t| t.class).collect();
    let found = Detector::new(config).unwrap().detect(&img);
    check(&s, &found, 0.5);
}

#[test]
fn tuning_one_colour_measures_that_colours_ball_not_the_roundest() {
    let mut s = Scene::new(800, 600);
    // The green ball painted smallest and last: the roundest blobs are the others.
    s.balls = vec![
        ball(150.0, 150.0, 20.0, ORANGE),
        ball(600.0, 140.0, 20.0, RED),
        ball(200.0, 420.0, 20.0, YELLOW),
        ball(560.0, 450.0, 15.0, GREEN),
    ];
    let img = s.paint();
    let base = VisionConfig::default();
    for (name, color, at) in [
        ("green", GREEN, (560.0, 450.0)),
        ("orange", ORANGE, (150.0, 150.0)),
    ] {
        let tuned = propose_classes(img.as_raw(), 800, 600, &[name], &base).unwrap();
        assert_eq!(tuned.len(), 1);
        let t = &tuned[0];
        assert!(
            (t.pixel[0] - at.0).hypot(t.pixel[1] - at.1) < 1.0,
            "{name}: {:?}",
            t.pixel
        );
        let hue = rgb_to_hsv(color).0;
        let [lo, hi] = t.class.hue_deg;
        assert!(lo <= hue && hue <= hi, "{name}: {hue}° outside {lo}–{hi}°");
    }
    let err = propose_classes(img.as_raw(), 800, 600, &["red", "red"], &base).unwrap_err();
    assert!(err.to_string().contains("`red` is listed twice"), "{err}");
}

#[test]
fn hsv_convention() {
    let close = |(h, s, v): (f64, f64, f64), (eh, es, ev): (f64, f64, f64)| {
        assert!(
            (h - eh).abs() < 0.01 && (s - es).abs() < 1e-9 && (v - ev).abs() < 1e-9,
            "{h} {s} {v}"
        );
    };
    close(rgb_to_hsv([255, 0, 0]), (0.0, 1.0, 1.0));
    close(rgb_to_hsv([0, 255, 0]), (120.0, 1.0, 1.0));
    close(rgb_to_hsv([0, 0, 255]), (240.0, 1.0, 1.0));
    close(rgb_to_hsv([255, 0, 51]), (348.0, 1.0, 1.0));
    close(rgb_to_hsv([0, 0, 0]), (0.0, 0.0, 0.0));
    close(rgb_to_hsv([51, 51, 51]), (0.0, 0.0, 0.2));
}

#[test]
fn red_spans_the_hue_seam() {
    let d = detector();
    // A red ball whose pixels straddle 0°: half at 351°, half at 2°.
    let (w, h) = (200u32, 200u32);
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let inside = (x as f64 - 100.0).hypot(y as f64 - 100.0) <= 20.0;
        match (inside, x < 100) {
            (true, true) => image::Rgb([160, 20, 40]),
            (true, false) => image::Rgb([160, 24, 20]),
            _ => image::Rgb([128, 128, 128]),
        }
    });
    let found = d.detect(&img);
    assert_eq!(found.balls.len(), 1, "{:?}", found.rejected);
    assert_eq!(found.balls[0].color, "red");
}

#[test]
fn overlapping_hue_bands_are_a_config_error() {
    let mut config = VisionConfig::default();
    config.classes[1].hue_deg = [1.0, 44.0];
    let err = Detector::new(config).unwrap_err().to_string();
    assert!(
        err.contains("vision.classes[1].hue_deg") && err.contains("overlaps `red`"),
        "{err}"
    );
}

#[test]
fn wrong_buffer_size_is_an_error() {
    assert!(detector().detect_rgb(&[0; 10], 4, 4).is_err());
}

/// The real photo: four balls, one of each colour, and the coloured bins beside the board rejected.
#[test]
fn real_workspace_photo() {
    let Some(path) = hephaestus_realdata::path("workspace/undistorted-balls-and-bins.png") else {
        return;
    };
    let img = image::open(&path).unwrap().to_rgb8();
    let found = detector().detect(&img);
    let mut colors: Vec<&str> = found.balls.iter().map(|b| b.color.as_str()).collect();
    colors.sort();
    assert_eq!(colors, ["green", "orange", "red", "yellow"], "{:#?}", found.balls);
    // Ball centres read off the photo by eye (±4 px).
    for (color, u, v) in [
        ("yellow", 577.0, 402.0),
        ("red", 651.0, 509.0),
        ("green", 874.0, 331.0),
        ("orange", 864.0, 468.0),
    ] {
        let b = found.balls.iter().find(|b| b.color == color).unwrap();
        assert!(
            (b.pixel[0] - u).hypot(b.pixel[1] - v) < 4.0,
            "{color} at {:?}",
            b.pixel
        );
    }
    // The bins are seen, and rejected: large regions of ball colours (two bins side by side are
    // one region of ball material).
    let big: Vec<f64> = found
        .rejected
        .iter()
        .map(|r| r.area_px)
        .filter(|&a| a > 4000.0)
        .collect();
    assert!(
        big.len() >= 2 && big.iter().sum::<f64>() > 3.0 * 4000.0,
        "{:#?}",
        found.rejected
    );
}

#[test]
fn tuning_on_the_real_photo_keeps_all_four() {
    let Some(path) = hephaestus_realdata::path("workspace/undistorted-balls-and-bins.png") else {
        return;
    };
    let img = image::open(&path).unwrap().to_rgb8();
    let base = VisionConfig::default();
    let tuned = propose_classes(
        img.as_raw(),
        img.width(),
        img.height(),
        &["red", "orange", "yellow", "green"],
        &base,
    )
    .unwrap();
    let mut config = base;
    config.classes = tuned.into_iter().map(|t| t.class).collect();
    let found = Detector::new(config).unwrap().detect(&img);
    let mut colors: Vec<&str> = found.balls.iter().map(|b| b.color.as_str()).collect();
    colors.sort();
    assert_eq!(colors, ["green", "orange", "red", "yellow"]);
}

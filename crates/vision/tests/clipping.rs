//! Colour under clipping: a clipped channel bounds the true colour from one side, so a ball is
//! decided when every colour its clipped pixels could truly have lies in one class, and unsure,
//! naming exactly those classes, otherwise. Channels clipped one at a time and in pairs, and the
//! real workspace photo under a warm lamp.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

mod common;
use common::detector;

use hephaestus_vision::synthetic::Scene;
use hephaestus_vision::{Detections, RejectReason};
use image::Rgb;

/// A board frame with a flat disc of raw colour `rgb` (r = 20 px) painted at its centre.
fn disc(rgb: [u8; 3]) -> Detections {
    let mut img = Scene::new(400, 300).paint();
    for (x, y, p) in img.enumerate_pixels_mut() {
        if (x as f64 - 200.0).hypot(y as f64 - 150.0) <= 20.0 {
            *p = Rgb(rgb);
        }
    }
    detector().detect(&img)
}

/// The candidates of the one clipped rejection near the centre, or `None` when there is none.
fn clipped_candidates(found: &Detections) -> Option<Vec<String>> {
    found.rejected.iter().find_map(|r| match &r.why {
        RejectReason::Clipped { candidates } if (r.pixel[0] - 200.0).hypot(r.pixel[1] - 150.0) < 3.0 => {
            Some(candidates.iter().map(|c| c.color.to_string()).collect())
        }
        _ => None,
    })
}

#[test]
fn one_clipped_channel_that_only_deepens_the_colour_decides_it() {
    // Red clipped on a red (hue 1.8° at the ceiling, 0.8° with twice the red), green on a green
    // (128° → 124°), red on an orange near yellow (36.7° → 18.0°, orange's band is 17–37.5°).
    for (rgb, want) in [
        ([255, 38, 30], "red"),
        ([40, 255, 70], "green"),
        ([255, 160, 10], "orange"),
    ] {
        let found = disc(rgb);
        assert_eq!(found.balls.len(), 1, "{rgb:?}: {:#?}", found.rejected);
        assert_eq!(found.balls[0].color, want, "{rgb:?}");
        assert!(clipped_candidates(&found).is_none());
    }
}

#[test]
fn one_clipped_channel_that_could_move_the_hue_across_a_band_leaves_it_unsure() {
    // An orange of hue 26.9° at the ceiling would be 13.2°, red, with twice the red: exactly
    // red and orange are its candidates.
    let found = disc([255, 120, 10]);
    assert!(found.balls.is_empty(), "{:#?}", found.balls);
    let mut candidates = clipped_candidates(&found).unwrap();
    candidates.sort();
    assert_eq!(candidates, ["orange", "red"]);
}

#[test]
fn two_clipped_channels_leave_a_yellow_honestly_unsure() {
    // Red and green at the ceiling: the true ratio of the two could make it orange, yellow or
    // green; never red.
    let found = disc([255, 255, 70]);
    assert!(found.balls.is_empty(), "{:#?}", found.balls);
    let candidates = clipped_candidates(&found).unwrap();
    for want in ["orange", "yellow", "green"] {
        assert!(candidates.iter().any(|c| c == want), "{candidates:?}");
    }
    assert!(!candidates.iter().any(|c| c == "red"), "{candidates:?}");
}

/// The real workspace photo (four balls, every one under white light) with its red channel
/// raised by `gain` (clipped at 255), as under a warm lamp.
fn warm(gain: f64) -> Option<(Detections, usize)> {
    let path = hephaestus_realdata::path("workspace/undistorted-balls-and-bins.png")?;
    let mut img = image::open(&path).unwrap().to_rgb8();
    let mut clipped_red = 0;
    for p in img.pixels_mut() {
        let r = (f64::from(p[0]) * gain).min(255.0) as u8;
        clipped_red += usize::from(r == 255 && p[1] < 250 && p[2] < 250);
        p[0] = r;
    }
    Some((detector().detect(&img), clipped_red))
}

#[test]
fn under_a_warm_lamp_the_red_ball_clipped_in_red_is_still_red() {
    let Some((found, clipped_red)) = warm(1.25) else {
        return;
    };
    // The lamp clips red on much of the frame (the red ball among it).
    assert!(clipped_red > 2000, "{clipped_red}");
    let mut colors: Vec<&str> = found.balls.iter().map(|b| b.color.as_str()).collect();
    colors.sort();
    assert_eq!(
        colors,
        ["green", "orange", "red", "yellow"],
        "{:#?}",
        found.rejected
    );
    let red = found.balls.iter().find(|b| b.color == "red").unwrap();
    assert!(
        (red.pixel[0] - 651.0).hypot(red.pixel[1] - 509.0) < 4.0,
        "{red:?}"
    );
}

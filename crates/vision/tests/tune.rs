//! `vision tune` through the detector: on every real frame the tests hold (each development
//! bench's, and the course's own photo), tuning for the colours the frame shows succeeds, each
//! class is measured on a ball of its colour, and the tuned bands find those balls again.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use hephaestus_vision::{Detector, VisionConfig, propose_classes, widened, with_untuned};

type Truth = Vec<(String, [f64; 2], f64)>;

/// Each development frame: its file, image, balls (colour, centre, radius) and tolerance.
fn frames() -> Option<Vec<(String, image::RgbImage, Truth, f64)>> {
    let dir = hephaestus_realdata::path("benches")?;
    let text = std::fs::read_to_string(dir.join("truth.json")).unwrap();
    let truth: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut out = Vec::new();
    for (file, frame) in truth["frames"].as_object().unwrap() {
        let img = image::open(dir.join(file)).unwrap().to_rgb8();
        let balls = frame["balls"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| {
                let p = [b["pixel"][0].as_f64().unwrap(), b["pixel"][1].as_f64().unwrap()];
                let r = b["radius_px"].as_f64().unwrap();
                (b["color"].as_str().unwrap().to_owned(), p, r)
            })
            .collect();
        out.push((file.clone(), img, balls, frame["tol_px"].as_f64().unwrap()));
    }
    Some(out)
}

#[test]
fn tune_measures_every_colour_on_every_development_frame() {
    let Some(frames) = frames() else {
        return;
    };
    let base = VisionConfig::default();
    for (file, img, balls, tol) in frames {
        let mut names: Vec<&str> = balls.iter().map(|(c, _, _)| c.as_str()).collect();
        names.sort();
        names.dedup();
        let tuned = propose_classes(img.as_raw(), img.width(), img.height(), &names, &base)
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        for t in &tuned {
            let near = balls.iter().any(|(c, p, _)| {
                *c == t.class.name.as_str() && (p[0] - t.pixel[0]).hypot(p[1] - t.pixel[1]) <= tol
            });
            assert!(
                near,
                "{file}: {} measured on no ball of its colour: {t}",
                t.class.name
            );
        }
        // The tuned bands, widened over the configured ones, find every ball measured.
        let mut config = base.clone();
        config.classes = with_untuned(
            widened(tuned.clone(), &base)
                .into_iter()
                .map(|t| t.class)
                .collect(),
            &base,
        );
        let found = Detector::new(config).unwrap().detect(&img);
        for t in &tuned {
            assert!(
                found.balls.iter().any(|b| b.color == t.class.name
                    && (b.pixel[0] - t.pixel[0]).hypot(b.pixel[1] - t.pixel[1]) <= tol),
                "{file}: the tuned {} ball not found again: {:?}",
                t.class.name,
                found
                    .balls
                    .iter()
                    .map(|b| (b.color.as_str(), b.pixel, b.hue_deg))
                    .collect::<Vec<_>>()
            );
        }
    }
}

#[test]
fn tune_measures_each_ball_of_a_colour_when_the_others_are_covered() {
    // Each ball alone of its colour (the frame's others of that colour painted over with the
    // board's gray): the cork bench's small dark green ball, half in shade, among them.
    let Some(frames) = frames() else {
        return;
    };
    let base = VisionConfig::default();
    let mut measured = 0;
    for (file, img, balls, tol) in frames {
        for (k, (color, at, _)) in balls.iter().enumerate() {
            let mut img = img.clone();
            for (o, (c, p, r)) in balls.iter().enumerate() {
                if o == k || c != color {
                    continue;
                }
                for (x, y, px) in img.enumerate_pixels_mut() {
                    if (f64::from(x) - p[0]).hypot(f64::from(y) - p[1]) <= r * 1.3 {
                        *px = image::Rgb([128, 128, 128]);
                    }
                }
            }
            let tuned = propose_classes(img.as_raw(), img.width(), img.height(), &[color], &base)
                .unwrap_or_else(|e| panic!("{file}, the {color} ball at {at:?}: {e}"));
            let d = (tuned[0].pixel[0] - at[0]).hypot(tuned[0].pixel[1] - at[1]);
            assert!(
                d <= tol,
                "{file}: the {color} ball at {at:?} measured at {}",
                tuned[0]
            );
            measured += 1;
        }
    }
    assert!(measured >= 9, "{measured}");
}

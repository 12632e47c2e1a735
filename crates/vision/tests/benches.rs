//! Frames unlike the course bench's: other resolutions and tables in a ball's own hue. The
//! causes first, on painted frames (the ball's size follows the frame's width; a ball on a cork
//! table is lifted off it by its saturation), then the development frames from two other
//! workstations of the course, scored against their measured truth.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

mod common;
use common::{ball, detector, dist};

use hephaestus_vision::synthetic::{ORANGE, RED, Scene, YELLOW};
use image::{Rgb, RgbImage, imageops};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

#[test]
fn a_ball_is_as_large_as_the_frame_is_wide() {
    // At 1920 px wide a ball r = 70 px is the 800-wide view's r = 29: a ball, not too large.
    let mut s = Scene::new(1920, 1080);
    s.square_px = 96.0;
    s.balls = vec![ball(700.0, 500.0, 70.0, ORANGE)];
    let found = detector().detect(&s.paint());
    assert_eq!(found.balls.len(), 1, "{:#?}", found.rejected);
    assert!((found.balls[0].radius_px - 70.0).abs() < 3.0);
    // A crop (narrower than the reference) keeps the reference range: the same ball is found
    // in a 400-wide cut of the frame, and one r = 70 px there is too large.
    let mut s = Scene::new(400, 300);
    s.balls = vec![ball(200.0, 150.0, 25.0, ORANGE)];
    assert_eq!(detector().detect(&s.paint()).balls.len(), 1);
    s.balls = vec![ball(200.0, 150.0, 70.0, ORANGE)];
    assert!(detector().detect(&s.paint()).balls.is_empty());
}

/// A frame whose right half is a cork table: orange-brown (hue 24°), saturation 0.45, in the
/// orange band above its floor, with sensor noise.
fn on_cork(balls: Vec<hephaestus_vision::synthetic::PaintedBall>) -> image::RgbImage {
    let mut s = Scene::new(800, 600);
    s.balls = balls;
    let mut img = s.paint();
    let painted = s.paint();
    let table = Scene::new(800, 600);
    let clean = table.paint();
    for (x, y, p) in img.enumerate_pixels_mut() {
        // Where no ball was painted, the table shows through.
        if x >= 400 && painted.get_pixel(x, y) == clean.get_pixel(x, y) {
            let n = ((x * 7 + y * 13) % 9) as i32 - 4;
            let c = |v: i32| (v + n).clamp(0, 255) as u8;
            *p = Rgb([c(150), c(112), c(83)]);
        }
    }
    img
}

#[test]
fn balls_on_a_table_of_their_own_hue_are_lifted_off_it() {
    let img = on_cork(vec![
        ball(560.0, 300.0, 18.0, ORANGE),
        ball(650.0, 420.0, 17.0, RED),
    ]);
    let found = detector().detect(&img);
    let mut colors: Vec<&str> = found.balls.iter().map(|b| b.color.as_str()).collect();
    colors.sort();
    assert_eq!(colors, ["orange", "red"], "{:#?}", found.rejected);
    for b in &found.balls {
        let truth = if b.color == "orange" {
            (560.0, 300.0)
        } else {
            (650.0, 420.0)
        };
        assert!((b.pixel[0] - truth.0).hypot(b.pixel[1] - truth.1) < 2.0, "{b:?}");
    }
    // The table itself is no ball.
    assert!(
        found.rejected.iter().any(|r| r.area_px > 50_000.0),
        "{:#?}",
        found.rejected
    );
}

#[test]
fn the_table_in_the_shade_is_no_ball() {
    // Beside a ball on the cork, a round patch of the table in a shadow: darker and more
    // saturated than where it is lit, as a webcam renders a warm table's shade, its hue the
    // table's. Both stand out of the table by their saturation.
    let shaded = |rgb: [u8; 3]| {
        let mut img = on_cork(vec![ball(560.0, 300.0, 18.0, ORANGE)]);
        for (x, y, p) in img.enumerate_pixels_mut() {
            if (x as f64 - 680.0).hypot(y as f64 - 420.0) <= 20.0 {
                *p = Rgb(rgb);
            }
        }
        detector().detect(&img)
    };
    let found = shaded([96, 66, 34]);
    let [b] = found.balls.as_slice() else {
        panic!("{:#?}", found.balls)
    };
    assert!((b.pixel[0] - 560.0).abs() < 2.0, "{b:?}");
    // A ball as dark, of another hue (red on cork), is one.
    let found = shaded([110, 22, 26]);
    assert_eq!(found.balls.len(), 2, "{:#?}", found.rejected);
    assert!(
        found
            .balls
            .iter()
            .any(|b| b.color == "red" && (b.pixel[0] - 680.0).abs() < 2.0)
    );
}

#[test]
fn a_square_lifted_off_the_table_is_no_ball() {
    // Beside a ball on the cork, a square of a ball's size and saturation (a bin's lit face, a
    // sticker): as round as a ball by its area and perimeter (π/4), not by its outline.
    let mut img = on_cork(vec![ball(560.0, 300.0, 18.0, ORANGE)]);
    for (x, y, p) in img.enumerate_pixels_mut() {
        if (x as f64 - 680.0).abs() <= 17.0 && (y as f64 - 420.0).abs() <= 17.0 {
            *p = Rgb([200, 110, 40]);
        }
    }
    let found = detector().detect(&img);
    let [b] = found.balls.as_slice() else {
        panic!("{:#?}", found.balls)
    };
    assert!((b.pixel[0] - 560.0).abs() < 2.0, "{b:?}");
}

#[test]
fn a_bare_cork_table_yields_no_ball() {
    let found = detector().detect(&on_cork(Vec::new()));
    assert!(found.balls.is_empty(), "{:#?}", found.balls);
}

/// What the detector made of the development frames from two unseen benches: balls of the
/// right colour within the frame's tolerance, balls missed, and reports that match no ball
/// (a wrong colour, a non-target, the table).
#[derive(Debug, Default, PartialEq)]
struct Score {
    right: usize,
    missed: usize,
    wrong: usize,
}

/// A change to a frame (a camera's, a bench's): the changed frame, where a pixel of the frame as
/// given lies in it, and the scale of its lengths.
type Changed = (RgbImage, Box<dyn Fn(f64, f64) -> (f64, f64)>, f64);

/// A named change.
type Change<'a> = (&'a str, Box<dyn Fn(&RgbImage) -> Changed>);

/// A changed frame whose pixels stay where they were.
fn unmoved(img: RgbImage) -> Changed {
    (img, Box::new(|u, v| (u, v)), 1.0)
}

/// The frame as given.
fn as_given(img: &RgbImage) -> Changed {
    unmoved(img.clone())
}

/// The frame resized to `width` pixels wide.
fn resized(width: u32) -> impl Fn(&RgbImage) -> Changed {
    move |img| {
        let k = f64::from(width) / f64::from(img.width());
        let h = (f64::from(img.height()) * k).round() as u32;
        let out = image::imageops::resize(img, width, h, image::imageops::FilterType::Lanczos3);
        (out, Box::new(move |u, v| (u * k, v * k)), k)
    }
}

/// The development frames' score, each frame changed by `change` (its truth with it).
fn score_dev_frames(change: impl Fn(&RgbImage) -> Changed) -> Option<Score> {
    let dir = hephaestus_realdata::path("benches")?;
    let text = std::fs::read_to_string(dir.join("truth.json")).unwrap();
    let truth: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut score = Score::default();
    for (file, frame) in truth["frames"].as_object().unwrap() {
        let (img, at, k) = change(&image::open(dir.join(file)).unwrap().to_rgb8());
        let found = detector().detect(&img);
        let tol = frame["tol_px"].as_f64().unwrap() * k;
        let balls = frame["balls"].as_array().unwrap();
        let mut used = vec![false; found.balls.len()];
        for b in balls {
            let (u, v) = at(b["pixel"][0].as_f64().unwrap(), b["pixel"][1].as_f64().unwrap());
            let hit = found.balls.iter().enumerate().position(|(k, f)| {
                !used[k]
                    && f.color == b["color"].as_str().unwrap()
                    && (f.pixel[0] - u).hypot(f.pixel[1] - v) <= tol
            });
            match hit {
                Some(k) => {
                    used[k] = true;
                    score.right += 1;
                }
                None => score.missed += 1,
            }
        }
        score.wrong += used.iter().filter(|u| !**u).count();
        eprintln!(
            "{file}: {:?}",
            found
                .balls
                .iter()
                .map(|b| (b.color.as_str(), b.pixel))
                .collect::<Vec<_>>()
        );
    }
    Some(score)
}

/// A green ball on cork as pale as the cork, beside a red one: the yellow fringe around it, where
/// its green and the cork's orange blur together, joins it to the table in one region, from
/// which the lift takes only the red ball (the more saturated). Green is no shade of the cork's
/// orange: its part of the region is judged alone, and it is a ball.
#[test]
fn a_ball_no_shade_of_the_table_is_judged_apart_from_it() {
    let red = ball(560.0, 300.0, 18.0, RED);
    let (cx, cy, r) = (650.0, 420.0, 18.0);
    let mut img = on_cork(vec![red]);
    for (x, y, p) in img.enumerate_pixels_mut() {
        let d = (x as f64 - cx).hypot(y as f64 - cy);
        if d <= r {
            // Hue 116°, saturation 0.45: the cork's.
            *p = Rgb([70, 120, 66]);
        } else if d <= r + 3.0 {
            // Hue 50°, saturation 0.43.
            *p = Rgb([140, 130, 80]);
        }
    }
    let found = detector().detect(&img);
    let mut colors: Vec<&str> = found.balls.iter().map(|b| b.color.as_str()).collect();
    colors.sort();
    assert_eq!(colors, ["green", "red"], "{:#?}", found.rejected);
    let green = found.balls.iter().find(|b| b.color == "green").unwrap();
    assert!(
        (green.pixel[0] - cx).hypot(green.pixel[1] - cy) < 1.0,
        "{green:?}"
    );
}

/// A pink ball on cork, its dark limb between it and a ring where it blurs with the cork, red:
/// the ring is no red ball (what it holds is the pink ball, not a highlight to fill), and the
/// pink ball is no target.
#[test]
fn a_ring_around_another_ball_is_no_ball() {
    const PINK: [u8; 3] = [180, 50, 100];
    let mut img = Scene::new(640, 480).paint();
    let (cx, cy, r) = (320.0, 240.0, 18.0);
    for (x, y, p) in img.enumerate_pixels_mut() {
        let d = (x as f64 - cx).hypot(y as f64 - cy);
        if d <= r {
            *p = Rgb(PINK);
        } else if d <= r + 1.5 {
            *p = Rgb([40, 30, 35]);
        } else if d <= r + 4.5 {
            *p = Rgb(RED);
        }
    }
    let found = detector().detect(&img);
    assert!(found.balls.is_empty(), "{:#?}", found.balls);
    assert!(
        found
            .rejected
            .iter()
            .any(|r| matches!(r.why, hephaestus_vision::RejectReason::NotATarget { .. })),
        "{:#?}",
        found.rejected
    );
}

#[test]
fn another_kits_ball_tells_the_frames_ball_size() {
    // The light-wood bench's frame, painted: one yellow ball, a pink foam ball of another kit
    // beside it, and a red blob half their size (the tip of the arm's red link).
    const PINK: [u8; 3] = [180, 50, 100];
    let frame = |balls| {
        let mut s = Scene::new(640, 480);
        s.balls = balls;
        detector().detect(&s.paint())
    };
    let (yellow, red) = (ball(500.0, 150.0, 24.0, YELLOW), ball(240.0, 150.0, 11.0, RED));
    // One ball alone says nothing of the kit's size: the blob may be a ball as well as not.
    let alone = frame(vec![yellow, red]);
    assert_eq!(alone.balls.len(), 2, "{:#?}", alone.balls);
    // The pink ball is no ball to sort, but a ball's size: the blob is too small for one. So it
    // is when the pink ball's dark side is lost (r 17, 0.71 of the yellow one: the two agree on a
    // size within a third, and the kit's is their median, 20.5, not the smaller one).
    for pink in [22.0, 17.0] {
        let found = frame(vec![yellow, ball(420.0, 160.0, pink, PINK), red]);
        let [b] = found.balls.as_slice() else {
            panic!("pink r {pink}: {:#?}", found.balls)
        };
        assert_eq!(b.color, "yellow");
        assert!(
            found.rejected.iter().any(
                |r| matches!(r.why, hephaestus_vision::RejectReason::WrongSize { .. })
                    && (r.pixel[0] - 240.0).abs() < 2.0
            ),
            "pink r {pink}: {:#?}",
            found.rejected
        );
    }
}

/// The cork and light-wood frames: every ball right and none wrong (6 of 6), the goal, held. The
/// two frames of older arms added to the development set since (`ward-mint-640`,
/// `teal-on-cork-640`) bring four balls' worth of new trouble: the teal ball is found, the pale
/// mint-green one is missed and a red region of ward-mint's 3D-printed arm is taken for a ball.
/// The ratchet holds that level (8 right of 9, 1 wrong) until the detector gets them. 5 right
/// of the first 6 before the small dark green
/// ball on the cork bench was found, lit on one side only and at the radius range's floor (its
/// shaded rim drifts out of green's band, and the row test asked more than a disc at the floor
/// has); 4 before the orange one, which a black cable parts, was joined once the circle through
/// an outline was refitted to its inliers until it held; 2 right and 2 wrong before that.
#[test]
fn the_unseen_benches_development_frames() {
    let Some(score) = score_dev_frames(as_given) else {
        return;
    };
    eprintln!("{score:?}");
    assert!(score.right >= 8, "{score:?}");
    assert!(score.wrong <= 1, "{score:?}");
}

/// The same frames, every one 1280 pixels wide: the light-wood frame twice its size, the cork
/// one two thirds of it. The ball filter's pixel figures follow the width, but a table's fringe
/// follows the camera's resolution: the wood's yellow ball kept a fringe through the first
/// opening at twice the size until a piece of a ball's size was opened again by its own. The
/// cork's orange ball is joined across its cable at this size too since a joined region needs
/// 0.55 of its outline on its circle, not a lifted piece's 0.6 (0.58 here): 6 right of the
/// first 6 (4 before the small green ball was found); with the two frames added since, 8 right
/// of 9 and none wrong (the pale mint ball missed; at this size ward-mint's arm is no ball).
#[test]
fn the_development_frames_hold_at_another_resolution() {
    let Some(score) = score_dev_frames(resized(1280)) else {
        return;
    };
    eprintln!("{score:?}");
    assert!(score.right >= 8, "{score:?}");
    assert_eq!(score.wrong, 0, "{score:?}");
}

/// The same frames as another frame of those benches may come: mirrored and turned, exposed a
/// third darker or brighter, blurred, JPEG-compressed, under a warmer or a colder light (red and
/// blue gains, whites clipping), through another tone curve (gamma 0.8 and 1.25), paler
/// (saturation × 0.8) and noisier (σ 4 levels a channel). A ratchet of the totals over these
/// fifteen changes (90 balls), not the goal: 84 right, 2 reports that match no ball (83 and 3
/// before a ball of a class no shade of the table's reaches was judged apart from the table it
/// was lifted off: the large green at gamma 1.25; 81 before a frame noisier than σ 2.5 was
/// smoothed by its 3×3 mean: the noisier one 3 → 5 right).
///
/// Over the first eleven (66 balls): 64 right and 2 reports. Before, 59: a joined region needed as
/// much of its outline on its circle as a lifted piece (the cork's orange ball at other sizes,
/// exposures and lights); 56: a grown region's inlets were not closed (the large green ball under
/// a warmer light, after JPEG, at 5⁄4 the size); 45: the small green ball's shaded rim was not
/// grown into and the row test asked more than a disc at the floor has; 44: an undecided colour
/// was not decided by the frame's other balls (the blurred cork's yellow); 36: the light's colour
/// was not checked against the whites nor the outline circle refitted. 4 reports before the
/// frame's ball size was its balls' median (of two, their mean), agreed within a third: the red
/// link's tip on the light-wood bench, darker and blurred.
///
/// Left: the light-wood's yellow ball when brighter, paler or at gamma 0.8 (its light-wood strip
/// joins it: no longer round, and not more saturated than the ball to lift it off); the cork's
/// large green ball at gamma 0.8 (elongated, its shaded side lost); the cork's orange ball after
/// JPEG and noisier. The reports: the red link's tip when the light-wood frame is brighter or
/// paler (its yellow ball lost, nothing tells the ball size).
///
/// With the two frames of older arms added to the set since (`ward-mint-640`, `teal-on-cork-640`:
/// 135 balls over the changes, not 90), 115 right and 6 wrong: ward-mint's pale mint ball is
/// missed under most changes, and a red region of its 3D-printed arm reported as a ball when the
/// frame is mirrored, warmer, paler or noisier. The ratchet holds that level.
#[test]
#[ignore = "detects 30 frames (a few seconds in release, longer in a debug build)"]
fn the_development_frames_hold_under_a_cameras_changes() {
    // Each pixel's channels (0–1) changed by `f`.
    let mapped = |img: &RgbImage, f: &dyn Fn([f64; 3]) -> [f64; 3]| {
        let mut out = img.clone();
        for p in out.pixels_mut() {
            let v = f(p.0.map(|c| f64::from(c) / 255.0));
            p.0 = v.map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8);
        }
        out
    };
    let scaled = move |img: &RgbImage, gains: [f64; 3]| {
        mapped(img, &|v| {
            std::array::from_fn(|c| (v[c] * gains[c] * 255.0).floor() / 255.0)
        })
    };
    let jpeg = |img: &RgbImage| {
        let mut bytes = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 70)
            .encode_image(img)
            .unwrap();
        image::load_from_memory(&bytes).unwrap().to_rgb8()
    };
    let changes: Vec<Change> = vec![
        (
            "mirrored",
            Box::new(|img: &RgbImage| -> Changed {
                let w = f64::from(img.width());
                (
                    imageops::flip_horizontal(img),
                    Box::new(move |u, v| (w - 1.0 - u, v)),
                    1.0,
                )
            }),
        ),
        (
            "flipped",
            Box::new(|img: &RgbImage| -> Changed {
                let h = f64::from(img.height());
                (
                    imageops::flip_vertical(img),
                    Box::new(move |u, v| (u, h - 1.0 - v)),
                    1.0,
                )
            }),
        ),
        (
            "turned",
            Box::new(|img: &RgbImage| -> Changed {
                let (w, h) = (f64::from(img.width()), f64::from(img.height()));
                (
                    imageops::rotate180(img),
                    Box::new(move |u, v| (w - 1.0 - u, h - 1.0 - v)),
                    1.0,
                )
            }),
        ),
        (
            "darker",
            Box::new(move |img: &RgbImage| unmoved(scaled(img, [0.7; 3]))),
        ),
        (
            "brighter",
            Box::new(move |img: &RgbImage| unmoved(scaled(img, [1.3; 3]))),
        ),
        (
            "blurred",
            Box::new(move |img: &RgbImage| unmoved(imageops::blur(img, 1.5))),
        ),
        (
            "smaller",
            Box::new(|img: &RgbImage| resized(img.width() * 3 / 4)(img)),
        ),
        (
            "larger",
            Box::new(|img: &RgbImage| resized(img.width() * 5 / 4)(img)),
        ),
        ("jpeg", Box::new(move |img: &RgbImage| unmoved(jpeg(img)))),
        (
            "warmer",
            Box::new(move |img: &RgbImage| unmoved(scaled(img, [1.15, 1.0, 0.8]))),
        ),
        (
            "colder",
            Box::new(move |img: &RgbImage| unmoved(scaled(img, [0.85, 1.0, 1.2]))),
        ),
        (
            "gamma 0.8",
            Box::new(move |img: &RgbImage| unmoved(mapped(img, &|v| v.map(|c| c.powf(0.8))))),
        ),
        (
            "gamma 1.25",
            Box::new(move |img: &RgbImage| unmoved(mapped(img, &|v| v.map(|c| c.powf(1.25))))),
        ),
        (
            "paler",
            Box::new(move |img: &RgbImage| {
                unmoved(mapped(img, &|v| {
                    let mean = v.iter().sum::<f64>() / 3.0;
                    v.map(|c| mean + 0.8 * (c - mean))
                }))
            }),
        ),
        (
            "noisier",
            Box::new(move |img: &RgbImage| {
                // Uniform noise of σ 4 levels in every channel of every pixel, the same each run.
                let rng = std::cell::RefCell::new(SmallRng::seed_from_u64(24));
                let a = 4.0 * 3f64.sqrt() / 255.0;
                unmoved(mapped(img, &|v| {
                    v.map(|c| c + rng.borrow_mut().random_range(-a..a))
                }))
            }),
        ),
    ];
    let mut total = Score::default();
    for (name, change) in &changes {
        let Some(score) = score_dev_frames(change) else {
            return;
        };
        eprintln!("{name}: {score:?}");
        total.right += score.right;
        total.missed += score.missed;
        total.wrong += score.wrong;
    }
    eprintln!("{total:?}");
    assert!(total.right >= 115, "{total:?}");
    assert!(total.wrong <= 6, "{total:?}");
}

/// A dark green ball lit from one side on a painted board: its lit half is green material, its
/// dark half is not. The half-moon alone is too thin for a ball; grown into its dark half it is
/// one, centred where the whole ball is. The dark half may be below the value floor (V 0.09 <
/// 0.12) but of green's hue, or lit by the room and drifted out of green's band towards cyan
/// (177°, beyond 170°), as the cork bench's small green ball is.
#[test]
fn a_ball_lit_from_one_side_is_grown_into_its_dark_half() {
    for dark in [Rgb([10, 23, 15]), Rgb([31, 51, 50])] {
        let mut img = Scene::new(400, 300).paint();
        let (cx, cy, r) = (200.0, 160.0, 22.0);
        for (x, y, p) in img.enumerate_pixels_mut() {
            let (dx, dy) = (x as f64 - cx, y as f64 - cy);
            if dx.hypot(dy) <= r {
                *p = if dx < 0.0 { Rgb([40, 120, 70]) } else { dark };
            }
        }
        let found = detector().detect(&img);
        assert_eq!(found.balls.len(), 1, "{dark:?}: {:#?}", found.rejected);
        let b = &found.balls[0];
        assert_eq!(b.color, "green");
        assert!((b.pixel[0] - cx).hypot(b.pixel[1] - cy) < 2.0, "{dark:?}: {b:?}");
    }
}

/// A black cable 8 px wide laid across the whole of `img` along the line through (`x0`, `y0`)
/// and (`x1`, `y1`).
fn cable(img: &mut image::RgbImage, (x0, y0): (f64, f64), (x1, y1): (f64, f64)) {
    let (dx, dy) = (x1 - x0, y1 - y0);
    let len = dx.hypot(dy);
    for (x, y, p) in img.enumerate_pixels_mut() {
        let off = ((x as f64 - x0) * dy - (y as f64 - y0) * dx).abs() / len;
        if off <= 4.0 {
            *p = Rgb([28, 27, 30]);
        }
    }
}

/// A cable across a ball, off its centre, parts it into a sliver and a cut disc: each alone too
/// small or of no ball's shape. Closed across the cable they are one ball, where the whole ball
/// is, on the board and on a cork table (the pieces lifted off it); a ball found without the
/// sliver a cable cuts off it is found again with it, where it is; so is one that touches
/// another ball. Two balls' halves a ball apart, and two LED-sized glows side by side, stay
/// apart.
#[test]
fn a_cable_across_a_ball_does_not_part_it() {
    let balls = vec![
        ball(200.0, 300.0, 18.0, ORANGE),
        ball(560.0, 300.0, 18.0, RED),
        ball(300.0, 450.0, 30.0, YELLOW),
    ];
    let mut img = on_cork(balls.clone());
    // 3 px below the first ball's centre, 3 px above the second's.
    cable(&mut img, (200.0, 303.0), (560.0, 297.0));
    // 17 px right of the third's: a sliver cut off a ball that is round enough without it, but
    // centred off.
    cable(&mut img, (317.0, 0.0), (317.0, 600.0));
    let found = detector().detect(&img);
    assert_eq!(found.balls.len(), 3, "{:#?}", found.rejected);
    for (truth, color) in balls.iter().zip(["orange", "red", "yellow"]) {
        let b = found
            .balls
            .iter()
            .find(|b| b.color == color)
            .unwrap_or_else(|| panic!("no {color} ball: {:#?}", found.balls));
        assert!(dist(b, truth) < 2.5, "{b:?}");
        assert!((b.radius_px - truth.radius).abs() < 2.5, "{b:?}");
    }
    // A cable across a ball that touches another: the pair is carved, the other ball found, and
    // the cut ball's half beside it joined with its half across the cable.
    let mut s = Scene::new(400, 300);
    let pair = vec![ball(180.0, 150.0, 18.0, RED), ball(216.0, 150.0, 18.0, ORANGE)];
    s.balls = pair.clone();
    let mut img = s.paint();
    cable(&mut img, (181.0, 0.0), (181.0, 300.0));
    let found = detector().detect(&img);
    assert_eq!(found.balls.len(), 2, "{:#?}", found.rejected);
    for (truth, color) in pair.iter().zip(["red", "orange"]) {
        let b = found.balls.iter().find(|b| b.color == color).unwrap();
        assert!(dist(b, truth) < 2.5, "{b:?}");
    }
    // Halves of two balls, 40 px apart across a cable 8 px wide: each a half disc, together no
    // ball.
    let mut s = Scene::new(400, 300);
    s.balls = vec![ball(150.0, 150.0, 18.0, ORANGE), ball(250.0, 150.0, 18.0, ORANGE)];
    let mut img = s.paint();
    let board = Scene::new(400, 300).paint();
    for (x, y, p) in img.enumerate_pixels_mut() {
        if (150..250).contains(&x) {
            *p = *board.get_pixel(x, y);
        }
    }
    cable(&mut img, (200.0, 0.0), (200.0, 300.0));
    let found = detector().detect(&img);
    assert!(found.balls.is_empty(), "{:#?}", found.balls);
    // Two red glows of a third of a ball's radius, 4 px apart.
    let mut s = Scene::new(400, 300);
    s.balls = vec![ball(190.0, 150.0, 8.0, RED), ball(210.0, 150.0, 8.0, RED)];
    let found = detector().detect(&s.paint());
    assert!(found.balls.is_empty(), "{:#?}", found.balls);
}

#[test]
fn an_over_exposed_ball_is_clipped_not_a_confident_colour() {
    // A yellow ball ×1.5 too bright: red and green at the ceiling, the hue gone.
    let mut img = Scene::new(400, 300).paint();
    for (x, y, p) in img.enumerate_pixels_mut() {
        if (x as f64 - 200.0).hypot(y as f64 - 150.0) <= 20.0 {
            *p = Rgb([255, 255, 70]);
        }
    }
    let found = detector().detect(&img);
    assert!(found.balls.is_empty(), "{:#?}", found.balls);
    let clipped: Vec<_> = found
        .rejected
        .iter()
        .filter(|r| matches!(r.why, hephaestus_vision::RejectReason::Clipped { .. }))
        .collect();
    assert_eq!(clipped.len(), 1, "{:#?}", found.rejected);
    assert!((clipped[0].pixel[0] - 200.0).abs() < 2.0, "{:?}", clipped[0]);
    assert!(
        clipped[0].why.to_string().contains("lower the exposure"),
        "{}",
        clipped[0].why
    );
}

#[test]
fn a_ball_cut_by_the_frame_edge_is_found_and_said_partial() {
    // Left edge: 45 % of the disc in view; bottom edge: 70 %.
    let mut s = Scene::new(800, 600);
    s.balls = vec![ball(4.0, 300.0, 20.0, ORANGE), ball(400.0, 592.0, 20.0, RED)];
    let found = detector().detect(&s.paint());
    assert_eq!(found.balls.len(), 2, "{:#?}", found.rejected);
    for b in &found.balls {
        let truth = if b.color == "orange" {
            (4.0, 300.0)
        } else {
            (400.0, 592.0)
        };
        assert!(b.partial, "{b:?}");
        // The centre from the circle through the visible arc, not the centroid of what is seen.
        assert!((b.pixel[0] - truth.0).hypot(b.pixel[1] - truth.1) < 2.0, "{b:?}");
        assert!((b.radius_px - 20.0).abs() < 2.0, "{b:?}");
    }
    // A whole ball is not partial.
    s.balls = vec![ball(400.0, 300.0, 20.0, ORANGE)];
    let found = detector().detect(&s.paint());
    assert!(!found.balls[0].partial);
}

/// The course's own 40 calibration photos hold no ball: what the detector reports there is
/// false. A ratchet: 1 today (an orange piece carved at the frame's top edge out of the arm's
/// wires), 3 before the size and bar rules (another such piece, and one of the brown table in a
/// corner), 7 with the detector of commit 5ea01f3 (red pieces along the top edge besides). Slow
/// in debug builds (40 PNGs); CI runs it.
#[test]
#[ignore]
fn no_ball_is_found_on_the_course_calibration_photos() {
    let Some(false_balls) = balls_in_photos("calib-hephaestus-a", 40) else {
        return;
    };
    assert!(false_balls.len() <= 1, "{false_balls:#?}");
}

/// Nor do the 12 plate photos of an unseen bench at 1080p (`benches/calib-brent-dev`): a
/// light-wood table in the warm bands, the arm's red base, cables, a laptop, a keyboard.
#[test]
#[ignore]
fn no_ball_is_found_on_an_unseen_benchs_plate_photos() {
    let Some(false_balls) = balls_in_photos("benches/calib-brent-dev", 12) else {
        return;
    };
    assert!(false_balls.is_empty(), "{false_balls:#?}");
}

/// Every ball detected in the `count` photos of `set` (under the shared real data), with its
/// photo; `None` when the set is absent.
fn balls_in_photos(
    set: &str,
    count: usize,
) -> Option<Vec<(std::ffi::OsString, hephaestus_vision::BallColor, [f64; 2])>> {
    let dir = hephaestus_realdata::path(set)?;
    let entries = std::fs::read_dir(&dir).unwrap();
    let mut photos: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
    photos.sort();
    assert_eq!(photos.len(), count);
    let d = detector();
    let mut balls = Vec::new();
    for p in &photos {
        let found = d.detect(&image::open(p).unwrap().to_rgb8());
        balls.extend(
            found
                .balls
                .iter()
                .map(|b| (p.file_name().unwrap().to_owned(), b.color.clone(), b.pixel)),
        );
    }
    Some(balls)
}

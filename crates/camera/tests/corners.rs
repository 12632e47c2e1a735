//! The corner detector on rendered views with exact truth, and on the real photos.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use hephaestus_camera::Board;
use hephaestus_camera::*;

mod common;

use common::{benchmark_view, poses, truth};
use nalgebra::Vector3;

#[test]
fn one_rendered_view_gives_exact_corners() {
    let board = Board {
        cols: 9,
        rows: 6,
        square_mm: 25.0,
    };
    let cam = truth("pinhole");
    let pose = poses(&board)[2];
    let img = board.render(&cam, &pose, 30, 220, 128);
    let det = detect_corners(&img, &CornerParams::default()).unwrap();
    assert_eq!((det.cols, det.rows, det.corners.len()), (9, 6, 54));
    let truth_px = board.project_corners(&cam, &pose);
    for c in &det.corners {
        let (_, t) = truth_px.iter().find(|(idx, _)| *idx == c.index).unwrap();
        assert!(
            (c.pixel - t).norm() < 0.15,
            "{:?}: {:.3} px off",
            c.index,
            (c.pixel - t).norm()
        );
    }
}

/// The benchmark's view: every corner, to within 0.04 px on average (the refinement's
/// gradients smoothed across the edges: central differences left 0.050 px).
#[test]
fn the_benchmark_view_is_refined_to_hundredths_of_a_pixel() {
    let (board, camera, pose) = benchmark_view();
    let img = board.render(&camera, &pose, 30, 220, 128);
    let det = detect_corners(&img, &CornerParams::default()).unwrap();
    assert_eq!((det.cols, det.rows, det.corners.len()), (9, 6, 54));
    let truth_px = board.project_corners(&camera, &pose);
    let errors: Vec<f64> = det
        .corners
        .iter()
        .map(|c| {
            let (_, t) = truth_px.iter().find(|(idx, _)| *idx == c.index).unwrap();
            (c.pixel - t).norm()
        })
        .collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let worst = errors.iter().copied().fold(0.0, f64::max);
    assert!(mean <= 0.04, "mean {mean:.4} px");
    assert!(worst < 0.2, "worst {worst:.4} px");
}

/// Slow in debug builds (40 rendered views); CI runs it in release.
#[test]
#[ignore]
fn rendered_views_give_exact_corners_in_a_consistent_frame() {
    let board = Board {
        cols: 9,
        rows: 6,
        square_mm: 25.0,
    };
    for model in ["pinhole", "fisheye"] {
        let cam = truth(model);
        let (mut sq, mut n, mut worst) = (0.0, 0usize, 0.0f64);
        let mut views = Vec::new();
        for (k, pose) in poses(&board).iter().enumerate() {
            let img = board.render(&cam, pose, 30, 220, 128);
            let truth_px = board.project_corners(&cam, pose);
            let det = detect_corners(&img, &CornerParams::default())
                .unwrap_or_else(|e| panic!("{model} view {k}: {e}"));
            // Every visible corner away from the border is found.
            let inner = truth_px
                .iter()
                .filter(|(_, p)| p.x > 12.0 && p.y > 12.0 && p.x < 788.0 && p.y < 588.0)
                .count();
            assert!(
                det.corners.len() >= inner,
                "{model} view {k}: {} of {inner}",
                det.corners.len()
            );
            // The whole 9×6 board is seen: its frame is the board's own (x along the 9, dark origin).
            assert_eq!((det.cols, det.rows), (9, 6), "{model} view {k}");
            assert!(!det.ambiguous_origin);
            for c in &det.corners {
                let (_, t) = truth_px
                    .iter()
                    .find(|(idx, _)| *idx == c.index)
                    .unwrap_or_else(|| panic!("{model} view {k}: index {:?} has no truth", c.index));
                let e = (c.pixel - t).norm();
                worst = worst.max(e);
                sq += e * e;
                n += 1;
            }
            views.push(View {
                board: det
                    .corners
                    .iter()
                    .map(|c| board.corner(c.index.0, c.index.1))
                    .collect(),
                image: det.corners.iter().map(|c| c.pixel).collect(),
            });
        }
        let rms = (sq / n as f64).sqrt();
        assert!(rms <= 0.1, "{model}: corner RMS {rms:.3} px (worst {worst:.3})");
        // And the calibration from detected corners recovers the camera.
        let cal = calibrate(&views, cam.image_size, cam.distortion).unwrap();
        for (got, want) in [
            (cal.camera.fx, cam.fx),
            (cal.camera.fy, cam.fy),
            (cal.camera.cx, cam.cx),
            (cal.camera.cy, cam.cy),
        ] {
            assert!((got / want - 1.0).abs() < 0.002, "{model}: {got} vs {want}");
        }
    }
}

#[test]
fn blank_and_random_images_have_no_board() {
    let blank = image::GrayImage::from_pixel(640, 480, image::Luma([128]));
    assert!(matches!(
        detect_corners(&blank, &CornerParams::default()),
        Err(BoardError::NotFound { .. })
    ));
    let mut s = 7u32;
    let noise = image::GrayImage::from_fn(640, 480, |_, _| {
        s = s.wrapping_mul(1_103_515_245).wrapping_add(12_345);
        image::Luma([(s >> 24) as u8])
    });
    assert!(detect_corners(&noise, &CornerParams::default()).is_err());
}

fn real_dir() -> Option<std::path::PathBuf> {
    hephaestus_realdata::path("calib-hephaestus-a")
}

/// The images of `dir` in name order, each searched for the board of `options`.
fn photos_in(dir: &std::path::Path, options: &PhotoOptions) -> Vec<Photo> {
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| {
            find_board(
                p.display().to_string(),
                &image::open(p).unwrap().to_luma8(),
                options,
            )
        })
        .collect()
}

/// Slow in debug builds (40 PNG decodes); CI runs it in release.
/// The real photos: a board in every one of the 40 (OpenCV's findChessboardCornersSB finds 16
/// valid), 39 kept by the calibration (Image6 rejected), and the fisheye calibration's RMS
/// where it has been (0.279 px) within 2 %: a change to the corners must not cost real views.
#[test]
#[ignore]
fn real_calibration_photos() {
    let Some(dir) = real_dir() else {
        return;
    };
    let options = PhotoOptions::new(25.0);
    let photos = photos_in(&dir, &options);
    for d in photos.iter().filter_map(|p| p.board.as_ref().ok()) {
        assert!(d.corners.len() >= 12);
    }
    let found = photos.iter().filter(|p| p.board.is_ok()).count();
    assert_eq!(photos.len(), 40);
    assert_eq!(found, 40, "board found in {found} of 40");
    let result = calibrate_photos(&photos, &options).unwrap();
    let cal = &result.calibration;
    assert_eq!(result.used.len(), 39);
    assert!(
        result
            .used
            .iter()
            .all(|&k| !photos[k].name.ends_with("Image6.png")),
        "Image6 (0.77 px, the outlier) used"
    );
    assert!(cal.rms < 0.279 * 1.02, "fisheye RMS {:.4} px", cal.rms);
    // The wide-angle lens: strongly barrel-distorted.
    let Distortion::Fisheye { k1, .. } = cal.camera.distortion else {
        unreachable!()
    };
    assert!(k1 < -0.1, "k1 {k1}");
}

#[test]
fn undistorted_images_have_straight_lines() {
    let board = Board {
        cols: 9,
        rows: 6,
        square_mm: 25.0,
    };
    let cam = truth("pinhole");
    let pose = poses(&board)[5];
    let gray = board.render(&cam, &pose, 30, 220, 128);
    let rgb = image::DynamicImage::ImageLuma8(gray).to_rgb8();
    let flat = UndistortMap::new(&cam).apply(&rgb).unwrap();
    let det = detect_corners(
        &image::DynamicImage::ImageRgb8(flat).to_luma8(),
        &CornerParams::default(),
    )
    .unwrap();
    // In the undistorted image the corners are the ideal pinhole projections.
    let ideal = Camera {
        distortion: Distortion::none_pinhole(),
        ..cam
    };
    let mut worst = 0.0f64;
    for c in &det.corners {
        let b = board.corner(c.index.0, c.index.1);
        let p = ideal
            .project(&(pose * nalgebra::Point3::new(b.x, b.y, 0.0)).coords)
            .unwrap();
        worst = worst.max((p - c.pixel).norm());
    }
    assert!(det.corners.len() >= 40);
    assert!(
        worst < 0.35,
        "worst corner {worst:.3} px from the ideal projection"
    );
}

/// A 1920×1080 webcam looking down at a 10×4-corner board close by: squares of 80–150 px,
/// nearly head-on, over a desk of fine wood grain, a keyboard or cables, the board filling
/// most of the frame at the closest, defocused a little, lit from one side, with sensor noise.
/// Every corner of the board must be found, where it is. Slow (five 1080p renders, ~3 s each): CI runs it.
#[test]
#[ignore]
fn large_close_boards_at_1080p_over_textured_desks_are_found_whole() {
    let board = Board {
        cols: 10,
        rows: 4,
        square_mm: 25.0,
    };
    let cam = Camera {
        image_size: [1920, 1080],
        fx: 1400.0,
        fy: 1400.0,
        cx: 962.0,
        cy: 538.0,
        distortion: Distortion::none_pinhole(),
    };
    // A little hash noise, the same for the same pixel.
    let noise = |x: f64, y: f64| {
        let h = ((x * 12.9898 + y * 78.233).sin() * 43758.5453).fract();
        h * 2.0 - 1.0
    };
    let wood = |x: f64, y: f64| {
        let grain = (std::f64::consts::TAU * (x * 0.96 + y * 0.28) / 5.0 + 3.0 * (y / 37.0).sin()).sin();
        (150.0 + 45.0 * grain + 12.0 * noise(x, y)).clamp(0.0, 255.0) as u8
    };
    let keyboard = |x: f64, y: f64| {
        let (kx, ky) = (x.rem_euclid(46.0), y.rem_euclid(46.0));
        let gap = kx < 6.0 || ky < 6.0;
        let letter = (14.0..18.0).contains(&kx) && (12.0..34.0).contains(&ky)
            || (14.0..32.0).contains(&kx) && (20.0..24.0).contains(&ky);
        if gap {
            190
        } else if letter {
            200
        } else {
            35
        }
    };
    let cables = |x: f64, y: f64| {
        let on_cable = (0..6).any(|k| {
            let k = k as f64;
            let centre = 90.0 + 170.0 * k + 60.0 * ((x + 300.0 * k) / 210.0).sin();
            (y - centre).abs() < 7.0
        });
        if on_cable {
            25
        } else {
            (120.0 + 20.0 * noise(x, y)) as u8
        }
    };
    type Desk<'a> = &'a dyn Fn(f64, f64) -> u8;
    let desks: [(&str, Desk); 3] = [("wood", &wood), ("keyboard", &keyboard), ("cables", &cables)];
    let (cw, ch) = (4.5 * 25.0, 1.5 * 25.0);
    for (k, square_px) in [80.0, 100.0, 125.0, 150.0, 110.0].into_iter().enumerate() {
        let (desk, background) = desks[k % desks.len()];
        let z = cam.fx * board.square_mm / square_px;
        // Head-on to 6° off, turned in the image by up to 12°.
        let a = k as f64 * 1.7 + 0.4;
        let r = Vector3::new(0.1 * a.sin(), 0.08 * a.cos(), 0.2 * (0.7 * a).sin());
        let rot = nalgebra::Rotation3::new(r);
        let t = Vector3::new(15.0 * a.cos(), 10.0 * a.sin(), z) - rot * Vector3::new(cw, ch, 0.0);
        let pose = pose_from(&r, &t);
        let sharp = board.render_over(&cam, &pose, 35, 215, background);
        // As a webcam gives it: defocused at this range (σ 2.5 px), lit unevenly (a lamp to one
        // side, 45 % darker across the frame), sensor noise.
        let blurred = image::imageops::blur(&sharp, 2.5);
        let img = image::GrayImage::from_fn(1920, 1080, |x, y| {
            let light = 1.0 - 0.45 * (x as f64 / 1920.0) * (0.6 + 0.4 * y as f64 / 1080.0);
            let v = blurred.get_pixel(x, y)[0] as f64 * light + 6.0 * noise(x as f64, y as f64);
            image::Luma([v.round().clamp(0.0, 255.0) as u8])
        });
        let truth_px = board.project_corners(&cam, &pose);
        assert_eq!(
            truth_px.len(),
            40,
            "{square_px} px over {desk}: the whole board is in view"
        );
        let det = detect_corners(&img, &CornerParams::default())
            .unwrap_or_else(|e| panic!("{square_px} px squares over {desk}: {e}"));
        assert_eq!(
            (det.cols, det.rows),
            (10, 4),
            "{square_px} px squares over {desk}"
        );
        // 11 × 5 squares look the same turned half round: either labelling is the board.
        let worst = |turned: bool| {
            det.corners
                .iter()
                .map(|c| {
                    let (i, j) = c.index;
                    let index = if turned { (9 - i, 3 - j) } else { (i, j) };
                    let (_, t) = truth_px.iter().find(|(idx, _)| *idx == index).unwrap();
                    (c.pixel - t).norm()
                })
                .fold(0.0, f64::max)
        };
        let off = worst(false).min(worst(true));
        // Defocus and noise move a corner by up to 0.4 px here. (With stronger defocus, σ 4 px,
        // the second refinement at the squares' scale is what keeps the worst to 0.8 px: the
        // first pass's 15 px window alone leaves 1.5 px.)
        assert!(off < 0.5, "{square_px} px over {desk}: a corner {off:.3} px off");
    }
}

/// Slow in debug builds (PNG decodes); CI runs it. A fisheye fit started from a deliberately bad
/// guess (principal point in a corner, focal length a third of the width) still lands within
/// 5 % of the pinhole fit's principal point: the fit also starts from the pinhole one and keeps
/// the better plausible result.
#[test]
#[ignore]
fn a_fisheye_fit_from_a_bad_guess_lands_where_the_pinhole_fit_does() {
    let Some(dir) = real_dir() else {
        return;
    };
    let views: Vec<View> = photos_in(&dir, &PhotoOptions::new(25.0))
        .iter()
        .step_by(3)
        .filter_map(|p| Some(View::from_detection(p.board.as_ref().ok()?, 25.0)))
        .collect();
    let size = [800, 600];
    let pinhole = calibrate(&views, size, Distortion::none_pinhole())
        .unwrap()
        .camera;
    let bad = Start {
        fx: 260.0,
        fy: 260.0,
        cx: 60.0,
        cy: 40.0,
    };
    let fisheye = calibrate_from(&views, size, Distortion::none_fisheye(), Some(bad))
        .unwrap()
        .camera;
    let off = (fisheye.cx - pinhole.cx).hypot(fisheye.cy - pinhole.cy);
    assert!(
        off < 0.05 * pinhole.cx.hypot(pinhole.cy),
        "fisheye ({:.1}, {:.1}) vs pinhole ({:.1}, {:.1})",
        fisheye.cx,
        fisheye.cy,
        pinhole.cx,
        pinhole.cy
    );
}

/// Slow in debug builds; CI runs it. Twelve 1080p photos from another bench of the course
/// (squares up to 120 px, motion blur, strong bending, a board on a black plate): OpenCV's
/// `findChessboardCornersSB` finds the whole 10 × 4 board in all twelve; so must this, and they
/// calibrate to well under a pixel.
#[test]
#[ignore]
fn the_1080p_set_of_another_bench() {
    let Some(dir) = hephaestus_realdata::path("benches/calib-brent-dev") else {
        return;
    };
    let options = PhotoOptions::new(25.0);
    let photos = photos_in(&dir, &options);
    assert_eq!(photos.len(), 12);
    for p in &photos {
        let board = p.board.as_ref().unwrap_or_else(|e| panic!("{}: {e}", p.name));
        assert_eq!((board.cols, board.rows), (10, 4), "{}", p.name);
        assert!(
            board.corners.len() >= 30,
            "{}: {} corners",
            p.name,
            board.corners.len()
        );
    }
    let result = calibrate_photos(&photos, &options).unwrap();
    assert!(
        result.calibration.rms < 1.0,
        "RMS {:.3} px",
        result.calibration.rms
    );
    assert_eq!(result.used.len(), 12);
}

//! Calibration on exact synthetic correspondences: the math alone, without the detector.

use hephaestus_camera::Board;
use hephaestus_camera::*;
use nalgebra::Vector2;

mod common;

use common::{poses, truth};

fn views(camera: &Camera, board: &Board, noise: f64) -> Vec<View> {
    let mut seed = 1u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    poses(board)
        .iter()
        .map(|p| {
            let c = board.project_corners(camera, p);
            View {
                board: c.iter().map(|((i, j), _)| board.corner(*i, *j)).collect(),
                image: c
                    .iter()
                    .map(|(_, px)| px + Vector2::new(rnd(), rnd()) * 2.0 * noise)
                    .collect(),
            }
        })
        .collect()
}

#[test]
fn recovers_both_models_from_exact_corners() {
    let board = Board::printed();
    for model in ["pinhole", "fisheye"] {
        let t = truth(model);
        let v = views(&t, &board, 0.0);
        let cal = calibrate(&v, t.image_size, t.distortion).unwrap();
        let c = cal.camera;
        for (got, want) in [(c.fx, t.fx), (c.fy, t.fy), (c.cx, t.cx), (c.cy, t.cy)] {
            assert!((got / want - 1.0).abs() < 1e-6, "{model}: {got} vs {want}");
        }
        assert!(cal.rms < 1e-6, "{model}: rms {}", cal.rms);
        for (got, want) in c
            .distortion
            .coefficients()
            .iter()
            .zip(t.distortion.coefficients())
        {
            assert!((got - want).abs() < 1e-5, "{model}: {got} vs {want}");
        }
    }
}

#[test]
fn noisy_corners_stay_within_a_fifth_of_a_percent() {
    let board = Board::printed();
    for model in ["pinhole", "fisheye"] {
        let t = truth(model);
        // Uniform noise of ±0.1 px (0.058 px RMS), like a good sub-pixel detector.
        let cal = calibrate(&views(&t, &board, 0.1), t.image_size, t.distortion).unwrap();
        let c = cal.camera;
        for (got, want) in [(c.fx, t.fx), (c.fy, t.fy), (c.cx, t.cx), (c.cy, t.cy)] {
            assert!((got / want - 1.0).abs() < 0.002, "{model}: {got} vs {want}");
        }
        assert!(cal.rms < 0.1, "{model}: rms {}", cal.rms);
        assert!(cal.std_errors.iter().all(|e| e.is_finite() && *e > 0.0));
        assert!(cal.std_errors[0] < 1.0, "fx standard error {}", cal.std_errors[0]);
    }
}

#[test]
fn an_outlier_view_is_rejected_with_a_reason() {
    let board = Board::printed();
    let t = truth("fisheye");
    let mut v = views(&t, &board, 0.05);
    // View 7's corners are shifted as a mis-detection would: rows slid by half a square.
    for (k, p) in v[7].image.iter_mut().enumerate() {
        if (k / 9) % 2 == 1 {
            p.x += 9.0;
        }
    }
    v[3].board.truncate(5);
    v[3].image.truncate(5);
    let RobustCalibration {
        calibration: cal,
        used,
        rejected,
    } = calibrate_robust(&v, t.image_size, t.distortion).unwrap();
    assert!(!used.contains(&7) && !used.contains(&3));
    assert!(
        rejected
            .iter()
            .any(|r| r.view == 7 && r.reason.contains("far above"))
    );
    assert!(
        rejected
            .iter()
            .any(|r| r.view == 3 && r.reason.contains("too few corners"))
    );
    assert!((cal.camera.fx / t.fx - 1.0).abs() < 0.002);
}

#[test]
fn extrinsics_and_pixel_round_trip() {
    let board = Board::printed();
    for model in ["pinhole", "fisheye"] {
        let t = truth(model);
        let pose = poses(&board)[4];
        let c = board.project_corners(&t, &pose);
        let view = View {
            board: c.iter().map(|((i, j), _)| board.corner(*i, *j)).collect(),
            image: c.iter().map(|(_, p)| *p).collect(),
        };
        let (est, rms) = extrinsics(&t, &view).unwrap();
        assert!(rms < 1e-6, "{rms}");
        assert!((est.translation.vector - pose.translation.vector).norm() < 1e-4);
        // pixel → board → pixel within 0.01 px everywhere in the image.
        for (u, v) in [(3.0, 4.0), (400.0, 300.0), (790.0, 590.0), (120.0, 500.0)] {
            let px = Vector2::new(u, v);
            if let Some(b) = pixel_to_board(&t, &est, &px) {
                let back = t
                    .project(&(est * nalgebra::Point3::new(b.x, b.y, 0.0)).coords)
                    .unwrap();
                assert!(
                    (back - px).norm() < 0.01,
                    "{model} ({u}, {v}): {}",
                    (back - px).norm()
                );
            }
        }
    }
}

#[test]
fn unprojection_converges_over_the_whole_image() {
    for model in ["pinhole", "fisheye"] {
        let t = truth(model);
        for v in (0..=600).step_by(50) {
            for u in (0..=800).step_by(50) {
                let px = Vector2::new(u as f64, v as f64);
                let ray = t
                    .unproject(&px)
                    .unwrap_or_else(|| panic!("{model}: no ray at ({u}, {v})"));
                let back = t.project(&(ray * 300.0)).unwrap();
                assert!((back - px).norm() < 1e-6, "{model} ({u}, {v})");
            }
        }
    }
}

#[test]
fn camera_files_round_trip_and_bad_ones_say_why() {
    let t = truth("fisheye");
    let text = t.to_toml();
    assert!(text.contains("model = \"fisheye\""));
    assert_eq!(Camera::from_toml(&text).unwrap(), t);
    let json = serde_json::to_string(&t).unwrap();
    assert!(
        json.contains("\"distortion\":[") && json.contains("\"model\":\"fisheye\""),
        "{json}"
    );
    assert_eq!(serde_json::from_str::<Camera>(&json).unwrap(), t);
    let err = Camera::from_toml(&text.replace("model = \"fisheye\"", "model = \"fisheye\"\nfocal = 3"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("focal"), "{err}");
    let err = Camera::from_toml(&text.replace("fisheye", "pinhole"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("5 coefficients"), "{err}");
}

#[test]
fn the_model_chosen_is_the_lens_the_views_came_through() {
    let board = Board::printed();
    for model in ["pinhole", "fisheye"] {
        let t = truth(model);
        let choice = choose_model(&views(&t, &board, 0.1), t.image_size).unwrap();
        assert_eq!(choice.chosen.name(), model, "{choice}");
        // The other model places the left-out boards worse, and the text says both.
        let (mine, other) = match model {
            "pinhole" => (choice.pinhole_heldout_px, choice.fisheye_heldout_px),
            _ => (choice.fisheye_heldout_px, choice.pinhole_heldout_px),
        };
        assert!(mine < other && mine < 0.2, "{choice}");
        assert!(
            choice.to_string().contains(&format!("model: {model}")),
            "{choice}"
        );
    }
}

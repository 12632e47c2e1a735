//! Shared fixtures: a true camera of each model and twenty board poses.

use hephaestus_camera::Board;
use hephaestus_camera::*;
use nalgebra::Vector3;

/// The true camera of `model` (`pinhole`, or else fisheye).
pub fn truth(model: &str) -> Camera {
    hephaestus_camera::synthetic::sample_webcam(model != "pinhole")
}

/// Twenty board poses tilted and shifted around the view, 250–400 mm away.
pub fn poses(board: &Board) -> Vec<BoardPose> {
    let (cw, ch) = (
        (board.cols - 1) as f64 * board.square_mm / 2.0,
        (board.rows - 1) as f64 * board.square_mm / 2.0,
    );
    (0..20)
        .map(|k| {
            let a = k as f64 * 0.9;
            let r = Vector3::new(0.35 * a.sin(), 0.35 * (1.3 * a).cos(), 0.3 * (0.7 * a).sin());
            let rot = nalgebra::Rotation3::new(r);
            let centre = Vector3::new(
                40.0 * (1.7 * a).sin(),
                30.0 * (1.1 * a).cos(),
                300.0 + 60.0 * (0.5 * a).sin(),
            );
            let t = centre - rot * Vector3::new(cw, ch, 0.0);
            pose_from(&r, &t)
        })
        .collect()
}

/// The corner benchmark's view (`benches/camera.rs`): a 9 × 6 board of 25 mm squares 330 mm
/// from a 1280 × 720 pinhole with strong barrel distortion (k1 = −0.3), tilted on all three
/// axes; squares 49–64 px.
#[allow(dead_code)] // the test files sharing this module do not all use it
pub fn benchmark_view() -> (Board, Camera, BoardPose) {
    let board = Board {
        cols: 9,
        rows: 6,
        square_mm: 25.0,
    };
    let camera = Camera {
        image_size: [1280, 720],
        fx: 800.0,
        fy: 800.0,
        cx: 640.0,
        cy: 360.0,
        distortion: Distortion::Pinhole {
            k1: -0.3,
            k2: 0.08,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        },
    };
    let rot = Vector3::new(0.25, -0.2, 0.1);
    let t = Vector3::new(0.0, 0.0, 330.0) - nalgebra::Rotation3::new(rot) * Vector3::new(100.0, 62.5, 0.0);
    (board, camera, pose_from(&rot, &t))
}

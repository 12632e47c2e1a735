//! Pixel → board → robot on a synthetic scene: balls ray-traced through the real lens model
//! from a mount pose like the real one; their image centroids located within 1 mm.
// Helpers outside #[test] functions unwrap too: a failure there is the test failing.
#![allow(clippy::unwrap_used)]

use hephaestus_camera::*;
use nalgebra::{Point3, Rotation3, Vector2, Vector3};

fn mount() -> (Camera, BoardPose, BoardToRobot) {
    let cam = Camera {
        image_size: [800, 600],
        fx: 560.0,
        fy: 560.0,
        cx: 400.0,
        cy: 300.0,
        distortion: Distortion::Fisheye {
            k1: -0.22,
            k2: -0.04,
            k3: 0.0,
            k4: 0.0,
        },
    };
    // Camera near robot (200, 0, 270) looking back and down at the board.
    let b2r = BoardToRobot::default();
    let eye_robot = Vector3::new(230.0, 0.0, 260.0);
    let target_robot = Vector3::new(90.0, 0.0, 0.0);
    let (eye, target) = (b2r.inverse_apply(&eye_robot), b2r.inverse_apply(&target_robot));
    let z = (target - eye).normalize();
    let down = b2r.inverse_apply(&Vector3::new(0.0, 0.0, -1.0)) - b2r.inverse_apply(&Vector3::zeros());
    let x = down.cross(&z).normalize();
    let y = z.cross(&x);
    // Rows of R are the camera axes in board coordinates.
    let r = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_rows(&[
        x.transpose(),
        y.transpose(),
        z.transpose(),
    ]));
    let t = -(r * eye);
    (cam, nalgebra::IsometryMatrix3::from_parts(t.into(), r), b2r)
}

/// Centroid of the pixels whose ray (4×4 supersampled) hits the sphere.
fn centroid(cam: &Camera, pose: &BoardPose, centre_board: Vector3<f64>, r: f64) -> Vector2<f64> {
    let c = (pose * Point3::from(centre_board)).coords;
    let (mut sum, mut n) = (Vector2::zeros(), 0.0);
    let p = cam.project(&c).unwrap();
    for v in (p.y as i64 - 40)..(p.y as i64 + 40) {
        for u in (p.x as i64 - 40)..(p.x as i64 + 40) {
            for s in 0..16 {
                let px = Vector2::new(
                    u as f64 + (s % 4) as f64 / 4.0 - 0.375,
                    v as f64 + (s / 4) as f64 / 4.0 - 0.375,
                );
                let Some(d) = cam.unproject(&px) else { continue };
                let b = d.dot(&c);
                if b * b - (c.norm_squared() - r * r) >= 0.0 {
                    sum += px;
                    n += 1.0;
                }
            }
        }
    }
    sum / n
}

#[test]
fn ball_centres_within_a_millimetre() {
    let (cam, pose, b2r) = mount();
    let radius = 12.0;
    let c_board = camera_in_board(&pose);
    for (x, y) in [
        (100.0, 0.0),
        (60.0, -120.0),
        (160.0, 110.0),
        (40.0, 90.0),
        (180.0, -60.0),
    ] {
        let truth_robot = Vector3::new(x, y, radius);
        let truth_board = b2r.inverse_apply(&truth_robot);
        let px = centroid(&cam, &pose, truth_board, radius);
        let on_board = pixel_to_board(&cam, &pose, &px).unwrap();
        let located = b2r.apply(&ball_center(&on_board, &c_board, radius));
        let err = (located - truth_robot).norm();
        assert!(
            err < 1.0,
            "ball at ({x}, {y}): located {located:?}, {err:.3} mm off"
        );
        // Without the height correction the error is many millimetres: the correction matters.
        let flat = b2r.apply(&Vector3::new(on_board.x, on_board.y, 0.0));
        assert!((flat.xy() - truth_robot.xy()).norm() > 3.0);
    }
}

//! Frames → balls in the robot frame: detector → pixel → board plane → height correction →
//! robot frame, with each ball's colour.

use hephaestus_camera::{BoardPose, Camera, WorkspaceGeometry, ball_center, camera_in_board, pixel_to_board};
use hephaestus_vision::BallColor;
use hephaestus_vision::Detector;
use image::RgbImage;
use nalgebra::{Vector2, Vector3};

/// A ball seen and located.
#[derive(Debug, Clone, PartialEq)]
pub struct Located {
    /// Its colour.
    pub color: BallColor,
    /// Its centre in the image (px).
    pub pixel: Vector2<f64>,
    /// Its radius in the image (px).
    pub radius_px: f64,
    /// Centre of the ball, robot frame (mm).
    pub robot: Vector3<f64>,
}

/// The calibrated eye: detector, camera model and board pose (estimated, never the truth).
pub struct Perception {
    /// Finds the balls in pixels.
    pub detector: Detector,
    /// The calibrated camera.
    pub camera: Camera,
    /// The board's pose seen from the camera.
    pub pose: BoardPose,
    /// Square size, ball radius, board → robot.
    pub geometry: WorkspaceGeometry,
}

impl Perception {
    /// The balls in `frame`, in the robot frame, height-corrected.
    pub fn locate(&self, frame: &RgbImage) -> Vec<Located> {
        let c = camera_in_board(&self.pose);
        self.detector
            .detect(frame)
            .balls
            .iter()
            .filter_map(|b| {
                let px = Vector2::new(b.pixel[0], b.pixel[1]);
                let on_board = pixel_to_board(&self.camera, &self.pose, &px)?;
                let centre = ball_center(&on_board, &c, self.geometry.ball_radius_mm);
                Some(Located {
                    color: b.color.clone(),
                    pixel: px,
                    radius_px: b.radius_px,
                    robot: self.geometry.board_to_robot.apply(&centre),
                })
            })
            .collect()
    }
}

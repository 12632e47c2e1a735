//! Seeing in millimetres: camera models (pinhole + Brown–Conrady, Kannala–Brandt fisheye),
//! projection and unprojection, undistortion, checkerboard corners, intrinsic calibration with
//! view rejection, extrinsics, pixel → board plane, ball-height correction, board → robot.
//!
//! Owns geometry of light: it knows nothing of colours, balls' identities or the arm.

pub mod calibrate;
pub mod corners;
pub mod geometry;
pub mod model;
pub mod synthetic;

pub use corners::{detect_corners, BoardCorner, BoardDetection, BoardError, CornerParams};
pub use calibrate::{calibrate, calibrate_robust, extrinsics, Calibration, CalibrationError, Rejection, View};
pub use geometry::{ball_center, camera_in_board, pixel_to_board, pose_from, BoardPose, BoardToRobot};
pub use model::{Camera, Distortion};

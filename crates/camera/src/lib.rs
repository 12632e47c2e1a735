//! Seeing in millimetres: camera models (pinhole + Brown–Conrady, Kannala–Brandt fisheye),
//! projection and unprojection, undistortion, checkerboard corners, intrinsic calibration with
//! view rejection, extrinsics, pixel → board plane, ball-height correction, board → robot.
//!
//! Owns geometry of light: it knows nothing of colours, balls' identities or the arm.

pub mod board;
pub mod calibrate;
pub mod corners;
mod error;
pub mod geometry;
pub mod lattice;
pub mod model;
pub mod photos;
mod refine;
pub mod synthetic;
pub mod undistort;

pub use board::Board;
pub use calibrate::{
    Calibration, CalibrationError, MIN_VIEW_CORNERS, Rejection, RobustCalibration, Start, View, calibrate,
    calibrate_from, calibrate_robust, extrinsics,
};
pub use corners::{BoardCorner, BoardDetection, BoardError, CornerParams, detect_corners};
pub use error::CameraError;
pub use geometry::{
    BoardPose, BoardToRobot, CornerFit, Extrinsics, MAX_DISTANCE_MM, TouchedCorner, WorkspaceGeometry,
    ball_center, camera_in_board, check_square_mm, pixel_to_board, pose_from,
};
pub use model::{Camera, Distortion, MAX_IMAGE_SIDE};
pub use photos::{
    BoardMiss, Coverage, ModelChoice, Photo, PhotoCalibration, PhotoError, PhotoOptions, PhotoReport,
    PoseError, board_pose, calibrate_photos, choose_model, find_board, whole_board_pose,
};
pub use undistort::UndistortMap;

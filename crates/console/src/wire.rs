//! What goes over the wire: every request body the API takes and every reply it gives, as serde
//! types (`docs/CONSOLE_API.md` shows each; a test holds the two together). Bodies refuse
//! fields they do not know.

use std::path::PathBuf;

use hephaestus_vision::{BallColor, ColorClass};
use serde::{Deserialize, Serialize};

use crate::state::State;

// ---- bodies ---------------------------------------------------------------------------------

/// `POST /api/control`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TakeBody {
    /// What the holder's label begins with (`page`, `script`, …).
    pub(crate) name: Option<String>,
}

/// `POST /api/control/ack`: the last event read.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AckBody {
    pub(crate) id: u64,
}

/// `POST /api/jog`: one of the two forms.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct JogBody {
    pub(crate) axis: Option<String>,
    pub(crate) step_mm: Option<f64>,
    pub(crate) joint: Option<usize>,
    pub(crate) step_deg: Option<f64>,
}

/// `POST /api/move`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MoveBody {
    pub(crate) tool_mm: [f64; 3],
}

/// `POST /api/gripper`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GripperBody {
    pub(crate) closed: bool,
}

/// `POST /api/teach`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TeachBody {
    pub(crate) what: String,
    pub(crate) color: Option<String>,
}

/// `PUT /api/vision`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct VisionBody {
    pub(crate) classes: Vec<ColorClass>,
    #[serde(default)]
    pub(crate) save: bool,
}

/// `POST /api/balls`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BallsBody {
    pub(crate) n: usize,
    #[serde(default)]
    pub(crate) seed: u64,
}

/// `POST /api/board/touch`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TouchBody {
    pub(crate) corner: [u32; 2],
}

/// `POST /api/board/camera`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ByCameraBody {
    /// Fit the shoulder's and elbow's zero too.
    #[serde(default)]
    pub(crate) offsets: bool,
    /// How many poses the arm visits (4–40).
    #[serde(default = "default_poses")]
    pub(crate) poses: usize,
    /// The ball's colour.
    #[serde(default = "default_ball")]
    pub(crate) color: String,
    /// The ball is in the gripper already (without it, the bench's hands put one in).
    #[serde(default)]
    pub(crate) held: bool,
    /// Write nothing unless every kept sighting lies within this of the fit (mm).
    #[serde(default = "default_residual")]
    pub(crate) max_residual_mm: f64,
}

fn default_poses() -> usize {
    12
}

fn default_ball() -> String {
    "red".into()
}

impl Default for ByCameraBody {
    fn default() -> Self {
        ByCameraBody {
            offsets: false,
            poses: default_poses(),
            color: default_ball(),
            held: false,
            max_residual_mm: default_residual(),
        }
    }
}

/// `POST /api/board/fit`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FitBody {
    #[serde(default)]
    pub(crate) save: bool,
    /// The largest residual a fit may leave to be saved (mm).
    #[serde(default = "default_residual")]
    pub(crate) max_residual_mm: f64,
}

impl Default for FitBody {
    fn default() -> Self {
        FitBody {
            save: false,
            max_residual_mm: default_residual(),
        }
    }
}

fn default_residual() -> f64 {
    5.0
}

/// `POST /api/calibration/capture`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CaptureBody {
    /// Have the bench's hands hold the board up in a new pose first (the simulated bench).
    #[serde(default)]
    pub(crate) hold: bool,
}

/// The lens model to solve for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum LensModel {
    /// The one with the lower held-out error.
    #[default]
    Auto,
    Pinhole,
    Fisheye,
}

/// `POST /api/calibration/solve`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SolveBody {
    #[serde(default)]
    pub(crate) model: LensModel,
}

/// `POST /api/calibration/extrinsics`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ExtrinsicsBody {
    /// Have the bench's hands lay the board on the table first.
    #[serde(default)]
    pub(crate) lay: bool,
}

// ---- replies --------------------------------------------------------------------------------

/// Every error.
#[derive(Debug, Serialize)]
pub(crate) struct ErrorReply {
    pub(crate) error: String,
    pub(crate) status: u16,
}

/// The camera, as `GET /api/state` adds it.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct CameraView {
    /// Frames in the last second.
    pub(crate) fps: f64,
    /// Why the last frame could not be had.
    pub(crate) fault: Option<String>,
    /// The newest frame's number.
    pub(crate) frame: Option<u64>,
    /// How old the newest frame is (s).
    pub(crate) age_s: Option<f64>,
    /// No frame for a second: the picture is not live.
    pub(crate) stale: bool,
}

/// `GET /api/state`.
#[derive(Debug, Serialize)]
pub(crate) struct StateReply {
    #[serde(flatten)]
    pub(crate) state: State,
    pub(crate) camera: Option<CameraView>,
    pub(crate) hands: bool,
    pub(crate) config_file: Option<PathBuf>,
}

/// A bin as the stick figures draw it.
#[derive(Debug, Serialize)]
pub(crate) struct BinView {
    pub(crate) color: BallColor,
    pub(crate) rgb: [u8; 3],
    pub(crate) center_mm: [f64; 2],
    pub(crate) half_size_mm: f64,
    pub(crate) height_mm: f64,
}

/// `GET /api/scene`.
#[derive(Debug, Serialize)]
pub(crate) struct SceneReply {
    pub(crate) board_mm: Vec<[f64; 3]>,
    pub(crate) bins: Vec<BinView>,
    pub(crate) floor_mm: f64,
    pub(crate) classes: Vec<BallColor>,
    pub(crate) home_mm: [f64; 3],
}

/// `GET /api/vision`.
#[derive(Debug, Serialize)]
pub(crate) struct VisionReply {
    pub(crate) classes: Vec<ColorClass>,
    /// Each class's colour on the page, in the order of `classes`.
    pub(crate) display_rgb: Vec<[u8; 3]>,
    pub(crate) config_file: Option<PathBuf>,
}

/// `PUT /api/vision`.
#[derive(Debug, Serialize)]
pub(crate) struct VisionSet {
    pub(crate) applied: bool,
    pub(crate) saved: Option<PathBuf>,
}

/// `POST /api/control`.
#[derive(Debug, Serialize)]
pub(crate) struct ControlGranted {
    /// Sent as `X-Control` with every command; never shown to anyone else.
    pub(crate) secret: String,
    /// How the state names the holder.
    pub(crate) holder: String,
}

/// `POST /api/control/release`.
#[derive(Debug, Serialize)]
pub(crate) struct ControlReleased {
    pub(crate) released: bool,
}

/// `POST /api/control/ack`.
#[derive(Debug, Serialize)]
pub(crate) struct Acked {
    pub(crate) read: u64,
}

/// `POST /api/stop`.
#[derive(Debug, Serialize)]
pub(crate) struct Stopped {
    pub(crate) stopped: bool,
}

/// `POST /api/sort/stop`.
#[derive(Debug, Serialize)]
pub(crate) struct SortStopping {
    pub(crate) stopping: bool,
}

/// `POST /api/sort/start`.
#[derive(Debug, Serialize)]
pub(crate) struct SortStarted {
    pub(crate) started: bool,
}

/// `POST /api/gripper`.
#[derive(Debug, Serialize)]
pub(crate) struct GripperSet {
    pub(crate) gripper: &'static str,
}

/// `POST /api/reconnect`.
#[derive(Debug, Serialize)]
pub(crate) struct Reconnected {
    pub(crate) reconnected: bool,
}

/// `POST /api/balls`.
#[derive(Debug, Serialize)]
pub(crate) struct BallsPut {
    pub(crate) put: usize,
}

/// A ball in `GET /api/detections`: the detector's, with its colour on the page and, once
/// calibrated, its place in the robot frame.
#[derive(Debug, Serialize)]
pub(crate) struct BallSeen<'a> {
    #[serde(flatten)]
    pub(crate) ball: &'a hephaestus_vision::Ball,
    pub(crate) display_rgb: [u8; 3],
    pub(crate) robot_mm: Option<[f64; 3]>,
}

/// `GET /api/detections`.
#[derive(Debug, Serialize)]
pub(crate) struct DetectionsReply<'a> {
    pub(crate) frame: u64,
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) balls: Vec<BallSeen<'a>>,
    pub(crate) rejected: &'a [hephaestus_vision::Rejected],
    pub(crate) noise_regions: usize,
    pub(crate) white_balance: [f64; 3],
}

/// `GET /api/corners`.
#[derive(Debug, Serialize)]
pub(crate) struct CornersReply {
    pub(crate) frame: u64,
    pub(crate) board: Option<crate::calibrate::Found>,
    pub(crate) miss: Option<String>,
}

/// A corner the board-to-robot assistant steps through.
#[derive(Debug, Serialize)]
pub(crate) struct CornerView {
    pub(crate) index: [usize; 2],
    pub(crate) board_mm: [f64; 2],
    pub(crate) pixel: Option<[f64; 2]>,
    pub(crate) robot_mm: [f64; 3],
}

/// A corner recorded.
#[derive(Debug, Serialize)]
pub(crate) struct TouchedView {
    pub(crate) corner: [u32; 2],
    pub(crate) robot_mm: [f64; 3],
}

/// `GET /api/board`.
#[derive(Debug, Serialize)]
pub(crate) struct BoardReply {
    pub(crate) origin: Option<[f64; 2]>,
    pub(crate) x_axis: Option<[f64; 2]>,
    pub(crate) y_axis: Option<[f64; 2]>,
    pub(crate) corners: Vec<CornerView>,
    pub(crate) touched: Vec<TouchedView>,
}

/// `POST /api/board/touch`.
#[derive(Debug, Serialize)]
pub(crate) struct Touched {
    pub(crate) corner: [u32; 2],
    pub(crate) robot_mm: [f64; 3],
    pub(crate) touched: usize,
}

/// `POST /api/board/fit`.
#[derive(Debug, Serialize)]
pub(crate) struct FitReply {
    pub(crate) points: Vec<hephaestus_camera::TouchedCorner>,
    pub(crate) matrix: [[f64; 4]; 4],
    pub(crate) worst_mm: f64,
    pub(crate) text: String,
    pub(crate) saved: Option<PathBuf>,
}

/// `POST /api/board/clear`.
#[derive(Debug, Serialize)]
pub(crate) struct BoardCleared {
    pub(crate) touched: usize,
    pub(crate) corners: usize,
}

/// A photo as the calibration list shows it.
#[derive(Debug, Serialize)]
pub(crate) struct PhotoView {
    pub(crate) name: String,
    /// Inner corners found, when the board was.
    pub(crate) corners: Option<usize>,
    /// Why no board was found.
    pub(crate) miss: Option<String>,
    /// The board's four outer corners in the photo (px), for the coverage map.
    pub(crate) outline: Vec<[f64; 2]>,
}

/// The camera in use, in short.
#[derive(Debug, Serialize)]
pub(crate) struct CameraSummary {
    pub(crate) fx: f64,
    pub(crate) fy: f64,
    pub(crate) cx: f64,
    pub(crate) cy: f64,
    pub(crate) model: &'static str,
    pub(crate) image_size: [u32; 2],
}

/// `GET /api/calibration`.
#[derive(Debug, Serialize)]
pub(crate) struct CalibrationReply {
    pub(crate) photos: Vec<PhotoView>,
    pub(crate) uncovered: Vec<&'static str>,
    pub(crate) camera: Option<CameraSummary>,
    pub(crate) extrinsics_rms_px: Option<f64>,
    pub(crate) solved: Option<String>,
}

/// A photo just taken.
#[derive(Debug, Serialize)]
pub(crate) struct Shot {
    pub(crate) name: String,
    pub(crate) board: Option<crate::calibrate::Found>,
    pub(crate) miss: Option<String>,
}

/// `POST /api/calibration/capture`.
#[derive(Debug, Serialize)]
pub(crate) struct Captured {
    pub(crate) shot: Shot,
    pub(crate) photos: usize,
    pub(crate) uncovered: Vec<&'static str>,
}

/// A view's error in a solve.
#[derive(Debug, Serialize)]
pub(crate) struct ViewError {
    pub(crate) name: String,
    pub(crate) rms_px: f64,
    pub(crate) used: bool,
}

/// `POST /api/calibration/solve`: the intrinsics report as `calibrate intrinsics --json` gives
/// it, in words, each view's error and `camera.toml`.
#[derive(Debug, Serialize)]
pub(crate) struct Solved<'a> {
    #[serde(flatten)]
    pub(crate) intrinsics: &'a hephaestus_bench::Intrinsics,
    pub(crate) text: String,
    pub(crate) view_errors: Vec<ViewError>,
    pub(crate) toml: String,
}

/// `POST /api/calibration/extrinsics`.
#[derive(Debug, Serialize)]
pub(crate) struct ExtrinsicsSolved {
    pub(crate) rms_px: f64,
    pub(crate) toml: String,
}

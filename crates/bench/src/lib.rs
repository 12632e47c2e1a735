//! The real workstation as a library: the arm that a configuration and a link spec name, opened
//! with the stop a signal (or a button) asks for; the webcam at the size the camera was
//! calibrated at; the calibration files; the sort on all of them. The command line, the bench
//! console and scripts drive the bench through it, so each of them runs the same code.
//!
//! Owns putting the parts together and the order they open in (the camera before the arm, so a
//! wrong device fails before anything moves). It must not hold a part's own logic (each is its
//! crate's) nor know of the simulator: the emulated workstation comes in through the real link
//! and camera client, as a real bench does.
//!
//! ```no_run
//! use hephaestus_bench::{Calibration, open_arm, sort};
//! use hephaestus_config::Config;
//! use hephaestus_webcam::CameraSource;
//! let config = Config::default();
//! let calibration = Calibration::load("camera.toml".as_ref(), "extrinsics.toml".as_ref())?;
//! let link = "udp://127.0.0.1:1865".parse()?;
//! let camera = CameraSource::Url("http://127.0.0.1:8080/frame.jpg".into());
//! let report = sort(&config, &link, &camera, calibration, None, &mut ())?;
//! println!("sorted {} of {}", report.sorted, report.total);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

mod arm;
mod arm_by_camera;
pub mod arm_fit;
mod calibrate;
mod capture;
mod keys;
mod signals;

pub use arm::{
    ArmState, Arrival, Jog, Lesson, Offsets, Taught, arrival, calibrate_offsets, jog, open_arm,
    open_arm_through, state, teach,
};
pub use arm_by_camera::{
    ArmByCamera, ArmByCameraOptions, PlannedPose, PoseLook, arm_by_camera_on, calibrate_arm_by_camera,
    plan_poses, write_fit,
};
pub use calibrate::{Intrinsics, calibrate_intrinsics, extrinsics_from_photo};
pub use capture::{
    Captured, Pace, Series, Shot, ShotBoard, capture_photos, next_photo_number, photo_file, save_new_photo,
};
pub use keys::{Jogger, KEYS, Pressed, STEP_DEG, STEP_MM};
pub use signals::{STOPPED_STATUS, signalled, stop_on_signals};

use hephaestus_arm::ArmError;
use hephaestus_camera::{BoardPose, Camera, CameraError, PhotoError, PoseError};
use hephaestus_config::files::FileError;
use hephaestus_config::{Config, ConfigError};
use hephaestus_kinematics::ModelError;
use hephaestus_link::{LinkError, LinkSpec};
use hephaestus_sorter::{FrameSource, Observer, Perception, SortReport};
use hephaestus_vision::{Detector, VisionError};
use hephaestus_webcam::{CameraSource, OpenCamera, WebcamError, WebcamOptions};

/// Why the bench could not be opened or the job run (a sort that fails part-way is in its
/// report, not here).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A configuration or calibration file is unreadable or wrong (the message names the key
    /// and line).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The `[arm]` section describes no arm that can be built.
    #[error("the arm: {0}")]
    Model(#[from] ModelError),
    /// The arm refused a move, or stopped.
    #[error(transparent)]
    Arm(#[from] ArmError),
    /// The extrinsics describe no pose.
    #[error("the extrinsics: {0}")]
    Pose(#[source] CameraError),
    /// The `[vision]` section is invalid.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// The link would not open (or its `[link]` section is invalid).
    #[error(transparent)]
    Link(#[from] LinkError),
    /// A job that grasps, on a link that cannot.
    #[error("cannot sort over {link}: {source}")]
    CannotGrasp {
        /// The link.
        link: LinkSpec,
        /// Why not.
        #[source]
        source: LinkError,
    },
    /// The camera would not open or give frames.
    #[error(transparent)]
    Camera(#[from] WebcamError),
    /// Stopped by the user (Ctrl-C, SIGTERM) before it was done; nothing was written.
    #[error("interrupted before it was done; nothing was written")]
    Interrupted,
    /// The arm could not be calibrated by the camera (no ball in the gripper, the ball dropped,
    /// poses the camera cannot see, a fit the sightings do not determine): nothing written.
    #[error("{0}")]
    ArmByCamera(String),
    /// A photo (or another file) could not be read, or an output written.
    #[error(transparent)]
    File(#[from] FileError),
    /// Every photo number is taken in the folder: a new photo would overwrite one.
    #[error("{}: the photo numbers run out (photo-4294967295.png is there): use another folder", .dir.display())]
    PhotoNumbers {
        /// The folder.
        dir: std::path::PathBuf,
    },
    /// The photos could not calibrate a camera.
    #[error(transparent)]
    Photos(#[from] PhotoError),
    /// The extrinsics photo gives no board pose.
    #[error("{}: {source}", .photo.display())]
    Extrinsics {
        /// The photo.
        photo: std::path::PathBuf,
        /// Why not.
        #[source]
        source: PoseError,
    },
}

/// The calibration a sort locates balls with: the webcam's intrinsics and the board's pose seen
/// from its mount.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// The calibrated camera (`hephaestus calibrate intrinsics`).
    pub camera: Camera,
    /// The board's pose from the mounted camera (`hephaestus calibrate extrinsics`).
    pub pose: BoardPose,
}

impl Calibration {
    /// Read `camera.toml` and `extrinsics.toml`, each checked.
    pub fn load(camera: &Path, extrinsics: &Path) -> Result<Calibration, BenchError> {
        let camera = hephaestus_config::load_camera(camera)?;
        let pose = hephaestus_config::load_extrinsics(extrinsics)?
            .pose()
            .map_err(BenchError::Pose)?;
        Ok(Calibration { camera, pose })
    }
}

/// The camera `source`, giving frames of `size` (the size it was calibrated at).
pub fn open_camera(
    source: &CameraSource,
    size: [u32; 2],
    webcam: &hephaestus_webcam::WebcamConfig,
) -> Result<OpenCamera, BenchError> {
    // The `[webcam]` controls go to a V4L2 device before it streams; a network camera has none.
    if let CameraSource::Device(path) = source
        && !webcam.controls.is_empty()
    {
        hephaestus_webcam::set_controls(path, webcam.controls.iter().map(|(k, v)| (k.as_str(), *v)))?;
    }
    Ok(OpenCamera::open(source, WebcamOptions::new(size[0], size[1]))?)
}

/// An open camera as the sorter's frame source.
struct Frames(OpenCamera);

impl FrameSource for Frames {
    type Error = WebcamError;

    fn frame(&mut self) -> Result<image::RgbImage, WebcamError> {
        self.0.frame()
    }

    fn ready_frame(&mut self) -> Option<(image::RgbImage, std::time::Duration)> {
        self.0.newest()
    }
}

/// Whether a sort can run over `link` as `config` sets it up: it grasps, and the servo bus
/// cannot unless `[link.lx224_gripper]` names a bus servo. Asked before any file is read or
/// anything opens.
pub fn check_can_sort(config: &Config, link: &LinkSpec) -> Result<(), BenchError> {
    link.check_can_grasp(&config.link)
        .map_err(|source| BenchError::CannotGrasp {
            link: link.clone(),
            source,
        })
}

/// Sort the balls on the real bench: the camera `source` first (a wrong device fails before
/// the arm moves), then the arm behind `link`, then the sorter's one driver, telling `observer`
/// everything; `stop` ends it where the arm is, with the report so far. A link that cannot
/// grasp is refused before anything opens.
pub fn sort(
    config: &Config,
    link: &LinkSpec,
    source: &CameraSource,
    calibration: Calibration,
    stop: Option<Arc<AtomicBool>>,
    observer: &mut dyn Observer,
) -> Result<SortReport, BenchError> {
    check_can_sort(config, link)?;
    let perception = Perception {
        detector: Detector::new(config.vision.clone())?,
        camera: calibration.camera,
        pose: calibration.pose,
        geometry: config.workspace,
    };
    let mut frames = Frames(open_camera(source, perception.camera.image_size, &config.webcam)?);
    let mut arm = open_arm(config, link, stop)?;
    Ok(hephaestus_sorter::sort(
        &mut arm,
        &mut frames,
        &perception,
        &config.sorter,
        observer,
    ))
}

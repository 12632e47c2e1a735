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

use hephaestus_arm::{Arm, ArmError};
use hephaestus_camera::{BoardPose, Camera, CameraError};
use hephaestus_config::edit::Setting;
use hephaestus_config::{Config, ConfigError};
use hephaestus_kinematics::ModelError;
use hephaestus_link::{ArmLink, LinkError, LinkSpec, WallClock};
use hephaestus_sorter::{FrameSource, Observer, Perception, SortReport};
use hephaestus_vision::{BallColor, Detector, VisionError};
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

/// The arm behind `link`, as `config` describes it, on the wall clock: every move stops where
/// the arm is once `stop` is set (then `[link] on_stop` applies).
pub fn open_arm(
    config: &Config,
    link: &LinkSpec,
    stop: Option<Arc<AtomicBool>>,
) -> Result<Arm<Box<dyn ArmLink>>, BenchError> {
    let model = config.arm_model()?;
    let opened = link.open(&config.link, model.actuator_limits())?;
    let mut arm = Arm::new(model, opened, Arc::new(WallClock::new()), Default::default());
    arm.settings.on_stop = config.link.on_stop;
    if let Some(flag) = stop {
        arm.stop_on(flag);
    }
    Ok(arm)
}

/// The camera `source`, giving frames of `size` (the size it was calibrated at).
pub fn open_camera(source: &CameraSource, size: [u32; 2]) -> Result<OpenCamera, BenchError> {
    Ok(OpenCamera::open(source, WebcamOptions::new(size[0], size[1]))?)
}

/// An open camera as the sorter's frame source.
struct Frames(OpenCamera);

impl FrameSource for Frames {
    type Error = WebcamError;

    fn frame(&mut self) -> Result<image::RgbImage, WebcamError> {
        self.0.frame()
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
        geometry: config.camera,
    };
    let mut frames = Frames(open_camera(source, perception.camera.image_size)?);
    let mut arm = open_arm(config, link, stop)?;
    Ok(hephaestus_sorter::sort(
        &mut arm,
        &mut frames,
        &perception,
        &config.sorter,
        observer,
    ))
}

/// What [`teach`] stores the tool's position as.
#[derive(Debug, Clone, PartialEq)]
pub enum Taught {
    /// `[sorter] home_mm`.
    Home,
    /// The drop point of this colour's bin (a bin is added when there is none).
    Bin(BallColor),
}

/// Store where the tool is now as `what` in the configuration file at `path`: its comments and
/// layout kept, the whole file checked before it replaces the old one. The key written (as the
/// file spells it) and the position (robot frame, mm).
pub fn teach<L: ArmLink>(
    arm: &mut Arm<L>,
    path: &Path,
    what: &Taught,
) -> Result<(String, [f64; 3]), BenchError> {
    let p = arm.measured_cp()?;
    let position = [p.x, p.y, p.z];
    let setting = match what {
        Taught::Home => Setting::Home(position),
        Taught::Bin(color) => Setting::BinDrop(color.clone(), position),
    };
    hephaestus_config::edit::write(path, &setting)?;
    Ok((setting.key(), position))
}

/// One jog step: the tool along one of the robot's axes, or one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Jog {
    /// The tool `step_mm` along robot axis `axis` (0 x, 1 y, 2 z; negative steps go back).
    Tool {
        /// 0, 1 or 2.
        axis: usize,
        /// How far (mm).
        step_mm: f64,
    },
    /// Joint `joint` (0-based) by `step_rad`.
    Joint {
        /// 0, 1 or 2.
        joint: usize,
        /// How far (rad).
        step_rad: f64,
    },
}

/// Take one jog step from where the arm is, every move checked against the reach and the joint
/// limits: a refused step ([`ArmError::is_refusal`]) leaves the arm where it was.
pub fn jog<L: ArmLink>(arm: &mut Arm<L>, step: Jog) -> Result<hephaestus_arm::MoveReport, ArmError> {
    match step {
        Jog::Tool { axis, step_mm } => {
            let mut target = arm.measured_cp()?;
            if let Some(x) = target.get_mut(axis) {
                *x += step_mm;
            }
            arm.move_cp(&target)
        }
        Jog::Joint { joint, step_rad } => {
            let mut q = arm.measured_jp()?;
            if let Some(x) = q.get_mut(joint) {
                *x += step_rad;
            }
            arm.move_jp(&q)
        }
    }
}

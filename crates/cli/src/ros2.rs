//! `--mcap FILE` and `--ros-namespace NS`: the run recorded as MCAP with the `ros2` profile
//! (`hephaestus-ros2`), which Foxglove, `ros2 bag info -s mcap` and rosbags open.

use std::path::PathBuf;

use clap::Args;
use hephaestus_camera::{BoardPose, Camera};
use hephaestus_config::Config;
use hephaestus_kinematics::ArmModel;
use hephaestus_ros2::{RecordOptions, Recorder};
use serde_json::{Value, json};

use crate::output::Failure;

/// The ROS 2 options a run takes.
#[derive(Args, Debug, Clone)]
pub struct RosArgs {
    /// Record the run as MCAP (ROS 2 topics, CDR): Foxglove, `ros2 bag` and rosbags open it.
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// Put every topic under this ROS namespace (`/lab/bench3`).
    #[arg(long, value_name = "NS", value_parser = ros_namespace)]
    pub ros_namespace: Option<String>,
}

/// A namespace as ROS names it, without its outer slashes.
fn ros_namespace(text: &str) -> Result<String, String> {
    hephaestus_ros2::keys::namespace(text).map_err(|e| e.to_string())
}

/// The recording the options ask for, if any, at the wall clock and with no calibration yet.
pub fn options(a: &RosArgs, config: &Config, model: &ArmModel) -> Option<RecordOptions> {
    let path = a.mcap.as_ref()?;
    let w = &config.workspace;
    let mut options = RecordOptions::new(Some(path.clone()), model, w.board_to_robot, w.ball_radius_mm);
    options.namespace = a.ros_namespace.clone().unwrap_or_default();
    Some(options)
}

/// Start the recording the options ask for, if any: `calibration` when known now; the log
/// times from `epoch_ns` (none: the wall clock).
pub fn start(
    a: &RosArgs,
    config: &Config,
    model: &ArmModel,
    calibration: Option<(Camera, BoardPose)>,
    epoch_ns: Option<u64>,
) -> Result<Option<Recorder>, Failure> {
    let Some(mut options) = options(a, config, model) else {
        return Ok(None);
    };
    options.calibration = calibration;
    options.epoch_ns = epoch_ns.unwrap_or(options.epoch_ns);
    Recorder::start(options).map(Some).map_err(Failure::bad_input)
}

/// Finish the recording (the calibration, if it came late, put in first): what it holds.
pub fn finish(
    recording: Option<Recorder>,
    late: Option<(Camera, BoardPose)>,
) -> Result<Option<Value>, Failure> {
    let Some(mut recording) = recording else {
        return Ok(None);
    };
    if let Some((camera, pose)) = late {
        recording.calibration(camera, pose);
    }
    let done = recording.finish().map_err(|e| Failure::Output(e.to_string()))?;
    crate::output::note(&done.to_string());
    Ok(Some(json!(done)))
}

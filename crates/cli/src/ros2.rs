//! The ROS 2 options a run takes: `--mcap FILE` (the run recorded as MCAP with the `ros2`
//! profile, which Foxglove, `ros2 bag info -s mcap` and rosbags open), `--ros2 ENDPOINT` (the
//! bench live on a ROS 2 host's zenoh router, in rmw_zenoh's format; the `ros2` feature),
//! `--ros-domain`, `--ros-namespace` and `--ros2-commands`, and `--foxglove [ADDR]` (the same
//! channels served to the Foxglove app; the `foxglove` feature). All are put together by
//! `hephaestus-ros2`'s [`run`](hephaestus_ros2::run), which makes each message once.

use std::path::PathBuf;

use clap::Args;
use hephaestus_camera::{BoardPose, Camera};
use hephaestus_config::Config;
use hephaestus_kinematics::ArmModel;
use hephaestus_ros2::RecordOptions;
use hephaestus_ros2::run::{Hooks, RunError, RunOptions, RunTopics};
use serde_json::{Value, json};

use crate::output::Failure;

/// The ROS 2 options a run takes.
#[derive(Args, Debug, Clone)]
pub struct RosArgs {
    /// Record the run as MCAP (ROS 2 topics, CDR): Foxglove, `ros2 bag` and rosbags open it.
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// Publish live to a ROS 2 host's zenoh router (`rmw_zenohd`), e.g. tcp/192.168.1.20:7447;
    /// needs the `ros2` feature.
    #[arg(long, value_name = "ENDPOINT", value_parser = ros_endpoint)]
    pub ros2: Option<String>,
    /// The ROS domain of --ros2 (0–232).
    #[arg(long, value_name = "N", env = "ROS_DOMAIN_ID", default_value_t = 0,
          value_parser = clap::value_parser!(u32).range(0..=i64::from(hephaestus_ros2::keys::MAX_DOMAIN)))]
    pub ros_domain: u32,
    /// Put every topic under this ROS namespace (`/lab/bench3`).
    #[arg(long, value_name = "NS", value_parser = ros_namespace)]
    pub ros_namespace: Option<String>,
    /// With --ros2, follow `hephaestus/joint_trajectory` commands (checked as every move;
    /// `hephaestus/stop` is always honoured).
    #[arg(long, requires = "ros2")]
    pub ros2_commands: bool,
    /// Serve the run live to the Foxglove app ("Open connection", ws://ADDR) at ADDR
    /// (127.0.0.1:8765 when none is given); needs the `foxglove` feature.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    pub foxglove: Option<String>,
}

/// A namespace as ROS names it, without its outer slashes.
fn ros_namespace(text: &str) -> Result<String, String> {
    hephaestus_ros2::keys::namespace(text).map_err(|e| e.to_string())
}

fn ros_endpoint(text: &str) -> Result<String, String> {
    hephaestus_ros2::keys::endpoint(text).map_err(|e| e.to_string())
}

impl RosArgs {
    /// What the options ask of ROS 2.
    pub fn options(&self) -> RunOptions {
        RunOptions {
            mcap: self.mcap.clone(),
            ros2: self.ros2.clone(),
            domain: self.ros_domain,
            namespace: self.ros_namespace.clone().unwrap_or_default(),
            commands: self.ros2_commands,
            foxglove: self.foxglove.clone(),
        }
    }

    /// Refuse --ros2 or --foxglove before any work when this build cannot take them.
    pub fn check(&self) -> Result<(), Failure> {
        self.options().check().map_err(failure)
    }
}

/// A failure of the run's ROS 2 side: an option this build cannot take says the command
/// line's feature that brings it.
pub fn failure(e: RunError) -> Failure {
    match e {
        RunError::NotBuilt { option, feature } => {
            let feature = if feature == "zenoh" { "ros2" } else { feature };
            Failure::BadInput(format!(
                "{option}: this hephaestus was built without it; build it with the `{feature}` feature \
                 (cargo install --path crates/cli --features {feature}). --mcap needs no feature."
            ))
        }
        e => Failure::bad_input(e),
    }
}

/// The topics the options ask for, if any, at the wall clock and with no calibration yet.
pub fn options(a: &RunOptions, config: &Config, model: &ArmModel) -> Option<RecordOptions> {
    let w = &config.workspace;
    a.record_options(model, w.board_to_robot, w.ball_radius_mm)
}

/// Start the topics the options ask for, if any: `calibration` when known now; the log times
/// from `epoch_ns` (none: the wall clock).
pub fn start(
    a: &RunOptions,
    config: &Config,
    model: &ArmModel,
    calibration: Option<(Camera, BoardPose)>,
    epoch_ns: Option<u64>,
) -> Result<RunTopics, Failure> {
    let record = options(a, config, model).map(|mut o| {
        o.calibration = calibration;
        o.epoch_ns = epoch_ns.unwrap_or(o.epoch_ns);
        o
    });
    RunTopics::start(record).map_err(failure)
}

/// Connect the topics as the options ask (what the connections say, said).
pub fn connect(
    topics: &mut RunTopics,
    a: &RunOptions,
    hooks: Hooks,
    token: Option<&str>,
) -> Result<(), Failure> {
    for line in topics.connect(a, hooks, token).map_err(failure)? {
        crate::output::note(line);
    }
    Ok(())
}

/// Finish the topics (the calibration, if it came late, put in first): what they hold.
pub fn finish(topics: RunTopics, late: Option<(Camera, BoardPose)>) -> Result<Option<Value>, Failure> {
    let done = topics.finish(late).map_err(|e| Failure::Output(e.to_string()))?;
    if let Some(done) = &done {
        crate::output::note(&done.to_string());
    }
    Ok(done.map(|d| json!(d)))
}

//! The ROS 2 options a run takes: `--mcap FILE` (the run recorded as MCAP with the `ros2`
//! profile, which Foxglove, `ros2 bag info -s mcap` and rosbags open), `--ros2 ENDPOINT` (the
//! bench live on a ROS 2 host's zenoh router, in rmw_zenoh's format; the `ros2` feature),
//! `--ros-domain`, `--ros-namespace` and `--ros2-commands`, and `--foxglove [ADDR]` (the same
//! channels served to the Foxglove app; the `foxglove` feature). All go through one
//! [`Recorder`], which makes each message once.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Args;
use hephaestus_camera::{BoardPose, Camera};
use hephaestus_config::Config;
use hephaestus_kinematics::ArmModel;
use hephaestus_ros2::msgs::JointTrajectory;
use hephaestus_ros2::{Live, RecordOptions, Recorder};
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

/// The topics the options ask for, if any (a recording, a live session or both), at the wall
/// clock and with no calibration yet.
pub fn options(a: &RosArgs, config: &Config, model: &ArmModel) -> Option<RecordOptions> {
    if a.mcap.is_none() && a.ros2.is_none() && a.foxglove.is_none() {
        return None;
    }
    let w = &config.workspace;
    let mut options = RecordOptions::new(a.mcap.clone(), model, w.board_to_robot, w.ball_radius_mm);
    options.namespace = a.ros_namespace.clone().unwrap_or_default();
    Some(options)
}

/// Start the topics the options ask for, if any: `calibration` when known now; the log times
/// from `epoch_ns` (none: the wall clock).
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

/// What commands from ROS act on.
#[cfg_attr(not(feature = "ros2"), allow(dead_code))]
pub struct Hooks {
    /// The run's stop flag (set: the arm holds at its next control tick); none where there is
    /// no arm to stop (the emulated world).
    pub stop: Option<Arc<AtomicBool>>,
    /// Where trajectory commands go (with --ros2-commands).
    pub trajectories: Option<std::sync::mpsc::SyncSender<JointTrajectory>>,
    /// How the session says things (a router gone, a command refused).
    pub say: Arc<dyn Fn(String) + Send + Sync>,
    /// The node's name in the ROS graph.
    pub node: &'static str,
}

/// The live session and the Foxglove server, while they live (dropped: the bench's tokens
/// leave the ROS graph, the Foxglove clients are closed).
pub type Connection = Vec<Box<dyn Send>>;

/// Refuse --ros2 or --foxglove before any work when this build cannot take them.
pub fn check(a: &RosArgs) -> Result<(), Failure> {
    if a.ros2.is_some() && !cfg!(feature = "ros2") {
        return Err(without_feature("--ros2", "ros2"));
    }
    if a.foxglove.is_some() && !cfg!(feature = "foxglove") {
        return Err(without_feature("--foxglove", "foxglove"));
    }
    Ok(())
}

fn without_feature(flag: &str, feature: &str) -> Failure {
    Failure::BadInput(format!(
        "{flag}: this hephaestus was built without it; build it with the `{feature}` feature \
         (cargo install --path crates/cli --features {feature}). --mcap needs no feature."
    ))
}

/// Connect the run to ROS 2 when --ros2 asks (an absent router is said, not an error) and
/// serve it to Foxglove when --foxglove asks (beyond loopback with `token`): its topics from
/// `live` go out through them from now on.
pub fn connect(a: &RosArgs, live: &Live, hooks: Hooks, token: Option<&str>) -> Result<Connection, Failure> {
    let mut connection = Connection::new();
    if let Some(endpoint) = &a.ros2 {
        connection.push(open(a, endpoint, live, hooks)?);
    }
    if let Some(addr) = &a.foxglove {
        connection.push(serve_foxglove(addr, live, token)?);
    }
    Ok(connection)
}

#[cfg(feature = "ros2")]
fn open(a: &RosArgs, endpoint: &str, live: &Live, hooks: Hooks) -> Result<Box<dyn Send>, Failure> {
    use hephaestus_ros2::live::{Commands, LiveOptions, Session};
    let options = LiveOptions {
        endpoint: endpoint.to_owned(),
        domain: a.ros_domain,
        namespace: a.ros_namespace.clone().unwrap_or_default(),
        node: hooks.node,
        commands: a.ros2_commands,
    };
    let commands = Commands {
        stop: hooks.stop,
        trajectories: hooks.trajectories,
        say: hooks.say,
    };
    let session = Session::open(&options, commands).map_err(Failure::bad_input)?;
    live.add_outlet(session.outlet());
    let topics = if options.namespace.is_empty() {
        "/".to_owned()
    } else {
        format!("/{}/", options.namespace)
    };
    crate::output::note(&format!(
        "ROS 2: the bench's topics under {topics} in domain {} through the zenoh router at {endpoint}",
        options.domain
    ));
    Ok(Box::new(session))
}

#[cfg(not(feature = "ros2"))]
fn open(_: &RosArgs, _: &str, _: &Live, _: Hooks) -> Result<Box<dyn Send>, Failure> {
    Err(without_feature("--ros2", "ros2"))
}

#[cfg(feature = "foxglove")]
fn serve_foxglove(addr: &str, live: &Live, token: Option<&str>) -> Result<Box<dyn Send>, Failure> {
    let server = hephaestus_ros2::foxglove::FoxgloveServer::start(addr, token).map_err(Failure::bad_input)?;
    live.add_outlet(server.outlet());
    crate::output::note(&format!(
        "Foxglove: Open connection → Foxglove WebSocket → {}",
        server.url()
    ));
    Ok(Box::new(server))
}

#[cfg(not(feature = "foxglove"))]
fn serve_foxglove(_: &str, _: &Live, _: Option<&str>) -> Result<Box<dyn Send>, Failure> {
    Err(without_feature("--foxglove", "foxglove"))
}

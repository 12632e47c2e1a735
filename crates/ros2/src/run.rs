//! A run's ROS 2 side put together as a program asks for it (the command line's `--mcap`,
//! `--ros2` and `--foxglove`): the topics started, the live session and the Foxglove server
//! fed from them, and the emulated world's truth mirrored onto them.
//!
//! ```
//! use hephaestus_ros2::run::{RunOptions, RunTopics};
//!
//! // Nothing asked: no thread, no file, every call on the topics does nothing.
//! let options = RunOptions::default();
//! assert!(!options.wanted());
//! let topics = RunTopics::none();
//! assert!(!topics.live().is_recording());
//! assert!(topics.finish(None).unwrap().is_none());
//! ```

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::SyncSender;
use std::time::{Duration, Instant};

use hephaestus_camera::{BoardPose, BoardToRobot, Camera};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_sorter::{Observer, SortEvent};
use hephaestus_vision::BallColor;
use nalgebra::Vector3;

use crate::msgs::JointTrajectory;
use crate::recorder::Recorded;
use crate::{Live, McapError, RecordOptions, Recorder};

/// What a run asks of ROS 2.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RunOptions {
    /// Record the run as MCAP here.
    pub mcap: Option<PathBuf>,
    /// Publish live to the zenoh router at this endpoint (the `zenoh` feature).
    pub ros2: Option<String>,
    /// The ROS domain of the live session.
    pub domain: u32,
    /// The namespace every topic is under, without its outer slashes (empty: none).
    pub namespace: String,
    /// Follow trajectory commands from ROS (stop is always followed).
    pub commands: bool,
    /// Serve the topics to the Foxglove app at this address (the `foxglove` feature).
    pub foxglove: Option<String>,
}

/// Why a run's ROS 2 side could not be had.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// This build has not the feature the option needs.
    #[error("{option}: this build has not the `{feature}` feature of hephaestus-ros2")]
    NotBuilt {
        /// The option (`--ros2`, `--foxglove`).
        option: &'static str,
        /// The crate's feature that brings it.
        feature: &'static str,
    },
    /// The recording could not be made.
    #[error(transparent)]
    Record(#[from] McapError),
    /// The live session could not be opened.
    #[cfg(feature = "zenoh")]
    #[error(transparent)]
    Live(#[from] crate::live::LiveError),
    /// The Foxglove server could not start.
    #[cfg(feature = "foxglove")]
    #[error(transparent)]
    Foxglove(#[from] crate::foxglove::FoxgloveError),
}

impl RunOptions {
    /// Anything asked at all: a recording, a live session or a Foxglove server.
    pub fn wanted(&self) -> bool {
        self.mcap.is_some() || self.live()
    }

    /// Someone watches live (a ROS host or the Foxglove app): the run keeps the wall clock.
    pub fn live(&self) -> bool {
        self.ros2.is_some() || self.foxglove.is_some()
    }

    /// Refuse, before any work, what this build cannot do.
    pub fn check(&self) -> Result<(), RunError> {
        if self.ros2.is_some() && !cfg!(feature = "zenoh") {
            return Err(RunError::NotBuilt {
                option: "--ros2",
                feature: "zenoh",
            });
        }
        if self.foxglove.is_some() && !cfg!(feature = "foxglove") {
            return Err(RunError::NotBuilt {
                option: "--foxglove",
                feature: "foxglove",
            });
        }
        Ok(())
    }

    /// The same under `sub` of the namespace (the emulated world's `NS/world`).
    pub fn under(&self, sub: &str) -> RunOptions {
        let namespace = match self.namespace.as_str() {
            "" => sub.to_owned(),
            ns => format!("{ns}/{sub}"),
        };
        RunOptions {
            namespace,
            ..self.clone()
        }
    }

    /// The topics of `model`'s arm with the board at `board_to_robot` and balls of
    /// `ball_radius_mm`, at the wall clock and with no calibration yet; none when nothing is
    /// asked.
    pub fn record_options(
        &self,
        model: &ArmModel,
        board_to_robot: BoardToRobot,
        ball_radius_mm: f64,
    ) -> Option<RecordOptions> {
        self.wanted().then(|| {
            let mut options = RecordOptions::new(self.mcap.clone(), model, board_to_robot, ball_radius_mm);
            options.namespace = self.namespace.clone();
            options
        })
    }
}

/// What commands from ROS act on.
pub struct Hooks {
    /// The run's stop flag (set: the arm holds at its next control tick); none where there is
    /// no arm to stop (the emulated world).
    pub stop: Option<Arc<AtomicBool>>,
    /// Where trajectory commands go (with [`RunOptions::commands`]).
    pub trajectories: Option<SyncSender<JointTrajectory>>,
    /// How the session says things (a router gone, a command refused).
    pub say: Arc<dyn Fn(String) + Send + Sync>,
    /// The node's name in the ROS graph ([`crate::keys::NODE`] or [`crate::keys::WORLD_NODE`]).
    pub node: &'static str,
}

/// The live session and the Foxglove server while they live (dropped: the bench's tokens leave
/// the ROS graph, the Foxglove clients are closed), and how a person reaches them.
#[derive(Default)]
pub struct Connection {
    /// Kept for their drop, which ends them.
    _held: Vec<Box<dyn Send>>,
    /// A line for each: where the topics are and how to open them.
    pub said: Vec<String>,
}

/// Connect `live`'s topics to ROS 2 when `options` ask (an absent router is said through the
/// hooks, not an error) and serve them to Foxglove (beyond loopback with `token`).
pub fn connect(
    options: &RunOptions,
    live: &Live,
    hooks: Hooks,
    token: Option<&str>,
) -> Result<Connection, RunError> {
    options.check()?;
    let mut connection = Connection::default();
    if let Some(endpoint) = &options.ros2 {
        open_session(options, endpoint, live, hooks, &mut connection)?;
    }
    if let Some(addr) = &options.foxglove {
        serve_foxglove(addr, live, token, &mut connection)?;
    }
    Ok(connection)
}

#[cfg(feature = "zenoh")]
fn open_session(
    options: &RunOptions,
    endpoint: &str,
    live: &Live,
    hooks: Hooks,
    connection: &mut Connection,
) -> Result<(), RunError> {
    use crate::live::{Commands, LiveOptions, Session};
    let live_options = LiveOptions {
        endpoint: endpoint.to_owned(),
        domain: options.domain,
        namespace: options.namespace.clone(),
        node: hooks.node,
        commands: options.commands,
    };
    let commands = Commands {
        stop: hooks.stop,
        trajectories: hooks.trajectories,
        say: hooks.say,
    };
    let session = Session::open(&live_options, commands)?;
    live.add_outlet(session.outlet());
    let topics = match options.namespace.as_str() {
        "" => "/".to_owned(),
        ns => format!("/{ns}/"),
    };
    connection.said.push(format!(
        "ROS 2: the bench's topics under {topics} in domain {} through the zenoh router at {endpoint}",
        options.domain
    ));
    connection._held.push(Box::new(session));
    Ok(())
}

#[cfg(not(feature = "zenoh"))]
fn open_session(_: &RunOptions, _: &str, _: &Live, _: Hooks, _: &mut Connection) -> Result<(), RunError> {
    Err(RunError::NotBuilt {
        option: "--ros2",
        feature: "zenoh",
    })
}

#[cfg(feature = "foxglove")]
fn serve_foxglove(
    addr: &str,
    live: &Live,
    token: Option<&str>,
    connection: &mut Connection,
) -> Result<(), RunError> {
    let server = crate::foxglove::FoxgloveServer::start(addr, token)?;
    live.add_outlet(server.outlet());
    connection.said.push(format!(
        "Foxglove: Open connection → Foxglove WebSocket → {}",
        server.url()
    ));
    connection._held.push(Box::new(server));
    Ok(())
}

#[cfg(not(feature = "foxglove"))]
fn serve_foxglove(_: &str, _: &Live, _: Option<&str>, _: &mut Connection) -> Result<(), RunError> {
    Err(RunError::NotBuilt {
        option: "--foxglove",
        feature: "foxglove",
    })
}

/// A run's topics while it runs: the recorder (none when nothing was asked) and what it is
/// connected to; an [`Observer`] of a sort.
#[derive(Default)]
pub struct RunTopics {
    recorder: Option<Recorder>,
    connection: Connection,
}

impl RunTopics {
    /// No topics: every call does nothing.
    pub fn none() -> RunTopics {
        RunTopics::default()
    }

    /// Start the topics `record` describes (none: nothing asked, nothing started).
    pub fn start(record: Option<RecordOptions>) -> Result<RunTopics, RunError> {
        let recorder = record.map(Recorder::start).transpose()?;
        Ok(RunTopics {
            recorder,
            connection: Connection::default(),
        })
    }

    /// Readings at the wall clock into the topics, from any thread.
    pub fn live(&self) -> Live {
        self.recorder.as_ref().map_or_else(Live::none, Recorder::live)
    }

    /// Connect the topics as `options` ask ([`connect`]): the lines that say where they are.
    pub fn connect(
        &mut self,
        options: &RunOptions,
        hooks: Hooks,
        token: Option<&str>,
    ) -> Result<&[String], RunError> {
        self.connection = connect(options, &self.live(), hooks, token)?;
        Ok(&self.connection.said)
    }

    /// Finish the recording (the calibration, if it came late, put in first): what it holds.
    /// The live session and the Foxglove server end with it.
    pub fn finish(self, late: Option<(Camera, BoardPose)>) -> Result<Option<Recorded>, McapError> {
        let Some(mut recorder) = self.recorder else {
            return Ok(None);
        };
        if let Some((camera, pose)) = late {
            recorder.calibration(camera, pose);
        }
        recorder.finish().map(Some)
    }
}

impl Observer for RunTopics {
    fn observe(&mut self, event: SortEvent) {
        if let Some(recorder) = &mut self.recorder {
            recorder.observe(event);
        }
    }
}

/// One look at the emulated world's truth.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldLook {
    /// The arm's joints (rad), without sensor noise.
    pub joints: JointVector,
    /// The gripper closed (none: the world has no gripper).
    pub gripper_closed: Option<bool>,
    /// The balls: colour and centre in the robot's frame (mm).
    pub balls: Vec<(BallColor, Vector3<f64>)>,
}

/// The joints' period of [`mirror`]: 50 Hz.
pub const MIRROR_PERIOD: Duration = Duration::from_millis(20);

/// Put what a world holds onto `live`'s topics until `stop` is set or `look` has nothing more:
/// the joints every [`MIRROR_PERIOD`] (their velocity by difference), the gripper when it
/// changes, the camera's view (`frame`, JPEG) every tenth period, the balls every 25th. A late
/// tick is not made up for: the next is due on the period's grid.
pub fn mirror(
    live: &Live,
    stop: &AtomicBool,
    mut look: impl FnMut() -> Option<WorldLook>,
    mut frame: impl FnMut() -> Option<Vec<u8>>,
) {
    let start = Instant::now();
    let mut last: Option<(Instant, JointVector)> = None;
    let mut closed = None;
    for k in 0u32.. {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        if let Some(wait) = (start + MIRROR_PERIOD * k).checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let Some(now_seen) = look() else { break };
        let now = Instant::now();
        let qd = last.map_or_else(JointVector::zeros, |(t, q)| {
            (now_seen.joints - q) / now.duration_since(t).as_secs_f64().max(1e-3)
        });
        last = Some((now, now_seen.joints));
        // The gripper's state before its joints: the joint state carries it.
        if now_seen.gripper_closed.is_some() && now_seen.gripper_closed != closed {
            closed = now_seen.gripper_closed;
            live.gripper(closed == Some(true));
        }
        live.joints(now_seen.joints, qd);
        if k % 10 == 0
            && let Some(jpeg) = frame()
        {
            live.image(jpeg);
        }
        if k % 25 == 0 {
            live.balls_at(now_seen.balls);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Outlet;
    use crate::keys::Qos;
    use std::sync::Mutex;

    /// Every sample an outlet is handed: its topic.
    #[derive(Clone, Default)]
    struct Topics(Arc<Mutex<Vec<String>>>);

    impl Outlet for Topics {
        fn put(&mut self, topic: &str, _: &'static str, _: Qos, _: u64, _: &[u8]) {
            self.0.lock().unwrap().push(topic.to_owned());
        }
    }

    #[test]
    fn nothing_asked_is_nothing_started_and_missing_features_are_named() {
        let mut options = RunOptions::default();
        assert!(!options.wanted() && !options.live());
        assert!(
            options
                .record_options(&ArmModel::hephaestus(), BoardToRobot::default(), 10.0)
                .is_none()
        );
        options.ros2 = Some("tcp/127.0.0.1:7447".into());
        assert!(options.wanted() && options.live());
        let refused = match options.check() {
            Ok(()) => None,
            Err(RunError::NotBuilt { option, feature }) => Some((option, feature)),
            Err(e) => panic!("{e}"),
        };
        let built = cfg!(feature = "zenoh");
        assert_eq!(refused, (!built).then_some(("--ros2", "zenoh")));
    }

    #[test]
    fn the_world_goes_under_its_own_namespace() {
        let bench = RunOptions {
            namespace: "lab/bench3".into(),
            ..Default::default()
        };
        assert_eq!(bench.under("world").namespace, "lab/bench3/world");
        assert_eq!(RunOptions::default().under("world").namespace, "world");
        let record =
            bench
                .under("world")
                .record_options(&ArmModel::hephaestus(), BoardToRobot::default(), 10.0);
        assert!(record.is_none(), "nothing asked but a namespace");
    }

    #[test]
    fn the_mirror_puts_joints_each_tick_and_the_camera_and_balls_more_rarely() {
        // Topics with no file: a live outlet only.
        let record = RecordOptions::new(None, &ArmModel::hephaestus(), BoardToRobot::default(), 10.0);
        let topics = RunTopics::start(Some(record)).unwrap();
        let seen = Topics::default();
        topics.live().add_outlet(Box::new(seen.clone()));
        let stop = AtomicBool::new(false);
        let mut looks = 0;
        let world = || {
            looks += 1;
            (looks <= 26).then(|| WorldLook {
                joints: JointVector::new(0.01 * f64::from(looks), 0.0, 0.0),
                gripper_closed: Some(looks > 5),
                balls: vec![(BallColor::from("red"), Vector3::new(120.0, 0.0, 10.0))],
            })
        };
        mirror(&topics.live(), &stop, world, || {
            Some(vec![0xFF, 0xD8, 0xFF, 0xD9])
        });
        let done = topics.finish(None).unwrap().unwrap();
        assert!(done.path.is_none());
        let seen = seen.0.lock().unwrap();
        let count = |topic: &str| seen.iter().filter(|t| t.as_str() == topic).count();
        // Each look's joints, and the recorder's held ticks between them.
        assert!(count("/joint_states") >= 26, "{seen:?}");
        assert_eq!(count("/camera/image_raw/compressed"), 3, "ticks 0, 10 and 20");
        assert_eq!(count("/hephaestus/balls"), 2, "ticks 0 and 25");
    }

    #[test]
    fn a_stop_ends_the_mirror_before_its_next_look() {
        let stop = AtomicBool::new(true);
        let mut looked = false;
        mirror(
            &Live::none(),
            &stop,
            || {
                looked = true;
                None
            },
            || None,
        );
        assert!(!looked);
    }
}

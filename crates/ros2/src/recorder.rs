//! A run's topics made while it goes on, for an MCAP recording and for live outlets (zenoh):
//! whoever runs it hands what happens to a thread of its own (never waiting on the disk or the
//! network), which turns it into the bench's topics ([`crate::topics`]) at the run's clock,
//! once, for every sink. A sort hands its [`SortEvent`]s (the recorder is an
//! [`Observer`]), timed by the arm's clock from an epoch — the simulated sort's fixed one, a
//! bench's wall clock; the console hands its readings, frames and transitions as they come,
//! at the wall clock ([`Live`]).
//!
//! Joint states and frames at every control tick of a move and every 20 ms while the arm stands
//! (looks, the gripper), the camera's frames as JPEG with the calibration beside each, the
//! balls it located, each transition, and the URDF once.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender};
use std::thread::JoinHandle;

use hephaestus_camera::{BoardPose, BoardToRobot, Camera};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_sorter::{Located, Observer, SortEvent};
use serde_json::json;

use crate::keys::qualified;
use crate::mcap_file::{McapError, McapFile};
use crate::msgs::{CompressedImage, Header, Message, Time};
use crate::topics::{self, ArmFrames, Topic};

/// The simulated runs' epoch: arm time 0 is 2026-01-01T00:00:00Z (ns since the UNIX epoch), so
/// every run of a seed records the same times.
pub const SIMULATED_EPOCH_NS: u64 = 1_767_225_600_000_000_000;

/// The spacing of joint states while the arm stands (ns): 50 a second, as in a move.
const HELD_TICK_NS: u64 = 20_000_000;

/// How long the balls' markers stay shown (s): until the next look.
const BALL_LIFETIME_S: f64 = 2.0;

/// The gripper's opening as its servo horn's angle (rad).
const GRIPPER_OPEN: f64 = std::f64::consts::PI;

/// Somewhere the bench's messages go as they are made, besides the recording file: a live
/// session. It must not block (a slow network drops samples, never ticks).
pub trait Outlet: Send {
    /// `cdr` on `topic` (fully qualified) of type `ty`, offered with `qos`, made at `ns`.
    fn put(&mut self, topic: &str, ty: &'static str, qos: crate::keys::Qos, ns: u64, cdr: &[u8]);
}

/// What a run's topics are of.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The recording's file, if the run is recorded.
    pub path: Option<PathBuf>,
    /// The namespace every topic is under, without its outer slashes (empty: none; else
    /// checked: [`crate::keys::namespace`]).
    pub namespace: String,
    /// The log time of arm time 0, for a sort's events (ns since the UNIX epoch).
    pub epoch_ns: u64,
    /// The arm.
    pub model: ArmModel,
    /// Its URDF (`/robot_description`).
    pub urdf: String,
    /// Where the board lies in the robot's frame.
    pub board_to_robot: BoardToRobot,
    /// The calibrated camera and the board's pose from it, when known.
    pub calibration: Option<(Camera, BoardPose)>,
    /// The balls' radius (mm).
    pub ball_radius_mm: f64,
}

impl RecordOptions {
    /// The topics of `model`'s arm (its URDF made here), recorded to `path` if given, the board
    /// where `board_to_robot` puts it, balls of `ball_radius_mm`, at the wall clock, under no
    /// namespace and with no calibration yet: the fields are the caller's to change.
    pub fn new(
        path: Option<PathBuf>,
        model: &ArmModel,
        board_to_robot: BoardToRobot,
        ball_radius_mm: f64,
    ) -> RecordOptions {
        // The URDF of a model that passed its checks always writes; an empty description
        // would only leave RViz without a robot.
        let urdf = hephaestus_viz::to_urdf(model, "hephaestus").unwrap_or_default();
        RecordOptions {
            path,
            namespace: String::new(),
            epoch_ns: wall_clock_ns(),
            model: model.clone(),
            urdf,
            board_to_robot,
            calibration: None,
            ball_radius_mm,
        }
    }
}

/// Now, in nanoseconds since the UNIX epoch (a bench's runs are logged at the wall clock).
pub fn wall_clock_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// What a run's topics came to.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Recorded {
    /// The recording's file, if there was one.
    pub path: Option<PathBuf>,
    /// Messages in it.
    pub messages: u64,
    /// Their bytes.
    pub bytes: u64,
    /// Log time it spans (s).
    pub seconds: f64,
}

impl std::fmt::Display for Recorded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.path {
            Some(path) => write!(f, "wrote {}", path.display())?,
            None => write!(f, "published")?,
        }
        write!(
            f,
            " ({} messages, {:.1} MB, {:.1} s of the run)",
            self.messages,
            self.bytes as f64 / 1e6,
            self.seconds
        )
    }
}

/// What the recording's thread is handed; times in ns since the UNIX epoch.
enum Item {
    /// A sort's event, timed by the arm's clock from the epoch.
    Sort(SortEvent),
    /// The joints read.
    Joints {
        ns: u64,
        q: JointVector,
        qd: JointVector,
    },
    /// The gripper commanded.
    Gripper { ns: u64, closed: bool },
    /// A camera frame, JPEG.
    Image { ns: u64, jpeg: Vec<u8> },
    /// The balls located in a frame (or the world's own, emulated): colour, centre (mm).
    Balls {
        ns: u64,
        seen: Vec<(hephaestus_vision::BallColor, nalgebra::Vector3<f64>)>,
    },
    /// A state of the run, as JSON.
    State { ns: u64, doc: serde_json::Value },
    /// The calibration, new or learnt late (the simulated sort calibrates from rendered photos
    /// after it began): put in at each image written without it, and with every image after.
    Calibration(Camera, BoardPose),
    /// Somewhere more the topics go from now on (a live session opened after the run began).
    Outlet(Box<dyn Outlet>),
    /// The end: the summary is written, whatever [`Live`] handles still send.
    End,
}

/// A run's topics being made; an [`Observer`] of a sort.
pub struct Recorder {
    items: Option<Sender<Item>>,
    thread: Option<JoinHandle<Result<Recorded, McapError>>>,
}

impl Recorder {
    /// Open the recording's file, if any (a path that cannot take it is an error now, before
    /// the run), and start the thread that makes the topics for it and for the outlets added
    /// later ([`Live::add_outlet`]).
    pub fn start(options: RecordOptions) -> Result<Recorder, McapError> {
        let path = options.path.clone().unwrap_or_default();
        if !options.namespace.is_empty() {
            crate::keys::namespace(&options.namespace).map_err(|e| McapError::Path {
                path: path.clone(),
                why: e.to_string(),
            })?;
        }
        let file = options.path.as_deref().map(McapFile::create).transpose()?;
        let (items, taken) = std::sync::mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("ros2-topics".into())
            .spawn(move || Writer::new(file, options)?.run(&taken))
            .map_err(|source| McapError::Io { path, source })?;
        Ok(Recorder {
            items: Some(items),
            thread: Some(thread),
        })
    }

    /// A handle that records live readings at the wall clock, from any thread.
    pub fn live(&self) -> Live {
        Live {
            items: self.items.clone(),
        }
    }

    /// The camera the run locates balls with and the board's pose from it, new or learnt late.
    pub fn calibration(&mut self, camera: Camera, pose: BoardPose) {
        self.live().calibration(camera, pose);
    }

    /// Write what is left and the summary, and move the file into place; what [`Live`] handles
    /// send after this is not recorded.
    pub fn finish(mut self) -> Result<Recorded, McapError> {
        if let Some(items) = self.items.take() {
            let _ = items.send(Item::End);
        }
        let thread = self.thread.take();
        match thread.map(JoinHandle::join) {
            Some(Ok(done)) => done,
            Some(Err(_)) | None => Err(McapError::Io {
                path: PathBuf::new(),
                source: std::io::Error::other("the recording's thread panicked"),
            }),
        }
    }
}

impl Observer for Recorder {
    fn observe(&mut self, event: SortEvent) {
        // A recording thread that failed said why when finished: the run goes on.
        if let Some(items) = &self.items {
            let _ = items.send(Item::Sort(event));
        }
    }
}

/// Dropped without `finish` (a panic on the way), the thread still ends the file.
impl Drop for Recorder {
    fn drop(&mut self) {
        if let Some(items) = self.items.take() {
            let _ = items.send(Item::End);
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Records what happens as it happens, stamped with the wall clock; cheap to clone and to call
/// (it only hands the item over). A recording that has finished takes nothing more.
#[derive(Clone, Default)]
pub struct Live {
    items: Option<Sender<Item>>,
}

impl Live {
    /// No recording: every call does nothing.
    pub fn none() -> Live {
        Live::default()
    }

    fn send(&self, item: Item) {
        if let Some(items) = &self.items {
            let _ = items.send(item);
        }
    }

    /// The joints were read at `q` (rad), moving at `qd` (rad/s).
    pub fn joints(&self, q: JointVector, qd: JointVector) {
        self.send(Item::Joints {
            ns: wall_clock_ns(),
            q,
            qd,
        });
    }

    /// The gripper was commanded.
    pub fn gripper(&self, closed: bool) {
        self.send(Item::Gripper {
            ns: wall_clock_ns(),
            closed,
        });
    }

    /// A frame the camera gave, as JPEG.
    pub fn image(&self, jpeg: Vec<u8>) {
        self.send(Item::Image {
            ns: wall_clock_ns(),
            jpeg,
        });
    }

    /// The balls located in a frame.
    pub fn balls(&self, seen: &[Located]) {
        self.balls_at(seen.iter().map(|b| (b.color.clone(), b.robot)).collect());
    }

    /// Balls where they are (colour, centre in the robot frame, mm): an emulated world's own.
    pub fn balls_at(&self, seen: Vec<(hephaestus_vision::BallColor, nalgebra::Vector3<f64>)>) {
        self.send(Item::Balls {
            ns: wall_clock_ns(),
            seen,
        });
    }

    /// A state of the run, a JSON document (`/hephaestus/state`).
    pub fn state(&self, doc: serde_json::Value) {
        self.send(Item::State {
            ns: wall_clock_ns(),
            doc,
        });
    }

    /// The camera calibrated anew.
    pub fn calibration(&self, camera: Camera, pose: BoardPose) {
        self.send(Item::Calibration(camera, pose));
    }

    /// The topics go to `outlet` too from now on; the URDF is handed to it first.
    pub fn add_outlet(&self, outlet: Box<dyn Outlet>) {
        self.send(Item::Outlet(outlet));
    }

    /// Whether anything is recorded.
    pub fn is_recording(&self) -> bool {
        self.items.is_some()
    }
}

/// The topics' thread.
struct Writer {
    file: Option<McapFile>,
    outlets: Vec<Box<dyn Outlet>>,
    messages: u64,
    bytes: u64,
    options: RecordOptions,
    frames: ArmFrames,
    scene: Vec<crate::msgs::TransformStamped>,
    /// The last joint state written: its time, angles.
    last: Option<(u64, JointVector)>,
    gripper: Option<f64>,
    first_ns: Option<u64>,
    end_ns: u64,
    /// The times of the images written while the calibration was unknown.
    uncalibrated_images: Vec<u64>,
}

impl Writer {
    fn new(file: Option<McapFile>, options: RecordOptions) -> Result<Writer, McapError> {
        let frames = ArmFrames::of(&options.model);
        let scene = topics::scene_transforms(
            Time::default(),
            &options.board_to_robot,
            options.calibration.as_ref().map(|(_, pose)| pose),
        );
        let start = options.epoch_ns;
        let mut w = Writer {
            file,
            outlets: Vec::new(),
            messages: 0,
            bytes: 0,
            options,
            frames,
            scene,
            last: None,
            gripper: None,
            first_ns: None,
            end_ns: 0,
            uncalibrated_images: Vec::new(),
        };
        let urdf = crate::msgs::StringMsg {
            data: w.options.urdf.clone(),
        };
        w.put(topics::ROBOT_DESCRIPTION, start, &urdf)?;
        Ok(w)
    }

    /// A sort's arm time `t` (s) as a log time.
    fn at(&self, t: f64) -> u64 {
        self.options.epoch_ns + (t.max(0.0) * 1e9).round() as u64
    }

    fn put(&mut self, topic: Topic, ns: u64, message: &impl Message) -> Result<(), McapError> {
        self.send(topic, ns, message, true)
    }

    /// `message` into the recording only: what is filled in afterwards (a late calibration for
    /// the frames before it) is history for the file, not news for a live viewer (a burst of
    /// it would only crowd out the samples of now).
    fn put_recorded(&mut self, topic: Topic, ns: u64, message: &impl Message) -> Result<(), McapError> {
        if self.file.is_none() {
            return Ok(());
        }
        self.send(topic, ns, message, false)
    }

    fn send(&mut self, topic: Topic, ns: u64, message: &impl Message, live: bool) -> Result<(), McapError> {
        let name = qualified(&self.options.namespace, topic.name);
        let cdr = message.to_cdr();
        if let Some(file) = &mut self.file {
            let channel = file.channel(&name, topic.ty, topic.qos)?;
            file.write(channel, ns, &cdr)?;
        }
        if live {
            for outlet in &mut self.outlets {
                outlet.put(&name, topic.ty, topic.qos, ns, &cdr);
            }
        }
        self.messages += 1;
        self.bytes += cdr.len() as u64;
        self.first_ns.get_or_insert(ns);
        self.end_ns = self.end_ns.max(ns);
        Ok(())
    }

    /// The joints (and the frames they place) at `ns`.
    fn joints(&mut self, ns: u64, q: JointVector, qd: JointVector) -> Result<(), McapError> {
        let stamp = Time::from_nanos(ns);
        let js = topics::joint_state(&self.frames, stamp, &q, &qd, self.gripper);
        self.put(topics::JOINT_STATES, ns, &js)?;
        let tf = topics::tf(&self.frames, stamp, &q, &self.scene);
        self.put(topics::TF, ns, &tf)?;
        self.last = Some((ns, q));
        Ok(())
    }

    /// The arm stood still from its last joint state to `ns`: its state every tick until then.
    fn hold_until(&mut self, ns: u64) -> Result<(), McapError> {
        while let Some((last, q)) = self.last {
            let next = last + HELD_TICK_NS;
            if next >= ns {
                break;
            }
            self.joints(next, q, JointVector::zeros())?;
        }
        Ok(())
    }

    fn run(mut self, items: &Receiver<Item>) -> Result<Recorded, McapError> {
        for item in items {
            if matches!(item, Item::End) {
                break;
            }
            self.take(item)?;
        }
        let seconds = self.end_ns.saturating_sub(self.first_ns.unwrap_or(0)) as f64 / 1e9;
        let path = self.file.map(McapFile::finish).transpose()?;
        Ok(Recorded {
            path,
            messages: self.messages,
            bytes: self.bytes,
            seconds,
        })
    }

    fn take(&mut self, item: Item) -> Result<(), McapError> {
        match item {
            Item::Sort(event) => self.sort_event(event),
            Item::Joints { ns, q, qd } => {
                self.hold_until(ns)?;
                self.joints(ns, q, qd)
            }
            Item::Gripper { ns, closed } => {
                self.hold_until(ns)?;
                self.gripper = Some(if closed { 0.0 } else { GRIPPER_OPEN });
                Ok(())
            }
            Item::Image { ns, jpeg } => self.image(ns, &jpeg),
            Item::Balls { ns, seen } => {
                let balls = topics::balls(
                    Time::from_nanos(ns),
                    &seen,
                    self.options.ball_radius_mm,
                    BALL_LIFETIME_S,
                );
                self.put(topics::BALLS, ns, &balls)
            }
            Item::State { ns, doc } => self.put(topics::STATE, ns, &topics::json(&doc)),
            Item::Calibration(camera, pose) => self.calibrated(camera, pose),
            Item::Outlet(mut outlet) => {
                let name = qualified(&self.options.namespace, topics::ROBOT_DESCRIPTION.name);
                let urdf = crate::msgs::StringMsg {
                    data: self.options.urdf.clone(),
                };
                let (ty, qos) = (topics::ROBOT_DESCRIPTION.ty, topics::ROBOT_DESCRIPTION.qos);
                outlet.put(&name, ty, qos, self.end_ns, &urdf.to_cdr());
                self.outlets.push(outlet);
                Ok(())
            }
            Item::End => Ok(()),
        }
    }

    /// A frame, and the calibration beside it when known.
    fn image(&mut self, ns: u64, jpeg: &[u8]) -> Result<(), McapError> {
        let stamp = Time::from_nanos(ns);
        let image = CompressedImage {
            header: Header::new(stamp, topics::CAMERA_FRAME),
            format: "jpeg".into(),
            data: jpeg,
        };
        self.put(topics::IMAGE, ns, &image)?;
        match &self.options.calibration {
            Some((camera, _)) => {
                let info = topics::camera_info(stamp, camera);
                self.put(topics::CAMERA_INFO, ns, &info)
            }
            None => {
                self.uncalibrated_images.push(ns);
                Ok(())
            }
        }
    }

    /// The calibration, new or late: the camera's frame and calibration at each image written
    /// without them, and with every image from now on.
    fn calibrated(&mut self, camera: Camera, pose: BoardPose) -> Result<(), McapError> {
        self.options.calibration = Some((camera, pose));
        self.scene = topics::scene_transforms(Time::default(), &self.options.board_to_robot, Some(&pose));
        for ns in std::mem::take(&mut self.uncalibrated_images) {
            let stamp = Time::from_nanos(ns);
            self.put_recorded(topics::CAMERA_INFO, ns, &topics::camera_info(stamp, &camera))?;
            let tf = crate::msgs::TfMessage {
                transforms: topics::scene_transforms(stamp, &self.options.board_to_robot, Some(&pose)),
            };
            self.put_recorded(topics::TF, ns, &tf)?;
        }
        Ok(())
    }

    fn sort_event(&mut self, event: SortEvent) -> Result<(), McapError> {
        match event {
            SortEvent::Moved { t, report } => {
                if let Some(first) = report.samples.first() {
                    self.hold_until(self.at(t + first.t))?;
                }
                for s in &report.samples {
                    let q = s.measured.unwrap_or(JointVector::from(s.planned.q));
                    self.joints(self.at(t + s.t), q, JointVector::from(s.planned.qd))?;
                }
                Ok(())
            }
            SortEvent::Gripper { t, closed } => self.take(Item::Gripper {
                ns: self.at(t),
                closed,
            }),
            SortEvent::Looked { t, frame, seen, .. } => {
                let ns = self.at(t);
                self.hold_until(ns)?;
                let mut jpeg = Vec::new();
                let encoded =
                    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85).encode_image(&frame);
                match encoded {
                    Ok(()) => self.image(ns, &jpeg)?,
                    Err(e) => tracing::warn!("a frame could not be encoded for the recording: {e}"),
                }
                let seen = seen.iter().map(|b| (b.color.clone(), b.robot)).collect();
                self.take(Item::Balls { ns, seen })
            }
            SortEvent::Transition(tr) => {
                let ns = self.at(tr.t);
                self.hold_until(ns)?;
                self.take(Item::State {
                    ns,
                    doc: transition(&tr),
                })
            }
        }
    }
}

/// A transition as `/hephaestus/state` has it.
pub fn transition(tr: &hephaestus_sorter::Transition) -> serde_json::Value {
    json!({
        "t_s": tr.t,
        "from": tr.from,
        "to": tr.to,
        "why": tr.why,
        "decides_a_ball": tr.decides_a_ball,
        "ball": tr.ball,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// What an outlet was handed: topic, type, latched.
    type Put = Arc<Mutex<Vec<(String, &'static str, bool)>>>;

    struct Collect(Put);

    impl Outlet for Collect {
        fn put(&mut self, topic: &str, ty: &'static str, qos: crate::keys::Qos, _ns: u64, _cdr: &[u8]) {
            self.0
                .lock()
                .unwrap()
                .push((topic.to_owned(), ty, qos.transient_local));
        }
    }

    #[test]
    fn an_outlet_added_late_gets_the_urdf_first_then_every_topic_and_no_file_is_written() {
        let model = ArmModel::hephaestus();
        let mut options = RecordOptions::new(None, &model, BoardToRobot::default(), 15.0);
        options.namespace = "lab/b1".into();
        let recorder = Recorder::start(options).unwrap();
        let live = recorder.live();
        live.joints(JointVector::zeros(), JointVector::zeros());
        let put: Put = Arc::default();
        live.add_outlet(Box::new(Collect(put.clone())));
        live.joints(JointVector::new(0.1, 0.2, 0.3), JointVector::zeros());
        live.state(serde_json::json!({"state": "find"}));
        let done = recorder.finish().unwrap();
        assert_eq!(done.path, None);
        let put = put.lock().unwrap();
        let topics: Vec<&str> = put.iter().map(|(t, _, _)| t.as_str()).collect();
        assert_eq!(
            topics,
            [
                "/lab/b1/robot_description",
                "/lab/b1/joint_states",
                "/lab/b1/tf",
                "/lab/b1/hephaestus/state"
            ]
        );
        assert!(put[0].2, "the URDF is latched");
        assert_eq!(put[1].1, "sensor_msgs/msg/JointState");
        // The URDF and the first joints, before the outlet; then three more.
        assert_eq!(done.messages, 6);
    }
}

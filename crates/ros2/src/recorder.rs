//! A sort recorded as MCAP while it runs: the control loop hands each [`SortEvent`] to a
//! thread of its own (never waiting on the disk), which turns it into the bench's topics
//! ([`crate::topics`]) at the run's clock — the simulated sort's virtual time from a fixed
//! epoch, a bench's wall clock. Joint states and frames at every control tick of a move and
//! every 20 ms while the arm stands (looks, the gripper), the camera's frames as JPEG with the
//! calibration beside each, the balls it located, each transition, and the URDF once.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender};
use std::thread::JoinHandle;

use hephaestus_camera::{BoardPose, BoardToRobot, Camera};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_sorter::{Observer, SortEvent};
use serde_json::json;

use crate::keys::qualified;
use crate::mcap_file::{McapError, McapFile};
use crate::msgs::{CompressedImage, Header, Message, Time};
use crate::topics::{self, ArmFrames, Topic};

/// The simulated runs' epoch: arm time 0 is 2026-01-01T00:00:00Z (ns since the UNIX epoch), so
/// every run of a seed records the same times.
pub const SIMULATED_EPOCH_NS: u64 = 1_767_225_600_000_000_000;

/// The spacing of joint states while the arm stands (s): 50 a second, as in a move.
const HELD_TICK_S: f64 = 0.02;

/// How long the balls' markers stay shown (s): until the next look.
const BALL_LIFETIME_S: f64 = 2.0;

/// What a recording is of.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The file.
    pub path: PathBuf,
    /// The namespace every topic is under, without its outer slashes (empty: none; else
    /// checked: [`crate::keys::namespace`]).
    pub namespace: String,
    /// The log time of arm time 0 (ns since the UNIX epoch).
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
    /// A recording to `path` of `model`'s arm (its URDF made here), the board where
    /// `board_to_robot` puts it, balls of `ball_radius_mm`, at the wall clock, under no
    /// namespace and with no calibration yet: the fields are the caller's to change.
    pub fn new(
        path: PathBuf,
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

/// What a recording came to.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Recorded {
    /// Its file.
    pub path: PathBuf,
    /// Messages in it.
    pub messages: u64,
    /// Their bytes.
    pub bytes: u64,
    /// Log time it spans (s).
    pub seconds: f64,
}

/// What the recording's thread is handed.
enum Item {
    Event(SortEvent),
    /// The calibration, known only after the sort began (the simulated sort calibrates from
    /// rendered photos): the camera's frame and calibration then go in at each image's time.
    Calibration(Camera, BoardPose),
}

impl std::fmt::Display for Recorded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "wrote {} ({} messages, {:.1} MB, {:.1} s of the run)",
            self.path.display(),
            self.messages,
            self.bytes as f64 / 1e6,
            self.seconds
        )
    }
}

/// A sort being recorded; an [`Observer`] of it.
pub struct McapRecorder {
    events: Option<Sender<Item>>,
    thread: Option<JoinHandle<Result<Recorded, McapError>>>,
}

impl McapRecorder {
    /// Open the file (a path that cannot take it is an error now, before the sort) and start
    /// the recording's thread.
    pub fn start(options: RecordOptions) -> Result<McapRecorder, McapError> {
        if !options.namespace.is_empty() {
            crate::keys::namespace(&options.namespace).map_err(|e| McapError::Path {
                path: options.path.clone(),
                why: e.to_string(),
            })?;
        }
        let file = McapFile::create(&options.path)?;
        let (events, taken) = std::sync::mpsc::channel();
        let path = options.path.clone();
        let thread = std::thread::Builder::new()
            .name("mcap-recorder".into())
            .spawn(move || Writer::new(file, options)?.run(&taken))
            .map_err(|source| McapError::Io { path, source })?;
        Ok(McapRecorder {
            events: Some(events),
            thread: Some(thread),
        })
    }

    /// The camera the sort located balls with and the board's pose from it, learnt late: put
    /// in at each image's time.
    pub fn calibration(&mut self, camera: Camera, pose: BoardPose) {
        if let Some(events) = &self.events {
            let _ = events.send(Item::Calibration(camera, pose));
        }
    }

    /// Write what is left and the summary, and move the file into place.
    pub fn finish(mut self) -> Result<Recorded, McapError> {
        self.events.take();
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

impl Observer for McapRecorder {
    fn observe(&mut self, event: SortEvent) {
        // A recording thread that failed said why when finished: the sort goes on.
        if let Some(events) = &self.events {
            let _ = events.send(Item::Event(event));
        }
    }
}

/// Dropped without `finish` (a panic on the way), the thread still ends the file.
impl Drop for McapRecorder {
    fn drop(&mut self) {
        self.events.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The recording's thread.
struct Writer {
    file: McapFile,
    options: RecordOptions,
    frames: ArmFrames,
    scene: Vec<crate::msgs::TransformStamped>,
    /// The last joint state written: its arm time, angles, velocities.
    last: Option<(f64, JointVector, JointVector)>,
    gripper: Option<f64>,
    first_t: Option<f64>,
    end_t: f64,
    /// The arm times of the images written while the calibration was unknown.
    uncalibrated_images: Vec<f64>,
}

impl Writer {
    fn new(file: McapFile, options: RecordOptions) -> Result<Writer, McapError> {
        let frames = ArmFrames::of(&options.model);
        let scene = topics::scene_transforms(
            Time::default(),
            &options.board_to_robot,
            options.calibration.as_ref().map(|(_, pose)| pose),
        );
        let mut w = Writer {
            file,
            options,
            frames,
            scene,
            last: None,
            gripper: None,
            first_t: None,
            end_t: 0.0,
            uncalibrated_images: Vec::new(),
        };
        let urdf = crate::msgs::StringMsg {
            data: w.options.urdf.clone(),
        };
        w.put(topics::ROBOT_DESCRIPTION, 0.0, &urdf)?;
        Ok(w)
    }

    fn ns(&self, t: f64) -> u64 {
        self.options.epoch_ns + (t.max(0.0) * 1e9).round() as u64
    }

    fn put(&mut self, topic: Topic, t: f64, message: &impl Message) -> Result<(), McapError> {
        self.put_cdr(topic, t, &message.to_cdr())
    }

    fn put_cdr(&mut self, topic: Topic, t: f64, cdr: &[u8]) -> Result<(), McapError> {
        let name = qualified(&self.options.namespace, topic.name);
        let channel = self.file.channel(&name, topic.ty, topic.qos)?;
        let ns = self.ns(t);
        self.file.write(channel, ns, cdr)?;
        self.first_t.get_or_insert(t);
        self.end_t = self.end_t.max(t);
        Ok(())
    }

    /// The joints (and the frames they place) at arm time `t`.
    fn joints(&mut self, t: f64, q: JointVector, qd: JointVector) -> Result<(), McapError> {
        let stamp = Time::from_nanos(self.ns(t));
        let js = topics::joint_state(&self.frames, stamp, &q, &qd, self.gripper);
        self.put(topics::JOINT_STATES, t, &js)?;
        let tf = topics::tf(&self.frames, stamp, &q, &self.scene);
        self.put(topics::TF, t, &tf)?;
        self.last = Some((t, q, qd));
        Ok(())
    }

    /// The arm stood still from its last joint state to `t`: its state every tick until then.
    fn hold_until(&mut self, t: f64) -> Result<(), McapError> {
        while let Some((last, q, _)) = self.last {
            let next = last + HELD_TICK_S;
            if next >= t {
                break;
            }
            self.joints(next, q, JointVector::zeros())?;
        }
        Ok(())
    }

    fn run(mut self, items: &Receiver<Item>) -> Result<Recorded, McapError> {
        for item in items {
            match item {
                Item::Event(event) => self.take(event)?,
                Item::Calibration(camera, pose) => self.calibrated(camera, pose)?,
            }
        }
        let seconds = self.end_t - self.first_t.unwrap_or(0.0);
        let (messages, bytes) = self.file.written();
        let path = self.file.finish()?;
        Ok(Recorded {
            path,
            messages,
            bytes,
            seconds,
        })
    }

    /// The calibration, late: the camera's frame and calibration at each image written
    /// without them, and with every image from now on.
    fn calibrated(&mut self, camera: Camera, pose: BoardPose) -> Result<(), McapError> {
        self.options.calibration = Some((camera, pose));
        self.scene = topics::scene_transforms(Time::default(), &self.options.board_to_robot, Some(&pose));
        for t in std::mem::take(&mut self.uncalibrated_images) {
            let stamp = Time::from_nanos(self.ns(t));
            self.put(topics::CAMERA_INFO, t, &topics::camera_info(stamp, &camera))?;
            let tf = crate::msgs::TfMessage {
                transforms: topics::scene_transforms(stamp, &self.options.board_to_robot, Some(&pose)),
            };
            self.put(topics::TF, t, &tf)?;
        }
        Ok(())
    }

    fn take(&mut self, event: SortEvent) -> Result<(), McapError> {
        match event {
            SortEvent::Moved { t, report } => {
                if let Some(first) = report.samples.first() {
                    self.hold_until(t + first.t)?;
                }
                for s in &report.samples {
                    let q = s.measured.unwrap_or(JointVector::from(s.planned.q));
                    self.joints(t + s.t, q, JointVector::from(s.planned.qd))?;
                }
            }
            SortEvent::Gripper { t, closed } => {
                self.hold_until(t)?;
                self.gripper = Some(if closed { 0.0 } else { std::f64::consts::PI });
            }
            SortEvent::Looked { t, frame, seen, .. } => {
                self.hold_until(t)?;
                let stamp = Time::from_nanos(self.ns(t));
                let mut jpeg = Vec::new();
                let encoded =
                    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 85).encode_image(&frame);
                match encoded {
                    Ok(()) => {
                        let image = CompressedImage {
                            header: Header::new(stamp, topics::CAMERA_FRAME),
                            format: "jpeg".into(),
                            data: &jpeg,
                        };
                        self.put(topics::IMAGE, t, &image)?;
                    }
                    Err(e) => tracing::warn!("a frame could not be encoded for the recording: {e}"),
                }
                match &self.options.calibration {
                    Some((camera, _)) => {
                        let info = topics::camera_info(stamp, camera);
                        self.put(topics::CAMERA_INFO, t, &info)?;
                    }
                    None => self.uncalibrated_images.push(t),
                }
                let balls = topics::balls(stamp, &seen, self.options.ball_radius_mm, BALL_LIFETIME_S);
                self.put(topics::BALLS, t, &balls)?;
            }
            SortEvent::Transition(tr) => {
                self.hold_until(tr.t)?;
                let doc = json!({
                    "t_s": tr.t,
                    "from": tr.from,
                    "to": tr.to,
                    "why": tr.why,
                    "decides_a_ball": tr.decides_a_ball,
                    "ball": tr.ball,
                });
                self.put(topics::STATE, tr.t, &topics::json(&doc))?;
            }
        }
        Ok(())
    }
}

//! The messages the bench publishes and takes, each with its CDR encoding (and, for the ones it
//! takes or a test reads back, decoding). Angles in radians and lengths in metres, as ROS has
//! them: the bench's millimetres are converted where a message is made, not here.

use crate::cdr::{CdrError, Reader, Writer};

/// A message type: its name and how it goes on the wire.
pub trait Message {
    /// `pkg/msg/Name`.
    const TYPE: &'static str;
    /// The CDR bytes, encapsulation header first.
    fn to_cdr(&self) -> Vec<u8>;
}

/// `builtin_interfaces/msg/Time` (and `Duration`, which has the same fields).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// `ns` nanoseconds since the epoch (or, for a duration, in all).
    pub fn from_nanos(ns: u64) -> Time {
        Time {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// In nanoseconds (negative seconds count as none).
    pub fn nanos(self) -> u64 {
        u64::try_from(self.sec).unwrap_or(0) * 1_000_000_000 + u64::from(self.nanosec)
    }

    fn write(self, w: &mut Writer) {
        w.i32(self.sec).u32(self.nanosec);
    }

    fn read(r: &mut Reader<'_>) -> Result<Time, CdrError> {
        Ok(Time {
            sec: r.i32()?,
            nanosec: r.u32()?,
        })
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// When.
    pub stamp: Time,
    /// In which frame.
    pub frame_id: String,
}

impl Header {
    /// At `stamp`, in `frame_id`.
    pub fn new(stamp: Time, frame_id: &str) -> Header {
        Header {
            stamp,
            frame_id: frame_id.to_owned(),
        }
    }

    fn write(&self, w: &mut Writer) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }

    fn read(r: &mut Reader<'_>) -> Result<Header, CdrError> {
        Ok(Header {
            stamp: Time::read(r)?,
            frame_id: r.string()?,
        })
    }
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// The joints' names.
    pub name: Vec<String>,
    /// Positions (rad; the gripper's opening in 0–1).
    pub position: Vec<f64>,
    /// Velocities (rad/s).
    pub velocity: Vec<f64>,
    /// Efforts (none measured: empty).
    pub effort: Vec<f64>,
}

impl Message for JointState {
    const TYPE: &'static str = "sensor_msgs/msg/JointState";
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::with_capacity(64 + 24 * self.name.len());
        self.header.write(&mut w);
        w.strings(&self.name)
            .f64s(&self.position)
            .f64s(&self.velocity)
            .f64s(&self.effort);
        w.finish()
    }
}

impl JointState {
    /// From CDR bytes.
    pub fn from_cdr(bytes: &[u8]) -> Result<JointState, CdrError> {
        let mut r = Reader::new(bytes)?;
        Ok(JointState {
            header: Header::read(&mut r)?,
            name: r.strings()?,
            position: r.f64s()?,
            velocity: r.f64s()?,
            effort: r.f64s()?,
        })
    }
}

/// `geometry_msgs/msg/TransformStamped`: where `child_frame_id` is in `header.frame_id`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's origin in the parent (m).
    pub translation: [f64; 3],
    /// Its rotation, `[x, y, z, w]`.
    pub rotation: [f64; 4],
}

impl TransformStamped {
    fn write(&self, w: &mut Writer) {
        self.header.write(w);
        w.string(&self.child_frame_id);
        for v in self.translation {
            w.f64(v);
        }
        for v in self.rotation {
            w.f64(v);
        }
    }

    fn read(r: &mut Reader<'_>) -> Result<TransformStamped, CdrError> {
        let header = Header::read(r)?;
        let child_frame_id = r.string()?;
        let mut translation = [0.0; 3];
        for v in &mut translation {
            *v = r.f64()?;
        }
        let mut rotation = [0.0; 4];
        for v in &mut rotation {
            *v = r.f64()?;
        }
        Ok(TransformStamped {
            header,
            child_frame_id,
            translation,
            rotation,
        })
    }
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl Message for TfMessage {
    const TYPE: &'static str = "tf2_msgs/msg/TFMessage";
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::with_capacity(16 + 96 * self.transforms.len());
        w.count(self.transforms.len());
        for t in &self.transforms {
            t.write(&mut w);
        }
        w.finish()
    }
}

impl TfMessage {
    /// From CDR bytes.
    pub fn from_cdr(bytes: &[u8]) -> Result<TfMessage, CdrError> {
        let mut r = Reader::new(bytes)?;
        let n = r.count(40)?;
        let transforms = (0..n)
            .map(|_| TransformStamped::read(&mut r))
            .collect::<Result<_, _>>()?;
        Ok(TfMessage { transforms })
    }
}

/// `sensor_msgs/msg/CompressedImage`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompressedImage<'a> {
    /// Stamp and the camera's optical frame.
    pub header: Header,
    /// `jpeg`.
    pub format: String,
    /// The compressed bytes.
    pub data: &'a [u8],
}

impl Message for CompressedImage<'_> {
    const TYPE: &'static str = "sensor_msgs/msg/CompressedImage";
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::with_capacity(64 + self.data.len());
        self.header.write(&mut w);
        w.string(&self.format).bytes(self.data);
        w.finish()
    }
}

/// `sensor_msgs/msg/CameraInfo`: the calibrated camera.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraInfo {
    /// Stamp and optical frame.
    pub header: Header,
    /// Image height (px).
    pub height: u32,
    /// Image width (px).
    pub width: u32,
    /// `plumb_bob` or `equidistant`.
    pub distortion_model: String,
    /// The distortion coefficients.
    pub d: Vec<f64>,
    /// The camera matrix, row-major.
    pub k: [f64; 9],
    /// The rectification (identity for a monocular camera).
    pub r: [f64; 9],
    /// The projection matrix, row-major.
    pub p: [f64; 12],
}

impl Message for CameraInfo {
    const TYPE: &'static str = "sensor_msgs/msg/CameraInfo";
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::with_capacity(512);
        self.header.write(&mut w);
        w.u32(self.height)
            .u32(self.width)
            .string(&self.distortion_model)
            .f64s(&self.d);
        for v in self.k.iter().chain(&self.r).chain(&self.p) {
            w.f64(*v);
        }
        // Binning 0 (none), and the whole image as the region of interest.
        w.u32(0).u32(0);
        w.u32(0).u32(0).u32(0).u32(0).bool(false);
        w.finish()
    }
}

/// A `visualization_msgs/msg/Marker` of the kinds the bench draws (spheres), added.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Marker {
    /// Stamp and frame.
    pub header: Header,
    /// The namespace (`balls`).
    pub ns: String,
    /// Its id in the namespace.
    pub id: i32,
    /// Its position (m).
    pub position: [f64; 3],
    /// Its diameter (m).
    pub diameter: f64,
    /// Its colour, `[r, g, b, a]` in 0–1.
    pub color: [f32; 4],
    /// How long it is shown (s).
    pub lifetime_s: f64,
    /// The text shown with it.
    pub text: String,
}

/// The Marker's `SPHERE` type and `ADD` action.
const SPHERE: i32 = 2;
const ADD: i32 = 0;

impl Marker {
    fn write(&self, w: &mut Writer) {
        self.header.write(w);
        w.string(&self.ns).i32(self.id).i32(SPHERE).i32(ADD);
        for v in self.position {
            w.f64(v);
        }
        for v in [0.0, 0.0, 0.0, 1.0] {
            w.f64(v);
        }
        for _ in 0..3 {
            w.f64(self.diameter);
        }
        for v in self.color {
            w.f32(v);
        }
        Time::from_nanos((self.lifetime_s.max(0.0) * 1e9) as u64).write(w);
        // Not frame-locked; no points, colours, texture, UVs; the text; no mesh.
        w.bool(false).count(0).count(0).string("");
        Header::default().write(w);
        w.string("").bytes(&[]);
        w.count(0).string(&self.text).string("");
        w.string("").bytes(&[]);
        w.bool(false);
    }
}

/// `visualization_msgs/msg/MarkerArray`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MarkerArray {
    /// The markers.
    pub markers: Vec<Marker>,
}

impl Message for MarkerArray {
    const TYPE: &'static str = "visualization_msgs/msg/MarkerArray";
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::with_capacity(16 + 256 * self.markers.len());
        w.count(self.markers.len());
        for m in &self.markers {
            m.write(&mut w);
        }
        w.finish()
    }
}

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

impl Message for StringMsg {
    const TYPE: &'static str = "std_msgs/msg/String";
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::with_capacity(8 + self.data.len());
        w.string(&self.data);
        w.finish()
    }
}

impl StringMsg {
    /// From CDR bytes.
    pub fn from_cdr(bytes: &[u8]) -> Result<StringMsg, CdrError> {
        Ok(StringMsg {
            data: Reader::new(bytes)?.string()?,
        })
    }
}

/// `std_msgs/msg/Empty`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Empty;

impl Message for Empty {
    const TYPE: &'static str = "std_msgs/msg/Empty";
    fn to_cdr(&self) -> Vec<u8> {
        // The one member every struct must have.
        let mut w = Writer::new();
        w.u8(0);
        w.finish()
    }
}

impl Empty {
    /// From CDR bytes: an encapsulation header is all it needs.
    pub fn from_cdr(bytes: &[u8]) -> Result<Empty, CdrError> {
        Reader::new(bytes).map(|_| Empty)
    }
}

/// One point of a `trajectory_msgs/msg/JointTrajectory`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrajectoryPoint {
    /// Joint positions (rad).
    pub positions: Vec<f64>,
    /// Joint velocities (rad/s), or none.
    pub velocities: Vec<f64>,
    /// Accelerations (rad/s²), or none.
    pub accelerations: Vec<f64>,
    /// Efforts, or none.
    pub effort: Vec<f64>,
    /// When it is to be reached, from the trajectory's start.
    pub time_from_start: Time,
}

/// `trajectory_msgs/msg/JointTrajectory`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectory {
    /// Stamp and frame.
    pub header: Header,
    /// The joints the points are of, in their order.
    pub joint_names: Vec<String>,
    /// The points, in time order.
    pub points: Vec<TrajectoryPoint>,
}

impl Message for JointTrajectory {
    const TYPE: &'static str = "trajectory_msgs/msg/JointTrajectory";
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::with_capacity(64 + 64 * self.points.len());
        self.header.write(&mut w);
        w.strings(&self.joint_names).count(self.points.len());
        for p in &self.points {
            w.f64s(&p.positions)
                .f64s(&p.velocities)
                .f64s(&p.accelerations)
                .f64s(&p.effort);
            p.time_from_start.write(&mut w);
        }
        w.finish()
    }
}

impl JointTrajectory {
    /// From CDR bytes (each count checked against the bytes left: a poisoned one is an error).
    pub fn from_cdr(bytes: &[u8]) -> Result<JointTrajectory, CdrError> {
        let mut r = Reader::new(bytes)?;
        let header = Header::read(&mut r)?;
        let joint_names = r.strings()?;
        let n = r.count(24)?;
        let mut points = Vec::with_capacity(n);
        for _ in 0..n {
            points.push(TrajectoryPoint {
                positions: r.f64s()?,
                velocities: r.f64s()?,
                accelerations: r.f64s()?,
                effort: r.f64s()?,
                time_from_start: Time::read(&mut r)?,
            });
        }
        Ok(JointTrajectory {
            header,
            joint_names,
            points,
        })
    }
}

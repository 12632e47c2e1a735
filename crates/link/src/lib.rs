//! Talking to the arm in joint space: the [`ArmLink`] trait (CRTK names: `servo_jp`,
//! `interpolate_jp`, `measured_js`, `setpoint_js`, `goal_js`, gripper) and its transports:
//!
//! - [`PacketLink`] speaks the Hephaestus firmware's SimplePacketComs packets, over USB HID
//!   ([`HidTransport`], `/dev/hidraw*` found by VID/PID) or UDP ([`UdpTransport`]);
//! - [`Lx224Link`] drives three LX-224 bus servos directly over a serial adapter, running on the
//!   host the 15 ms planner the firmware would otherwise run; [`lx224`] holds the complete codec.
//!
//! Owns transports, protocols, timeouts and retries. It does not plan motion (that is `motion`
//! and `arm`) and knows nothing of the kinematics beyond joint limits. Angles are radians here;
//! degrees and servo ticks exist only inside the packet codecs.

mod clock;
mod hid;
mod interpolation;
pub mod lx224;
mod packet;
mod spec;
mod udp;

use std::time::Duration;

use hephaestus_kinematics::{JointVector, LimitViolation};

pub use clock::{Clock, SharedClock, VirtualClock, WallClock};
pub use hid::{HEPHAESTUS_PID, HEPHAESTUS_VID, HidTransport, find_hidraw};
pub use interpolation::{Interpolation, Move};
pub use lx224::link::{Lx224Joint, Lx224Link, Lx224LinkConfig, NO_GRIPPER_ON_THE_BUS};
pub use packet::{PACKET_LEN, Packet, PacketLink, PacketTransport, command};
pub use spec::{LINK_SPELLINGS, LinkSpec};
pub use udp::UdpTransport;

/// Joint positions and velocities (rad, rad/s), as `measured_js` and `setpoint_js` return them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    /// Joint angles (rad).
    pub position: JointVector,
    /// Joint velocities (rad/s).
    pub velocity: JointVector,
}

/// The gripper's opening on the firmware's scale: 0 closed … 180 open.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct GripperOpening(u8);

impl GripperOpening {
    /// Fully closed.
    pub const CLOSED: GripperOpening = GripperOpening(0);
    /// Fully open.
    pub const OPEN: GripperOpening = GripperOpening(180);

    /// An opening of `value` (0–180).
    pub fn new(value: u8) -> Result<Self, LinkError> {
        if value <= 180 {
            Ok(GripperOpening(value))
        } else {
            Err(BadArgument::GripperOpening(value.to_string()).into())
        }
    }

    /// Its value (0 closed … 180 open).
    pub fn value(self) -> u8 {
        self.0
    }
}

/// `open`, `close` or a number 0–180, as a person says it.
impl std::str::FromStr for GripperOpening {
    type Err = LinkError;

    fn from_str(text: &str) -> Result<Self, LinkError> {
        match text.trim() {
            "open" => Ok(GripperOpening::OPEN),
            "close" | "closed" => Ok(GripperOpening::CLOSED),
            n => n
                .parse::<u8>()
                .ok()
                .and_then(|v| GripperOpening::new(v).ok())
                .ok_or_else(|| BadArgument::GripperOpening(n.to_owned()).into()),
        }
    }
}

/// Joint-space communication with the arm.
pub trait ArmLink: Send {
    /// Go to `q` now (the servos' own speed limits the motion).
    fn servo_jp(&mut self, q: &JointVector) -> Result<(), LinkError>;
    /// Move to `q` over `duration`, interpolated on the arm's side.
    fn interpolate_jp(
        &mut self,
        q: &JointVector,
        duration: Duration,
        mode: Interpolation,
    ) -> Result<(), LinkError>;
    /// Where the joints are and how fast they move.
    fn measured_js(&mut self) -> Result<JointState, LinkError>;
    /// The arm's current interpolated setpoint.
    fn setpoint_js(&mut self) -> Result<JointState, LinkError>;
    /// The end point of the current move.
    fn goal_js(&mut self) -> Result<JointVector, LinkError>;
    /// Set the gripper's opening.
    fn set_gripper(&mut self, opening: GripperOpening) -> Result<(), LinkError>;

    /// Open the gripper fully.
    fn open_gripper(&mut self) -> Result<(), LinkError> {
        self.set_gripper(GripperOpening::OPEN)
    }

    /// Close the gripper fully.
    fn close_gripper(&mut self) -> Result<(), LinkError> {
        self.set_gripper(GripperOpening::CLOSED)
    }

    /// Turn the joints' torque off (the arm can then be moved by hand, and sags under its own
    /// weight), ending the link's motion for good. Only links that can: the firmware's protocol
    /// has no such command, so its servos keep holding.
    fn release(&mut self) -> Result<(), LinkError> {
        Err(BadArgument::Unsupported(
            "this link cannot turn the servos' torque off: they hold where they are",
        )
        .into())
    }
}

/// A boxed link is a link, so a program can pick its transport at run time.
impl<T: ArmLink + ?Sized> ArmLink for Box<T> {
    fn servo_jp(&mut self, q: &JointVector) -> Result<(), LinkError> {
        (**self).servo_jp(q)
    }

    fn interpolate_jp(
        &mut self,
        q: &JointVector,
        duration: Duration,
        mode: Interpolation,
    ) -> Result<(), LinkError> {
        (**self).interpolate_jp(q, duration, mode)
    }

    fn measured_js(&mut self) -> Result<JointState, LinkError> {
        (**self).measured_js()
    }

    fn setpoint_js(&mut self) -> Result<JointState, LinkError> {
        (**self).setpoint_js()
    }

    fn goal_js(&mut self) -> Result<JointVector, LinkError> {
        (**self).goal_js()
    }

    fn set_gripper(&mut self, opening: GripperOpening) -> Result<(), LinkError> {
        (**self).set_gripper(opening)
    }

    fn release(&mut self) -> Result<(), LinkError> {
        (**self).release()
    }
}

/// Everything that can go wrong talking to the arm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// Nothing answered within the retries.
    #[error(
        "no reply from {what} after {attempts} attempts ({timeout_ms} ms each): check its power and cable; on a busy or lossy line raise [link] attempts or timeout_ms"
    )]
    Timeout {
        /// What was waited for.
        what: String,
        /// Requests sent.
        attempts: u32,
        /// Wait for each (ms).
        timeout_ms: u64,
    },
    /// A servo does not answer.
    #[error("servo {id} does not answer (after {attempts} attempts)")]
    ServoSilent {
        /// The servo's bus id.
        id: u8,
        /// Requests sent.
        attempts: u32,
    },
    #[error(
        "servo {id} answers, but {frames} of its replies were corrupted (bad checksum); check the wiring"
    )]
    /// A servo answers, but with bad checksums.
    Corrupt {
        /// The servo's bus id.
        id: u8,
        /// Replies with a bad checksum.
        frames: u32,
    },
    /// The arm answered "unknown command" (id 99).
    #[error("the arm does not know command {id} (it answered 99)")]
    UnknownCommand {
        /// The command id sent.
        id: u32,
    },
    /// A bus id a servo answers on already.
    #[error("id {id} is taken: a servo answers on it; give that one another id first")]
    IdTaken {
        /// The id asked for.
        id: u8,
    },
    /// A reply that is not what was asked for.
    #[error("malformed reply: {0}")]
    Malformed(String),
    /// A target outside a joint's (actuator's) limits, refused before sending.
    #[error("target {what}: {violation}")]
    OutsideLimits {
        /// What the target was for.
        what: &'static str,
        /// Which joint, how far (the link knows the actuators, not the joints' names).
        #[source]
        violation: LimitViolation,
    },
    /// An argument out of its range, or a request the link cannot meet.
    #[error(transparent)]
    BadArgument(#[from] BadArgument),
    /// A link spelled in no known way.
    #[error("unknown link `{0}`: use {LINK_SPELLINGS}")]
    UnknownLink(String),
    /// The device could not be opened.
    #[error("cannot open {path}: {source}{}", permission_hint(source))]
    Open {
        /// The device (or network address).
        path: String,
        /// What the system said.
        #[source]
        source: IoFailure,
    },
    /// No arm board among the HID devices.
    #[error("no Hephaestus arm (USB {vid:04x}:{pid:04x}) found among /dev/hidraw*")]
    NoDevice {
        /// USB vendor id looked for.
        vid: u16,
        /// USB product id looked for.
        pid: u16,
    },
    /// The operating system failed a read or write.
    #[error("I/O error on {what}: {source}")]
    Io {
        /// On what.
        what: String,
        /// What the system said.
        #[source]
        source: IoFailure,
    },
    /// A configuration value out of its range; `key` names it.
    #[error("{key}: {reason}")]
    Invalid {
        /// The key.
        key: String,
        /// What is wrong with its value.
        reason: String,
    },
    /// The link opened, but the arm gave no first reading over it.
    #[error("no arm answers over {link}: {source}")]
    NoAnswer {
        /// The link, as `--link` names it.
        link: String,
        /// Why the first reading failed.
        #[source]
        source: Box<LinkError>,
    },
    /// An earlier fault stopped the link; this is why.
    #[error("the link was stopped after an earlier fault: {0}")]
    Stopped(#[source] Box<LinkError>),
    /// A thread the link runs on (the bus planner, an emulator) panicked.
    #[error("{0} panicked")]
    Panicked(&'static str),
}

/// An argument a link refuses before sending anything.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BadArgument {
    /// A move's duration outside what the firmware takes.
    #[error("move duration {ms} ms is outside 0 ms–1 h")]
    Duration {
        /// The duration asked for (ms).
        ms: f64,
    },
    /// A gripper opening that is none of open, close or 0–180.
    #[error("the gripper takes open, close or 0–180, not `{0}`")]
    GripperOpening(String),
    /// A bus command out of its range.
    #[error(transparent)]
    Command(#[from] lx224::CodecError),
    /// A read put in a burst of writes (a read's answer cannot be waited for there).
    #[error("{0} is a read; it cannot go in a write burst")]
    ReadInBurst(String),
    /// A servo given the id it has.
    #[error("servo {0} has id {0} already")]
    SameId(u8),
    /// A bus id past the last one.
    #[error("id {0} is outside 0–253")]
    IdOutOfRange(u8),
    /// A device that is not the arm's kind (a regular file named where a hidraw node goes).
    #[error("{path} is {what}, not a hidraw device: nothing was written to it (was it meant for --config?)")]
    NotADevice {
        /// What was named.
        path: String,
        /// What it is.
        what: &'static str,
    },
    /// An address no arm can listen on (port 0).
    #[error("{0} names port 0: no arm answers there")]
    PortZero(String),
    /// What this kind of link cannot do at all.
    #[error("{0}")]
    Unsupported(&'static str),
}

/// What to do about a device the user may not open.
fn permission_hint(e: &IoFailure) -> &'static str {
    if e.kind() == std::io::ErrorKind::PermissionDenied {
        " (see README: device permissions, a udev rule for /dev/hidraw* or the dialout group for serial adapters)"
    } else {
        ""
    }
}

impl LinkError {
    pub(crate) fn open(path: &str, e: impl Into<std::io::Error>) -> Self {
        LinkError::Open {
            path: path.to_owned(),
            source: IoFailure(std::sync::Arc::new(e.into())),
        }
    }

    pub(crate) fn io(what: &str, e: impl Into<std::io::Error>) -> Self {
        LinkError::Io {
            what: what.to_owned(),
            source: IoFailure(std::sync::Arc::new(e.into())),
        }
    }

    fn invalid(key: &str, reason: String) -> Self {
        LinkError::Invalid {
            key: key.to_owned(),
            reason,
        }
    }
}

/// An operating-system error, kept whole (its kind and message) and shareable, so a
/// [`LinkError`] stays `Clone` and comparable.
#[derive(Debug, Clone)]
pub struct IoFailure(pub std::sync::Arc<std::io::Error>);

impl IoFailure {
    /// What kind of failure the system reported.
    pub fn kind(&self) -> std::io::ErrorKind {
        self.0.kind()
    }
}

impl PartialEq for IoFailure {
    fn eq(&self, other: &Self) -> bool {
        self.0.kind() == other.0.kind() && self.0.to_string() == other.0.to_string()
    }
}

impl std::fmt::Display for IoFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for IoFailure {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&*self.0)
    }
}

/// Refuse targets outside the joint limits before anything is sent.
pub fn check_limits(
    q: &JointVector,
    limits: &[hephaestus_kinematics::JointLimits; 3],
    what: &'static str,
) -> Result<(), LinkError> {
    for i in 0..3 {
        let l = limits[i];
        if !q[i].is_finite() || !l.contains(q[i]) {
            return Err(LinkError::OutsideLimits {
                what,
                violation: LimitViolation {
                    joint: i,
                    name: String::new(),
                    angle: q[i],
                    limits: l,
                },
            });
        }
    }
    Ok(())
}

/// Bounded retries: how long one attempt waits, and how many attempts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RetryPolicy {
    /// Wait for each reply.
    pub timeout: Duration,
    /// Requests before giving up.
    pub attempts: u32,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        RetryPolicy {
            timeout: Duration::from_millis(20),
            attempts: 3,
        }
    }
}

/// The `[link]` section of the configuration: retries, and the LX-224 servos' mapping.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// How long one attempt waits for an answer.
    pub timeout_ms: u64,
    /// Attempts per exchange before the fault is reported.
    pub attempts: u32,
    /// The three joints' servos on an LX-224 bus (base, shoulder, elbow).
    pub lx224: Vec<Lx224ServoConfig>,
    /// A gripper that is itself a bus servo (the course's is a hobby servo on the firmware
    /// board, which the bus cannot drive): without one, the bus cannot grasp.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lx224_gripper: Option<Lx224GripperConfig>,
    /// What the servos do once a stop (Ctrl-C) has held the arm where it was.
    #[serde(default)]
    pub on_stop: StopPolicy,
}

/// What the servos do after a stop the user asked for has held the arm in place.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StopPolicy {
    /// Keep the torque on: the arm stays where it stopped (safe with a load or a raised arm).
    #[default]
    Hold,
    /// Then turn the torque off, so the arm can be moved by hand (the LX-224 bus only; the
    /// firmware board's servos hold).
    Release,
}

/// A gripper driven by a bus servo: its id and its positions fully open and fully closed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lx224GripperConfig {
    /// The servo's bus id.
    pub id: u8,
    /// Ticks with the jaws fully open.
    pub open_ticks: f64,
    /// Ticks with the jaws closed.
    pub closed_ticks: f64,
}

/// One joint's servo: bus id, the tick count at joint angle 0, and whether it turns the other way.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lx224ServoConfig {
    /// The servo's bus id.
    pub id: u8,
    /// Ticks at joint angle 0.
    pub zero_ticks: f64,
    /// The servo turns against the joint.
    pub reversed: bool,
}

impl Default for LinkConfig {
    fn default() -> Self {
        let servo = |id| Lx224ServoConfig {
            id,
            zero_ticks: 500.0,
            reversed: false,
        };
        LinkConfig {
            timeout_ms: 20,
            attempts: 3,
            lx224: vec![servo(1), servo(2), servo(3)],
            lx224_gripper: None,
            on_stop: StopPolicy::Hold,
        }
    }
}

impl LinkConfig {
    /// Validate; errors name the key.
    pub fn retry(&self) -> Result<RetryPolicy, LinkError> {
        if !(1..=10_000).contains(&self.timeout_ms) {
            return Err(LinkError::invalid(
                "link.timeout_ms",
                format!("must be 1–10000, got {}", self.timeout_ms),
            ));
        }
        if !(1..=100).contains(&self.attempts) {
            return Err(LinkError::invalid(
                "link.attempts",
                format!("must be 1–100, got {}", self.attempts),
            ));
        }
        Ok(RetryPolicy {
            timeout: Duration::from_millis(self.timeout_ms),
            attempts: self.attempts,
        })
    }

    /// The LX-224 link settings for an arm with these actuator limits.
    pub fn lx224_link(
        &self,
        limits: [hephaestus_kinematics::JointLimits; 3],
    ) -> Result<Lx224LinkConfig, LinkError> {
        let [a, b, c] = self.lx224.as_slice() else {
            return Err(LinkError::invalid(
                "link.lx224",
                format!(
                    "list exactly 3 servos (base, shoulder, elbow), got {}",
                    self.lx224.len()
                ),
            ));
        };
        let mut ids = [a.id, b.id, c.id];
        for (i, s) in [a, b, c].iter().enumerate() {
            if s.id > 253 || !(0.0..=1000.0).contains(&s.zero_ticks) {
                return Err(LinkError::invalid(
                    &format!("link.lx224[{i}]"),
                    "id must be 0–253 and zero_ticks 0–1000".into(),
                ));
            }
        }
        ids.sort();
        if ids[0] == ids[1] || ids[1] == ids[2] {
            return Err(LinkError::invalid("link.lx224", "servo ids must differ".into()));
        }
        if let Some(g) = &self.lx224_gripper {
            let ticks = (0.0..=1000.0).contains(&g.open_ticks) && (0.0..=1000.0).contains(&g.closed_ticks);
            if g.id > 253 || ids.contains(&g.id) || !ticks || g.open_ticks == g.closed_ticks {
                return Err(LinkError::invalid(
                    "link.lx224_gripper",
                    "id must be 0–253 and not a joint's; open_ticks and closed_ticks 0–1000 and different"
                        .into(),
                ));
            }
        }
        let joint = |s: &Lx224ServoConfig| Lx224Joint {
            id: s.id,
            zero_ticks: s.zero_ticks,
            direction: if s.reversed { -1.0 } else { 1.0 },
        };
        Ok(Lx224LinkConfig {
            joints: [joint(a), joint(b), joint(c)],
            limits,
            period: Duration::from_millis(15),
            gripper: self.lx224_gripper,
        })
    }
}

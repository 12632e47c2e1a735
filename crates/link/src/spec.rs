//! Which link to open, as the command line, the console and scripts spell it, and opening it.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::sync::Arc;

use hephaestus_kinematics::JointLimits;

use crate::lx224::Lx224Bus;
use crate::{
    ArmLink, HidTransport, LinkConfig, LinkError, Lx224Link, NO_GRIPPER_ON_THE_BUS, PacketLink, UdpTransport,
    WallClock,
};

/// How to reach the arm.
///
/// ```
/// use hephaestus_link::LinkSpec;
/// let udp: LinkSpec = "udp://127.0.0.1:1865".parse().unwrap();
/// assert_eq!(udp, LinkSpec::Udp("127.0.0.1:1865".into()));
/// assert_eq!("udp:127.0.0.1:1865".parse::<LinkSpec>().unwrap(), udp);
/// assert_eq!("hid".parse::<LinkSpec>().unwrap(), LinkSpec::Hid(None));
/// assert_eq!("hid:/dev/hidraw2".parse::<LinkSpec>().unwrap(), LinkSpec::Hid(Some("/dev/hidraw2".into())));
/// assert_eq!(LinkSpec::Lx224("/dev/ttyUSB0".into()).to_string(), "lx224:/dev/ttyUSB0");
/// assert!("serial".parse::<LinkSpec>().is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkSpec {
    /// The firmware over UDP at `HOST:PORT` (`udp://HOST:PORT`; `udp:HOST:PORT` is read alike): the board's
    /// network build, or the emulator.
    Udp(String),
    /// The firmware over USB HID: the board found by its USB ids (`hid`), or this hidraw node
    /// (`hid:/dev/hidrawN`).
    Hid(Option<PathBuf>),
    /// The servo bus itself, on a serial adapter (`lx224:/dev/ttyUSB0`).
    Lx224(PathBuf),
}

/// How the spellings are written in messages.
pub const LINK_SPELLINGS: &str = "udp://HOST:PORT, hid, hid:/dev/hidrawN or lx224:/dev/ttyUSBN";

impl FromStr for LinkSpec {
    type Err = LinkError;

    fn from_str(s: &str) -> Result<Self, LinkError> {
        let unknown = || LinkError::UnknownLink(s.to_owned());
        let nonempty = |rest: &str| (!rest.trim().is_empty()).then(|| rest.to_owned());
        if let Some(addr) = s.strip_prefix("udp://").or_else(|| s.strip_prefix("udp:")) {
            nonempty(addr).map(LinkSpec::Udp).ok_or_else(unknown)
        } else if s == "hid" {
            Ok(LinkSpec::Hid(None))
        } else if let Some(path) = s.strip_prefix("hid:") {
            nonempty(path)
                .map(|p| LinkSpec::Hid(Some(p.into())))
                .ok_or_else(unknown)
        } else if let Some(path) = s.strip_prefix("lx224:") {
            nonempty(path)
                .map(|p| LinkSpec::Lx224(p.into()))
                .ok_or_else(unknown)
        } else {
            Err(unknown())
        }
    }
}

impl fmt::Display for LinkSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinkSpec::Udp(addr) => write!(f, "udp://{addr}"),
            LinkSpec::Hid(None) => write!(f, "hid"),
            LinkSpec::Hid(Some(path)) => write!(f, "hid:{}", path.display()),
            LinkSpec::Lx224(path) => write!(f, "lx224:{}", path.display()),
        }
    }
}

impl LinkSpec {
    /// Open the link: retries and the bus servos' mapping from `config` (the `[link]` section),
    /// every target checked against `actuator_limits` before it is sent. The arm must answer a
    /// first reading here: a port nobody answers, a device that is not the arm, is an error now,
    /// not a link that fails at its first command.
    pub fn open(
        &self,
        config: &LinkConfig,
        actuator_limits: [JointLimits; 3],
    ) -> Result<Box<dyn ArmLink>, LinkError> {
        let mut link = self.open_unchecked(config, actuator_limits)?;
        link.measured_js().map_err(|e| LinkError::NoAnswer {
            link: self.to_string(),
            source: Box::new(e),
        })?;
        Ok(link)
    }

    fn open_unchecked(
        &self,
        config: &LinkConfig,
        actuator_limits: [JointLimits; 3],
    ) -> Result<Box<dyn ArmLink>, LinkError> {
        let retry = config.retry()?;
        Ok(match self {
            LinkSpec::Udp(addr) => Box::new(PacketLink::new(
                UdpTransport::connect(addr)?,
                actuator_limits,
                retry,
            )),
            LinkSpec::Hid(path) => {
                let transport = match path {
                    Some(path) => HidTransport::open(path)?,
                    None => HidTransport::open_arm()?,
                };
                Box::new(PacketLink::new(transport, actuator_limits, retry))
            }
            LinkSpec::Lx224(path) => {
                let settings = config.lx224_link(actuator_limits)?;
                let mut bus = Lx224Bus::open(&path.to_string_lossy())?;
                bus.retry = retry;
                Box::new(Lx224Link::start(bus, settings, Arc::new(WallClock::new()))?)
            }
        })
    }

    /// Whether a link of this kind, set up by `config`, can close a gripper: the servo bus
    /// cannot unless `[link.lx224_gripper]` names a bus servo. Asked before anything opens or
    /// moves for a job that grasps.
    pub fn check_can_grasp(&self, config: &LinkConfig) -> Result<(), LinkError> {
        match self {
            LinkSpec::Lx224(_) if config.lx224_gripper.is_none() => {
                Err(crate::BadArgument::Unsupported(NO_GRIPPER_ON_THE_BUS).into())
            }
            _ => Ok(()),
        }
    }
}

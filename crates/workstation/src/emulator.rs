//! The three emulators `hephaestus emulate` starts: the whole workstation (firmware, world,
//! camera), the firmware alone over UDP, or an LX-224 bus on a pseudo-terminal. Each says where
//! it is as one line (or one JSON object) for whoever started it to read.

use std::fmt;

use hephaestus_kinematics::ArmModel;
use hephaestus_sim::{FaultPlan, FirmwareServer, VirtualBus, VirtualServo};

use crate::{Workstation, WorkstationError, WorkstationOptions};

/// What to emulate.
// Made once a process, and moved once: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Emulation {
    /// The whole workstation.
    Workstation(WorkstationOptions),
    /// The firmware alone, on UDP at `addr`.
    Firmware {
        /// Where (`127.0.0.1:1865`).
        addr: String,
        /// The arm it emulates.
        model: ArmModel,
        /// Faults it injects.
        faults: FaultPlan,
    },
    /// An LX-224 bus with servos 1, 2, 3 (and a gripper servo of this id).
    Bus {
        /// The gripper's servo id, if any.
        gripper_servo: Option<u8>,
        /// Faults it injects.
        faults: FaultPlan,
    },
}

/// A running emulator; stops when dropped.
pub enum Emulator {
    /// The whole workstation.
    Workstation(Workstation),
    /// The firmware alone.
    Firmware(FirmwareServer),
    /// The servo bus.
    Bus(VirtualBus),
}

impl Emulation {
    /// Start it.
    pub fn start(self) -> Result<Emulator, WorkstationError> {
        Ok(match self {
            Emulation::Workstation(options) => Emulator::Workstation(Workstation::spawn(options)?),
            Emulation::Firmware { addr, model, faults } => Emulator::Firmware(
                FirmwareServer::emulate(&addr, &model, faults)
                    .map_err(|source| WorkstationError::Udp { addr, source })?,
            ),
            Emulation::Bus {
                gripper_servo,
                faults,
            } => {
                let mut servos: Vec<VirtualServo> = (1..=3).map(|id| VirtualServo::new(id, 500)).collect();
                servos.extend(gripper_servo.map(|id| VirtualServo::new(id, 500)));
                Emulator::Bus(VirtualBus::spawn_with(servos, faults).map_err(WorkstationError::Pty)?)
            }
        })
    }
}

impl Emulator {
    /// Where it listens, by name (`udp`, `http`, `lx224`).
    pub fn endpoints(&self) -> Vec<(&'static str, String)> {
        match self {
            Emulator::Workstation(w) => vec![
                ("udp", format!("udp://{}", w.udp_addr())),
                ("http", format!("http://{}", w.http_addr())),
            ],
            Emulator::Firmware(f) => vec![("udp", format!("udp://{}", f.addr()))],
            Emulator::Bus(b) => vec![("lx224", b.path().to_owned())],
        }
    }

    /// Serve until the process ends.
    pub fn wait(self) {
        match self {
            Emulator::Workstation(w) => w.wait(),
            Emulator::Firmware(f) => f.wait(),
            Emulator::Bus(b) => b.wait(),
        }
    }
}

/// The line that says where it is.
impl fmt::Display for Emulator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut listening =
            |what: &str, at: String| write!(f, "emulated {what} listening on {at} (Ctrl-C to stop)");
        match self {
            Emulator::Workstation(w) => write!(
                f,
                "emulated workstation: firmware on udp://{}, camera on http://{}/frame.jpg (Ctrl-C to stop)",
                w.udp_addr(),
                w.http_addr()
            ),
            Emulator::Firmware(s) => listening("udp", format!("udp://{}", s.addr())),
            Emulator::Bus(b) => listening("lx224", b.path().to_owned()),
        }
    }
}

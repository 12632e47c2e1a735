//! The simulated world. So far: the emulated Hephaestus firmware (in-process and over UDP) and
//! a virtual LX-224 bus on a pseudo-terminal, both speaking the real protocols, both with fault
//! injection, both on injected time.
//!
//! Owns emulation only: it implements the hardware side of the link crate's protocols and must
//! not share code paths the real hardware would skip (the host talks to it through the very
//! drivers it uses for the real arm).

mod bus;
mod faults;
mod firmware;
mod udp_server;

pub use bus::{VirtualBus, VirtualServo};
pub use faults::{Fault, FaultPlan};
pub use firmware::{FirmwareTransport, PLANNER_PERIOD, ServoDynamics, VirtualFirmware};
pub use udp_server::FirmwareServer;

//! The Hiwonder LX-224 (LX-16A) serial bus servo: the frame codec for every command, a
//! resynchronising parser, the half-duplex bus driver, the host-side arm link, and the servo
//! service a person does at the bus.

pub mod bus;
pub mod codec;
pub mod frame;
pub mod link;
pub mod service;

pub use bus::{BusPort, EchoMode, Lx224Bus};
pub use codec::{Command, Reply};
pub use frame::{BROADCAST, CodecError, Frame, FrameParser, checksum};
pub use service::{FoundServo, ServoAnswer, ServoRequest, serve};

/// Degrees per position tick: 0–1000 spans 0–240°.
pub const DEG_PER_TICK: f64 = 0.24;
/// Bits on the wire per byte at 8N1.
pub const BITS_PER_BYTE: u32 = 10;
/// The bus speed (8N1).
pub const BAUD: u32 = 115_200;

/// Time one byte occupies the wire.
pub fn byte_time() -> std::time::Duration {
    std::time::Duration::from_nanos(1_000_000_000 * BITS_PER_BYTE as u64 / BAUD as u64)
}

//! SimplePacketComs, the Hephaestus firmware's protocol: 64-byte packets, a little-endian u32
//! command id then fifteen little-endian f32 values (or, for the gripper, one byte). The arm
//! answers each packet with the same id, or with id 99 and the unknown id in bytes 4–7.

use hephaestus_kinematics::units::radians;
use std::time::Duration;

use hephaestus_kinematics::{JointLimits, JointVector};

use crate::{ArmLink, GripperOpening, Interpolation, JointState, LinkError, RetryPolicy, check_limits};

/// Bytes in a packet.
pub const PACKET_LEN: usize = 64;

/// Command ids of the firmware.
pub mod command {
    /// [duration ms, mode, q1, q2, q3] (degrees); echoed.
    pub const SET_SETPOINT: u32 = 1848;
    /// → [3, setpoint1, position1, setpoint2, position2, setpoint3, position3] (degrees).
    pub const GET_POSITIONS: u32 = 1910;
    /// → [3, velocity setpoint1, velocity1, effort1, …] (deg/s).
    pub const GET_VELOCITIES: u32 = 1822;
    /// Read the PID gains.
    pub const GET_PID: u32 = 1857;
    /// Set the PID gains.
    pub const SET_PID: u32 = 1900;
    /// Deg/s per motor (0 = leave).
    pub const SET_VELOCITY: u32 = 1811;
    /// One byte 0–180 (180 open, 0 closed).
    pub const GRIPPER: u32 = 1962;
    /// The reply to an id the firmware does not know.
    pub const UNKNOWN: u32 = 99;
}

/// One packet as it travels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet {
    /// The raw bytes: u32 id, then 15 f32 values, little-endian.
    pub bytes: [u8; PACKET_LEN],
}

impl Packet {
    /// A packet of command `id`, values zero.
    pub fn new(id: u32) -> Self {
        let mut bytes = [0u8; PACKET_LEN];
        bytes[..4].copy_from_slice(&id.to_le_bytes());
        Packet { bytes }
    }

    /// A packet carrying `values` as its first floats.
    pub fn with_floats(id: u32, values: &[f32]) -> Self {
        let mut p = Packet::new(id);
        for (i, &v) in values.iter().take(15).enumerate() {
            p.set_float(i, v);
        }
        p
    }

    /// Decode received bytes: exactly 64.
    pub fn decode(bytes: &[u8]) -> Result<Self, LinkError> {
        let bytes: [u8; PACKET_LEN] = bytes.try_into().map_err(|_| {
            LinkError::Malformed(format!("packet of {} bytes, expected {PACKET_LEN}", bytes.len()))
        })?;
        Ok(Packet { bytes })
    }

    /// Its command id.
    pub fn id(&self) -> u32 {
        u32::from_le_bytes([self.bytes[0], self.bytes[1], self.bytes[2], self.bytes[3]])
    }

    /// Float `i` (0–14).
    pub fn float(&self, i: usize) -> f32 {
        let o = 4 + 4 * i.min(14);
        f32::from_le_bytes([
            self.bytes[o],
            self.bytes[o + 1],
            self.bytes[o + 2],
            self.bytes[o + 3],
        ])
    }

    /// Set value `i`.
    pub fn set_float(&mut self, i: usize, v: f32) {
        let o = 4 + 4 * i.min(14);
        self.bytes[o..o + 4].copy_from_slice(&v.to_le_bytes());
    }

    /// Payload byte `i` (0–59): the gripper command is one byte.
    pub fn byte(&self, i: usize) -> u8 {
        self.bytes[4 + i.min(59)]
    }

    /// Set payload byte `i`.
    pub fn set_byte(&mut self, i: usize, v: u8) {
        self.bytes[4 + i.min(59)] = v;
    }

    /// For an id-99 reply: the id the firmware did not know (bytes 4–7).
    pub fn unknown_id(&self) -> u32 {
        u32::from_le_bytes([self.bytes[4], self.bytes[5], self.bytes[6], self.bytes[7]])
    }
}

/// Moves packets to the arm and back. Implementations: USB HID, UDP, in-process emulator.
pub trait PacketTransport: Send {
    /// Send one packet.
    fn send(&mut self, packet: &Packet) -> Result<(), LinkError>;
    /// The next datagram, or `None` when `timeout` passes first.
    fn recv(&mut self, timeout: Duration) -> Result<Option<Vec<u8>>, LinkError>;
    /// For messages: what this talks to.
    fn describe(&self) -> String;
}

/// [`ArmLink`] over SimplePacketComs: the real arm through its firmware board.
pub struct PacketLink<T: PacketTransport> {
    transport: T,
    limits: [JointLimits; 3],
    retry: RetryPolicy,
    goal: Option<JointVector>,
}

impl<T: PacketTransport> PacketLink<T> {
    /// `limits` are the joint limits in the firmware's joint space, checked before sending.
    pub fn new(transport: T, limits: [JointLimits; 3], retry: RetryPolicy) -> Self {
        PacketLink {
            transport,
            limits,
            retry,
            goal: None,
        }
    }

    /// The transport.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.transport
    }

    /// The transport, the link given up.
    pub fn into_transport(self) -> T {
        self.transport
    }

    /// Send `request` and wait for its answer, retrying within the policy. Stale replies (to an
    /// earlier attempt) and datagrams that are not packets are skipped.
    pub fn exchange(&mut self, request: &Packet) -> Result<Packet, LinkError> {
        let id = request.id();
        for _ in 0..self.retry.attempts {
            self.transport.send(request)?;
            let deadline = std::time::Instant::now() + self.retry.timeout;
            loop {
                let left = deadline.saturating_duration_since(std::time::Instant::now());
                if left.is_zero() {
                    break;
                }
                let Some(bytes) = self.transport.recv(left)? else {
                    break;
                };
                let Ok(reply) = Packet::decode(&bytes) else {
                    continue;
                };
                if reply.id() == id {
                    return Ok(reply);
                }
                if reply.id() == command::UNKNOWN && reply.unknown_id() == id {
                    return Err(LinkError::UnknownCommand { id });
                }
            }
        }
        Err(LinkError::Timeout {
            what: self.transport.describe(),
            attempts: self.retry.attempts,
            timeout_ms: self.retry.timeout.as_millis() as u64,
        })
    }

    fn set_setpoint(
        &mut self,
        q: &JointVector,
        duration: Duration,
        mode: Interpolation,
    ) -> Result<(), LinkError> {
        check_limits(q, &self.limits, "setpoint")?;
        let ms = duration.as_secs_f64() * 1e3;
        if !(0.0..=3.6e6).contains(&ms) {
            return Err(crate::BadArgument::Duration { ms }.into());
        }
        let q = q.map(f64::to_degrees);
        let p = Packet::with_floats(
            command::SET_SETPOINT,
            &[ms as f32, mode.to_wire(), q[0] as f32, q[1] as f32, q[2] as f32],
        );
        self.exchange(&p)?;
        self.goal = Some(q.map(f64::to_radians));
        Ok(())
    }

    /// (setpoints, positions) in radians.
    fn positions(&mut self) -> Result<(JointVector, JointVector), LinkError> {
        let r = self.exchange(&Packet::new(command::GET_POSITIONS))?;
        let v = |i: usize| radians(r.float(i) as f64);
        Ok((
            JointVector::new(v(1), v(3), v(5)),
            JointVector::new(v(2), v(4), v(6)),
        ))
    }

    /// (velocity setpoints, velocities) in rad/s.
    fn velocities(&mut self) -> Result<(JointVector, JointVector), LinkError> {
        let r = self.exchange(&Packet::new(command::GET_VELOCITIES))?;
        let v = |i: usize| radians(r.float(i) as f64);
        Ok((
            JointVector::new(v(1), v(4), v(7)),
            JointVector::new(v(2), v(5), v(8)),
        ))
    }
}

impl<T: PacketTransport> ArmLink for PacketLink<T> {
    fn servo_jp(&mut self, q: &JointVector) -> Result<(), LinkError> {
        self.set_setpoint(q, Duration::ZERO, Interpolation::Linear)
    }

    fn interpolate_jp(
        &mut self,
        q: &JointVector,
        duration: Duration,
        mode: Interpolation,
    ) -> Result<(), LinkError> {
        self.set_setpoint(q, duration, mode)
    }

    fn measured_js(&mut self) -> Result<JointState, LinkError> {
        let (_, position) = self.positions()?;
        let (_, velocity) = self.velocities()?;
        Ok(JointState { position, velocity })
    }

    fn setpoint_js(&mut self) -> Result<JointState, LinkError> {
        let (position, _) = self.positions()?;
        let (velocity, _) = self.velocities()?;
        Ok(JointState { position, velocity })
    }

    fn goal_js(&mut self) -> Result<JointVector, LinkError> {
        match self.goal {
            Some(g) => Ok(g),
            None => Ok(self.positions()?.0),
        }
    }

    fn set_gripper(&mut self, opening: GripperOpening) -> Result<(), LinkError> {
        let mut p = Packet::new(command::GRIPPER);
        p.set_byte(0, opening.value());
        self.exchange(&p).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_little_endian_id_then_floats() {
        let p = Packet::with_floats(command::SET_SETPOINT, &[1000.0, 1.0, 45.0]);
        assert_eq!(&p.bytes[..4], &1848u32.to_le_bytes());
        assert_eq!(&p.bytes[4..8], &1000f32.to_le_bytes());
        assert_eq!(p.float(2), 45.0);
        assert_eq!(Packet::decode(&p.bytes).unwrap(), p);
        assert!(Packet::decode(&p.bytes[..63]).is_err());
    }
}

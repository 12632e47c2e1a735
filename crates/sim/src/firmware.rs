//! The emulated Hephaestus firmware: the SimplePacketComs handler, the 15 ms planner with
//! linear/sinusoidal interpolation and joint-limit clamping, and servo dynamics (rate-limited
//! first-order tracking at the LX-224's ~0.2 s/60°, with small position noise), plus the
//! gripper. Time is injected: wall time for `hephaestus emulate`, virtual time in the simulator.

use hephaestus_kinematics::units::{degrees, radians};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hephaestus_kinematics::{JointLimits, JointVector};
use hephaestus_link::{
    Interpolation, LinkError, Move, PACKET_LEN, Packet, PacketTransport, SharedClock, command,
};
use rand::RngExt;

use crate::faults::FaultPlan;

/// The planner period of the firmware.
pub const PLANNER_PERIOD: Duration = Duration::from_millis(15);
/// Integration step of the servo dynamics.
const STEP: Duration = Duration::from_millis(1);
/// Longest move the board plans (ms): the LX-224's own limit on a timed move.
const MAX_MOVE_MS: f64 = 30_000.0;

/// How the emulated servos move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoDynamics {
    /// Largest speed (rad/s): the LX-224 does 60° in about 0.2 s.
    pub max_speed: f64,
    /// Time constant of the tracking (s).
    pub time_constant: f64,
    /// Standard deviation of the reported position (rad).
    pub noise: f64,
}

impl Default for ServoDynamics {
    fn default() -> Self {
        ServoDynamics {
            max_speed: radians(60.0) / 0.2,
            time_constant: 0.03,
            noise: radians(0.03),
        }
    }
}

/// The firmware's state.
#[derive(Debug)]
pub struct VirtualFirmware {
    limits: [JointLimits; 3],
    dynamics: ServoDynamics,
    current: Move,
    setpoint: JointVector,
    setpoint_velocity: JointVector,
    position: JointVector,
    velocity: JointVector,
    gripper: u8,
    pid: [f32; 9],
    /// Per-joint speed caps set by command 1811 (deg/s, 0 = none).
    speed_caps: [f32; 3],
    /// Simulated time up to which the dynamics have been integrated.
    time: Duration,
    next_plan: Duration,
    /// The faults it injects.
    pub faults: FaultPlan,
    /// Every gripper command: when, the opening, and where the joints truly were (for the
    /// simulated world's grasp and release).
    pub gripper_events: Vec<(Duration, u8, JointVector)>,
    /// Faults that strike at a given time (a wire coming loose mid-move).
    pub scheduled_faults: Vec<(Duration, crate::faults::Fault)>,
}

impl VirtualFirmware {
    /// Powered up at `q` (rad), at time `now`.
    pub fn new(limits: [JointLimits; 3], q: JointVector, now: Duration, faults: FaultPlan) -> Self {
        VirtualFirmware {
            limits,
            dynamics: ServoDynamics::default(),
            current: Move::hold(q, now),
            setpoint: q,
            setpoint_velocity: JointVector::zeros(),
            position: q,
            velocity: JointVector::zeros(),
            gripper: 180,
            pid: [0.0; 9],
            speed_caps: [0.0; 3],
            time: now,
            next_plan: now,
            faults,
            gripper_events: Vec::new(),
            scheduled_faults: Vec::new(),
        }
    }

    /// The same firmware with other servo dynamics.
    pub fn with_dynamics(mut self, dynamics: ServoDynamics) -> Self {
        self.dynamics = dynamics;
        self
    }

    /// True joint positions (rad), without sensor noise.
    pub fn true_position(&self) -> JointVector {
        self.position
    }

    /// The gripper's opening, 0 (closed) … 180 (open).
    pub fn gripper(&self) -> u8 {
        self.gripper
    }

    /// Integrate the planner and the servos up to `now`.
    pub fn advance_to(&mut self, now: Duration) {
        while let Some(k) = self.scheduled_faults.iter().position(|(t, _)| *t <= now) {
            let (_, f) = self.scheduled_faults.remove(k);
            self.faults.add(f);
        }
        while self.time + STEP <= now {
            if self.time >= self.next_plan {
                let (sp, v) = self.current.setpoint(self.time);
                self.setpoint = JointVector::from_fn(|i, _| self.limits[i].clamp(sp[i]));
                self.setpoint_velocity = v;
                self.next_plan += PLANNER_PERIOD;
            }
            let dt = STEP.as_secs_f64();
            for i in 0..3 {
                let joint_id = i as u8 + 1;
                if self.faults.is_silent(joint_id) {
                    // A servo that hears nothing holds its last command... and goes limp here.
                    self.velocity[i] = 0.0;
                    continue;
                }
                let cap = match self.speed_caps[i] {
                    c if c > 0.0 => radians(c as f64).min(self.dynamics.max_speed),
                    _ => self.dynamics.max_speed,
                };
                let wanted = (self.setpoint[i] - self.position[i]) / self.dynamics.time_constant;
                let v = wanted.clamp(-cap, cap);
                self.position[i] += v * dt;
                self.velocity[i] = v;
            }
            self.time += STEP;
        }
    }

    fn noisy(&mut self, v: f64) -> f64 {
        // Box–Muller: two uniforms make one normal sample.
        let (u1, u2): (f64, f64) = (
            self.faults.rng().random::<f64>().max(1e-12),
            self.faults.rng().random(),
        );
        v + self.dynamics.noise * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Answer one packet as the board would (before fault injection).
    pub fn respond(&mut self, request: &Packet, now: Duration) -> Packet {
        self.advance_to(now);
        let id = request.id();
        let deg = |v: f64| degrees(v) as f32;
        match id {
            command::SET_SETPOINT => {
                let values: [f32; 5] = std::array::from_fn(|k| request.float(k));
                if !values.iter().all(|v| v.is_finite()) {
                    // A poisoned setpoint moves nothing; the board still answers every packet.
                    return *request;
                }
                let ms = f64::from(values[0]).clamp(0.0, MAX_MOVE_MS);
                let mode = Interpolation::from_wire(values[1]);
                let goal = JointVector::new(
                    radians(f64::from(values[2])),
                    radians(f64::from(values[3])),
                    radians(f64::from(values[4])),
                );
                let goal = JointVector::from_fn(|i, _| self.limits[i].clamp(goal[i]));
                self.current = Move {
                    start: self.setpoint,
                    goal,
                    t0: now,
                    duration: Duration::from_secs_f64(ms / 1e3),
                    mode,
                };
                if ms == 0.0 {
                    self.setpoint = goal;
                }
                *request
            }
            command::GET_POSITIONS => {
                let mut values = vec![3.0f32];
                for i in 0..3 {
                    let measured = self.noisy(self.position[i]);
                    values.extend([deg(self.setpoint[i]), deg(measured)]);
                }
                Packet::with_floats(id, &values)
            }
            command::GET_VELOCITIES => {
                let mut values = vec![3.0f32];
                for i in 0..3 {
                    values.extend([deg(self.setpoint_velocity[i]), deg(self.velocity[i]), 0.0]);
                }
                Packet::with_floats(id, &values)
            }
            command::GET_PID => Packet::with_floats(id, &self.pid),
            command::SET_PID => {
                let gains: [f32; 9] = std::array::from_fn(|k| request.float(k));
                if gains.iter().all(|g| g.is_finite()) {
                    self.pid = gains;
                }
                *request
            }
            command::SET_VELOCITY => {
                for (i, c) in self.speed_caps.iter_mut().enumerate() {
                    *c = request.float(i).max(0.0);
                }
                *request
            }
            command::GRIPPER => {
                self.gripper = request.byte(0).min(180);
                self.gripper_events.push((now, self.gripper, self.position));
                *request
            }
            other => {
                let mut p = Packet::new(command::UNKNOWN);
                p.bytes[4..8].copy_from_slice(&other.to_le_bytes());
                p
            }
        }
    }

    /// Answer one packet with faults applied: the datagrams to send back, and how late.
    pub fn handle(&mut self, request: &Packet, now: Duration) -> (Vec<Vec<u8>>, Duration) {
        self.advance_to(now);
        if self.faults.silent_all {
            self.advance_to(now);
            return (Vec::new(), Duration::ZERO);
        }
        let mut reply = self.respond(request, now);
        if self.faults.strike_drop() {
            return (Vec::new(), Duration::ZERO);
        }
        let mut out = Vec::new();
        if self.faults.strike_garbage() {
            out.push(self.faults.garbage_bytes());
        }
        if self.faults.strike_corrupt() {
            // Packets carry no checksum: a corrupted one arrives with a mangled id.
            reply.bytes[0] ^= 0x5a;
        }
        out.push(reply.bytes.to_vec());
        (out, self.faults.delay)
    }
}

/// The emulated firmware reached in-process: a [`PacketTransport`] whose replies arrive on the
/// shared clock (under a virtual clock, waiting for one moves time forward).
pub struct FirmwareTransport {
    firmware: Arc<Mutex<VirtualFirmware>>,
    clock: SharedClock,
    pending: VecDeque<(Duration, Vec<u8>)>,
}

impl FirmwareTransport {
    /// A transport to `firmware`, its replies timed by `clock`.
    pub fn new(firmware: Arc<Mutex<VirtualFirmware>>, clock: SharedClock) -> Self {
        FirmwareTransport {
            firmware,
            clock,
            pending: VecDeque::new(),
        }
    }
}

impl PacketTransport for FirmwareTransport {
    fn send(&mut self, packet: &Packet) -> Result<(), LinkError> {
        let now = self.clock.now();
        let mut fw = self
            .firmware
            .lock()
            .map_err(|_| LinkError::Panicked("the emulated firmware"))?;
        let (replies, delay) = fw.handle(packet, now);
        // A USB round trip is about a millisecond.
        let at = now + Duration::from_micros(500) + delay;
        self.pending.extend(replies.into_iter().map(|r| (at, r)));
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Vec<u8>>, LinkError> {
        let deadline = self.clock.now() + timeout;
        match self.pending.front() {
            Some((at, _)) if *at <= deadline => {
                self.clock.sleep_until(*at);
                Ok(self.pending.pop_front().map(|(_, r)| r))
            }
            _ => {
                self.clock.sleep_until(deadline);
                Ok(None)
            }
        }
    }

    fn describe(&self) -> String {
        "the emulated arm (in-process)".into()
    }
}

/// Keeps a packet the right size for the wire.
pub(crate) fn as_packet(bytes: &[u8]) -> Option<Packet> {
    (bytes.len() == PACKET_LEN)
        .then(|| Packet::decode(bytes).ok())
        .flatten()
}

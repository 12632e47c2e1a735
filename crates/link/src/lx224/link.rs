//! The arm driven straight from the host over an LX-224 bus, no firmware board: a background
//! loop does every 15 ms what the firmware would — read each servo, interpolate the current
//! move, clamp it to the limits, send each servo its target with MOVE_TIME_WAIT_WRITE, then one
//! broadcast MOVE_START so all three start together.

use hephaestus_kinematics::units::{degrees, radians};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use hephaestus_kinematics::{JointLimits, JointVector};

use super::DEG_PER_TICK;
use super::bus::{BusPort, Lx224Bus};
use super::codec::Command;
use super::frame::BROADCAST;
use crate::{ArmLink, GripperOpening, Interpolation, JointState, LinkError, Move, SharedClock, check_limits};

/// One joint's servo: its bus id and how its ticks map to the joint angle:
/// q = direction · (ticks − zero_ticks) · 0.24°.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lx224Joint {
    /// The servo's bus id.
    pub id: u8,
    /// Ticks at joint angle 0.
    pub zero_ticks: f64,
    /// +1 or −1.
    pub direction: f64,
}

impl Lx224Joint {
    /// The joint angle of a position in ticks (rad).
    pub fn to_radians(&self, ticks: i16) -> f64 {
        radians(self.direction * (ticks as f64 - self.zero_ticks) * DEG_PER_TICK)
    }

    /// The tick count for angle `q`, within the servo's 0–1000.
    pub fn to_ticks(&self, q: f64) -> u16 {
        (self.zero_ticks + self.direction * degrees(q) / DEG_PER_TICK)
            .round()
            .clamp(0.0, 1000.0) as u16
    }
}

/// Why the bus cannot grasp: the gripper is a hobby servo on the firmware board's PWM pin, not
/// a bus servo, and what to use instead.
pub const NO_GRIPPER_ON_THE_BUS: &str = "the gripper is a hobby servo on the firmware board, which the LX-224 bus cannot drive: use --link hid (the board over USB) to grasp, or fit a bus servo and name it in [link.lx224_gripper]";

/// How the three joints sit on the bus.
#[derive(Debug, Clone, PartialEq)]
pub struct Lx224LinkConfig {
    /// Base, shoulder, elbow.
    pub joints: [Lx224Joint; 3],
    /// Joint limits in this link's joint space; the planner clamps to them.
    pub limits: [JointLimits; 3],
    /// The planner period (the firmware's is 15 ms).
    pub period: Duration,
    /// A gripper on the bus, if one is fitted.
    pub gripper: Option<crate::Lx224GripperConfig>,
}

impl Lx224LinkConfig {
    /// Servos 1, 2, 3 centred at tick 500, turning with the joints.
    pub fn hephaestus(limits: [JointLimits; 3]) -> Self {
        let joint = |id| Lx224Joint {
            id,
            zero_ticks: 500.0,
            direction: 1.0,
        };
        Lx224LinkConfig {
            joints: [joint(1), joint(2), joint(3)],
            limits,
            period: Duration::from_millis(15),
            gripper: None,
        }
    }
}

#[derive(Debug)]
struct Shared {
    current: Move,
    measured: Option<JointState>,
    setpoint: JointState,
    fault: Option<LinkError>,
    running: bool,
    cycles: u64,
    /// A gripper position (ticks) for the next cycle to send.
    gripper: Option<u16>,
    /// Turn the joints' torque off and end: asked by `release`.
    release: bool,
}

/// [`ArmLink`] over a bus of three LX-224 servos, with the planner loop on a thread.
pub struct Lx224Link {
    shared: Arc<Mutex<Shared>>,
    clock: SharedClock,
    limits: [JointLimits; 3],
    gripper: Option<crate::Lx224GripperConfig>,
    thread: Option<JoinHandle<()>>,
}

impl Lx224Link {
    /// Start the planner on `bus`: it first reads where the servos are and holds them there.
    pub fn start<P: BusPort + 'static>(
        mut bus: Lx224Bus<P>,
        config: Lx224LinkConfig,
        clock: SharedClock,
    ) -> Result<Self, LinkError> {
        let mut q = JointVector::zeros();
        for (i, j) in config.joints.iter().enumerate() {
            q[i] = j.to_radians(bus.position(j.id)?);
        }
        let now = clock.now();
        let shared = Arc::new(Mutex::new(Shared {
            current: Move::hold(q, now),
            measured: Some(JointState {
                position: q,
                velocity: JointVector::zeros(),
            }),
            setpoint: JointState {
                position: q,
                velocity: JointVector::zeros(),
            },
            fault: None,
            running: true,
            cycles: 0,
            gripper: None,
            release: false,
        }));
        let thread = {
            let (shared, clock, config) = (shared.clone(), clock.clone(), config.clone());
            std::thread::Builder::new()
                .name("lx224-planner".into())
                .spawn(move || planner(bus, config, clock, shared))
                .map_err(|e| LinkError::io("planner thread", e))?
        };
        Ok(Lx224Link {
            shared,
            clock,
            limits: config.limits,
            gripper: config.gripper,
            thread: Some(thread),
        })
    }

    fn state(&self) -> Result<std::sync::MutexGuard<'_, Shared>, LinkError> {
        let s = self
            .shared
            .lock()
            .map_err(|_| LinkError::Panicked("the planner thread"))?;
        match &s.fault {
            Some(f) => Err(LinkError::Stopped(Box::new(f.clone()))),
            None => Ok(s),
        }
    }

    /// Planner cycles run so far.
    pub fn cycles(&self) -> u64 {
        self.shared.lock().map(|s| s.cycles).unwrap_or(0)
    }

    /// The fault that stopped the planner, if any.
    pub fn fault(&self) -> Option<LinkError> {
        self.shared.lock().ok().and_then(|s| s.fault.clone())
    }
}

impl Drop for Lx224Link {
    fn drop(&mut self) {
        if let Ok(mut s) = self.shared.lock() {
            s.running = false;
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The 15 ms loop. On any bus fault it records the fault, tries to stop every servo where it
/// is (MOVE_STOP broadcast), and ends: nothing moves until a new link is made.
fn planner<P: BusPort>(
    mut bus: Lx224Bus<P>,
    config: Lx224LinkConfig,
    clock: SharedClock,
    shared: Arc<Mutex<Shared>>,
) {
    let mut next = clock.now();
    let mut last: Option<(Duration, JointVector)> = None;
    loop {
        let (current, running, grip, release) = match shared.lock() {
            Ok(mut s) => (s.current, s.running, s.gripper.take(), s.release),
            Err(_) => return,
        };
        if !running {
            return;
        }
        if release {
            let mut burst: Vec<(u8, Command)> = config
                .joints
                .iter()
                .map(|j| (j.id, Command::LoadWrite { torque: false }))
                .collect();
            burst.push((BROADCAST, Command::MoveStop));
            let sent = bus.write_batch(&burst);
            if let Ok(mut s) = shared.lock() {
                s.running = false;
                if let Err(e) = sent {
                    s.fault = Some(e);
                }
            }
            return;
        }
        let mut cycle = || -> Result<(JointVector, JointVector), LinkError> {
            let mut q = JointVector::zeros();
            for (i, j) in config.joints.iter().enumerate() {
                q[i] = j.to_radians(bus.position(j.id)?);
            }
            let (target, velocity) = current.setpoint(clock.now() + config.period);
            let ms = config.period.as_millis() as u16;
            let mut burst: Vec<(u8, Command)> = config
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| {
                    let t = config.limits[i].clamp(target[i]);
                    (
                        j.id,
                        Command::MoveTimeWaitWrite {
                            position: j.to_ticks(t),
                            time_ms: ms,
                        },
                    )
                })
                .collect();
            if let (Some(ticks), Some(g)) = (grip, &config.gripper) {
                // The jaws take a quarter second, started with the joints.
                burst.push((
                    g.id,
                    Command::MoveTimeWaitWrite {
                        position: ticks,
                        time_ms: 250,
                    },
                ));
            }
            burst.push((BROADCAST, Command::MoveStart));
            bus.write_batch(&burst)?;
            Ok((q, velocity))
        };
        let result = cycle();
        let now = clock.now();
        let Ok(mut s) = shared.lock() else { return };
        match result {
            Ok((q, setpoint_velocity)) => {
                let velocity = match last {
                    Some((t, q0)) if now > t => (q - q0) / (now - t).as_secs_f64(),
                    _ => JointVector::zeros(),
                };
                last = Some((now, q));
                s.measured = Some(JointState {
                    position: q,
                    velocity,
                });
                s.setpoint = JointState {
                    position: current.setpoint(now).0,
                    velocity: setpoint_velocity,
                };
                s.cycles += 1;
            }
            Err(e) => {
                tracing::error!("LX-224 planner stopped: {e}");
                s.fault = Some(e);
                drop(s);
                let _ = bus.write(BROADCAST, Command::MoveStop);
                return;
            }
        }
        drop(s);
        next += config.period;
        if next < clock.now() {
            next = clock.now(); // overran: do not try to catch up with a burst
        }
        clock.sleep_until(next);
    }
}

impl ArmLink for Lx224Link {
    fn servo_jp(&mut self, q: &JointVector) -> Result<(), LinkError> {
        check_limits(q, &self.limits, "servo_jp")?;
        let now = self.clock.now();
        self.state()?.current = Move::hold(*q, now);
        Ok(())
    }

    fn interpolate_jp(
        &mut self,
        q: &JointVector,
        duration: Duration,
        mode: Interpolation,
    ) -> Result<(), LinkError> {
        check_limits(q, &self.limits, "interpolate_jp")?;
        let now = self.clock.now();
        let mut s = self.state()?;
        let start = s.current.setpoint(now).0;
        s.current = Move {
            start,
            goal: *q,
            t0: now,
            duration,
            mode,
        };
        Ok(())
    }

    fn measured_js(&mut self) -> Result<JointState, LinkError> {
        self.state()?
            .measured
            .ok_or(LinkError::Malformed("no measurement from the bus yet".into()))
    }

    fn setpoint_js(&mut self) -> Result<JointState, LinkError> {
        Ok(self.state()?.setpoint)
    }

    fn goal_js(&mut self) -> Result<JointVector, LinkError> {
        Ok(self.state()?.current.goal)
    }

    fn release(&mut self) -> Result<(), LinkError> {
        self.state()?.release = true;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        match self.shared.lock() {
            Ok(s) => s.fault.clone().map_or(Ok(()), Err),
            Err(_) => Err(LinkError::Panicked("the planner thread")),
        }
    }

    fn set_gripper(&mut self, opening: GripperOpening) -> Result<(), LinkError> {
        let Some(g) = self.gripper else {
            return Err(crate::BadArgument::Unsupported(NO_GRIPPER_ON_THE_BUS).into());
        };
        // 0 closed … 180 open, linearly between the servo's two positions.
        let ticks = g.closed_ticks + (g.open_ticks - g.closed_ticks) * opening.value() as f64 / 180.0;
        let asked = {
            let mut s = self.state()?;
            s.gripper = Some(ticks.round().clamp(0.0, 1000.0) as u16);
            s.cycles
        };
        // Sent with the next planner cycle: wait for it (a few periods at most), so a command
        // that ends right after this has still reached the servo.
        for _ in 0..200 {
            let s = self.state()?;
            if s.gripper.is_none() && s.cycles > asked {
                return Ok(());
            }
            drop(s);
            self.clock
                .sleep_until(self.clock.now() + Duration::from_millis(2));
        }
        Err(LinkError::Timeout {
            what: format!("the gripper servo {}", g.id),
            attempts: 1,
            timeout_ms: 400,
        })
    }
}

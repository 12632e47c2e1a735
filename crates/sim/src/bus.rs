//! A virtual LX-224 bus with servos on a pseudo-terminal: the host opens the pty's path as it
//! would a USB serial adapter. Like the real one-wire bus it echoes the host's bytes, answers
//! read commands, honours every write, and holds to the 115200-baud byte time, so timing seen
//! by the host is realistic.

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsFd, AsRawFd};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hephaestus_link::lx224::{BROADCAST, Command, FrameParser, Reply, byte_time};
use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
use nix::sys::termios;

use crate::faults::FaultPlan;

/// One emulated servo's registers and motion.
#[derive(Debug, Clone)]
pub struct VirtualServo {
    /// Its bus id.
    pub id: u8,
    /// Ticks at the start and end of the current move, and its timing.
    from: f64,
    to: f64,
    started: Instant,
    duration: Duration,
    pending: Option<(u16, u16)>,
    /// Angle offset adjusted (not yet saved), ticks.
    pub offset: i8,
    /// Angle offset saved.
    pub saved_offset: i8,
    /// Angle limits (ticks, min–max).
    pub angle_limits: (u16, u16),
    /// Input voltage limits (mV, min–max).
    pub vin_limits: (u16, u16),
    /// Temperature limit (°C).
    pub temp_limit: u8,
    /// Motor mode (on, speed).
    pub motor: (bool, i16),
    /// Torque on.
    pub torque: bool,
    /// LED off.
    pub led_off: bool,
    /// Which faults light the LED (bits: 1 temperature, 2 voltage, 4 stall).
    pub led_alarms: u8,
}

impl VirtualServo {
    /// A servo of `id` at `ticks`, factory settings.
    pub fn new(id: u8, ticks: u16) -> Self {
        VirtualServo {
            id,
            from: ticks as f64,
            to: ticks as f64,
            started: Instant::now(),
            duration: Duration::ZERO,
            pending: None,
            offset: 0,
            saved_offset: 0,
            angle_limits: (0, 1000),
            vin_limits: (4500, 12000),
            temp_limit: 85,
            motor: (false, 0),
            torque: true,
            led_off: false,
            led_alarms: 7,
        }
    }

    /// Position in ticks now.
    pub fn position(&self) -> f64 {
        let d = self.duration.as_secs_f64();
        let s = if d > 0.0 {
            (self.started.elapsed().as_secs_f64() / d).min(1.0)
        } else {
            1.0
        };
        self.from + (self.to - self.from) * s
    }

    fn start_move(&mut self, position: u16, time_ms: u16) {
        let (lo, hi) = self.angle_limits;
        self.from = self.position();
        self.to = position.clamp(lo, hi) as f64;
        self.started = Instant::now();
        // The servo cannot beat ~0.2 s per 60° (250 ticks): longer moves take longer.
        let fastest = (self.to - self.from).abs() / 250.0 * 0.2;
        self.duration = Duration::from_secs_f64((time_ms as f64 / 1e3).max(fastest));
    }

    fn apply(&mut self, cmd: Command) -> Option<Reply> {
        use Command::*;
        match cmd {
            MoveTimeWrite { position, time_ms } => self.start_move(position, time_ms),
            MoveTimeWaitWrite { position, time_ms } => self.pending = Some((position, time_ms)),
            MoveStart => {
                if let Some((p, t)) = self.pending.take() {
                    self.start_move(p, t);
                }
            }
            MoveStop => {
                let p = self.position();
                (self.from, self.to, self.duration) = (p, p, Duration::ZERO);
            }
            IdWrite { new_id } => self.id = new_id,
            AngleOffsetAdjust { offset } => self.offset = offset,
            AngleOffsetWrite => self.saved_offset = self.offset,
            // Like the servo, refuse a range that is empty or off its scale.
            AngleLimitWrite { min, max } if min < max && max <= 1000 => self.angle_limits = (min, max),
            AngleLimitWrite { .. } => {}
            VinLimitWrite { min_mv, max_mv } if min_mv < max_mv => self.vin_limits = (min_mv, max_mv),
            VinLimitWrite { .. } => {}
            TempMaxLimitWrite { celsius } => self.temp_limit = celsius,
            MotorModeWrite { motor, speed } => self.motor = (motor, speed),
            LoadWrite { torque } => self.torque = torque,
            LedCtrlWrite { off } => self.led_off = off,
            LedErrorWrite { alarms } => self.led_alarms = alarms,
            MoveTimeRead => {
                return Some(Reply::MoveTime {
                    position: self.to as u16,
                    time_ms: self.duration.as_millis() as u16,
                });
            }
            IdRead => return Some(Reply::Id(self.id)),
            AngleOffsetRead => return Some(Reply::AngleOffset(self.offset)),
            AngleLimitRead => {
                return Some(Reply::AngleLimit {
                    min: self.angle_limits.0,
                    max: self.angle_limits.1,
                });
            }
            VinLimitRead => {
                return Some(Reply::VinLimit {
                    min_mv: self.vin_limits.0,
                    max_mv: self.vin_limits.1,
                });
            }
            TempMaxLimitRead => return Some(Reply::TempMaxLimit(self.temp_limit)),
            TempRead => return Some(Reply::Temp(38)),
            VinRead => return Some(Reply::Vin(7400)),
            PosRead => {
                return Some(Reply::Position(
                    (self.position() - self.offset as f64).round() as i16
                ));
            }
            MotorModeRead => {
                return Some(Reply::MotorMode {
                    motor: self.motor.0,
                    speed: self.motor.1,
                });
            }
            LoadRead => return Some(Reply::Load(self.torque)),
            LedCtrlRead => return Some(Reply::LedCtrl { off: self.led_off }),
            LedErrorRead => return Some(Reply::LedError(self.led_alarms)),
        }
        None
    }
}

/// The bus: its servos, its faults, and the pty it listens on.
pub struct VirtualBus {
    /// The servos on the bus.
    pub servos: Arc<Mutex<Vec<VirtualServo>>>,
    /// The faults the bus injects.
    pub faults: Arc<Mutex<FaultPlan>>,
    path: String,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

/// Sleep until `t`, spinning the last stretch: byte times are 87 µs, finer than sleep's grain.
fn wait_until(t: Instant) {
    let now = Instant::now();
    if t > now + Duration::from_micros(300) {
        std::thread::sleep(t - now - Duration::from_micros(200));
    }
    while Instant::now() < t {
        std::hint::spin_loop();
    }
}

impl VirtualBus {
    /// Servos 1, 2, 3 at the centre (tick 500), on a fresh pseudo-terminal.
    pub fn spawn(faults: FaultPlan) -> std::io::Result<Self> {
        let servos = (1..=3).map(|id| VirtualServo::new(id, 500)).collect();
        Self::spawn_with(servos, faults)
    }

    /// A bus with these `servos` on a new pseudo-terminal.
    pub fn spawn_with(servos: Vec<VirtualServo>, faults: FaultPlan) -> std::io::Result<Self> {
        let pty = nix::pty::openpty(None, None).map_err(std::io::Error::from)?;
        let (master, slave) = (File::from(pty.master), File::from(pty.slave));
        let mut t = termios::tcgetattr(&slave).map_err(std::io::Error::from)?;
        termios::cfmakeraw(&mut t);
        termios::tcsetattr(&slave, termios::SetArg::TCSANOW, &t).map_err(std::io::Error::from)?;
        let path = std::fs::read_link(format!("/proc/self/fd/{}", slave.as_raw_fd()))?
            .display()
            .to_string();
        let servos = Arc::new(Mutex::new(servos));
        let faults = Arc::new(Mutex::new(faults));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (servos, faults, stop) = (servos.clone(), faults.clone(), stop.clone());
            std::thread::Builder::new()
                .name("lx224-bus".into())
                .spawn(move || {
                    // Holding the slave open keeps the pty alive while the host reopens it.
                    let _slave = slave;
                    serve(master, servos, faults, stop)
                })?
        };
        Ok(VirtualBus {
            servos,
            faults,
            path,
            stop,
            thread: Some(thread),
        })
    }

    /// The device path to open, like `/dev/pts/7`.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Serve until the bus is stopped (dropped elsewhere, or the process ends).
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for VirtualBus {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn serve(
    mut master: File,
    servos: Arc<Mutex<Vec<VirtualServo>>>,
    faults: Arc<Mutex<FaultPlan>>,
    stop: Arc<AtomicBool>,
) {
    let mut parser = FrameParser::new();
    // When the wire is next free: bytes leave at one byte time each.
    let mut wire_free = Instant::now();
    let mut buf = [0u8; 256];
    while !stop.load(Ordering::Relaxed) {
        let ready = {
            let mut fds = [PollFd::new(master.as_fd(), PollFlags::POLLIN)];
            poll(&mut fds, PollTimeout::from(20u8)).unwrap_or(0)
        };
        if ready == 0 {
            continue;
        }
        let n = match master.read(&mut buf) {
            Ok(0) | Err(_) => {
                // The host closed its side; wait for it to come back.
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            Ok(n) => n,
        };
        // The bytes took their time to cross the wire; the host hears them as they do.
        let arrived = Instant::now().max(wire_free);
        wire_free = arrived + byte_time() * n as u32;
        wait_until(wire_free);
        if master.write_all(&buf[..n]).is_err() {
            continue;
        }
        parser.push(&buf[..n]);
        while let Some(frame) = parser.next_frame() {
            let Ok(frame) = frame else { continue };
            let Ok(cmd) = Command::from_frame(&frame) else {
                continue;
            };
            let Ok(mut plan) = faults.lock() else { return };
            let Ok(mut servos) = servos.lock() else { return };
            let mut replies = Vec::new();
            for s in servos
                .iter_mut()
                .filter(|s| frame.id == BROADCAST || s.id == frame.id)
            {
                if plan.is_silent(s.id) {
                    continue; // the loose wire: it neither hears nor answers
                }
                if let Some(r) = s.apply(cmd)
                    && frame.id != BROADCAST
                {
                    replies.push(r.frame(s.id).to_bytes());
                }
            }
            drop(servos);
            for mut reply in replies {
                if plan.strike_drop() {
                    continue;
                }
                let mut bytes = Vec::new();
                if plan.strike_garbage() {
                    bytes.extend(plan.garbage_bytes());
                }
                if plan.strike_corrupt() {
                    let last = reply.len() - 1;
                    reply[last] ^= 0xA5;
                }
                bytes.extend(reply);
                let delay = plan.delay;
                // A servo answers a little after the request's last byte.
                let start = Instant::now().max(wire_free) + Duration::from_micros(20) + delay;
                wire_free = start + byte_time() * bytes.len() as u32;
                wait_until(wire_free);
                let _ = master.write_all(&bytes);
            }
        }
    }
}

//! The half-duplex LX-224 bus: one wire, so the host reads back every byte it sends before the
//! servo's answer. Every read has a timeout and bounded retries; a servo that stays silent is a
//! typed fault naming it.

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use super::codec::{Command, Reply};
use super::frame::FrameParser;
use crate::{BadArgument, LinkError, RetryPolicy};

/// A serial port as the bus needs it.
pub trait BusPort: Read + Write + Send {
    /// How long one `read` may wait.
    fn set_read_timeout(&mut self, timeout: Duration) -> std::io::Result<()>;
    /// Drop bytes waiting in the input buffer.
    fn discard_input(&mut self) -> std::io::Result<()>;
}

impl BusPort for serialport::TTYPort {
    fn set_read_timeout(&mut self, timeout: Duration) -> std::io::Result<()> {
        serialport::SerialPort::set_timeout(self, timeout).map_err(std::io::Error::other)
    }

    fn discard_input(&mut self) -> std::io::Result<()> {
        serialport::SerialPort::clear(self, serialport::ClearBuffer::Input).map_err(std::io::Error::other)
    }
}

/// Whether the adapter echoes the host's bytes (a true one-wire half-duplex adapter does).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EchoMode {
    /// The adapter echoes every byte sent (half-duplex, the usual).
    Expect,
    /// No echo (a full-duplex adapter).
    Absent,
}

/// A driver for the servos on one bus.
pub struct Lx224Bus<P: BusPort> {
    port: P,
    name: String,
    parser: FrameParser,
    /// Timeout and attempts per request.
    pub retry: RetryPolicy,
    /// Whether the adapter echoes.
    pub echo: EchoMode,
    /// Frames rejected (bad checksum or length) so far: a noisy wire shows here.
    pub rejected_frames: u64,
    /// An exchange timed out: stale bytes may still arrive, so flush before the next one.
    unsettled: bool,
}

impl Lx224Bus<serialport::TTYPort> {
    /// Open a serial device at 115200 8N1.
    pub fn open(path: &str) -> Result<Self, LinkError> {
        let port = serialport::new(path, super::BAUD)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(Duration::from_millis(20))
            .open_native()
            .map_err(|e| LinkError::open(path, e))?;
        Ok(Lx224Bus::new(port, path))
    }
}

impl<P: BusPort> Lx224Bus<P> {
    /// A bus on `port`, named `name` in errors.
    pub fn new(port: P, name: &str) -> Self {
        Lx224Bus {
            port,
            name: name.to_owned(),
            parser: FrameParser::new(),
            retry: RetryPolicy {
                timeout: Duration::from_millis(20),
                attempts: 3,
            },
            echo: EchoMode::Expect,
            rejected_frames: 0,
            unsettled: true,
        }
    }

    /// Put `bytes` on the wire for attempt `attempt`. A late answer to an earlier attempt (or
    /// request) must not be taken for this one, so stale input is dropped first when there may
    /// be some.
    fn send(&mut self, bytes: &[u8], attempt: u32) -> Result<(), LinkError> {
        if attempt > 0 || self.unsettled {
            self.port
                .discard_input()
                .map_err(|e| LinkError::io(&self.name, e))?;
            self.unsettled = false;
        }
        self.parser.clear();
        self.port
            .write_all(bytes)
            .map_err(|e| LinkError::io(&self.name, e))?;
        self.port.flush().map_err(|e| LinkError::io(&self.name, e))
    }

    /// Send `cmd` to servo `id`; for read commands wait for and return the answer.
    pub fn request(&mut self, id: u8, cmd: Command) -> Result<Option<Reply>, LinkError> {
        cmd.validate().map_err(BadArgument::from)?;
        let frame = cmd.frame(id);
        let bytes = frame.to_bytes();
        let mut corrupted = 0u32;
        for attempt in 0..self.retry.attempts {
            self.send(&bytes, attempt)?;
            let deadline = Instant::now() + self.retry.timeout;
            let mut echoed = self.echo == EchoMode::Absent;
            loop {
                match self.next_frame(deadline, id, &mut corrupted)? {
                    None => {
                        // Timed out: try again; whatever comes late is stale.
                        self.unsettled = true;
                        break;
                    }
                    Some(f) if !echoed && f == frame => {
                        echoed = true;
                        if !cmd.expects_reply() {
                            return Ok(None);
                        }
                    }
                    Some(f) if cmd.expects_reply() && f.id == id && f.cmd == frame.cmd && f != frame => {
                        match Reply::from_frame(&f) {
                            Ok(r) => return Ok(Some(r)),
                            Err(_) => self.rejected_frames += 1,
                        }
                    }
                    Some(_) => {} // another servo's traffic or stale bytes
                }
            }
            if !cmd.expects_reply() && self.echo == EchoMode::Absent {
                return Ok(None);
            }
        }
        if corrupted > 0 {
            Err(LinkError::Corrupt {
                id,
                frames: corrupted,
            })
        } else if cmd.expects_reply() && id != super::BROADCAST {
            Err(LinkError::ServoSilent {
                id,
                attempts: self.retry.attempts,
            })
        } else {
            Err(LinkError::Timeout {
                what: format!(
                    "the echo of our bytes on {} (is the adapter half-duplex?)",
                    self.name
                ),
                attempts: self.retry.attempts,
                timeout_ms: self.retry.timeout.as_millis() as u64,
            })
        }
    }

    /// The next good frame before `deadline`; bad checksums from servo `id` are counted.
    fn next_frame(
        &mut self,
        deadline: Instant,
        id: u8,
        corrupted: &mut u32,
    ) -> Result<Option<super::Frame>, LinkError> {
        loop {
            while let Some(r) = self.parser.next_frame() {
                match r {
                    Ok(f) => return Ok(Some(f)),
                    Err(e) => {
                        self.rejected_frames += 1;
                        if matches!(e, super::CodecError::Checksum { id: bad, .. } if bad == id) {
                            *corrupted += 1;
                        }
                    }
                }
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.port
                .set_read_timeout(left)
                .map_err(|e| LinkError::io(&self.name, e))?;
            let mut buf = [0u8; 64];
            match self.port.read(&mut buf) {
                Ok(0) => std::thread::sleep(Duration::from_micros(50)),
                Ok(n) => self.parser.push(&buf[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::WouldBlock
                            // A signal: the loop waits out the rest of the deadline.
                            | std::io::ErrorKind::Interrupted
                    ) => {}
                Err(e) => return Err(LinkError::io(&self.name, e)),
            }
        }
    }

    /// Send several write commands back to back in one burst and wait for all their echoes:
    /// on a half-duplex bus writes draw no answer, so they need not wait for each other. One
    /// burst instead of one exchange each saves a turnaround per command (the planner's three
    /// targets and MOVE_START go out this way).
    pub fn write_batch(&mut self, commands: &[(u8, Command)]) -> Result<(), LinkError> {
        let mut bytes = Vec::with_capacity(commands.len() * 10);
        for (id, cmd) in commands {
            cmd.validate().map_err(BadArgument::from)?;
            if cmd.expects_reply() {
                return Err(BadArgument::ReadInBurst(format!("{cmd:?}")).into());
            }
            bytes.extend(cmd.frame(*id).to_bytes());
        }
        if self.echo == EchoMode::Absent {
            self.port
                .write_all(&bytes)
                .map_err(|e| LinkError::io(&self.name, e))?;
            return self.port.flush().map_err(|e| LinkError::io(&self.name, e));
        }
        let wire = super::byte_time() * bytes.len() as u32;
        let mut corrupted = 0;
        for attempt in 0..self.retry.attempts {
            self.send(&bytes, attempt)?;
            let deadline = Instant::now() + self.retry.timeout + wire;
            let mut echoed = 0;
            while echoed < commands.len() {
                let (id, cmd) = commands[echoed];
                match self.next_frame(deadline, id, &mut corrupted)? {
                    None => {
                        self.unsettled = true;
                        break;
                    }
                    Some(f) if f == cmd.frame(id) => echoed += 1,
                    Some(_) => {}
                }
            }
            if echoed == commands.len() {
                return Ok(());
            }
        }
        Err(LinkError::Timeout {
            what: format!(
                "the echo of our bytes on {} (is the adapter half-duplex?)",
                self.name
            ),
            attempts: self.retry.attempts,
            timeout_ms: self.retry.timeout.as_millis() as u64,
        })
    }

    /// A read command's answer (an error when it does not answer).
    pub fn read(&mut self, id: u8, cmd: Command) -> Result<Reply, LinkError> {
        self.request(id, cmd)?
            .ok_or_else(|| LinkError::Malformed(format!("{cmd:?} is not a read command")))
    }

    /// Send a write command to servo `id`.
    pub fn write(&mut self, id: u8, cmd: Command) -> Result<(), LinkError> {
        self.request(id, cmd).map(|_| ())
    }

    /// Position in ticks (signed; 0–1000 is the 240° range).
    pub fn position(&mut self, id: u8) -> Result<i16, LinkError> {
        match self.read(id, Command::PosRead)? {
            Reply::Position(p) => Ok(p),
            other => Err(LinkError::Malformed(format!("POS_READ answered {other:?}"))),
        }
    }

    /// Servos that answer on ids `ids`, each with its position.
    pub fn scan(&mut self, ids: impl IntoIterator<Item = u8>) -> Result<Vec<(u8, i16)>, LinkError> {
        let mut found = Vec::new();
        for id in ids {
            match self.position(id) {
                Ok(p) => found.push((id, p)),
                Err(LinkError::ServoSilent { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(found)
    }

    /// Give servo `old` the id `new`, and the id it now answers to. Refused when a servo
    /// answers on `new` already (two servos with one id answer on top of each other) and when
    /// `old` does not answer.
    pub fn change_id(&mut self, old: u8, new: u8) -> Result<u8, LinkError> {
        if old == new {
            return Err(BadArgument::SameId(old).into());
        }
        if new > 253 {
            return Err(BadArgument::IdOutOfRange(new).into());
        }
        match self.position(new) {
            Err(LinkError::ServoSilent { .. }) => {}
            Ok(_) | Err(LinkError::Corrupt { .. }) => return Err(LinkError::IdTaken { id: new }),
            Err(e) => return Err(e),
        }
        self.position(old)?;
        self.write(old, Command::IdWrite { new_id: new })?;
        match self.read(new, Command::IdRead)? {
            Reply::Id(now) => Ok(now),
            other => Err(LinkError::Malformed(format!("{other:?} in answer to ID_READ"))),
        }
    }
}

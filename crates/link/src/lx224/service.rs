//! The servo service a person does at the bus: find the servos, read one, move one, renumber,
//! trim, limit, torque, supply and temperature. Each request is one or two bus commands and its
//! answer is a value that prints itself (`Display`) and serialises (`serde`), so a command line,
//! a console or a script says the same thing.

use std::fmt;
use std::time::Duration;

use serde::Serialize;

use super::{BusPort, Command, DEG_PER_TICK, Lx224Bus, Reply};
use crate::{LinkError, RetryPolicy};

/// One thing to do on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoRequest {
    /// Every servo on ids 0–253.
    Scan,
    /// A servo's position and torque.
    Read(u8),
    /// Move `id` to `position` (0–1000 ticks) in `time_ms`.
    Move {
        /// Bus id.
        id: u8,
        /// Ticks, 0–1000.
        position: u16,
        /// Duration of the move (ms).
        time_ms: u16,
    },
    /// Give servo `old` the id `new`.
    ChangeId {
        /// Its id now.
        old: u8,
        /// The id it gets.
        new: u8,
    },
    /// Adjust and save a servo's zero offset (−125–125 ticks).
    Offset {
        /// Bus id.
        id: u8,
        /// Offset (ticks).
        ticks: i8,
    },
    /// Set a servo's angle limits (ticks).
    Limits {
        /// Bus id.
        id: u8,
        /// Lower limit.
        min: u16,
        /// Upper limit.
        max: u16,
    },
    /// Torque on or off.
    Torque {
        /// Bus id.
        id: u8,
        /// On?
        on: bool,
    },
    /// Supply voltage.
    Vin(u8),
    /// Temperature.
    Temp(u8),
}

/// A servo found by [`ServoRequest::Scan`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FoundServo {
    /// Bus id.
    pub id: u8,
    /// Position (ticks).
    pub position: i16,
}

/// What the bus answered; the field names are the JSON the command line prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
#[allow(missing_docs)] // each field is named by what it holds; the variants say what they answer
pub enum ServoAnswer {
    /// The servos on the bus.
    Found { servos: Vec<FoundServo> },
    /// One servo's position (ticks and degrees) and torque.
    Position {
        id: u8,
        position: i16,
        angle_deg: f64,
        torque: bool,
    },
    /// A move sent.
    Moving { id: u8, target: u16, time_ms: u16 },
    /// A servo renumbered: `old` answers as `id` now.
    Renumbered { old: u8, id: u8 },
    /// The offset the servo saved (ticks).
    Offset { id: u8, offset: i8 },
    /// The limits the servo holds (ticks).
    Limits { id: u8, min: u16, max: u16 },
    /// Torque set.
    Torque { id: u8, torque: bool },
    /// Supply voltage (mV).
    Vin { id: u8, vin_mv: u16 },
    /// Temperature (°C).
    Temp { id: u8, temp_c: u8 },
}

impl fmt::Display for ServoAnswer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let on = |b: bool| if b { "on" } else { "off" };
        match self {
            ServoAnswer::Found { servos } => servos
                .iter()
                .try_for_each(|s| writeln!(f, "servo {} at {} ticks", s.id, s.position)),
            ServoAnswer::Position {
                id,
                position,
                angle_deg,
                torque,
            } => writeln!(
                f,
                "servo {id}: {position} ticks ({angle_deg:.2}°), torque {}",
                on(*torque)
            ),
            ServoAnswer::Moving { id, target, time_ms } => {
                writeln!(f, "servo {id} moving to {target} in {time_ms} ms")
            }
            ServoAnswer::Renumbered { old, id } => writeln!(f, "servo {old} is now {id}"),
            ServoAnswer::Offset { id, offset } => writeln!(f, "servo {id} offset {offset} ticks (saved)"),
            ServoAnswer::Limits { id, min, max } => writeln!(f, "servo {id} limits {min}–{max} ticks"),
            ServoAnswer::Torque { id, torque } => writeln!(f, "servo {id} torque {}", on(*torque)),
            ServoAnswer::Vin { id, vin_mv } => writeln!(f, "servo {id}: {vin_mv} mV"),
            ServoAnswer::Temp { id, temp_c } => writeln!(f, "servo {id}: {temp_c} °C"),
        }
    }
}

/// A reply of the wrong kind for `cmd`.
fn unexpected(id: u8, cmd: Command, reply: Reply) -> LinkError {
    LinkError::Malformed(format!("servo {id} answered {reply:?} to {cmd:?}"))
}

/// Do `request` on `bus`.
pub fn serve<P: BusPort>(bus: &mut Lx224Bus<P>, request: ServoRequest) -> Result<ServoAnswer, LinkError> {
    let read = |bus: &mut Lx224Bus<P>, id, cmd| bus.read(id, cmd).map(|r| (cmd, r));
    Ok(match request {
        ServoRequest::Scan => ServoAnswer::Found { servos: scan(bus)? },
        ServoRequest::Read(id) => {
            let position = bus.position(id)?;
            let torque = match read(bus, id, Command::LoadRead)? {
                (_, Reply::Load(on)) => on,
                (cmd, other) => return Err(unexpected(id, cmd, other)),
            };
            ServoAnswer::Position {
                id,
                position,
                angle_deg: f64::from(position) * DEG_PER_TICK,
                torque,
            }
        }
        ServoRequest::Move {
            id,
            position,
            time_ms,
        } => {
            bus.write(id, Command::MoveTimeWrite { position, time_ms })?;
            ServoAnswer::Moving {
                id,
                target: position,
                time_ms,
            }
        }
        ServoRequest::ChangeId { old, new } => ServoAnswer::Renumbered {
            old,
            id: bus.change_id(old, new)?,
        },
        ServoRequest::Offset { id, ticks } => {
            bus.write(id, Command::AngleOffsetAdjust { offset: ticks })?;
            bus.write(id, Command::AngleOffsetWrite)?;
            match read(bus, id, Command::AngleOffsetRead)? {
                (_, Reply::AngleOffset(offset)) => ServoAnswer::Offset { id, offset },
                (cmd, other) => return Err(unexpected(id, cmd, other)),
            }
        }
        ServoRequest::Limits { id, min, max } => {
            bus.write(id, Command::AngleLimitWrite { min, max })?;
            match read(bus, id, Command::AngleLimitRead)? {
                (_, Reply::AngleLimit { min, max }) => ServoAnswer::Limits { id, min, max },
                (cmd, other) => return Err(unexpected(id, cmd, other)),
            }
        }
        ServoRequest::Torque { id, on } => {
            bus.write(id, Command::LoadWrite { torque: on })?;
            ServoAnswer::Torque { id, torque: on }
        }
        ServoRequest::Vin(id) => match read(bus, id, Command::VinRead)? {
            (_, Reply::Vin(vin_mv)) => ServoAnswer::Vin { id, vin_mv },
            (cmd, other) => return Err(unexpected(id, cmd, other)),
        },
        ServoRequest::Temp(id) => match read(bus, id, Command::TempRead)? {
            (_, Reply::Temp(temp_c)) => ServoAnswer::Temp { id, temp_c },
            (cmd, other) => return Err(unexpected(id, cmd, other)),
        },
    })
}

/// Every id on the bus: a short wait per id, but every attempt the configuration allows — on a
/// noisy line one lost reply must not make a servo absent.
fn scan<P: BusPort>(bus: &mut Lx224Bus<P>) -> Result<Vec<FoundServo>, LinkError> {
    let configured = bus.retry;
    bus.retry = RetryPolicy {
        timeout: Duration::from_millis(10),
        attempts: configured.attempts,
    };
    let found = bus.scan(0..=253);
    bus.retry = configured;
    Ok(found?
        .into_iter()
        .map(|(id, position)| FoundServo { id, position })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn answers_print_as_the_bench_reads_them() {
        let found = ServoAnswer::Found {
            servos: vec![
                FoundServo { id: 1, position: 500 },
                FoundServo { id: 3, position: 12 },
            ],
        };
        assert_eq!(found.to_string(), "servo 1 at 500 ticks\nservo 3 at 12 ticks\n");
        let read = ServoAnswer::Position {
            id: 2,
            position: 250,
            angle_deg: 60.0,
            torque: false,
        };
        assert_eq!(read.to_string(), "servo 2: 250 ticks (60.00°), torque off\n");
        let json = serde_json::to_value(&read).unwrap();
        assert_eq!(json["angle_deg"], 60.0);
        assert_eq!(json["torque"], false);
    }
}

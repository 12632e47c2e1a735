//! LX-224 frames: `0x55 0x55 ID LEN CMD P1..Pn CHK`, LEN = n + 3,
//! CHK = ~(ID + LEN + CMD + ΣP) & 0xFF, multi-byte values little-endian.
//!
//! [`Command`] covers every command of the protocol (host → servo), [`Reply`] every answer of a
//! read command (servo → host); both encode and decode, so the same code serves the driver and
//! the emulated bus. [`FrameParser`] finds frames in a byte stream with garbage between them.

use super::frame::{CodecError, Frame};

/// Every host → servo command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Move to `position` (0–1000) in `time_ms` (0–30000), now.
    MoveTimeWrite {
        /// Position (0–1000 ticks, 0.24° each).
        position: u16,
        /// Move time (ms).
        time_ms: u16,
    },
    /// MOVE_TIME_READ: the last move's target and time.
    MoveTimeRead,
    /// Like `MoveTimeWrite` but wait for `MoveStart`.
    MoveTimeWaitWrite {
        /// Position (0–1000 ticks, 0.24° each).
        position: u16,
        /// Move time (ms).
        time_ms: u16,
    },
    /// MOVE_START: start the moves waiting.
    MoveStart,
    /// MOVE_STOP: stop where it is.
    MoveStop,
    /// ID_WRITE: give the servo a new id.
    IdWrite {
        /// The new id (0–253).
        new_id: u8,
    },
    /// ID_READ.
    IdRead,
    /// Adjust the zero offset (−125..=125 ticks); lost at power-off unless written.
    AngleOffsetAdjust {
        /// Offset (ticks).
        offset: i8,
    },
    /// Save the adjusted offset.
    AngleOffsetWrite,
    /// ANGLE_OFFSET_READ.
    AngleOffsetRead,
    /// ANGLE_LIMIT_WRITE.
    AngleLimitWrite {
        /// Lower limit (ticks).
        min: u16,
        /// Upper limit (ticks).
        max: u16,
    },
    /// ANGLE_LIMIT_READ.
    AngleLimitRead,
    /// VIN_LIMIT_WRITE: the input voltage range.
    VinLimitWrite {
        /// Lower limit (mV).
        min_mv: u16,
        /// Upper limit (mV).
        max_mv: u16,
    },
    /// VIN_LIMIT_READ.
    VinLimitRead,
    /// TEMP_MAX_LIMIT_WRITE.
    TempMaxLimitWrite {
        /// Limit (°C).
        celsius: u8,
    },
    /// TEMP_MAX_LIMIT_READ.
    TempMaxLimitRead,
    /// TEMP_READ.
    TempRead,
    /// VIN_READ.
    VinRead,
    /// POS_READ.
    PosRead,
    /// Mode 0 servo, 1 motor at `speed` (−1000..=1000).
    MotorModeWrite {
        /// Motor mode (continuous rotation) rather than servo mode.
        motor: bool,
        /// Motor speed (−1000..=1000).
        speed: i16,
    },
    /// OR_MOTOR_MODE_READ.
    MotorModeRead,
    /// Torque on (`true`) or free (`false`).
    LoadWrite {
        /// Torque on.
        torque: bool,
    },
    /// LOAD_OR_UNLOAD_READ.
    LoadRead,
    /// LED off (`true`) or on.
    LedCtrlWrite {
        /// LED off.
        off: bool,
    },
    /// LED_CTRL_READ.
    LedCtrlRead,
    /// Which faults flash the LED: bits 1 over-temperature, 2 over-voltage, 4 stall.
    LedErrorWrite {
        /// Fault bits: 1 over-temperature, 2 over-voltage, 4 stall.
        alarms: u8,
    },
    /// LED_ERROR_READ.
    LedErrorRead,
}

/// The answer to a read command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// The last move's target and time.
    MoveTime {
        /// Position (0–1000 ticks, 0.24° each).
        position: u16,
        /// Move time (ms).
        time_ms: u16,
    },
    /// The servo's id.
    Id(u8),
    /// Its zero offset (ticks).
    AngleOffset(i8),
    /// Its angle limits.
    AngleLimit {
        /// Lower limit (ticks).
        min: u16,
        /// Upper limit (ticks).
        max: u16,
    },
    /// Its input voltage limits.
    VinLimit {
        /// Lower limit (mV).
        min_mv: u16,
        /// Upper limit (mV).
        max_mv: u16,
    },
    /// Its temperature limit (°C).
    TempMaxLimit(u8),
    /// Its temperature (°C).
    Temp(u8),
    /// Its input voltage (mV).
    Vin(u16),
    /// Signed: a servo pushed past its range reports below 0.
    Position(i16),
    /// Its mode.
    MotorMode {
        /// Motor mode (continuous rotation) rather than servo mode.
        motor: bool,
        /// Motor speed (−1000..=1000).
        speed: i16,
    },
    /// Torque on.
    Load(bool),
    /// Its LED.
    LedCtrl {
        /// LED off.
        off: bool,
    },
    /// Which faults flash its LED.
    LedError(u8),
}

impl Command {
    /// Its command code.
    pub fn code(&self) -> u8 {
        use Command::*;
        match self {
            MoveTimeWrite { .. } => 1,
            MoveTimeRead => 2,
            MoveTimeWaitWrite { .. } => 7,
            MoveStart => 11,
            MoveStop => 12,
            IdWrite { .. } => 13,
            IdRead => 14,
            AngleOffsetAdjust { .. } => 17,
            AngleOffsetWrite => 18,
            AngleOffsetRead => 19,
            AngleLimitWrite { .. } => 20,
            AngleLimitRead => 21,
            VinLimitWrite { .. } => 22,
            VinLimitRead => 23,
            TempMaxLimitWrite { .. } => 24,
            TempMaxLimitRead => 25,
            TempRead => 26,
            VinRead => 27,
            PosRead => 28,
            MotorModeWrite { .. } => 29,
            MotorModeRead => 30,
            LoadWrite { .. } => 31,
            LoadRead => 32,
            LedCtrlWrite { .. } => 33,
            LedCtrlRead => 34,
            LedErrorWrite { .. } => 35,
            LedErrorRead => 36,
        }
    }

    /// Read commands are answered; writes are not.
    pub fn expects_reply(&self) -> bool {
        matches!(
            self.code(),
            2 | 14 | 19 | 21 | 23 | 25 | 26 | 27 | 28 | 30 | 32 | 34 | 36
        )
    }

    /// Check parameter ranges the servo would silently misread.
    pub fn validate(&self) -> Result<(), CodecError> {
        match *self {
            Command::MoveTimeWrite { position, time_ms }
            | Command::MoveTimeWaitWrite { position, time_ms }
                if position > 1000 || time_ms > 30000 =>
            {
                return Err(CodecError::Range(format!(
                    "position {position} (0–1000), time {time_ms} ms (0–30000)"
                )));
            }
            Command::IdWrite { new_id } if new_id > 253 => {
                return Err(CodecError::Range(format!("id {new_id} (0–253)")));
            }
            Command::AngleOffsetAdjust { offset } if !(-125..=125).contains(&offset) => {
                return Err(CodecError::Range(format!("offset {offset} (−125–125)")));
            }
            Command::AngleLimitWrite { min, max } if min >= max || max > 1000 => {
                return Err(CodecError::Range(format!(
                    "angle limits {min}–{max} (0 ≤ min < max ≤ 1000)"
                )));
            }
            Command::VinLimitWrite { min_mv, max_mv }
                if min_mv >= max_mv || min_mv < 4500 || max_mv > 12000 =>
            {
                return Err(CodecError::Range(format!(
                    "voltage limits {min_mv}–{max_mv} mV (4500 ≤ min < max ≤ 12000)"
                )));
            }
            Command::TempMaxLimitWrite { celsius } if !(50..=100).contains(&celsius) => {
                return Err(CodecError::Range(format!(
                    "temperature limit {celsius} °C (50–100)"
                )));
            }
            Command::MotorModeWrite { speed, .. } if !(-1000..=1000).contains(&speed) => {
                return Err(CodecError::Range(format!("motor speed {speed} (−1000–1000)")));
            }
            _ => {}
        }
        Ok(())
    }

    /// The frame for servo `id`.
    pub fn frame(&self, id: u8) -> Frame {
        use Command::*;
        let le = u16::to_le_bytes;
        let (code, p): (u8, Vec<u8>) = match *self {
            MoveTimeWrite { position, time_ms } | MoveTimeWaitWrite { position, time_ms } => {
                (self.code(), [le(position), le(time_ms)].concat())
            }
            IdWrite { new_id } => (13, vec![new_id]),
            AngleOffsetAdjust { offset } => (17, vec![offset as u8]),
            AngleLimitWrite { min, max } => (20, [le(min), le(max)].concat()),
            VinLimitWrite { min_mv, max_mv } => (22, [le(min_mv), le(max_mv)].concat()),
            TempMaxLimitWrite { celsius } => (24, vec![celsius]),
            MotorModeWrite { motor, speed } => (
                29,
                vec![motor as u8, 0, speed.to_le_bytes()[0], speed.to_le_bytes()[1]],
            ),
            LoadWrite { torque } => (31, vec![torque as u8]),
            LedCtrlWrite { off } => (33, vec![off as u8]),
            LedErrorWrite { alarms } => (35, vec![alarms]),
            _ => (self.code(), vec![]),
        };
        Frame::new(id, code, &p)
    }

    /// Decode a host frame (the emulated servo's side).
    pub fn from_frame(f: &Frame) -> Result<Command, CodecError> {
        use Command::*;
        let n = f.params().len();
        let shape = |want: usize| {
            if n == want {
                Ok(())
            } else {
                Err(CodecError::Shape {
                    cmd: f.cmd,
                    params: n,
                    what: "command",
                })
            }
        };
        let p = f.params();
        Ok(match f.cmd {
            1 | 7 => {
                shape(4)?;
                let (position, time_ms) = (f.u16_at(0), f.u16_at(2));
                if f.cmd == 1 {
                    MoveTimeWrite { position, time_ms }
                } else {
                    MoveTimeWaitWrite { position, time_ms }
                }
            }
            13 => {
                shape(1)?;
                IdWrite { new_id: p[0] }
            }
            17 => {
                shape(1)?;
                AngleOffsetAdjust { offset: p[0] as i8 }
            }
            20 => {
                shape(4)?;
                AngleLimitWrite {
                    min: f.u16_at(0),
                    max: f.u16_at(2),
                }
            }
            22 => {
                shape(4)?;
                VinLimitWrite {
                    min_mv: f.u16_at(0),
                    max_mv: f.u16_at(2),
                }
            }
            24 => {
                shape(1)?;
                TempMaxLimitWrite { celsius: p[0] }
            }
            29 => {
                shape(4)?;
                MotorModeWrite {
                    motor: p[0] != 0,
                    speed: i16::from_le_bytes([p[2], p[3]]),
                }
            }
            31 => {
                shape(1)?;
                LoadWrite { torque: p[0] != 0 }
            }
            33 => {
                shape(1)?;
                LedCtrlWrite { off: p[0] != 0 }
            }
            35 => {
                shape(1)?;
                LedErrorWrite { alarms: p[0] }
            }
            code => {
                shape(0)?;
                match code {
                    2 => MoveTimeRead,
                    11 => MoveStart,
                    12 => MoveStop,
                    14 => IdRead,
                    18 => AngleOffsetWrite,
                    19 => AngleOffsetRead,
                    21 => AngleLimitRead,
                    23 => VinLimitRead,
                    25 => TempMaxLimitRead,
                    26 => TempRead,
                    27 => VinRead,
                    28 => PosRead,
                    30 => MotorModeRead,
                    32 => LoadRead,
                    34 => LedCtrlRead,
                    36 => LedErrorRead,
                    other => return Err(CodecError::UnknownCommand(other)),
                }
            }
        })
    }
}

impl Reply {
    /// The read command this answers.
    pub fn code(&self) -> u8 {
        use Reply::*;
        match self {
            MoveTime { .. } => 2,
            Id(_) => 14,
            AngleOffset(_) => 19,
            AngleLimit { .. } => 21,
            VinLimit { .. } => 23,
            TempMaxLimit(_) => 25,
            Temp(_) => 26,
            Vin(_) => 27,
            Position(_) => 28,
            MotorMode { .. } => 30,
            Load(_) => 32,
            LedCtrl { .. } => 34,
            LedError(_) => 36,
        }
    }

    /// The frame that sends it to servo `id`.
    pub fn frame(&self, id: u8) -> Frame {
        use Reply::*;
        let le = u16::to_le_bytes;
        let p: Vec<u8> = match *self {
            MoveTime { position, time_ms } => [le(position), le(time_ms)].concat(),
            Id(v) | TempMaxLimit(v) | Temp(v) | LedError(v) => vec![v],
            AngleOffset(v) => vec![v as u8],
            AngleLimit { min, max } => [le(min), le(max)].concat(),
            VinLimit { min_mv, max_mv } => [le(min_mv), le(max_mv)].concat(),
            Vin(v) => le(v).to_vec(),
            Position(v) => v.to_le_bytes().to_vec(),
            MotorMode { motor, speed } => {
                vec![motor as u8, 0, speed.to_le_bytes()[0], speed.to_le_bytes()[1]]
            }
            Load(v) => vec![v as u8],
            LedCtrl { off } => vec![off as u8],
        };
        Frame::new(id, self.code(), &p)
    }

    /// Decode a servo's answer.
    pub fn from_frame(f: &Frame) -> Result<Reply, CodecError> {
        use Reply::*;
        let p = f.params();
        let want = match f.cmd {
            2 | 21 | 23 | 30 => 4,
            27 | 28 => 2,
            14 | 19 | 25 | 26 | 32 | 34 | 36 => 1,
            other => return Err(CodecError::UnknownCommand(other)),
        };
        if p.len() != want {
            return Err(CodecError::Shape {
                cmd: f.cmd,
                params: p.len(),
                what: "reply",
            });
        }
        Ok(match f.cmd {
            2 => MoveTime {
                position: f.u16_at(0),
                time_ms: f.u16_at(2),
            },
            14 => Id(p[0]),
            19 => AngleOffset(p[0] as i8),
            21 => AngleLimit {
                min: f.u16_at(0),
                max: f.u16_at(2),
            },
            23 => VinLimit {
                min_mv: f.u16_at(0),
                max_mv: f.u16_at(2),
            },
            25 => TempMaxLimit(p[0]),
            26 => Temp(p[0]),
            27 => Vin(f.u16_at(0)),
            28 => Position(i16::from_le_bytes([p[0], p[1]])),
            30 => MotorMode {
                motor: p[0] != 0,
                speed: i16::from_le_bytes([p[2], p[3]]),
            },
            32 => Load(p[0] != 0),
            34 => LedCtrl { off: p[0] != 0 },
            _ => LedError(p[0]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lx224::frame::{FrameParser, checksum};
    use proptest::prelude::*;

    #[test]
    fn documented_examples() {
        assert_eq!(
            Command::PosRead.frame(1).to_bytes(),
            [0x55, 0x55, 0x01, 0x03, 0x1C, 0xDF]
        );
        assert_eq!(
            Command::MoveTimeWrite {
                position: 500,
                time_ms: 1000
            }
            .frame(1)
            .to_bytes(),
            [0x55, 0x55, 0x01, 0x07, 0x01, 0xF4, 0x01, 0xE8, 0x03, 0x16]
        );
    }

    #[test]
    fn torque_and_offset_use_the_right_codes() {
        // Public libraries got these wrong (13 and 18).
        assert_eq!(Command::LoadWrite { torque: true }.code(), 31);
        assert_eq!(Command::AngleOffsetAdjust { offset: 5 }.code(), 17);
    }

    fn all_commands() -> Vec<Command> {
        use Command::*;
        vec![
            MoveTimeWrite {
                position: 1000,
                time_ms: 30000,
            },
            MoveTimeRead,
            MoveTimeWaitWrite {
                position: 3,
                time_ms: 15,
            },
            MoveStart,
            MoveStop,
            IdWrite { new_id: 7 },
            IdRead,
            AngleOffsetAdjust { offset: -125 },
            AngleOffsetWrite,
            AngleOffsetRead,
            AngleLimitWrite { min: 10, max: 990 },
            AngleLimitRead,
            VinLimitWrite {
                min_mv: 6000,
                max_mv: 8400,
            },
            VinLimitRead,
            TempMaxLimitWrite { celsius: 85 },
            TempMaxLimitRead,
            TempRead,
            VinRead,
            PosRead,
            MotorModeWrite {
                motor: true,
                speed: -700,
            },
            MotorModeRead,
            LoadWrite { torque: false },
            LoadRead,
            LedCtrlWrite { off: true },
            LedCtrlRead,
            LedErrorWrite { alarms: 7 },
            LedErrorRead,
        ]
    }

    #[test]
    fn every_command_round_trips() {
        let cmds = all_commands();
        assert_eq!(cmds.len(), 27);
        for c in cmds {
            c.validate().unwrap();
            let bytes = c.frame(42).to_bytes();
            let mut p = FrameParser::new();
            p.push(&bytes);
            let f = p.next_frame().unwrap().unwrap();
            assert_eq!(Command::from_frame(&f).unwrap(), c);
            assert_eq!(f.id, 42);
        }
    }

    #[test]
    fn every_reply_round_trips() {
        use Reply::*;
        for r in [
            MoveTime {
                position: 12,
                time_ms: 345,
            },
            Id(3),
            AngleOffset(-20),
            AngleLimit { min: 0, max: 1000 },
            VinLimit {
                min_mv: 4500,
                max_mv: 12000,
            },
            TempMaxLimit(85),
            Temp(41),
            Vin(7400),
            Position(-12),
            MotorMode {
                motor: false,
                speed: 0,
            },
            Load(true),
            LedCtrl { off: false },
            LedError(4),
        ] {
            let mut p = FrameParser::new();
            p.push(&r.frame(2).to_bytes());
            assert_eq!(Reply::from_frame(&p.next_frame().unwrap().unwrap()).unwrap(), r);
        }
    }

    #[test]
    fn out_of_range_parameters_are_refused() {
        assert!(
            Command::MoveTimeWrite {
                position: 1001,
                time_ms: 0
            }
            .validate()
            .is_err()
        );
        assert!(Command::AngleOffsetAdjust { offset: -126 }.validate().is_err());
        assert!(
            Command::AngleLimitWrite { min: 500, max: 400 }
                .validate()
                .is_err()
        );
        assert!(Command::IdWrite { new_id: 254 }.validate().is_err());
    }

    #[test]
    fn parser_resynchronises_on_garbage_and_bad_checksums() {
        let good = Command::PosRead.frame(1).to_bytes();
        let mut bad = Reply::Position(300).frame(2).to_bytes();
        *bad.last_mut().unwrap() ^= 0xFF;
        let mut stream = vec![0x00, 0x55, 0x13, 0xAA];
        stream.extend(&bad);
        stream.extend([0x55, 0x55, 0x09, 0x20]); // bad length
        stream.extend(&good);
        let mut p = FrameParser::new();
        p.push(&stream);
        let mut frames = vec![];
        let mut errors = vec![];
        while let Some(r) = p.next_frame() {
            match r {
                Ok(f) => frames.push(f),
                Err(e) => errors.push(e),
            }
        }
        assert_eq!(frames, vec![Command::PosRead.frame(1)]);
        assert!(
            errors
                .iter()
                .any(|e| matches!(e, CodecError::Checksum { id: 2, .. }))
        );
        assert!(
            errors
                .iter()
                .any(|e| matches!(e, CodecError::Length { len: 0x20 }))
        );
    }

    #[test]
    fn frames_split_across_reads() {
        let bytes = Reply::Vin(7400).frame(3).to_bytes();
        let mut p = FrameParser::new();
        for b in &bytes[..bytes.len() - 1] {
            p.push(&[*b]);
            assert!(p.next_frame().is_none());
        }
        p.push(&bytes[bytes.len() - 1..]);
        assert_eq!(
            Reply::from_frame(&p.next_frame().unwrap().unwrap()).unwrap(),
            Reply::Vin(7400)
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(5000))]

        /// Fuzz: any bytes, in any chunks, never panic, and every frame returned checks out.
        #[test]
        fn parser_never_panics(data in prop::collection::vec(any::<u8>(), 0..300), cut in 1usize..20) {
            let mut p = FrameParser::new();
            for chunk in data.chunks(cut) {
                p.push(chunk);
                while let Some(r) = p.next_frame() {
                    if let Ok(f) = r {
                        let bytes = f.to_bytes();
                        prop_assert_eq!(checksum(&bytes[2..bytes.len() - 1]), bytes[bytes.len() - 1]);
                        let _ = Command::from_frame(&f);
                        let _ = Reply::from_frame(&f);
                    }
                }
            }
        }

        /// A good frame embedded in garbage is found.
        #[test]
        fn frame_in_garbage_is_found(pre in prop::collection::vec(any::<u8>(), 0..40), id in 0u8..=253, pos in any::<i16>()) {
            let frame = Reply::Position(pos).frame(id);
            let mut p = FrameParser::new();
            p.push(&pre);
            p.push(&frame.to_bytes());
            let mut found = false;
            while let Some(r) = p.next_frame() {
                if r == Ok(frame) { found = true; }
            }
            prop_assert!(found);
        }
    }
}

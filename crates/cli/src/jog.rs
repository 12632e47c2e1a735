//! `arm jog` and the jogging of `calibrate board-to-robot`: keys move the tool in millimetre
//! steps along the robot's axes or one joint in degree steps, every move checked against the
//! reach and the joint limits (a refused step is said and skipped, the arm stays). In a
//! terminal a key acts at once (no Enter); from a pipe the same keys are read as a script.

use std::io::{IsTerminal, Read};

use hephaestus_arm::{Arm, ArmError};
use hephaestus_bench::Jog;
use hephaestus_link::ArmLink;

use crate::output::{Failure, note};

/// The keys, as the help line says them.
pub const KEYS: &str =
    "keys: d/a x±, w/s y±, r/f z± (mm); u/j, i/k, o/l joints 1–3 ± (°); ]/[ steps ×2/÷2; p where; q quit";

/// The keys that step the tool: key, robot axis, direction.
const TOOL_KEYS: [(u8, usize, f64); 6] = [
    (b'd', 0, 1.0),
    (b'a', 0, -1.0),
    (b'w', 1, 1.0),
    (b's', 1, -1.0),
    (b'r', 2, 1.0),
    (b'f', 2, -1.0),
];

/// The keys that step a joint: key, joint, direction.
const JOINT_KEYS: [(u8, usize, f64); 6] = [
    (b'u', 0, 1.0),
    (b'j', 0, -1.0),
    (b'i', 1, 1.0),
    (b'k', 1, -1.0),
    (b'o', 2, 1.0),
    (b'l', 2, -1.0),
];

/// The jog step `key` asks for, if it is a step key.
fn step_of(key: u8, steps: &Steps) -> Option<Jog> {
    if let Some(&(_, axis, sign)) = TOOL_KEYS.iter().find(|k| k.0 == key) {
        return Some(Jog::Tool {
            axis,
            step_mm: sign * steps.mm,
        });
    }
    JOINT_KEYS
        .iter()
        .find(|k| k.0 == key)
        .map(|&(_, joint, sign)| Jog::Joint {
            joint,
            step_rad: sign * crate::units::radians(steps.deg),
        })
}

/// Step sizes, changed with `]` and `[`.
#[derive(Debug, Clone, Copy)]
pub struct Steps {
    /// Tool step (mm).
    pub mm: f64,
    /// Joint step (degrees).
    pub deg: f64,
}

/// Why a jog ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JogEnd {
    /// `q`, or the end of the input.
    Quit,
    /// Enter, when it ends a jog (to record a position).
    Enter,
}

/// What jogging did.
#[derive(Debug, Default, Clone, Copy)]
pub struct JogCount {
    /// Steps taken.
    pub moves: usize,
    /// Steps refused (out of reach or limits).
    pub refused: usize,
}

/// The terminal in a mode where each key arrives at once, unechoed; put back when dropped.
/// Ctrl-C still signals (the stop flag ends the jog).
pub struct KeyMode {
    #[cfg(unix)]
    saved: Option<nix::sys::termios::Termios>,
}

impl KeyMode {
    /// Key at a time when stdin is a terminal; nothing changes for a pipe.
    pub fn enter() -> KeyMode {
        #[cfg(unix)]
        {
            use nix::sys::termios::{LocalFlags, SetArg, SpecialCharacterIndices, tcgetattr, tcsetattr};
            let stdin = std::io::stdin();
            if !stdin.is_terminal() {
                return KeyMode { saved: None };
            }
            let Ok(saved) = tcgetattr(&stdin) else {
                return KeyMode { saved: None };
            };
            let mut keys = saved.clone();
            keys.local_flags.remove(LocalFlags::ICANON | LocalFlags::ECHO);
            // A read returns each key as it comes, and waits for one.
            keys.control_chars[SpecialCharacterIndices::VMIN as usize] = 1;
            keys.control_chars[SpecialCharacterIndices::VTIME as usize] = 0;
            let _ = tcsetattr(&stdin, SetArg::TCSANOW, &keys);
            KeyMode { saved: Some(saved) }
        }
        #[cfg(not(unix))]
        KeyMode {}
    }
}

impl Drop for KeyMode {
    fn drop(&mut self) {
        #[cfg(unix)]
        if let Some(saved) = &self.saved {
            let _ = nix::sys::termios::tcsetattr(std::io::stdin(), nix::sys::termios::SetArg::TCSANOW, saved);
        }
    }
}

/// The next byte of stdin; `None` at its end.
pub fn next_key(input: &mut impl Read) -> Option<u8> {
    let mut byte = [0u8; 1];
    match input.read(&mut byte) {
        Ok(1) => Some(byte[0]),
        _ => None,
    }
}

/// Where the tool and joints are, as one line.
pub fn where_line<L: ArmLink>(arm: &mut Arm<L>) -> Result<String, ArmError> {
    let q = arm.measured_jp()?;
    let p = arm.model().forward(&q);
    let d = crate::units::deg(q);
    Ok(format!(
        "tool at ({:.1}, {:.1}, {:.1}) mm, q = ({:.2}°, {:.2}°, {:.2}°)",
        p.x, p.y, p.z, d[0], d[1], d[2]
    ))
}

/// Jog from `input` until `q` or its end (or, with `enter_ends`, Enter). A link fault or a
/// stop signal ends it with that failure; a refused step does not.
pub fn jog<L: ArmLink>(
    arm: &mut Arm<L>,
    input: &mut impl Read,
    steps: &mut Steps,
    enter_ends: bool,
    count: &mut JogCount,
) -> Result<JogEnd, Failure> {
    let fail = crate::bench::arm_failure;
    while let Some(key) = next_key(input) {
        // Ctrl-C while waiting for a key (the arm is still) is seen with the next key.
        arm.check_interrupt().map_err(fail)?;
        let step = step_of(key, steps);
        let moved = match step {
            Some(step) => Some(hephaestus_bench::jog(arm, step).map(|_| ())),
            None => {
                match key {
                    b']' | b'[' => {
                        let k = if key == b']' { 2.0 } else { 0.5 };
                        steps.mm = (steps.mm * k).clamp(0.1, 50.0);
                        steps.deg = (steps.deg * k).clamp(0.1, 30.0);
                        note(&format!("steps {:.2} mm, {:.2}°", steps.mm, steps.deg));
                    }
                    b'p' => note(&where_line(arm).map_err(fail)?),
                    b'q' => return Ok(JogEnd::Quit),
                    b'\n' | b'\r' if enter_ends => return Ok(JogEnd::Enter),
                    b' ' | b'\t' | b'\n' | b'\r' => {}
                    _ => note(KEYS),
                }
                None
            }
        };
        match moved {
            Some(Ok(())) => {
                count.moves += 1;
                note(&where_line(arm).map_err(fail)?);
            }
            Some(Err(e)) if e.is_refusal() => {
                count.refused += 1;
                note(&format!("refused, the arm stays: {e}"));
            }
            Some(Err(e)) => return Err(fail(e)),
            None => {}
        }
    }
    Ok(JogEnd::Quit)
}

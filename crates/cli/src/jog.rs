//! `arm jog` and the jogging of `calibrate board-to-robot`: the bench's keys
//! (`hephaestus_bench::Jogger`) read from the terminal, where a key acts at once (no Enter),
//! or from a pipe, as a script.

use std::io::{IsTerminal, Read};

use hephaestus_arm::{Arm, ArmError};
use hephaestus_bench::{Jogger, KEYS, Pressed};
use hephaestus_link::ArmLink;

use crate::output::{Failure, note};

/// Why a jog ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JogEnd {
    /// `q`, or the end of the input.
    Quit,
    /// Enter, when it ends a jog (to record a position).
    Enter,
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
    keys: &mut Jogger,
    enter_ends: bool,
) -> Result<JogEnd, Failure> {
    let fail = crate::bench::arm_failure;
    while let Some(key) = next_key(input) {
        // Ctrl-C while waiting for a key (the arm is still) is seen with the next key.
        arm.check_interrupt().map_err(fail)?;
        match keys.press(arm, key).map_err(fail)? {
            Pressed::Moved | Pressed::Where => note(&where_line(arm).map_err(fail)?),
            Pressed::Refused(e) => note(&format!("refused, the arm stays: {e}")),
            Pressed::Steps(mm, deg) => note(&format!("steps {mm:.2} mm, {deg:.2}°")),
            Pressed::Quit => return Ok(JogEnd::Quit),
            Pressed::Enter if enter_ends => return Ok(JogEnd::Enter),
            Pressed::Help => note(KEYS),
            _ => {}
        }
    }
    Ok(JogEnd::Quit)
}

/// Each Enter on stdin, until `q` then Enter or its end: read on a thread of its own, so that
/// Ctrl-C is heard while no key comes (the thread ends with the process).
pub fn enter_cues() -> std::sync::mpsc::Receiver<()> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::stdin().lines() {
            match line {
                Ok(l) if l.trim() != "q" && tx.send(()).is_ok() => {}
                _ => break,
            }
        }
    });
    rx
}

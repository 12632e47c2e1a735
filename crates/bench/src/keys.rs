//! Jogging by keys: each key a step of the tool along a robot axis or of one joint, or a change
//! of step size; every step checked against the reach and the joint limits, a refused one said
//! and skipped (the arm stays). The same keys in a terminal, a pipe or a page.

use hephaestus_arm::{Arm, ArmError};
use hephaestus_kinematics::units::radians;
use hephaestus_link::ArmLink;

use crate::arm::{Jog, jog};

/// The keys, as a help line says them.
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

/// Step sizes bounds: the tool's (mm) and a joint's (°).
pub const STEP_MM: std::ops::RangeInclusive<f64> = 0.1..=50.0;
/// A joint step's bounds (°).
pub const STEP_DEG: std::ops::RangeInclusive<f64> = 0.1..=30.0;

/// What a key did.
#[derive(Debug)]
pub enum Pressed {
    /// The arm took the step.
    Moved,
    /// The step was refused (reach, limits): the arm stays.
    Refused(ArmError),
    /// The step sizes changed to these (mm, °).
    Steps(f64, f64),
    /// `p`: say where the arm is.
    Where,
    /// `q`: done.
    Quit,
    /// Enter.
    Enter,
    /// White space: nothing.
    Nothing,
    /// A key that means nothing: say the keys.
    Help,
}

/// The keys' state: step sizes, and the steps taken and refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jogger {
    /// Tool step (mm).
    pub step_mm: f64,
    /// Joint step (°).
    pub step_deg: f64,
    /// Steps taken.
    pub moves: usize,
    /// Steps refused.
    pub refused: usize,
}

impl Jogger {
    /// Steps of `step_mm` and `step_deg`, each clamped to its bounds.
    pub fn new(step_mm: f64, step_deg: f64) -> Jogger {
        Jogger {
            step_mm: step_mm.clamp(*STEP_MM.start(), *STEP_MM.end()),
            step_deg: step_deg.clamp(*STEP_DEG.start(), *STEP_DEG.end()),
            moves: 0,
            refused: 0,
        }
    }

    /// The step `key` asks for, if it is a step key.
    fn step_of(&self, key: u8) -> Option<Jog> {
        if let Some(&(_, axis, sign)) = TOOL_KEYS.iter().find(|k| k.0 == key) {
            return Some(Jog::Tool {
                axis,
                step_mm: sign * self.step_mm,
            });
        }
        JOINT_KEYS
            .iter()
            .find(|k| k.0 == key)
            .map(|&(_, joint, sign)| Jog::Joint {
                joint,
                step_rad: sign * radians(self.step_deg),
            })
    }

    /// Do what `key` asks of `arm`. A link fault or a stop is an error; a refused step is not.
    pub fn press<L: ArmLink>(&mut self, arm: &mut Arm<L>, key: u8) -> Result<Pressed, ArmError> {
        if let Some(step) = self.step_of(key) {
            return match jog(arm, step) {
                Ok(_) => {
                    self.moves += 1;
                    Ok(Pressed::Moved)
                }
                Err(e) if e.is_refusal() => {
                    self.refused += 1;
                    Ok(Pressed::Refused(e))
                }
                Err(e) => Err(e),
            };
        }
        Ok(match key {
            b']' | b'[' => {
                let k = if key == b']' { 2.0 } else { 0.5 };
                *self = Jogger {
                    moves: self.moves,
                    refused: self.refused,
                    ..Jogger::new(self.step_mm * k, self.step_deg * k)
                };
                Pressed::Steps(self.step_mm, self.step_deg)
            }
            b'p' => Pressed::Where,
            b'q' => Pressed::Quit,
            b'\n' | b'\r' => Pressed::Enter,
            b' ' | b'\t' => Pressed::Nothing,
            _ => Pressed::Help,
        })
    }
}

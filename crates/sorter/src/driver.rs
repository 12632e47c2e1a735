//! Runs the state machine: executes each state's entry actions with the arm and the camera,
//! and feeds back what happened. Every transition is logged with its reason.

use std::time::Duration;

use hephaestus_arm::{Arm, ArmError};
use hephaestus_link::ArmLink;
use image::RgbImage;
use nalgebra::Vector3;

use crate::config::SorterConfig;
use crate::machine::{Action, Event, Outcome, State, transition};
use crate::perception::{Located, Perception};

/// Where frames come from: a webcam, or the simulator's camera.
pub trait FrameSource {
    fn frame(&mut self) -> Result<RgbImage, String>;
}

/// One logged transition.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Arm time (s).
    pub t: f64,
    pub from: &'static str,
    pub to: &'static str,
    pub why: String,
}

/// What a sort did.
#[derive(Debug, Clone, PartialEq)]
pub struct SortLog {
    pub outcomes: Vec<(f64, Outcome)>,
    pub transitions: Vec<Transition>,
    pub final_state: State,
    /// Frames taken.
    pub looks: usize,
}

/// A state that runs longer than this (arm time) is a fault.
const STATE_LIMIT: Duration = Duration::from_secs(60);

fn is_refusal(e: &ArmError) -> bool {
    matches!(
        e,
        ArmError::Ik(_) | ArmError::OutsideLimits { .. } | ArmError::Motion(_)
    )
}

/// Sort until no ball is left, or a fault stops the arm.
pub fn run<L: ArmLink, F: FrameSource>(
    arm: &mut Arm<L>,
    eyes: &mut F,
    perception: &Perception,
    cfg: &SorterConfig,
) -> SortLog {
    let look_q = hephaestus_kinematics::JointVector::from(cfg.look_deg.map(f64::to_radians));
    let clock = arm.clock().clone();
    let start = clock.now();
    let mut state = State::Search { empty_looks: 0 };
    let mut step = transition(&state, &Event::Start, cfg, &[]);
    let mut log = SortLog {
        outcomes: Vec::new(),
        transitions: Vec::new(),
        final_state: state.clone(),
        looks: 0,
    };
    let mut skipped: Vec<Vector3<f64>> = Vec::new();
    loop {
        let t = (clock.now() - start).as_secs_f64();
        tracing::info!(from = state.name(), to = step.state.name(), t, "{}", step.why);
        log.transitions.push(Transition {
            t,
            from: state.name(),
            to: step.state.name(),
            why: step.why.clone(),
        });
        if let Some(o) = step.outcome.take() {
            if let Outcome::Skipped { target, .. } = &o {
                skipped.push(target.position);
            }
            log.outcomes.push((t, o));
        }
        state = step.state.clone();
        if state.is_final() {
            break;
        }
        let entered = clock.now();
        let mut seen: Option<Vec<Located>> = None;
        let mut event = Event::Done;
        for action in &step.actions {
            let result: Result<(), ArmError> = match action {
                Action::MoveToLook => arm.move_jp(&look_q).map(|_| ()),
                Action::MoveTo(x) => arm.move_cp(x).map(|_| ()),
                Action::OpenGripper => arm.open_gripper(),
                Action::CloseGripper => arm.close_gripper(),
                Action::Wait(s) => {
                    clock.sleep_until(clock.now() + Duration::from_secs_f64(*s));
                    Ok(())
                }
                Action::Look => {
                    log.looks += 1;
                    match eyes.frame() {
                        Ok(f) => {
                            seen = Some(perception.locate(&f));
                            Ok(())
                        }
                        Err(e) => {
                            event = Event::Fault(format!("camera: {e}"));
                            break;
                        }
                    }
                }
            };
            if let Err(e) = result {
                event = if is_refusal(&e) {
                    Event::Refused(e.to_string())
                } else {
                    Event::Fault(e.to_string())
                };
                break;
            }
        }
        if matches!(event, Event::Done) {
            if let Some(s) = seen {
                event = Event::Seen(s);
            }
            if clock.now() - entered > STATE_LIMIT
                || clock.now() - start > Duration::from_secs_f64(cfg.timeout_s)
            {
                event = Event::Timeout;
            }
        }
        step = transition(&state, &event, cfg, &skipped);
    }
    log.final_state = state;
    log
}

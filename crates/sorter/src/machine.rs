//! The sorting state machine of the paper's section II.H, as a pure transition function:
//! (state, event) → (next state, its entry actions, an outcome to record, the reason).
//! The driver runs the actions and feeds back what happened; nothing here touches hardware.

use hephaestus_vision::BallColor;
use nalgebra::Vector3;

use crate::config::{Sequence, SorterConfig};
use crate::perception::Located;

/// The ball being worked on.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Its colour.
    pub color: BallColor,
    /// Where it was last seen (robot frame, mm).
    pub position: Vector3<f64>,
    /// Where it was first seen: its identity in the report.
    pub first_seen: Vector3<f64>,
    /// Grasps tried so far.
    pub attempts: u32,
}

/// Where the sort is.
#[derive(Debug, Clone, PartialEq)]
pub enum State {
    /// Look for balls (the arm folded out of view).
    Search {
        /// Looks in a row that saw nothing.
        empty_looks: u32,
    },
    /// Wait, look again: the same ball must still be there.
    Confirm {
        /// The ball.
        target: Target,
        /// Waited for it so far (s): the direct sequence looks again while consecutive looks
        /// disagree, up to `confirm_s` in all.
        waited_s: f64,
    },
    /// Above the ball, gripper open.
    Approach {
        /// The ball.
        target: Target,
    },
    /// Down around it.
    Descend {
        /// The ball.
        target: Target,
    },
    /// Gripper closing on it.
    Grasp {
        /// The ball.
        target: Target,
    },
    /// Up with it.
    Lift {
        /// The ball.
        target: Target,
    },
    /// Out of view again: is the ball still on the board? (In the direct sequence, after the
    /// drop.)
    Verify {
        /// The ball.
        target: Target,
    },
    /// Carrying it home first.
    CarryHome {
        /// The ball.
        target: Target,
    },
    /// Over its bin.
    ToBin {
        /// The ball.
        target: Target,
    },
    /// Letting go.
    Release {
        /// The ball.
        target: Target,
    },
    /// Back home, then search again.
    ReturnHome,
    /// No ball left.
    Done,
    /// A fault stopped the sort.
    Stopped {
        /// Why.
        reason: String,
    },
}

impl State {
    /// Its name in logs and reports (`search`, `approach`, …).
    pub fn name(&self) -> &'static str {
        match self {
            State::Search { .. } => "search",
            State::Confirm { .. } => "confirm",
            State::Approach { .. } => "approach",
            State::Descend { .. } => "descend",
            State::Grasp { .. } => "grasp",
            State::Lift { .. } => "lift",
            State::Verify { .. } => "verify",
            State::CarryHome { .. } => "carry-home",
            State::ToBin { .. } => "to-bin",
            State::Release { .. } => "release",
            State::ReturnHome => "return-home",
            State::Done => "done",
            State::Stopped { .. } => "stopped",
        }
    }

    /// Done or stopped.
    pub fn is_final(&self) -> bool {
        matches!(self, State::Done | State::Stopped { .. })
    }

    /// The ball it is about, if any.
    pub fn target(&self) -> Option<&Target> {
        match self {
            State::Confirm { target, .. }
            | State::Approach { target }
            | State::Descend { target }
            | State::Grasp { target }
            | State::Lift { target }
            | State::CarryHome { target }
            | State::ToBin { target }
            | State::Release { target }
            | State::Verify { target } => Some(target),
            State::Search { .. } | State::ReturnHome | State::Done | State::Stopped { .. } => None,
        }
    }
}

/// One move of the tool through points, stopping only at the last where it is safe to flow
/// (the driver's [`move_through`](crate::move_through) decides).
#[derive(Debug, Clone, PartialEq)]
pub struct Passage {
    /// Where the tool goes, in order (robot frame, mm); the first is above `ball`.
    pub points: Vec<Vector3<f64>>,
    /// The ball picked up (the last point) or carried away (where the tool is when the passage
    /// begins), robot frame, mm: between it and the point above it, while the tool is lower
    /// than that point, it keeps within [`CORRIDOR_MM`](crate::CORRIDOR_MM) of the vertical
    /// through the ball.
    pub ball: Vector3<f64>,
    /// Past the first point, keep the tool above [`SAFE_HEIGHT_MM`](crate::SAFE_HEIGHT_MM) (by
    /// way of home if the path would pass lower).
    pub clear: bool,
}

/// What the driver is asked to do on entering a state, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Fold the arm out of the camera's view.
    MoveToLook,
    /// Fold the arm out of the camera's view, unless where it is it hides neither this ball
    /// (robot frame, mm) nor any ball the last look saw.
    ClearView(Vector3<f64>),
    /// Move the tool to this point (robot frame, mm).
    MoveTo(Vector3<f64>),
    /// Move the tool along a passage: through its points without stopping where that is safe.
    MoveThrough(Passage),
    /// Open the gripper.
    OpenGripper,
    /// Close the gripper.
    CloseGripper,
    /// Wait this long (s).
    Wait(f64),
    /// Take a frame and locate the balls in it.
    Look,
}

/// What happened when the actions ran.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The sort begins.
    Start,
    /// The actions ran; the last was a look that saw these.
    Seen(Vec<Located>),
    /// The actions ran (no look among them).
    ActionsDone,
    /// A move was refused (unreachable, outside the joint limits): the arm is fine.
    Refused(String),
    /// The link or the arm failed: stop.
    Fault(String),
    /// The state took longer than its bound.
    Timeout,
}

/// A ball's fate, recorded by the transition that decides it.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Dropped in its bin.
    Sorted {
        /// The ball.
        target: Target,
        /// The bin it went into.
        bin: BallColor,
    },
    /// Given up on.
    Skipped {
        /// The ball.
        target: Target,
        /// Why.
        reason: String,
        /// Refused by the kinematics (out of reach, joint limits), not a failure of the sort.
        out_of_reach: bool,
    },
}

/// One transition.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The state to enter.
    pub state: State,
    /// What to do on entering it.
    pub actions: Vec<Action>,
    /// A ball's fate, when this step decides one.
    pub outcome: Option<Outcome>,
    /// Why, for the log.
    pub why: String,
}

/// The entry actions of `state`.
pub fn entry(state: &State, cfg: &SorterConfig) -> Vec<Action> {
    let up = |t: &Target| t.position + Vector3::new(0.0, 0.0, cfg.approach_mm);
    let home = Vector3::from(cfg.home_mm);
    match state {
        State::Search { .. } => vec![Action::MoveToLook, Action::Look],
        State::Verify { target } => match cfg.sequence {
            Sequence::Paper => vec![Action::MoveToLook, Action::Look],
            // After the drop: from over the bin the board is often in plain view.
            Sequence::Direct => vec![Action::ClearView(target.position), Action::Look],
        },
        State::Confirm { .. } => match cfg.sequence {
            Sequence::Paper => vec![Action::Wait(cfg.confirm_s), Action::Look],
            // Two frames a moment apart agreeing is the confirmation.
            Sequence::Direct => vec![Action::Wait(direct_confirm_step(cfg)), Action::Look],
        },
        State::Approach { target } => match cfg.sequence {
            Sequence::Paper => vec![Action::OpenGripper, Action::MoveTo(up(target))],
            // Down past the point above the ball without stopping there.
            Sequence::Direct => vec![
                Action::OpenGripper,
                Action::MoveThrough(Passage {
                    points: vec![up(target), target.position],
                    ball: target.position,
                    clear: false,
                }),
            ],
        },
        State::Descend { target } => vec![Action::MoveTo(target.position)],
        State::Grasp { .. } => vec![Action::CloseGripper, Action::Wait(cfg.gripper_s)],
        State::Lift { target } => vec![Action::MoveTo(up(target))],
        State::CarryHome { .. } | State::ReturnHome => vec![Action::MoveTo(home)],
        State::ToBin { target } => match (cfg.bin(&target.color), cfg.sequence) {
            (Some(b), Sequence::Paper) => vec![Action::MoveTo(Vector3::from(b.drop_mm))],
            // Up from the ball and over to the bin in one move.
            (Some(b), Sequence::Direct) => vec![Action::MoveThrough(Passage {
                points: vec![up(target), Vector3::from(b.drop_mm)],
                ball: target.position,
                clear: true,
            })],
            (None, _) => vec![],
        },
        State::Release { .. } => vec![Action::OpenGripper, Action::Wait(cfg.gripper_s)],
        State::Done | State::Stopped { .. } => vec![],
    }
}

/// How near a bin's drop point a ball seen counts as in that bin, never to be picked (mm): the
/// simulator's bins are 44 mm across and no ball on the table stands closer than 34 mm to a
/// bin's centre; what is seen nearer is a ball already sorted, or a piece of the bin itself.
pub const BIN_KEEP_OUT_MM: f64 = 30.0;

fn in_a_bin(cfg: &SorterConfig, p: &Vector3<f64>) -> bool {
    cfg.bins
        .iter()
        .any(|b| near(&Vector3::from(b.drop_mm), p, BIN_KEEP_OUT_MM))
}

/// The wait between consecutive looks of a direct confirmation (s).
pub const DIRECT_CONFIRM_S: f64 = 0.2;

/// The wait before each look of a direct confirmation: never more than the whole bound.
fn direct_confirm_step(cfg: &SorterConfig) -> f64 {
    cfg.confirm_s.min(DIRECT_CONFIRM_S)
}

fn near(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
    (a.xy() - b.xy()).norm() <= tol
}

/// The next state. `skipped` are the positions of balls given up on, which searches ignore.
pub fn transition(state: &State, event: &Event, cfg: &SorterConfig, skipped: &[Vector3<f64>]) -> Step {
    Rules { cfg, skipped }.next(state, event)
}

/// The transition function's parts: the configuration and the balls given up on.
struct Rules<'a> {
    cfg: &'a SorterConfig,
    skipped: &'a [Vector3<f64>],
}

fn searching() -> State {
    State::Search { empty_looks: 0 }
}

fn saw(t: &Target) -> String {
    // "an orange ball", "a red ball".
    let article = if t.color.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    format!(
        "saw {article} {} ball at ({:.1}, {:.1}) mm",
        t.color, t.position.x, t.position.y
    )
}

fn sorted(target: &Target) -> Outcome {
    Outcome::Sorted {
        target: target.clone(),
        bin: target.color.clone(),
    }
}

impl Rules<'_> {
    /// Enter `state` for `why`, with its entry actions.
    fn go(&self, state: State, why: String) -> Step {
        Step {
            actions: entry(&state, self.cfg),
            state,
            outcome: None,
            why,
        }
    }

    /// The ball a look offers to sort: one with a bin, not given up on, not in a bin already.
    fn candidate(&self, balls: &[Located]) -> Option<Target> {
        let cfg = self.cfg;
        let b = balls.iter().find(|b| {
            cfg.bin(&b.color).is_some()
                && !self.skipped.iter().any(|s| near(s, &b.robot, cfg.match_mm))
                && !in_a_bin(cfg, &b.robot)
        })?;
        Some(Target {
            color: b.color.clone(),
            position: b.robot,
            first_seen: b.robot,
            attempts: 0,
        })
    }

    /// The candidate a look shows (if any), else one more empty look.
    fn search(&self, empty_looks: u32, balls: &[Located]) -> Step {
        match self.candidate(balls) {
            Some(target) => {
                let why = saw(&target);
                self.go(
                    State::Confirm {
                        target,
                        waited_s: 0.0,
                    },
                    why,
                )
            }
            None if empty_looks + 1 >= self.cfg.empty_looks => {
                self.go(State::Done, "no ball left to sort".into())
            }
            None => self.go(
                State::Search {
                    empty_looks: empty_looks + 1,
                },
                "nothing to sort in view; looking again".into(),
            ),
        }
    }

    fn next(&self, state: &State, event: &Event) -> Step {
        let cfg = self.cfg;
        // A direct sort's ball is verified after the drop: one stopped there was still dropped.
        let dropped = match state {
            State::Verify { target } if cfg.sequence == Sequence::Direct => Some(sorted(target)),
            _ => None,
        };
        match (state, event) {
            (_, Event::Fault(e)) => Step {
                outcome: dropped,
                ..self.go(State::Stopped { reason: e.clone() }, format!("fault: {e}"))
            },
            (s, Event::Timeout) if !s.is_final() => Step {
                outcome: dropped,
                ..self.go(
                    State::Stopped {
                        reason: format!("timed out in {}", s.name()),
                    },
                    format!("{} took too long", s.name()),
                )
            },
            (State::Search { .. }, Event::Start) => self.go(searching(), "start".into()),
            (State::Search { empty_looks }, Event::Seen(balls)) => self.search(*empty_looks, balls),
            (State::Confirm { target, waited_s }, Event::Seen(balls)) => {
                self.confirm(target, *waited_s, balls)
            }
            (State::Approach { target } | State::Descend { target }, Event::Refused(e)) => Step {
                outcome: Some(Outcome::Skipped {
                    target: target.clone(),
                    reason: e.clone(),
                    out_of_reach: true,
                }),
                ..self.go(searching(), format!("skipping the {} ball: {e}", target.color))
            },
            (State::Verify { target }, Event::Seen(balls)) => self.verify(target, balls, dropped),
            (s, Event::ActionsDone) => self.done(s).unwrap_or_else(|| self.unexpected(s, event)),
            (s, e) => self.unexpected(s, e),
        }
    }

    fn unexpected(&self, state: &State, event: &Event) -> Step {
        self.go(
            State::Stopped {
                reason: format!("unexpected {event:?} in {}", state.name()),
            },
            "no transition".into(),
        )
    }

    /// A second look (the direct sequence: looks until two in a row agree, within the bound).
    fn confirm(&self, target: &Target, waited_s: f64, balls: &[Located]) -> Step {
        let cfg = self.cfg;
        let waited_s = waited_s + direct_confirm_step(cfg);
        let again = balls
            .iter()
            .find(|b| b.color == target.color && near(&b.robot, &target.position, cfg.match_mm));
        match again {
            Some(b) => {
                let target = Target {
                    position: b.robot,
                    ..target.clone()
                };
                self.go(
                    State::Approach { target },
                    "confirmed: the same ball is still there".into(),
                )
            }
            // Direct: this look and the next must agree, within the bound in all.
            None if cfg.sequence == Sequence::Direct
                && waited_s + direct_confirm_step(cfg) <= cfg.confirm_s + 1e-9 =>
            {
                match self.candidate(balls) {
                    Some(target) => {
                        let why = format!("{} (the last look disagreed); looking again", saw(&target));
                        self.go(State::Confirm { target, waited_s }, why)
                    }
                    None => self.go(searching(), "ball lost: not there on the second look".into()),
                }
            }
            None => self.go(searching(), "ball lost: not there on the second look".into()),
        }
    }

    /// The look that checks a grasp: after the lift (the paper's), or after the drop (direct,
    /// where `dropped` is the ball's outcome).
    fn verify(&self, target: &Target, balls: &[Located], dropped: Option<Outcome>) -> Step {
        let cfg = self.cfg;
        let still = balls
            .iter()
            .find(|b| b.color == target.color && near(&b.robot, &target.position, 1.5 * cfg.match_mm));
        match still {
            // Dropped and gone from the board: sorted; the same look shows the next ball.
            None if cfg.sequence == Sequence::Direct => {
                let next = self.search(0, balls);
                Step {
                    outcome: dropped,
                    why: format!("the {} ball left the board; {}", target.color, next.why),
                    ..next
                }
            }
            None => self.go(
                State::CarryHome {
                    target: target.clone(),
                },
                "the ball left the board with the gripper".into(),
            ),
            Some(b) if target.attempts + 1 < cfg.max_attempts => {
                let target = Target {
                    position: b.robot,
                    attempts: target.attempts + 1,
                    ..target.clone()
                };
                let why = format!(
                    "grasp missed (the ball is still on the board); attempt {}",
                    target.attempts + 1
                );
                self.go(State::Approach { target }, why)
            }
            Some(_) => {
                let reason = format!("grasp failed {} times", cfg.max_attempts);
                Step {
                    outcome: Some(Outcome::Skipped {
                        target: target.clone(),
                        reason: reason.clone(),
                        out_of_reach: false,
                    }),
                    ..self.go(searching(), reason)
                }
            }
        }
    }

    /// Where a state whose actions ran goes next, by the sequence: the paper's stops at every
    /// waypoint; the direct one goes down to the ball in the approach, up and over to the bin
    /// from the grasp, and verifies after the drop.
    fn done(&self, state: &State) -> Option<Step> {
        let direct = self.cfg.sequence == Sequence::Direct;
        let t = |target: &Target| target.clone();
        Some(match state {
            State::Approach { target } if !direct => {
                self.go(State::Descend { target: t(target) }, "above the ball".into())
            }
            // The direct sequence's approach went down to the ball in the same move.
            State::Approach { target } | State::Descend { target } => {
                self.go(State::Grasp { target: t(target) }, "around the ball".into())
            }
            State::Grasp { target } if direct => self.go(
                State::ToBin { target: t(target) },
                "gripper closed; up and over to the bin".into(),
            ),
            State::Grasp { target } => self.go(State::Lift { target: t(target) }, "gripper closed".into()),
            State::Lift { target } => self.go(State::Verify { target: t(target) }, "lifted".into()),
            State::CarryHome { target } => {
                self.go(State::ToBin { target: t(target) }, "home with the ball".into())
            }
            State::ToBin { target } => self.go(State::Release { target: t(target) }, "over the bin".into()),
            // Looking folds the arm aside anyway; that look verifies the grasp.
            State::Release { target } if direct => self.go(
                State::Verify { target: t(target) },
                format!("dropped the {} ball over its bin", target.color),
            ),
            State::Release { target } => Step {
                outcome: Some(sorted(target)),
                ..self.go(
                    State::ReturnHome,
                    format!("dropped the {} ball in its bin", target.color),
                )
            },
            State::ReturnHome => self.go(searching(), "home; looking for the next ball".into()),
            _ => return None,
        })
    }
}

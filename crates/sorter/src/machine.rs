//! The sorting state machine of the paper's section II.H, as a pure transition function:
//! (state, event) → (next state, its entry actions, an outcome to record, the reason).
//! The driver runs the actions and feeds back what happened; nothing here touches hardware.

use nalgebra::Vector3;

use crate::config::{Sequence, SorterConfig};
use crate::perception::Located;
pub use crate::states::{Action, Event, MovingLook, Outcome, Passage, State, Step, Target};

/// The entry actions of `state`.
pub fn entry(state: &State, cfg: &SorterConfig) -> Vec<Action> {
    let up = |t: &Target| t.position + Vector3::new(0.0, 0.0, cfg.approach_mm);
    let home = Vector3::from(cfg.home_mm);
    match state {
        State::Search { .. } => match cfg.sequence {
            Sequence::Paper => vec![Action::MoveToLook, Action::Look],
            // Over a bin the arm often hides nothing: no move just to look.
            Sequence::Direct => vec![Action::ClearBoard, Action::Look],
        },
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
        State::Recall { .. } => vec![Action::RecallLooks],
        State::Done | State::Stopped { .. } => vec![],
    }
}

/// How near a bin's drop point a ball seen counts as in that bin, never to be picked (mm): the
/// simulator's bins are 44 mm across and no ball on the table stands closer than 34 mm to a
/// bin's centre; what is seen nearer is a ball already sorted, or a piece of the bin itself.
pub const BIN_KEEP_OUT_MM: f64 = 30.0;

/// Whether `p` is nearer a bin's drop point than [`BIN_KEEP_OUT_MM`].
pub(crate) fn in_a_bin(cfg: &SorterConfig, p: &Vector3<f64>) -> bool {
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

/// Balls beyond this many are ordered one at a time, nearest turn first (8! orders are 40 320).
const ORDERED_AT_MOST: usize = 8;

/// Of balls at base angles `legs[i].0` whose bins are at `legs[i].1` (rad), the first of the
/// order the base turns least for, from `from_yaw` to each ball and on from its bin (none when
/// there is no ball). Searched whole, branch and bound, for up to [`ORDERED_AT_MOST`] balls;
/// beyond, the nearest turn first.
fn least_turning_first(legs: &[(f64, f64)], from_yaw: f64) -> Option<usize> {
    if legs.len() > ORDERED_AT_MOST {
        return (0..legs.len()).min_by(|&a, &b| {
            (legs[a].0 - from_yaw)
                .abs()
                .total_cmp(&(legs[b].0 - from_yaw).abs())
        });
    }
    fn search(legs: &[(f64, f64)], used: &mut [bool], from: f64, so_far: f64, best: &mut f64) {
        if so_far >= *best {
            return;
        }
        let mut any = false;
        for i in 0..legs.len() {
            if !used[i] {
                any = true;
                used[i] = true;
                search(legs, used, legs[i].1, so_far + (legs[i].0 - from).abs(), best);
                used[i] = false;
            }
        }
        if !any {
            *best = so_far;
        }
    }
    let mut used = vec![false; legs.len()];
    (0..legs.len())
        .map(|first| {
            used[first] = true;
            let mut best = f64::INFINITY;
            search(
                legs,
                &mut used,
                legs[first].1,
                (legs[first].0 - from_yaw).abs(),
                &mut best,
            );
            used[first] = false;
            (first, best)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(first, _)| first)
}

/// The base's angle that faces `p` (robot frame; rad).
fn yaw(p: &Vector3<f64>) -> f64 {
    p.y.atan2(p.x)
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

    /// The ball a look offers to sort, of those with a bin, not given up on and not in a bin
    /// already: one whose colour the frame's other balls told first (while they are in view to
    /// tell it), else the first of the order that turns the base least, from `from_yaw` (rad)
    /// to each ball in turn and on from its bin to the next — the base's turns are what a
    /// sort's moves spend most of their time on, and each ball's carry to its bin is the same
    /// whatever the order.
    fn candidate(&self, balls: &[Located], from_yaw: f64) -> Option<Target> {
        let cfg = self.cfg;
        let open: Vec<&Located> = balls
            .iter()
            .filter(|b| {
                cfg.bin(&b.color).is_some()
                    && !self.skipped.iter().any(|s| near(s, &b.robot, cfg.match_mm))
                    && !in_a_bin(cfg, &b.robot)
            })
            .collect();
        let b = match open.iter().find(|b| b.color_from_frame) {
            Some(b) => b,
            None => {
                let legs: Vec<(f64, f64)> = open
                    .iter()
                    .map(|b| {
                        let bin = cfg
                            .bin(&b.color)
                            .map_or(from_yaw, |bin| yaw(&Vector3::from(bin.drop_mm)));
                        (yaw(&b.robot), bin)
                    })
                    .collect();
                open.get(least_turning_first(&legs, from_yaw)?)?
            }
        };
        Some(Target {
            color: b.color.clone(),
            position: b.robot,
            first_seen: b.robot,
            attempts: 0,
        })
    }

    /// The base's angle where the arm looks from (rad).
    fn look_yaw(&self) -> f64 {
        self.cfg.look_deg[0].to_radians()
    }

    /// The base's angle over `target`'s bin (rad), where the arm is once it let go of it.
    fn bin_yaw(&self, target: &Target) -> f64 {
        self.cfg
            .bin(&target.color)
            .map_or_else(|| self.look_yaw(), |b| yaw(&Vector3::from(b.drop_mm)))
    }

    /// The candidate a look from the base's angle `from_yaw` shows (if any), else one more
    /// empty look.
    fn search(&self, empty_looks: u32, balls: &[Located], from_yaw: f64) -> Step {
        match self.candidate(balls, from_yaw) {
            Some(target) => self.to_confirm(target),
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
            State::Verify { target } | State::Recall { target } if cfg.sequence == Sequence::Direct => {
                Some(sorted(target))
            }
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
            (State::Search { empty_looks }, Event::Seen(balls)) => {
                self.search(*empty_looks, balls, self.look_yaw())
            }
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
            (State::Recall { target }, Event::LookedOnTheMove(looks)) => self.recall(target, looks, dropped),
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
                match self.candidate(balls, self.look_yaw()) {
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
        match self.still_there(target, balls) {
            // Dropped and gone from the board: sorted; the same look shows the next ball.
            None if cfg.sequence == Sequence::Direct => {
                let next = self.search(0, balls, self.bin_yaw(target));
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

    /// What the looks on the carry say: the grasp missed (the ball's place, last in view, still
    /// holds it: as a verify that saw it), or it held, and then the next ball from the last
    /// look — confirmed already when a look at least [`DIRECT_CONFIRM_S`] before it saw the
    /// same, else to be confirmed from where the arm is. Where the carry never left the
    /// ball's place in view, a look from out of the way verifies it (the old way).
    fn recall(&self, target: &Target, looks: &[MovingLook], dropped: Option<Outcome>) -> Step {
        let Some(checked) = looks.iter().rev().find(|l| l.place_in_view) else {
            return self.go(
                State::Verify {
                    target: target.clone(),
                },
                "the arm hid the ball's place on the way; looking from out of view".into(),
            );
        };
        if self.still_there(target, &checked.seen).is_some() {
            return self.verify(target, &checked.seen, dropped);
        }
        let next = self.next_on_the_move(looks, self.bin_yaw(target));
        Step {
            outcome: dropped,
            why: format!("the {} ball left the board; {}", target.color, next.why),
            ..next
        }
    }

    /// The ball the last look on the move offers, confirmed by an earlier one or to be
    /// confirmed; a search from out of view when it offers none (the arm may hide one).
    fn next_on_the_move(&self, looks: &[MovingLook], from_yaw: f64) -> Step {
        let cfg = self.cfg;
        let Some(target) = looks.last().and_then(|last| self.candidate(&last.seen, from_yaw)) else {
            return self.go(
                searching(),
                "no ball to sort in view on the way; looking again".into(),
            );
        };
        let last_t = looks.last().map_or(0.0, |l| l.t);
        let before = looks.iter().find(|l| {
            l.t <= last_t - direct_confirm_step(cfg) + 1e-9
                && l.seen
                    .iter()
                    .any(|b| b.color == target.color && near(&b.robot, &target.position, cfg.match_mm))
        });
        match before {
            Some(earlier) => {
                let why = format!(
                    "{}, where a look {:.1} s before saw it: confirmed on the way",
                    saw(&target),
                    last_t - earlier.t
                );
                self.go(State::Approach { target }, why)
            }
            None => self.to_confirm(target),
        }
    }

    /// `target`, seen once, to be confirmed.
    fn to_confirm(&self, target: Target) -> Step {
        let why = saw(&target);
        self.go(
            State::Confirm {
                target,
                waited_s: 0.0,
            },
            why,
        )
    }

    /// The ball `target` in `balls`: its colour, near where it was.
    fn still_there<'b>(&self, target: &Target, balls: &'b [Located]) -> Option<&'b Located> {
        balls
            .iter()
            .find(|b| b.color == target.color && near(&b.robot, &target.position, 1.5 * self.cfg.match_mm))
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
            // The looks taken on the way verify the grasp and show the next ball.
            State::Release { target } if direct => self.go(
                State::Recall { target: t(target) },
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

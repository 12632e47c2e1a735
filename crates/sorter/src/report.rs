//! What a sort did: its log (every transition, each ball's outcome) and the report made of it.

use hephaestus_vision::BallColor;

use crate::machine::{Outcome, State};
use crate::timing::{Spent, TimeReport};

/// One logged transition.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Transition {
    /// Arm time (s).
    pub t: f64,
    /// The state left.
    pub from: &'static str,
    /// The state entered.
    pub to: &'static str,
    /// Why.
    pub why: String,
    /// It decided a ball's fate: sorted, or given up on.
    pub decides_a_ball: bool,
    /// The ball it is about (the one being picked, or whose fate it decided).
    pub ball: Option<TransitionBall>,
}

/// The ball a transition is about, known by where it was first seen.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TransitionBall {
    /// Its colour.
    pub color: BallColor,
    /// Where it was first seen (robot frame, mm): its identity.
    pub first_seen_mm: [f64; 2],
    /// Its fate, when the transition decided it.
    pub fate: Option<Fate>,
}

/// What became of a ball.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fate {
    /// In its bin.
    Sorted,
    /// Given up on.
    Skipped,
    /// Out of the arm's reach (or its joint limits): left, and no failure.
    OutOfReach,
}

impl TransitionBall {
    /// The ball of the step into `state` with `outcome`.
    pub fn of(state: &State, outcome: Option<&Outcome>) -> Option<TransitionBall> {
        let (target, fate) = match outcome {
            Some(Outcome::Sorted { target, .. }) => (target, Some(Fate::Sorted)),
            Some(Outcome::Skipped {
                target, out_of_reach, ..
            }) => (
                target,
                Some(if *out_of_reach {
                    Fate::OutOfReach
                } else {
                    Fate::Skipped
                }),
            ),
            None => (state.target()?, None),
        };
        Some(TransitionBall {
            color: target.color.clone(),
            first_seen_mm: [target.first_seen.x, target.first_seen.y],
            fate,
        })
    }
}

/// What a sort did.
#[derive(Debug, Clone, PartialEq)]
pub struct SortLog {
    /// Each ball's fate, with the arm time it was decided.
    pub outcomes: Vec<(f64, Outcome)>,
    /// Every transition.
    pub transitions: Vec<Transition>,
    /// Where the sort ended.
    pub final_state: State,
    /// Frames taken.
    pub looks: usize,
    /// What the last look saw ball-shaped but could not name, in words.
    pub unsure: Vec<String>,
    /// Each action's arm time and the least it could take, in order.
    pub spent: Vec<Spent>,
}

/// One ball's fate in a sort's report: the same on the real arm, where the sorter's log is all
/// there is, and in the simulation, where the world says where each ball really ended.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BallReport {
    /// Its colour.
    pub color: BallColor,
    /// Where it was first seen, or (simulated) put down (robot frame, mm).
    pub start_mm: [f64; 2],
    /// The bin it went into.
    pub bin: Option<BallColor>,
    /// In its own bin.
    pub sorted: bool,
    /// The arm can reach it: a ball out of reach is skipped, and that is not a failure of the
    /// sort.
    pub reachable: bool,
    /// Grasps tried.
    pub attempts: u32,
    /// Why it was not sorted.
    pub error: Option<String>,
    /// Arm time when the sorter was done with it (s); none for a ball it never decided on.
    pub t_s: Option<f64>,
}

/// The ball's line of a report: where it was, where it went, and why not.
impl std::fmt::Display for BallReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y] = self.start_mm;
        write!(
            f,
            "{:<7} ball from ({x:6.1}, {y:6.1}) mm → ",
            self.color.to_string()
        )?;
        match &self.bin {
            Some(bin) => write!(f, "{bin} bin")?,
            None => write!(f, "stayed on the board")?,
        }
        match &self.error {
            Some(e) => write!(f, " ({e})"),
            None => Ok(()),
        }
    }
}

impl SortLog {
    /// Every ball the sorter finished with, in order, as its log tells.
    pub fn balls(&self) -> Vec<BallReport> {
        self.outcomes
            .iter()
            .map(|(t, o)| {
                let (target, bin, error, out_of_reach) = match o {
                    Outcome::Sorted { target, bin } => (target, Some(bin.clone()), None, false),
                    Outcome::Skipped {
                        target,
                        reason,
                        out_of_reach,
                    } => (target, None, Some(reason.clone()), *out_of_reach),
                };
                BallReport {
                    color: target.color.clone(),
                    start_mm: [target.first_seen.x, target.first_seen.y],
                    sorted: bin.is_some(),
                    bin,
                    reachable: !out_of_reach,
                    attempts: target.attempts + 1,
                    error,
                    t_s: Some(*t),
                }
            })
            .collect()
    }

    /// Why the sort stopped early, if it did.
    pub fn stop_reason(&self) -> Option<&str> {
        match &self.final_state {
            State::Stopped { reason } => Some(reason),
            _ => None,
        }
    }

    /// The sort ran to its end and every ball it could reach is in its bin.
    pub fn success(&self) -> bool {
        self.final_state == State::Done && self.balls().iter().all(|b| b.sorted || !b.reachable)
    }
}

/// What a sort came to: each ball's fate and how the sort ended.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SortReport {
    /// Every ball's fate.
    pub balls: Vec<BallReport>,
    /// Balls in their own bins.
    pub sorted: usize,
    /// Balls reported.
    pub total: usize,
    /// Arm time of the sort (s).
    pub arm_time_s: f64,
    /// Arm time per ball sorted (s; 0 when none was).
    pub arm_time_per_ball_s: f64,
    /// The least arm time per ball sorted the same decisions could take under the joint limits
    /// (s; 0 when none was): every move time-optimal along its path, the gripper's configured
    /// time, the looks taken, no wait.
    pub bound_s_per_ball: f64,
    /// Where the arm time went and where its bound lies, by part, in sum and per ball.
    pub time: TimeReport,
    /// The state machine's last state (`done`, `stopped`).
    pub final_state: &'static str,
    /// Why the sort stopped early, if it did.
    pub stop_reason: Option<String>,
    /// What the last look saw ball-shaped but could not name (over-exposed, two colours): left
    /// on the board, never sorted as a guess.
    pub unsure: Vec<String>,
    /// Every transition of the state machine.
    #[serde(skip)]
    pub transitions: Vec<Transition>,
}

/// The sort as it went: each ball's fate when it was decided, why it stopped early, the count.
impl std::fmt::Display for SortReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for b in &self.balls {
            writeln!(f, "[{:7.2} s] {b}", b.t_s.unwrap_or(self.arm_time_s))?;
        }
        for u in &self.unsure {
            writeln!(f, "left on the board: {u}")?;
        }
        match &self.stop_reason {
            // Stopped early: the balls it never got to are not in the count, so no "n of n".
            Some(why) => writeln!(
                f,
                "stopped: {why}\nsorted {} of the {} balls it decided on in {:.1} s; any others are still on the board",
                self.sorted, self.total, self.arm_time_s
            ),
            None => writeln!(
                f,
                "sorted {}/{} in {:.1} s",
                self.sorted, self.total, self.arm_time_s
            ),
        }
    }
}

impl SortReport {
    /// The report of `log`, a sort that took `arm_time_s`, each ball as the log tells.
    pub fn new(log: SortLog, arm_time_s: f64) -> SortReport {
        let mut report = SortReport {
            balls: Vec::new(),
            sorted: 0,
            total: 0,
            arm_time_s,
            arm_time_per_ball_s: 0.0,
            bound_s_per_ball: 0.0,
            time: TimeReport::new(&log.spent, &log.outcomes, arm_time_s),
            final_state: log.final_state.name(),
            stop_reason: log.stop_reason().map(str::to_owned),
            unsure: log.unsure.clone(),
            transitions: Vec::new(),
        };
        report.set_balls(log.balls());
        report.transitions = log.transitions;
        report
    }

    /// Each ball's fate as someone who knows better tells it (the simulated world, which knows
    /// where every ball really is), the counts with it.
    pub fn set_balls(&mut self, balls: Vec<BallReport>) {
        self.sorted = balls.iter().filter(|b| b.sorted).count();
        self.total = balls.len();
        self.balls = balls;
        self.arm_time_per_ball_s = if self.sorted > 0 {
            self.arm_time_s / self.sorted as f64
        } else {
            0.0
        };
        self.bound_s_per_ball = self.time.bound.per(self.sorted).total();
    }

    /// The sort ran to its end and every ball it could reach is in its own bin.
    pub fn success(&self) -> bool {
        self.final_state == State::Done.name() && self.balls.iter().all(|b| b.sorted || !b.reachable)
    }

    /// The ball's report whose first sighting (or starting place) is within `tol_mm` of
    /// `start` on the table, the latest such.
    pub fn ball_from(&self, start: [f64; 2], tol_mm: f64) -> Option<&BallReport> {
        self.balls
            .iter()
            .rfind(|b| (b.start_mm[0] - start[0]).hypot(b.start_mm[1] - start[1]) < tol_mm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::Target;
    use nalgebra::Vector3;

    fn target(color: &str, x: f64, attempts: u32) -> Target {
        Target {
            color: color.into(),
            position: Vector3::new(x, 1.0, 12.0),
            first_seen: nalgebra::Vector3::new(x, 2.0, 12.0),
            attempts,
        }
    }

    fn log(outcomes: Vec<Outcome>, final_state: State) -> SortLog {
        SortLog {
            unsure: Vec::new(),
            outcomes: outcomes
                .into_iter()
                .enumerate()
                .map(|(i, o)| (i as f64 * 10.0, o))
                .collect(),
            transitions: Vec::new(),
            final_state,
            looks: 0,
            spent: Vec::new(),
        }
    }

    #[test]
    fn what_could_not_be_named_is_said_and_not_counted() {
        let mut l = log(Vec::new(), State::Done);
        l.unsure = vec![
            "over-exposed (clipped), colour unknown; lower the exposure; maybe green at (412, 305) px".into(),
        ];
        let report = SortReport::new(l, 12.0);
        assert_eq!((report.sorted, report.total), (0, 0));
        let text = report.to_string();
        assert!(
            text.contains("left on the board: over-exposed (clipped)") && text.contains("(412, 305) px"),
            "{text}"
        );
        assert_eq!(
            serde_json::to_value(&report).unwrap()["unsure"][0],
            report.unsure[0]
        );
    }

    #[test]
    fn balls_summarise_the_outcomes() {
        let sorted = Outcome::Sorted {
            target: target("red", 100.0, 1),
            bin: "red".into(),
        };
        let far = Outcome::Skipped {
            target: target("green", 300.0, 0),
            reason: "out of reach by 40 mm".into(),
            out_of_reach: true,
        };
        let l = log(vec![sorted.clone(), far.clone()], State::Done);
        let b = l.balls();
        assert_eq!(b.len(), 2);
        assert_eq!(
            (b[0].color.as_str(), b[0].bin.as_deref(), b[0].attempts),
            ("red", Some("red"), 2)
        );
        assert_eq!(b[0].start_mm, [100.0, 2.0], "first seen, not last seen");
        assert!(b[0].sorted && b[0].error.is_none());
        assert!(!b[1].sorted && !b[1].reachable && b[1].error.as_deref() == Some("out of reach by 40 mm"));
        assert_eq!(b[1].t_s, Some(10.0));
        // Out-of-reach balls do not fail a sort; a ball given up on does, and so does a stop.
        assert!(l.success());
        let missed = Outcome::Skipped {
            target: target("yellow", 120.0, 2),
            reason: "grasp failed 3 times".into(),
            out_of_reach: false,
        };
        assert!(!log(vec![sorted.clone(), missed], State::Done).success());
        let stopped = log(
            vec![sorted],
            State::Stopped {
                reason: "servo 2 silent".into(),
            },
        );
        assert!(!stopped.success());
        assert_eq!(stopped.stop_reason(), Some("servo 2 silent"));
    }

    #[test]
    fn a_transition_names_its_ball_and_the_fate_it_decided() {
        use crate::machine::Target;
        let target = Target {
            color: BallColor::from("red"),
            position: nalgebra::Vector3::new(101.0, 20.0, 10.0),
            first_seen: nalgebra::Vector3::new(100.0, 21.0, 10.0),
            attempts: 0,
        };
        let picking = TransitionBall::of(
            &State::Approach {
                target: target.clone(),
            },
            None,
        )
        .unwrap();
        assert_eq!(picking.first_seen_mm, [100.0, 21.0]);
        assert_eq!(picking.fate, None);
        let skipped = Outcome::Skipped {
            target: target.clone(),
            reason: "out of reach".into(),
            out_of_reach: true,
        };
        let searching = State::Search { empty_looks: 0 };
        assert_eq!(
            TransitionBall::of(&searching, Some(&skipped)).unwrap().fate,
            Some(Fate::OutOfReach)
        );
        let sorted = Outcome::Sorted {
            target,
            bin: BallColor::from("red"),
        };
        assert_eq!(
            TransitionBall::of(&searching, Some(&sorted)).unwrap().fate,
            Some(Fate::Sorted)
        );
        assert_eq!(TransitionBall::of(&searching, None), None);
    }
}

//! Where a sort's arm time goes, and the least the same decisions could take: each action's time
//! beside its bound — a move's least time along the same path within the joints' limits
//! (`hephaestus_motion::least_time`), the gripper's configured time, a look's own — summed in
//! four parts (moving, grasping, looking, waiting), per ball and for the whole sort.

use hephaestus_vision::BallColor;
use serde::Serialize;

use crate::machine::Outcome;

/// What an action spends its time on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Activity {
    /// The arm moving (to a ball, a bin, out of the camera's view).
    Moving,
    /// The gripper opening or closing.
    Grasping,
    /// A frame taken and its balls located.
    Looking,
    /// Waiting by choice (between the looks of a confirmation).
    Waiting,
}

/// One action's arm time and the least it could have taken (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spent {
    /// Arm time it began (s from the sort's start).
    pub t: f64,
    /// What it spent its time on.
    pub activity: Activity,
    /// Arm time it took (s).
    pub took_s: f64,
    /// The least it could take (s): a move's time-optimal profile along the same path, the
    /// gripper's configured time, a look's own time; no wait.
    pub least_s: f64,
}

/// Time by activity (s).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct TimeParts {
    /// Moving the arm.
    pub moving_s: f64,
    /// Opening and closing the gripper.
    pub grasping_s: f64,
    /// Taking frames and locating balls.
    pub looking_s: f64,
    /// Waiting by choice, and whatever no action took (the sorter's own thinking).
    pub waiting_s: f64,
}

impl TimeParts {
    /// The four parts' sum (s).
    pub fn total(&self) -> f64 {
        self.moving_s + self.grasping_s + self.looking_s + self.waiting_s
    }

    fn add(&mut self, activity: Activity, s: f64) {
        *match activity {
            Activity::Moving => &mut self.moving_s,
            Activity::Grasping => &mut self.grasping_s,
            Activity::Looking => &mut self.looking_s,
            Activity::Waiting => &mut self.waiting_s,
        } += s;
    }

    /// These and `other`, part by part.
    pub fn plus(&self, other: &TimeParts) -> TimeParts {
        TimeParts {
            moving_s: self.moving_s + other.moving_s,
            grasping_s: self.grasping_s + other.grasping_s,
            looking_s: self.looking_s + other.looking_s,
            waiting_s: self.waiting_s + other.waiting_s,
        }
    }

    /// Each part divided by `n` (none of them when `n` is 0).
    pub fn per(&self, n: usize) -> TimeParts {
        let k = if n == 0 { 0.0 } else { 1.0 / n as f64 };
        TimeParts {
            moving_s: self.moving_s * k,
            grasping_s: self.grasping_s * k,
            looking_s: self.looking_s * k,
            waiting_s: self.waiting_s * k,
        }
    }
}

/// One ball's share of the sort's time: from the decision on the ball before it to the decision
/// on it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BallTime {
    /// Its colour.
    pub color: BallColor,
    /// Where it was first seen (robot frame, mm).
    pub first_seen_mm: [f64; 2],
    /// The arm time it took, by part (s).
    pub spent: TimeParts,
    /// The least the same actions could take, by part (s).
    pub bound: TimeParts,
}

/// A sort's time: spent and its bound, in sum and per ball decided.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TimeReport {
    /// The arm time spent, by part (s); its total is the sort's arm time.
    pub spent: TimeParts,
    /// The least the same decisions could take under the configured joint limits (s),
    /// computed, not measured.
    pub bound: TimeParts,
    /// Each ball decided, in order.
    pub balls: Vec<BallTime>,
}

impl TimeReport {
    /// The report of actions `spent` over a sort of `arm_time_s` whose balls were decided as
    /// `outcomes` (arm time, outcome). Time no action took is waiting.
    pub fn new(spent: &[Spent], outcomes: &[(f64, Outcome)], arm_time_s: f64) -> TimeReport {
        let sum = |from: f64, to: f64| {
            let (mut took, mut least) = (TimeParts::default(), TimeParts::default());
            for s in spent.iter().filter(|s| s.t >= from && s.t < to) {
                took.add(s.activity, s.took_s);
                least.add(s.activity, s.least_s);
            }
            (took, least)
        };
        let mut balls = Vec::with_capacity(outcomes.len());
        let mut from = 0.0;
        for (t, outcome) in outcomes {
            let target = match outcome {
                Outcome::Sorted { target, .. } | Outcome::Skipped { target, .. } => target,
            };
            let (mut took, least) = sum(from, *t);
            took.waiting_s += (t - from - took.total()).max(0.0);
            balls.push(BallTime {
                color: target.color.clone(),
                first_seen_mm: [target.first_seen.x, target.first_seen.y],
                spent: took,
                bound: least,
            });
            from = *t;
        }
        let (mut total, bound) = sum(f64::NEG_INFINITY, f64::INFINITY);
        total.waiting_s += (arm_time_s - total.total()).max(0.0);
        TimeReport {
            spent: total,
            bound,
            balls,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::Target;
    use nalgebra::Vector3;

    fn sorted(color: &str) -> Outcome {
        Outcome::Sorted {
            target: Target {
                color: color.into(),
                position: Vector3::new(100.0, 0.0, 12.0),
                first_seen: Vector3::new(100.0, 1.0, 12.0),
                attempts: 0,
            },
            bin: color.into(),
        }
    }

    fn spent(t: f64, activity: Activity, took_s: f64, least_s: f64) -> Spent {
        Spent {
            t,
            activity,
            took_s,
            least_s,
        }
    }

    #[test]
    fn time_goes_to_the_ball_decided_next_and_the_rest_is_waiting() {
        let actions = [
            spent(0.0, Activity::Looking, 0.0, 0.0),
            spent(0.0, Activity::Waiting, 0.2, 0.0),
            spent(0.2, Activity::Moving, 1.0, 0.7),
            spent(1.2, Activity::Grasping, 0.3, 0.3),
            spent(1.5, Activity::Moving, 1.1, 0.9),
            // The second ball's, decided at 5.0 s; the last look after it is no ball's.
            spent(3.0, Activity::Moving, 1.5, 1.2),
            spent(5.5, Activity::Looking, 0.0, 0.0),
        ];
        let outcomes = [(2.9, sorted("red")), (5.0, sorted("green"))];
        let report = TimeReport::new(&actions, &outcomes, 6.0);
        let [red, green] = report.balls.as_slice() else {
            panic!("two balls");
        };
        assert_eq!((red.spent.moving_s, red.bound.moving_s), (2.1, 1.6));
        assert_eq!((red.spent.grasping_s, red.bound.grasping_s), (0.3, 0.3));
        // 2.9 s in all: 0.2 waited, 0.3 between the actions' ends and the decision.
        assert!((red.spent.waiting_s - 0.5).abs() < 1e-12);
        assert!((red.spent.total() - 2.9).abs() < 1e-12);
        assert_eq!(green.color.as_str(), "green");
        assert!((green.spent.total() - 2.1).abs() < 1e-12);
        assert_eq!(green.bound.moving_s, 1.2);
        assert!((report.spent.total() - 6.0).abs() < 1e-12);
        assert!((report.bound.total() - 3.1).abs() < 1e-12);
        assert_eq!(report.bound.waiting_s, 0.0);
        assert_eq!(report.bound.per(2).moving_s, 1.4);
        assert_eq!(report.bound.per(0).moving_s, 0.0);
    }
}

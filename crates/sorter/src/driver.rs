//! Runs the state machine: executes each state's entry actions with the arm and the camera,
//! and feeds back what happened. Every transition is logged with its reason. One driver for
//! every world: the real bench and the simulation differ only in the link and frame source.

use std::time::Duration;

use hephaestus_arm::{Arm, ArmError, MoveReport};
use hephaestus_kinematics::JointVector;
use hephaestus_link::ArmLink;
use hephaestus_motion::{MotionLimits, arm_limits, least_time};
use nalgebra::Vector3;

use crate::config::SorterConfig;
use crate::machine::{Action, Event, Outcome, State, transition};
use crate::observe::{FrameSource, Observer, SortEvent};
use crate::passage::{move_through, move_within_slack};
use crate::perception::{Located, Perception, Unsure};
use crate::report::{SortLog, SortReport, Transition, TransitionBall};
use crate::timing::{Activity, Spent};

/// A state that runs longer than this (arm time) is a fault.
const STATE_LIMIT: Duration = Duration::from_secs(60);

/// Sort until no ball is left, or a fault (or a stop asked for) stops the arm, telling
/// `observer` everything that happens; the report of what was done.
pub fn sort<L: ArmLink, F: FrameSource>(
    arm: &mut Arm<L>,
    frames: &mut F,
    perception: &Perception,
    cfg: &SorterConfig,
    observer: &mut dyn Observer,
) -> SortReport {
    let start = arm.clock().now();
    let log = run(arm, frames, perception, cfg, observer);
    SortReport::new(log, (arm.clock().now() - start).as_secs_f64())
}

/// The state machine driven to its end: the log.
fn run<L: ArmLink, F: FrameSource>(
    arm: &mut Arm<L>,
    frames: &mut F,
    perception: &Perception,
    cfg: &SorterConfig,
    observer: &mut dyn Observer,
) -> SortLog {
    if let Err(reason) = cfg.validate() {
        // Its times become durations: a nonsense value must not panic or wait for ever.
        return SortLog {
            outcomes: Vec::new(),
            transitions: Vec::new(),
            final_state: State::Stopped {
                reason: format!("invalid configuration: {reason}"),
            },
            looks: 0,
            unsure: Vec::new(),
            spent: Vec::new(),
        };
    }
    let clock = arm.clock().clone();
    let limits = arm_limits(arm.model());
    let mut driver = Driver {
        start: clock.now(),
        arm,
        frames,
        perception,
        observer,
        look: JointVector::from(cfg.look_deg.map(f64::to_radians)),
        home: Vector3::from(cfg.home_mm),
        looks: 0,
        last_seen: Vec::new(),
        last_unsure: Vec::new(),
        limits,
        gripper_s: cfg.gripper_s,
        spent: Vec::new(),
        least_moving_s: 0.0,
    };
    let mut state = State::Search { empty_looks: 0 };
    let mut step = transition(&state, &Event::Start, cfg, &[]);
    let mut log = SortLog {
        outcomes: Vec::new(),
        transitions: Vec::new(),
        final_state: state.clone(),
        looks: 0,
        unsure: Vec::new(),
        spent: Vec::new(),
    };
    let mut skipped: Vec<Vector3<f64>> = Vec::new();
    loop {
        let t = driver.now();
        tracing::info!(from = state.name(), to = step.state.name(), t, "{}", step.why);
        let logged = Transition {
            t,
            from: state.name(),
            to: step.state.name(),
            why: step.why.clone(),
            decides_a_ball: step.outcome.is_some(),
            ball: TransitionBall::of(&step.state, step.outcome.as_ref()),
        };
        driver.observer.observe(SortEvent::Transition(logged.clone()));
        log.transitions.push(logged);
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
        let mut event = driver.perform(&step.actions);
        log.looks = driver.looks;
        // A state's own failure stands; otherwise a state or a sort over time is a timeout.
        let late = clock.now() - entered > STATE_LIMIT
            || clock.now() - driver.start > Duration::from_secs_f64(cfg.timeout_s);
        if late && matches!(event, Event::ActionsDone | Event::Seen(_)) {
            event = Event::Timeout;
        }
        step = transition(&state, &event, cfg, &skipped);
    }
    log.final_state = state;
    log.spent = std::mem::take(&mut driver.spent);
    log.unsure = driver
        .last_unsure
        .iter()
        .map(|u| format!("{} at ({:.0}, {:.0}) px", u.why, u.pixel.x, u.pixel.y))
        .collect();
    log
}

/// The driver's parts, lent for one sort, and what its looks have given so far.
struct Driver<'a, L: ArmLink, F: FrameSource> {
    arm: &'a mut Arm<L>,
    frames: &'a mut F,
    perception: &'a Perception,
    observer: &'a mut dyn Observer,
    /// When the sort began (arm time): event times count from here.
    start: Duration,
    /// Joint angles folded out of the camera's view, to look from.
    look: JointVector,
    /// The paper's home (robot frame, mm).
    home: Vector3<f64>,
    /// Frames taken.
    looks: usize,
    /// The last look's balls.
    last_seen: Vec<Located>,
    /// The last look's ball-shaped regions of unknown colour.
    last_unsure: Vec<Unsure>,
    /// The arm's joint limits, which a move's least time keeps to.
    limits: MotionLimits<3>,
    /// The gripper's configured time to close or open (s).
    gripper_s: f64,
    /// Each action's time and its bound, in order.
    spent: Vec<Spent>,
    /// The least time of the moves the action under way has made so far (s).
    least_moving_s: f64,
}

impl<L: ArmLink, F: FrameSource> Driver<'_, L, F> {
    /// Arm time since the sort began (s).
    fn now(&self) -> f64 {
        (self.arm.clock().now() - self.start).as_secs_f64()
    }

    /// Run a state's `actions` in order, telling the observer; the event they end in: the balls
    /// the last look saw, or the first refusal or fault (which ends them).
    fn perform(&mut self, actions: &[Action]) -> Event {
        let mut seen: Option<Vec<Located>> = None;
        let mut after_gripper = false;
        for action in actions {
            // A stop asked for between moves (a wait, a look) ends the sort as one during a move.
            if let Err(e) = self.arm.check_interrupt() {
                return Event::Fault(e.to_string());
            }
            let t = self.now();
            self.least_moving_s = 0.0;
            let done = self.act(action, t);
            let took_s = self.now() - t;
            // A wait after the gripper's command is the gripper's time, up to what it is given.
            let (activity, least_s) = match action {
                Action::Look => (Activity::Looking, took_s),
                Action::MoveToLook | Action::ClearView(_) | Action::MoveTo(_) | Action::MoveThrough(_) => {
                    (Activity::Moving, self.least_moving_s)
                }
                Action::OpenGripper | Action::CloseGripper => (Activity::Grasping, took_s),
                Action::Wait(_) if after_gripper => (Activity::Grasping, took_s.min(self.gripper_s)),
                Action::Wait(_) => (Activity::Waiting, 0.0),
            };
            after_gripper = matches!(action, Action::OpenGripper | Action::CloseGripper);
            self.spent.push(Spent {
                t,
                activity,
                took_s,
                least_s,
            });
            match done {
                Ok(Some(located)) => seen = Some(located),
                Ok(None) => {}
                Err(event) => return event,
            }
        }
        seen.map_or(Event::ActionsDone, Event::Seen)
    }

    /// One action, begun at arm time `t`: the balls located when it is a look; a refusal or a
    /// fault as the event that ends the state's actions.
    fn act(&mut self, action: &Action, t: f64) -> Result<Option<Vec<Located>>, Event> {
        let done: Result<(), ArmError> = match action {
            Action::Look => return self.look_now(t).map(Some),
            Action::MoveToLook => self.arm.move_jp(&self.look).map(|r| self.moved(t, r)),
            Action::ClearView(ball) => {
                let balls: Vec<Vector3<f64>> = std::iter::once(*ball)
                    .chain(self.last_seen.iter().map(|b| b.robot))
                    .collect();
                match self.arm.measured_jp() {
                    Ok(q) if !self.perception.hides(self.arm.model(), &q, &balls) => Ok(()),
                    Ok(_) => self.arm.move_jp(&self.look).map(|r| self.moved(t, r)),
                    Err(e) => Err(e),
                }
            }
            Action::MoveTo(x) => move_within_slack(self.arm, x).map(|r| self.moved(t, r)),
            Action::MoveThrough(passage) => move_through(self.arm, passage, &self.home).map(|reports| {
                // One move, or two by way of home: each told at the time it began.
                let mut at = t;
                for r in reports {
                    let next = at + r.elapsed_s;
                    self.moved(at, r);
                    at = next;
                }
            }),
            Action::OpenGripper | Action::CloseGripper => {
                let closed = matches!(action, Action::CloseGripper);
                let r = if closed {
                    self.arm.close_gripper()
                } else {
                    self.arm.open_gripper()
                };
                self.observer.observe(SortEvent::Gripper { t, closed });
                r
            }
            Action::Wait(s) => {
                let clock = self.arm.clock();
                clock.sleep_until(clock.now() + Duration::from_secs_f64(*s));
                Ok(())
            }
        };
        done.map(|()| None).map_err(|e| {
            if e.is_refusal() {
                Event::Refused(e.to_string())
            } else {
                Event::Fault(e.to_string())
            }
        })
    }

    /// Tell the observer of a move, and count its least time along the same path.
    fn moved(&mut self, t: f64, report: MoveReport) {
        let path: Vec<[f64; 3]> = report.samples.iter().map(|s| s.planned.q).collect();
        let least = least_time(&path, &self.limits);
        if least.is_finite() {
            self.least_moving_s += least;
        }
        self.observer.observe(SortEvent::Moved { t, report });
    }

    /// Take a frame at arm time `t` and locate the balls in it; a camera that fails is a fault.
    fn look_now(&mut self, t: f64) -> Result<Vec<Located>, Event> {
        self.looks += 1;
        let frame = self
            .frames
            .frame()
            .map_err(|e| Event::Fault(format!("camera: {e}")))?;
        let began = std::time::Instant::now();
        let (located, unsure) = self.perception.look(&frame);
        self.last_unsure = unsure;
        let perception_ms = began.elapsed().as_secs_f64() * 1e3;
        self.observer.observe(SortEvent::Looked {
            t,
            frame,
            seen: located.clone(),
            perception_ms,
            truth: self.frames.truth(),
        });
        self.last_seen.clone_from(&located);
        Ok(located)
    }
}

//! Runs the state machine: executes each state's entry actions with the arm and the camera,
//! and feeds back what happened. Every transition is logged with its reason. One driver for
//! every world: the real bench and the simulation differ only in the link and frame source.

use std::time::Duration;

use hephaestus_arm::{Arm, ArmError, MoveReport, TrackingSample};
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_link::ArmLink;
use hephaestus_motion::{MotionLimits, arm_limits, least_time};
use hephaestus_vision::BallColor;
use image::RgbImage;
use nalgebra::Vector3;

use crate::config::SorterConfig;
use crate::machine::{Action, Event, MovingLook, Outcome, Passage, State, in_a_bin, transition};
use crate::observe::{FrameSource, Observer, SortEvent};
use crate::passage::{move_through, move_through_watched, move_within_slack};
use crate::perception::{Located, Perception, Unsure};
use crate::report::{SortLog, SortReport, Transition, TransitionBall};
use crate::timing::{Activity, Spent};

/// A state that runs longer than this (arm time) is a fault.
const STATE_LIMIT: Duration = Duration::from_secs(60);

/// How often a carry looks, where the camera has a frame ready (s of the move): two looks
/// this far apart that agree confirm a ball, as the direct sequence's confirmation does.
const MOVING_LOOK_EVERY_S: f64 = crate::machine::DIRECT_CONFIRM_S;

/// A place this near a ball a look saw (mm) is not seen empty by that look: a ball's diameter,
/// and the few millimetres between two locations of one ball and the places' spacing.
const NEAR_A_BALL_MM: f64 = 30.0;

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
    let look = JointVector::from(cfg.look_deg.map(f64::to_radians));
    // What the arm hides even folded out of view (its base) is no place to look at, nor is a
    // bin.
    let places: Vec<Vector3<f64>> = perception
        .sortable_places(arm.model())
        .into_iter()
        .filter(|p| !in_a_bin(cfg, p) && !perception.hides(arm.model(), &look, std::slice::from_ref(p)))
        .collect();
    let mut driver = Driver {
        start: clock.now(),
        arm,
        frames,
        perception,
        observer,
        look,
        home: Vector3::from(cfg.home_mm),
        looks: 0,
        last_seen: Vec::new(),
        last_unsure: Vec::new(),
        limits,
        gripper_s: cfg.gripper_s,
        spent: Vec::new(),
        least_moving_s: 0.0,
        moving_looks: Vec::new(),
        moving_frames: Vec::new(),
        places,
        seen_places: Vec::new(),
        carry_saw: Vec::new(),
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
    /// The looks taken on the last carry.
    moving_looks: Vec<MovingLook>,
    /// Their frames, to be told once the carry's moves have been.
    moving_frames: Vec<SortEvent>,
    /// Where on the table a ball could be sorted from and seen with the arm folded out of view
    /// (robot frame, mm).
    places: Vec<Vector3<f64>>,
    /// Which of them the looks on the last carry had in view, while the arm has not moved
    /// since (empty else).
    seen_places: Vec<bool>,
    /// The same for the carry under way, until its moves have been told.
    carry_saw: Vec<bool>,
}

impl<L: ArmLink, F: FrameSource> Driver<'_, L, F> {
    /// Arm time since the sort began (s).
    fn now(&self) -> f64 {
        (self.arm.clock().now() - self.start).as_secs_f64()
    }

    /// Run a state's `actions` in order, telling the observer; the event they end in: the balls
    /// the last look saw, or the first refusal or fault (which ends them).
    fn perform(&mut self, actions: &[Action]) -> Event {
        let mut seen: Option<Event> = None;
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
                Action::Look | Action::RecallLooks => (Activity::Looking, took_s),
                Action::MoveToLook
                | Action::ClearView(_)
                | Action::ClearBoard
                | Action::MoveTo(_)
                | Action::MoveThrough(_) => (Activity::Moving, self.least_moving_s),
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
                Ok(Some(looked)) => seen = Some(looked),
                Ok(None) => {}
                Err(event) => return event,
            }
        }
        seen.unwrap_or(Event::ActionsDone)
    }

    /// One action, begun at arm time `t`: what it saw when it is a look; a refusal or a fault
    /// as the event that ends the state's actions.
    fn act(&mut self, action: &Action, t: f64) -> Result<Option<Event>, Event> {
        let done: Result<(), ArmError> = match action {
            Action::Look => return self.look_now(t).map(|seen| Some(Event::Seen(seen))),
            Action::RecallLooks => {
                return Ok(Some(Event::LookedOnTheMove(std::mem::take(
                    &mut self.moving_looks,
                ))));
            }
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
            Action::ClearBoard => match self.arm.measured_jp() {
                Ok(q) if !self.perception.hides(self.arm.model(), &q, &self.unseen_places()) => Ok(()),
                Ok(_) => self.arm.move_jp(&self.look).map(|r| self.moved(t, r)),
                Err(e) => Err(e),
            },
            Action::MoveTo(x) => move_within_slack(self.arm, x).map(|r| self.moved(t, r)),
            Action::MoveThrough(passage) => {
                let moved = if passage.clear {
                    self.carry(passage, t)
                } else {
                    move_through(self.arm, passage, &self.home)
                };
                moved.map(|reports| {
                    // One move, or two by way of home: each told at the time it began.
                    let mut at = t;
                    for r in reports {
                        let next = at + r.elapsed_s;
                        self.moved(at, r);
                        at = next;
                    }
                    // The looks taken on the way, told after the move they were taken during.
                    for look in std::mem::take(&mut self.moving_frames) {
                        self.observer.observe(look);
                    }
                    self.seen_places = std::mem::take(&mut self.carry_saw);
                })
            }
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

    /// Carry along `passage` (begun at arm time `t`), looking without stopping wherever the
    /// camera has a frame ready: every [`MOVING_LOOK_EVERY_S`] of the move, and once more at
    /// its end, over the bin before the ball is let go.
    fn carry(&mut self, passage: &Passage, t: f64) -> Result<Vec<MoveReport>, ArmError> {
        let model = self.arm.model().clone();
        let judge = MovingJudge {
            perception: self.perception,
            model: &model,
            place: passage.ball,
            places: &self.places,
            began: t,
        };
        let (arm, frames, home) = (&mut *self.arm, &mut *self.frames, &self.home);
        let (moved, judged) = std::thread::scope(|scope| {
            let (handed, judging) = std::sync::mpsc::channel::<Taken>();
            // Perception runs beside the control loop, which must keep to its ticks.
            let worker = scope.spawn(|| judging.into_iter().map(|taken| judge.judge(taken)).collect());
            let mut camera = MovingCamera {
                frames,
                poses: Vec::new(),
                handed,
                last_look_s: 0.0,
            };
            let moved = move_through_watched(arm, passage, home, &mut |s| camera.tick(s));
            if let Ok(reports) = &moved
                && let Ok(q) = arm.measured_jp()
            {
                let end: f64 = reports.iter().map(|r| r.elapsed_s).sum();
                camera.poses.push((end, q));
                camera.take(end);
            }
            drop(camera);
            (moved, worker.join())
        });
        let judged: Vec<Judged> = judged.unwrap_or_else(|_| {
            tracing::warn!("judging the looks on the move failed: none is used");
            Vec::new()
        });
        self.looks += judged.len();
        let saw = seen_empty(&self.places, &judged);
        let (looks, told): (Vec<MovingLook>, Vec<SortEvent>) =
            judged.into_iter().map(|j| (j.look, j.told)).unzip();
        self.carry_saw = if moved.is_ok() { saw } else { Vec::new() };
        if let Some(last) = looks.last() {
            self.last_seen.clone_from(&last.seen);
        }
        self.moving_looks = looks;
        // A carry that failed tells nothing more: its looks are no use.
        self.moving_frames = if moved.is_ok() { told } else { Vec::new() };
        moved
    }

    /// The places a look from where the arm is now must show: those the looks on the last
    /// carry had not in view, if the arm has not moved since; else all.
    fn unseen_places(&self) -> Vec<Vector3<f64>> {
        self.places
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.seen_places.get(*i).copied().unwrap_or(false))
            .map(|(_, p)| *p)
            .collect()
    }

    /// Tell the observer of a move, and count its least time along the same path.
    fn moved(&mut self, t: f64, report: MoveReport) {
        self.seen_places.clear();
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

/// Which of `places` the looks `judged` showed empty: in view in one of them, and no ball seen
/// near it in any (where a look saw a ball, the board is not known empty, whatever the last look
/// offers: the arm may then have hidden it).
fn seen_empty(places: &[Vector3<f64>], judged: &[Judged]) -> Vec<bool> {
    places
        .iter()
        .enumerate()
        .map(|(i, p)| {
            judged
                .iter()
                .any(|j| j.places_in_view.get(i).copied().unwrap_or(false))
                && judged
                    .iter()
                    .flat_map(|j| &j.look.seen)
                    .all(|b| (p.xy() - b.robot.xy()).norm() > NEAR_A_BALL_MM)
        })
        .collect()
}

/// A frame taken on a carry, to be judged: when (s since the carry began), the arm's joints
/// then, and what the scene truly held (where known).
struct Taken {
    frame: RgbImage,
    taken_s: f64,
    q: JointVector,
    truth: Vec<(BallColor, Vector3<f64>)>,
}

/// The camera on a carry, in the control loop: it takes a ready frame now and then, and hands
/// it on with the arm's pose when it was taken.
struct MovingCamera<'e, F: FrameSource> {
    frames: &'e mut F,
    /// The arm's joints at each tick so far (s since the carry began).
    poses: Vec<(f64, JointVector)>,
    handed: std::sync::mpsc::Sender<Taken>,
    last_look_s: f64,
}

impl<F: FrameSource> MovingCamera<'_, F> {
    /// One tick of the carry: its pose kept, and a look every [`MOVING_LOOK_EVERY_S`].
    fn tick(&mut self, s: &TrackingSample) {
        let q = s.measured.unwrap_or_else(|| s.planned.q.into());
        self.poses.push((s.t, q));
        if s.t - self.last_look_s >= MOVING_LOOK_EVERY_S - 1e-9 && self.take(s.t) {
            self.last_look_s = s.t;
        }
    }

    /// At `at` s into the carry, hand on the ready frame if it was taken during the carry,
    /// with the arm's joints when it was; whether one was.
    fn take(&mut self, at: f64) -> bool {
        let Some((frame, age)) = self.frames.ready_frame() else {
            return false;
        };
        let taken_s = at - age.as_secs_f64();
        let nearest = self
            .poses
            .iter()
            .min_by(|a, b| (a.0 - taken_s).abs().total_cmp(&(b.0 - taken_s).abs()));
        let Some(&(_, q)) = nearest.filter(|_| taken_s >= 0.0) else {
            return false;
        };
        let truth = self.frames.truth();
        self.handed
            .send(Taken {
                frame,
                taken_s,
                q,
                truth,
            })
            .is_ok()
    }
}

/// What judges the frames of a carry, beside the control loop.
struct MovingJudge<'e> {
    perception: &'e Perception,
    model: &'e ArmModel,
    /// Where the carried ball was taken from (robot frame, mm).
    place: Vector3<f64>,
    /// Where a ball could be sorted from (robot frame, mm).
    places: &'e [Vector3<f64>],
    /// When the carry began (arm time, s).
    began: f64,
}

/// A frame of a carry judged: the look, the event that tells it, and which places it had in
/// view.
struct Judged {
    look: MovingLook,
    told: SortEvent,
    places_in_view: Vec<bool>,
}

impl MovingJudge<'_> {
    /// The look a frame of the carry makes, and the event that tells it: the balls it shows
    /// where the arm, as it stood when the frame was taken, hid none.
    fn judge(&self, taken: Taken) -> Judged {
        let began = std::time::Instant::now();
        let (located, _) = self.perception.look(&taken.frame);
        let hidden = |p: &Vector3<f64>| {
            self.perception
                .hides(self.model, &taken.q, std::slice::from_ref(p))
        };
        let seen: Vec<Located> = located.into_iter().filter(|b| !hidden(&b.robot)).collect();
        let t = self.began + taken.taken_s;
        let look = MovingLook {
            t,
            seen: seen.clone(),
            place_in_view: !hidden(&self.place),
        };
        let told = SortEvent::Looked {
            t,
            frame: taken.frame,
            seen,
            perception_ms: began.elapsed().as_secs_f64() * 1e3,
            truth: taken.truth,
        };
        Judged {
            look,
            told,
            places_in_view: self.places.iter().map(|p| !hidden(p)).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn judged(in_view: Vec<bool>, balls: &[(f64, f64)]) -> Judged {
        let seen: Vec<Located> = balls
            .iter()
            .map(|&(x, y)| Located {
                color: "red".into(),
                pixel: Vector2::zeros(),
                radius_px: 20.0,
                robot: Vector3::new(x, y, 12.0),
                color_from_frame: false,
            })
            .collect();
        let look = MovingLook {
            t: 0.0,
            seen: seen.clone(),
            place_in_view: true,
        };
        let told = SortEvent::Looked {
            t: 0.0,
            frame: RgbImage::new(1, 1),
            seen,
            perception_ms: 0.0,
            truth: Vec::new(),
        };
        Judged {
            look,
            told,
            places_in_view: in_view,
        }
    }

    #[test]
    fn a_place_is_seen_empty_only_in_view_and_far_from_every_ball_a_look_saw() {
        let places = [
            Vector3::new(100.0, 0.0, 12.0),
            Vector3::new(150.0, 0.0, 12.0),
            Vector3::new(100.0, 80.0, 12.0),
        ];
        // The first look had the first two places in view and a ball 20 mm from the second;
        // the last had only the third (the arm hid the rest).
        let looks = [
            judged(vec![true, true, false], &[(170.0, 0.0)]),
            judged(vec![false, false, true], &[]),
        ];
        assert_eq!(seen_empty(&places, &looks), [true, false, true]);
        // No look: nothing is known empty.
        assert_eq!(seen_empty(&places, &[]), [false, false, false]);
    }
}

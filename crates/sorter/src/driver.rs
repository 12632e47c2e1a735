//! Runs the state machine: executes each state's entry actions with the arm and the camera,
//! and feeds back what happened. Every transition is logged with its reason.

use hephaestus_vision::BallColor;
use std::time::Duration;

use hephaestus_arm::{Arm, ArmError, MoveReport};
use hephaestus_kinematics::JointVector;
use hephaestus_link::{ArmLink, SharedClock};
use hephaestus_motion::{Trajectory, WaypointTrajectory};
use image::RgbImage;
use nalgebra::Vector3;

use crate::config::SorterConfig;
use crate::machine::{Action, Event, Outcome, Passage, State, transition};
use crate::perception::{Located, Perception};

/// Where frames come from: a webcam, or the simulator's camera.
pub trait FrameSource {
    /// Why a frame could not be had (the source's own error, its kind kept).
    type Error: std::error::Error + Send + Sync + 'static;

    /// The newest frame, taken after this call.
    fn frame(&mut self) -> Result<RgbImage, Self::Error>;

    /// What the scene really holds as of the last frame (colour, centre in the robot frame),
    /// where that is known: the simulator knows; a webcam does not.
    fn truth(&self) -> Vec<(BallColor, Vector3<f64>)> {
        Vec::new()
    }
}

/// What a sort does, as it happens, for a recording or plots. Times are arm time (s) from the
/// start of the sort.
#[derive(Debug, Clone)]
pub enum SortEvent {
    /// The state machine moved on.
    Transition(Transition),
    /// A move that started at `t`; its samples' times count from there.
    Moved {
        /// Arm time it started (s).
        t: f64,
        /// What it did.
        report: MoveReport,
    },
    /// The gripper was commanded.
    Gripper {
        /// Arm time (s).
        t: f64,
        /// Closed (or opened).
        closed: bool,
    },
    /// A frame, what perception made of it (and how long that took), and the truth if known.
    Looked {
        /// Arm time (s).
        t: f64,
        /// The frame.
        frame: RgbImage,
        /// The balls located in it.
        seen: Vec<Located>,
        /// How long perception took (ms, wall clock).
        perception_ms: f64,
        /// Where the balls really are, where known.
        truth: Vec<(BallColor, Vector3<f64>)>,
    },
}

/// Receives [`SortEvent`]s. Implementations must be cheap: they run in the control loop, so a
/// recorder hands events to a thread of its own (as the `Sender` implementation does).
pub trait Observer {
    /// Take one event.
    fn observe(&mut self, event: SortEvent);
}

/// No observer.
impl Observer for () {
    fn observe(&mut self, _: SortEvent) {}
}

/// Keep every event (for plots after the sort).
impl Observer for Vec<SortEvent> {
    fn observe(&mut self, event: SortEvent) {
        self.push(event);
    }
}

/// An observer lent out.
impl<O: Observer + ?Sized> Observer for &mut O {
    fn observe(&mut self, event: SortEvent) {
        (**self).observe(event);
    }
}

/// Two observers, each told everything.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn observe(&mut self, event: SortEvent) {
        self.0.observe(event.clone());
        self.1.observe(event);
    }
}

/// An observer that may be absent.
impl<O: Observer> Observer for Option<O> {
    fn observe(&mut self, event: SortEvent) {
        if let Some(o) = self {
            o.observe(event);
        }
    }
}

/// Hand every event to another thread; a receiver that has gone away is ignored.
impl Observer for std::sync::mpsc::Sender<SortEvent> {
    fn observe(&mut self, event: SortEvent) {
        let _ = self.send(event);
    }
}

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
}

/// One ball as the sorter saw it, from its log alone (all there is on the real arm).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LoggedBall {
    /// Its colour.
    pub color: BallColor,
    /// Where it was first seen (robot frame, mm).
    pub start_mm: [f64; 2],
    /// The bin it was dropped into.
    pub bin: Option<BallColor>,
    /// In its own bin.
    pub sorted: bool,
    /// Skipped because the arm cannot reach it: not a failure of the sort.
    pub out_of_reach: bool,
    /// Grasps tried.
    pub attempts: u32,
    /// Why it was not sorted.
    pub error: Option<String>,
    /// Arm time when it was done with (s).
    pub t_s: f64,
}

impl SortLog {
    /// Every ball the sorter finished with, in order.
    pub fn balls(&self) -> Vec<LoggedBall> {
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
                LoggedBall {
                    color: target.color.clone(),
                    start_mm: [target.first_seen.x, target.first_seen.y],
                    sorted: bin.is_some(),
                    bin,
                    out_of_reach,
                    attempts: target.attempts + 1,
                    error,
                    t_s: *t,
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
        self.final_state == State::Done && self.balls().iter().all(|b| b.sorted || b.out_of_reach)
    }
}

/// A state that runs longer than this (arm time) is a fault.
const STATE_LIMIT: Duration = Duration::from_secs(60);

/// How far a tool target may be moved, towards or away from the base's axis, to bring it inside
/// the joint limits: a ball located at the very edge of the reach is still grasped (the fingers
/// close over more than this), one truly out of reach is still refused.
pub const REACH_SLACK_MM: f64 = 1.5;

/// Joint angles (seeded by `seed`) that put the tool at `x`, or at `x` moved by
/// [`REACH_SLACK_MM`] in or out along the base's radius when the kinematics refuse `x` itself;
/// the first refusal when neither helps.
fn solve_within_slack<L: ArmLink>(
    arm: &Arm<L>,
    x: &Vector3<f64>,
    seed: &JointVector,
) -> Result<JointVector, ArmError> {
    let solve = |x: &Vector3<f64>| arm.model().solve_ik(x, seed, &arm.settings.solver).map(|s| s.q);
    let refused = match solve(x) {
        Err(e) => ArmError::Ik(e),
        Ok(q) => return Ok(q),
    };
    let radial = Vector3::new(x.x, x.y, 0.0);
    let Some(out) = radial.try_normalize(1e-9) else {
        return Err(refused);
    };
    [x - out * REACH_SLACK_MM, x + out * REACH_SLACK_MM]
        .iter()
        .find_map(|nudged| solve(nudged).ok())
        .ok_or(refused)
}

/// [`Arm::move_cp`] to `x`, or, when the kinematics refuse it, to `x` moved by
/// [`REACH_SLACK_MM`] in or out along the base's radius; the first refusal when neither helps.
pub fn move_within_slack<L: ArmLink>(arm: &mut Arm<L>, x: &Vector3<f64>) -> Result<MoveReport, ArmError> {
    let seed = arm.measured_jp()?;
    let q = solve_within_slack(arm, x, &seed)?;
    arm.move_jp(&q)
}

/// The lowest the tool may pass over the table on a move between poses (mm): a held ball's
/// bottom (12 mm below the tool) then clears the bins' 30 mm walls and the balls on the board.
pub const SAFE_HEIGHT_MM: f64 = 55.0;

/// How far the tool may stray from the vertical through a ball while it is lower than the
/// point above the ball (mm): the moves from rest to rest a flowing one replaces (straight in
/// joint space, so not quite straight down) stray up to 3.4 mm over the board (243 ball
/// positions 10 mm apart), and a flowing path may stray as far, but little more.
pub const CORRIDOR_MM: f64 = 4.0;

impl Passage {
    /// Whether `traj` keeps to the corridor over the ball (on the segment between the ball and
    /// the point above it) and, past that point, to the safe height where asked.
    fn allows(&self, model: &hephaestus_kinematics::ArmModel, traj: &WaypointTrajectory<3>, dt: f64) -> bool {
        let top = self.points.first().map_or(f64::INFINITY, |p| p.z) - 0.5;
        let times = traj.waypoint_times();
        let above_at = times.get(1).copied().unwrap_or(0.0);
        // A pick ends at the ball; a carry begins there.
        let picks = self.points.last() == Some(&self.ball);
        let near_ball = |t: f64| {
            if picks {
                t >= times[times.len() - 2]
            } else {
                t <= above_at
            }
        };
        let ticks = (traj.duration() / dt).ceil() as usize;
        (0..=ticks).all(|k| {
            let t = (k as f64 * dt).min(traj.duration());
            let tool = model.forward(&traj.sample(t).q.into());
            let in_corridor =
                !near_ball(t) || tool.z >= top || (tool.xy() - self.ball.xy()).norm() <= CORRIDOR_MM;
            let clear = !self.clear || t <= above_at || tool.z >= SAFE_HEIGHT_MM;
            // Nothing on a passage is lower than the ball: a pick must not overshoot into the table.
            in_corridor && clear && tool.z >= self.ball.z - 1.0
        })
    }

    /// Joint velocities to pass the via points of `chain` (joint angles of the points, after
    /// the start `from`) with: straight down onto the ball (or up from it) at the point above
    /// it, along the bisector of the legs in and out at any other; the speed the slower
    /// neighbouring leg averages from rest to rest, scaled to 90 % of the joint limits where it
    /// would exceed them. `None` for a chain with no via point or a via at a singular pose.
    fn via_velocities(
        &self,
        model: &hephaestus_kinematics::ArmModel,
        kind: hephaestus_motion::PolynomialKind,
        from: &JointVector,
        chain: &[JointVector],
    ) -> Option<Vec<JointVector>> {
        let joints: Vec<JointVector> = std::iter::once(*from).chain(chain.iter().copied()).collect();
        let arrays: Vec<[f64; 3]> = joints.iter().map(|&q| q.into()).collect();
        let limits = hephaestus_motion::arm_limits(model);
        let times = WaypointTrajectory::rest_to_rest_times(kind, &arrays, &limits).ok()?;
        let tool: Vec<Vector3<f64>> = joints.iter().map(|q| model.forward(q)).collect();
        let picks = self.points.last() == Some(&self.ball);
        (1..joints.len() - 1)
            .map(|k| {
                let (inbound, outbound) = (tool[k] - tool[k - 1], tool[k + 1] - tool[k]);
                let speed = (inbound.norm() / (times[k] - times[k - 1]))
                    .min(outbound.norm() / (times[k + 1] - times[k]));
                let direction = if k == 1 {
                    Vector3::z() * if picks { -1.0 } else { 1.0 }
                } else {
                    (inbound.try_normalize(1e-9)? + outbound.try_normalize(1e-9)?).try_normalize(1e-9)?
                };
                let qd = model.jacobian(&joints[k]).try_inverse()? * direction * speed;
                let worst = (0..3)
                    .map(|i| qd[i].abs() / model.joints()[i].max_velocity)
                    .fold(0.0, f64::max);
                Some(if worst > 0.9 { qd * (0.9 / worst) } else { qd })
            })
            .collect()
    }
}

/// Move the tool along `passage`: one flowing move when its path keeps to the passage's
/// corridor and safe height (with home added before the last point when the direct path is
/// too low), else one move to each point, stopping at each (and by way of home when the last
/// leg would be low): the moves made, in order. A point out of reach is refused before
/// anything moves.
pub fn move_through<L: ArmLink>(
    arm: &mut Arm<L>,
    passage: &Passage,
    home: &Vector3<f64>,
) -> Result<Vec<MoveReport>, ArmError> {
    let Some((last, vias)) = passage.points.split_last() else {
        return Ok(Vec::new());
    };
    let from = arm.measured_jp()?;
    let mut seed = from;
    let mut qs = Vec::with_capacity(passage.points.len() + 1);
    for x in &passage.points {
        seed = solve_within_slack(arm, x, &seed)?;
        qs.push(seed);
    }
    let mut candidates = vec![qs.clone()];
    if passage.clear {
        let by_home = solve_within_slack(arm, home, &from)?;
        let mut q = qs.clone();
        q.insert(q.len() - 1, by_home);
        candidates.push(q);
    }
    let dt = 1.0 / arm.settings.rate_hz;
    for chain in candidates {
        let tool_flow = passage.via_velocities(arm.model(), arm.settings.kind, &from, &chain);
        for velocities in [tool_flow.as_deref(), None] {
            // A plan the limits refuse mid-blend is not an error: the stopping moves are the way.
            if let Ok(traj) = arm.plan_through(&chain, velocities)
                && passage.allows(arm.model(), &traj, dt)
            {
                return Ok(vec![arm.follow_through(&traj)?]);
            }
        }
    }
    let mut moves = Vec::new();
    for x in vias {
        moves.push(move_within_slack(arm, x)?);
    }
    if passage.clear {
        moves.extend(move_clear(arm, last, home)?);
    } else {
        moves.push(move_within_slack(arm, last)?);
    }
    Ok(moves)
}

/// [`move_within_slack`] to `x` straight in joint space when the tool stays above
/// [`SAFE_HEIGHT_MM`] all the way (the path a joint-space move follows), else by way of `home`:
/// the moves made, in order.
pub fn move_clear<L: ArmLink>(
    arm: &mut Arm<L>,
    x: &Vector3<f64>,
    home: &Vector3<f64>,
) -> Result<Vec<MoveReport>, ArmError> {
    let from = arm.measured_jp()?;
    // An unreachable `x` is refused by the move itself, as a plain move's would be.
    let low = solve_within_slack(arm, x, &from).is_ok_and(|q| {
        (0..=20).any(|k| {
            let q = from + (q - from) * (k as f64 / 20.0);
            arm.model().forward(&q).z < SAFE_HEIGHT_MM
        })
    });
    let mut moves = Vec::new();
    if low {
        moves.push(move_within_slack(arm, home)?);
    }
    moves.push(move_within_slack(arm, x)?);
    Ok(moves)
}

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
    run_observed(arm, eyes, perception, cfg, &mut ())
}

/// [`run`], telling `observer` everything that happens.
pub fn run_observed<L: ArmLink, F: FrameSource>(
    arm: &mut Arm<L>,
    eyes: &mut F,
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
        };
    }
    let poses = Poses {
        look: JointVector::from(cfg.look_deg.map(f64::to_radians)),
        home: Vector3::from(cfg.home_mm),
    };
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
    let mut sight = Sight::default();
    loop {
        let now = |clock: &SharedClock| (clock.now() - start).as_secs_f64();
        let t = now(&clock);
        tracing::info!(from = state.name(), to = step.state.name(), t, "{}", step.why);
        let logged = Transition {
            t,
            from: state.name(),
            to: step.state.name(),
            why: step.why.clone(),
            decides_a_ball: step.outcome.is_some(),
        };
        observer.observe(SortEvent::Transition(logged.clone()));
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
        let mut event = perform(
            arm,
            eyes,
            perception,
            &poses,
            &step.actions,
            start,
            observer,
            &mut sight,
        );
        log.looks = sight.looks;
        // A state's own failure stands; otherwise a state or a sort over time is a timeout.
        let late = clock.now() - entered > STATE_LIMIT
            || clock.now() - start > Duration::from_secs_f64(cfg.timeout_s);
        if late && matches!(event, Event::ActionsDone | Event::Seen(_)) {
            event = Event::Timeout;
        }
        step = transition(&state, &event, cfg, &skipped);
    }
    log.final_state = state;
    log
}

/// What the looks so far have given: how many, and the last one's balls.
#[derive(Default)]
struct Sight {
    looks: usize,
    last_seen: Vec<Located>,
}

/// The two poses the sort returns to: folded out of view to look, and home.
struct Poses {
    look: JointVector,
    home: Vector3<f64>,
}

/// Run a state's `actions` in order, telling `observer`; the event they end in: the balls the
/// last look saw, or the first refusal or fault (which ends them). Times count from `start`.
#[allow(clippy::too_many_arguments)] // the driver's parts, lent for one state
fn perform<L: ArmLink, F: FrameSource>(
    arm: &mut Arm<L>,
    eyes: &mut F,
    perception: &Perception,
    poses: &Poses,
    actions: &[Action],
    start: Duration,
    observer: &mut dyn Observer,
    sight: &mut Sight,
) -> Event {
    let clock = arm.clock().clone();
    let mut seen: Option<Vec<Located>> = None;
    for action in actions {
        // A stop asked for between moves (a wait, a look) ends the sort as one during a move.
        if let Err(e) = arm.check_interrupt() {
            return Event::Fault(e.to_string());
        }
        let t = (clock.now() - start).as_secs_f64();
        let mut moved = |t: f64, r: MoveReport| observer.observe(SortEvent::Moved { t, report: r });
        let result: Result<(), ArmError> = match action {
            Action::MoveToLook => arm.move_jp(&poses.look).map(|r| moved(t, r)),
            Action::ClearView(ball) => {
                let balls: Vec<Vector3<f64>> = std::iter::once(*ball)
                    .chain(sight.last_seen.iter().map(|b| b.robot))
                    .collect();
                match arm.measured_jp() {
                    Ok(q) if !perception.hides(arm.model(), &q, &balls) => Ok(()),
                    Ok(_) => arm.move_jp(&poses.look).map(|r| moved(t, r)),
                    Err(e) => Err(e),
                }
            }
            Action::MoveTo(x) => move_within_slack(arm, x).map(|r| moved(t, r)),
            Action::MoveThrough(passage) => move_through(arm, passage, &poses.home).map(|reports| {
                // One move, or two by way of home: each told at the time it began.
                let mut at = t;
                for r in reports {
                    let next = at + r.elapsed_s;
                    moved(at, r);
                    at = next;
                }
            }),
            Action::OpenGripper | Action::CloseGripper => {
                let closed = matches!(action, Action::CloseGripper);
                let r = if closed {
                    arm.close_gripper()
                } else {
                    arm.open_gripper()
                };
                observer.observe(SortEvent::Gripper { t, closed });
                r
            }
            Action::Wait(s) => {
                clock.sleep_until(clock.now() + Duration::from_secs_f64(*s));
                Ok(())
            }
            Action::Look => {
                sight.looks += 1;
                let frame = match eyes.frame() {
                    Ok(frame) => frame,
                    Err(e) => return Event::Fault(format!("camera: {e}")),
                };
                let began = std::time::Instant::now();
                let located = perception.locate(&frame);
                let perception_ms = began.elapsed().as_secs_f64() * 1e3;
                observer.observe(SortEvent::Looked {
                    t,
                    frame,
                    seen: located.clone(),
                    perception_ms,
                    truth: eyes.truth(),
                });
                sight.last_seen.clone_from(&located);
                seen = Some(located);
                Ok(())
            }
        };
        if let Err(e) = result {
            return if is_refusal(&e) {
                Event::Refused(e.to_string())
            } else {
                Event::Fault(e.to_string())
            };
        }
    }
    seen.map_or(Event::ActionsDone, Event::Seen)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::Target;

    fn target(color: &str, x: f64, attempts: u32) -> Target {
        Target {
            color: color.into(),
            position: Vector3::new(x, 1.0, 12.0),
            first_seen: Vector3::new(x, 2.0, 12.0),
            attempts,
        }
    }

    fn log(outcomes: Vec<Outcome>, final_state: State) -> SortLog {
        SortLog {
            outcomes: outcomes
                .into_iter()
                .enumerate()
                .map(|(i, o)| (i as f64 * 10.0, o))
                .collect(),
            transitions: Vec::new(),
            final_state,
            looks: 0,
        }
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
        assert!(!b[1].sorted && b[1].out_of_reach && b[1].error.as_deref() == Some("out of reach by 40 mm"));
        assert_eq!(b[1].t_s, 10.0);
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
}

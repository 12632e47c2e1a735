//! The arm as a whole (the paper's `HParm`): the kinematic model, a joint-space link and the
//! motion planner together. Task-space and joint-space moves planned as quintics with durations
//! from the joint limits, followed at a fixed rate with an arrival check; tracking and link
//! faults end in a safe stop. Homing and joint-offset calibration.
//!
//! Knows nothing of balls or cameras; talks to hardware only through [`ArmLink`], so the
//! emulated firmware plugs in unchanged.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use hephaestus_kinematics::{ArmModel, BelowFloor, FLOOR_SLACK_MM, JointVector};
use hephaestus_link::{ArmLink, GripperOpening, LinkError, SharedClock, StopPolicy};
use hephaestus_motion::{
    FastestTrajectory, MotionError, MotionState, PolynomialTrajectory, TaskLine, Trajectory,
    WaypointTrajectory, arm_limits,
};
use nalgebra::Vector3;

mod error;
mod settings;

pub use error::ArmError;
pub use settings::{ArmSettings, DEFAULT_LEAD_S, DEFAULT_SMOOTHING_S, Profile};

/// Steps a move's path is read at to be followed along it as fast as the limits allow (s).
const PATH_STEP_S: f64 = 0.002;

/// The tool's speed on a straight move near the table (mm/s), its shortest duration (s), and
/// the spacing of its IK points (mm).
const LINE_SPEED_MM_S: f64 = 60.0;
const LINE_MIN_S: f64 = 0.5;
const LINE_STEP_MM: f64 = 5.0;

/// One tick of a followed move: time since its start, planned and (if read) measured angles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingSample {
    /// Time since the move started (s).
    pub t: f64,
    /// The trajectory's state at that time.
    pub planned: MotionState<3>,
    /// The measured angles, when they were read.
    pub measured: Option<JointVector>,
}

/// What a move did.
#[derive(Debug, Clone, PartialEq)]
pub struct MoveReport {
    /// Where the move went (rad).
    pub goal: JointVector,
    /// Planned duration (s).
    pub planned_s: f64,
    /// From the first setpoint to arrival (s).
    pub elapsed_s: f64,
    /// Largest joint error at arrival (rad).
    pub final_error: f64,
    /// When the move passed its via points, without stopping (s from its start; none for a
    /// move from rest to rest).
    pub via_s: Vec<f64>,
    /// Every tick of the move.
    pub samples: Vec<TrackingSample>,
}

/// The arm: model + link + planner.
pub struct Arm<L: ArmLink> {
    model: ArmModel,
    link: L,
    clock: SharedClock,
    /// How moves are planned, followed and checked.
    pub settings: ArmSettings,
    stopped: Option<ArmError>,
    interrupt: Option<Arc<AtomicBool>>,
}

impl<L: ArmLink> Arm<L> {
    /// An arm of `model` driven through `link`, timed by `clock`.
    pub fn new(model: ArmModel, link: L, clock: SharedClock, settings: ArmSettings) -> Self {
        Arm {
            model,
            link,
            clock,
            settings,
            stopped: None,
            interrupt: None,
        }
    }

    /// Stop every move when `flag` is set (a signal handler sets it): checked at every control
    /// tick and by [`Arm::check_interrupt`].
    pub fn stop_on(&mut self, flag: Arc<AtomicBool>) {
        self.interrupt = Some(flag);
    }

    /// When the stop flag is set: command the measured position as the setpoint (the arm holds
    /// where it is, whatever move was under way), stop, and say so. Once stopped, it stays
    /// stopped.
    pub fn check_interrupt(&mut self) -> Result<(), ArmError> {
        if !self.interrupt.as_ref().is_some_and(|f| f.load(Ordering::SeqCst)) {
            return Ok(());
        }
        if self.stopped.is_none() {
            // Best effort: a link that fails now leaves the arm where its last setpoint was.
            if let Ok(js) = self.link.measured_js() {
                let _ = self.link.servo_jp(&js.position);
            }
            if self.settings.on_stop == StopPolicy::Release
                && let Err(e) = self.link.release()
            {
                tracing::warn!("the torque stays on: {e}");
            }
            return Err(self.safe_stop(ArmError::Interrupted));
        }
        Err(ArmError::Interrupted)
    }

    /// The kinematic model.
    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    /// The link, for commands the arm does not wrap.
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    /// The clock moves are timed by.
    pub fn clock(&self) -> &SharedClock {
        &self.clock
    }

    fn ready(&self) -> Result<(), ArmError> {
        match &self.stopped {
            Some(why) => Err(ArmError::Stopped(Box::new(why.clone()))),
            None => Ok(()),
        }
    }

    /// Stop commanding motion: record why, and refuse every move from now on.
    fn safe_stop(&mut self, e: ArmError) -> ArmError {
        tracing::error!("safe stop: {e}");
        self.stopped = Some(e.clone());
        e
    }

    fn link_call<T>(&mut self, f: impl FnOnce(&mut L) -> Result<T, LinkError>) -> Result<T, ArmError> {
        f(&mut self.link).map_err(|e| self.safe_stop(ArmError::Link(e)))
    }

    /// Joint angles (model space, rad).
    pub fn measured_jp(&mut self) -> Result<JointVector, ArmError> {
        let js = self.link_call(|l| l.measured_js())?;
        Ok(self.model.from_actuator(&js.position))
    }

    /// Tool position (mm) through FK of the measured joints.
    pub fn measured_cp(&mut self) -> Result<Vector3<f64>, ArmError> {
        let q = self.measured_jp()?;
        Ok(self.model.forward(&q))
    }

    fn check_limits(&self, q: &JointVector) -> Result<(), ArmError> {
        Ok(self.model.check_limits(q)?)
    }

    /// Move to joint angles `q` along a quintic from where the arm is, as fast as the joint
    /// limits allow, and wait for arrival.
    pub fn move_jp(&mut self, q: &JointVector) -> Result<MoveReport, ArmError> {
        self.move_jp_in(q, None)
    }

    /// [`Arm::move_jp`] taking `duration` s when given: refused when that is faster than the
    /// joints' speed and acceleration limits allow.
    pub fn move_jp_in(&mut self, q: &JointVector, duration: Option<f64>) -> Result<MoveReport, ArmError> {
        self.ready()?;
        self.check_limits(q)?;
        let start = self.measured_jp()?;
        // Measured a hair past a limit (servo noise at a limit) is at the limit.
        let start = self.model.clamp_to_limits(&start);
        let (from, to) = (
            MotionState::at_rest(start.into()),
            MotionState::at_rest((*q).into()),
        );
        let fastest =
            PolynomialTrajectory::within_limits(self.settings.kind, &from, &to, &arm_limits(&self.model))?;
        let traj = match duration {
            None => {
                return match self.along_fastest(&fastest) {
                    Some((retimed, _)) => self.follow(&retimed),
                    None => self.follow(&fastest),
                };
            }
            Some(d) if d + 1e-9 < fastest.duration() => {
                return Err(ArmError::Motion(MotionError::TooFast {
                    duration: d,
                    shortest: fastest.duration(),
                }));
            }
            Some(d) => PolynomialTrajectory::new(self.settings.kind, &from, &to, d)?,
        };
        self.follow(&traj)
    }

    /// The flowing trajectory from where the arm is (at rest) through the joint angles
    /// `points` (rad), stopping only at the last: the via points (all but the last) passed with
    /// the joint velocities `via_velocities` (rad/s, one each), or, when `None`, blended from
    /// the neighbouring segments; each segment as fast as the joint limits allow with them.
    /// Refused, before anything moves, when a point or any instant of the motion between them
    /// (sampled every control tick) is outside the joint limits.
    pub fn plan_through(
        &mut self,
        points: &[JointVector],
        via_velocities: Option<&[JointVector]>,
    ) -> Result<WaypointTrajectory<3>, ArmError> {
        self.ready()?;
        for q in points {
            self.check_limits(q)?;
        }
        let start = self.measured_jp()?;
        let start = self.model.clamp_to_limits(&start);
        let chain: Vec<[f64; 3]> = std::iter::once(start)
            .chain(points.iter().copied())
            .map(Into::into)
            .collect();
        let limits = arm_limits(&self.model);
        let traj = match via_velocities {
            None => WaypointTrajectory::through(self.settings.kind, &chain, &limits)?,
            Some(v) => {
                let rest = std::iter::once([0.0; 3]);
                let velocities: Vec<[f64; 3]> = rest
                    .clone()
                    .chain(v.iter().map(|&v| v.into()))
                    .chain(rest)
                    .collect();
                WaypointTrajectory::through_with_velocities(self.settings.kind, &chain, &velocities, &limits)?
            }
        };
        // Blending can carry a joint past a waypoint near its limit.
        let period = 1.0 / self.settings.rate_hz;
        let ticks = (traj.duration() / period).ceil() as usize;
        for k in 0..=ticks {
            self.check_limits(&traj.sample(k as f64 * period).q.into())?;
        }
        Ok(traj)
    }

    /// The trajectory from where the arm is (at rest) through the joint angles `points` (rad)
    /// at `times` (s from now, strictly increasing, the first after 0), as a ROS
    /// `JointTrajectory` asks: velocities blended at the via points, at rest at the last.
    /// Refused, before anything moves, when a point or any instant between them is outside the
    /// joint limits, or a segment needs more speed or acceleration than a joint has.
    pub fn plan_timed(
        &mut self,
        points: &[JointVector],
        times: &[f64],
    ) -> Result<WaypointTrajectory<3>, ArmError> {
        self.ready()?;
        for q in points {
            self.check_limits(q)?;
        }
        let start = self.measured_jp()?;
        let start = self.model.clamp_to_limits(&start);
        let chain: Vec<[f64; 3]> = std::iter::once(start)
            .chain(points.iter().copied())
            .map(Into::into)
            .collect();
        let times: Vec<f64> = std::iter::once(0.0).chain(times.iter().copied()).collect();
        let limits = arm_limits(&self.model);
        let traj = WaypointTrajectory::through_timed_within(self.settings.kind, &chain, &times, &limits)?;
        let period = 1.0 / self.settings.rate_hz;
        let ticks = (traj.duration() / period).ceil() as usize;
        for k in 0..=ticks {
            self.check_limits(&traj.sample((k as f64 * period).min(traj.duration())).q.into())?;
        }
        Ok(traj)
    }

    /// Follow a trajectory from [`Arm::plan_through`]; the report names when it passed each
    /// via point.
    pub fn follow_through(&mut self, traj: &WaypointTrajectory<3>) -> Result<MoveReport, ArmError> {
        self.follow_through_watched(traj, &mut |_| {})
    }

    /// [`Arm::follow_through`], telling `watch` of every tick as it is sent (see
    /// [`Arm::follow_watched`]).
    pub fn follow_through_watched(
        &mut self,
        traj: &WaypointTrajectory<3>,
        watch: &mut dyn FnMut(&TrackingSample),
    ) -> Result<MoveReport, ArmError> {
        let times = traj.waypoint_times();
        let vias = &times[1..times.len().saturating_sub(1)];
        if let Some((retimed, arc)) = self.along_fastest(traj) {
            let mut report = self.follow_watched(&retimed, watch)?;
            // The arc length `traj` had come at each via's time, where the retimed move is then.
            let steps = (arc.len() - 1) as f64;
            report.via_s = vias
                .iter()
                .map(|&t| {
                    let k = (t / traj.duration().max(1e-12) * steps).round().clamp(0.0, steps);
                    retimed.time_at(arc[k as usize])
                })
                .collect();
            return Ok(report);
        }
        let mut report = self.follow_watched(traj, watch)?;
        report.via_s = vias.to_vec();
        Ok(report)
    }

    /// Follow a trajectory from [`Arm::plan_timed`] as its caller timed it, whatever the
    /// [`Profile`]; the report names when it passed each via point.
    pub fn follow_timed(&mut self, traj: &WaypointTrajectory<3>) -> Result<MoveReport, ArmError> {
        let times = traj.waypoint_times();
        let mut report = self.follow(traj)?;
        report.via_s = times[1..times.len().saturating_sub(1)].to_vec();
        Ok(report)
    }

    /// `traj`'s path followed as [`Profile::Fastest`] asks, and the arc length (rad) `traj` has
    /// come at equal steps of its time, its start to its end; none with [`Profile::Polynomial`]
    /// (or a path that cannot be so followed, which keeps its own time law).
    fn along_fastest(&self, traj: &impl Trajectory<3>) -> Option<(FastestTrajectory<3>, Vec<f64>)> {
        let Profile::Fastest { smoothing_s } = self.settings.profile else {
            return None;
        };
        let steps = ((traj.duration() / PATH_STEP_S).ceil() as usize).clamp(2, 4000);
        let path: Vec<[f64; 3]> = (0..=steps)
            .map(|k| traj.sample(traj.duration() * k as f64 / steps as f64).q)
            .collect();
        let mut along = vec![0.0];
        for w in path.windows(2) {
            let d = (0..3).map(|j| (w[1][j] - w[0][j]).powi(2)).sum::<f64>().sqrt();
            along.push(along.last().copied().unwrap_or(0.0) + d);
        }
        let retimed = FastestTrajectory::along(&path, &arm_limits(&self.model), smoothing_s)?;
        Some((retimed, along))
    }

    /// Move the tool to `x` (mm): IK seeded by the present pose, then [`Arm::move_jp`]; where
    /// that joint-space path would dip below the table (a target on it), along the straight
    /// line instead, which keeps between the start's height and the target's.
    pub fn move_cp(&mut self, x: &Vector3<f64>) -> Result<MoveReport, ArmError> {
        self.ready()?;
        self.model.check_floor(x)?;
        let seed = self.measured_jp()?;
        let q = self.model.solve_ik(x, &seed, &self.settings.solver)?.q;
        match self.move_jp(&q) {
            Err(ArmError::BelowTable(_)) => {
                let distance = (x - self.model.forward(&seed)).norm();
                let duration = (distance / LINE_SPEED_MM_S).max(LINE_MIN_S);
                let samples = ((distance / LINE_STEP_MM).ceil() as usize).clamp(8, 80);
                self.move_line(x, Duration::from_secs_f64(duration), samples)
            }
            moved => moved,
        }
    }

    /// Move the tool along the straight line to `x` over `duration`.
    pub fn move_line(
        &mut self,
        x: &Vector3<f64>,
        duration: Duration,
        samples: usize,
    ) -> Result<MoveReport, ArmError> {
        self.ready()?;
        // Measured a hair past a limit (servo noise at a limit) is at the limit.
        let measured = self.measured_jp()?;
        let q = self.model.clamp_to_limits(&measured);
        let from = self.model.forward(&q);
        let line = TaskLine::new(from, *x, duration.as_secs_f64())?;
        let traj = line.joint_trajectory(&self.model, &q, samples, &self.settings.solver)?;
        self.follow(&traj)
    }

    /// Refuse `traj` when the tool would pass below the table at any control tick: below the
    /// floor, or (from a start already below it) lower than where it starts.
    fn check_above_table(&self, traj: &impl Trajectory<3>) -> Result<(), ArmError> {
        let period = 1.0 / self.settings.rate_hz;
        let ticks = (traj.duration() / period).ceil() as usize;
        let tool_at = |t: f64| self.model.forward(&traj.sample(t).q.into());
        let floor = self.model.floor_z().min(tool_at(0.0).z);
        for k in 0..=ticks {
            let p = tool_at((k as f64 * period).min(traj.duration()));
            if p.z < floor - FLOOR_SLACK_MM {
                return Err(ArmError::BelowTable(BelowFloor {
                    z_mm: p.z,
                    floor_mm: self.model.floor_z(),
                }));
            }
        }
        Ok(())
    }

    /// Stream `traj` at the configured rate, then wait for arrival at its end. Refused before
    /// anything moves when it would take the tool below the table.
    pub fn follow(&mut self, traj: &impl Trajectory<3>) -> Result<MoveReport, ArmError> {
        self.follow_watched(traj, &mut |_| {})
    }

    /// [`Arm::follow`], telling `watch` of every tick once its setpoint is sent (and the joints
    /// read, when they are): a caller takes a look while the arm moves. What `watch` does
    /// delays the next tick no further than its own time (the ticks keep to the move's clock),
    /// so it must be brief.
    pub fn follow_watched(
        &mut self,
        traj: &impl Trajectory<3>,
        watch: &mut dyn FnMut(&TrackingSample),
    ) -> Result<MoveReport, ArmError> {
        self.ready()?;
        self.check_above_table(traj)?;
        let period = Duration::from_secs_f64(1.0 / self.settings.rate_hz);
        let t0 = self.clock.now();
        let duration = traj.duration();
        let goal: JointVector = traj.sample(duration).q.into();
        let mut samples = Vec::with_capacity((duration * self.settings.rate_hz) as usize + 2);
        let mut k = 0u32;
        loop {
            let t = (period * k).as_secs_f64().min(duration);
            self.clock.sleep_until(t0 + Duration::from_secs_f64(t));
            self.check_interrupt()?;
            let planned = traj.sample(t);
            let q: JointVector = planned.q.into();
            let commanded = if self.settings.lead_s > 0.0 {
                let ahead = q + JointVector::from(planned.qd) * self.settings.lead_s;
                self.model.clamp_to_limits(&ahead)
            } else {
                q
            };
            let actuator = self.model.to_actuator(&commanded);
            self.link_call(|l| l.servo_jp(&actuator))?;
            let measured = if self.settings.record_measured {
                Some(self.measured_jp()?)
            } else {
                None
            };
            if let Some(m) = measured {
                self.check_tracking(&q, &m)?;
            }
            let sample = TrackingSample { t, planned, measured };
            watch(&sample);
            samples.push(sample);
            if t >= duration {
                break;
            }
            k += 1;
        }
        let (elapsed, final_error) = self.await_arrival(&goal, t0 + Duration::from_secs_f64(duration))?;
        Ok(MoveReport {
            goal,
            planned_s: duration,
            elapsed_s: (elapsed - t0).as_secs_f64(),
            final_error,
            via_s: Vec::new(),
            samples,
        })
    }

    fn check_tracking(&mut self, planned: &JointVector, measured: &JointVector) -> Result<(), ArmError> {
        let (joint, error) = worst_joint(planned, measured);
        if error > self.settings.tracking_limit {
            let name = self.model.joints()[joint].name.clone();
            return Err(self.safe_stop(ArmError::Tracking { joint, name, error }));
        }
        Ok(())
    }

    /// Wait until every joint stays within tolerance of `goal` for the settle time.
    fn await_arrival(&mut self, goal: &JointVector, end: Duration) -> Result<(Duration, f64), ArmError> {
        let period = Duration::from_secs_f64(1.0 / self.settings.rate_hz);
        let mut inside_since: Option<Duration> = None;
        loop {
            self.check_interrupt()?;
            let now = self.clock.now();
            let m = self.measured_jp()?;
            let (joint, error) = worst_joint(goal, &m);
            if error <= self.settings.arrival_tolerance {
                let since = *inside_since.get_or_insert(now);
                if now - since >= self.settings.settle_time {
                    return Ok((now, error));
                }
            } else {
                inside_since = None;
                if now >= end + self.settings.arrival_timeout {
                    let name = self.model.joints()[joint].name.clone();
                    return Err(self.safe_stop(ArmError::NotArrived {
                        joint,
                        name,
                        error,
                        after: now - end,
                    }));
                }
            }
            self.clock.sleep_until(now + period);
        }
    }

    /// Go to the firmware's calibration (homing) pose.
    pub fn home(&mut self) -> Result<MoveReport, ArmError> {
        let q = self.model.homing_pose();
        self.move_jp(&q)
    }

    /// Set the gripper's opening (0 closed … 180 open).
    pub fn set_gripper(&mut self, opening: GripperOpening) -> Result<(), ArmError> {
        self.ready()?;
        self.check_interrupt()?;
        self.link_call(|l| l.set_gripper(opening))
    }

    /// Open the gripper fully.
    pub fn open_gripper(&mut self) -> Result<(), ArmError> {
        self.set_gripper(GripperOpening::OPEN)
    }

    /// Close the gripper fully.
    pub fn close_gripper(&mut self) -> Result<(), ArmError> {
        self.set_gripper(GripperOpening::CLOSED)
    }

    /// With the arm held at a known pose `known` (model angles, e.g. the homing pose), the
    /// actuator offsets that make the model read `known` there: offset = actuator − direction·q.
    /// The paper re-homed by hand and corrected drifting offsets in code; this measures them.
    pub fn measure_offsets(&mut self, known: &JointVector, readings: usize) -> Result<JointVector, ArmError> {
        let n = readings.max(1);
        let mut sum = JointVector::zeros();
        for _ in 0..n {
            sum += self.link_call(|l| l.measured_js())?.position;
            let now = self.clock.now();
            self.clock.sleep_until(now + Duration::from_millis(10));
        }
        let actuator = sum / n as f64;
        let joints = self.model.joints();
        Ok(JointVector::from_fn(|i, _| {
            actuator[i] - joints[i].actuator_direction * known[i]
        }))
    }
}

/// The joint with the largest |a − b|, and that difference.
fn worst_joint(a: &JointVector, b: &JointVector) -> (usize, f64) {
    (0..3)
        .map(|i| (i, (a[i] - b[i]).abs()))
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .unwrap_or((0, 0.0))
}

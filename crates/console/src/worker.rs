//! The arm's thread: the one owner of the arm. It takes one order at a time (a jog step, a
//! move, the gripper, a lesson, a sort), reads the arm between orders, and publishes every
//! reading a move takes through a watched link, so the page follows the arm as it moves. A
//! STOP sets the arm's stop flag directly (not behind the order being carried out): the move
//! under way holds where it is at its next control tick, and the arm is opened again.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::time::Duration;

use hephaestus_arm::Arm;
use hephaestus_bench::{BenchError, Jog, Taught};
use hephaestus_config::Config;
use hephaestus_kinematics::units::degrees;
use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_link::{ArmLink, GripperOpening, Interpolation, JointState, LinkError, LinkSpec};
use hephaestus_serve::Reply;
use hephaestus_sorter::Perception;
use nalgebra::Vector3;

use crate::SharedConfig;
use crate::api::json_reply;
use crate::calibrate::Calibrating;
use crate::camera::Frames;
use crate::error::ApiError;
use crate::state::{Published, SortWatch};
use crate::wire::{GripperSet, Reconnected, SortStarted};

/// How often the arm is read between orders.
const IDLE_READ: Duration = Duration::from_millis(20);

/// What a client asks the arm to do.
#[derive(Debug, Clone)]
pub(crate) enum Job {
    Jog(Jog),
    Move(Vector3<f64>),
    Gripper(bool),
    Teach(Taught),
    Sort,
    /// Through joint angles (rad) at times from now (s): a ROS `JointTrajectory`.
    Follow {
        points: Vec<JointVector>,
        times: Vec<f64>,
    },
    /// A new connection to the arm (after a fault's safe stop, which holds until then).
    Reconnect,
    /// The board's place (and the joints' zero) calibrated by the camera watching a held ball.
    ByCamera(hephaestus_bench::ArmByCameraOptions),
}

impl Job {
    fn name(&self) -> &'static str {
        match self {
            Job::Jog(_) => "jog",
            Job::Move(_) => "move",
            Job::Gripper(_) => "gripper",
            Job::Teach(_) => "teach",
            Job::Sort => "sort",
            Job::Follow { .. } => "joint_trajectory",
            Job::Reconnect => "reconnect",
            Job::ByCamera(_) => "arm_by_camera",
        }
    }
}

/// A job and where its answer goes.
pub(crate) struct Order {
    pub(crate) job: Job,
    pub(crate) answer: Sender<Result<Reply, ApiError>>,
}

/// The link with every reading and command published as it happens (and recorded, when the
/// console records).
pub(crate) struct Watched {
    inner: Box<dyn ArmLink>,
    model: ArmModel,
    published: Arc<Published>,
    live: hephaestus_ros2::Live,
}

impl Watched {
    fn seen(&self, js: &JointState) {
        let q = self.model.from_actuator(&js.position);
        if self.live.is_recording() {
            // Joint velocities are the actuators' with the model's signs.
            let qd = self.model.from_actuator(&js.velocity) - self.model.from_actuator(&JointVector::zeros());
            self.live.joints(q, qd);
        }
        let frames = self.model.frames(&q);
        let tool = frames.tool().translation.vector.into();
        let chain = std::iter::once([0.0; 3])
            .chain(frames.0.iter().map(|f| f.translation.vector.into()))
            .collect();
        let moving = js.velocity.iter().any(|v| degrees(v.abs()) > 0.5);
        self.published.update(|s| {
            s.joints_deg = q.map(degrees).into();
            s.tool_mm = tool;
            s.chain_mm = chain;
            s.moving = moving;
        });
    }
}

impl ArmLink for Watched {
    fn servo_jp(&mut self, q: &JointVector) -> Result<(), LinkError> {
        self.inner.servo_jp(q)?;
        let model_q = self.model.from_actuator(q);
        self.published
            .update(|s| s.setpoint_deg = model_q.map(degrees).into());
        Ok(())
    }

    fn interpolate_jp(
        &mut self,
        q: &JointVector,
        duration: Duration,
        mode: Interpolation,
    ) -> Result<(), LinkError> {
        self.inner.interpolate_jp(q, duration, mode)
    }

    fn measured_js(&mut self) -> Result<JointState, LinkError> {
        let js = self.inner.measured_js()?;
        self.seen(&js);
        Ok(js)
    }

    fn setpoint_js(&mut self) -> Result<JointState, LinkError> {
        self.inner.setpoint_js()
    }

    fn goal_js(&mut self) -> Result<JointVector, LinkError> {
        self.inner.goal_js()
    }

    fn set_gripper(&mut self, opening: GripperOpening) -> Result<(), LinkError> {
        self.inner.set_gripper(opening)?;
        self.live.gripper(opening == GripperOpening::CLOSED);
        let said = if opening == GripperOpening::CLOSED {
            "closed"
        } else {
            "open"
        };
        self.published.update(|s| s.gripper = Some(said));
        Ok(())
    }

    fn release(&mut self) -> Result<(), LinkError> {
        self.inner.release()
    }
}

/// What the arm's thread works with.
pub(crate) struct Worker {
    pub(crate) config: SharedConfig,
    pub(crate) config_path: Option<PathBuf>,
    pub(crate) link: LinkSpec,
    pub(crate) stop: Arc<AtomicBool>,
    pub(crate) shutdown: Arc<AtomicBool>,
    pub(crate) published: Arc<Published>,
    pub(crate) frames: Option<Frames>,
    pub(crate) calibrating: Arc<std::sync::Mutex<Calibrating>>,
    pub(crate) working: Arc<AtomicBool>,
    /// The last sort's pictures (PNG), by name.
    pub(crate) plots: crate::state::Plots,
    /// The console's recording, if it records.
    pub(crate) live: hephaestus_ros2::Live,
    /// The simulated bench's hands, which put a ball into the gripper when asked.
    pub(crate) hands: Option<Arc<dyn crate::Hands>>,
}

/// The arm behind `link`, watched.
pub(crate) fn open(
    config: &Config,
    link: &LinkSpec,
    stop: &Arc<AtomicBool>,
    published: &Arc<Published>,
    live: &hephaestus_ros2::Live,
) -> Result<Arm<Watched>, BenchError> {
    let model = config.arm_model()?;
    hephaestus_bench::open_arm_through(config, link, Some(stop.clone()), |inner| Watched {
        inner,
        model,
        published: published.clone(),
        live: live.clone(),
    })
}

impl Worker {
    /// The configuration as it is now (a file edit may have changed it since the last order).
    fn config(&self) -> Config {
        // A thread that panicked holding it left the last configuration whole.
        self.config.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// A new connection to the arm.
    fn reopen(&self) -> Result<Arm<Watched>, BenchError> {
        open(
            &self.config(),
            &self.link,
            &self.stop,
            &self.published,
            &self.live,
        )
    }

    /// Carry out orders until the console shuts down; then hold the arm where it is.
    pub(crate) fn run(self, mut arm: Arm<Watched>, orders: Receiver<Order>) {
        loop {
            if self.shutdown.load(Ordering::SeqCst) {
                self.stop.store(true, Ordering::SeqCst);
                let _ = arm.check_interrupt();
                return;
            }
            match orders.recv_timeout(IDLE_READ) {
                Ok(order) => {
                    let name = order.job.name();
                    self.published.update(|s| s.busy = Some(name));
                    let answer = self.carry_out(&mut arm, order.job, &order.answer);
                    self.published.update(|s| {
                        s.busy = None;
                        s.last_error = answer.as_ref().err().map(ToString::to_string);
                    });
                    self.working.store(false, Ordering::SeqCst);
                    let _ = order.answer.send(answer);
                }
                // Read between orders; a link that fails now is said once, as it happens.
                Err(RecvTimeoutError::Timeout) => {
                    if let Err(e) = arm.measured_jp() {
                        let said = ApiError::Arm(e).to_string();
                        let fresh = self
                            .published
                            .now()
                            .is_some_and(|s| s.last_error.as_ref() != Some(&said));
                        if fresh {
                            self.published.update(|s| s.last_error = Some(said));
                        }
                    }
                }
                Err(RecvTimeoutError::Disconnected) => return,
            }
            // A stop was asked for (a move ended by it, or pressed while idle): the arm holds
            // where it is; the next order goes through a new connection.
            if self.stop.load(Ordering::SeqCst) && !self.shutdown.load(Ordering::SeqCst) {
                let _ = arm.check_interrupt();
                self.stop.store(false, Ordering::SeqCst);
                match self.reopen() {
                    Ok(again) => arm = again,
                    Err(e) => self
                        .published
                        .say(format!("the arm could not be opened again: {e}")),
                }
            }
        }
    }

    fn carry_out(
        &self,
        arm: &mut Arm<Watched>,
        job: Job,
        answer: &Sender<Result<Reply, ApiError>>,
    ) -> Result<Reply, ApiError> {
        match job {
            Job::Jog(step) => {
                let report = hephaestus_bench::jog(arm, step).map_err(ApiError::Arm)?;
                self.arrived(arm, &report)
            }
            Job::Move(target) => {
                let report = arm.move_cp(&target).map_err(ApiError::Arm)?;
                self.arrived(arm, &report)
            }
            Job::Gripper(closed) => {
                let opening = if closed {
                    GripperOpening::CLOSED
                } else {
                    GripperOpening::OPEN
                };
                arm.set_gripper(opening).map_err(ApiError::Arm)?;
                Ok(json_reply(&GripperSet {
                    gripper: if closed { "closed" } else { "open" },
                }))
            }
            Job::Teach(what) => {
                let Some(path) = &self.config_path else {
                    return Err(ApiError::Unmet(
                        "no configuration file to teach into: start the console with --config FILE",
                    ));
                };
                let lesson = hephaestus_bench::teach(arm, path, &what)?;
                crate::reload(&self.config, path)?;
                self.published
                    .say(format!("taught {}", lesson.to_string().trim_end()));
                Ok(json_reply(&lesson))
            }
            Job::Sort => self.sort(arm, answer),
            Job::Follow { points, times } => {
                let traj = arm.plan_timed(&points, &times).map_err(ApiError::Arm)?;
                let report = arm.follow_timed(&traj).map_err(ApiError::Arm)?;
                self.arrived(arm, &report)
            }
            Job::ByCamera(options) => self.by_camera(arm, &options),
            Job::Reconnect => {
                *arm = self.reopen().map_err(ApiError::Reopen)?;
                self.published
                    .say(format!("a new connection to the arm over {}", self.link));
                Ok(json_reply(&Reconnected { reconnected: true }))
            }
        }
    }

    /// Where a move ended: the tool and the joints, as measured.
    fn arrived(
        &self,
        arm: &mut Arm<Watched>,
        report: &hephaestus_arm::MoveReport,
    ) -> Result<Reply, ApiError> {
        let arrival = hephaestus_bench::arrival(arm, report).map_err(ApiError::Arm)?;
        Ok(json_reply(&arrival))
    }

    /// Run the sorter's one driver on this arm and the console's camera; the client hears at
    /// once that it started, the page follows it through the state.
    fn sort(
        &self,
        arm: &mut Arm<Watched>,
        answer: &Sender<Result<Reply, ApiError>>,
    ) -> Result<Reply, ApiError> {
        let config = self.config();
        let Some(calibration) = self.calibrating.lock().ok().and_then(|c| c.calibration()) else {
            return Err(ApiError::Unmet(
                "the camera is not calibrated: solve the intrinsics and the extrinsics first (Calibration)",
            ));
        };
        hephaestus_bench::check_can_sort(&config, &self.link)?;
        let Some(frames) = &self.frames else {
            return Err(ApiError::NoCamera);
        };
        let detector = frames.detector()?;
        let perception = Perception {
            detector,
            camera: calibration.camera,
            pose: calibration.pose,
            geometry: config.workspace,
        };
        let _ = answer.send(Ok(json_reply(&SortStarted { started: true })));
        self.published.update(|s| {
            s.sort.running = true;
            s.sort.balls.clear();
            s.sort.sorted = 0;
            s.sort.decided = 0;
            s.sort.summary = None;
        });
        self.published.say("sort started".into());
        let mut frames = frames.clone();
        let bins = config
            .sorter
            .bins
            .iter()
            .map(|b| [b.drop_mm[0], b.drop_mm[1]])
            .collect();
        let mut watch = SortWatch {
            published: &self.published,
            bins,
            classes: perception.detector.config().classes.clone(),
            live: self.live.clone(),
        };
        let mut plots = hephaestus_viz::SortPlots::default();
        let report = hephaestus_sorter::sort(
            arm,
            &mut frames,
            &perception,
            &config.sorter,
            &mut (&mut watch, &mut plots),
        );
        let names = self.keep_pictures(&plots, &config, arm.model(), &perception.detector);
        let summary = match &report.stop_reason {
            Some(why) => format!("stopped: {why}; {} of {} sorted", report.sorted, report.total),
            None => format!("sorted {} of {}", report.sorted, report.total),
        };
        self.published.say(summary.clone());
        self.published.update(|s| {
            s.sort.running = false;
            s.sort.summary = Some(summary);
            s.sort.plots = names;
        });
        // Its answer was given as it started.
        Ok(Reply::bytes(204, "application/json", Vec::new()))
    }

    /// Calibrate the arm by the camera: the ball put in by the bench's hands (or held already),
    /// the fit written into the configuration file and used from now on when every sighting
    /// keeps to it; said on the page as it goes.
    fn by_camera(
        &self,
        arm: &mut Arm<Watched>,
        options: &hephaestus_bench::ArmByCameraOptions,
    ) -> Result<Reply, ApiError> {
        let config = self.config();
        let Some(calibration) = self.calibrating.lock().ok().and_then(|c| c.calibration()) else {
            return Err(ApiError::Unmet(
                "the camera is not calibrated: solve the intrinsics and the extrinsics first (Calibration)",
            ));
        };
        let Some(path) = self.config_path.clone() else {
            return Err(ApiError::Unmet(
                "no configuration file to write the fit into: start the console with --config FILE",
            ));
        };
        let Some(frames) = &self.frames else {
            return Err(ApiError::NoCamera);
        };
        let mut frames = frames.clone();
        let mut take = || {
            use hephaestus_sorter::FrameSource;
            frames
                .frame()
                .map_err(|e| BenchError::ArmByCamera(format!("the camera: {e}")))
        };
        let hands = self.hands.clone();
        let mut ready = || hands.as_ref().is_some_and(|h| h.put_in_gripper(&options.color));
        let mut say = |line: &str| self.published.say(line.to_owned());
        let mut result = hephaestus_bench::arm_by_camera_on(
            arm,
            &mut take,
            &config,
            calibration,
            options,
            &mut say,
            &mut ready,
        )?;
        if result.within_bound() {
            hephaestus_bench::write_fit(&path, &mut result)?;
            crate::reload(&self.config, &path)?;
        }
        let said = result.to_string();
        let summary: Vec<&str> = said.lines().filter(|l| !l.starts_with("pose ")).collect();
        self.published.say(summary.join("; "));
        Ok(json_reply(&result))
    }

    /// The sort's pictures (the joints, the tool's path, the workspace, the first look), kept
    /// as PNGs for `GET /api/plots/NAME`; their names.
    fn keep_pictures(
        &self,
        plots: &hephaestus_viz::SortPlots,
        config: &Config,
        model: &ArmModel,
        detector: &hephaestus_vision::Detector,
    ) -> Vec<String> {
        let workspace = hephaestus_viz::TopView {
            board: Some((
                crate::calibrate::printed_board(&config.workspace),
                config.workspace.board_to_robot,
            )),
            bins: config.sorter.bins_on_table(),
            ball_radius_mm: config.workspace.ball_radius_mm,
            ..Default::default()
        };
        let pictures = match plots.pictures(model, detector, &workspace) {
            Ok(p) => p,
            Err(e) => {
                self.published
                    .say(format!("the sort's pictures could not be drawn: {e}"));
                return Vec::new();
            }
        };
        let kept: Vec<(String, crate::camera::Encoded)> = pictures
            .iter()
            .filter_map(|(name, image)| Some((name.to_string(), Arc::new(crate::pictures::png(image).ok()?))))
            .collect();
        let names = kept.iter().map(|(n, _)| n.clone()).collect();
        if let Ok(mut store) = self.plots.lock() {
            *store = kept;
        }
        names
    }
}

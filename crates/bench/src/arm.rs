//! The arm at the bench: opened from a link spec, asked where it is, stepped, taught, and its
//! joint offsets measured. Each answer is a value that serialises (the JSON the command line and
//! the console print, angles in degrees) and prints itself.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use hephaestus_arm::{Arm, ArmError, MoveReport};
use hephaestus_config::edit::Setting;
use hephaestus_config::{Config, ConfigError};
use hephaestus_kinematics::units::{deg, degrees};
use hephaestus_link::{ArmLink, LinkSpec, WallClock};
use hephaestus_vision::BallColor;
use serde::Serialize;

use crate::BenchError;

/// The arm behind `link`, as `config` describes it, on the wall clock: every move stops where
/// the arm is once `stop` is set (then `[link] on_stop` applies).
pub fn open_arm(
    config: &Config,
    link: &LinkSpec,
    stop: Option<Arc<AtomicBool>>,
) -> Result<Arm<Box<dyn ArmLink>>, BenchError> {
    open_arm_through(config, link, stop, |opened| opened)
}

/// [`open_arm`] with the opened link wrapped by `wrap` first (the console watches every
/// reading a move takes through it).
pub fn open_arm_through<L: ArmLink>(
    config: &Config,
    link: &LinkSpec,
    stop: Option<Arc<AtomicBool>>,
    wrap: impl FnOnce(Box<dyn ArmLink>) -> L,
) -> Result<Arm<L>, BenchError> {
    let model = config.arm_model()?;
    let opened = wrap(link.open(&config.link, model.actuator_limits())?);
    let mut arm = Arm::new(model, opened, Arc::new(WallClock::new()), Default::default());
    arm.settings.on_stop = config.link.on_stop;
    if let Some(flag) = stop {
        arm.stop_on(flag);
    }
    Ok(arm)
}

/// Where the arm is and where it is going.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArmState {
    /// Measured joint angles (°).
    pub q_deg: [f64; 3],
    /// The tool's position (robot frame, mm).
    pub position_mm: [f64; 3],
    /// Measured joint velocities (°/s).
    pub velocity_deg_s: [f64; 3],
    /// The joint setpoint the controller follows now (°).
    pub setpoint_deg: [f64; 3],
    /// Where the current move ends (°).
    pub goal_deg: [f64; 3],
}

impl fmt::Display for ArmState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (q, p) = (self.q_deg, self.position_mm);
        writeln!(
            f,
            "q = ({:.2}°, {:.2}°, {:.2}°), tool at ({:.1}, {:.1}, {:.1}) mm",
            q[0], q[1], q[2], p[0], p[1], p[2]
        )
    }
}

/// The arm's state, read from its link.
pub fn state<L: ArmLink>(arm: &mut Arm<L>) -> Result<ArmState, BenchError> {
    let js = arm.link_mut().measured_js()?;
    let setpoint = arm.link_mut().setpoint_js()?;
    let goal = arm.link_mut().goal_js()?;
    let model = arm.model();
    let q = model.from_actuator(&js.position);
    let p = model.forward(&q);
    Ok(ArmState {
        q_deg: deg(q),
        position_mm: p.into(),
        velocity_deg_s: deg(js.velocity),
        setpoint_deg: deg(model.from_actuator(&setpoint.position)),
        goal_deg: deg(model.from_actuator(&goal)),
    })
}

/// Where a move ended, and how it went.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Arrival {
    /// Measured joint angles on arrival (°).
    pub q_deg: [f64; 3],
    /// The tool's position on arrival (mm).
    pub position_mm: [f64; 3],
    /// The move's goal (°).
    pub goal_deg: [f64; 3],
    /// Planned duration (s).
    pub planned_s: f64,
    /// From the first setpoint to arrival (s).
    pub elapsed_s: f64,
    /// Largest joint error at arrival (°).
    pub final_error_deg: f64,
}

impl fmt::Display for Arrival {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.position_mm;
        writeln!(
            f,
            "arrived in {:.2} s (planned {:.2} s), error {:.2}°, tool at ({:.1}, {:.1}, {:.1}) mm",
            self.elapsed_s, self.planned_s, self.final_error_deg, p[0], p[1], p[2]
        )
    }
}

/// The arrival of the move `report` describes, with where the arm measures itself now.
pub fn arrival<L: ArmLink>(arm: &mut Arm<L>, report: &MoveReport) -> Result<Arrival, ArmError> {
    let q = arm.measured_jp()?;
    Ok(Arrival {
        q_deg: deg(q),
        position_mm: arm.model().forward(&q).into(),
        goal_deg: deg(report.goal),
        planned_s: report.planned_s,
        elapsed_s: report.elapsed_s,
        final_error_deg: degrees(report.final_error),
    })
}

/// How far inside the joints' limits a taught pose is stored (rad): half a degree.
const TEACH_MARGIN_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// The joint angles once the arm is still: readings 50 ms apart until two agree within a tenth
/// of a degree (at most 2 s; then the last), so a pose taught right after a move is not one
/// read on the way.
fn settled_pose<L: ArmLink>(arm: &mut Arm<L>) -> Result<hephaestus_kinematics::JointVector, ArmError> {
    let still = 0.1 * std::f64::consts::PI / 180.0;
    let mut last = arm.measured_jp()?;
    for _ in 0..40 {
        let clock = arm.clock();
        clock.sleep_until(clock.now() + std::time::Duration::from_millis(50));
        let now = arm.measured_jp()?;
        if (now - last).amax() <= still {
            return Ok(now);
        }
        last = now;
    }
    Ok(last)
}

/// What [`teach`] stores the tool's position as.
#[derive(Debug, Clone, PartialEq)]
pub enum Taught {
    /// `[sorter] home_mm`.
    Home,
    /// The drop point of this colour's bin (a bin is added when there is none).
    Bin(BallColor),
}

/// A position written into a configuration file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Lesson {
    /// The key written, as the file spells it.
    pub key: String,
    /// The tool's position (robot frame, mm).
    pub position_mm: [f64; 3],
    /// The file.
    pub config: PathBuf,
}

impl fmt::Display for Lesson {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.position_mm;
        writeln!(
            f,
            "{} = [{:.2}, {:.2}, {:.2}] written to {}",
            self.key,
            p[0],
            p[1],
            p[2],
            self.config.display()
        )
    }
}

/// Store where the tool is now as `what` in the configuration file at `path`: its comments and
/// layout kept, the whole file checked before it replaces the old one.
pub fn teach<L: ArmLink>(arm: &mut Arm<L>, path: &Path, what: &Taught) -> Result<Lesson, BenchError> {
    let q = settled_pose(arm)?;
    // Stored a little inside the limits: a pose read a hair past one (servo noise at a limit)
    // would be one the loader refuses, and no command could read the file again.
    let model = arm.model();
    let q = model.clamp_within(&q, TEACH_MARGIN_RAD);
    let p = model.forward(&q);
    model.check_floor(&p).map_err(ArmError::from)?;
    let position = [p.x, p.y, p.z];
    let setting = match what {
        Taught::Home => Setting::Home(position),
        Taught::Bin(color) => Setting::BinDrop(color.clone(), position),
    };
    hephaestus_config::edit::write(path, &setting)?;
    Ok(Lesson {
        key: setting.key(),
        position_mm: position,
        config: path.to_owned(),
    })
}

/// Joint offsets measured at the homing pose, and the file they went into.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Offsets {
    /// Each joint's offset (°), as `[arm.joints] offset_deg` holds it.
    pub offsets_deg: [f64; 3],
    /// The configuration written.
    pub out: PathBuf,
}

impl fmt::Display for Offsets {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = self.offsets_deg;
        writeln!(
            f,
            "offsets ({:.2}°, {:.2}°, {:.2}°) written to {}",
            o[0],
            o[1],
            o[2],
            self.out.display()
        )
    }
}

/// With the arm held at its homing pose, measure each joint's offset (50 readings) and write
/// `config` with them to `out`, whole or not at all (a full disk must not leave an empty file
/// that loads as the built-in defaults).
pub fn calibrate_offsets<L: ArmLink>(
    arm: &mut Arm<L>,
    config: &Config,
    out: &Path,
) -> Result<Offsets, BenchError> {
    let known = arm.model().homing_pose();
    let offsets = arm.measure_offsets(&known, 50)?;
    let mut updated = config.clone();
    for (j, o) in updated.arm.joints.iter_mut().zip(offsets.iter()) {
        j.offset_deg = degrees(*o);
    }
    hephaestus_config::files::write_atomic(out, updated.to_commented_toml().as_bytes())
        .map_err(ConfigError::Read)?;
    Ok(Offsets {
        offsets_deg: deg(offsets),
        out: out.to_owned(),
    })
}

/// One jog step: the tool along one of the robot's axes, or one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Jog {
    /// The tool `step_mm` along robot axis `axis` (0 x, 1 y, 2 z; negative steps go back).
    Tool {
        /// 0, 1 or 2.
        axis: usize,
        /// How far (mm).
        step_mm: f64,
    },
    /// Joint `joint` (0-based) by `step_rad`.
    Joint {
        /// 0, 1 or 2.
        joint: usize,
        /// How far (rad).
        step_rad: f64,
    },
}

/// Where a jog step starts: the arm's setpoint (where it was told to be: steps from the
/// measured pose drift with every servo's sag), a little inside the joints' limits (a pose read
/// at a limit must not refuse the step that leaves it).
fn jog_origin<L: ArmLink>(arm: &mut Arm<L>) -> Result<hephaestus_kinematics::JointVector, ArmError> {
    let q = match arm.link_mut().setpoint_js() {
        Ok(js) => arm.model().from_actuator(&js.position),
        Err(_) => arm.measured_jp()?,
    };
    Ok(arm.model().clamp_within(&q, JOG_MARGIN_RAD))
}

/// The tool's speed along a jog step (mm/s), and the shortest step (s).
const JOG_TOOL_SPEED_MM_S: f64 = 40.0;
const JOG_MIN_S: f64 = 0.25;
/// IK points along a jog step's line.
const JOG_LINE_SAMPLES: usize = 12;

/// How far inside the limits a jog starts (rad): a twentieth of a degree.
const JOG_MARGIN_RAD: f64 = 0.05 * std::f64::consts::PI / 180.0;

/// Take one jog step from where the arm was told to be, every move checked against the reach,
/// the joint limits and the table: a refused step ([`ArmError::is_refusal`]) leaves the arm
/// where it was.
pub fn jog<L: ArmLink>(arm: &mut Arm<L>, step: Jog) -> Result<MoveReport, ArmError> {
    let mut q = jog_origin(arm)?;
    match step {
        Jog::Tool { axis, step_mm } => {
            let mut target = arm.model().forward(&q);
            if let Some(x) = target.get_mut(axis) {
                *x += step_mm;
            }
            // Along the axis, in a straight line: a joint-space move between two points on the
            // table would dip below it on the way.
            let duration = (step_mm.abs() / JOG_TOOL_SPEED_MM_S).max(JOG_MIN_S);
            arm.model().check_floor(&target)?;
            arm.move_line(
                &target,
                std::time::Duration::from_secs_f64(duration),
                JOG_LINE_SAMPLES,
            )
        }
        Jog::Joint { joint, step_rad } => {
            if let Some(x) = q.get_mut(joint) {
                *x += step_rad;
            }
            arm.move_jp(&q)
        }
    }
}

//! `calibrate arm-by-camera`: the camera watches a ball held in the gripper while the arm visits
//! poses spread over its reach and the camera's view, and the board's place in the robot's
//! frame (and, if asked, the shoulder's and elbow's zero) is fitted to what it saw
//! ([`crate::arm_fit`]). No ruler, no jogging: a person puts a ball into the open gripper.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use hephaestus_arm::Arm;
use hephaestus_config::Config;
use hephaestus_config::edit::Setting;
use hephaestus_kinematics::JointVector;
use hephaestus_link::{ArmLink, LinkSpec};
use hephaestus_vision::BallColor;
use hephaestus_webcam::CameraSource;
use nalgebra::Vector3;
use serde::Serialize;

mod look;
mod plan;

use look::Watch;
use plan::perception;
pub use plan::{PROBES, plan_poses, probe_poses};

use crate::arm_fit::{ArmFit, FitProblem, fit};
use crate::{BenchError, Calibration, open_arm, open_camera};

/// How the arm is calibrated by the camera.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmByCameraOptions {
    /// How many poses the arm visits (4–40).
    pub poses: usize,
    /// The colour of the ball put in the gripper.
    pub color: BallColor,
    /// Fit the shoulder's and elbow's zero too.
    pub offsets: bool,
    /// Write nothing unless every kept sighting lies within this of the fit (mm).
    pub max_residual_mm: f64,
    /// The ball is in the gripper already (put in and the gripper closed): nothing is asked.
    pub held: bool,
}

/// Clearance kept under the held ball, above the table and the bins' rims (mm).
pub(super) const CLEARANCE_MM: f64 = 20.0;

/// A pose's ball must be seen this far inside the frame's edge (px).
pub(super) const EDGE_MARGIN_PX: f64 = 40.0;

/// The held ball is looked for this far from where the configuration says it is (px): the
/// configuration may be off by a few centimetres, which is what this corrects.
pub(super) const SEARCH_PX: f64 = 110.0;

/// How long the arm stands before the camera looks (the servos settle, the frame is new).
pub(super) const SETTLE: Duration = Duration::from_millis(400);

/// Frames looked at a pose, the ball's centre averaged over those that show it.
pub(super) const LOOKS: usize = 3;

/// How long the gripper takes to close on the ball.
pub(super) const GRIP: Duration = Duration::from_millis(600);

/// A pose of the plan: where the ball's centre will be (robot frame, by the configuration),
/// and the joints that put it there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlannedPose {
    /// The ball's centre (mm).
    pub tool_mm: [f64; 3],
    /// The joints (degrees).
    pub q_deg: [f64; 3],
}

/// What the camera saw at a pose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseLook {
    /// The pose, from 1.
    pub pose: usize,
    /// The ball's centre as the arm read its joints (robot frame by the configuration, mm).
    pub tool_mm: [f64; 3],
    /// Where the camera saw the ball (px), if it did.
    pub pixel: Option<[f64; 2]>,
    /// Its distance from its ray in the fit (mm), if it was seen.
    pub residual_mm: Option<f64>,
    /// Why it is not in the fit, if it is not.
    pub left_out: Option<String>,
}

/// The calibration's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArmByCamera {
    /// Each pose and what was seen there.
    pub poses: Vec<PoseLook>,
    /// The fit.
    pub fit: ArmFit,
    /// The bound every kept residual had to keep to (mm).
    pub max_residual_mm: f64,
    /// The configuration file written, if the fit kept to it and one was written.
    pub written: Option<PathBuf>,
}

impl ArmByCamera {
    /// Every kept sighting lies within the bound.
    pub fn within_bound(&self) -> bool {
        self.fit.worst_kept_mm() <= self.max_residual_mm
    }
}

impl std::fmt::Display for ArmByCamera {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for p in &self.poses {
            let [x, y, z] = p.tool_mm;
            write!(f, "pose {:2} at ({x:6.1}, {y:6.1}, {z:5.1}) mm: ", p.pose)?;
            match (p.residual_mm, &p.left_out) {
                (Some(r), None) => writeln!(f, "residual {r:.2} mm")?,
                (Some(r), Some(why)) => writeln!(f, "left out ({r:.2} mm): {why}")?,
                (None, why) => writeln!(f, "left out: {}", why.as_deref().unwrap_or("not seen"))?,
            }
        }
        let fit = &self.fit;
        let [dx, dy, dz] = fit.board_moved_mm;
        let se = &fit.standard_errors;
        writeln!(
            f,
            "the board: moved ({dx:.2}, {dy:.2}, {dz:.2}) mm and turned {:.2}° from the configuration's (± {:.2} mm, ± {:.2}°)",
            fit.board_turned_deg, se.position_mm, se.rotation_deg
        )?;
        if let (Some(new), Some(change), Some(err)) =
            (fit.offsets_deg, fit.offsets_changed_deg, se.offsets_deg)
        {
            writeln!(
                f,
                "the joints' zero: shoulder {:.2}° ({:+.2}° ± {:.2}°), elbow {:.2}° ({:+.2}° ± {:.2}°); the base's, {:.2}°, cannot be told from the board's yaw and stays",
                new[1], change[1], err[0], new[2], change[2], err[1], new[0]
            )?;
        }
        writeln!(
            f,
            "condition {:.1}; rms {:.2} mm, worst kept {:.2} mm (bound {:.2} mm)",
            fit.condition,
            fit.rms_mm,
            fit.worst_kept_mm(),
            self.max_residual_mm
        )?;
        match &self.written {
            Some(path) => writeln!(
                f,
                "workspace.board_to_robot{} written to {}",
                if fit.offsets_deg.is_some() {
                    " and arm.joints[].offset_deg"
                } else {
                    ""
                },
                path.display()
            ),
            None => writeln!(f, "nothing written"),
        }
    }
}

/// The options a calibration can take: 4–40 poses.
fn check(options: &ArmByCameraOptions) -> Result<(), BenchError> {
    if (4..=40).contains(&options.poses) {
        return Ok(());
    }
    Err(BenchError::ArmByCamera(format!(
        "the poses must be 4–40, not {}",
        options.poses
    )))
}

/// Calibrate the arm by the camera on the real bench: the camera `source` first, then the arm
/// behind `link` (stopped by `stop`), then [`arm_by_camera_on`] them.
#[allow(clippy::too_many_arguments)]
pub fn calibrate_arm_by_camera(
    config: &Config,
    link: &LinkSpec,
    source: &CameraSource,
    calibration: Calibration,
    options: &ArmByCameraOptions,
    stop: Option<Arc<AtomicBool>>,
    say: &mut dyn FnMut(&str),
    ready: &mut dyn FnMut() -> bool,
) -> Result<ArmByCamera, BenchError> {
    check(options)?;
    crate::check_can_sort(config, link)?;
    let mut camera = open_camera(source, calibration.camera.image_size, &config.webcam)?;
    let mut arm = open_arm(config, link, stop)?;
    let mut frames = || camera.frame().map_err(BenchError::from);
    arm_by_camera_on(&mut arm, &mut frames, config, calibration, options, say, ready)
}

/// Calibrate `arm` by the camera whose `frames` come (the newest, taken after each call):
/// unless the options say the ball is held already, the arm goes to the first probe and opens
/// its gripper, `say` asks for a ball of the options' colour and `ready` waits until it is in
/// (false: give up), and the gripper closes; then the arm visits the probes and the poses
/// planned from a first fit to them while the camera watches, and comes back; then the fit.
/// Writes nothing: [`write_fit`] does, when the caller accepts it.
#[allow(clippy::too_many_arguments)]
pub fn arm_by_camera_on<L: ArmLink>(
    arm: &mut Arm<L>,
    frames: &mut dyn FnMut() -> Result<image::RgbImage, BenchError>,
    config: &Config,
    calibration: Calibration,
    options: &ArmByCameraOptions,
    say: &mut dyn FnMut(&str),
    ready: &mut dyn FnMut() -> bool,
) -> Result<ArmByCamera, BenchError> {
    check(options)?;
    let mut probes = probe_poses(config)?;
    probes.truncate(options.poses.min(PROBES));
    let perception = perception(config, &calibration, config.workspace)?;
    let model = arm.model().clone();
    let color = options.color.clone();
    let first = Vector3::from(probes.first().map_or(config.sorter.home_mm, |p| p.tool_mm));
    arm.move_cp(&first)?;
    if !options.held {
        arm.open_gripper()?;
        say(&format!(
            "put a {color} ball into the open gripper (no other {color} ball in view): it closes on it once it is in"
        ));
        if !ready() {
            return Err(BenchError::Interrupted);
        }
        arm.check_interrupt()?;
        arm.close_gripper()?;
        let clock = arm.clock().clone();
        clock.sleep_until(clock.now() + GRIP);
    }
    let mut watch = Watch {
        perception: &perception,
        frames,
        color: color.clone(),
        sightings: Vec::new(),
        seen_at: Vec::new(),
        looks: Vec::new(),
        misses: 0,
    };
    for (k, probe) in probes.iter().enumerate() {
        let [x, y, z] = probe.tool_mm;
        say(&format!(
            "pose {} of {} (a probe): ({x:.1}, {y:.1}, {z:.1}) mm",
            k + 1,
            options.poses
        ));
        watch.visit(arm, probe, None)?;
        if k == 2 && watch.sightings.is_empty() {
            return Err(BenchError::ArmByCamera(format!(
                "no {color} ball seen in the gripper at the first three poses ({}): put one in and start again; nothing written",
                watch
                    .looks
                    .iter()
                    .filter_map(|l| l.left_out.as_deref())
                    .collect::<Vec<_>>()
                    .join("; ")
            )));
        }
    }
    // The rest planned from a first fit to the probes: where the board is, near enough.
    let problem = |model, offsets| FitProblem {
        model,
        camera: &calibration.camera,
        pose: &calibration.pose,
        start: config.workspace.board_to_robot,
        offsets,
        ball_radius_mm: config.workspace.ball_radius_mm,
        table_z_mm: Some(config.arm.min_tool_z_mm),
    };
    let rest = options.poses - probes.len();
    if rest > 0 {
        let first_fit =
            fit(&problem(&model, false), &watch.sightings, options.max_residual_mm).map_err(|e| {
                let missed: Vec<String> = watch
                    .looks
                    .iter()
                    .filter_map(|l| Some(format!("pose {}: {}", l.pose, l.left_out.as_deref()?)))
                    .collect();
                BenchError::ArmByCamera(format!(
                    "the probes: {e} ({}); nothing written",
                    missed.join("; ")
                ))
            })?;
        let mut geometry = config.workspace;
        geometry.board_to_robot = first_fit.board_to_robot;
        let estimate = self::perception(config, &calibration, geometry)?;
        let from = Vector3::from(watch.looks.last().map_or(first.into(), |l| l.tool_mm));
        let taken: Vec<JointVector> = watch.sightings.iter().map(|s| s.q).collect();
        let planned = plan_poses(
            config,
            &calibration,
            first_fit.board_to_robot,
            rest,
            options.offsets,
            &taken,
            from,
        )?;
        let mut last_seen = watch
            .looks
            .iter()
            .rev()
            .find(|l| l.pixel.is_some())
            .map_or(1, |l| l.pose);
        for pose in &planned {
            let [x, y, z] = pose.tool_mm;
            say(&format!(
                "pose {} of {}: ({x:.1}, {y:.1}, {z:.1}) mm",
                watch.looks.len() + 1,
                options.poses
            ));
            if watch.visit(arm, pose, Some(&estimate))? {
                last_seen = watch.looks.len();
            } else if watch.misses >= 2 && !watch.still_held(arm, &watch.looks[last_seen - 1].clone())? {
                return Err(BenchError::ArmByCamera(format!(
                    "the {color} ball is gone from the gripper (seen at pose {last_seen}, not at the two since, nor there again): dropped? nothing written"
                )));
            }
        }
    }
    // Back where the ball went in, for the person to take it.
    arm.move_cp(&first)?;
    say(&format!(
        "done: the {color} ball stays in the gripper until it is opened"
    ));
    let fitted = fit(
        &problem(&model, options.offsets),
        &watch.sightings,
        options.max_residual_mm / 2.0,
    )
    .map_err(|e| BenchError::ArmByCamera(format!("{e}; nothing written")))?;
    let mut looks = watch.looks;
    for (r, &look) in fitted.residuals.iter().zip(&watch.seen_at) {
        looks[look].residual_mm = Some(r.residual_mm);
        looks[look].left_out.clone_from(&r.left_out);
    }
    Ok(ArmByCamera {
        poses: looks,
        fit: fitted,
        max_residual_mm: options.max_residual_mm,
        written: None,
    })
}

/// Write the fit into the configuration file at `path` through the safe edit path (its
/// comments and layout kept, all or nothing): the board's place, and the joints' offsets when
/// they were fitted.
pub fn write_fit(path: &Path, result: &mut ArmByCamera) -> Result<(), BenchError> {
    let mut settings = vec![Setting::BoardToRobot(result.fit.board_to_robot.matrix)];
    settings.extend(result.fit.offsets_deg.map(Setting::JointOffsets));
    hephaestus_config::edit::write_all(path, &settings)?;
    result.written = Some(path.to_owned());
    Ok(())
}

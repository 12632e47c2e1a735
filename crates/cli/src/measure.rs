//! `calibrate board-to-robot`: the user jogs the tool tip onto named board corners; the rigid
//! transform from the board to the robot is fitted to them and written into the configuration.
//! `calibrate arm-by-camera`: the camera watches a held ball instead (`hephaestus-bench`).

use std::path::Path;

use clap::Args;
use hephaestus_camera::BoardToRobot;
use hephaestus_config::Config;
use hephaestus_config::edit::Setting;
use nalgebra::Vector3;
use serde_json::json;

use crate::bench::{arm_failure, open_arm};
use crate::files::{config_to_write, write_setting};
use crate::jog::{JogEnd, KeyMode, jog, where_line};
use crate::output::{CommandResult, Failure, Report, note};
use hephaestus_bench::{Jogger, KEYS};

#[derive(Args)]
pub struct BoardToRobotArgs {
    /// How to reach the arm: udp://HOST:PORT, hid (or hid:/dev/hidrawN), or lx224:PATH.
    #[arg(long, value_name = "LINK")]
    link: hephaestus_link::LinkSpec,
    /// The board's inner corners to touch, as COL,ROW (0,0 is the first corner of the board's
    /// grid); three or more that span the board.
    #[arg(long, num_args = 3.., value_name = "COL,ROW", required = true)]
    corners: Vec<String>,
    /// Jog step for the tool (mm).
    #[arg(long, default_value_t = 5.0, value_parser = crate::units::finite)]
    step_mm: f64,
    /// Refuse a fit with any corner farther than this from the fitted board (mm).
    #[arg(long, default_value_t = 3.0, value_parser = crate::units::finite)]
    max_residual_mm: f64,
}

fn corner(text: &str) -> Result<[u32; 2], Failure> {
    let parse = |v: &str| v.trim().parse::<u32>().ok().filter(|n| *n <= 100);
    match text.split_once(',').map(|(c, r)| (parse(c), parse(r))) {
        Some((Some(c), Some(r))) => Ok([c, r]),
        _ => Err(Failure::BadInput(format!(
            "corner `{text}` is not COL,ROW (whole numbers 0–100)"
        ))),
    }
}

pub fn board_to_robot(config: &Config, config_path: Option<&Path>, a: &BoardToRobotArgs) -> CommandResult {
    let path = config_to_write(config_path, "the fit is written")?;
    let corners: Vec<[u32; 2]> = a.corners.iter().map(|c| corner(c)).collect::<Result<_, _>>()?;
    if !(0.1..=50.0).contains(&a.step_mm) || !(0.1..=100.0).contains(&a.max_residual_mm) {
        return Err(Failure::BadInput(
            "--step-mm must be 0.1–50 and --max-residual-mm 0.1–100".into(),
        ));
    }
    let square = config.workspace.square_mm;
    let mut arm = open_arm(config, &a.link)?;
    let mut keys = Jogger::new(a.step_mm, 1.0);
    let mut touched = Vec::new();
    note(KEYS);
    // Which corner is which: (0, 0) is the first inner corner of the grid, columns along the
    // board's x, rows along its y; where the present fit puts each is a place to start from.
    note(&format!(
        "corner (COL, ROW) is COL×{square} mm along the board's x and ROW×{square} mm along its y from corner (0, 0), the grid's first inner corner"
    ));
    {
        let _keys = KeyMode::enter();
        let mut input = std::io::stdin().lock();
        for &[c, r] in &corners {
            let guess = config.workspace.board_to_robot.apply(&Vector3::new(
                f64::from(c) * square,
                f64::from(r) * square,
                0.0,
            ));
            note(&format!(
                "jog the tool tip onto board corner ({c}, {r}) (now fitted near robot ({:.0}, {:.0}, {:.0}) mm), then press Enter to record it",
                guess.x, guess.y, guess.z
            ));
            if jog(&mut arm, &mut input, &mut keys, true)? != JogEnd::Enter {
                return Err(Failure::Unmet(format!(
                    "stopped after {} of {} corners; nothing written",
                    touched.len(),
                    corners.len()
                )));
            }
            let p = arm.measured_cp().map_err(arm_failure)?;
            note(&format!(
                "corner ({c}, {r}) recorded: {}",
                where_line(&mut arm).map_err(arm_failure)?
            ));
            touched.push(p);
        }
    }
    let fit = BoardToRobot::fit_corners(&corners, &touched, square).map_err(Failure::bad_input)?;
    let (worst, mut human) = (fit.worst_mm(), fit.to_string());
    if worst > a.max_residual_mm {
        return Err(Failure::Partial {
            report: Report::new(json!({ "points": fit.points, "written": false }), human),
            status: 3,
            why: format!(
                "the fit is off by up to {worst:.2} mm (> {} mm): a corner touched or named wrongly? nothing written",
                a.max_residual_mm
            ),
        });
    }
    write_setting(path, &Setting::BoardToRobot(fit.fit.matrix))?;
    human += &format!(
        "workspace.board_to_robot written to {} (largest residual {worst:.2} mm)\n",
        path.display()
    );
    Ok(Report::new(
        json!({ "points": fit.points, "matrix": fit.fit.matrix, "written": true, "config": path }),
        human,
    ))
}

#[derive(Args)]
#[command(group(clap::ArgGroup::new("frames").required(true)))]
pub struct ArmByCameraArgs {
    /// How to reach the arm: udp://HOST:PORT, hid (or hid:/dev/hidrawN), or lx224:PATH.
    #[arg(long, value_name = "LINK")]
    link: hephaestus_link::LinkSpec,
    /// The webcam (V4L2), e.g. /dev/video0.
    #[arg(long, value_name = "/dev/videoN", group = "frames")]
    camera_device: Option<std::path::PathBuf>,
    /// Or a network camera: a JPEG snapshot URL or an MJPEG stream, http://HOST:PORT/PATH.
    #[arg(long, value_name = "URL", group = "frames")]
    camera_url: Option<String>,
    /// The webcam's intrinsics (`hephaestus calibrate intrinsics`).
    #[arg(long, value_name = "camera.toml")]
    camera: std::path::PathBuf,
    /// The board's pose seen from it (`hephaestus calibrate extrinsics`).
    #[arg(long, value_name = "extrinsics.toml")]
    extrinsics: std::path::PathBuf,
    /// How many poses the arm visits.
    #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u8).range(4..=40))]
    poses: u8,
    /// The colour of the ball put in the gripper.
    #[arg(long, default_value = "red")]
    color: hephaestus_vision::BallColor,
    /// Fit the shoulder's and elbow's zero too (the base's cannot be told from the board's yaw).
    #[arg(long)]
    offsets: bool,
    /// Write nothing unless every kept sighting lies within this of the fit (mm).
    #[arg(long, default_value_t = 3.0, value_parser = crate::units::finite)]
    max_residual_mm: f64,
}

pub fn arm_by_camera(config: &Config, config_path: Option<&Path>, a: &ArmByCameraArgs) -> CommandResult {
    let path = config_to_write(config_path, "the fit is written")?;
    if !(0.1..=100.0).contains(&a.max_residual_mm) {
        return Err(Failure::BadInput("--max-residual-mm must be 0.1–100".into()));
    }
    let fail = |e| crate::bench::bench_failure(e, Some(&a.link));
    let calibration = hephaestus_bench::Calibration::load(&a.camera, &a.extrinsics).map_err(fail)?;
    let source = hephaestus_webcam::CameraSource::either(a.camera_device.as_deref(), a.camera_url.as_deref())
        .ok_or_else(|| {
            Failure::BadInput("--camera-device or --camera-url: the camera to look with".into())
        })?;
    let options = hephaestus_bench::ArmByCameraOptions {
        poses: a.poses.into(),
        color: a.color.clone(),
        offsets: a.offsets,
        max_residual_mm: a.max_residual_mm,
        held: false,
    };
    let stop = hephaestus_bench::stop_on_signals();
    let (watched, enter) = (stop.clone(), crate::jog::enter_cues());
    // Enter (or stdin's end) goes on; Ctrl-C meanwhile gives up.
    let mut ready = move || {
        note("press Enter once it is in");
        loop {
            match enter.recv_timeout(std::time::Duration::from_millis(100)) {
                Err(std::sync::mpsc::RecvTimeoutError::Timeout)
                    if !watched.load(std::sync::atomic::Ordering::SeqCst) => {}
                Ok(()) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return true,
                Err(_) => return false,
            }
        }
    };
    let mut r = hephaestus_bench::calibrate_arm_by_camera(
        config,
        &a.link,
        &source,
        calibration,
        &options,
        Some(stop),
        &mut |line| note(line),
        &mut ready,
    )
    .map_err(fail)?;
    if !r.within_bound() {
        let why = format!(
            "a kept sighting is off by {:.2} mm (> {} mm): nothing written",
            r.fit.worst_kept_mm(),
            a.max_residual_mm
        );
        return Err(Failure::Partial {
            report: Report::of(&r)?,
            status: 3,
            why,
        });
    }
    hephaestus_bench::write_fit(path, &mut r).map_err(fail)?;
    Report::of(&r)
}

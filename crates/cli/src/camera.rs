//! `calibrate`, `undistort`, `locate`, and the geometry `detect` adds with a calibration.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand, ValueEnum};
use hephaestus_bench::{BenchError, Intrinsics};
use hephaestus_camera::{
    Camera, CornerParams, Distortion, Extrinsics, PhotoError, PhotoOptions, PoseError, UndistortMap,
    check_square_mm,
};
use hephaestus_config::Config;
use nalgebra::Vector2;
use serde_json::json;

use crate::bench::bench_failure;
use crate::files::{Output, check_outputs, load_image, make_dir, save_image, write_atomic};
use crate::output::{CommandResult, Failure, Report};

#[derive(Subcommand)]
pub enum CalibrateCommand {
    /// Camera intrinsics and distortion from checkerboard photos (files or folders).
    #[command(
        after_help = "Example: hephaestus calibrate intrinsics photos/ --square 25 --model fisheye --out camera.toml --report report/ --json"
    )]
    Intrinsics(IntrinsicsArgs),
    /// The board's pose (camera extrinsics) from one photo.
    #[command(
        after_help = "Example: hephaestus calibrate extrinsics board.png --camera camera.toml --out extrinsics.toml --json"
    )]
    Extrinsics(ExtrinsicsArgs),
    /// Where the board lies in the robot's frame: jog the tool tip onto three or more named
    /// corners; the fitted transform goes into the --config file.
    #[command(
        after_help = "Example: hephaestus --config hephaestus.toml calibrate board-to-robot --link hid --corners 0,0 8,0 4,4"
    )]
    BoardToRobot(crate::measure::BoardToRobotArgs),
    /// Where the board lies in the robot's frame (and, with --offsets, the shoulder's and
    /// elbow's zero), seen by the calibrated camera: a ball in the gripper, the arm visiting
    /// poses; the fit goes into the --config file when every sighting keeps to it.
    #[command(
        after_help = "Example: hephaestus --config hephaestus.toml calibrate arm-by-camera --link hid --camera-device /dev/video0 --camera camera.toml --extrinsics extrinsics.toml --offsets"
    )]
    ArmByCamera(crate::measure::ArmByCameraArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Model {
    Pinhole,
    Fisheye,
    /// Whichever places boards left out of the fit better.
    Auto,
}

#[derive(Args)]
pub struct IntrinsicsArgs {
    /// Images, or folders of images.
    #[arg(required = true)]
    paths: Vec<PathBuf>,
    /// Square size (mm); the configuration's by default.
    #[arg(long, value_parser = crate::units::finite)]
    square: Option<f64>,
    /// Largest inner-corner grid COLSxROWS to accept, or auto for any.
    #[arg(long, default_value = "auto")]
    board: String,
    /// Lens model: fisheye (Kannala–Brandt, k1–k4) for the course's wide webcams, pinhole
    /// (Brown–Conrady, k1 k2 p1 p2 k3), or auto: the one with the lower error on views left out.
    #[arg(long, value_enum, default_value = "fisheye")]
    model: Model,
    /// Write the calibration here (TOML), whole or not at all.
    #[arg(long, value_name = "camera.toml")]
    out: Option<PathBuf>,
    /// Write the error histogram and a view's reprojected corners here.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
}

#[derive(Args)]
pub struct ExtrinsicsArgs {
    image: PathBuf,
    /// The camera's intrinsics (`hephaestus calibrate intrinsics`).
    #[arg(long, value_name = "camera.toml")]
    camera: PathBuf,
    /// Square size (mm); the configuration's by default.
    #[arg(long, value_parser = crate::units::finite)]
    square: Option<f64>,
    /// Write the board's pose here (TOML).
    #[arg(long, value_name = "extrinsics.toml")]
    out: Option<PathBuf>,
}

#[derive(Args)]
pub struct UndistortArgs {
    image: PathBuf,
    /// The camera's intrinsics (`hephaestus calibrate intrinsics`).
    #[arg(long, value_name = "camera.toml")]
    camera: PathBuf,
    /// The undistorted image (.png or .jpg).
    #[arg(long, value_name = "OUT.png")]
    out: PathBuf,
}

#[derive(Args)]
pub struct LocateArgs {
    #[arg(allow_negative_numbers = true, value_parser = crate::units::finite)]
    u: f64,
    #[arg(allow_negative_numbers = true, value_parser = crate::units::finite)]
    v: f64,
    /// The camera's intrinsics (`hephaestus calibrate intrinsics`).
    #[arg(long, value_name = "camera.toml")]
    camera: PathBuf,
    /// The board's pose (`hephaestus calibrate extrinsics`).
    #[arg(long, value_name = "extrinsics.toml")]
    extrinsics: PathBuf,
    /// Height above the board of the point seen at (U, V), e.g. a ball's radius (mm).
    #[arg(long, default_value_t = 0.0, value_parser = crate::units::finite)]
    height: f64,
}

pub fn load_camera(path: &Path) -> Result<Camera, Failure> {
    hephaestus_config::load_camera(path).map_err(Failure::bad_input)
}

pub fn load_extrinsics(path: &Path) -> Result<Extrinsics, Failure> {
    hephaestus_config::load_extrinsics(path).map_err(Failure::bad_input)
}

/// The board's square side: `--square`, else the configuration's.
pub fn square_mm(given: Option<f64>, config: &Config) -> Result<f64, Failure> {
    let square = given.unwrap_or(config.workspace.square_mm);
    check_square_mm("--square", square).map_err(Failure::bad_input)?;
    Ok(square)
}

fn parse_board(spec: &str) -> Result<Option<(usize, usize)>, Failure> {
    if spec == "auto" {
        return Ok(None);
    }
    let (c, r) = crate::units::pair(spec).map_err(|_| {
        Failure::BadInput(format!(
            "--board takes COLSxROWS (inner corners, e.g. 9x4) or auto, not `{spec}`"
        ))
    })?;
    Ok(Some((c.max(r) as usize, c.min(r) as usize)))
}

pub fn calibrate(config: &Config, config_path: Option<&Path>, command: &CalibrateCommand) -> CommandResult {
    match command {
        CalibrateCommand::Intrinsics(a) => intrinsics(config, config_path, a),
        CalibrateCommand::Extrinsics(a) => extrinsics_cmd(config, config_path, a),
        CalibrateCommand::BoardToRobot(a) => crate::measure::board_to_robot(config, config_path, a),
        CalibrateCommand::ArmByCamera(a) => crate::measure::arm_by_camera(config, config_path, a),
    }
}

fn intrinsics(config: &Config, config_path: Option<&Path>, a: &IntrinsicsArgs) -> CommandResult {
    let square = square_mm(a.square, config)?;
    let limit = parse_board(&a.board)?;
    let files = hephaestus_config::files::image_files(&a.paths).map_err(Failure::bad_input)?;
    if files.is_empty() {
        return Err(Failure::BadInput("no images given".into()));
    }
    // The photo folders are inputs too: a report written into one would be read as photos.
    let mut inputs: Vec<&Path> = files.iter().chain(&a.paths).map(PathBuf::as_path).collect();
    inputs.extend(config_path);
    let mut outputs: Vec<Output> = a.out.iter().map(|p| Output::Toml(p)).collect();
    outputs.extend(a.report.iter().map(|p| Output::Dir(p)));
    check_outputs(&inputs, &outputs)?;
    let options = PhotoOptions {
        square_mm: square,
        model: match a.model {
            Model::Pinhole => Distortion::none_pinhole(),
            Model::Fisheye | Model::Auto => Distortion::none_fisheye(),
        },
        choose_model: matches!(a.model, Model::Auto),
        max_grid: limit,
        corners: CornerParams::default(),
    };
    let bar = progress(files.len());
    let calibrated = hephaestus_bench::calibrate_intrinsics(
        &files,
        &options,
        Some(&hephaestus_bench::stop_on_signals()),
        &|| bar.inc(1),
    )
    .map_err(|e| match e {
        BenchError::Photos(PhotoError::Calibration { .. }) => Failure::unmet(e),
        e => bench_failure(e, None),
    })?;
    bar.finish_and_clear();
    // Every picture is drawn before anything is written: a failure leaves no file behind.
    if let Some(dir) = &a.report {
        let pictures = report_pictures(dir, &files, &calibrated, square)?;
        make_dir(dir)?;
        for (path, picture) in &pictures {
            save_image(path, picture)?;
        }
    }
    if let Some(out) = &a.out {
        write_atomic(out, calibrated.camera().to_toml().as_bytes())?;
    }
    Report::of(&calibrated)
}

/// A progress bar over `photos`, drawn when there are more than four.
fn progress(photos: usize) -> indicatif::ProgressBar {
    if photos <= 4 {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(photos as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message("finding corners");
    bar
}

/// The report's pictures: errors.png (every view's error, used or rejected) and
/// reprojection.png (the best view, its corners and their reprojection).
fn report_pictures(
    dir: &Path,
    files: &[PathBuf],
    calibrated: &Intrinsics,
    square: f64,
) -> Result<Vec<(PathBuf, image::RgbImage)>, Failure> {
    let (fit, photos) = (&calibrated.fit, &calibrated.photos);
    let histogram =
        hephaestus_viz::error_histogram(&fit.view_errors(photos, square)).map_err(Failure::unmet)?;
    let mut pictures = vec![(dir.join("errors.png"), histogram.image)];
    if let (Some(i), Some((detected, reprojected))) = (fit.best_view(), fit.best_reprojection(photos, square))
    {
        let drawn = hephaestus_viz::reprojection(&load_image(&files[i])?, &detected, &reprojected)
            .map_err(Failure::unmet)?;
        pictures.push((dir.join("reprojection.png"), drawn.image));
    }
    Ok(pictures)
}

fn extrinsics_cmd(config: &Config, config_path: Option<&Path>, a: &ExtrinsicsArgs) -> CommandResult {
    let square = square_mm(a.square, config)?;
    let outputs: Vec<Output> = a.out.iter().map(|p| Output::Toml(p)).collect();
    let mut inputs = vec![a.image.as_path(), a.camera.as_path()];
    inputs.extend(config_path);
    check_outputs(&inputs, &outputs)?;
    let cam = load_camera(&a.camera)?;
    let e = hephaestus_bench::extrinsics_from_photo(&cam, &a.image, square).map_err(|e| match e {
        BenchError::Extrinsics {
            source: PoseError::SizeMismatch { .. },
            ..
        } => Failure::bad_input(e),
        BenchError::Extrinsics { .. } => Failure::unmet(e),
        e => bench_failure(e, None),
    })?;
    if let Some(out) = &a.out {
        write_atomic(out, toml::to_string(&e).map_err(Failure::bad_input)?.as_bytes())?;
    }
    Report::of(&e)
}

pub fn undistort(a: &UndistortArgs) -> CommandResult {
    check_outputs(&[&a.image, &a.camera], &[Output::Image(&a.out)])?;
    let cam = load_camera(&a.camera)?;
    let img = load_image(&a.image)?;
    // Checked before the map is built: a camera file's size decides its allocation.
    if cam.image_size != [img.width(), img.height()] {
        let [w, h] = cam.image_size;
        return Err(Failure::BadInput(format!(
            "the image is {}×{}, the camera {w}×{h}",
            img.width(),
            img.height()
        )));
    }
    let out = UndistortMap::new(&cam)
        .apply(&img)
        .ok_or_else(|| Failure::Unmet("the undistortion map does not fit the image".into()))?;
    save_image(&a.out, &out)?;
    Ok(Report::new(
        json!({ "out": a.out }),
        format!("wrote {}\n", a.out.display()),
    ))
}

pub fn locate(config: &Config, a: &LocateArgs) -> CommandResult {
    if !(0.0..=1000.0).contains(&a.height) {
        return Err(Failure::BadInput(format!(
            "--height must be 0–1000 mm, got {}",
            a.height
        )));
    }
    let cam = load_camera(&a.camera)?;
    let ext = load_extrinsics(&a.extrinsics)?;
    let pose = ext.pose().map_err(Failure::bad_input)?;
    let (board, robot) = config
        .workspace
        .locate(&cam, &pose, &Vector2::new(a.u, a.v), a.height)
        .ok_or_else(|| {
            Failure::Unmet(format!(
                "the ray through pixel ({}, {}) does not meet the board",
                a.u, a.v
            ))
        })?;
    let human = format!(
        "board ({:.2}, {:.2}) mm → robot ({:.2}, {:.2}, {:.2}) mm\n",
        board.x, board.y, robot.x, robot.y, robot.z
    );
    Ok(Report::new(
        json!({ "board_mm": [board.x, board.y], "robot_mm": [robot.x, robot.y, robot.z] }),
        human,
    ))
}

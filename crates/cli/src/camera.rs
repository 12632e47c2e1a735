//! `calibrate`, `undistort`, `locate`, and the geometry `detect` adds with a calibration.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand, ValueEnum};
use hephaestus_camera::{
    Camera, CornerParams, Distortion, Extrinsics, Photo, PhotoCalibration, PhotoError, PhotoOptions,
    PoseError, UndistortMap, View, board_pose, calibrate_photos, check_square_mm, extrinsics, find_board,
};
use hephaestus_config::Config;
use nalgebra::{Point3, Vector2};
use serde_json::json;

use rayon::prelude::*;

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
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Model {
    Pinhole,
    Fisheye,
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
    #[arg(long, value_enum, default_value = "fisheye")]
    model: Model,
    #[arg(long, value_name = "camera.toml")]
    out: Option<PathBuf>,
    /// Write the error histogram and a view's reprojected corners here.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
}

#[derive(Args)]
pub struct ExtrinsicsArgs {
    image: PathBuf,
    #[arg(long, value_name = "camera.toml")]
    camera: PathBuf,
    /// Square size (mm); the configuration's by default.
    #[arg(long, value_parser = crate::units::finite)]
    square: Option<f64>,
    #[arg(long, value_name = "extrinsics.toml")]
    out: Option<PathBuf>,
}

#[derive(Args)]
pub struct UndistortArgs {
    image: PathBuf,
    #[arg(long, value_name = "camera.toml")]
    camera: PathBuf,
    #[arg(long, value_name = "OUT.png")]
    out: PathBuf,
}

#[derive(Args)]
pub struct LocateArgs {
    #[arg(allow_negative_numbers = true, value_parser = crate::units::finite)]
    u: f64,
    #[arg(allow_negative_numbers = true, value_parser = crate::units::finite)]
    v: f64,
    #[arg(long, value_name = "camera.toml")]
    camera: PathBuf,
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
fn square_mm(given: Option<f64>, config: &Config) -> Result<f64, Failure> {
    let square = given.unwrap_or(config.camera.square_mm);
    check_square_mm("--square", square).map_err(Failure::bad_input)?;
    Ok(square)
}

fn image_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>, Failure> {
    hephaestus_config::files::image_files(paths).map_err(Failure::bad_input)
}

fn parse_board(spec: &str) -> Result<Option<(usize, usize)>, Failure> {
    if spec == "auto" {
        return Ok(None);
    }
    let bad = || {
        Failure::BadInput(format!(
            "--board takes COLSxROWS (inner corners, e.g. 9x4) or auto, not `{spec}`"
        ))
    };
    let (c, r) = spec.split_once(['x', 'X']).ok_or_else(bad)?;
    let (c, r): (usize, usize) = (c.parse().map_err(|_| bad())?, r.parse().map_err(|_| bad())?);
    Ok(Some((c.max(r), c.min(r))))
}

pub fn calibrate(config: &Config, config_path: Option<&Path>, command: &CalibrateCommand) -> CommandResult {
    match command {
        CalibrateCommand::Intrinsics(a) => intrinsics(config, config_path, a),
        CalibrateCommand::Extrinsics(a) => extrinsics_cmd(config, config_path, a),
        CalibrateCommand::BoardToRobot(a) => crate::measure::board_to_robot(config, config_path, a),
    }
}

fn intrinsics(config: &Config, config_path: Option<&Path>, a: &IntrinsicsArgs) -> CommandResult {
    let square = square_mm(a.square, config)?;
    let limit = parse_board(&a.board)?;
    let files = image_files(&a.paths)?;
    if files.is_empty() {
        return Err(Failure::BadInput("no images given".into()));
    }
    let mut inputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    inputs.extend(config_path);
    let mut outputs: Vec<Output> = a.out.iter().map(|p| Output::File(p)).collect();
    outputs.extend(a.report.iter().map(|p| Output::Dir(p)));
    check_outputs(&inputs, &outputs)?;
    let options = PhotoOptions {
        square_mm: square,
        model: match a.model {
            Model::Pinhole => Distortion::none_pinhole(),
            Model::Fisheye => Distortion::none_fisheye(),
        },
        max_grid: limit,
        corners: CornerParams::default(),
    };
    let photos = find_boards(&files, &options)?;
    let result = calibrate_photos(&photos, &options).map_err(|e| match e {
        PhotoError::Calibration { .. } => Failure::unmet(e),
        _ => Failure::bad_input(e),
    })?;
    let (cal, size) = (&result.calibration, result.image_size);
    let cam = cal.camera;
    // Every picture is drawn before anything is written: a failure leaves no file behind.
    if let Some(dir) = &a.report {
        let pictures = report_pictures(dir, &files, &photos, &result, square)?;
        make_dir(dir)?;
        for (path, picture) in &pictures {
            save_image(path, picture)?;
        }
    }
    if let Some(out) = &a.out {
        write_atomic(out, cam.to_toml().as_bytes())?;
    }
    let mut json = serde_json::to_value(cam).map_err(Failure::bad_input)?;
    json["rms_px"] = json!(cal.rms);
    json["std_errors"] = json!(cal.std_errors);
    json["views"] = json!(result.photos);
    let human = format!(
        "{} camera {}×{}: fx {:.2}, fy {:.2}, cx {:.2}, cy {:.2}, distortion {:?}\nRMS {:.3} px over {} views ({} images, board found in {}, {} rejected)\n",
        cam.distortion.name(),
        size[0],
        size[1],
        cam.fx,
        cam.fy,
        cam.cx,
        cam.cy,
        cam.distortion.coefficients(),
        cal.rms,
        result.used.len(),
        photos.len(),
        result.with_board.len(),
        result.with_board.len() - result.used.len()
    );
    Ok(Report::new(json, human))
}

/// Each photo read and searched for the board, with a progress bar when there are many.
fn find_boards(files: &[PathBuf], options: &PhotoOptions) -> Result<Vec<Photo>, Failure> {
    let bar = (files.len() > 4).then(|| {
        let b = indicatif::ProgressBar::new(files.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        b.set_message("finding corners");
        b
    });
    // Decoding and the board search are each photo's own: on every core (in file order).
    let photos = files
        .par_iter()
        .map(|f| {
            let gray = image::DynamicImage::ImageRgb8(load_image(f)?).to_luma8();
            let photo = find_board(f.display().to_string(), &gray, options);
            if let Some(b) = &bar {
                b.inc(1);
            }
            Ok(photo)
        })
        .collect::<Result<Vec<Photo>, Failure>>()?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(photos)
}

/// The report's pictures: errors.png (every view's error, used or rejected) and
/// reprojection.png (the best view, its corners and their reprojection).
fn report_pictures(
    dir: &Path,
    files: &[PathBuf],
    photos: &[Photo],
    result: &PhotoCalibration,
    square: f64,
) -> Result<Vec<(PathBuf, image::RgbImage)>, Failure> {
    let cal = &result.calibration;
    let cam = cal.camera;
    let mut pictures = Vec::new();
    let errors: Vec<(String, f64, bool)> = result
        .with_board
        .iter()
        .filter_map(|&i| {
            let (photo, report) = (&photos[i], &result.photos[i]);
            let d = photo.board.as_ref().ok()?;
            // Rejected views get their error under the final camera, for the histogram.
            let e = report
                .rms_px
                .or_else(|| extrinsics(&cam, &View::from_detection(d, square)).map(|(_, e)| e))?;
            Some((photo.name.clone(), e, report.used))
        })
        .collect();
    let histogram = hephaestus_viz::error_histogram(&errors).map_err(Failure::unmet)?;
    pictures.push((dir.join("errors.png"), histogram.image));
    if let Some((k, _)) = cal.view_rms.iter().enumerate().min_by(|x, y| x.1.total_cmp(y.1)) {
        let i = result.used[k];
        let v = View::from_detection(photos[i].board.as_ref().map_err(Failure::unmet)?, square);
        let pose = cal.poses[k];
        let reproj: Vec<Vector2<f64>> = v
            .board
            .iter()
            .filter_map(|b| cam.project(&(pose * Point3::new(b.x, b.y, 0.0)).coords))
            .collect();
        let img = load_image(&files[i])?;
        let drawn = hephaestus_viz::reprojection(&img, &v.image, &reproj).map_err(Failure::unmet)?;
        pictures.push((dir.join("reprojection.png"), drawn.image));
    }
    Ok(pictures)
}

fn extrinsics_cmd(config: &Config, config_path: Option<&Path>, a: &ExtrinsicsArgs) -> CommandResult {
    let square = square_mm(a.square, config)?;
    let outputs: Vec<Output> = a.out.iter().map(|p| Output::File(p)).collect();
    let mut inputs = vec![a.image.as_path(), a.camera.as_path()];
    inputs.extend(config_path);
    check_outputs(&inputs, &outputs)?;
    let cam = load_camera(&a.camera)?;
    let img = load_image(&a.image)?;
    let gray = image::DynamicImage::ImageRgb8(img).to_luma8();
    let (pose, rms) = board_pose(&cam, &gray, square, &CornerParams::default()).map_err(|e| {
        let why = format!("{}: {e}", a.image.display());
        match e {
            PoseError::SizeMismatch { .. } => Failure::BadInput(why),
            _ => Failure::Unmet(why),
        }
    })?;
    let e = Extrinsics::new(&pose, rms);
    if let Some(out) = &a.out {
        write_atomic(out, toml::to_string(&e).map_err(Failure::bad_input)?.as_bytes())?;
    }
    let c = e.camera_in_board_mm;
    let human = format!(
        "camera at ({:.1}, {:.1}, {:.1}) mm in the board frame, RMS {rms:.3} px\n",
        c[0], c[1], c[2]
    );
    Ok(Report::new(
        serde_json::to_value(e).map_err(Failure::bad_input)?,
        human,
    ))
}

pub fn undistort(a: &UndistortArgs) -> CommandResult {
    check_outputs(&[&a.image, &a.camera], &[Output::Image(&a.out)])?;
    let cam = load_camera(&a.camera)?;
    let img = load_image(&a.image)?;
    let out = UndistortMap::new(&cam).apply(&img).ok_or_else(|| {
        Failure::BadInput(format!(
            "the image is {}×{}, the camera {}×{}",
            img.width(),
            img.height(),
            cam.image_size[0],
            cam.image_size[1]
        ))
    })?;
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
        .camera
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

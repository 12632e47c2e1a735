//! `camera list`: the V4L2 cameras, their formats, sizes and frame rates. `camera capture`:
//! photos from the webcam or a network camera, for calibration (each shot checked for the
//! board as it is taken) or the one photo of the empty workspace.

use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, Subcommand};
use hephaestus_bench::{Pace, Series, Shot};
use hephaestus_camera::{Coverage, PhotoOptions};
use hephaestus_config::Config;
use serde_json::json;

use crate::bench::{bench_failure, open_camera};
use crate::files::{Output, check_outputs, save_image};
use crate::output::{CommandResult, Failure, Report, note};
use hephaestus_webcam::{CameraList, CameraSource, list_cameras};

#[derive(Subcommand)]
pub enum CameraCommand {
    /// The V4L2 cameras on this machine: formats, frame sizes and frame rates.
    #[command(after_help = "Example: hephaestus camera list --json")]
    List,
    /// Take photos: numbered PNGs in a folder (each checked for the board), or one file.
    #[command(
        after_help = "Examples:\n  hephaestus camera capture --camera-device /dev/video0 --out photos/ --count 60 --interval 2\n  hephaestus camera capture --camera-url http://127.0.0.1:8080/frame.jpg --out photos/ --on-enter\n  hephaestus camera capture --camera-url http://127.0.0.1:8080/frame.jpg --once empty.png"
    )]
    Capture(CaptureArgs),
    /// A webcam's V4L2 controls (exposure, gain, white balance): list them, or set some by key.
    #[command(
        after_help = "Examples:\n  hephaestus camera controls --camera-device /dev/video0\n  hephaestus camera controls --camera-device /dev/video0 --set exposure_auto=1 --set exposure_absolute=150\nTo set them at every open, put them in the configuration: [webcam] controls = { exposure_auto = 1 }"
    )]
    Controls(ControlsArgs),
}

#[derive(Args)]
pub struct ControlsArgs {
    /// The webcam (V4L2), e.g. /dev/video0.
    #[arg(long, value_name = "/dev/videoN")]
    camera_device: PathBuf,
    /// Set a control, KEY=VALUE (a key from the list); automatic modes are set first.
    #[arg(long, value_name = "KEY=VALUE", value_parser = setting)]
    set: Vec<(String, i32)>,
}

fn setting(text: &str) -> Result<(String, i32), String> {
    let (key, value) = text.split_once('=').ok_or("expected KEY=VALUE")?;
    let value = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a whole number", value.trim()))?;
    Ok((key.trim().to_owned(), value))
}

#[derive(Args)]
pub struct CaptureArgs {
    /// The webcam (V4L2), e.g. /dev/video0.
    #[arg(
        long,
        value_name = "/dev/videoN",
        group = "frames",
        required_unless_present = "camera_url"
    )]
    camera_device: Option<PathBuf>,
    /// Or a network camera: a JPEG snapshot URL or an MJPEG stream, http://HOST:PORT/PATH.
    #[arg(long, value_name = "URL", group = "frames")]
    camera_url: Option<String>,
    /// Frame size, WIDTHxHEIGHT: the size the camera will be calibrated and used at.
    #[arg(long, default_value = "800x600", value_parser = crate::units::pair)]
    size: (u32, u32),
    /// Take one photo into FILE (.png or .jpg): the extrinsics photo.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["out", "count", "interval", "on_enter"], required_unless_present = "out")]
    once: Option<PathBuf>,
    /// Take numbered photos (photo-001.png …) into DIR, made if absent.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// How many photos (the paper took 60); 1 by default, or up to 1000 with --on-enter.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    count: Option<u32>,
    /// Seconds between photos, to move the board in between.
    #[arg(long, default_value_t = 2.0, value_parser = crate::units::finite, conflicts_with = "on_enter")]
    interval: f64,
    /// One photo each time Enter is pressed, until q, end of input (Ctrl-D) or --count.
    #[arg(long)]
    on_enter: bool,
    /// Side of the board's squares (mm), for the per-shot check; the configuration's by default.
    #[arg(long, value_parser = crate::units::finite)]
    square: Option<f64>,
}

pub fn camera(config: &Config, command: &CameraCommand) -> CommandResult {
    match command {
        CameraCommand::List => list(),
        CameraCommand::Capture(a) => capture(config, a),
        CameraCommand::Controls(a) => {
            let settings = a.set.iter().map(|(k, v)| (k.as_str(), *v));
            let controls = if a.set.is_empty() {
                hephaestus_webcam::list_controls(&a.camera_device)
            } else {
                hephaestus_webcam::set_controls(&a.camera_device, settings)
            };
            Report::of(&controls.map_err(|e| match e {
                hephaestus_webcam::WebcamError::Control(_) => Failure::bad_input(e),
                _ => Failure::unmet(e),
            })?)
        }
    }
}

fn list() -> CommandResult {
    Report::of(&CameraList(list_cameras().map_err(Failure::unmet)?))
}

fn capture(config: &Config, a: &CaptureArgs) -> CommandResult {
    let source = CameraSource::either(a.camera_device.as_deref(), a.camera_url.as_deref())
        .ok_or_else(|| Failure::BadInput("name a camera: --camera-device or --camera-url".into()))?;
    if !(a.interval >= 0.0 && a.interval <= 3600.0) {
        return Err(Failure::BadInput("--interval must be 0–3600 s".into()));
    }
    let square = crate::camera::square_mm(a.square, config)?;
    let output = match (&a.once, &a.out) {
        (Some(file), _) => Output::Image(file),
        (None, Some(dir)) => Output::Dir(dir),
        (None, None) => return Err(Failure::BadInput("say where: --once FILE or --out DIR".into())),
    };
    check_outputs(&[], std::slice::from_ref(&output))?;
    let (w, h) = a.size;
    let mut camera = open_camera(&source, [w, h], config)?;
    let dir = match output {
        Output::Dir(dir) => dir,
        Output::Image(file) | Output::File(file) | Output::Toml(file) => {
            let frame = camera.frame().map_err(Failure::unmet)?;
            save_image(file, &frame)?;
            return Ok(Report::new(
                json!({ "file": file, "width": w, "height": h }),
                format!("{} ({w}×{h}) from {source}\n", file.display()),
            ));
        }
    };
    let cues = a.on_enter.then(|| {
        note("Enter: take a photo; q then Enter, or Ctrl-D: done");
        crate::jog::enter_cues()
    });
    let series = Series {
        count: a.count.unwrap_or(if a.on_enter { 1000 } else { 1 }),
        pace: match &cues {
            Some(cues) => Pace::OnCue(cues),
            None => Pace::Every(Duration::from_secs_f64(a.interval)),
        },
    };
    let stop = hephaestus_bench::stop_on_signals();
    // Said as it happens (on stderr): the user moves the board by what the last shot showed.
    let mut say = |shot: &Shot, coverage: &Coverage| match &shot.board {
        Some(_) => note(&format!("{shot}; not yet covered: {}", coverage.said())),
        None => note(&shot.to_string()),
    };
    let captured = hephaestus_bench::capture_photos(
        &mut camera,
        dir,
        series,
        &PhotoOptions::new(square),
        Some(&stop),
        &mut say,
    )
    .map_err(|e| bench_failure(e, None))?;
    crate::output::unless_stopped(Report::of(&captured)?)
}

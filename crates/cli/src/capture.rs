//! `camera list`: the V4L2 cameras, their formats, sizes and frame rates. `camera capture`:
//! photos from the webcam or a network camera, for calibration (each shot checked for the
//! board as it is taken) or the one photo of the empty workspace.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};
use hephaestus_camera::{Coverage, PhotoOptions, find_board};
use hephaestus_config::Config;
use serde_json::json;

use crate::bench::{camera_source, open_camera};
use crate::files::{Output, check_outputs, make_dir, save_image};
use crate::output::{CommandResult, Failure, Report, note};
use hephaestus_webcam::list_cameras;

#[derive(Subcommand)]
pub enum CameraCommand {
    /// The V4L2 cameras on this machine: formats, frame sizes and frame rates.
    #[command(after_help = "Example: hephaestus camera list --json")]
    List,
    /// Take photos: numbered PNGs in a folder (each checked for the board), or one file.
    #[command(
        after_help = "Examples:\n  hephaestus camera capture --camera-device /dev/video0 --out photos/ --count 60 --interval 2\n  hephaestus camera capture --camera-url http://127.0.0.1:8080/frame.jpg --once empty.png"
    )]
    Capture(CaptureArgs),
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
    #[arg(long, default_value = "800x600", value_parser = parse_size)]
    size: (u32, u32),
    /// Take one photo into FILE (.png or .jpg): the extrinsics photo.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["out", "count", "interval"], required_unless_present = "out")]
    once: Option<PathBuf>,
    /// Take numbered photos (photo-001.png …) into DIR, made if absent.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// How many photos (the paper took 60).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    count: u32,
    /// Seconds between photos, to move the board in between.
    #[arg(long, default_value_t = 2.0, value_parser = crate::units::finite)]
    interval: f64,
    /// Side of the board's squares (mm), for the per-shot check; the configuration's by default.
    #[arg(long, value_parser = crate::units::finite)]
    square: Option<f64>,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', '×'])
        .ok_or_else(|| format!("`{s}` is not WIDTHxHEIGHT"))?;
    let side = |v: &str| match v.trim().parse::<u32>() {
        Ok(n @ 1..=16384) => Ok(n),
        _ => Err(format!("`{v}` is not a side of 1–16384 px")),
    };
    Ok((side(w)?, side(h)?))
}

pub fn camera(config: &Config, command: &CameraCommand) -> CommandResult {
    match command {
        CameraCommand::List => list(),
        CameraCommand::Capture(a) => capture(config, a),
    }
}

fn list() -> CommandResult {
    let found = list_cameras().map_err(Failure::unmet)?;
    let (mut cameras, mut human) = (Vec::new(), String::new());
    for camera in &found {
        match camera {
            Ok(c) => {
                human += &format!("{} — {} ({})\n", c.path.display(), c.name, c.driver);
                let mut formats = Vec::new();
                for f in &c.formats {
                    let sizes: Vec<String> = f
                        .sizes
                        .iter()
                        .map(|(w, h, fps)| {
                            let rates: Vec<String> = fps.iter().map(|r| format!("{r:.0}")).collect();
                            format!("{w}×{h} @ {} fps", rates.join("/"))
                        })
                        .collect();
                    let readable = if f.readable {
                        ""
                    } else {
                        " (not read by this tool)"
                    };
                    human += &format!(
                        "  {}{readable}: {}\n",
                        f.fourcc,
                        f.range.clone().unwrap_or_else(|| sizes.join(", "))
                    );
                    formats.push(json!({
                        "fourcc": f.fourcc,
                        "readable": f.readable,
                        "sizes": f.sizes.iter().map(|(w, h, fps)| json!({ "width": w, "height": h, "fps": fps })).collect::<Vec<_>>(),
                        "range": f.range,
                    }));
                }
                cameras
                    .push(json!({ "path": c.path, "name": c.name, "driver": c.driver, "formats": formats }));
            }
            Err(e) => {
                human += &format!("{e}\n");
                cameras.push(json!({ "error": e.to_string() }));
            }
        }
    }
    if cameras.is_empty() {
        human = "no V4L2 capture devices (/dev/video*) on this machine\n".into();
    }
    Ok(Report::new(json!({ "cameras": cameras }), human))
}

fn capture(config: &Config, a: &CaptureArgs) -> CommandResult {
    let source = camera_source(&a.camera_device, &a.camera_url)
        .ok_or_else(|| Failure::BadInput("name a camera: --camera-device or --camera-url".into()))?;
    if !(a.interval >= 0.0 && a.interval <= 3600.0) {
        return Err(Failure::BadInput("--interval must be 0–3600 s".into()));
    }
    let square = a.square.unwrap_or(config.camera.square_mm);
    hephaestus_camera::check_square_mm("--square", square).map_err(Failure::bad_input)?;
    let output = match (&a.once, &a.out) {
        (Some(file), _) => Output::Image(file),
        (None, Some(dir)) => Output::Dir(dir),
        (None, None) => return Err(Failure::BadInput("say where: --once FILE or --out DIR".into())),
    };
    check_outputs(&[], std::slice::from_ref(&output))?;
    let (w, h) = a.size;
    let mut camera = open_camera(&source, [w, h])?;
    let dir = match output {
        Output::Dir(dir) => dir,
        Output::Image(file) | Output::File(file) => {
            let frame = camera.frame().map_err(Failure::unmet)?;
            save_image(file, &frame)?;
            return Ok(Report::new(
                json!({ "file": file, "width": w, "height": h }),
                format!("{} ({w}×{h}) from {source}\n", file.display()),
            ));
        }
    };
    make_dir(dir)?;
    let options = PhotoOptions::new(square);
    let mut coverage = Coverage::default();
    let mut shots = Vec::new();
    let start = Instant::now();
    for k in 0..a.count {
        // Paced from the start, so the photos come every `interval` whatever each one took.
        let due = start + Duration::from_secs_f64(a.interval * k as f64);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        let frame = camera.frame().map_err(Failure::unmet)?;
        let file = dir.join(format!("photo-{:03}.png", k + 1));
        save_image(&file, &frame)?;
        let gray = image::DynamicImage::ImageRgb8(frame).to_luma8();
        let photo = find_board(file.display().to_string(), &gray, &options);
        let line = match &photo.board {
            Ok(board) => {
                coverage.add(board.corners.iter().map(|c| c.pixel), [w, h]);
                format!(
                    "{}: board {}×{} ({} corners); not yet covered: {}",
                    file.display(),
                    board.cols,
                    board.rows,
                    board.corners.len(),
                    coverage.said()
                )
            }
            Err(why) => format!("{}: no board ({why})", file.display()),
        };
        // Said as it happens (on stderr): the user moves the board by what the last shot showed.
        note(&line);
        shots.push(json!({
            "file": file,
            "board": photo.board.as_ref().ok().map(|b| json!({ "cols": b.cols, "rows": b.rows, "corners": b.corners.len() })),
            "miss": photo.board.as_ref().err().map(|e| e.to_string()),
        }));
    }
    let found = shots.iter().filter(|s| !s["board"].is_null()).count();
    let human = format!(
        "{found} of {} photos in {} show the board; not covered: {}\n",
        shots.len(),
        dir.display(),
        coverage.said()
    );
    Ok(Report::new(
        json!({ "photos": shots, "with_board": found, "uncovered": coverage.uncovered() }),
        human,
    ))
}

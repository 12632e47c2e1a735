//! `detect` and `vision tune`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Subcommand};
use hephaestus_camera::{BoardPose, Camera};
use hephaestus_config::Config;
use hephaestus_vision::{BallColor, Detections, TuneFrame, VisionError, tune, widened, with_untuned};
use nalgebra::{Vector2, Vector3};
use serde_json::json;

use crate::files::{Output, check_outputs, load_image, save_image, write_atomic};
use crate::output::{CommandResult, Failure, Report};
use crate::units::one_of;
use hephaestus_viz::{Overlay, ShownRejections};

#[derive(Args)]
pub struct DetectArgs {
    /// Image file (PNG or JPEG).
    image: PathBuf,
    /// Write a copy of the image with the detections drawn on it: the balls boldly, the rejected
    /// regions faintly.
    #[arg(long, value_name = "OUT.png")]
    overlay: Option<PathBuf>,
    /// Which rejected regions the overlay draws: those a person could take for a ball (at
    /// least half the smallest ball's area), or all.
    #[arg(long, value_name = "WHICH", default_value = "ball-like", requires = "overlay",
          value_parser = one_of(&ShownRejections::ALL, ShownRejections::name))]
    rejected: ShownRejections,
    /// With --extrinsics: add each ball's board and robot position (height-corrected).
    #[arg(long, value_name = "camera.toml", requires = "extrinsics")]
    camera: Option<PathBuf>,
    /// The board's pose (`hephaestus calibrate extrinsics`), with --camera.
    #[arg(long, value_name = "extrinsics.toml", requires = "camera")]
    extrinsics: Option<PathBuf>,
    /// With --camera and --extrinsics: draw the located balls, the board and the bins from
    /// above in robot coordinates (the paper's Fig. 12).
    #[arg(long, value_name = "OUT.png", requires = "extrinsics")]
    top_view: Option<PathBuf>,
}

#[derive(Subcommand)]
pub enum VisionCommand {
    /// Propose colour-class thresholds from an image showing one ball of each colour.
    #[command(after_help = "Example: hephaestus vision tune balls.png --out hephaestus.toml --json")]
    Tune(TuneArgs),
}

#[derive(Args)]
pub struct TuneArgs {
    /// Images that together show one ball of each colour on the board (one is usual; give more
    /// when a colour shows badly in one light).
    #[arg(required = true, num_args = 1..)]
    images: Vec<PathBuf>,
    /// The colours present, one ball each.
    #[arg(long, value_delimiter = ',', default_value = "red,orange,yellow,green")]
    colors: Vec<String>,
    /// Write the configuration in use with these classes to FILE (TOML).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Take the bands as measured on these balls (±10° or so), narrower than the built-in ones:
    /// by default they only widen the configured bands.
    #[arg(long)]
    tight: bool,
}

pub fn detect(config: &Config, config_path: Option<&Path>, args: &DetectArgs) -> CommandResult {
    let mut inputs = vec![args.image.as_path()];
    inputs.extend(args.camera.as_deref());
    inputs.extend(args.extrinsics.as_deref());
    inputs.extend(config_path);
    let mut outputs: Vec<Output> = args.overlay.iter().map(|p| Output::Image(p)).collect();
    outputs.extend(args.top_view.iter().map(|p| Output::Image(p)));
    check_outputs(&inputs, &outputs)?;
    let detector = config.detector().map_err(Failure::bad_input)?;
    let calibration = match (&args.camera, &args.extrinsics) {
        (Some(c), Some(e)) => Some((
            crate::camera::load_camera(c)?,
            crate::camera::load_extrinsics(e)?
                .pose()
                .map_err(Failure::bad_input)?,
        )),
        _ => None,
    };
    let image = load_image(&args.image)?;
    if let Some((cam, _)) = &calibration
        && cam.image_size != [image.width(), image.height()]
    {
        return Err(Failure::BadInput(format!(
            "{} is {}×{}, the camera was calibrated at {}×{}",
            args.image.display(),
            image.width(),
            image.height(),
            cam.image_size[0],
            cam.image_size[1]
        )));
    }
    let t0 = Instant::now();
    // With a calibration a ball's size at each pixel is known: what is far from it is no ball.
    let found = match &calibration {
        Some((cam, pose)) => detector.detect_expecting(&image, &config.workspace.ball_size(cam, pose)),
        None => detector.detect(&image),
    };
    let elapsed_ms = t0.elapsed().as_secs_f64() * 1e3;
    if let Some(out) = &args.overlay {
        let how = Overlay::with_filter(args.rejected, &config.vision.filter, image.width());
        let drawn = hephaestus_viz::detection_overlay_with(&image, &found, &how).map_err(Failure::unmet)?;
        save_image(out, &drawn)?;
    }
    let mut human = format!("{found}  found in {elapsed_ms:.2} ms\n");
    let mut json = serde_json::to_value(&found).map_err(Failure::bad_input)?;
    json["elapsed_ms"] = json!(elapsed_ms);
    if let Some((cam, pose)) = &calibration {
        let located_balls = locate_balls(config, cam, pose, &found, &mut json, &mut human);
        if let Some(out) = &args.top_view {
            let view = hephaestus_viz::TopView {
                board: Some((
                    hephaestus_camera::Board::printed(),
                    config.workspace.board_to_robot,
                )),
                located: located_balls,
                truth: Vec::new(),
                bins: config.sorter.bins_on_table(),
                ball_radius_mm: config.workspace.ball_radius_mm,
            };
            let plot = hephaestus_viz::top_view(&view).map_err(Failure::unmet)?;
            json["top_view"] = crate::plot::save_png(out, &plot.image)?;
        }
    }
    Ok(Report::new(json, human))
}

/// Each ball on the board and in the robot frame, added to the report (`json`, `human`); the
/// balls located, for the top view.
fn locate_balls(
    config: &Config,
    cam: &Camera,
    pose: &BoardPose,
    found: &Detections,
    json: &mut serde_json::Value,
    human: &mut String,
) -> Vec<(BallColor, Vector3<f64>)> {
    let mut located = Vec::new();
    for (k, b) in found.balls.iter().enumerate() {
        let px = Vector2::new(b.pixel[0], b.pixel[1]);
        let at = config
            .workspace
            .locate(cam, pose, &px, config.workspace.ball_radius_mm);
        // Said, not left out: a ball whose ray misses the board has no position.
        json["balls"][k]["board_mm"] = json!(at.map(|(board, _)| [board.x, board.y]));
        json["balls"][k]["robot_mm"] = json!(at.map(|(_, r)| [r.x, r.y, r.z]));
        *human += &match at {
            Some((_, r)) => format!(
                "  {} ball at robot ({:.1}, {:.1}, {:.1}) mm\n",
                b.color, r.x, r.y, r.z
            ),
            None => format!("  {} ball: its ray does not meet the board\n", b.color),
        };
        located.extend(at.map(|(_, robot)| (b.color.clone(), robot)));
    }
    located
}

pub fn vision(config: &Config, config_path: Option<&Path>, command: &VisionCommand) -> CommandResult {
    let VisionCommand::Tune(args) = command;
    let mut inputs: Vec<&Path> = args.images.iter().map(PathBuf::as_path).collect();
    inputs.extend(config_path);
    let outputs: Vec<Output> = args.out.iter().map(|p| Output::Toml(p)).collect();
    check_outputs(&inputs, &outputs)?;
    let images = args
        .images
        .iter()
        .map(|p| load_image(p))
        .collect::<Result<Vec<_>, _>>()?;
    let frames: Vec<TuneFrame> = images
        .iter()
        .map(|i| (i.as_raw().as_slice(), i.width(), i.height()))
        .collect();
    let names: Vec<&str> = args.colors.iter().map(|s| s.trim()).collect();
    let tuning = tune(&frames, &names, &config.vision).map_err(|e| match e {
        VisionError::TooFewBlobs { .. } => Failure::unmet(e),
        _ => Failure::bad_input(e),
    })?;
    let tuned = tuning.classes;
    let tuned = if args.tight {
        tuned
    } else {
        widened(tuned, &config.vision)
    };
    let mut updated = config.clone();
    updated.vision.classes = with_untuned(tuned.iter().map(|t| t.class.clone()).collect(), &config.vision);
    let detector = updated.detector().map_err(Failure::unmet)?;
    // The result checked on the frames it came from: each ball found again, in its colour.
    for t in &tuned {
        let (rgb, w, h) = frames[t.frame];
        let found = detector.detect_rgb(rgb, w, h).map_err(Failure::unmet)?;
        let near = |b: &&hephaestus_vision::Ball| {
            (b.pixel[0] - t.pixel[0]).hypot(b.pixel[1] - t.pixel[1]) < b.radius_px
        };
        if !found.balls.iter().filter(near).any(|b| b.color == t.class.name) {
            return Err(Failure::Unmet(format!(
                "the tuned classes do not find the {} ball at ({:.0}, {:.0}) in {} again; nothing written",
                t.class.name,
                t.pixel[0],
                t.pixel[1],
                args.images[t.frame].display()
            )));
        }
    }
    if let Some(out) = &args.out {
        write_atomic(out, updated.to_commented_toml().as_bytes())?;
    }
    let mut human = String::new();
    for t in &tuned {
        human += &format!("{t} in {}\n", args.images[t.frame].display());
    }
    human += "each ball found again in its colour with these classes\n";
    for o in &tuning.over_exposed {
        human += &format!("warning: {o} ({})\n", args.images[o.frame].display());
    }
    if let Some(out) = &args.out {
        human += &format!("wrote {}\n", out.display());
    }
    let json = json!({ "classes": tuned, "over_exposed": tuning.over_exposed, "out": args.out });
    Ok(Report::new(json, human))
}

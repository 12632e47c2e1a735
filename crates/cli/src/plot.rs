//! `plot traj`, the plots of a sort (`sort --plots DIR`) and `urdf`.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use hephaestus_config::Config;
use hephaestus_kinematics::ArmModel;
use hephaestus_motion::Trajectory;
use hephaestus_viz::{JointSeries, Picture, SortPlots, TopView, to_urdf, trajectory_pictures};
use hephaestus_workspace::Bin;
use image::RgbImage;
use serde_json::json;

use crate::files::{Output, check_outputs, make_dir, save_image, write_atomic};
use crate::output::{CommandResult, Failure, Report};
use crate::trajectory::{TrajArgs, build};

#[derive(Subcommand)]
pub enum PlotCommand {
    /// Joint positions, velocities and accelerations of a trajectory against time, and the tool
    /// path from above and from the side: joints.png, tool.png and the data as trajectory.csv.
    #[command(
        after_help = "Example: hephaestus plot traj --from 0 0 0 --to 45 30 -20 --kind cubic --duration 2 --out plots/"
    )]
    Traj(PlotTrajArgs),
}

#[derive(Args)]
pub struct PlotTrajArgs {
    #[command(flatten)]
    traj: TrajArgs,
    /// Folder for the pictures (made if absent).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Args)]
pub struct UrdfArgs {
    /// Write here instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// The robot's name in the file.
    #[arg(long, default_value = "hephaestus")]
    name: String,
}

pub fn save_png(path: &Path, image: &RgbImage) -> Result<serde_json::Value, Failure> {
    save_image(path, image)?;
    Ok(json!({ "path": path, "width": image.width(), "height": image.height() }))
}

fn plot_failure(e: hephaestus_viz::PlotError) -> Failure {
    Failure::Unmet(e.to_string())
}

/// `pictures` saved into `dir`, each described for the report.
pub fn save_pictures(dir: &Path, pictures: &[Picture]) -> Result<Vec<serde_json::Value>, Failure> {
    pictures
        .iter()
        .map(|(name, image)| save_png(&dir.join(name), image))
        .collect()
}

pub fn plot(model: &ArmModel, command: &PlotCommand, rad: bool) -> CommandResult {
    match command {
        PlotCommand::Traj(a) => {
            check_outputs(&[], &[Output::Dir(&a.out)])?;
            let traj = build(model, &a.traj, rad)?;
            // Enough points for a smooth line whatever --samples says.
            let series = JointSeries::from_trajectory(&traj, a.traj.samples.max(200));
            make_dir(&a.out)?;
            let title = format!("{} trajectory, {:.2} s", traj.kind().name(), traj.duration());
            let pictures = trajectory_pictures(model, &series, &title).map_err(plot_failure)?;
            let mut files = save_pictures(&a.out, &pictures)?;
            let csv = a.out.join("trajectory.csv");
            write_atomic(&csv, series.to_csv().as_bytes())?;
            files.push(json!({ "path": csv, "rows": series.len() }));
            let human = format!("wrote {} files to {}\n", files.len(), a.out.display());
            Ok(Report::new(
                json!({ "duration_s": traj.duration(), "files": files }),
                human,
            ))
        }
    }
}

pub fn urdf(model: &ArmModel, a: &UrdfArgs) -> CommandResult {
    let text = to_urdf(model, &a.name).map_err(plot_failure)?;
    match &a.out {
        Some(path) => {
            check_outputs(&[], &[Output::File(path)])?;
            write_atomic(path, text.as_bytes())?;
            Ok(Report::new(
                json!({ "path": path }),
                format!("wrote {}\n", path.display()),
            ))
        }
        None => Ok(Report::new(json!({ "urdf": text }), text)),
    }
}

/// The sort's pictures into `dir` (`hephaestus_viz::SortPlots`), the camera view's detections
/// by `vision` (the sort's own, as it read for the camera's frames), over the workspace of
/// `config` with `bins`; `overview` is added as scene.png.
pub fn write_sort_plots(
    plots: &SortPlots,
    config: &Config,
    vision: &hephaestus_vision::VisionConfig,
    model: &ArmModel,
    bins: Vec<Bin>,
    overview: Option<RgbImage>,
    dir: &Path,
) -> Result<Vec<serde_json::Value>, Failure> {
    let detector = hephaestus_vision::Detector::new(vision.clone()).map_err(Failure::bad_input)?;
    let workspace = TopView {
        board: Some((
            hephaestus_camera::Board::printed(),
            config.workspace.board_to_robot,
        )),
        bins,
        ball_radius_mm: config.workspace.ball_radius_mm,
        ..TopView::default()
    };
    let mut pictures = plots
        .pictures(model, &detector, &workspace)
        .map_err(plot_failure)?;
    pictures.extend(overview.map(|img| ("scene.png", img)));
    make_dir(dir)?;
    let mut files = save_pictures(dir, &pictures)?;
    if let Some(csv) = plots.trajectory_csv() {
        let path = dir.join("trajectory.csv");
        write_atomic(&path, csv.as_bytes())?;
        files.push(json!({ "path": path }));
    }
    Ok(files)
}

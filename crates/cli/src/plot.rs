//! `plot traj`, the plots of a sort (`sort --plots DIR`) and `urdf`.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use hephaestus_config::Config;
use hephaestus_kinematics::ArmModel;
use hephaestus_motion::Trajectory;
use hephaestus_sorter::{Observer, SortEvent};
use hephaestus_vision::BallColor;
use hephaestus_viz::{JointSeries, TopView, joint_trajectories, to_urdf, tool_path, top_view};
use hephaestus_workspace::Bin;
use image::RgbImage;
use nalgebra::Vector3;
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

/// joints.png and tool.png of `series` into `dir`.
fn trajectory_pictures(
    model: &ArmModel,
    series: &JointSeries,
    title: &str,
    dir: &Path,
) -> Result<Vec<serde_json::Value>, Failure> {
    let joints = joint_trajectories(series, title).map_err(plot_failure)?;
    let (planned, measured) = series.tool_path(model);
    let tool = tool_path(&planned, &measured, &format!("{title}: tool path")).map_err(plot_failure)?;
    Ok(vec![
        save_png(&dir.join("joints.png"), &joints.image)?,
        save_png(&dir.join("tool.png"), &tool.image)?,
    ])
}

pub fn plot(model: &ArmModel, command: &PlotCommand, rad: bool) -> CommandResult {
    match command {
        PlotCommand::Traj(a) => {
            check_outputs(&[], &[Output::Dir(&a.out)])?;
            let traj = build(model, &a.traj, rad)?;
            // Enough points for a smooth line whatever --samples says.
            let series = JointSeries::from_trajectory(&traj, a.traj.samples.max(200));
            make_dir(&a.out)?;
            let title = format!("{} trajectory, {:.2} s", a.traj.kind.name(), traj.duration());
            let mut files = trajectory_pictures(model, &series, &title, &a.out)?;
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

/// A ball's colour and centre (robot frame, mm).
type Ball = (BallColor, Vector3<f64>);

/// Gathers what the plots of a sort need while it runs: the moves, the first frame, and the
/// first look's located balls with the truth.
#[derive(Default)]
pub struct SortPlots {
    moves: Vec<(f64, hephaestus_arm::MoveReport)>,
    first_frame: Option<RgbImage>,
    /// Located balls and the truth.
    first_look: Option<(Vec<Ball>, Vec<Ball>)>,
}

impl Observer for SortPlots {
    fn observe(&mut self, event: SortEvent) {
        match event {
            SortEvent::Moved { t, report } => self.moves.push((t, report)),
            SortEvent::Looked {
                frame, seen, truth, ..
            } if self.first_look.is_none() => {
                self.first_look = Some((seen.into_iter().map(|l| (l.color, l.robot)).collect(), truth));
                self.first_frame = Some(frame);
            }
            _ => {}
        }
    }
}

impl SortPlots {
    /// joints.png, tool.png, workspace.png (Fig. 12) and camera.png (Fig. 11) into `dir`, the
    /// camera view's detections by `vision` (the sort's own, as it read for the camera's
    /// frames); `overview` is added as scene.png.
    pub fn write(
        &self,
        config: &Config,
        vision: &hephaestus_vision::VisionConfig,
        model: &ArmModel,
        bins: Vec<Bin>,
        overview: Option<RgbImage>,
        dir: &Path,
    ) -> Result<Vec<serde_json::Value>, Failure> {
        make_dir(dir)?;
        let series = JointSeries::from_moves(self.moves.iter().map(|(t, m)| (*t, m)));
        let mut files = if series.is_empty() {
            Vec::new()
        } else {
            trajectory_pictures(model, &series, "the sort", dir)?
        };
        if let Some((located, truth)) = &self.first_look {
            let view = TopView {
                board: Some((hephaestus_camera::Board::printed(), config.camera.board_to_robot)),
                located: located.clone(),
                truth: truth.clone(),
                bins,
                ball_radius_mm: config.camera.ball_radius_mm,
            };
            files.push(save_png(
                &dir.join("workspace.png"),
                &top_view(&view).map_err(plot_failure)?.image,
            )?);
        }
        if let Some(frame) = &self.first_frame {
            let detector = hephaestus_vision::Detector::new(vision.clone()).map_err(Failure::bad_input)?;
            let found = detector.detect(frame);
            let overlay = hephaestus_viz::detection_overlay(frame, &found).map_err(plot_failure)?;
            files.push(save_png(&dir.join("camera.png"), &overlay)?);
        }
        if let Some(img) = overview {
            files.push(save_png(&dir.join("scene.png"), &img)?);
        }
        Ok(files)
    }
}

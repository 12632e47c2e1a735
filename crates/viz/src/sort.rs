//! The pictures of a sort, gathered while it runs: the joints' trajectories and the tool path of
//! every move, the workspace from above with the first look's balls (the paper's Fig. 12) and
//! the camera's first frame with its detections (Fig. 11).

use hephaestus_arm::MoveReport;
use hephaestus_kinematics::ArmModel;
use hephaestus_sorter::{BallTime, Observer, SortEvent};
use hephaestus_vision::{BallColor, Detector};
use image::RgbImage;
use nalgebra::Vector3;

use crate::{
    JointSeries, PlotError, TopView, detection_overlay, joint_trajectories, time_per_ball, tool_path,
    top_view,
};

/// A picture and the file name it is saved under.
pub type Picture = (&'static str, RgbImage);

/// `joints.png` and `tool.png` of `series`, titled `title`.
pub fn trajectory_pictures(
    model: &ArmModel,
    series: &JointSeries,
    title: &str,
) -> Result<Vec<Picture>, PlotError> {
    let joints = joint_trajectories(series, title)?;
    let (planned, measured) = series.tool_path(model);
    let tool = tool_path(&planned, &measured, &format!("{title}: tool path"))?;
    Ok(vec![("joints.png", joints.image), ("tool.png", tool.image)])
}

/// A ball's colour and centre (robot frame, mm).
type Ball = (BallColor, Vector3<f64>);

/// Gathers what the pictures of a sort need while it runs (an [`Observer`]).
#[derive(Debug, Default)]
pub struct SortPlots {
    moves: Vec<(f64, MoveReport)>,
    first_frame: Option<RgbImage>,
    /// The first look's located balls, and the truth.
    first_look: Option<(Vec<Ball>, Vec<Ball>)>,
    /// Each ball's arm time and its bound, once the sort is done.
    time: Vec<BallTime>,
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
    /// The sort's time per ball (its report's `time.balls`), for `time.png`.
    pub fn set_time(&mut self, balls: Vec<BallTime>) {
        self.time = balls;
    }

    /// Every move's planned and measured joints as CSV (`JointSeries::to_csv`), when the arm
    /// moved.
    pub fn trajectory_csv(&self) -> Option<String> {
        let series = JointSeries::from_moves(self.moves.iter().map(|(t, m)| (*t, m)));
        (!series.is_empty()).then(|| series.to_csv())
    }

    /// `joints.png` and `tool.png` (when the arm moved), `workspace.png` (the first look's balls
    /// over `workspace`: its board and bins) and `camera.png` (the first frame, its detections
    /// by `detector`, the sort's own) and `time.png` (each ball's arm time by part beside its
    /// bound, when [`SortPlots::set_time`] gave them).
    pub fn pictures(
        &self,
        model: &ArmModel,
        detector: &Detector,
        workspace: &TopView,
    ) -> Result<Vec<Picture>, PlotError> {
        let series = JointSeries::from_moves(self.moves.iter().map(|(t, m)| (*t, m)));
        let mut pictures = if series.is_empty() {
            Vec::new()
        } else {
            trajectory_pictures(model, &series, "the sort")?
        };
        if let Some((located, truth)) = &self.first_look {
            let view = TopView {
                located: located.clone(),
                truth: truth.clone(),
                ..workspace.clone()
            };
            pictures.push(("workspace.png", top_view(&view)?.image));
        }
        if let Some(frame) = &self.first_frame {
            let found = detector.detect(frame);
            pictures.push(("camera.png", detection_overlay(frame, &found)?));
        }
        if !self.time.is_empty() {
            pictures.push(("time.png", time_per_ball(&self.time)?.image));
        }
        Ok(pictures)
    }
}

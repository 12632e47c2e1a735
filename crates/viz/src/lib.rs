//! Seeing what the arm does: trajectory, tool-path, calibration and workspace plots (plotters,
//! text in a bundled font, no system libraries), the detection overlay (imageproc), and the
//! arm's URDF.
//!
//! Reads the other crates' results; changes nothing in them. The rerun recording lives in
//! `hephaestus-record`, kept apart for its build time.
//!
//! ```
//! use hephaestus_motion::PolynomialTrajectory;
//! use hephaestus_viz::{JointSeries, joint_trajectories};
//! use hephaestus_motion::MotionState;
//! let (a, b) = (MotionState::at_rest([0.0; 3]), MotionState::at_rest([0.5, 0.3, -0.2]));
//! let traj = PolynomialTrajectory::quintic(&a, &b, 2.0).unwrap();
//! let plot = joint_trajectories(&JointSeries::from_trajectory(&traj, 100), "a quintic move").unwrap();
//! assert_eq!(plot.image.dimensions(), (1200, 1050));
//! ```

mod font;
mod overlay;
mod plot;
mod series;
mod sort;
mod time_plot;
mod top_view;
mod urdf;

pub use overlay::{Overlay, ShownRejections, detection_overlay, detection_overlay_with};
pub use plot::{JOINT_COLORS, Plot, Probe, error_histogram, joint_trajectories, reprojection, tool_path};
pub use series::JointSeries;
pub use sort::{Picture, SortPlots, trajectory_pictures};
pub use time_plot::time_per_ball;
pub use top_view::{TopView, ball_color, top_view};
pub use urdf::{LINKS, dh_static, to_urdf, urdf_robot};

/// A chart (or the URDF) could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// Nothing to draw (what is empty).
    #[error("plot: nothing to plot: {0}")]
    Empty(&'static str),
    /// The bundled font does not load.
    #[error("plot: the bundled font does not load")]
    Font,
    /// The drawing failed (plotters' error, or the URDF writer's).
    #[error("plot: {0}")]
    Draw(#[source] Box<dyn std::error::Error + Send + Sync>),
}

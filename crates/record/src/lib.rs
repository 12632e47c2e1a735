//! A rerun recording of a sort, on one timeline (`sort_time`, the arm's clock): the arm's links
//! and every DH frame, the board, the bins, the balls (true in the simulator, and as located),
//! the camera's frustum and its frames with the detections, planned and measured joint angles,
//! the tool path, the state machine's transitions as a text log, and per-stage timings.
//!
//! Logging happens on a thread of its own: the control loop only hands over [`SortEvent`]s
//! (the [`Recorder`] is an [`Observer`]). The arm is drawn from the same link shapes the
//! simulator renders and the URDF describes. Knows nothing of hardware; changes nothing.
//!
//! rerun's SDK takes minutes to build, so it is behind the `sdk` feature (its web viewer behind
//! `serve`); without it a [`Recorder`] cannot be made, and starting one says which feature
//! brings it.

use std::collections::BTreeSet;
use std::path::PathBuf;

use hephaestus_camera::{Board, BoardToRobot};
use hephaestus_kinematics::ArmModel;
use hephaestus_workspace::Bin;

#[cfg(not(feature = "sdk"))]
mod absent;
#[cfg(feature = "sdk")]
mod sdk;

#[cfg(not(feature = "sdk"))]
pub use absent::{Keepalive, Recorder};
#[cfg(feature = "sdk")]
pub use sdk::{Keepalive, Recorder};

/// The timeline every event is logged on: seconds of arm time since the sort began.
pub const TIMELINE: &str = "sort_time";

/// Where the recording goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Sink {
    /// An `.rrd` file, for `rerun FILE.rrd`.
    File(PathBuf),
    /// rerun's web viewer on localhost (`serve` feature), live.
    Serve,
}

/// Why a recording could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The sink (file or server) could not be started, or the recording not finished.
    #[error("cannot {what}: {source}")]
    Start {
        /// What was being done (`start the recording FILE`, `flush the recording`, …).
        what: String,
        /// The SDK's or the system's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An entity could not be logged.
    #[error("cannot log {entity}: {source}")]
    Log {
        /// The entity path.
        entity: String,
        /// The SDK's (or the encoder's) error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The recording thread died.
    #[error("the recording thread panicked")]
    Panicked,
    /// This build has no rerun SDK (or no web viewer): the cargo feature named brings it.
    #[error("this build cannot record: it needs the `{feature}` feature of hephaestus-record")]
    NotBuilt {
        /// `sdk` or `serve`.
        feature: &'static str,
    },
}

impl RecordError {
    #[cfg(feature = "sdk")]
    fn start(what: impl Into<String>, e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        RecordError::Start {
            what: what.into(),
            source: e.into(),
        }
    }
}

/// What stays put during a sort.
#[derive(Debug, Clone)]
pub struct Workspace {
    /// The arm, for its links and DH frames.
    pub model: ArmModel,
    /// The printed board.
    pub board: Board,
    /// Where the board lies in the robot frame.
    pub board_to_robot: BoardToRobot,
    /// The bins on the table.
    pub bins: Vec<Bin>,
    /// A ball's radius (mm).
    pub ball_radius_mm: f64,
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSummary {
    /// Every entity path logged.
    pub entities: BTreeSet<String>,
    /// How many events were logged.
    pub events: usize,
}

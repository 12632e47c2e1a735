//! What the API refuses or fails at: each a typed cause keeping its source, and its HTTP status
//! chosen here, in one place ([`ApiError::status`]).

use hephaestus_arm::ArmError;
use hephaestus_bench::BenchError;
use hephaestus_camera::{CameraError, PhotoError, PoseError};
use hephaestus_config::{ConfigError, SectionError};
use hephaestus_vision::VisionError;

/// Why a request was not answered as asked.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ApiError {
    /// The body is not the JSON the path takes.
    #[error("the body: {0}")]
    Body(#[source] serde_json::Error),
    /// A field of the body or the query is out of its range.
    #[error("{field}: {why}")]
    Field {
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        why: String,
    },
    /// New colour bands the configuration would refuse (the key named).
    #[error("the bands: {0}")]
    Bands(#[source] SectionError),
    /// A mask of a class the bands do not have.
    #[error("no class `{0}` in [vision]")]
    NoSuchClass(String),
    /// No token, or a wrong one.
    #[error("this console needs its token: open the address it printed, or send Authorization: Bearer TOKEN")]
    Token,
    /// A Host header the console does not answer to (a name rebound to its address).
    #[error("this console answers to {expected}, not `{host}`")]
    Host {
        /// The Host asked for.
        host: String,
        /// What it answers to.
        expected: String,
    },
    /// A browser's request on behalf of another site (or another port of this host).
    #[error("a request from {0} may not use this console")]
    CrossSite(String),
    /// No route at this path.
    #[error("no such path: {0} (see docs/CONSOLE_API.md)")]
    NoSuchPath(String),
    /// A route at this path, but not for this method.
    #[error("{method} is not answered at {path}")]
    Method {
        /// The method asked with.
        method: String,
        /// The path.
        path: String,
    },
    /// The request needs control of the arm, and its client does not hold it.
    #[error("{}", match .holder {
        Some(h) => format!("another client ({h}) controls the arm; you can watch, and STOP"),
        None => "take control first (POST /api/control) and send its secret as X-Control".to_owned(),
    })]
    NotInControl {
        /// Who holds control, if anyone.
        holder: Option<String>,
    },
    /// Another order is with the arm.
    #[error("the arm is busy with a {0}: wait for it, or STOP")]
    Busy(&'static str),
    /// The arm refused the move (reach, limits, the table), was stopped, or its link failed.
    #[error("{kind}: {e}", kind = if .0.is_refusal() { "refused" } else { "stopped" }, e = .0)]
    Arm(#[source] ArmError),
    /// The bench refused (a lesson the configuration file cannot take, a sort it cannot run).
    #[error(transparent)]
    Bench(BenchError),
    /// Something the request needs is not there yet (a configuration file, a calibration, the
    /// simulated bench's hands).
    #[error("{0}")]
    Unmet(&'static str),
    /// The configuration file refused the edit; nothing was written.
    #[error(transparent)]
    Edit(ConfigError),
    /// The photos do not calibrate a camera.
    #[error(transparent)]
    Photos(PhotoError),
    /// The frame gives no board pose.
    #[error("no board pose in this frame: {0}")]
    Pose(#[source] PoseError),
    /// The corners touched give no board-to-robot fit.
    #[error(transparent)]
    Fit(CameraError),
    /// The fit is off by more than the request allows.
    #[error(
        "the fit is off by up to {worst_mm:.2} mm (> {max_mm} mm): a corner touched or named wrongly? nothing written"
    )]
    Residual {
        /// The largest residual (mm).
        worst_mm: f64,
        /// The largest allowed (mm).
        max_mm: f64,
    },
    /// The arm moved while a corner was to be recorded.
    #[error("the arm is moving: touch a corner with the arm still")]
    Moving,
    /// A lock was poisoned: a part of the console stopped.
    #[error("the console stopped")]
    Stopped,
    /// A picture could not be encoded.
    #[error("encoding the picture: {0}")]
    Encode(#[source] image::ImageError),
    /// The detections could not be drawn on a frame.
    #[error("drawing the detections: {0}")]
    Draw(#[source] hephaestus_viz::PlotError),
    /// The console has no camera.
    #[error("no camera: start the console with --camera-device or --camera-url")]
    NoCamera,
    /// The camera has given no frame (yet, or for a while).
    #[error("no frame from the camera{}", .0.as_ref().map(|f| format!(": {f}")).unwrap_or_default())]
    NoFrame(Option<String>),
    /// The arm's thread has ended.
    #[error("the arm's thread has ended")]
    ArmGone,
    /// The arm could not be opened again.
    #[error("the arm could not be opened: {0}")]
    Reopen(#[source] BenchError),
    /// A picture of the last sort that it did not draw.
    #[error("no picture `{0}` of the last sort")]
    NoSuchPicture(String),
    /// The arm did not answer an order in time.
    #[error("no answer from the arm in {0} s; it may still be moving")]
    Timeout(u64),
}

impl ApiError {
    /// The HTTP status that fits.
    pub fn status(&self) -> u16 {
        match self {
            ApiError::Body(_) | ApiError::Field { .. } | ApiError::Bands(_) | ApiError::NoSuchClass(_) => 400,
            ApiError::Token => 401,
            ApiError::Host { .. } | ApiError::CrossSite(_) => 403,
            ApiError::NoSuchPath(_) | ApiError::NoSuchPicture(_) => 404,
            ApiError::Method { .. } => 405,
            ApiError::Arm(e) if !e.is_refusal() && !matches!(e, ArmError::Interrupted) => 503,
            ApiError::NotInControl { .. }
            | ApiError::Busy(_)
            | ApiError::Arm(_)
            | ApiError::Bench(_)
            | ApiError::Unmet(_)
            | ApiError::Edit(_)
            | ApiError::Photos(_)
            | ApiError::Pose(_)
            | ApiError::Fit(_)
            | ApiError::Residual { .. }
            | ApiError::Moving => 409,
            ApiError::Stopped | ApiError::Encode(_) | ApiError::Draw(_) => 500,
            ApiError::NoCamera | ApiError::NoFrame(_) | ApiError::ArmGone | ApiError::Reopen(_) => 503,
            ApiError::Timeout(_) => 504,
        }
    }

    /// A field out of range.
    pub(crate) fn field(field: &'static str, why: impl Into<String>) -> ApiError {
        ApiError::Field {
            field,
            why: why.into(),
        }
    }
}

impl From<BenchError> for ApiError {
    fn from(e: BenchError) -> ApiError {
        match e {
            BenchError::Arm(e) => ApiError::Arm(e),
            e => ApiError::Bench(e),
        }
    }
}

impl From<VisionError> for ApiError {
    fn from(e: VisionError) -> ApiError {
        ApiError::Bands(SectionError::Vision(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_of_cause_has_its_status() {
        assert_eq!(ApiError::Token.status(), 401);
        assert_eq!(ApiError::Arm(ArmError::Interrupted).status(), 409);
        let faulted = ArmError::Stopped(Box::new(ArmError::Interrupted));
        assert_eq!(ApiError::Arm(faulted).status(), 503);
        assert_eq!(ApiError::NotInControl { holder: None }.status(), 409);
        assert_eq!(ApiError::Timeout(120).status(), 504);
        let said = ApiError::NotInControl {
            holder: Some("client 2".into()),
        }
        .to_string();
        assert!(said.contains("client 2") && said.contains("STOP"), "{said}");
    }
}

//! Calibration's paths: the board in the live frame, photos, the intrinsics and extrinsics,
//! and the board's frame on the picture.

use std::time::Duration;

use hephaestus_camera::PhotoOptions;
use hephaestus_serve::Request;
use serde::Deserialize;
use serde_json::{Value, json};

use super::arm::hands;
use super::camera::{camera, latest};
use super::{Answer, body, client, json_reply, lock};
use crate::calibrate;
use crate::{ApiError, Shared};

fn photo_options(shared: &Shared) -> Result<PhotoOptions, ApiError> {
    Ok(PhotoOptions::new(lock(&shared.config)?.workspace.square_mm))
}

/// The board in the newest frame: its corners, or why none.
pub(super) fn corners(shared: &Shared) -> Answer {
    let l = latest(shared)?;
    let gray = image::DynamicImage::ImageRgb8((*l.frame).clone()).to_luma8();
    let photo = hephaestus_camera::find_board("live", &gray, &photo_options(shared)?);
    let v = match calibrate::found(&photo) {
        Ok(found) => json!({ "frame": l.seq, "board": found }),
        Err(miss) => json!({ "frame": l.seq, "board": null, "miss": miss }),
    };
    Ok(json_reply(&v))
}

pub(super) fn calibration_view(shared: &Shared) -> Answer {
    Ok(json_reply(&lock(&shared.calibrating)?.view()))
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Handed {
    /// Have the bench's hands move the board first (the simulated bench).
    #[serde(default)]
    hold: bool,
    #[serde(default)]
    lay: bool,
    /// The lens model to solve for.
    model: Option<String>,
}

fn handed(request: &Request) -> Result<Handed, ApiError> {
    if request.body.is_empty() {
        Ok(Handed::default())
    } else {
        body(request)
    }
}

/// A frame taken after the board was moved (or after now).
fn fresh_frame(shared: &Shared) -> Result<std::sync::Arc<image::RgbImage>, ApiError> {
    let cam = camera(shared)?;
    let now = cam.latest().map_or(0, |l| l.seq);
    // The frame in flight may predate the move: the one after it.
    cam.after(now + 1, Duration::from_secs(5))
        .map(|l| l.frame)
        .ok_or_else(|| ApiError::new(503, "no new frame from the camera in 5 s"))
}

pub(super) fn capture(shared: &Shared, request: &Request) -> Answer {
    shared.control.claim(&client(request))?;
    take_photo(shared, handed(request)?.hold).map(|v| json_reply(&v))
}

pub(super) fn solve(shared: &Shared, request: &Request) -> Answer {
    shared.control.claim(&client(request))?;
    let model = handed(request)?.model.unwrap_or_else(|| "auto".into());
    solve_intrinsics(shared, &model).map(|v| json_reply(&v))
}

pub(super) fn extrinsics(shared: &Shared, request: &Request) -> Answer {
    shared.control.claim(&client(request))?;
    solve_extrinsics(shared, handed(request)?.lay).map(|v| json_reply(&v))
}

/// Keep the next frame as a calibration photo (the bench's hands holding the board up in a
/// new pose first, when `hold`).
pub(crate) fn take_photo(shared: &Shared, hold: bool) -> Result<Value, ApiError> {
    if hold {
        hands(shared)?.hold_board_up();
    }
    let frame = fresh_frame(shared)?;
    let options = photo_options(shared)?;
    lock(&shared.calibrating)?.capture(&frame, &options)
}

/// The intrinsics from the photos so far; the pose in use is dropped with the old camera.
pub(crate) fn solve_intrinsics(shared: &Shared, model: &str) -> Result<Value, ApiError> {
    let square = lock(&shared.config)?.workspace.square_mm;
    // A new camera: the old pose no longer holds (the solve drops it), and no sort until the
    // extrinsics are solved.
    let report = lock(&shared.calibrating)?.solve(square, model)?;
    shared.published.update(|s| s.calibrated = false);
    Ok(report)
}

/// The board's pose from the next frame (the board laid on the table first, when `lay`).
pub(crate) fn solve_extrinsics(shared: &Shared, lay: bool) -> Result<Value, ApiError> {
    if lay {
        hands(shared)?.lay_board_down();
    }
    let frame = fresh_frame(shared)?;
    let geometry = lock(&shared.config)?.workspace;
    let report = lock(&shared.calibrating)?.extrinsics(&frame, &geometry)?;
    shared.published.update(|s| s.calibrated = true);
    shared
        .published
        .say("the camera is calibrated: the board's pose is solved".into());
    Ok(report)
}

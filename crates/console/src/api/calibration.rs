//! Calibration's paths: the board in the live frame, photos, the intrinsics and extrinsics.

use std::time::Duration;

use hephaestus_camera::PhotoOptions;
use hephaestus_serve::Request;

use super::arm::hands;
use super::camera::{camera, latest};
use super::{Answer, body_or_default, json_reply, lock};
use crate::Shared;
use crate::calibrate::{self, Calibrating};
use crate::error::ApiError;
use crate::wire::{CaptureBody, CornersReply, ExtrinsicsBody, ExtrinsicsSolved, SolveBody};

fn photo_options(shared: &Shared) -> Result<PhotoOptions, ApiError> {
    Ok(PhotoOptions::new(lock(&shared.config)?.workspace.square_mm))
}

/// The board in the newest frame: its corners, or why none.
pub(super) fn corners(shared: &Shared) -> Answer {
    let l = latest(shared)?;
    let gray = image::DynamicImage::ImageRgb8((*l.frame).clone()).to_luma8();
    let photo = hephaestus_camera::find_board("live", &gray, &photo_options(shared)?);
    let (board, miss) = calibrate::found(&photo);
    Ok(json_reply(&CornersReply {
        frame: l.seq,
        board,
        miss,
    }))
}

pub(super) fn view(shared: &Shared) -> Answer {
    Ok(json_reply(&lock(&shared.calibrating)?.view()))
}

/// A frame taken after now (after the board was moved, when it was).
pub(crate) fn fresh_frame(shared: &Shared) -> Result<std::sync::Arc<image::RgbImage>, ApiError> {
    let cam = camera(shared)?;
    let now = cam.latest().map_or(0, |l| l.seq);
    // The frame in flight may predate the move: the one after it.
    cam.after(now + 1, Duration::from_secs(5))
        .map(|l| l.frame)
        .ok_or_else(|| ApiError::NoFrame(Some("no new frame in 5 s".into())))
}

/// Keep the next frame as a calibration photo (the bench's hands holding the board up in a
/// new pose first, when `hold`).
pub(super) fn capture(shared: &Shared, request: &Request) -> Answer {
    let b: CaptureBody = body_or_default(request)?;
    if b.hold {
        hands(shared)?.hold_board_up();
    }
    let frame = fresh_frame(shared)?;
    let options = photo_options(shared)?;
    let captured = lock(&shared.calibrating)?.capture(&frame, &options)?;
    Ok(json_reply(&captured))
}

/// The intrinsics from the photos so far; the pose in use is dropped with the old camera, so
/// no sort runs until the extrinsics are solved again.
pub(super) fn solve(shared: &Shared, request: &Request) -> Answer {
    let b: SolveBody = body_or_default(request)?;
    let square = lock(&shared.config)?.workspace.square_mm;
    let mut calibrating = lock(&shared.calibrating)?;
    let intrinsics = calibrating.solve(square, b.model)?;
    let reply = json_reply(&Calibrating::solved(intrinsics, square));
    drop(calibrating);
    shared.published.update(|s| s.calibrated = false);
    Ok(reply)
}

/// The board's pose from the next frame (the board laid on the table first, when `lay`).
pub(super) fn extrinsics(shared: &Shared, request: &Request) -> Answer {
    let b: ExtrinsicsBody = body_or_default(request)?;
    if b.lay {
        hands(shared)?.lay_board_down();
    }
    let frame = fresh_frame(shared)?;
    let geometry = lock(&shared.config)?.workspace;
    let (rms_px, toml, calibration) = {
        let mut calibrating = lock(&shared.calibrating)?;
        let (rms, toml) = calibrating.extrinsics(&frame, &geometry)?;
        (rms, toml, calibrating.calibration())
    };
    if let Some(c) = calibration {
        shared.live.calibration(c.camera, c.pose);
    }
    shared.published.update(|s| s.calibrated = true);
    shared
        .published
        .say("the camera is calibrated: the board's pose is solved".into());
    Ok(json_reply(&ExtrinsicsSolved { rms_px, toml }))
}

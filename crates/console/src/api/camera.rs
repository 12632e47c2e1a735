//! The camera's paths: frames, the MJPEG stream, detections, masks and the colour bands.

use std::time::Duration;

use hephaestus_config::edit::Setting;
use hephaestus_serve::{Reply, Request};
use hephaestus_vision::Detector;

use super::{Answer, body, json_reply, lock};
use crate::Shared;
use crate::error::ApiError;
use crate::pictures;
use crate::wire::{BallSeen, DetectionsReply, VisionBody, VisionReply, VisionSet};

pub(super) fn camera(shared: &Shared) -> Result<&std::sync::Arc<crate::camera::Camera>, ApiError> {
    shared.camera.as_ref().ok_or(ApiError::NoCamera)
}

pub(super) fn latest(shared: &Shared) -> Result<crate::camera::Latest, ApiError> {
    let cam = camera(shared)?;
    cam.latest()
        .ok_or_else(|| ApiError::NoFrame(cam.fault.lock().ok().and_then(|f| f.clone())))
}

/// The newest frame, with its number and age: an old one is said to be old, not passed off as
/// live.
pub(super) fn frame(shared: &Shared, request: &Request) -> Answer {
    let l = latest(shared)?;
    let jpeg = l.jpeg(request.param("overlay") == Some("1"))?;
    Ok(Reply::bytes(200, "image/jpeg", jpeg.to_vec())
        .with_header("x-frame", l.seq.to_string())
        .with_header("x-frame-age-ms", l.taken.elapsed().as_millis().to_string()))
}

/// MJPEG: each new frame as a part of a `multipart/x-mixed-replace` body.
pub(super) fn stream(shared: &Shared, request: &Request) -> Answer {
    let cam = camera(shared)?.clone();
    let overlay = request.param("overlay") == Some("1");
    let mut seq = 0;
    Ok(Reply::stream(
        "multipart/x-mixed-replace; boundary=frame",
        move || {
            let l = cam.after(seq, Duration::from_secs(2))?;
            seq = l.seq;
            let jpeg = l.jpeg(overlay).ok()?;
            let mut part = format!(
                "--frame\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\n\r\n",
                jpeg.len()
            )
            .into_bytes();
            part.extend_from_slice(&jpeg);
            part.extend_from_slice(b"\r\n");
            Some(part)
        },
    ))
}

/// The newest frame's detections; each ball in its colour on the page and, once calibrated,
/// its place in the robot frame (height-corrected, as the sort locates it).
pub(super) fn detections(shared: &Shared) -> Answer {
    let l = latest(shared)?;
    let calibration = lock(&shared.calibrating)?.calibration();
    let geometry = lock(&shared.config)?.workspace;
    let detector = camera(shared)?.detector().ok_or(ApiError::Stopped)?;
    let classes = &detector.config().classes;
    let d = &*l.detections;
    let balls = d
        .balls
        .iter()
        .map(|ball| BallSeen {
            ball,
            display_rgb: classes
                .get(ball.class)
                .map_or_else(|| ball.color.display_rgb(), |c| c.display_rgb()),
            robot_mm: calibration.and_then(|c| {
                let px = nalgebra::Vector2::new(ball.pixel[0], ball.pixel[1]);
                let (_, robot) = geometry.locate(&c.camera, &c.pose, &px, geometry.ball_radius_mm)?;
                Some([robot.x, robot.y, robot.z])
            }),
        })
        .collect();
    Ok(json_reply(&DetectionsReply {
        frame: l.seq,
        width: d.width,
        height: d.height,
        balls,
        rejected: &d.rejected,
        noise_regions: d.noise_regions,
        white_balance: d.white_balance,
    }))
}

pub(super) fn mask(shared: &Shared, request: &Request) -> Answer {
    let l = latest(shared)?;
    let detector = camera(shared)?.detector().ok_or(ApiError::Stopped)?;
    let class = request.param("class").filter(|c| !c.is_empty() && *c != "all");
    let m = pictures::mask(&l.frame, &detector, class)
        .ok_or_else(|| ApiError::NoSuchClass(class.unwrap_or("").to_owned()))?;
    let png = pictures::png(&m)?;
    Ok(Reply::bytes(200, "image/png", png))
}

pub(super) fn vision(shared: &Shared) -> Answer {
    let in_use = shared.camera.as_ref().and_then(|cam| cam.detector());
    let classes = match in_use {
        Some(d) => d.config().classes.clone(),
        None => lock(&shared.config)?.vision.classes.clone(),
    };
    Ok(json_reply(&VisionReply {
        display_rgb: classes.iter().map(|c| c.display_rgb()).collect(),
        classes,
        config_file: shared.config_path.clone(),
    }))
}

/// New bands, whole or not at all: checked as the configuration loader checks
/// `[[vision.classes]]` (the whole configuration with them: every bin's colour still a class
/// to sort, no overlaps), with `save` written into the configuration file through the safe edit
/// first, and only then used, from the next frame on.
pub(super) fn set_vision(shared: &Shared, request: &Request) -> Answer {
    let put: VisionBody = body(request)?;
    let cam = camera(shared)?;
    let mut config = lock(&shared.config)?.clone();
    config.vision.classes = put.classes.clone();
    config.validate().map_err(ApiError::Bands)?;
    let mut saved = None;
    if put.save {
        let path = shared.config_path.as_ref().ok_or(ApiError::Unmet(
            "no configuration file to save into: start the console with --config FILE",
        ))?;
        hephaestus_config::edit::write(path, &Setting::VisionClasses(put.classes)).map_err(ApiError::Edit)?;
        // The file is the truth: its bands, read back, are the ones used.
        crate::reload(&shared.config, path)?;
        config = lock(&shared.config)?.clone();
        saved = Some(path.clone());
        shared
            .published
            .say(format!("the colour bands were saved into {}", path.display()));
    }
    cam.use_detector(Detector::new(config.vision)?);
    Ok(json_reply(&VisionSet { applied: true, saved }))
}

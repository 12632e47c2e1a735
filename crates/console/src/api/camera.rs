//! The camera's paths: frames, the MJPEG stream, detections, masks and the colour bands.

use std::time::Duration;

use hephaestus_config::edit::Setting;
use hephaestus_serve::{Reply, Request};
use hephaestus_vision::ColorClass;
use serde::Deserialize;
use serde_json::{Value, json};

use super::{Answer, body, client, json_reply, lock};
use crate::pictures;
use crate::{ApiError, Shared};

pub(super) fn camera(shared: &Shared) -> Result<&std::sync::Arc<crate::camera::Camera>, ApiError> {
    shared.camera.as_ref().ok_or_else(|| {
        ApiError::new(
            503,
            "no camera: start the console with --camera-device or --camera-url",
        )
    })
}

pub(super) fn latest(shared: &Shared) -> Result<crate::camera::Latest, ApiError> {
    let cam = camera(shared)?;
    cam.latest().ok_or_else(|| {
        let fault = cam.fault.lock().ok().and_then(|f| f.clone());
        ApiError::new(
            503,
            &format!(
                "no frame yet{}",
                fault.map(|f| format!(": {f}")).unwrap_or_default()
            ),
        )
    })
}

pub(super) fn frame(shared: &Shared, request: &Request) -> Answer {
    let l = latest(shared)?;
    let jpeg = l
        .jpeg(request.param("overlay") == Some("1"))
        .map_err(|e| ApiError::new(500, &e))?;
    Ok(Reply::bytes(200, "image/jpeg", jpeg.to_vec()).with_header("x-frame", l.seq.to_string()))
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

/// The newest frame's detections; once calibrated, each ball's place in the robot frame too
/// (height-corrected, as the sort locates it).
pub(super) fn detections(shared: &Shared) -> Answer {
    let l = latest(shared)?;
    let mut v = serde_json::to_value(&*l.detections).unwrap_or(Value::Null);
    v["frame"] = json!(l.seq);
    let calibration = lock(&shared.calibrating)?.calibration();
    if let (Some(c), Some(balls)) = (calibration, v["balls"].as_array_mut()) {
        let geometry = lock(&shared.config)?.workspace;
        for (ball, found) in balls.iter_mut().zip(&l.detections.balls) {
            let px = nalgebra::Vector2::new(found.pixel[0], found.pixel[1]);
            let at = geometry.locate(&c.camera, &c.pose, &px, geometry.ball_radius_mm);
            ball["robot_mm"] = json!(at.map(|(_, robot)| [robot.x, robot.y, robot.z]));
        }
    }
    Ok(json_reply(&v))
}

pub(super) fn mask(shared: &Shared, request: &Request) -> Answer {
    let l = latest(shared)?;
    let detector = camera(shared)?
        .detector()
        .ok_or_else(|| ApiError::new(500, "the camera stopped"))?;
    let class = request.param("class").filter(|c| !c.is_empty() && *c != "all");
    let m = pictures::mask(&l.frame, &detector, class)
        .ok_or_else(|| ApiError::new(400, &format!("no class `{}` in [vision]", class.unwrap_or(""))))?;
    let png = pictures::png(&m).map_err(|e| ApiError::new(500, &e))?;
    Ok(Reply::bytes(200, "image/png", png))
}

pub(super) fn vision(shared: &Shared) -> Answer {
    let classes = match &shared.camera {
        Some(cam) => cam.detector().map(|d| d.config().classes.clone()),
        None => None,
    };
    let classes = classes.unwrap_or_else(|| {
        lock(&shared.config)
            .map(|c| c.vision.classes.clone())
            .unwrap_or_default()
    });
    Ok(json_reply(
        &json!({ "classes": classes, "config_file": shared.config_path }),
    ))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VisionPut {
    classes: Vec<ColorClass>,
    #[serde(default)]
    save: bool,
}

/// New bands: checked, used from the next frame on, and (`save`) written into the
/// configuration file through the same safe edit as teaching.
pub(super) fn set_vision(shared: &Shared, request: &Request) -> Answer {
    shared.control.claim(&client(request))?;
    let put: VisionPut = body(request)?;
    let mut vision = lock(&shared.config)?.vision.clone();
    vision.classes = put.classes.clone();
    let cam = camera(shared)?;
    cam.set_vision(vision.clone())
        .map_err(|e| ApiError::new(400, &e.to_string()))?;
    let mut saved = None;
    if put.save {
        let Some(path) = &shared.config_path else {
            return Err(ApiError::new(
                409,
                "no configuration file to save into: start the console with --config FILE",
            ));
        };
        hephaestus_config::edit::write(path, &Setting::VisionClasses(put.classes))
            .map_err(|e| ApiError::new(400, &e.to_string()))?;
        crate::reload(&shared.config, path)?;
        saved = Some(path.display().to_string());
        shared
            .published
            .say(format!("the colour bands were saved into {}", path.display()));
    }
    Ok(json_reply(&json!({ "applied": true, "saved": saved })))
}

//! The board-to-robot assistant: the board's frame on the picture, the tool tip touched onto
//! the board's corners one by one, the fit, and (when it holds) the fit written into the
//! configuration file, as `calibrate board-to-robot` does at a terminal.

use hephaestus_camera::BoardToRobot;
use hephaestus_config::edit::Setting;
use hephaestus_serve::Request;
use nalgebra::Vector3;
use serde::Deserialize;
use serde_json::json;

use super::{Answer, body, client, json_reply, lock};
use crate::calibrate::{ASSISTED_CORNERS, board_frame};
use crate::{ApiError, Shared};

/// How long a touch waits for the arm to be still.
const STILL_WAIT: std::time::Duration = std::time::Duration::from_secs(1);

/// The board's frame (on the picture once calibrated) and the corners touched so far.
pub(super) fn board(shared: &Shared) -> Answer {
    let calibration = lock(&shared.calibrating)?.calibration();
    let geometry = lock(&shared.config)?.workspace;
    let mut v = board_frame(calibration.as_ref(), &geometry);
    v["touched"] = json!(
        lock(&shared.touched)?
            .iter()
            .map(|(corner, p)| json!({ "corner": corner, "robot_mm": p }))
            .collect::<Vec<_>>()
    );
    Ok(json_reply(&v))
}

/// Record where the tool tip is as board corner `corner` (the arm still).
pub(super) fn touch(shared: &Shared, request: &Request) -> Answer {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Touch {
        corner: [u32; 2],
    }
    shared.control.claim(&client(request))?;
    let t: Touch = body(request)?;
    let [c, r] = t.corner;
    if c > 100 || r > 100 {
        return Err(ApiError::new(400, "a corner is [column, row], each 0–100"));
    }
    // The arm still: a second given for a move's last settling.
    let since = std::time::Instant::now();
    let s = loop {
        let s = shared
            .published
            .now()
            .ok_or_else(|| ApiError::new(500, "the console stopped"))?;
        if !s.moving && s.busy.is_none() {
            break s;
        }
        if since.elapsed() > STILL_WAIT {
            return Err(ApiError::new(
                409,
                "the arm is moving: touch a corner with the arm still",
            ));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut touched = lock(&shared.touched)?;
    touched.retain(|(corner, _)| *corner != t.corner);
    touched.push((t.corner, s.tool_mm));
    Ok(json_reply(
        &json!({ "corner": t.corner, "robot_mm": s.tool_mm, "touched": touched.len() }),
    ))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Fit {
    #[serde(default)]
    save: bool,
    /// The largest residual a fit may leave to be saved (mm).
    #[serde(default = "default_residual")]
    max_residual_mm: f64,
}

fn default_residual() -> f64 {
    5.0
}

/// Fit board-to-robot to the corners touched; with `save`, write it into the configuration
/// file when no corner is off by more than `max_residual_mm`, and use it from now on.
pub(super) fn fit(shared: &Shared, request: &Request) -> Answer {
    shared.control.claim(&client(request))?;
    let f: Fit = if request.body.is_empty() {
        Fit {
            save: false,
            max_residual_mm: default_residual(),
        }
    } else {
        body(request)?
    };
    if !(0.1..=100.0).contains(&f.max_residual_mm) {
        return Err(ApiError::new(400, "max_residual_mm must be 0.1–100"));
    }
    let (corners, points): (Vec<[u32; 2]>, Vec<Vector3<f64>>) = lock(&shared.touched)?
        .iter()
        .map(|(c, p)| (*c, Vector3::from(*p)))
        .unzip();
    let square = lock(&shared.config)?.workspace.square_mm;
    let fit = BoardToRobot::fit_corners(&corners, &points, square)
        .map_err(|e| ApiError::new(409, &e.to_string()))?;
    let worst = fit.worst_mm();
    let mut v = json!({ "points": fit.points, "matrix": fit.fit.matrix, "worst_mm": worst, "text": fit.to_string(), "saved": null });
    if f.save {
        if worst > f.max_residual_mm {
            return Err(ApiError::new(
                409,
                &format!(
                    "the fit is off by up to {worst:.2} mm (> {} mm): a corner touched or named wrongly? nothing written",
                    f.max_residual_mm
                ),
            ));
        }
        let Some(path) = &shared.config_path else {
            return Err(ApiError::new(
                409,
                "no configuration file to save into: start the console with --config FILE",
            ));
        };
        hephaestus_config::edit::write(path, &Setting::BoardToRobot(fit.fit.matrix))
            .map_err(|e| ApiError::new(409, &e.to_string()))?;
        crate::reload(&shared.config, path)?;
        shared.published.say(format!(
            "workspace.board_to_robot written to {} (largest residual {worst:.2} mm)",
            path.display()
        ));
        v["saved"] = json!(path.display().to_string());
    }
    Ok(json_reply(&v))
}

/// Forget the corners touched.
pub(super) fn clear(shared: &Shared, request: &Request) -> Answer {
    shared.control.claim(&client(request))?;
    lock(&shared.touched)?.clear();
    Ok(json_reply(
        &json!({ "touched": 0, "corners": ASSISTED_CORNERS.len() }),
    ))
}

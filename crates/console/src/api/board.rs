//! The board-to-robot assistant: the board's frame on the picture, the tool tip touched onto
//! the board's corners one by one, the fit, and (when it holds) the fit written into the
//! configuration file, as `calibrate board-to-robot` does at a terminal.

use hephaestus_camera::BoardToRobot;
use hephaestus_config::edit::Setting;
use hephaestus_serve::Request;
use nalgebra::Vector3;

use super::{Answer, body, body_or_default, json_reply, lock};
use crate::Shared;
use crate::calibrate::{ASSISTED_CORNERS, board_frame};
use crate::error::ApiError;
use crate::wire::{BoardCleared, ByCameraBody, FitBody, FitReply, TouchBody, Touched, TouchedView};

/// How long a touch waits for the arm to be still.
const STILL_WAIT: std::time::Duration = std::time::Duration::from_secs(1);

/// The board's frame (on the picture once calibrated) and the corners touched so far.
pub(super) fn board(shared: &Shared) -> Answer {
    let calibration = lock(&shared.calibrating)?.calibration();
    let geometry = lock(&shared.config)?.workspace;
    let mut frame = board_frame(calibration.as_ref(), &geometry);
    frame.touched = lock(&shared.touched)?
        .iter()
        .map(|&(corner, robot_mm)| TouchedView { corner, robot_mm })
        .collect();
    Ok(json_reply(&frame))
}

/// Record where the tool tip is as board corner `corner` (the arm still).
pub(super) fn touch(shared: &Shared, request: &Request) -> Answer {
    let t: TouchBody = body(request)?;
    let [c, r] = t.corner;
    if c > 100 || r > 100 {
        return Err(ApiError::field("corner", "is [column, row], each 0–100"));
    }
    // The arm still: a second given for a move's last settling.
    let since = std::time::Instant::now();
    let s = loop {
        let s = shared.published.now().ok_or(ApiError::Stopped)?;
        if !s.moving && s.busy.is_none() {
            break s;
        }
        if since.elapsed() > STILL_WAIT {
            return Err(ApiError::Moving);
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut touched = lock(&shared.touched)?;
    touched.retain(|(corner, _)| *corner != t.corner);
    touched.push((t.corner, s.tool_mm));
    Ok(json_reply(&Touched {
        corner: t.corner,
        robot_mm: s.tool_mm,
        touched: touched.len(),
    }))
}

/// Fit board-to-robot to the corners touched; with `save`, write it into the configuration
/// file when no corner is off by more than `max_residual_mm`, and use it from now on.
pub(super) fn fit(shared: &Shared, request: &Request) -> Answer {
    let f: FitBody = body_or_default(request)?;
    if !(0.1..=100.0).contains(&f.max_residual_mm) {
        return Err(ApiError::field("max_residual_mm", "must be 0.1–100"));
    }
    let (corners, points): (Vec<[u32; 2]>, Vec<Vector3<f64>>) = lock(&shared.touched)?
        .iter()
        .map(|(c, p)| (*c, Vector3::from(*p)))
        .unzip();
    let square = lock(&shared.config)?.workspace.square_mm;
    let fit = BoardToRobot::fit_corners(&corners, &points, square).map_err(ApiError::Fit)?;
    let worst_mm = fit.worst_mm();
    let mut saved = None;
    if f.save {
        if worst_mm > f.max_residual_mm {
            return Err(ApiError::Residual {
                worst_mm,
                max_mm: f.max_residual_mm,
            });
        }
        let path = shared.config_path.as_ref().ok_or(ApiError::Unmet(
            "no configuration file to save into: start the console with --config FILE",
        ))?;
        hephaestus_config::edit::write(path, &Setting::BoardToRobot(fit.fit.matrix))
            .map_err(ApiError::Edit)?;
        crate::reload(&shared.config, path)?;
        shared.published.say(format!(
            "workspace.board_to_robot written to {} (largest residual {worst_mm:.2} mm)",
            path.display()
        ));
        saved = Some(path.clone());
    }
    Ok(json_reply(&FitReply {
        text: fit.to_string(),
        matrix: fit.fit.matrix,
        points: fit.points,
        worst_mm,
        saved,
    }))
}

/// Forget the corners touched.
pub(super) fn clear(shared: &Shared) -> Answer {
    lock(&shared.touched)?.clear();
    Ok(json_reply(&BoardCleared {
        touched: 0,
        corners: ASSISTED_CORNERS.len(),
    }))
}

/// Calibrate the arm by the camera (`POST /api/board/camera`): the job for the arm's thread,
/// its body checked first.
pub(super) fn by_camera(shared: &Shared, request: &Request) -> Result<crate::worker::Job, ApiError> {
    let b: ByCameraBody = body_or_default(request)?;
    if !(4..=40).contains(&b.poses) {
        return Err(ApiError::field("poses", "must be 4–40"));
    }
    if !(0.1..=100.0).contains(&b.max_residual_mm) {
        return Err(ApiError::field("max_residual_mm", "must be 0.1–100"));
    }
    let color = b.color.trim();
    if color.is_empty() || color.len() > 32 {
        return Err(ApiError::field("color", "must name the ball's colour"));
    }
    if !b.held && shared.hands.is_none() {
        return Err(ApiError::Unmet(
            "put a ball into the gripper first (open it, put the ball in, close it), then ask with the ball held",
        ));
    }
    Ok(crate::worker::Job::ByCamera(
        hephaestus_bench::ArmByCameraOptions {
            poses: b.poses,
            color: color.into(),
            offsets: b.offsets,
            max_residual_mm: b.max_residual_mm,
            held: b.held,
        },
    ))
}

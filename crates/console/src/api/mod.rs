//! The JSON API (`docs/CONSOLE_API.md`): every request through the door ([`crate::gate`]),
//! found in the one table of routes ([`crate::routes`]), its control checked when the route
//! needs it, and answered with a serde type ([`crate::wire`]); an error is
//! `{"error": MESSAGE, "status": N}` with the status its cause chooses.

use std::sync::atomic::Ordering;
use std::time::Duration;

use hephaestus_serve::{Reply, Request};
use hephaestus_vision::BallColor;
use nalgebra::Vector3;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::ApiError;
use crate::routes::{Access, Route};
use crate::wire::{
    AckBody, Acked, BinView, CameraView, ControlGranted, ControlReleased, ErrorReply, SceneReply, StateReply,
    Stopped, TakeBody,
};
use crate::{Shared, page};

mod arm;
mod board;
mod calibration;
mod camera;

pub(crate) use arm::order;
pub(crate) use calibration::fresh_frame;

/// The state events' least spacing (50 a second at most).
const EVENT_SPACING: Duration = Duration::from_millis(20);

/// What the page may load and do: its own script, style and pictures, nothing inline.
const CONTENT_SECURITY_POLICY: &str = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob:; connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

pub(crate) type Answer = Result<Reply, ApiError>;

/// The answer to `request`.
pub(crate) fn answer(shared: &Shared, request: &Request) -> Reply {
    let reply = respond(shared, request).unwrap_or_else(|e| error_reply(&e));
    reply
        .with_header("cache-control", "no-store")
        .with_header("x-content-type-options", "nosniff")
        .with_header("referrer-policy", "no-referrer")
        .with_header("x-frame-options", "DENY")
}

fn respond(shared: &Shared, request: &Request) -> Answer {
    let Some(gate) = shared.gate.get() else {
        return Err(ApiError::Unmet("the console is starting"));
    };
    let found = crate::routes::find(&request.method, &request.path);
    let page = found.as_ref().is_ok_and(|e| e.access == Access::Page);
    gate.check(request, page)?;
    let entry = found?;
    if entry.access == Access::Control {
        shared.control.check(secret(request))?;
    }
    route(shared, request, entry.route)
}

pub(crate) fn error_reply(e: &ApiError) -> Reply {
    let body = ErrorReply {
        error: e.to_string(),
        status: e.status(),
    };
    json_status(e.status(), &body)
}

/// `value` as a 200 JSON answer.
pub(crate) fn json_reply<T: Serialize + ?Sized>(value: &T) -> Reply {
    json_status(200, value)
}

fn json_status<T: Serialize + ?Sized>(status: u16, value: &T) -> Reply {
    // The wire types are plain data: serialising them cannot fail.
    let body = serde_json::to_vec(value).unwrap_or_default();
    Reply::bytes(status, "application/json", body)
}

/// The control secret a request carries (`X-Control`).
pub(crate) fn secret(request: &Request) -> Option<&str> {
    request.header("x-control")
}

/// The body as `T` (none at all: `T`'s default, for the bodies whose every field has one).
pub(crate) fn body<T: DeserializeOwned>(request: &Request) -> Result<T, ApiError> {
    serde_json::from_slice(&request.body).map_err(ApiError::Body)
}

/// The body as `T`, or `T::default()` when the request has none.
pub(crate) fn body_or_default<T: DeserializeOwned + Default>(request: &Request) -> Result<T, ApiError> {
    if request.body.iter().all(u8::is_ascii_whitespace) {
        Ok(T::default())
    } else {
        body(request)
    }
}

fn route(shared: &Shared, request: &Request, route: Route) -> Answer {
    match route {
        Route::Page => page_reply(shared, request),
        Route::App => Ok(Reply::bytes(
            200,
            "text/javascript; charset=utf-8",
            page::APP.into(),
        )),
        Route::Style => Ok(Reply::bytes(200, "text/css; charset=utf-8", page::STYLE.into())),
        Route::State => state(shared).map(|s| json_reply(&s)),
        Route::Scene => scene(shared),
        Route::Events => Ok(events(shared, request)),
        Route::Frame => camera::frame(shared, request),
        Route::Stream => camera::stream(shared, request),
        Route::Detections => camera::detections(shared),
        Route::Mask => camera::mask(shared, request),
        Route::Vision => camera::vision(shared),
        Route::SetVision => camera::set_vision(shared, request),
        Route::TakeControl => {
            let b: TakeBody = body_or_default(request)?;
            let granted = shared.control.take(secret(request), b.name.as_deref())?;
            shared
                .published
                .update(|s| s.control = Some(granted.holder.clone()));
            Ok(json_reply(&ControlGranted {
                secret: granted.secret,
                holder: granted.holder,
            }))
        }
        Route::ReleaseControl => {
            shared.control.release(secret(request))?;
            shared.published.update(|s| s.control = None);
            Ok(json_reply(&ControlReleased { released: true }))
        }
        Route::Ack => {
            let b: AckBody = body(request)?;
            shared.control.ack(secret(request), b.id)?;
            Ok(json_reply(&Acked { read: b.id }))
        }
        Route::Stop => {
            shared.stop.store(true, Ordering::SeqCst);
            let who = shared.control.holder();
            shared.published.say(match who {
                Some(h) if shared.control.check(secret(request)).is_ok() => format!("STOP ({h})"),
                _ => "STOP".to_owned(),
            });
            Ok(json_reply(&Stopped { stopped: true }))
        }
        Route::Jog => arm::order(shared, arm::jog(request)?),
        Route::Move => arm::order(shared, arm::moved(request)?),
        Route::Gripper => arm::order(shared, arm::gripper(request)?),
        Route::Teach => arm::order(shared, arm::teach(request)?),
        Route::SortStart => arm::order(shared, crate::worker::Job::Sort),
        Route::SortStop => arm::sort_stop(shared),
        Route::Reconnect => arm::order(shared, crate::worker::Job::Reconnect),
        Route::Balls => arm::balls(shared, request),
        Route::Corners => calibration::corners(shared),
        Route::Board => board::board(shared),
        Route::BoardTouch => board::touch(shared, request),
        Route::BoardFit => board::fit(shared, request),
        Route::BoardByCamera => arm::order(shared, board::by_camera(shared, request)?),
        Route::BoardClear => board::clear(shared),
        Route::Calibration => calibration::view(shared),
        Route::CalibrationCapture => calibration::capture(shared, request),
        Route::CalibrationSolve => calibration::solve(shared, request),
        Route::CalibrationExtrinsics => calibration::extrinsics(shared, request),
        Route::CalibrationClear => {
            lock(&shared.calibrating)?.clear();
            calibration::view(shared)
        }
        Route::Plot => plot(shared, &request.path["/api/plots/".len()..]),
    }
}

/// The page; opened with its token in the address, it trades it for a cookie and drops it from
/// the address bar (history, screenshots, a Referer).
fn page_reply(shared: &Shared, request: &Request) -> Answer {
    if request.param("token").is_some()
        && let Some(cookie) = shared.gate.get().and_then(crate::gate::Gate::cookie)
    {
        return Ok(Reply::bytes(303, "text/plain; charset=utf-8", Vec::new())
            .with_header("location", "/")
            .with_header("set-cookie", cookie));
    }
    Ok(Reply::bytes(200, "text/html; charset=utf-8", page::INDEX.into())
        .with_header("content-security-policy", CONTENT_SECURITY_POLICY))
}

/// What the stick figures are drawn among: the board's corners and the bins (robot frame, mm),
/// the table's floor, the bins' colours and the classes the teach menu offers.
fn scene(shared: &Shared) -> Answer {
    let config = lock(&shared.config)?;
    let board = crate::calibrate::printed_board(&config.workspace);
    let (w, h) = (
        (board.cols + 1) as f64 * board.square_mm,
        (board.rows + 1) as f64 * board.square_mm,
    );
    let s = board.square_mm;
    let board_mm = [(-s, -s), (w - s, -s), (w - s, h - s), (-s, h - s)]
        .into_iter()
        .map(|(x, y)| {
            config
                .workspace
                .board_to_robot
                .apply(&Vector3::new(x, y, 0.0))
                .into()
        })
        .collect();
    let bins = (config.sorter.bins_on_table().iter())
        .map(|b| BinView {
            color: b.color.clone(),
            rgb: b.rgb,
            center_mm: b.center_mm,
            half_size_mm: b.half_size_mm,
            height_mm: b.height_mm,
        })
        .collect();
    // A bin takes only a ball to sort: the classes recognised to be rejected are not offered.
    let classes: Vec<BallColor> = (config.vision.classes.iter())
        .filter(|c| c.target)
        .map(|c| c.name.clone())
        .collect();
    Ok(json_reply(&SceneReply {
        board_mm,
        bins,
        floor_mm: config.arm.min_tool_z_mm,
        classes,
        home_mm: config.sorter.home_mm,
    }))
}

/// One of the last sort's pictures.
fn plot(shared: &Shared, name: &str) -> Answer {
    let plots = lock(&shared.plots)?;
    let (_, png) = plots
        .iter()
        .find(|(n, _)| n == name)
        .ok_or_else(|| ApiError::NoSuchPicture(name.to_owned()))?;
    Ok(Reply::bytes(200, "image/png", png.to_vec()))
}

pub(crate) fn lock<T>(m: &std::sync::Mutex<T>) -> Result<std::sync::MutexGuard<'_, T>, ApiError> {
    m.lock().map_err(|_| ApiError::Stopped)
}

fn state(shared: &Shared) -> Result<StateReply, ApiError> {
    let state = shared.published.now().ok_or(ApiError::Stopped)?;
    Ok(StateReply {
        state,
        camera: shared.camera.as_ref().map(|c| c.view()),
        hands: shared.hands.is_some(),
        config_file: shared.config_path.clone(),
    })
}

/// The camera as the state shows it.
impl crate::camera::Camera {
    fn view(&self) -> CameraView {
        let age = self.age();
        CameraView {
            fps: self.fps(),
            fault: self.fault.lock().ok().and_then(|f| f.clone()),
            frame: self.latest().map(|l| l.seq),
            age_s: age.map(|a| a.as_secs_f64()),
            stale: age.is_none_or(|a| a > crate::camera::STALE),
        }
    }
}

/// Server-sent events: the state at once, then on every change, at most 50 a second, each with
/// its `id:`. Opened with the controller's secret (`X-Control`), it is the stream its control
/// rests on: the controller acknowledges the ids it reads.
fn events(shared: &Shared, request: &Request) -> Reply {
    // The stream's producer outlives this call: it holds what it reads by `Arc`s of its own.
    let published = shared.published.clone();
    let open = shared.control.stream(secret(request));
    let mut seq = 0;
    let mut first = true;
    Reply::stream("text/event-stream", move || {
        if !first {
            std::thread::sleep(EVENT_SPACING);
        }
        first = false;
        let s = published.after(seq, Duration::from_millis(250))?;
        seq = s.seq;
        let data = serde_json::to_string(&s).ok()?;
        let id = open.next_event();
        Some(format!("id: {id}\ndata: {data}\n\n").into_bytes())
    })
}

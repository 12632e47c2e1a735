//! The JSON API (`docs/CONSOLE_API.md`): every request checked (the Host a loopback console
//! answers to, the token, a browser's Origin on anything that changes something), routed, and
//! answered in JSON; an error is `{"error": MESSAGE, "status": N}` with the status that fits.

use std::sync::atomic::Ordering;
use std::time::Duration;

use hephaestus_serve::{Reply, Request};
use hephaestus_vision::BallColor;
use nalgebra::Vector3;
use serde::Deserialize;
use serde_json::{Value, json};

use crate::worker::Job;
use crate::{ApiError, Shared, page};

mod arm;
mod board;
mod calibration;
mod camera;

use arm::{balls, gripper, jog, moved, order, teach};
use calibration::{calibration_view, capture, corners, extrinsics, solve};
pub(crate) use calibration::{solve_extrinsics, solve_intrinsics, take_photo};
use camera::{detections, frame, mask, set_vision, stream, vision};

/// The state events' least spacing (50 a second at most).
const EVENT_SPACING: Duration = Duration::from_millis(20);

pub(crate) type Answer = Result<Reply, ApiError>;

/// The answer to `request`.
pub(crate) fn answer(shared: &Shared, request: &Request) -> Reply {
    let answered = check(shared, request).and_then(|()| route(shared, request));
    match answered {
        Ok(reply) => reply.with_header("cache-control", "no-store"),
        Err(e) => error_reply(&e),
    }
}

pub(crate) fn error_reply(e: &ApiError) -> Reply {
    let body = json!({ "error": e.message, "status": e.status });
    Reply::bytes(e.status, "application/json", body.to_string().into_bytes())
        .with_header("cache-control", "no-store")
}

pub(crate) fn json_reply(value: &Value) -> Reply {
    Reply::bytes(200, "application/json", value.to_string().into_bytes())
}

/// Who may ask: a loopback console answers only to its own host names (a page on another
/// site that rebinds its name to 127.0.0.1 is turned away); with a token every request must
/// carry it; whatever changes something must come from the console's own page, if from a
/// browser at all.
fn check(shared: &Shared, request: &Request) -> Result<(), ApiError> {
    let host = request.header("host").unwrap_or("");
    let port = shared.port.load(Ordering::SeqCst);
    if shared.loopback {
        let ours = ["127.0.0.1", "localhost", "[::1]"]
            .iter()
            .any(|h| host == format!("{h}:{port}"));
        if !ours {
            return Err(ApiError::new(
                403,
                &format!("this console answers to 127.0.0.1:{port}, not `{host}`"),
            ));
        }
    }
    if let Some(token) = &shared.token {
        let bearer = request
            .header("authorization")
            .and_then(|a| a.strip_prefix("Bearer "));
        let given = bearer.or_else(|| request.param("token"));
        if given != Some(token.as_str()) {
            return Err(ApiError::new(
                401,
                "this console needs its token (?token=… or Authorization: Bearer …)",
            ));
        }
    }
    if request.method != "GET"
        && let Some(origin) = request.header("origin")
        && origin != format!("http://{host}")
    {
        return Err(ApiError::new(
            403,
            &format!("a request from {origin} may not change this console"),
        ));
    }
    Ok(())
}

/// The client a request comes from (the page sends its id; a script may).
pub(crate) fn client(request: &Request) -> String {
    let id = request
        .header("x-client")
        .or_else(|| request.param("client"))
        .unwrap_or("script");
    id.chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
        .take(40)
        .collect()
}

pub(crate) fn body<T: for<'de> Deserialize<'de>>(request: &Request) -> Result<T, ApiError> {
    serde_json::from_slice(&request.body).map_err(|e| ApiError::new(400, &format!("the body: {e}")))
}

fn route(shared: &Shared, request: &Request) -> Answer {
    let path = request.path.as_str();
    match (request.method.as_str(), path) {
        ("GET", "/" | "/index.html") => Ok(Reply::bytes(200, "text/html; charset=utf-8", page::INDEX.into())),
        ("GET", "/app.js") => Ok(Reply::bytes(
            200,
            "text/javascript; charset=utf-8",
            page::APP.into(),
        )),
        ("GET", "/style.css") => Ok(Reply::bytes(200, "text/css; charset=utf-8", page::STYLE.into())),
        ("GET", "/api/state") => state(shared).map(|s| json_reply(&s)),
        ("GET", "/api/scene") => scene(shared),
        ("GET", "/api/events") => Ok(events(shared, request)),
        ("GET", "/api/frame.jpg") => frame(shared, request),
        ("GET", "/api/stream") => stream(shared, request),
        ("GET", "/api/detections") => detections(shared),
        ("GET", "/api/mask.png") => mask(shared, request),
        ("GET", "/api/vision") => vision(shared),
        ("PUT", "/api/vision") => set_vision(shared, request),
        ("POST", "/api/control") => {
            shared.control.claim(&client(request))?;
            Ok(json_reply(&json!({ "control": client(request) })))
        }
        ("POST", "/api/control/release") => {
            shared.control.release(&client(request));
            Ok(json_reply(&json!({ "control": null })))
        }
        ("POST", "/api/stop") => {
            shared.stop.store(true, Ordering::SeqCst);
            shared.published.say(format!("STOP ({})", client(request)));
            Ok(json_reply(&json!({ "stopped": true })))
        }
        ("POST", "/api/jog") => order(shared, request, jog(request)?),
        ("POST", "/api/move") => order(shared, request, moved(request)?),
        ("POST", "/api/gripper") => order(shared, request, gripper(request)?),
        ("POST", "/api/teach") => order(shared, request, teach(request)?),
        ("POST", "/api/sort/start") => order(shared, request, Job::Sort),
        ("POST", "/api/reconnect") => order(shared, request, Job::Reconnect),
        ("POST", "/api/sort/stop") => {
            shared.control.claim(&client(request))?;
            let running = shared.published.now().is_some_and(|s| s.sort.running);
            if running {
                shared.stop.store(true, Ordering::SeqCst);
            }
            Ok(json_reply(&json!({ "stopping": running })))
        }
        ("POST", "/api/balls") => balls(shared, request),
        ("GET", "/api/corners") => corners(shared),
        ("GET", "/api/board") => board::board(shared),
        ("POST", "/api/board/touch") => board::touch(shared, request),
        ("POST", "/api/board/fit") => board::fit(shared, request),
        ("POST", "/api/board/clear") => board::clear(shared, request),
        ("GET", "/api/calibration") => calibration_view(shared),
        ("POST", "/api/calibration/capture") => capture(shared, request),
        ("POST", "/api/calibration/solve") => solve(shared, request),
        ("POST", "/api/calibration/extrinsics") => extrinsics(shared, request),
        ("POST", "/api/calibration/clear") => {
            shared.control.claim(&client(request))?;
            lock(&shared.calibrating)?.clear();
            calibration_view(shared)
        }
        ("GET", p) if p.starts_with("/api/plots/") => plot(shared, &p["/api/plots/".len()..]),
        (_, p) if known(p) => Err(ApiError::new(
            405,
            &format!("{} is not answered at {p}", request.method),
        )),
        (_, p) => Err(ApiError::new(
            404,
            &format!("no such path: {p} (see docs/CONSOLE_API.md)"),
        )),
    }
}

/// Every path the API answers, whatever the method.
fn known(path: &str) -> bool {
    const PATHS: [&str; 26] = [
        "/",
        "/index.html",
        "/app.js",
        "/style.css",
        "/api/state",
        "/api/scene",
        "/api/events",
        "/api/frame.jpg",
        "/api/stream",
        "/api/detections",
        "/api/mask.png",
        "/api/vision",
        "/api/control",
        "/api/control/release",
        "/api/stop",
        "/api/jog",
        "/api/move",
        "/api/gripper",
        "/api/teach",
        "/api/sort/start",
        "/api/sort/stop",
        "/api/reconnect",
        "/api/balls",
        "/api/corners",
        "/api/board",
        "/api/calibration",
    ];
    PATHS.contains(&path)
        || path.starts_with("/api/calibration/")
        || path.starts_with("/api/board/")
        || path.starts_with("/api/plots/")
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
    let corners: Vec<[f64; 3]> = [(-s, -s), (w - s, -s), (w - s, h - s), (-s, h - s)]
        .into_iter()
        .map(|(x, y)| {
            config
                .workspace
                .board_to_robot
                .apply(&Vector3::new(x, y, 0.0))
                .into()
        })
        .collect();
    let bins: Vec<Value> = config
        .sorter
        .bins_on_table()
        .iter()
        .map(|b| json!({ "color": b.color, "rgb": b.rgb, "center_mm": b.center_mm, "half_size_mm": b.half_size_mm, "height_mm": b.height_mm }))
        .collect();
    // A bin takes only a ball to sort: the classes recognised to be rejected are not offered.
    let classes: Vec<&BallColor> = (config.vision.classes.iter())
        .filter(|c| c.target)
        .map(|c| &c.name)
        .collect();
    Ok(json_reply(&json!({
        "board_mm": corners,
        "bins": bins,
        "floor_mm": config.arm.min_tool_z_mm,
        "classes": classes,
        "home_mm": config.sorter.home_mm,
    })))
}

/// One of the last sort's pictures.
fn plot(shared: &Shared, name: &str) -> Answer {
    let plots = lock(&shared.plots)?;
    let (_, png) = plots
        .iter()
        .find(|(n, _)| n == name)
        .ok_or_else(|| ApiError::new(404, &format!("no picture `{name}` of the last sort")))?;
    Ok(Reply::bytes(200, "image/png", png.to_vec()))
}

pub(crate) fn lock<T>(m: &std::sync::Mutex<T>) -> Result<std::sync::MutexGuard<'_, T>, ApiError> {
    m.lock().map_err(|_| ApiError::new(500, "the console stopped"))
}

fn state(shared: &Shared) -> Result<Value, ApiError> {
    let s = shared
        .published
        .now()
        .ok_or_else(|| ApiError::new(500, "the console stopped"))?;
    let mut v = serde_json::to_value(&s).unwrap_or(Value::Null);
    if let Some(cam) = &shared.camera {
        v["camera"] = json!({
            "fps": cam.fps.lock().map(|f| *f).unwrap_or(0.0),
            "fault": cam.fault.lock().ok().and_then(|f| f.clone()),
            "frame": cam.latest().map(|l| l.seq),
        });
    }
    v["hands"] = json!(shared.hands.is_some());
    v["config_file"] = json!(shared.config_path.as_ref().map(|p| p.display().to_string()));
    Ok(v)
}

/// Server-sent events: the state at once, then on every change, at most 50 a second. The
/// client's stream held open is what keeps its control.
fn events(shared: &Shared, request: &Request) -> Reply {
    // The stream's producer outlives this call: it holds what it reads by `Arc`s of its own.
    let published = shared.published.clone();
    let open = shared.control.stream(&client(request));
    let mut seq = 0;
    let mut first = true;
    Reply::stream("text/event-stream", move || {
        let _open = &open;
        if !first {
            std::thread::sleep(EVENT_SPACING);
        }
        first = false;
        let s = published.after(seq, Duration::from_millis(250))?;
        seq = s.seq;
        let data = serde_json::to_string(&s).ok()?;
        Some(format!("data: {data}\n\n").into_bytes())
    })
}

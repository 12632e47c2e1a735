//! The JSON API (`docs/CONSOLE_API.md`): every request checked (the Host a loopback console
//! answers to, the token, a browser's Origin on anything that changes something), routed, and
//! answered in JSON; an error is `{"error": MESSAGE, "status": N}` with the status that fits.

use std::sync::atomic::Ordering;
use std::sync::mpsc::RecvTimeoutError;
use std::time::Duration;

use hephaestus_bench::{Jog, Taught};
use hephaestus_camera::PhotoOptions;
use hephaestus_config::edit::Setting;
use hephaestus_kinematics::units::radians;
use hephaestus_serve::{Reply, Request};
use hephaestus_vision::{BallColor, ColorClass};
use nalgebra::Vector3;
use serde::Deserialize;
use serde_json::{Value, json};

use crate::worker::{Job, Order};
use crate::{ApiError, Shared, calibrate, page, pictures};

/// The longest a move is waited for before its request is answered anyway.
const MOVE_WAIT: Duration = Duration::from_secs(120);
/// The state events' least spacing (50 a second at most).
const EVENT_SPACING: Duration = Duration::from_millis(20);
/// The largest jog step (mm, °).
const MAX_STEP_MM: f64 = 50.0;
const MAX_STEP_DEG: f64 = 30.0;

type Answer = Result<Reply, ApiError>;

/// The answer to `request`.
pub(crate) fn answer(shared: &Shared, request: &Request) -> Reply {
    let answered = check(shared, request).and_then(|()| route(shared, request));
    match answered {
        Ok(reply) => reply.with_header("cache-control", "no-store"),
        Err(e) => error_reply(&e),
    }
}

fn error_reply(e: &ApiError) -> Reply {
    let body = json!({ "error": e.message, "status": e.status });
    Reply::bytes(e.status, "application/json", body.to_string().into_bytes())
        .with_header("cache-control", "no-store")
}

fn json_reply(value: &Value) -> Reply {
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
fn client(request: &Request) -> String {
    let id = request
        .header("x-client")
        .or_else(|| request.param("client"))
        .unwrap_or("script");
    id.chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
        .take(40)
        .collect()
}

fn body<T: for<'de> Deserialize<'de>>(request: &Request) -> Result<T, ApiError> {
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
        ("GET", "/api/board") => board(shared),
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
        "/api/balls",
        "/api/corners",
        "/api/board",
        "/api/calibration",
        "/api/calibration/capture",
    ];
    PATHS.contains(&path) || path.starts_with("/api/calibration/") || path.starts_with("/api/plots/")
}

/// What the stick figures are drawn among: the board's corners and the bins (robot frame, mm),
/// the table's floor, the bins' colours and the classes the teach menu offers.
fn scene(shared: &Shared) -> Answer {
    let config = lock(&shared.config)?;
    let board = hephaestus_camera::Board {
        square_mm: config.workspace.square_mm,
        ..hephaestus_camera::Board::printed()
    };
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
    let classes: Vec<&BallColor> = config.vision.classes.iter().map(|c| &c.name).collect();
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

fn lock<T>(m: &std::sync::Mutex<T>) -> Result<std::sync::MutexGuard<'_, T>, ApiError> {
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

fn camera(shared: &Shared) -> Result<&std::sync::Arc<crate::camera::Camera>, ApiError> {
    shared.camera.as_ref().ok_or_else(|| {
        ApiError::new(
            503,
            "no camera: start the console with --camera-device or --camera-url",
        )
    })
}

fn latest(shared: &Shared) -> Result<crate::camera::Latest, ApiError> {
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

fn frame(shared: &Shared, request: &Request) -> Answer {
    let l = latest(shared)?;
    let jpeg = l
        .jpeg(request.param("overlay") == Some("1"))
        .map_err(|e| ApiError::new(500, &e))?;
    Ok(Reply::bytes(200, "image/jpeg", jpeg.to_vec()).with_header("x-frame", l.seq.to_string()))
}

/// MJPEG: each new frame as a part of a `multipart/x-mixed-replace` body.
fn stream(shared: &Shared, request: &Request) -> Answer {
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
fn detections(shared: &Shared) -> Answer {
    let l = latest(shared)?;
    let mut v = serde_json::to_value(&*l.detections).unwrap_or(Value::Null);
    v["frame"] = json!(l.seq);
    let calibration = *lock(&shared.calibration)?;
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

fn mask(shared: &Shared, request: &Request) -> Answer {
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

fn vision(shared: &Shared) -> Answer {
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
fn set_vision(shared: &Shared, request: &Request) -> Answer {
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
        lock(&shared.config)?.vision = vision;
        saved = Some(path.display().to_string());
        shared
            .published
            .say(format!("the colour bands were saved into {}", path.display()));
    }
    Ok(json_reply(&json!({ "applied": true, "saved": saved })))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JogBody {
    axis: Option<String>,
    step_mm: Option<f64>,
    joint: Option<usize>,
    step_deg: Option<f64>,
}

fn finite(v: f64, what: &str, max: f64) -> Result<f64, ApiError> {
    if v.is_finite() && v.abs() <= max {
        Ok(v)
    } else {
        Err(ApiError::new(
            400,
            &format!("{what} must be a number within ±{max}, got {v}"),
        ))
    }
}

fn jog(request: &Request) -> Result<Job, ApiError> {
    let j: JogBody = body(request)?;
    match (j.axis.as_deref(), j.step_mm, j.joint, j.step_deg) {
        (Some(axis), Some(step), None, None) => {
            let axis = ["x", "y", "z"]
                .iter()
                .position(|a| *a == axis)
                .ok_or_else(|| ApiError::new(400, &format!("axis must be x, y or z, not `{axis}`")))?;
            let step_mm = finite(step, "step_mm", MAX_STEP_MM)?;
            Ok(Job::Jog(Jog::Tool { axis, step_mm }))
        }
        (None, None, Some(joint @ 1..=3), Some(step)) => Ok(Job::Jog(Jog::Joint {
            joint: joint - 1,
            step_rad: radians(finite(step, "step_deg", MAX_STEP_DEG)?),
        })),
        (None, None, Some(joint), Some(_)) => Err(ApiError::new(
            400,
            &format!("joint must be 1, 2 or 3, not {joint}"),
        )),
        _ => Err(ApiError::new(
            400,
            "a jog is {\"axis\": \"x\", \"step_mm\": 5} or {\"joint\": 1, \"step_deg\": 2}",
        )),
    }
}

fn moved(request: &Request) -> Result<Job, ApiError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct MoveBody {
        tool_mm: [f64; 3],
    }
    let m: MoveBody = body(request)?;
    let [x, y, z] = m.tool_mm;
    for (v, name) in [(x, "x"), (y, "y"), (z, "z")] {
        finite(v, &format!("tool_mm {name}"), 10_000.0)?;
    }
    Ok(Job::Move(Vector3::new(x, y, z)))
}

fn gripper(request: &Request) -> Result<Job, ApiError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct GripperBody {
        closed: bool,
    }
    let g: GripperBody = body(request)?;
    Ok(Job::Gripper(g.closed))
}

fn teach(request: &Request) -> Result<Job, ApiError> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct TeachBody {
        what: String,
        color: Option<String>,
    }
    let t: TeachBody = body(request)?;
    match (t.what.as_str(), t.color) {
        ("home", None) => Ok(Job::Teach(Taught::Home)),
        ("bin", Some(color)) if !color.trim().is_empty() => {
            Ok(Job::Teach(Taught::Bin(BallColor::from(color.trim()))))
        }
        _ => Err(ApiError::new(
            400,
            "teach {\"what\": \"home\"} or {\"what\": \"bin\", \"color\": \"red\"}",
        )),
    }
}

/// Hand `job` to the arm's thread (once the client has control and the arm is free) and wait
/// for its answer (a sort answers as it starts).
fn order(shared: &Shared, request: &Request, job: Job) -> Answer {
    shared.control.claim(&client(request))?;
    if shared
        .working
        .compare_exchange(false, true, Ordering::SeqCst, Ordering::SeqCst)
        .is_err()
    {
        let busy = shared.published.now().and_then(|s| s.busy).unwrap_or("command");
        return Err(ApiError::new(
            409,
            &format!("the arm is busy with a {busy}: wait for it, or STOP"),
        ));
    }
    let (answer, answered) = std::sync::mpsc::channel();
    let sent = lock(&shared.orders)?.send(Order { job, answer });
    if sent.is_err() {
        shared.working.store(false, Ordering::SeqCst);
        return Err(ApiError::new(503, "the arm's thread has ended"));
    }
    match answered.recv_timeout(MOVE_WAIT) {
        Ok(Ok(v)) => Ok(json_reply(&v)),
        Ok(Err(e)) => Err(e),
        Err(RecvTimeoutError::Timeout) => Err(ApiError::new(
            504,
            "no answer from the arm in 120 s; it may still be moving",
        )),
        Err(RecvTimeoutError::Disconnected) => Err(ApiError::new(503, "the arm's thread has ended")),
    }
}

fn hands(shared: &Shared) -> Result<&dyn crate::Hands, ApiError> {
    shared.hands.as_deref().ok_or_else(|| {
        ApiError::new(
            409,
            "only the simulated bench has hands: put the balls down yourself",
        )
    })
}

fn balls(shared: &Shared, request: &Request) -> Answer {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct BallsBody {
        n: usize,
        #[serde(default)]
        seed: u64,
    }
    shared.control.claim(&client(request))?;
    let b: BallsBody = body(request)?;
    if !(1..=12).contains(&b.n) {
        return Err(ApiError::new(400, "n must be 1–12"));
    }
    let put = hands(shared)?.put_balls(b.n, b.seed);
    Ok(json_reply(&json!({ "put": put })))
}

fn photo_options(shared: &Shared) -> Result<PhotoOptions, ApiError> {
    Ok(PhotoOptions::new(lock(&shared.config)?.workspace.square_mm))
}

/// The board in the newest frame: its corners, or why none.
fn corners(shared: &Shared) -> Answer {
    let l = latest(shared)?;
    let gray = image::DynamicImage::ImageRgb8((*l.frame).clone()).to_luma8();
    let photo = hephaestus_camera::find_board("live", &gray, &photo_options(shared)?);
    let v = match calibrate::found(&photo) {
        Ok(found) => json!({ "frame": l.seq, "board": found }),
        Err(miss) => json!({ "frame": l.seq, "board": null, "miss": miss }),
    };
    Ok(json_reply(&v))
}

fn board(shared: &Shared) -> Answer {
    let calibration = lock(&shared.calibration)?.ok_or_else(|| {
        ApiError::new(
            409,
            "the camera is not calibrated: the board's frame needs the intrinsics and extrinsics",
        )
    })?;
    let geometry = lock(&shared.config)?.workspace;
    Ok(json_reply(&calibrate::board_frame(&calibration, &geometry)))
}

fn calibration_view(shared: &Shared) -> Answer {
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

fn capture(shared: &Shared, request: &Request) -> Answer {
    shared.control.claim(&client(request))?;
    take_photo(shared, handed(request)?.hold).map(|v| json_reply(&v))
}

fn solve(shared: &Shared, request: &Request) -> Answer {
    shared.control.claim(&client(request))?;
    let model = handed(request)?.model.unwrap_or_else(|| "auto".into());
    solve_intrinsics(shared, &model).map(|v| json_reply(&v))
}

fn extrinsics(shared: &Shared, request: &Request) -> Answer {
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
    let report = lock(&shared.calibrating)?.solve(square, model)?;
    // A new camera: the old pose no longer holds, and no sort until the extrinsics are solved.
    *lock(&shared.calibration)? = None;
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
    let mut calibrating = lock(&shared.calibrating)?;
    let report = calibrating.extrinsics(&frame, &geometry)?;
    *lock(&shared.calibration)? = calibrating.calibration();
    shared.published.update(|s| s.calibrated = true);
    shared
        .published
        .say("the camera is calibrated: the board's pose is solved".into());
    Ok(report)
}

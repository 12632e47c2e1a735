//! The whole workstation emulated across process boundaries, for the real-arm commands to run
//! against unchanged: the simulated world's firmware over UDP (the arm's own protocol) and its
//! mounted camera over HTTP, on the wall clock. The world starts as a real bench does: the
//! board on the table and no balls, so the user photographs the board held up (intrinsics) and
//! the empty workspace (extrinsics) before putting balls down.
//!
//! HTTP, exactly:
//! - `GET /frame.jpg`: the mounted camera's current view (JPEG);
//! - `POST /board?pose=random`: a person holds the board up in a new random pose in front of
//!   the camera; `POST /board?pose=table`: the board lies on the table again;
//! - `POST /balls?n=N&seed=S`: put N more balls (1–12) on the board;
//! - `POST /gripper/ball?color=C`: a person puts a ball of colour C into the open gripper (409
//!   when it is closed or holds one); `POST /gripper/empty`: the person takes it out again;
//! - `POST /hand?x=X&y=Y&z=Z&color=C`: a person's hand reaches into view in front of robot
//!   point (X, Y, Z) mm, between it and the camera, holding a ball of colour C (`color`
//!   optional); `POST /hand?away`: the hand goes;
//! - `GET /truth`: `{"balls":[{"color","position_mm":[x,y,z],"in_bin":COLOUR|null}],
//!   "arm":{"joints_deg":[…],"tool_mm":[x,y,z],"gripper":0–180},
//!   "board_to_robot":[[…]×4]}` (the arm without sensor noise, its joints as they truly are).
//!
//! Owns only the serving of an emulated world; the world, its firmware and its camera are the
//! simulator's. It must not reach into the host side: clients come in through the real link
//! and a real HTTP camera client.

use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use hephaestus_camera::{Board, BoardToRobot};
use hephaestus_kinematics::ArmModel;
use hephaestus_link::{SharedClock, WallClock};
mod emulator;

pub use emulator::{Emulation, Emulator};
use hephaestus_serve::{Limits, Reply, Request, Server};
use hephaestus_sim::{
    BallPlace, BoardPlace, FaultPlan, FirmwareServer, Lighting, SceneSpec, World, held_board_pose,
    mounted_renderer,
};
use hephaestus_vision::BallColor;
use hephaestus_workspace::Bin;
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use serde::Serialize;

/// Why the workstation could not start.
#[derive(Debug, thiserror::Error)]
pub enum WorkstationError {
    /// The firmware's UDP address could not be bound.
    #[error("cannot listen for the firmware on {addr}: {source}")]
    Udp {
        /// The address asked for.
        addr: String,
        /// What the system said.
        source: std::io::Error,
    },
    /// The camera's HTTP address could not be bound.
    #[error("cannot serve the camera on {addr}: {message}")]
    Http {
        /// The address asked for.
        addr: String,
        /// What the server said.
        message: String,
    },
    /// The servo bus's pseudo-terminal could not be made.
    #[error("cannot create a pseudo-terminal: {0}")]
    Pty(#[source] std::io::Error),
}

/// What to emulate and where.
#[derive(Debug, Clone)]
pub struct WorkstationOptions {
    /// The firmware's UDP address (port 0: any free one).
    pub udp: String,
    /// The camera's HTTP address (port 0: any free one).
    pub http: String,
    /// Seed of the held board's poses, the light's noise and the default ball placement.
    pub seed: u64,
    /// The arm (a user's `[arm]`): the emulated one is built to match.
    pub model: ArmModel,
    /// Faults the firmware injects.
    pub faults: FaultPlan,
    /// The bins on the table (`SorterConfig::bins_on_table`): balls are put down in their
    /// colours, clear of them.
    pub bins: Vec<Bin>,
    /// Where the board truly lies (none: where the configuration's default says).
    pub board_to_robot: Option<BoardToRobot>,
    /// How far each servo's zero is off (actuator angles, rad), as after a bad re-homing.
    pub zero_error: hephaestus_kinematics::JointVector,
}

/// A running emulated workstation; stops when dropped.
pub struct Workstation {
    firmware: FirmwareServer,
    http: Server,
    table: Arc<Table>,
}

/// The world and what its HTTP paths share: the seeded hands that hold the board, and the
/// newest frame.
struct Table {
    world: Mutex<World>,
    rng: Mutex<SmallRng>,
    cache: FrameCache,
}

impl Table {
    /// Change the world with `f` (the next frame shows it).
    fn change<T>(&self, f: impl FnOnce(&mut World, &mut SmallRng) -> T) -> Option<T> {
        let mut world = self.world.lock().ok()?;
        let mut rng = self.rng.lock().ok()?;
        if let Ok(mut cached) = self.cache.lock() {
            *cached = None;
        }
        Some(f(&mut world, &mut rng))
    }
}

/// The newest frame served, and when it was rendered: requests within a frame's time share it
/// (a burst of requests costs one render, not one each).
type FrameCache = Mutex<Option<(Instant, Arc<Vec<u8>>)>>;

/// How long a rendered frame is served again (a webcam's 30 frames a second).
const FRAME_TIME: Duration = Duration::from_millis(33);

impl Workstation {
    /// Start the world, its firmware on UDP and its camera on HTTP.
    pub fn spawn(options: WorkstationOptions) -> Result<Workstation, WorkstationError> {
        let mut world = World::with_model(
            &balls(0, options.seed, options.bins),
            mounted_renderer(hephaestus_sim::FrameSize::Svga),
            options.model,
        );
        if let Some(board) = options.board_to_robot {
            world.board_to_robot = board;
        }
        world.zero_error = options.zero_error;
        let wall: SharedClock = Arc::new(WallClock::new());
        world.run_on(wall.clone());
        if let Ok(mut fw) = world.firmware.lock() {
            fw.faults = options.faults;
        }
        let firmware =
            FirmwareServer::spawn(&options.udp, world.firmware.clone(), wall).map_err(|source| {
                WorkstationError::Udp {
                    addr: options.udp.clone(),
                    source,
                }
            })?;
        let table = Arc::new(Table {
            world: Mutex::new(world),
            rng: Mutex::new(SmallRng::seed_from_u64(options.seed)),
            cache: Mutex::new(None),
        });
        let served = table.clone();
        let http = Server::spawn(&options.http, Limits::default(), move |request| {
            answer(&served, &request)
        })
        .map_err(|e| WorkstationError::Http {
            addr: options.http.clone(),
            message: e.to_string(),
        })?;
        Ok(Workstation {
            firmware,
            http,
            table,
        })
    }

    /// A person holds the board up in front of the camera in a new random pose
    /// (`POST /board?pose=random`).
    pub fn hold_board_up(&self) {
        self.table.change(hold_board_up);
    }

    /// The board lies on the table again (`POST /board?pose=table`).
    pub fn lay_board_down(&self) {
        self.table.change(|world, _| world.board = BoardPlace::Table);
    }

    /// Put `n` more balls (1–12) on the board, placed by `seed` (`POST /balls`); how many
    /// went down.
    pub fn put_balls(&self, n: usize, seed: u64) -> usize {
        self.table
            .change(|world, _| put_balls(world, n, seed))
            .unwrap_or(0)
    }

    /// A person puts a ball of `color` into the open gripper (`POST /gripper/ball`); whether
    /// it went in (not into a closed or full gripper).
    pub fn put_in_gripper(&self, color: &BallColor) -> bool {
        self.table
            .change(|world, _| world.put_in_gripper(color, hephaestus_sim::GreenShade::default()))
            .unwrap_or(false)
    }

    /// The person takes the ball out of the gripper (`POST /gripper/empty`); whether there was
    /// one.
    pub fn take_from_gripper(&self) -> bool {
        self.table
            .change(|world, _| world.take_from_gripper())
            .unwrap_or(false)
    }

    /// The world as it is (`GET /truth`), if it can be read.
    pub fn truth(&self) -> Option<Truth> {
        let mut world = self.table.world.lock().ok()?;
        Some(truth_of(&mut world))
    }

    /// The mounted camera's view now, JPEG (`GET /frame.jpg`).
    pub fn frame_jpeg(&self) -> Option<Arc<Vec<u8>>> {
        let mut world = self.table.world.lock().ok()?;
        frame_jpeg(&mut world, &self.table.cache).ok()
    }

    /// The arm the world moves.
    pub fn model(&self) -> Option<ArmModel> {
        Some(self.table.world.lock().ok()?.model.clone())
    }

    /// The firmware's address.
    pub fn udp_addr(&self) -> SocketAddr {
        self.firmware.addr()
    }

    /// The camera's address.
    pub fn http_addr(&self) -> SocketAddr {
        self.http.addr()
    }

    /// Serve until the process ends.
    pub fn wait(self) {
        self.http.wait();
    }
}

/// `n` balls of the colours of the `bins` in turn, placed by `seed` clear of them, in office
/// light.
fn balls(n: usize, seed: u64, bins: Vec<Bin>) -> SceneSpec {
    SceneSpec {
        seed,
        colors: bins.iter().map(|b| b.color.clone()).collect(),
        balls: n,
        lighting: Lighting::normal(),
        touching: false,
        distractor: false,
        green: hephaestus_sim::GreenShade::default(),
        surroundings: Default::default(),
        bins,
    }
}

/// The mounted camera's view as a JPEG: the cached one while it is fresh, else rendered now.
fn frame_jpeg(world: &mut World, cache: &FrameCache) -> Result<Arc<Vec<u8>>, image::ImageError> {
    if let Ok(cached) = cache.lock()
        && let Some((at, jpeg)) = cached.as_ref()
        && at.elapsed() < FRAME_TIME
    {
        return Ok(jpeg.clone());
    }
    let frame = world.frame();
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90).encode_image(&frame)?;
    let jpeg = Arc::new(jpeg);
    if let Ok(mut cached) = cache.lock() {
        *cached = Some((Instant::now(), jpeg.clone()));
    }
    Ok(jpeg)
}

/// One ball as the world holds it (`GET /truth`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthBall {
    /// Its colour.
    pub color: BallColor,
    /// Its centre, robot frame (mm).
    pub position_mm: [f64; 3],
    /// The bin it lies in, if it does.
    pub in_bin: Option<BallColor>,
}

/// The world as it is, without sensor noise: the balls and the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Truth {
    /// Every ball.
    pub balls: Vec<TruthBall>,
    /// The arm's joints, in the model's angles (rad).
    pub joints: hephaestus_kinematics::JointVector,
    /// The gripper's opening (0 closed – 180 open), if the firmware could be read.
    pub gripper: Option<u8>,
    /// Where the board lies, robot frame.
    pub board_to_robot: BoardToRobot,
}

fn truth_of(world: &mut World) -> Truth {
    world.sync();
    let balls = world
        .balls
        .iter()
        .zip(&world.places)
        .map(|(b, place)| TruthBall {
            color: b.color.clone(),
            position_mm: [b.center.x, b.center.y, b.center.z],
            in_bin: match place {
                BallPlace::InBin(c) => Some(c.clone()),
                _ => None,
            },
        })
        .collect();
    let (joints, gripper) = match world.firmware.lock() {
        Ok(fw) => (world.true_joints(&fw.true_position()), Some(fw.gripper())),
        Err(_) => (Default::default(), None),
    };
    Truth {
        balls,
        joints,
        gripper,
        board_to_robot: world.board_to_robot,
    }
}

fn hold_board_up(world: &mut World, rng: &mut SmallRng) {
    let a = rng.random_range(0.0..12.0);
    world.board = BoardPlace::Held(held_board_pose(&Board::printed(), a));
}

fn put_balls(world: &mut World, n: usize, seed: u64) -> usize {
    let before = world.balls.len();
    let spec = balls(n.clamp(1, 12), seed, world.bins.clone());
    world.add_balls(&spec);
    world.balls.len() - before
}

/// The answer to `request`.
fn answer(table: &Table, request: &Request) -> Reply {
    if request.method == "POST" {
        // The world changes: the next frame shows it.
        let answered = table.change(|world, rng| answer_post(world, request, rng));
        return answered.unwrap_or_else(|| Reply::text(500, "the world stopped"));
    }
    let Ok(mut world) = table.world.lock() else {
        return Reply::text(500, "the world stopped");
    };
    let world = &mut *world;
    let cache = &table.cache;
    match (request.method.as_str(), request.path.as_str()) {
        ("GET", "/frame.jpg") => match frame_jpeg(world, cache) {
            Ok(jpeg) => Reply::bytes(200, "image/jpeg", jpeg.to_vec()),
            Err(e) => Reply::text(500, &format!("cannot encode the frame: {e}")),
        },
        ("GET", "/truth") => {
            let truth = truth_of(world);
            let (q, balls) = (truth.joints, truth.balls);
            let tool = world.model.forward(&q);
            let arm = serde_json::json!({
                "joints_deg": q.iter().map(|v| v.to_degrees()).collect::<Vec<_>>(),
                "tool_mm": [tool.x, tool.y, tool.z],
                "gripper": truth.gripper,
            });
            let board = truth.board_to_robot.matrix;
            match serde_json::to_vec(
                &serde_json::json!({ "balls": balls, "arm": arm, "board_to_robot": board }),
            ) {
                Ok(body) => Reply::bytes(200, "application/json", body),
                Err(e) => Reply::text(500, &e.to_string()),
            }
        }
        _ => not_here(request),
    }
}

/// The answer to a POST `request`, the world locked.
fn answer_post(world: &mut World, request: &Request, rng: &mut SmallRng) -> Reply {
    let param = |key: &str| request.param(key);
    match request.path.as_str() {
        "/board" => match param("pose") {
            Some("random") => {
                hold_board_up(world, rng);
                Reply::text(200, "the board is held up in front of the camera")
            }
            Some("table") => {
                world.board = BoardPlace::Table;
                Reply::text(200, "the board lies on the table")
            }
            _ => Reply::text(400, "pose must be random or table"),
        },
        "/balls" => {
            let n = param("n").and_then(|v| v.parse::<usize>().ok());
            let seed = param("seed").map_or(Some(0), |v| v.parse::<u64>().ok());
            match (n, seed) {
                (Some(n @ 1..=12), Some(seed)) => {
                    Reply::text(200, &format!("{} balls put down", put_balls(world, n, seed)))
                }
                _ => Reply::text(400, "n must be 1–12 and seed a whole number"),
            }
        }
        "/gripper/ball" => match param("color").map(str::trim) {
            Some(c) if !c.is_empty() && c.len() <= 32 => {
                if world.put_in_gripper(&BallColor::from(c), hephaestus_sim::GreenShade::default()) {
                    Reply::text(200, &format!("a {c} ball is in the gripper"))
                } else {
                    Reply::text(409, "the gripper is closed or holds a ball already")
                }
            }
            _ => Reply::text(400, "color must name the ball's colour"),
        },
        "/gripper/empty" => match world.take_from_gripper() {
            true => Reply::text(200, "the ball is out of the gripper"),
            false => Reply::text(409, "the gripper holds no ball"),
        },
        "/hand" => answer_hand(world, request),
        _ => not_here(request),
    }
}

/// `POST /hand?x=&y=&z=[&color=]` or `POST /hand?away`.
fn answer_hand(world: &mut World, request: &Request) -> Reply {
    if request
        .query
        .split('&')
        .any(|kv| kv == "away" || kv.starts_with("away="))
    {
        world.hand = None;
        return Reply::text(200, "the hand is gone");
    }
    let at: Option<Vec<f64>> = ["x", "y", "z"]
        .iter()
        .map(|k| {
            request
                .param(k)?
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && v.abs() <= 1000.0)
        })
        .collect();
    let color = request
        .param("color")
        .map(str::trim)
        .filter(|c| !c.is_empty() && c.len() <= 32);
    match at {
        Some(p) => {
            world.hand_in_front_of(
                nalgebra::Vector3::new(p[0], p[1], p[2]),
                color.map(BallColor::from),
            );
            Reply::text(200, "a hand is in view")
        }
        None => Reply::text(400, "x, y and z must be numbers within 1000 mm (or `away`)"),
    }
}

fn not_here(request: &Request) -> Reply {
    match request.path.as_str() {
        "/frame.jpg" | "/board" | "/balls" | "/truth" | "/gripper/ball" | "/gripper/empty" | "/hand" => {
            Reply::text(405, "wrong method for this path")
        }
        _ => Reply::text(
            404,
            "no such path: GET /frame.jpg, POST /board, POST /balls, POST /gripper/ball, POST /gripper/empty, POST /hand, GET /truth",
        ),
    }
}

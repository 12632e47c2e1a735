//! The bench console: the whole workstation live in a browser. One page (plain HTML, CSS and
//! JavaScript embedded in the binary: no CDN, no build step) over a JSON API that scripts can
//! use too (`docs/CONSOLE_API.md`): the live camera with its detections and a mask per class,
//! HSV bands tuned live and saved into the configuration, the arm's joints and tool at 50 Hz,
//! jogging, moves, the gripper, teaching, a STOP that holds the arm at its next control tick,
//! calibration photos with the board drawn live and the image's coverage, the intrinsics and
//! extrinsics solved, the board's frame on the picture, and the sort with its narrative.
//!
//! Safety: it binds loopback unless told otherwise, and then every request needs a token of 16
//! random bytes' worth (compared in constant time); a browser's request on behalf of another
//! site is refused, whatever its method; one client controls the arm at a time, by a secret
//! only it holds (the others watch, and anyone may STOP); the controlling page gone or no
//! longer reading its events for a second stops the arm, and so does the console ending. STOP
//! is handled ahead of every other request and always finds a connection slot. The page puts
//! nothing it is sent into its HTML, under a Content-Security-Policy that forbids inline
//! script. Commands from ROS 2, when its owner takes them ([`Console::take_trajectories`]),
//! move the arm only while no client holds control, through the same checks. What it does not
//! protect: it is plain HTTP, so beyond loopback the token and the
//! camera cross the network readable (put it behind TLS or an SSH tunnel).
//!
//! Owns the console's serving, its state and its page. It drives the bench through the
//! `bench` crate (the same arm, camera and sort as the command line) and must not know of the
//! simulator: the simulated bench comes in through the real link and camera, and the person
//! who holds the board up through [`Hands`].
//!
//! ```no_run
//! use hephaestus_console::{Console, ConsoleOptions};
//! use hephaestus_config::Config;
//! let mut options = ConsoleOptions::new(Config::default(), "udp://127.0.0.1:1865".parse()?);
//! options.camera = Some(hephaestus_webcam::CameraSource::Url("http://127.0.0.1:8080/frame.jpg".into()));
//! let console = Console::spawn(options)?;
//! println!("open {}", console.url());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::JoinHandle;

use hephaestus_bench::{BenchError, Calibration};
use hephaestus_camera::PhotoOptions;
use hephaestus_config::Config;
use hephaestus_link::LinkSpec;
use hephaestus_serve::{Limits, Server};
use hephaestus_webcam::CameraSource;

mod api;
mod calibrate;
mod camera;
mod control;
mod error;
mod gate;
mod page;
mod pictures;
mod ros;
mod routes;
mod state;
mod wire;
mod worker;

pub use error::ApiError;
pub use gate::{WeakToken, check_token};
pub use state::{BallView, SortView, State};

/// Why the console could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConsoleError {
    /// The arm or the camera would not open, or the configuration is wrong.
    #[error(transparent)]
    Bench(#[from] BenchError),
    /// The address could not be listened on.
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        /// The address.
        addr: String,
        /// What the system said.
        source: std::io::Error,
    },
    /// A non-loopback address, and no token given nor one to be made up.
    #[error("{0} is not a loopback address and no token could be made up ({1}): give --token")]
    NeedsToken(String, #[source] std::io::Error),
    /// The token given holds too little to guard the arm.
    #[error(transparent)]
    WeakToken(#[from] WeakToken),
    /// The `[vision]` section is invalid.
    #[error(transparent)]
    Vision(#[from] hephaestus_vision::VisionError),
    /// The camera could not be calibrated.
    #[error("calibration: {0}")]
    Calibration(#[source] ApiError),
    /// A thread of its own could not be started.
    #[error("cannot start a thread: {0}")]
    Thread(#[source] std::io::Error),
    /// The recording could not be started or finished.
    #[error(transparent)]
    Mcap(#[from] hephaestus_ros2::McapError),
}

/// What a person at the bench does by hand: the simulated bench does it itself.
pub trait Hands: Send + Sync {
    /// Hold the board up in front of the camera in a new pose.
    fn hold_board_up(&self);
    /// Lay the board on the table again.
    fn lay_board_down(&self);
    /// Put `n` balls on the board, placed by `seed`; how many went down.
    fn put_balls(&self, n: usize, seed: u64) -> usize;
    /// Put a ball of `color` into the open gripper; whether it went in.
    fn put_in_gripper(&self, color: &hephaestus_vision::BallColor) -> bool;
}

/// What the console drives and how it serves.
pub struct ConsoleOptions {
    /// Where to listen (`127.0.0.1:8000`; port 0: any free one).
    pub listen: String,
    /// The token every request must carry; for a non-loopback address without one, one is
    /// made up (see [`Console::url`]).
    pub token: Option<String>,
    /// The configuration.
    pub config: Config,
    /// Its file, which teaching and saving the colour bands edit (none: they are refused).
    pub config_path: Option<PathBuf>,
    /// The arm.
    pub link: LinkSpec,
    /// The camera (none: the camera's paths answer 503).
    pub camera: Option<CameraSource>,
    /// The size frames are taken at, when no calibration says it.
    pub frame_size: [u32; 2],
    /// The calibration files' camera and board pose, if given.
    pub calibration: Option<Calibration>,
    /// Where calibration photos are saved (none: kept in memory only).
    pub photos_dir: Option<PathBuf>,
    /// Hands that move the board and put balls down (the simulated bench's).
    pub hands: Option<Box<dyn Hands>>,
    /// The session's ROS 2 topics at the wall clock, if set: recorded as MCAP when they name
    /// a file, and handed to every outlet added ([`Console::live`]).
    pub topics: Option<hephaestus_ros2::RecordOptions>,
}

impl ConsoleOptions {
    /// The console on loopback port 8000 over `link`, no camera, nothing calibrated.
    pub fn new(config: Config, link: LinkSpec) -> ConsoleOptions {
        ConsoleOptions {
            listen: "127.0.0.1:8000".into(),
            token: None,
            config,
            config_path: None,
            link,
            camera: None,
            frame_size: [800, 600],
            calibration: None,
            photos_dir: None,
            hands: None,
            topics: None,
        }
    }
}

/// The configuration in use, shared by the arm's thread and the requests; after an edit of its
/// file (teaching, saved bands, a fitted board-to-robot) it is read again from the file, which
/// is the truth.
pub(crate) type SharedConfig = Arc<Mutex<Config>>;

/// Read the configuration file at `path` into `config` again.
pub(crate) fn reload(config: &SharedConfig, path: &std::path::Path) -> Result<(), ApiError> {
    let fresh = Config::load(path).map_err(ApiError::Edit)?;
    *config.lock().map_err(|_| ApiError::Stopped)? = fresh;
    Ok(())
}

/// Everything the threads and requests share.
pub(crate) struct Shared {
    pub(crate) config: SharedConfig,
    pub(crate) config_path: Option<PathBuf>,
    pub(crate) published: Arc<state::Published>,
    pub(crate) camera: Option<Arc<camera::Camera>>,
    pub(crate) orders: Mutex<Sender<worker::Order>>,
    pub(crate) stop: Arc<AtomicBool>,
    pub(crate) shutdown: Arc<AtomicBool>,
    pub(crate) control: Arc<control::Control>,
    /// An order is with the arm's thread (set by the request that sends it, cleared by the
    /// thread when it is done).
    pub(crate) working: Arc<AtomicBool>,
    /// The last sort's pictures (PNG), by name.
    pub(crate) plots: state::Plots,
    /// The calibration photos, and the camera and board pose in use (a sort's calibration).
    pub(crate) calibrating: Arc<Mutex<calibrate::Calibrating>>,
    /// The board corners touched with the tool tip: (column, row) and where (robot frame, mm).
    pub(crate) touched: Mutex<Vec<([u32; 2], [f64; 3])>>,
    pub(crate) hands: Option<Arc<dyn Hands>>,
    /// The door, once the port it guards is known.
    pub(crate) gate: OnceLock<gate::Gate>,
    /// The session's recording, when it records.
    pub(crate) live: hephaestus_ros2::Live,
}

/// A running console; stops the arm and ends when dropped.
pub struct Console {
    server: Option<Server>,
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
    recorder: Option<hephaestus_ros2::Recorder>,
}

impl Console {
    /// Open the camera, then the arm (a wrong device fails before anything moves), and serve.
    pub fn spawn(options: ConsoleOptions) -> Result<Console, ConsoleError> {
        let listen = options.listen.clone();
        let addr: Option<std::net::SocketAddr> = listen.parse().ok();
        let loopback = addr.is_some_and(|a| a.ip().is_loopback()) || listen.starts_with("localhost:");
        // Beyond loopback every request needs a token: one nobody can guess, if none is given.
        let token = match options.token {
            Some(given) => {
                check_token(&given)?;
                Some(given)
            }
            None if !loopback => {
                Some(gate::random_hex(16).map_err(|e| ConsoleError::NeedsToken(listen.clone(), e))?)
            }
            None => None,
        };
        let config = options.config;
        let size = options
            .calibration
            .map_or(options.frame_size, |c| c.camera.image_size);
        // The recording first: a path that cannot take it fails before anything opens.
        let recorder = match options.topics {
            Some(mut topics) => {
                topics.calibration = options.calibration.map(|c| (c.camera, c.pose));
                Some(hephaestus_ros2::Recorder::start(topics)?)
            }
            None => None,
        };
        let live = recorder
            .as_ref()
            .map_or_else(hephaestus_ros2::Live::none, hephaestus_ros2::Recorder::live);
        let opened = match &options.camera {
            Some(source) => Some(hephaestus_bench::open_camera(source, size, &config.webcam)?),
            None => None,
        };
        let shutdown = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let published = Arc::new(state::Published::new(
            options.link.to_string(),
            options.calibration.is_some(),
        ));
        let camera = match opened {
            Some(_) => Some(Arc::new(camera::Camera::new(config.vision.clone())?)),
            None => None,
        };
        let arm = worker::open(&config, &options.link, &stop, &published, &live)?;
        let (orders, taken) = std::sync::mpsc::channel();
        let hands: Option<Arc<dyn Hands>> = options.hands.map(Arc::from);
        let working = Arc::new(AtomicBool::new(false));
        let plots = Arc::new(Mutex::new(Vec::new()));
        let calibrating = Arc::new(Mutex::new(calibrate::Calibrating::new(
            options.photos_dir,
            options.calibration,
        )));
        let config = Arc::new(Mutex::new(config));
        let mut threads = Vec::new();
        if let (Some(cam), Some(opened)) = (&camera, opened) {
            let (cam, down, recording) = (cam.clone(), shutdown.clone(), live.clone());
            threads.push(spawn_named("console-camera", move || {
                cam.run(opened, &down, &recording)
            })?);
        }
        let frames = camera.clone().map(camera::Frames);
        let worker = worker::Worker {
            config: config.clone(),
            config_path: options.config_path.clone(),
            link: options.link.clone(),
            stop: stop.clone(),
            shutdown: shutdown.clone(),
            published: published.clone(),
            frames,
            calibrating: calibrating.clone(),
            working: working.clone(),
            plots: plots.clone(),
            live: live.clone(),
            hands: hands.clone(),
        };
        threads.push(spawn_named("console-arm", move || worker.run(arm, taken))?);
        let limits = Limits {
            max_busy: 8,
            ..Limits::default()
        };
        let shared = Arc::new(Shared {
            config,
            config_path: options.config_path,
            published,
            camera,
            orders: Mutex::new(orders),
            stop,
            shutdown,
            control: Arc::default(),
            working,
            plots,
            calibrating,
            touched: Mutex::new(Vec::new()),
            hands: hands.clone(),
            gate: OnceLock::new(),
            live,
        });
        let served = shared.clone();
        let server = Server::spawn_with_urgent(&listen, limits, routes::urgent, move |request| {
            api::answer(&served, &request)
        })
        .map_err(|source| ConsoleError::Listen { addr: listen, source })?;
        // The port asked for may have been 0: the door needs the address it got.
        let _ = shared.gate.set(gate::Gate::new(server.addr(), token));
        let watched = shared.clone();
        threads.push(spawn_named("console-watch", move || control::watch(&watched))?);
        Ok(Console {
            shared,
            server: Some(server),
            threads,
            recorder,
        })
    }

    /// Where it listens.
    pub fn addr(&self) -> std::net::SocketAddr {
        self.server
            .as_ref()
            .map_or_else(|| std::net::SocketAddr::from(([127, 0, 0, 1], 0)), Server::addr)
    }

    /// The page's address (with the token, when there is one).
    pub fn url(&self) -> String {
        let addr = self.addr();
        let host = if addr.ip().is_unspecified() {
            format!("127.0.0.1:{}", addr.port())
        } else {
            addr.to_string()
        };
        match self.shared.gate.get().and_then(|g| g.token.as_ref()) {
            Some(t) => format!("http://{host}/?token={t}"),
            None => format!("http://{host}/"),
        }
    }

    /// The token every request must carry, when there is one (given, or made up beyond
    /// loopback): other doors of the same bench (a Foxglove server) take it too.
    pub fn token(&self) -> Option<String> {
        self.shared.gate.get().and_then(|g| g.token.clone())
    }

    /// The state now.
    pub fn state(&self) -> Option<State> {
        self.shared.published.now()
    }

    /// Calibrate the camera as a person at the bench would, with the bench's [`Hands`]: `photos`
    /// photos of the board held up in new poses, the intrinsics (fisheye, the course's lens),
    /// then the extrinsics from the board laid on the table. The photos are its own (what
    /// clients do meanwhile to theirs cannot spoil it) and the result is put in use whole. Says
    /// how it went.
    pub fn calibrate_by_hand(&self, photos: usize) -> Result<String, ConsoleError> {
        let failed = ConsoleError::Calibration;
        let shared = &self.shared;
        let hands = api_hands(shared).map_err(failed)?;
        let (square, geometry) = {
            let config = shared.config.lock().map_err(|_| failed(ApiError::Stopped))?;
            (config.workspace.square_mm, config.workspace)
        };
        let mut own = calibrate::Calibrating::new(None, None);
        let options = PhotoOptions::new(square);
        for _ in 0..photos {
            hands.hold_board_up();
            let frame = api::fresh_frame(shared).map_err(failed)?;
            own.capture(&frame, &options).map_err(failed)?;
        }
        let rms = own
            .solve(square, wire::LensModel::Fisheye)
            .map_err(failed)?
            .fit
            .calibration
            .rms;
        hands.lay_board_down();
        let frame = api::fresh_frame(shared).map_err(failed)?;
        let (pose_rms, _) = own.extrinsics(&frame, &geometry).map_err(failed)?;
        let calibration = own
            .calibration()
            .ok_or(failed(ApiError::Unmet("the calibration was not made whole")))?;
        shared
            .calibrating
            .lock()
            .map_err(|_| failed(ApiError::Stopped))?
            .install(calibration, pose_rms);
        shared.live.calibration(calibration.camera, calibration.pose);
        shared.published.update(|s| s.calibrated = true);
        shared
            .published
            .say("the camera is calibrated: the board's pose is solved".into());
        Ok(format!(
            "calibrated from {photos} photos: RMS {rms:.3} px; the board's pose RMS {pose_rms:.3} px"
        ))
    }

    /// Stop the arm where it is (as the page's STOP does).
    pub fn stop_arm(&self) {
        self.shared.stop.store(true, Ordering::SeqCst);
    }

    /// The flag the page's STOP sets, for a stop from elsewhere (a ROS topic) that must not
    /// wait on anything: set, the arm holds at its next control tick.
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.shared.stop.clone()
    }

    /// The session's topics ([`ConsoleOptions::topics`]; nothing when none were asked for):
    /// add an outlet here, and the bench's topics go out through it too.
    pub fn live(&self) -> hephaestus_ros2::Live {
        self.shared.live.clone()
    }

    /// What commands from ROS act on in the console: a stop is the page's STOP, trajectories
    /// (with `commands`) are taken ([`Console::take_trajectories`]), and what the session says
    /// goes on the page's narrative, on `/hephaestus/state`, in the log and to `also`.
    pub fn ros_hooks(
        &mut self,
        commands: bool,
        also: impl Fn(&str) + Send + Sync + 'static,
    ) -> Result<hephaestus_ros2::run::Hooks, ConsoleError> {
        let trajectories = commands.then(|| self.take_trajectories()).transpose()?;
        let shared = self.shared.clone();
        Ok(hephaestus_ros2::run::Hooks {
            stop: Some(self.stop_flag()),
            trajectories,
            say: Arc::new(move |line| {
                also(&line);
                ros::say(&shared, line);
            }),
            node: hephaestus_ros2::keys::NODE,
        })
    }

    /// Take joint trajectories (ROS 2 `JointTrajectory` commands) from now on: each is followed
    /// through the checks every move has, one at a time and only while no client holds
    /// control; refused ones are said (on the page and on `/hephaestus/state`). Returns where to send them (a
    /// few may wait; more are refused by the sender).
    pub fn take_trajectories(
        &mut self,
    ) -> Result<std::sync::mpsc::SyncSender<hephaestus_ros2::msgs::JointTrajectory>, ConsoleError> {
        let (to, taken) = std::sync::mpsc::sync_channel(2);
        let shared = self.shared.clone();
        self.threads
            .push(spawn_named("console-ros", move || ros::run(&shared, &taken))?);
        Ok(to)
    }

    /// Stop the arm, stop serving, wait for every thread, and finish the recording (what it
    /// came to, when there was one).
    pub fn shutdown(mut self) -> Result<Option<hephaestus_ros2::recorder::Recorded>, ConsoleError> {
        self.end();
        match self.recorder.take() {
            Some(r) => Ok(Some(r.finish()?)),
            None => Ok(None),
        }
    }

    fn end(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.shutdown.store(true, Ordering::SeqCst);
        self.server.take();
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

impl Drop for Console {
    fn drop(&mut self) {
        self.end();
    }
}

fn api_hands(shared: &Shared) -> Result<&dyn Hands, ApiError> {
    shared.hands.as_deref().ok_or(ApiError::Unmet(
        "only the simulated bench has hands to calibrate with",
    ))
}

fn spawn_named(name: &str, f: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>, ConsoleError> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(ConsoleError::Thread)
}

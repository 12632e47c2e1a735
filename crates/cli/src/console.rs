//! `hephaestus console`: the bench console in a browser. With no bench named it runs the
//! simulated workstation in this process (its firmware and camera on loopback, reached through
//! the real link and camera client), calibrates it as a person would and puts balls down.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use clap::Args;
use hephaestus_bench::Calibration;
use hephaestus_config::Config;
use hephaestus_console::{Console, ConsoleOptions, Hands};
use hephaestus_link::LinkSpec;
use hephaestus_webcam::CameraSource;
use hephaestus_workstation::{Workstation, WorkstationOptions};

use crate::bench::bench_failure;
use crate::output::{CommandResult, Failure, note};

#[derive(Args)]
pub struct ConsoleArgs {
    /// Where to serve the page: loopback by default; another address needs --token.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8000")]
    listen: String,
    /// The token every request must carry (`?token=…` or `Authorization: Bearer …`); made up
    /// and printed when --listen is not loopback and none is given.
    #[arg(long, value_name = "TOKEN")]
    token: Option<String>,
    /// The arm: udp://HOST:PORT, hid, or lx224:PATH (none: the simulated workstation).
    #[arg(long, value_name = "LINK")]
    link: Option<LinkSpec>,
    /// A V4L2 webcam (e.g. /dev/video0).
    #[arg(long, value_name = "PATH", conflicts_with = "camera_url")]
    camera_device: Option<PathBuf>,
    /// A network camera: a JPEG snapshot or MJPEG stream URL.
    #[arg(long, value_name = "URL")]
    camera_url: Option<String>,
    /// The calibrated camera (`calibrate intrinsics --out`), with --extrinsics.
    #[arg(long, value_name = "camera.toml", requires = "extrinsics")]
    camera: Option<PathBuf>,
    /// The board's pose from the mount (`calibrate extrinsics --out`), with --camera.
    #[arg(long, value_name = "extrinsics.toml", requires = "camera")]
    extrinsics: Option<PathBuf>,
    /// Save calibration photos here as photo-NNN.png (none: kept in memory).
    #[arg(long, value_name = "DIR")]
    photos: Option<PathBuf>,
    /// Balls the simulated workstation starts with (0–12).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(0..=12))]
    balls: u8,
    /// Seed of the simulated workstation (board poses, ball placement, light).
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// The simulated person at the emulated bench.
struct SimHands(Arc<Workstation>);

impl Hands for SimHands {
    fn hold_board_up(&self) {
        self.0.hold_board_up();
    }
    fn lay_board_down(&self) {
        self.0.lay_board_down();
    }
    fn put_balls(&self, n: usize, seed: u64) -> usize {
        self.0.put_balls(n, seed)
    }
}

/// A token nobody can guess: 16 bytes of the system's randomness.
fn made_up_token() -> Result<String, Failure> {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .map_err(|e| Failure::Unmet(format!("no randomness for a token ({e}): give --token")))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

pub fn console(config: &Config, config_path: Option<&std::path::Path>, a: &ConsoleArgs) -> CommandResult {
    let stop = hephaestus_bench::stop_on_signals();
    let mut token = a.token.clone();
    let loopback = a
        .listen
        .parse::<std::net::SocketAddr>()
        .is_ok_and(|s| s.ip().is_loopback())
        || a.listen.starts_with("localhost:");
    if !loopback && token.is_none() {
        token = Some(made_up_token()?);
    }
    let camera = CameraSource::either(a.camera_device.as_deref(), a.camera_url.as_deref());
    let calibration = match (&a.camera, &a.extrinsics) {
        (Some(c), Some(e)) => Some(Calibration::load(c, e).map_err(|e| bench_failure(e, None))?),
        _ => None,
    };
    // No arm named: the simulated workstation, in this process.
    let (link, camera, workstation) = match (&a.link, camera) {
        (Some(link), camera) => (link.clone(), camera, None),
        (None, None) => {
            let ws = Workstation::spawn(WorkstationOptions {
                udp: "127.0.0.1:0".into(),
                http: "127.0.0.1:0".into(),
                seed: a.seed,
                model: config.arm_model().map_err(Failure::bad_input)?,
                faults: Default::default(),
                bins: config.sorter.bins_on_table(),
            })
            .map_err(Failure::unmet)?;
            let link = format!("udp://{}", ws.udp_addr())
                .parse()
                .map_err(Failure::bad_input)?;
            let camera = CameraSource::Url(format!("http://{}/frame.jpg", ws.http_addr()));
            (link, Some(camera), Some(Arc::new(ws)))
        }
        (None, Some(_)) => {
            return Err(Failure::BadInput(
                "a camera without --link: name the arm too".into(),
            ));
        }
    };
    let mut options = ConsoleOptions::new(config.clone(), link);
    options.listen = a.listen.clone();
    options.token = token;
    options.config_path = config_path.map(ToOwned::to_owned);
    options.camera = camera;
    options.calibration = calibration;
    options.photos_dir = a.photos.clone();
    options.hands = workstation
        .clone()
        .map(|w| Box::new(SimHands(w)) as Box<dyn Hands>);
    let console = Console::spawn(options).map_err(|e| match e {
        hephaestus_console::ConsoleError::Bench(e) => bench_failure(e, None),
        e => Failure::bad_input(e),
    })?;
    note(&format!(
        "the bench console: {}  (Ctrl-C stops the arm and ends it)",
        console.url()
    ));
    if let Some(ws) = &workstation {
        note("the simulated workstation: calibrating its camera as a person would…");
        let said = console.calibrate_by_hand(14).map_err(Failure::unmet)?;
        note(&said);
        if a.balls > 0 {
            note(&format!(
                "{} balls put down on the board",
                ws.put_balls(a.balls.into(), a.seed)
            ));
        }
    }
    while !stop.load(std::sync::atomic::Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(50));
    }
    console.shutdown();
    Err(Failure::Interrupted {
        report: None,
        why: "interrupted: the arm stopped where it was, the console ended".into(),
    })
}

//! `hephaestus console`: the bench console in a browser, on the bench named or (none named) on
//! the simulated workstation, calibrated by its simulated person, with balls put down.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Duration;

use clap::Args;
use hephaestus_bench::Calibration;
use hephaestus_config::Config;
use hephaestus_console::{Console, ConsoleError, ConsoleOptions};
use hephaestus_link::LinkSpec;
use hephaestus_ros2::run::{Connection, connect as connect_topics};
use hephaestus_webcam::CameraSource;

use crate::bench::bench_failure;
use crate::output::{CommandResult, Failure, note};

#[derive(Args)]
pub struct ConsoleArgs {
    /// Where to serve the page: loopback by default; another address needs a token (--token,
    /// or one made up and printed with the address).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8000")]
    listen: String,
    /// The token every request must carry (`?token=…` or `Authorization: Bearer …`).
    #[arg(long, value_name = "TOKEN")]
    token: Option<String>,
    /// The arm: udp://HOST:PORT, hid, or lx224:PATH (none: the simulated workstation).
    #[arg(long, value_name = "LINK")]
    link: Option<LinkSpec>,
    /// A V4L2 webcam (e.g. /dev/video0), with --link.
    #[arg(long, value_name = "PATH", conflicts_with = "camera_url", requires = "link")]
    camera_device: Option<PathBuf>,
    /// A network camera: a JPEG snapshot or MJPEG stream URL, with --link.
    #[arg(long, value_name = "URL", requires = "link")]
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
    #[command(flatten)]
    ros: crate::ros2::RosArgs,
}

/// The console live on ROS 2 when --ros2 asks: a stop from ROS is the page's STOP, trajectories
/// (with --ros2-commands) go to the console, and what the session says is said on the page,
/// on `/hephaestus/state` and on stderr.
fn connect(console: &mut Console, a: &ConsoleArgs) -> Result<Connection, Failure> {
    let ros = a.ros.options();
    if !ros.live() {
        return Ok(Connection::default());
    }
    let hooks = console.ros_hooks(ros.commands, note).map_err(console_failure)?;
    // Foxglove beyond loopback takes the console's own token (given, or made up and printed).
    let token = console.token();
    let connection =
        connect_topics(&ros, &console.live(), hooks, token.as_deref()).map_err(crate::ros2::failure)?;
    connection.said.iter().for_each(|line| note(line));
    Ok(connection)
}

fn console_failure(e: ConsoleError) -> Failure {
    match e {
        ConsoleError::Bench(e) => bench_failure(e, None),
        e => Failure::bad_input(e),
    }
}

pub fn console(config: &Config, config_path: Option<&Path>, a: &ConsoleArgs) -> CommandResult {
    a.ros.check()?;
    let stop = hephaestus_bench::stop_on_signals();
    let calibration = match (&a.camera, &a.extrinsics) {
        (Some(c), Some(e)) => Some(Calibration::load(c, e).map_err(|e| bench_failure(e, None))?),
        _ => None,
    };
    let model = config.arm_model().map_err(Failure::bad_input)?;
    let mcap = crate::ros2::options(&a.ros.options(), config, &model);
    if let Some(path) = mcap.as_ref().and_then(|m| m.path.as_deref()) {
        let inputs: Vec<&Path> = config_path
            .into_iter()
            .chain(a.camera.as_deref())
            .chain(a.extrinsics.as_deref())
            .collect();
        crate::files::check_outputs(&inputs, &[crate::files::Output::File(path)])?;
    }
    let set = |o: &mut ConsoleOptions| {
        o.listen = a.listen.clone();
        o.token = a.token.clone();
        o.config_path = config_path.map(ToOwned::to_owned);
        o.photos_dir = a.photos.clone();
        o.calibration = calibration;
        o.topics = mcap;
    };
    let (mut console, simulated) = match &a.link {
        Some(link) => {
            let mut options = ConsoleOptions::new(config.clone(), link.clone());
            set(&mut options);
            options.camera = CameraSource::either(a.camera_device.as_deref(), a.camera_url.as_deref());
            (Console::spawn(options).map_err(console_failure)?, None)
        }
        None => {
            let sim =
                hephaestus_scenario::simulated_console(config.clone(), a.seed, set).map_err(|e| match e {
                    hephaestus_scenario::SimulatedConsoleError::Console(e) => console_failure(e),
                    e => Failure::unmet(e),
                })?;
            (sim.console, Some(sim.workstation))
        }
    };
    note(&format!(
        "the bench console: {}  (Ctrl-C stops the arm and ends it)",
        console.url()
    ));
    let _ros = connect(&mut console, a)?;
    if let Some(workstation) = simulated {
        note(&format!(
            "the simulated workstation: its camera and its truth at http://{} (GET /frame.jpg, /truth)",
            workstation.http_addr()
        ));
        note("the simulated workstation: its person calibrates the camera…");
        // A client cannot end the console: a calibration that fails (the board knocked over)
        // is said, and the console serves on, to be calibrated from its page.
        match console.calibrate_by_hand(14) {
            Ok(said) => note(&said),
            Err(e) => note(&format!("{e}: calibrate it from the page (Calibration)")),
        }
        if a.balls > 0 {
            note(&format!(
                "{} balls put down on the board",
                workstation.put_balls(a.balls.into(), a.seed)
            ));
        }
    }
    while !stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(50));
    }
    // The recording finished with the console: said, as the sort says it.
    match console.shutdown() {
        Ok(Some(done)) => note(&done.to_string()),
        Ok(None) => {}
        Err(e) => note(&format!("the recording: {e}")),
    }
    Err(Failure::Interrupted {
        report: None,
        why: "interrupted: the arm stopped where it was; the console ended".into(),
    })
}

//! `hephaestus`: the command line of the Hephaestus arm toolkit.
//!
//! Parses arguments, loads the configuration, calls the library crates and prints their answers
//! (human text, or one JSON document with `--json`). It holds no logic a library should own.
//! Exit status: 0 success (or stdout closed by its reader), 1 an output could not be written,
//! 2 bad input, 3 a well-formed request that cannot be met or a job partly failed, 130 stopped
//! by Ctrl-C or SIGTERM (the arm holding where it was).

mod bench;
mod camera;
mod capture;
mod console;
mod files;
mod hardware;
mod jog;
mod kinematics;
mod measure;
mod output;
mod plot;
mod record;
mod ros2;
mod sort;
mod trajectory;
mod units;
mod vision;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use hephaestus_config::Config;

use crate::output::{CommandResult, Failure};

#[derive(Parser)]
#[command(
    name = "hephaestus",
    version,
    about = "Control, model and simulate the Hephaestus ball-sorting arm"
)]
#[command(
    after_help = "Angles are degrees unless --rad is given; lengths are millimetres.\n\
Exit status: 0 success, 1 an output could not be written, 2 bad input,\n\
3 a well-formed request that cannot be met (or a job with some part failed),\n\
130 stopped by Ctrl-C or SIGTERM (the arm holds where it was)."
)]
struct Cli {
    /// Configuration file (TOML); the built-in real arm when absent.
    #[arg(long, global = true, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Print exactly one JSON document on stdout.
    #[arg(long, global = true)]
    json: bool,
    /// Joint angles on the command line are radians, not degrees.
    #[arg(long, global = true)]
    rad: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Sort the balls into their bins: the main job, in simulation (or on the real arm with --link).
    #[command(
        after_help = "Examples:\n  hephaestus sort\n  hephaestus sort --seed 7 --balls 6 --lighting dim --json\n  hephaestus sort --plots plots/\n  hephaestus sort --record sort.rrd   (built with --features rerun)\n  hephaestus sort --link hid --camera-device /dev/video0 --camera camera.toml --extrinsics extrinsics.toml"
    )]
    Sort(sort::SortArgs),
    /// Run many randomised simulated sorts in parallel: the regression gate.
    #[command(after_help = "Example: hephaestus sim-eval --scenes 200 --jobs 2 --json")]
    SimEval(sort::SimEvalArgs),
    /// Forward kinematics: tool position and every DH frame.
    #[command(after_help = "Example: hephaestus fk 0 30 -20 --json")]
    Fk(kinematics::JointArgs),
    /// Position Jacobian (mm/rad) and manipulability.
    #[command(after_help = "Example: hephaestus jacobian 0 30 -20 --json")]
    Jacobian(kinematics::JointArgs),
    /// Inverse kinematics for a tool position, or for a file of positions with --batch.
    #[command(
        after_help = "Examples:\n  hephaestus ik 100 0 140 --json\n  hephaestus ik 120 40 30 --solver numeric --seed 0 45 0\n  hephaestus ik --batch targets.csv --json"
    )]
    Ik(kinematics::IkArgs),
    /// A cubic or quintic joint trajectory, sampled.
    #[command(
        after_help = "Example: hephaestus traj --from 0 0 0 --to 45 30 -20 --kind quintic --samples 50 --json"
    )]
    Traj(trajectory::TrajArgs),
    /// Calibrate the camera: intrinsics from board photos, or the board's pose from one.
    #[command(
        subcommand,
        after_help = "Examples:\n  hephaestus calibrate intrinsics photos/ --square 25 --model fisheye --out camera.toml --report report/\n  hephaestus calibrate extrinsics board.png --camera camera.toml --out extrinsics.toml"
    )]
    Calibrate(camera::CalibrateCommand),
    /// Camera tools: photos from the webcam or a network camera.
    #[command(
        subcommand,
        after_help = "Examples:\n  hephaestus camera capture --camera-device /dev/video0 --out photos/ --count 60 --interval 2\n  hephaestus camera capture --camera-url http://127.0.0.1:8080/frame.jpg --once empty.png"
    )]
    Camera(capture::CameraCommand),
    /// Remove the lens distortion from an image.
    #[command(after_help = "Example: hephaestus undistort frame.png --camera camera.toml --out flat.png")]
    Undistort(camera::UndistortArgs),
    /// Pixel → board plane → robot frame.
    #[command(
        after_help = "Example: hephaestus locate 412 305 --camera camera.toml --extrinsics extrinsics.toml --height 12 --json"
    )]
    Locate(camera::LocateArgs),
    /// Find the balls in an image.
    #[command(
        after_help = "Examples:\n  hephaestus detect frame.png --overlay detections.png --json\n  hephaestus detect frame.png --camera camera.toml --extrinsics extrinsics.toml --top-view balls.png"
    )]
    Detect(vision::DetectArgs),
    /// Vision tools: threshold tuning.
    #[command(
        subcommand,
        after_help = "Example: hephaestus vision tune balls.png --out hephaestus.toml"
    )]
    Vision(vision::VisionCommand),
    /// Run an emulated arm: the firmware over UDP (with --world, the whole workstation and its
    /// camera over HTTP), or an LX-224 bus on a pseudo-terminal.
    #[command(
        after_help = "Examples:\n  hephaestus emulate --udp 127.0.0.1:1865\n  hephaestus emulate --lx224 --fault silent:2\n  hephaestus emulate --udp 127.0.0.1:1865 --world --camera-http 127.0.0.1:8080"
    )]
    Emulate(hardware::EmulateArgs),
    /// Drive the arm through its firmware (udp://ADDR, hid) or its servo bus (lx224:PATH).
    #[command(
        after_help = "Examples:\n  hephaestus arm --link udp://127.0.0.1:1865 move-to 100 0 140 --json\n  hephaestus arm --link hid state"
    )]
    Arm(hardware::ArmArgs),
    /// Talk to LX-224 servos on a serial bus adapter.
    #[command(
        after_help = "Examples:\n  hephaestus servo --port /dev/ttyUSB0 scan --json\n  hephaestus servo --port /dev/ttyUSB0 move 1 500 1000"
    )]
    Servo(hardware::ServoArgs),
    /// Plots: a trajectory's joints and tool path.
    #[command(
        subcommand,
        after_help = "Example: hephaestus plot traj --from 0 0 0 --to 45 30 -20 --out plots/"
    )]
    Plot(plot::PlotCommand),
    /// Write the arm's URDF (links as cylinders, joints with the configured limits).
    #[command(after_help = "Example: hephaestus urdf --out hephaestus.urdf")]
    Urdf(plot::UrdfArgs),
    /// The bench console: the whole workstation live in a browser (the simulated one by default).
    #[command(
        after_help = "Examples:\n  hephaestus console\n  hephaestus --config hephaestus.toml console --link hid --camera-device /dev/video0 --camera camera.toml --extrinsics extrinsics.toml\n  hephaestus console --listen 0.0.0.0:8000 --token SECRET"
    )]
    Console(console::ConsoleArgs),
    /// Print the configuration in use (the built-in real arm by default) as TOML.
    #[command(after_help = "Example: hephaestus config > hephaestus.toml")]
    Config,
}

fn main() -> ExitCode {
    // clap takes `-inf` for the short options -i -n -f (it knows only digits as negative
    // numbers): say what it is before it does.
    if let Some(word) = std::env::args()
        .skip(1)
        .find(|a| units::is_negative_non_finite(a))
    {
        output::note(&format!("error: `{word}` is not a finite number"));
        return ExitCode::from(2);
    }
    let cli = Cli::parse();
    let outcome = run(&cli);
    output::finish(outcome, cli.json)
}

fn run(cli: &Cli) -> CommandResult {
    let config = match &cli.config {
        Some(path) => {
            let (config, warnings) = Config::load_noting(path).map_err(Failure::bad_input)?;
            warnings
                .iter()
                .for_each(|w| output::note(&format!("warning: {w}")));
            config
        }
        None => Config::default(),
    };
    let arm = config.arm_model().map_err(Failure::bad_input)?;
    match &cli.command {
        Command::Sort(args) => sort::sort(&config, cli.config.as_deref(), args),
        Command::SimEval(args) => sort::sim_eval(&config, args, cli.json),
        Command::Fk(args) => kinematics::fk(&arm, args, cli.rad),
        Command::Jacobian(args) => kinematics::jacobian(&arm, args, cli.rad),
        Command::Ik(args) => kinematics::ik(&arm, args, cli.rad, cli.json),
        Command::Traj(args) => trajectory::traj(&arm, args, cli.rad),
        Command::Plot(command) => plot::plot(&arm, command, cli.rad),
        Command::Urdf(args) => plot::urdf(&arm, args),
        Command::Detect(args) => vision::detect(&config, cli.config.as_deref(), args),
        Command::Calibrate(command) => camera::calibrate(&config, cli.config.as_deref(), command),
        Command::Camera(command) => capture::camera(&config, command),
        Command::Undistort(args) => camera::undistort(args),
        Command::Locate(args) => camera::locate(&config, args),
        Command::Vision(command) => vision::vision(&config, cli.config.as_deref(), command),
        Command::Emulate(args) => hardware::emulate(&config, args, cli.json),
        Command::Arm(args) => hardware::arm(&config, cli.config.as_deref(), args, cli.rad),
        Command::Servo(args) => hardware::servo(&config, args),
        Command::Console(args) => console::console(&config, cli.config.as_deref(), args),
        Command::Config => Ok(output::Report::new(
            serde_json::to_value(&config).map_err(Failure::bad_input)?,
            config.to_commented_toml(),
        )),
    }
}

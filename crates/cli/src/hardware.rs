//! `emulate`, `arm` and `servo`: the real arm's protocols, and their emulators.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand, ValueEnum};
use hephaestus_arm::{Arm, ArmError, MoveReport};
use hephaestus_bench::{Jogger, KEYS, STEP_DEG, STEP_MM, Taught};
use hephaestus_config::Config;
use hephaestus_link::lx224::{self, Lx224Bus, ServoRequest};
use hephaestus_link::{ArmLink, GripperOpening, LinkError, LinkSpec};
use hephaestus_sim::{Fault, FaultPlan};
use hephaestus_vision::BallColor;
use hephaestus_workstation::{Emulation, WorkstationOptions};
use nalgebra::Vector3;
use serde_json::json;

use crate::bench::{arm_failure, bench_failure, open_arm};
use crate::files::config_to_write;
use crate::jog::{KeyMode, jog, where_line};
use crate::kinematics::three;
use crate::output::note;
use crate::output::{CommandResult, Failure, Report};
use crate::units::{deg, joints_in};
use hephaestus_kinematics::JointVector;

#[derive(Args)]
pub struct EmulateArgs {
    /// Serve the emulated firmware over UDP at ADDR (e.g. 127.0.0.1:1865).
    #[arg(
        long,
        value_name = "ADDR",
        conflicts_with = "lx224",
        required_unless_present = "lx224"
    )]
    udp: Option<String>,
    /// Emulate an LX-224 bus with servos 1, 2, 3 on a pseudo-terminal; prints its path.
    #[arg(long)]
    lx224: bool,
    /// With --lx224: one more servo, of this id, driving a gripper.
    #[arg(long, value_name = "ID", requires = "lx224", value_parser = clap::value_parser!(u8).range(4..=253))]
    gripper_servo: Option<u8>,
    /// Emulate the whole workstation: the firmware drives a simulated world (board, bins,
    /// balls put down over HTTP) whose mounted camera is served at --camera-http.
    #[arg(long, requires_all = ["udp", "camera_http"])]
    world: bool,
    /// Serve the world's camera and its controls over HTTP at ADDR (with --world).
    #[arg(long, value_name = "ADDR", requires = "world")]
    camera_http: Option<String>,
    /// Inject a fault: drop:P, corrupt:P, garbage:P, delay:MS, silent:ID, silent. Repeatable.
    #[arg(long = "fault", value_name = "KIND")]
    faults: Vec<Fault>,
    /// Seed of the fault and noise generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// With --world: the board lies elsewhere than the configuration says, moved by X, Y mm
    /// (robot frame) and turned by YAW degrees about its origin.
    #[arg(long, value_name = "X,Y,YAW_DEG", requires = "world", value_parser = three_numbers, allow_hyphen_values = true)]
    board_at: Option<[f64; 3]>,
    /// With --world: each servo's zero is off by these degrees (joints 1–3), as after a bad
    /// re-homing.
    #[arg(long, value_name = "A,B,C", requires = "world", value_parser = three_numbers, allow_hyphen_values = true)]
    offsets_deg: Option<[f64; 3]>,
    /// With --world: what the world holds (the arm without sensor noise, the balls where they
    /// are, the mounted camera's view) as ROS 2 topics under NS/world, node hephaestus_world.
    #[command(flatten)]
    ros: crate::ros2::RosArgs,
}

pub fn emulate(config: &Config, args: &EmulateArgs, json_out: bool) -> CommandResult {
    let world_topics = args.ros.options().wanted();
    if world_topics && !args.world {
        return Err(Failure::BadInput(
            "--mcap, --ros2 and --foxglove on emulate say what the world holds: with --world".into(),
        ));
    }
    if args.ros.ros2_commands {
        return Err(Failure::BadInput(
            "--ros2-commands: the emulated world takes no commands (the console does)".into(),
        ));
    }
    args.ros.check()?;
    if let Some(path) = &args.ros.mcap {
        crate::files::check_outputs(&[], &[crate::files::Output::File(path)])?;
    }
    let faults = FaultPlan::new(&args.faults, args.seed);
    let model = config.arm_model().map_err(Failure::bad_input)?;
    let emulation = if args.world {
        Emulation::Workstation(WorkstationOptions {
            udp: args.udp.clone().unwrap_or_default(),
            http: args.camera_http.clone().unwrap_or_default(),
            seed: args.seed,
            model,
            faults,
            bins: config.sorter.bins_on_table(),
            board_to_robot: args
                .board_at
                .map(|[x, y, yaw]| config.workspace.board_to_robot.moved(x, y, yaw.to_radians())),
            zero_error: args
                .offsets_deg
                .map_or_else(JointVector::zeros, |d| joints_in(&d, false)),
        })
    } else if args.lx224 {
        Emulation::Bus {
            gripper_servo: args.gripper_servo,
            faults,
        }
    } else {
        let addr = args.udp.clone().unwrap_or_else(|| "127.0.0.1:1865".into());
        Emulation::Firmware { addr, model, faults }
    };
    let running = emulation.start().map_err(Failure::bad_input)?;
    // Whoever started the emulator reads this line to find it; with no reader it runs on.
    let line = if json_out {
        serde_json::Value::Object(
            running
                .endpoints()
                .into_iter()
                .map(|(k, v)| (k.into(), v.into()))
                .collect(),
        )
        .to_string()
    } else {
        running.to_string()
    };
    let _ = crate::output::print(&format!("{line}\n"));
    match (&running, world_topics) {
        (hephaestus_workstation::Emulator::Workstation(w), true) => world_on_ros(config, args, w),
        _ => {
            running.wait();
            Ok(Report::printed())
        }
    }
}

/// What the emulated world holds, as the bench's topics under NS/world, until Ctrl-C.
fn world_on_ros(
    config: &Config,
    args: &EmulateArgs,
    world: &hephaestus_workstation::Workstation,
) -> CommandResult {
    let model = world
        .model()
        .ok_or_else(|| Failure::unmet("the emulated world is gone"))?;
    let ros = args.ros.options().under("world");
    let mut topics = crate::ros2::start(&ros, config, &model, None, None)?;
    let hooks = hephaestus_ros2::run::Hooks {
        stop: None,
        trajectories: None,
        say: std::sync::Arc::new(|line: String| note(&line)),
        node: hephaestus_ros2::keys::WORLD_NODE,
    };
    crate::ros2::connect(&mut topics, &ros, hooks, None)?;
    let look = || {
        world.truth().map(|truth| hephaestus_ros2::run::WorldLook {
            joints: truth.joints,
            gripper_closed: truth.gripper.map(|g| g < 90),
            balls: truth
                .balls
                .into_iter()
                .map(|b| (b.color, b.position_mm.into()))
                .collect(),
        })
    };
    let frame = || world.frame_jpeg().map(|jpeg| jpeg.to_vec());
    hephaestus_ros2::run::mirror(&topics.live(), &hephaestus_bench::stop_on_signals(), look, frame);
    let recorded = crate::ros2::finish(topics, None)?;
    Err(Failure::Interrupted {
        report: recorded.map(|r| Report::new(json!({ "mcap": r }), String::new())),
        why: "interrupted: the emulated world ended".into(),
    })
}

/// `A,B,C`: three finite numbers, each within 1000.
fn three_numbers(text: &str) -> Result<[f64; 3], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(crate::units::finite)
        .collect::<Result<_, _>>()?;
    match <[f64; 3]>::try_from(values) {
        Ok(v) if v.iter().all(|x| x.abs() <= 1000.0) => Ok(v),
        _ => Err(format!("`{text}` is not three numbers A,B,C within ±1000")),
    }
}

#[derive(Args)]
pub struct ArmArgs {
    /// How to reach the arm: udp://HOST:PORT, hid (or hid:/dev/hidrawN), or lx224:PATH.
    #[arg(long, value_name = "LINK")]
    pub link: LinkSpec,
    #[command(subcommand)]
    pub action: ArmAction,
}

#[derive(Subcommand)]
pub enum ArmAction {
    /// Where the arm is: joint angles, tool position, velocities, setpoint and goal.
    #[command(
        visible_alias = "where",
        after_help = "Example: hephaestus arm --link udp://127.0.0.1:1865 where --json"
    )]
    State,
    /// Move the tool (or a joint) key by key, limits enforced; keys from a pipe work too.
    #[command(
        after_help = "Keys: d/a x±, w/s y±, r/f z± (mm); u/j, i/k, o/l joints 1–3 ± (°); ]/[ steps ×2/÷2; p where; q quit.\nExample: hephaestus arm --link udp://127.0.0.1:1865 jog --step-mm 5"
    )]
    Jog {
        /// Tool step (mm).
        #[arg(long, default_value_t = 5.0, value_parser = crate::units::finite)]
        step_mm: f64,
        /// Joint step (degrees).
        #[arg(long, default_value_t = 5.0, value_parser = crate::units::finite)]
        step_deg: f64,
    },
    /// Store the tool's position as the home or a bin's drop point in the --config file
    /// (keeping its comments and layout).
    #[command(
        after_help = "Examples:\n  hephaestus --config hephaestus.toml arm --link hid teach home\n  hephaestus --config hephaestus.toml arm --link hid teach bin red"
    )]
    Teach {
        /// `home`, or `bin COLOUR`.
        #[arg(num_args = 1..=2, value_names = ["home|bin", "COLOUR"])]
        what: Vec<String>,
    },
    /// Move to joint angles (quintic, durations from the joint limits).
    #[command(after_help = "Example: hephaestus arm --link udp://127.0.0.1:1865 move-joints 0 30 -20")]
    MoveJoints {
        #[arg(num_args = 3, value_names = ["Q1", "Q2", "Q3"], allow_negative_numbers = true, value_parser = crate::units::finite)]
        q: Vec<f64>,
    },
    /// Move the tool to X Y Z (mm).
    #[command(after_help = "Example: hephaestus arm --link udp://127.0.0.1:1865 move-to 100 0 140 --json")]
    MoveTo {
        #[arg(num_args = 3, value_names = ["X", "Y", "Z"], allow_negative_numbers = true, value_parser = crate::units::finite)]
        x: Vec<f64>,
    },
    /// open, close, or an opening 0–180.
    #[command(after_help = "Example: hephaestus arm --link udp://127.0.0.1:1865 gripper close")]
    Gripper { opening: GripperOpening },
    /// Go to the firmware's calibration (homing) pose, `[arm] homing_pose_deg` — not the
    /// sorter's taught `[sorter] home_mm` (`move-to` goes there).
    #[command(after_help = "Example: hephaestus arm --link udp://127.0.0.1:1865 home")]
    Home,
    /// With the arm held at its homing pose, measure the joint offsets and write them to FILE.
    #[command(after_help = "Example: hephaestus arm --link hid calibrate-offsets --out hephaestus.toml")]
    CalibrateOffsets {
        /// Write the configuration with the measured offsets here (a new file: not --config).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
}

/// `teach home` or `teach bin COLOUR`, and the file it goes into.
fn teach_setting<'a>(what: &[String], config_path: Option<&'a Path>) -> Result<(&'a Path, Taught), Failure> {
    let taught = match what {
        [w] if w == "home" => Taught::Home,
        [w, color] if w == "bin" && !color.trim().is_empty() => Taught::Bin(BallColor::from(color.trim())),
        _ => return Err(Failure::BadInput("teach takes `home` or `bin COLOUR`".into())),
    };
    Ok((config_to_write(config_path, "teach writes")?, taught))
}

fn arrived(arm: &mut Arm<Box<dyn ArmLink>>, moved: Result<MoveReport, ArmError>) -> CommandResult {
    let report = moved.map_err(arm_failure)?;
    Report::of(&hephaestus_bench::arrival(arm, &report).map_err(arm_failure)?)
}

pub fn arm(config: &Config, config_path: Option<&Path>, args: &ArmArgs, rad: bool) -> CommandResult {
    // Checked before the link opens: teaching needs the file it writes into.
    let teach = match &args.action {
        ArmAction::Teach { what } => Some(teach_setting(what, config_path)?),
        // The whole configuration rewritten: never over the one in use (its comments would go).
        ArmAction::CalibrateOffsets { out } => {
            let inputs: Vec<&Path> = config_path.into_iter().collect();
            crate::files::check_outputs(&inputs, &[crate::files::Output::Toml(out)])?;
            None
        }
        _ => None,
    };
    let mut arm = open_arm(config, &args.link)?;
    match &args.action {
        ArmAction::State => {
            Report::of(&hephaestus_bench::state(&mut arm).map_err(|e| bench_failure(e, None))?)
        }
        ArmAction::MoveJoints { q } => {
            let q = joints_in(&three(q)?, rad);
            let moved = arm.move_jp(&q);
            arrived(&mut arm, moved)
        }
        ArmAction::Jog { step_mm, step_deg } => {
            if !STEP_MM.contains(step_mm) || !STEP_DEG.contains(step_deg) {
                return Err(Failure::BadInput(
                    "--step-mm must be 0.1–50 and --step-deg 0.1–30".into(),
                ));
            }
            let mut keys = Jogger::new(*step_mm, *step_deg);
            note(KEYS);
            note(&where_line(&mut arm).map_err(arm_failure)?);
            {
                let _keys = KeyMode::enter();
                jog(&mut arm, &mut std::io::stdin().lock(), &mut keys, false)?;
            }
            let p = arm.measured_cp().map_err(arm_failure)?;
            let q = arm.measured_jp().map_err(arm_failure)?;
            Ok(Report::new(
                json!({ "position_mm": [p.x, p.y, p.z], "q_deg": deg(q), "moves": keys.moves, "refused": keys.refused }),
                format!(
                    "{}; {} steps, {} refused\n",
                    where_line(&mut arm).map_err(arm_failure)?,
                    keys.moves,
                    keys.refused
                ),
            ))
        }
        ArmAction::Teach { .. } => {
            let (path, what) = teach.ok_or_else(|| Failure::BadInput("nothing to teach".into()))?;
            let lesson =
                hephaestus_bench::teach(&mut arm, path, &what).map_err(|e| bench_failure(e, None))?;
            Report::of(&lesson)
        }
        ArmAction::MoveTo { x } => {
            let x = Vector3::from(three(x)?);
            let moved = arm.move_cp(&x);
            arrived(&mut arm, moved)
        }
        ArmAction::Home => {
            let moved = arm.home();
            arrived(&mut arm, moved)
        }
        ArmAction::Gripper { opening } => {
            arm.set_gripper(*opening).map_err(arm_failure)?;
            Ok(Report::new(
                json!({ "gripper": opening.value() }),
                format!("gripper set to {}\n", opening.value()),
            ))
        }
        ArmAction::CalibrateOffsets { out } => Report::of(
            &hephaestus_bench::calibrate_offsets(&mut arm, config, out)
                .map_err(|e| bench_failure(e, None))?,
        ),
    }
}

#[derive(Args)]
pub struct ServoArgs {
    /// Serial device of the bus adapter, e.g. /dev/ttyUSB0.
    #[arg(long, value_name = "PATH")]
    pub port: String,
    #[command(subcommand)]
    pub action: ServoAction,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

#[derive(Subcommand)]
pub enum ServoAction {
    /// Find the servos on the bus (ids 0–253).
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 scan --json")]
    Scan,
    /// Read a servo's position.
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 read 2")]
    Read { id: u8 },
    /// Move a servo to POS (0–1000 ticks) in MS milliseconds.
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 move 1 500 1000")]
    Move { id: u8, pos: u16, ms: u16 },
    /// Give a servo a new id.
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 id 1 3")]
    Id { old: u8, new: u8 },
    /// Adjust and save a servo's zero offset (−125–125 ticks).
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 offset 2 -12")]
    Offset {
        id: u8,
        #[arg(allow_negative_numbers = true)]
        ticks: i8,
    },
    /// Set a servo's angle limits (ticks).
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 limits 3 100 900")]
    Limits { id: u8, min: u16, max: u16 },
    /// Torque on or off.
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 torque 1 off")]
    Torque {
        id: u8,
        #[arg(value_enum)]
        state: OnOff,
    },
    /// Supply voltage (mV).
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 vin 1")]
    Vin { id: u8 },
    /// Temperature (°C).
    #[command(after_help = "Example: hephaestus servo --port /dev/ttyUSB0 temp 1")]
    Temp { id: u8 },
}

pub fn servo(config: &Config, args: &ServoArgs) -> CommandResult {
    let mut bus = Lx224Bus::open(&args.port).map_err(|e| Failure::BadInput(e.to_string()))?;
    bus.retry = config.link.retry().map_err(Failure::bad_input)?;
    let request = match args.action {
        ServoAction::Scan => ServoRequest::Scan,
        ServoAction::Read { id } => ServoRequest::Read(id),
        ServoAction::Move { id, pos, ms } => ServoRequest::Move {
            id,
            position: pos,
            time_ms: ms,
        },
        ServoAction::Id { old, new } => ServoRequest::ChangeId { old, new },
        ServoAction::Offset { id, ticks } => ServoRequest::Offset { id, ticks },
        ServoAction::Limits { id, min, max } => ServoRequest::Limits { id, min, max },
        ServoAction::Torque { id, state } => ServoRequest::Torque {
            id,
            on: state == OnOff::On,
        },
        ServoAction::Vin { id } => ServoRequest::Vin(id),
        ServoAction::Temp { id } => ServoRequest::Temp(id),
    };
    let answer = lx224::serve(&mut bus, request).map_err(|e| match e {
        LinkError::BadArgument(_) => Failure::bad_input(e),
        _ => Failure::unmet(e),
    })?;
    Report::of(&answer)
}

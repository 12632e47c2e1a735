//! `emulate`, `arm` and `servo`: the real arm's protocols, and their emulators.

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, Subcommand};
use hephaestus_arm::{Arm, MoveReport};
use hephaestus_bench::Taught;
use hephaestus_config::Config;
use hephaestus_link::lx224::{BusPort, Command, DEG_PER_TICK, Lx224Bus, Reply};
use hephaestus_link::{ArmLink, GripperOpening, LinkError, LinkSpec, RetryPolicy};
use hephaestus_sim::{Fault, FaultPlan, FirmwareServer, VirtualBus, VirtualServo};
use hephaestus_vision::BallColor;
use hephaestus_workstation::{Workstation, WorkstationOptions};
use nalgebra::Vector3;
use serde_json::json;

use crate::bench::{arm_failure, bench_failure, open_arm};
use crate::files::{config_to_write, write_atomic};
use crate::jog::{JogCount, KEYS, KeyMode, Steps, jog, where_line};
use crate::kinematics::three;
use crate::output::note;
use crate::output::{CommandResult, Failure, Report};
use crate::units::{deg, degrees, joints_in};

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
    faults: Vec<String>,
    /// Seed of the fault and noise generator.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn faults(args: &EmulateArgs) -> Result<FaultPlan, Failure> {
    let parsed: Vec<Fault> = args
        .faults
        .iter()
        .map(|f| f.parse::<Fault>())
        .collect::<Result<_, _>>()
        .map_err(Failure::bad_input)?;
    Ok(FaultPlan::new(&parsed, args.seed))
}

pub fn emulate(config: &Config, args: &EmulateArgs, json_out: bool) -> CommandResult {
    let plan = faults(args)?;
    // Whoever started the emulator reads this line to find it; with no reader it runs on.
    let announce = |what: &str, value: &str| {
        let line = if json_out {
            json!({ what: value }).to_string()
        } else {
            format!("emulated {what} listening on {value} (Ctrl-C to stop)")
        };
        let _ = crate::output::print(&format!("{line}\n"));
    };
    if args.world {
        let options = WorkstationOptions {
            udp: args.udp.clone().unwrap_or_default(),
            http: args.camera_http.clone().unwrap_or_default(),
            seed: args.seed,
            model: config.arm_model().map_err(Failure::bad_input)?,
            faults: plan,
            bins: config.sorter.bins_on_table(),
        };
        let station = Workstation::spawn(options).map_err(Failure::bad_input)?;
        let (udp, http) = (
            format!("udp://{}", station.udp_addr()),
            format!("http://{}", station.http_addr()),
        );
        let line = if json_out {
            json!({ "udp": udp, "http": http }).to_string()
        } else {
            format!("emulated workstation: firmware on {udp}, camera on {http}/frame.jpg (Ctrl-C to stop)")
        };
        let _ = crate::output::print(&format!("{line}\n"));
        station.wait();
    } else if args.lx224 {
        let mut servos: Vec<VirtualServo> = (1..=3).map(|id| VirtualServo::new(id, 500)).collect();
        servos.extend(args.gripper_servo.map(|id| VirtualServo::new(id, 500)));
        let bus = VirtualBus::spawn_with(servos, plan)
            .map_err(|e| Failure::BadInput(format!("cannot create a pseudo-terminal: {e}")))?;
        announce("lx224", bus.path());
        bus.wait();
    } else {
        let model = config.arm_model().map_err(Failure::bad_input)?;
        let addr = args.udp.as_deref().unwrap_or("127.0.0.1:1865");
        let server = FirmwareServer::emulate(addr, &model, plan)
            .map_err(|e| Failure::BadInput(format!("cannot listen on {addr}: {e}")))?;
        announce("udp", &format!("udp://{}", server.addr()));
        server.wait();
    }
    Ok(Report::printed())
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
    Gripper { opening: String },
    /// Go to the firmware's calibration pose.
    #[command(after_help = "Example: hephaestus arm --link udp://127.0.0.1:1865 home")]
    Home,
    /// With the arm held at its homing pose, measure the joint offsets and write them to FILE.
    #[command(after_help = "Example: hephaestus arm --link hid calibrate-offsets --out hephaestus.toml")]
    CalibrateOffsets {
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

fn move_report(arm: &mut Arm<Box<dyn ArmLink>>, r: &MoveReport) -> CommandResult {
    let q = arm.measured_jp().map_err(arm_failure)?;
    let p = arm.model().forward(&q);
    let json = json!({
        "q_deg": deg(q),
        "position_mm": [p.x, p.y, p.z],
        "goal_deg": deg(r.goal),
        "planned_s": r.planned_s,
        "elapsed_s": r.elapsed_s,
        "final_error_deg": degrees(r.final_error),
    });
    let human = format!(
        "arrived in {:.2} s (planned {:.2} s), error {:.2}°, tool at ({:.1}, {:.1}, {:.1}) mm\n",
        r.elapsed_s,
        r.planned_s,
        degrees(r.final_error),
        p.x,
        p.y,
        p.z
    );
    Ok(Report::new(json, human))
}

pub fn arm(config: &Config, config_path: Option<&Path>, args: &ArmArgs, rad: bool) -> CommandResult {
    // Checked before the link opens: teaching needs the file it writes into.
    let teach = match &args.action {
        ArmAction::Teach { what } => Some(teach_setting(what, config_path)?),
        _ => None,
    };
    let mut arm = open_arm(config, &args.link)?;
    let model = arm.model().clone();
    match &args.action {
        ArmAction::State => {
            let js = arm
                .link_mut()
                .measured_js()
                .map_err(|e| Failure::Unmet(e.to_string()))?;
            let setpoint = arm
                .link_mut()
                .setpoint_js()
                .map_err(|e| Failure::Unmet(e.to_string()))?;
            let goal = arm
                .link_mut()
                .goal_js()
                .map_err(|e| Failure::Unmet(e.to_string()))?;
            let q = model.from_actuator(&js.position);
            let p = model.forward(&q);
            let json = json!({
                "q_deg": deg(q),
                "position_mm": [p.x, p.y, p.z],
                "velocity_deg_s": deg(js.velocity),
                "setpoint_deg": deg(model.from_actuator(&setpoint.position)),
                "goal_deg": deg(model.from_actuator(&goal)),
            });
            let qd = deg(q);
            let human = format!(
                "q = ({:.2}°, {:.2}°, {:.2}°), tool at ({:.1}, {:.1}, {:.1}) mm\n",
                qd[0], qd[1], qd[2], p.x, p.y, p.z
            );
            Ok(Report::new(json, human))
        }
        ArmAction::MoveJoints { q } => {
            let q = joints_in(&three(q)?, rad);
            let r = arm.move_jp(&q).map_err(arm_failure)?;
            move_report(&mut arm, &r)
        }
        ArmAction::Jog { step_mm, step_deg } => {
            if !(0.1..=50.0).contains(step_mm) || !(0.1..=30.0).contains(step_deg) {
                return Err(Failure::BadInput(
                    "--step-mm must be 0.1–50 and --step-deg 0.1–30".into(),
                ));
            }
            let mut steps = Steps {
                mm: *step_mm,
                deg: *step_deg,
            };
            note(KEYS);
            note(&where_line(&mut arm).map_err(arm_failure)?);
            let mut count = JogCount::default();
            {
                let _keys = KeyMode::enter();
                jog(
                    &mut arm,
                    &mut std::io::stdin().lock(),
                    &mut steps,
                    false,
                    &mut count,
                )?;
            }
            let p = arm.measured_cp().map_err(arm_failure)?;
            let q = arm.measured_jp().map_err(arm_failure)?;
            Ok(Report::new(
                json!({ "position_mm": [p.x, p.y, p.z], "q_deg": deg(q), "moves": count.moves, "refused": count.refused }),
                format!(
                    "{}; {} steps, {} refused\n",
                    where_line(&mut arm).map_err(arm_failure)?,
                    count.moves,
                    count.refused
                ),
            ))
        }
        ArmAction::Teach { .. } => {
            let (path, what) = teach.ok_or_else(|| Failure::BadInput("nothing to teach".into()))?;
            let (key, p) =
                hephaestus_bench::teach(&mut arm, path, &what).map_err(|e| bench_failure(e, None))?;
            Ok(Report::new(
                json!({ "key": key, "position_mm": p, "config": path }),
                format!(
                    "{key} = [{:.2}, {:.2}, {:.2}] written to {}\n",
                    p[0],
                    p[1],
                    p[2],
                    path.display()
                ),
            ))
        }
        ArmAction::MoveTo { x } => {
            let x = Vector3::from(three(x)?);
            let r = arm.move_cp(&x).map_err(arm_failure)?;
            move_report(&mut arm, &r)
        }
        ArmAction::Home => {
            let r = arm.home().map_err(arm_failure)?;
            move_report(&mut arm, &r)
        }
        ArmAction::Gripper { opening } => {
            let value = match opening.as_str() {
                "open" => GripperOpening::OPEN,
                "close" => GripperOpening::CLOSED,
                n => n
                    .parse::<u8>()
                    .ok()
                    .and_then(|v| GripperOpening::new(v).ok())
                    .ok_or_else(|| {
                        Failure::BadInput(format!("gripper takes open, close or 0–180, not `{n}`"))
                    })?,
            };
            arm.set_gripper(value).map_err(arm_failure)?;
            Ok(Report::new(
                json!({ "gripper": value.value() }),
                format!("gripper set to {}\n", value.value()),
            ))
        }
        ArmAction::CalibrateOffsets { out } => {
            let known = model.homing_pose();
            let offsets = arm.measure_offsets(&known, 50).map_err(arm_failure)?;
            let mut updated = config.clone();
            for (j, o) in updated.arm.joints.iter_mut().zip(offsets.iter()) {
                j.offset_deg = degrees(*o);
            }
            // Whole or not at all: a full disk must not leave an empty file that loads as the
            // built-in defaults.
            write_atomic(out, updated.to_toml_string().as_bytes())?;
            let o = deg(offsets);
            Ok(Report::new(
                json!({ "offsets_deg": o, "out": out }),
                format!(
                    "offsets ({:.2}°, {:.2}°, {:.2}°) written to {}\n",
                    o[0],
                    o[1],
                    o[2],
                    out.display()
                ),
            ))
        }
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
    Torque { id: u8, state: String },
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
    let fault = |e: LinkError| match e {
        LinkError::BadArgument(_) => Failure::BadInput(e.to_string()),
        _ => Failure::Unmet(e.to_string()),
    };
    let (json, human) = match args.action {
        ServoAction::Scan => scan(&mut bus).map_err(fault)?,
        ServoAction::Read { id } => {
            let p = bus.position(id).map_err(fault)?;
            let angle = p as f64 * DEG_PER_TICK;
            let torque = match bus.read(id, Command::LoadRead).map_err(fault)? {
                Reply::Load(on) => on,
                other => {
                    return Err(Failure::Unmet(format!(
                        "servo {id} answered {other:?} to a load read"
                    )));
                }
            };
            (
                json!({ "id": id, "position": p, "angle_deg": angle, "torque": torque }),
                format!(
                    "servo {id}: {p} ticks ({angle:.2}°), torque {}\n",
                    if torque { "on" } else { "off" }
                ),
            )
        }
        ServoAction::Move { id, pos, ms } => {
            bus.write(
                id,
                Command::MoveTimeWrite {
                    position: pos,
                    time_ms: ms,
                },
            )
            .map_err(fault)?;
            (
                json!({ "id": id, "target": pos, "time_ms": ms }),
                format!("servo {id} moving to {pos} in {ms} ms\n"),
            )
        }
        ServoAction::Id { old, new } => {
            let now = bus.change_id(old, new).map_err(|e| match e {
                LinkError::IdTaken { .. } => Failure::unmet(e),
                e => fault(e),
            })?;
            (
                json!({ "old": old, "id": now }),
                format!("servo {old} is now {now}\n"),
            )
        }
        ServoAction::Offset { id, ticks } => {
            bus.write(id, Command::AngleOffsetAdjust { offset: ticks })
                .map_err(fault)?;
            bus.write(id, Command::AngleOffsetWrite).map_err(fault)?;
            let r = bus.read(id, Command::AngleOffsetRead).map_err(fault)?;
            let Reply::AngleOffset(o) = r else {
                return Err(Failure::Unmet(format!("unexpected answer {r:?}")));
            };
            (
                json!({ "id": id, "offset": o }),
                format!("servo {id} offset {o} ticks (saved)\n"),
            )
        }
        ServoAction::Limits { id, min, max } => {
            bus.write(id, Command::AngleLimitWrite { min, max })
                .map_err(fault)?;
            let r = bus.read(id, Command::AngleLimitRead).map_err(fault)?;
            let Reply::AngleLimit { min, max } = r else {
                return Err(Failure::Unmet(format!("unexpected answer {r:?}")));
            };
            (
                json!({ "id": id, "min": min, "max": max }),
                format!("servo {id} limits {min}–{max} ticks\n"),
            )
        }
        ServoAction::Torque { id, ref state } => {
            let torque = match state.as_str() {
                "on" => true,
                "off" => false,
                other => {
                    return Err(Failure::BadInput(format!(
                        "torque takes on or off, not `{other}`"
                    )));
                }
            };
            bus.write(id, Command::LoadWrite { torque }).map_err(fault)?;
            (
                json!({ "id": id, "torque": torque }),
                format!("servo {id} torque {state}\n"),
            )
        }
        ServoAction::Vin { id } => {
            let r = bus.read(id, Command::VinRead).map_err(fault)?;
            let Reply::Vin(mv) = r else {
                return Err(Failure::Unmet(format!("unexpected answer {r:?}")));
            };
            (
                json!({ "id": id, "vin_mv": mv }),
                format!("servo {id}: {mv} mV\n"),
            )
        }
        ServoAction::Temp { id } => {
            let r = bus.read(id, Command::TempRead).map_err(fault)?;
            let Reply::Temp(c) = r else {
                return Err(Failure::Unmet(format!("unexpected answer {r:?}")));
            };
            (json!({ "id": id, "temp_c": c }), format!("servo {id}: {c} °C\n"))
        }
    };
    Ok(Report::new(json, human))
}

/// Every id on the bus: a short wait per id, but every attempt the configuration allows — on a
/// noisy line one lost reply must not make a servo absent.
fn scan(bus: &mut Lx224Bus<impl BusPort>) -> Result<(serde_json::Value, String), LinkError> {
    bus.retry = RetryPolicy {
        timeout: Duration::from_millis(10),
        attempts: bus.retry.attempts,
    };
    let found = bus.scan(0..=253)?;
    let human = found
        .iter()
        .map(|(id, p)| format!("servo {id} at {p} ticks\n"))
        .collect::<String>();
    let servos: Vec<_> = found
        .iter()
        .map(|(id, p)| json!({"id": id, "position": p}))
        .collect();
    Ok((json!({ "servos": servos }), human))
}

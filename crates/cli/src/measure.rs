//! `calibrate board-to-robot`: the user jogs the tool tip onto named board corners; the rigid
//! transform from the board to the robot is fitted to them and written into the configuration.

use std::path::Path;

use clap::Args;
use hephaestus_camera::BoardToRobot;
use hephaestus_config::Config;
use hephaestus_config::edit::Setting;
use nalgebra::Vector3;
use serde_json::json;

use crate::bench::{arm_failure, open_arm};
use crate::files::{config_to_write, write_setting};
use crate::jog::{JogEnd, KeyMode, jog, where_line};
use crate::output::{CommandResult, Failure, Report, note};
use hephaestus_bench::{Jogger, KEYS};

#[derive(Args)]
pub struct BoardToRobotArgs {
    /// How to reach the arm: udp://HOST:PORT, hid (or hid:/dev/hidrawN), or lx224:PATH.
    #[arg(long, value_name = "LINK")]
    link: hephaestus_link::LinkSpec,
    /// The board's inner corners to touch, as COL,ROW (0,0 is the first corner of the board's
    /// grid); three or more that span the board.
    #[arg(long, num_args = 3.., value_name = "COL,ROW", required = true)]
    corners: Vec<String>,
    /// Jog step for the tool (mm).
    #[arg(long, default_value_t = 5.0, value_parser = crate::units::finite)]
    step_mm: f64,
    /// Refuse a fit with any corner farther than this from the fitted board (mm).
    #[arg(long, default_value_t = 3.0, value_parser = crate::units::finite)]
    max_residual_mm: f64,
}

fn corner(text: &str) -> Result<[u32; 2], Failure> {
    let parse = |v: &str| v.trim().parse::<u32>().ok().filter(|n| *n <= 100);
    match text.split_once(',').map(|(c, r)| (parse(c), parse(r))) {
        Some((Some(c), Some(r))) => Ok([c, r]),
        _ => Err(Failure::BadInput(format!(
            "corner `{text}` is not COL,ROW (whole numbers 0–100)"
        ))),
    }
}

pub fn board_to_robot(config: &Config, config_path: Option<&Path>, a: &BoardToRobotArgs) -> CommandResult {
    let path = config_to_write(config_path, "the fit is written")?;
    let corners: Vec<[u32; 2]> = a.corners.iter().map(|c| corner(c)).collect::<Result<_, _>>()?;
    if !(0.1..=50.0).contains(&a.step_mm) || !(0.1..=100.0).contains(&a.max_residual_mm) {
        return Err(Failure::BadInput(
            "--step-mm must be 0.1–50 and --max-residual-mm 0.1–100".into(),
        ));
    }
    let square = config.workspace.square_mm;
    let mut arm = open_arm(config, &a.link)?;
    let mut keys = Jogger::new(a.step_mm, 1.0);
    let mut touched = Vec::new();
    note(KEYS);
    // Which corner is which: (0, 0) is the first inner corner of the grid, columns along the
    // board's x, rows along its y; where the present fit puts each is a place to start from.
    note(&format!(
        "corner (COL, ROW) is COL×{square} mm along the board's x and ROW×{square} mm along its y from corner (0, 0), the grid's first inner corner"
    ));
    {
        let _keys = KeyMode::enter();
        let mut input = std::io::stdin().lock();
        for &[c, r] in &corners {
            let guess = config.workspace.board_to_robot.apply(&Vector3::new(
                f64::from(c) * square,
                f64::from(r) * square,
                0.0,
            ));
            note(&format!(
                "jog the tool tip onto board corner ({c}, {r}) (now fitted near robot ({:.0}, {:.0}, {:.0}) mm), then press Enter to record it",
                guess.x, guess.y, guess.z
            ));
            if jog(&mut arm, &mut input, &mut keys, true)? != JogEnd::Enter {
                return Err(Failure::Unmet(format!(
                    "stopped after {} of {} corners; nothing written",
                    touched.len(),
                    corners.len()
                )));
            }
            let p = arm.measured_cp().map_err(arm_failure)?;
            note(&format!(
                "corner ({c}, {r}) recorded: {}",
                where_line(&mut arm).map_err(arm_failure)?
            ));
            touched.push(p);
        }
    }
    let fit = BoardToRobot::fit_corners(&corners, &touched, square).map_err(Failure::bad_input)?;
    let (worst, mut human) = (fit.worst_mm(), fit.to_string());
    if worst > a.max_residual_mm {
        return Err(Failure::Partial {
            report: Report::new(json!({ "points": fit.points, "written": false }), human),
            status: 3,
            why: format!(
                "the fit is off by up to {worst:.2} mm (> {} mm): a corner touched or named wrongly? nothing written",
                a.max_residual_mm
            ),
        });
    }
    write_setting(path, &Setting::BoardToRobot(fit.fit.matrix))?;
    human += &format!(
        "workspace.board_to_robot written to {} (largest residual {worst:.2} mm)\n",
        path.display()
    );
    Ok(Report::new(
        json!({ "points": fit.points, "matrix": fit.fit.matrix, "written": true, "config": path }),
        human,
    ))
}

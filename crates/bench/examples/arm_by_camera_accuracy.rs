//! How well `calibrate arm-by-camera` finds the board and the joints' zero, against the number
//! of poses: over random board placements (moved up to 15 mm, turned up to 4°) and shoulder
//! and elbow zeros off by up to 2°, on the emulated workstation through the bench's real entry
//! points (firmware over UDP, camera over HTTP, on the wall clock). For each run: where a ball
//! seen by the camera is then located against where it is (mm, over a grid of the workspace),
//! and the joints' zero against the truth (degrees). Prints a Markdown table.
//!
//! `cargo run --release -p hephaestus-bench --example arm_by_camera_accuracy -- [PLACEMENTS [POSES…]]`
//! (20 placements; 4, 8, 12 and 20 poses)

#![allow(clippy::unwrap_used)]

#[path = "../tests/common/mod.rs"]
mod common;

use hephaestus_bench::{ArmByCameraOptions, calibrate_arm_by_camera};
use hephaestus_camera::BoardToRobot;
use hephaestus_config::Config;
use hephaestus_kinematics::JointVector;
use hephaestus_link::LinkSpec;
use hephaestus_sim::{FaultPlan, FrameSize, mounted_renderer};
use hephaestus_webcam::CameraSource;
use hephaestus_workstation::{Workstation, WorkstationOptions};
use nalgebra::{Vector2, Vector3};
use rand::{RngExt, SeedableRng};

/// Where balls seen at the grid's points are located against where they are: mean and worst
/// (mm).
fn located_error(config: &Config, calibration: &hephaestus_bench::Calibration) -> (f64, f64) {
    let renderer = mounted_renderer(FrameSize::Svga);
    let r = config.workspace.ball_radius_mm;
    let mut errors = Vec::new();
    for x in [90.0, 120.0, 150.0, 180.0] {
        for y in [-80.0, -40.0, 0.0, 40.0, 80.0] {
            let truth = Vector3::new(x, y, r);
            let Some(px) = renderer.project(&truth) else {
                continue;
            };
            let Some((_, at)) =
                config
                    .workspace
                    .locate(&calibration.camera, &calibration.pose, &Vector2::from(px), r)
            else {
                continue;
            };
            errors.push((at - truth).norm());
        }
    }
    let mean = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    (mean, errors.iter().copied().fold(0.0, f64::max))
}

/// What one run came to.
struct Outcome {
    /// Where balls are located against where they are: mean and worst (mm).
    located: (f64, f64),
    /// The shoulder's and elbow's zero against the truth (degrees), when fitted.
    zero: Option<[f64; 2]>,
}

/// One run: a bench with its board at `board` and its servos off by `zero` (rad), calibrated by
/// the camera with `poses` poses; the located error (mean, worst, mm) and the shoulder's and
/// elbow's zero error (degrees), or why it failed.
fn run(board: BoardToRobot, zero: JointVector, poses: usize, seed: u64) -> Result<Outcome, String> {
    let mut config = Config::default();
    let station = Workstation::spawn(WorkstationOptions {
        udp: "127.0.0.1:0".into(),
        http: "127.0.0.1:0".into(),
        seed,
        model: config.arm_model().unwrap(),
        faults: FaultPlan::new(&[], seed),
        bins: config.sorter.bins_on_table(),
        board_to_robot: Some(board),
        zero_error: zero,
    })
    .map_err(|e| e.to_string())?;
    let source = CameraSource::Url(format!("http://{}/frame.jpg", station.http_addr()));
    let calibration = common::calibrate(station.http_addr(), &source, &config);
    let link: LinkSpec = format!("udp://{}", station.udp_addr()).parse().unwrap();
    // The base's zero stays (the camera cannot tell it from the board's yaw): only the
    // shoulder's and elbow's are fitted, and with fewer than five poses none.
    let offsets = poses >= 5;
    let options = ArmByCameraOptions {
        poses,
        color: "red".into(),
        offsets,
        max_residual_mm: 3.0,
        held: false,
    };
    let mut ready = || station.put_in_gripper(&"red".into());
    let result = calibrate_arm_by_camera(
        &config,
        &link,
        &source,
        calibration,
        &options,
        None,
        &mut |_| (),
        &mut ready,
    )
    .map_err(|e| e.to_string())?;
    config.workspace.board_to_robot = result.fit.board_to_robot;
    let zero_error = result.fit.offsets_changed_deg.map(|d| {
        [
            (d[1] - zero[1].to_degrees()).abs(),
            (d[2] - zero[2].to_degrees()).abs(),
        ]
    });
    Ok(Outcome {
        located: located_error(&config, &calibration),
        zero: zero_error,
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let placements: u64 = args.first().and_then(|a| a.parse().ok()).unwrap_or(20);
    let mut pose_counts: Vec<usize> = args.iter().skip(1).filter_map(|a| a.parse().ok()).collect();
    if pose_counts.is_empty() {
        pose_counts = vec![4, 8, 12, 20];
    }
    let mut rng = rand::rngs::SmallRng::seed_from_u64(41);
    let benches: Vec<(BoardToRobot, JointVector)> = (0..placements)
        .map(|_| {
            let board = BoardToRobot::default().moved(
                rng.random_range(-15.0..15.0),
                rng.random_range(-15.0..15.0),
                rng.random_range(-4f64..4.0).to_radians(),
            );
            let zero = JointVector::new(
                0.0,
                rng.random_range(-2f64..2.0).to_radians(),
                rng.random_range(-2f64..2.0).to_radians(),
            );
            (board, zero)
        })
        .collect();
    println!(
        "| poses | runs fitted | located error, mean (mm) | located error, worst (mm) | shoulder's zero, rms / worst (°) | elbow's zero, rms / worst (°) |"
    );
    println!("|---|---|---|---|---|---|");
    for poses in pose_counts {
        // Four benches at a time: each moves on the wall clock, mostly waiting.
        let results: Vec<Result<Outcome, String>> = benches
            .chunks(4)
            .flat_map(|chunk| {
                std::thread::scope(|s| {
                    let runs: Vec<_> = chunk
                        .iter()
                        .enumerate()
                        .map(|(k, (board, zero))| s.spawn(move || run(*board, *zero, poses, 100 + k as u64)))
                        .collect();
                    runs.into_iter().map(|h| h.join().unwrap()).collect::<Vec<_>>()
                })
            })
            .collect();
        let fitted: Vec<&Outcome> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
        for e in results.iter().filter_map(|r| r.as_ref().err()) {
            eprintln!("{poses} poses: {e}");
        }
        let mean = fitted.iter().map(|f| f.located.0).sum::<f64>() / fitted.len().max(1) as f64;
        let worst = fitted.iter().map(|f| f.located.1).fold(0.0, f64::max);
        // The zero's error over the runs: root mean square and worst.
        let zero = |k: usize| {
            let errors: Vec<f64> = fitted.iter().filter_map(|f| f.zero.map(|z| z[k])).collect();
            if errors.is_empty() {
                return "— (not fitted)".to_owned();
            }
            let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
            format!("{rms:.2} / {:.2}", errors.iter().copied().fold(0.0, f64::max))
        };
        println!(
            "| {poses} | {} of {} | {mean:.2} | {worst:.2} | {} | {} |",
            fitted.len(),
            results.len(),
            zero(0),
            zero(1)
        );
    }
}

//! `sort` (the main job, in simulation) and `sim-eval` (the regression gate).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use clap::{Args, ValueEnum};
use hephaestus_bench::Calibration;
use hephaestus_config::Config;
use hephaestus_link::LinkSpec;
use hephaestus_ros2::run::{Hooks, RunOptions, RunTopics};
use hephaestus_scenario::{SimSetup, evaluate, renderer, simulate, vision_for};
use hephaestus_sim::{FrameSize, GreenShade, Lighting, SceneSpec, Surface, Surroundings, World};
use hephaestus_sorter::{Observer, SortEvent};
use hephaestus_vision::BallColor;
use hephaestus_webcam::CameraSource;
use serde_json::json;

use crate::bench::bench_failure;
use crate::files::{Output, check_outputs};
use crate::output::{CommandResult, Failure, Report, note};
use crate::plot::write_sort_plots;
use crate::record;
use crate::units::one_of;
use hephaestus_viz::SortPlots;

#[derive(Clone, Copy, ValueEnum)]
pub enum LightingKind {
    Dim,
    Normal,
    Bright,
    Random,
}

#[derive(Args)]
pub struct SortArgs {
    /// Seed of the scene (ball placement, light, noise).
    #[arg(long, default_value_t = 1, conflicts_with = "link")]
    seed: u64,
    /// Number of balls (1–12).
    #[arg(long, default_value_t = 4, conflicts_with = "link", value_parser = clap::value_parser!(u8).range(1..=12))]
    balls: u8,
    /// Ball colours, used in turn.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "red,orange,yellow,green",
        conflicts_with = "link"
    )]
    colors: Vec<BallColor>,
    /// The simulated room's light: dim and warm, normal, bright, or one of them by the seed.
    #[arg(long, value_enum, default_value = "normal", conflicts_with = "link")]
    lighting: LightingKind,
    /// Which green the simulated green balls are: the course's lime, or another workstation's
    /// dark green.
    #[arg(long, default_value = "lime", conflicts_with = "link",
          value_parser = one_of(&GreenShade::ALL, GreenShade::name))]
    green: GreenShade,
    /// What the simulated table is made of: the lab's bench, or another workstation's cork,
    /// light wood or white table (a mat of it lies under some of the balls).
    #[arg(long, default_value = "bench", conflicts_with = "link",
          value_parser = one_of(&Surface::ALL, Surface::name))]
    table: Surface,
    /// The simulated webcam's frame size (1920×1080 is its 1080p mode: the middle band of the
    /// same view at 2.4 times the pixels; `[vision]`'s pixel figures are read as the 800×600
    /// view's and mapped to it).
    #[arg(long, default_value = "800x600", conflicts_with = "link",
          value_parser = one_of(&FrameSize::ALL, FrameSize::name))]
    frame: FrameSize,
    /// Pace the simulation to the wall clock.
    #[arg(long, conflicts_with = "link")]
    realtime: bool,
    /// Sort with the real arm instead: its firmware (udp://ADDR, hid) or its servo bus
    /// (lx224:PATH), with the webcam and the calibration below.
    #[arg(long, requires_all = ["frames", "camera", "extrinsics"])]
    link: Option<LinkSpec>,
    /// The webcam (V4L2), e.g. /dev/video0.
    #[arg(long, value_name = "/dev/videoN", requires = "link", group = "frames")]
    camera_device: Option<PathBuf>,
    /// Or a network camera: a JPEG snapshot URL or an MJPEG stream, http://HOST:PORT/PATH.
    #[arg(long, value_name = "URL", requires = "link", group = "frames")]
    camera_url: Option<String>,
    /// The webcam's intrinsics (`hephaestus calibrate intrinsics`).
    #[arg(long, value_name = "camera.toml", requires = "link")]
    camera: Option<PathBuf>,
    /// The board's pose seen from the mounted webcam (`hephaestus calibrate extrinsics`).
    #[arg(long, value_name = "extrinsics.toml", requires = "link")]
    extrinsics: Option<PathBuf>,
    /// Write the sort's plots here: joint trajectories, tool path, the workspace from above,
    /// the camera's first view with its detections (and, simulated, a picture of the scene).
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// Record the sort for the rerun viewer (`rerun FILE.rrd`); needs the `rerun` feature.
    #[arg(long, value_name = "FILE.rrd")]
    record: Option<PathBuf>,
    /// Show the sort live in rerun's web viewer on localhost; needs the `rerun-serve` feature.
    #[arg(long)]
    serve: bool,
    #[command(flatten)]
    ros: crate::ros2::RosArgs,
}

#[derive(Args)]
pub struct SimEvalArgs {
    /// How many randomised scenes to sort.
    #[arg(long, default_value_t = 200)]
    scenes: usize,
    /// Seed of the first scene; scene k has seed + k.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads (default: the machine's cores).
    #[arg(long)]
    jobs: Option<usize>,
}

fn setup(config: &Config, realtime: bool) -> Result<SimSetup, Failure> {
    Ok(SimSetup {
        model: config.arm_model().map_err(Failure::bad_input)?,
        sorter: config.sorter.clone(),
        vision: config.vision.clone(),
        geometry: config.workspace,
        arm: Default::default(),
        realtime,
        // From the first move on, Ctrl-C or SIGTERM stops the simulated arm as the real one.
        stop: Some(hephaestus_bench::stop_on_signals()),
    })
}

/// The sort's outputs, checked before the arm moves.
fn check_sort_outputs(a: &SortArgs, config_path: Option<&Path>) -> Result<(), Failure> {
    let mut outputs: Vec<Output> = a.plots.iter().map(|p| Output::Dir(p)).collect();
    outputs.extend(a.record.iter().map(|p| Output::File(p)));
    outputs.extend(a.ros.mcap.iter().map(|p| Output::File(p)));
    let mut inputs: Vec<&Path> = config_path.into_iter().collect();
    inputs.extend(a.camera.as_deref());
    inputs.extend(a.extrinsics.as_deref());
    check_outputs(&inputs, &outputs)
}

/// The report printed, then the command fails: not every ball reached its bin.
fn not_all_sorted(report: Report, sorted: usize, total: usize, why: Option<&str>) -> Failure {
    Failure::Partial {
        report,
        status: 3,
        why: format!(
            "sorted {sorted} of {total} balls{}",
            why.map_or(String::new(), |w| format!(": {w}"))
        ),
    }
}

fn lighting(kind: LightingKind, seed: u64) -> Lighting {
    match kind {
        LightingKind::Dim => Lighting::dim(),
        LightingKind::Normal => Lighting::normal(),
        LightingKind::Bright => Lighting::bright(),
        LightingKind::Random => Lighting::seeded(seed ^ 0x11),
    }
}

/// `report` (its JSON, its text) with the files the sort wrote.
fn with_files(
    report: &(impl serde::Serialize + std::fmt::Display),
    plots: Vec<serde_json::Value>,
    recording: Option<serde_json::Value>,
) -> Result<Report, Failure> {
    let mut json = serde_json::to_value(report).map_err(Failure::bad_input)?;
    let mut human = report.to_string();
    for path in plots.iter().filter_map(|p| p["path"].as_str()) {
        human += &format!("wrote {path}\n");
    }
    json["plots"] = json!(plots);
    json["recording"] = json!(recording);
    Ok(Report::new(json, human))
}

/// A sort takes minutes on the real arm: say each ball's end as it happens, on stderr (so that
/// `--json` keeps stdout to its one document), in simulation the same as on the bench.
struct LiveProgress;

impl Observer for LiveProgress {
    fn observe(&mut self, event: SortEvent) {
        if let SortEvent::Transition(t) = event
            && t.decides_a_ball
        {
            note(&format!("[{:7.2} s] {}", t.t, t.why));
        }
    }
}

pub fn sort(config: &Config, config_path: Option<&Path>, a: &SortArgs) -> CommandResult {
    a.ros.check()?;
    check_sort_outputs(a, config_path)?;
    if let (Some(link), Some(frames), Some(camera), Some(extrinsics)) = (
        &a.link,
        CameraSource::either(a.camera_device.as_deref(), a.camera_url.as_deref()),
        &a.camera,
        &a.extrinsics,
    ) {
        return sort_real(config, a, link, &frames, camera, extrinsics);
    }
    if a.colors.is_empty() {
        return Err(Failure::BadInput("--colors must name a colour".into()));
    }
    for c in &a.colors {
        if config.sorter.bin(c).is_none() {
            return Err(Failure::BadInput(format!("no bin for `{c}` in [sorter] bins")));
        }
    }
    let spec = SceneSpec {
        seed: a.seed,
        colors: a.colors.clone(),
        balls: a.balls.into(),
        lighting: lighting(a.lighting, a.seed),
        touching: false,
        distractor: false,
        green: a.green,
        surroundings: Surroundings {
            table: a.table,
            ..Default::default()
        },
        bins: config.sorter.bins_on_table(),
    };
    let size = a.frame;
    let shared = renderer(size);
    // Live on ROS 2 or Foxglove, the simulated sort runs in real time, on the wall clock.
    let ros = a.ros.options();
    let setup = setup(config, a.realtime || ros.live())?;
    let model = setup.model.clone();
    let bins = spec.bins.clone();
    let mut recording = record::start(a.record.as_deref(), a.serve, config, &model, bins.clone())?;
    // The simulated run's clock: virtual time from a fixed epoch (the calibration comes late,
    // from the rendered photos the sort calibrates with).
    let epoch = (!ros.live()).then_some(hephaestus_ros2::recorder::SIMULATED_EPOCH_NS);
    let mut topics = crate::ros2::start(&ros, config, &model, None, epoch)?;
    connect_sort(&ros, &mut topics, setup.stop.clone())?;
    let mut plots = SortPlots::default();
    let r = simulate(
        &spec,
        &setup,
        shared.clone(),
        &mut (&mut plots, (&mut recording, (LiveProgress, &mut topics))),
    )
    .map_err(Failure::unmet)?;
    let mut files = Vec::new();
    plots.set_time(r.time.balls.clone());
    if let Some(dir) = &a.plots {
        // The scene as it was set out before the sort, from beside the table.
        let scene = hephaestus_scenario::overview(
            &World::with_model(&spec, shared, model.clone()).scene(),
            1024,
            700,
        );
        let vision = vision_for(&config.vision, size);
        files = write_sort_plots(&plots, config, &vision, &model, bins, Some(scene), dir)?;
    }
    let mcap = crate::ros2::finish(topics, Some((r.camera, r.pose)))?;
    let recorded = record::finish(recording, r.camera, r.pose, a.serve)?;
    let mut report = with_files(&r, files, recorded)?;
    report.json["mcap"] = json!(mcap);
    let report = crate::output::unless_stopped(report)?;
    // The main job succeeds only when every ball is in its bin, reachable or not.
    if r.sorted == r.total {
        Ok(report)
    } else {
        let why = r.balls.iter().find_map(|b| b.error.as_deref());
        Err(not_all_sorted(report, r.sorted, r.total, why))
    }
}

/// The sort live on ROS 2 and Foxglove when --ros2 and --foxglove ask: a stop from ROS is the
/// run's stop (as Ctrl-C); what the session says goes to stderr and `/hephaestus/state`.
fn connect_sort(
    ros: &RunOptions,
    topics: &mut RunTopics,
    stop: Option<Arc<AtomicBool>>,
) -> Result<(), Failure> {
    if ros.commands {
        return Err(Failure::BadInput(
            "--ros2-commands: a sort takes no commands but hephaestus/stop; the console follows trajectories"
                .into(),
        ));
    }
    let said = topics.live();
    let hooks = Hooks {
        stop: Some(stop.unwrap_or_else(hephaestus_bench::stop_on_signals)),
        trajectories: None,
        node: hephaestus_ros2::keys::NODE,
        say: Arc::new(move |line: String| {
            note(&line);
            said.state(json!({ "said": line }));
        }),
    };
    // A sort has no door of its own to take a token from: beyond loopback, serve the console.
    crate::ros2::connect(topics, ros, hooks, None)
}

/// The real arm: the bench's sort (the same driver as the simulation's), on the wall clock.
fn sort_real(
    config: &Config,
    a: &SortArgs,
    link: &LinkSpec,
    frames: &CameraSource,
    camera: &Path,
    extrinsics: &Path,
) -> CommandResult {
    let fail = |e| bench_failure(e, Some(link));
    hephaestus_bench::check_can_sort(config, link).map_err(fail)?;
    let calibration = Calibration::load(camera, extrinsics).map_err(fail)?;
    let (camera, pose) = (calibration.camera, calibration.pose);
    let bins = config.sorter.bins_on_table();
    let model = config.arm_model().map_err(Failure::bad_input)?;
    let mut recording = record::start(a.record.as_deref(), a.serve, config, &model, bins.clone())?;
    // A bench's run is logged at the wall clock.
    let ros = a.ros.options();
    let mut topics = crate::ros2::start(&ros, config, &model, Some((camera, pose)), None)?;
    let stop = hephaestus_bench::stop_on_signals();
    connect_sort(&ros, &mut topics, Some(stop.clone()))?;
    let wall = Instant::now();
    let mut plots = SortPlots::default();
    // From the first move on, Ctrl-C stops the arm where it is; the report so far still comes.
    let r = hephaestus_bench::sort(
        config,
        link,
        frames,
        calibration,
        Some(stop),
        &mut (&mut plots, (&mut recording, (LiveProgress, &mut topics))),
    )
    .map_err(fail)?;
    plots.set_time(r.time.balls.clone());
    let files = match &a.plots {
        Some(dir) => write_sort_plots(&plots, config, &config.vision, &model, bins, None, dir)?,
        None => Vec::new(),
    };
    let mcap = crate::ros2::finish(topics, None)?;
    let recorded = record::finish(recording, camera, pose, a.serve)?;
    let mut report = with_files(&r, files, recorded)?;
    report.json["wall_time_s"] = json!(wall.elapsed().as_secs_f64());
    report.json["mcap"] = json!(mcap);
    let report = crate::output::unless_stopped(report)?;
    if r.success() && r.sorted == r.total {
        Ok(report)
    } else {
        let why = r
            .stop_reason
            .clone()
            .or_else(|| r.balls.iter().find_map(|b| b.error.clone()));
        Err(not_all_sorted(report, r.sorted, r.total, why.as_deref()))
    }
}

pub fn sim_eval(config: &Config, a: &SimEvalArgs, json_out: bool) -> CommandResult {
    if a.scenes == 0 {
        return Err(Failure::BadInput("--scenes must be at least 1".into()));
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()))
        .clamp(1, 64);
    let setup = setup(config, false)?;
    let bar = indicatif::ProgressBar::new(a.scenes as u64);
    if json_out || a.scenes < 4 {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let r = evaluate(&setup, a.scenes, a.seed, jobs, &|| bar.inc(1));
    bar.finish_and_clear();
    let report = Report::of(&r)?;
    let failures = r.failures.len();
    let report = crate::output::unless_stopped(report)?;
    if failures == 0 {
        Ok(report)
    } else {
        Err(Failure::Partial {
            report,
            status: 3,
            why: format!("{failures} failure(s) in {} scenes", a.scenes),
        })
    }
}

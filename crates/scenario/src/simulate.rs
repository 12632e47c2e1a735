//! The sort in simulation, end to end through the same code that drives the real arm: the
//! emulated firmware behind the real packet protocol, the rendered camera, a calibration
//! estimated from rendered board photos (never the renderer's true camera), perception, the
//! state machine, and the world's verdict on where every ball ended up.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use hephaestus_arm::{Arm, ArmSettings};
use hephaestus_camera::Board;
use hephaestus_camera::{
    BoardPose, Camera, PhotoError, PhotoOptions, PoseError, WorkspaceGeometry, calibrate_photos, find_board,
    whole_board_pose,
};
use hephaestus_kinematics::{ArmModel, IkSolver, JointVector};
use hephaestus_sim::{
    Appearance, BallPlace, FrameSize, GreenShade, Lighting, Renderer, SceneSpec, Surface, World,
    held_board_pose, mounted_renderer,
};
use hephaestus_sorter::{
    BallReport, FrameSource, Observer, Perception, SortReport, SorterConfig, TimeReport, Transition, sort,
};
use hephaestus_vision::{BallColor, Detector, VisionConfig, VisionError};
use image::RgbImage;
use nalgebra::Vector3;
use serde::Serialize;

/// Why a simulated sort could not be run (the sort itself failing is in its report).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The rendered board photos did not calibrate the camera.
    #[error("calibrating the simulated camera: {0}")]
    Intrinsics(#[from] PhotoError),
    /// The board lying on the table was not found whole.
    #[error("the board on the table: {0}")]
    BoardOnTable(String),
    /// The board's pose on the table could not be solved.
    #[error("the board's pose could not be solved")]
    Pose,
    /// The vision configuration is invalid.
    #[error(transparent)]
    Vision(#[from] VisionError),
}

/// The simulator's camera as a frame source.
pub struct SimCamera {
    /// The simulated world the frames are rendered from.
    pub world: World,
}

impl FrameSource for SimCamera {
    type Error = std::convert::Infallible;

    fn frame(&mut self) -> Result<RgbImage, Self::Error> {
        Ok(self.world.frame())
    }

    /// The world as it is now: the simulated camera always has one.
    fn ready_frame(&mut self) -> Option<(RgbImage, std::time::Duration)> {
        Some((self.world.frame(), std::time::Duration::ZERO))
    }

    fn truth(&self) -> Vec<(BallColor, Vector3<f64>)> {
        self.world
            .balls
            .iter()
            .map(|b| (b.color.clone(), b.center))
            .collect()
    }
}

/// Calibrate the simulated camera as a user would: photos of a board held in front of it
/// (intrinsics), then the board on the table from the mount (extrinsics).
pub fn calibrate_sim(
    renderer: &Renderer,
    world: &mut World,
    geometry: &WorkspaceGeometry,
) -> Result<(Camera, BoardPose), ScenarioError> {
    let board = Board {
        cols: 9,
        rows: 6,
        square_mm: geometry.square_mm,
    };
    let options = PhotoOptions::new(geometry.square_mm);
    let mut photos = Vec::new();
    for k in 0..14 {
        let pose = held_board_pose(&board, k as f64 * 0.83);
        let img = renderer.render_board(&board, &pose, 30, 215, 120);
        photos.push(find_board(format!("view {k}"), &img, &options));
    }
    let cal = calibrate_photos(&photos, &options)?.calibration;
    // The board's pose from the empty workspace, before the balls go down: with balls on it a
    // hidden edge row would shift the detected grid's origin by a square.
    let gray = image::DynamicImage::ImageRgb8(world.empty_frame()).to_luma8();
    let (pose, _) = whole_board_pose(&cal.camera, &gray, &board, &options.corners).map_err(|e| match e {
        PoseError::Unsolved => ScenarioError::Pose,
        e => ScenarioError::BoardOnTable(e.to_string()),
    })?;
    Ok((cal.camera, pose))
}

/// The `[vision]` section as it reads for the simulated camera's frames of `size`: its region
/// of interest is in the 800×600 view's pixels, the simulated camera's own, and maps to the
/// other size's as the lens does (ball radii and noise area scale with the frame's width in the
/// detector itself).
pub fn vision_for(vision: &VisionConfig, size: FrameSize) -> VisionConfig {
    let mut v = vision.clone();
    let f = &mut v.filter;
    for p in &mut f.roi {
        *p = size.from_svga(*p);
    }
    v
}

/// What a simulated sort came to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimReport {
    /// The scene's seed.
    pub seed: u64,
    /// What the last look saw ball-shaped but could not name (over-exposed, two colours).
    pub unsure: Vec<String>,
    /// Every ball's fate.
    pub balls: Vec<BallReport>,
    /// Balls in their own bins.
    pub sorted: usize,
    /// Balls placed.
    pub total: usize,
    /// Arm time of the sort (s).
    pub sim_time_s: f64,
    /// Arm time per ball sorted (s; 0 when none was).
    pub arm_time_per_ball_s: f64,
    /// The least arm time per ball sorted the same decisions could take under the joint limits
    /// (s; 0 when none was).
    pub bound_s_per_ball: f64,
    /// Where the arm time went, and the least the same decisions could take, by part.
    pub time: TimeReport,
    /// Wall time of the whole run, calibration included (s).
    pub wall_time_s: f64,
    /// The worst distance between the planned and the measured tool over every tick of every
    /// move (mm): how closely the emulated servos followed.
    pub worst_tracking_mm: f64,
    /// The worst distance between the tool point and the centre of a ball the jaws took (mm;
    /// 0 when none was taken).
    pub worst_grasp_mm: f64,
    /// The state machine's last state.
    pub final_state: String,
    /// Every transition of the state machine.
    #[serde(skip)]
    pub transitions: Vec<Transition>,
    /// Largest error of the estimated calibration against the truth, over the board (mm).
    pub calibration_error_mm: f64,
    /// The estimated calibration the sort used.
    #[serde(skip)]
    pub camera: Camera,
    /// The estimated board pose the sort used.
    #[serde(skip)]
    pub pose: BoardPose,
}

/// The sort as it went: each ball's deciding moment, each ball's fate, the count and the time.
impl std::fmt::Display for SimReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for b in &self.balls {
            writeln!(f, "{b}")?;
        }
        for u in &self.unsure {
            writeln!(f, "left on the board: {u}")?;
        }
        writeln!(
            f,
            "sorted {}/{} in {:.1} s of arm time ({:.2} s wall)",
            self.sorted, self.total, self.sim_time_s, self.wall_time_s
        )
    }
}

impl SimReport {
    /// Every reachable ball in its own bin.
    pub fn success(&self) -> bool {
        self.balls.iter().all(|b| b.sorted || !b.reachable)
    }
}

/// Everything a simulated sort needs besides the scene.
#[derive(Debug, Clone)]
pub struct SimSetup {
    /// The arm, as the configuration describes it: the emulated one is built to match.
    pub model: ArmModel,
    /// The `[sorter]` section.
    pub sorter: SorterConfig,
    /// The `[vision]` section.
    pub vision: VisionConfig,
    /// The `[camera]` section.
    pub geometry: WorkspaceGeometry,
    /// How the arm follows its moves.
    pub arm: ArmSettings,
    /// Pace the virtual clock to the wall clock.
    pub realtime: bool,
    /// Once set (by a signal handler, say), the arm stops where it is and the sort ends with
    /// what it did; an evaluation starts no further scene.
    pub stop: Option<Arc<AtomicBool>>,
}

impl Default for SimSetup {
    /// The real arm with the built-in configuration, in virtual time.
    fn default() -> Self {
        SimSetup {
            model: ArmModel::hephaestus(),
            sorter: SorterConfig::default(),
            vision: VisionConfig::default(),
            geometry: WorkspaceGeometry::default(),
            arm: ArmSettings::default(),
            realtime: false,
            stop: None,
        }
    }
}

/// How far the estimated calibration puts board points from where they are.
fn calibration_error(
    renderer: &Renderer,
    cam: &Camera,
    pose: &BoardPose,
    geometry: &WorkspaceGeometry,
) -> f64 {
    let mut worst: f64 = 0.0;
    for x in (0..=200).step_by(25) {
        for y in (0..=125).step_by(25) {
            let b = Vector3::new(x as f64, y as f64, 0.0);
            let robot = geometry.board_to_robot.apply(&b);
            if let Some(px) = renderer.project(&robot)
                && let Some(est) = hephaestus_camera::pixel_to_board(cam, pose, &px)
            {
                worst = worst.max((est - b.xy()).norm());
            }
        }
    }
    worst
}

/// Run one simulated sort of `spec`, telling `observer` what happens.
pub fn simulate(
    spec: &SceneSpec,
    setup: &SimSetup,
    renderer: Arc<Renderer>,
    observer: &mut dyn Observer,
) -> Result<SimReport, ScenarioError> {
    let world = World::with_model(spec, renderer.clone(), setup.model.clone());
    simulate_world(world, spec.seed, setup, renderer, observer)
}

/// Run one simulated sort of a prepared `world` (tests place balls and faults by hand).
pub fn simulate_world(
    mut world: World,
    seed: u64,
    setup: &SimSetup,
    renderer: Arc<Renderer>,
    observer: &mut dyn Observer,
) -> Result<SimReport, ScenarioError> {
    let wall = Instant::now();
    world.clock.set_realtime(setup.realtime);
    let (camera, pose) = calibrate_sim(&renderer, &mut world, &setup.geometry)?;
    let calibration_error_mm = calibration_error(&renderer, &camera, &pose, &setup.geometry);
    let size = FrameSize::of(renderer.camera.image_size).unwrap_or_default();
    let perception = Perception {
        detector: Detector::new(vision_for(&setup.vision, size))?,
        camera,
        pose,
        geometry: setup.geometry,
    };
    let starts: Vec<(BallColor, Vector3<f64>)> =
        world.balls.iter().map(|b| (b.color.clone(), b.center)).collect();
    let reachable: Vec<bool> = starts
        .iter()
        .map(|(_, p)| {
            [0.0, setup.sorter.approach_mm].iter().all(|dz| {
                world
                    .model
                    .solve_ik(
                        &(p + Vector3::new(0.0, 0.0, *dz)),
                        &JointVector::zeros(),
                        &IkSolver::Analytic,
                    )
                    .is_ok()
            })
        })
        .collect();
    let mut arm = Arm::new(world.model.clone(), world.link(), world.clock.clone(), setup.arm);
    if let Some(flag) = &setup.stop {
        arm.stop_on(flag.clone());
    }
    let mut frames = SimCamera { world };
    let mut tracking = Tracking {
        model: setup.model.clone(),
        worst_mm: 0.0,
    };
    let mut report = sort(
        &mut arm,
        &mut frames,
        &perception,
        &setup.sorter,
        &mut (&mut tracking, observer),
    );
    let world = &mut frames.world;
    world.sync();
    // The world's word, not the sorter's: where each ball really is.
    let balls: Vec<BallReport> = starts
        .iter()
        .zip(&world.places)
        .zip(reachable)
        .map(|(((color, start), place), reachable)| ball_report(&report, color, start, place, reachable))
        .collect();
    report.set_balls(balls);
    Ok(SimReport {
        seed,
        total: report.total,
        sorted: report.sorted,
        sim_time_s: report.arm_time_s,
        arm_time_per_ball_s: report.arm_time_per_ball_s,
        bound_s_per_ball: report.bound_s_per_ball,
        time: report.time,
        wall_time_s: wall.elapsed().as_secs_f64(),
        worst_tracking_mm: tracking.worst_mm,
        worst_grasp_mm: world.grasp_offsets_mm.iter().copied().fold(0.0, f64::max),
        final_state: report.final_state.to_owned(),
        unsure: report.unsure,
        balls: report.balls,
        transitions: report.transitions,
        calibration_error_mm,
        camera: perception.camera,
        pose: perception.pose,
    })
}

/// Watches the moves for the worst distance between the planned and the measured tool (mm).
struct Tracking {
    model: ArmModel,
    worst_mm: f64,
}

impl Observer for Tracking {
    fn observe(&mut self, event: hephaestus_sorter::SortEvent) {
        let hephaestus_sorter::SortEvent::Moved { report, .. } = event else {
            return;
        };
        for s in &report.samples {
            if let Some(m) = s.measured {
                let planned = self.model.forward(&s.planned.q.into());
                self.worst_mm = self.worst_mm.max((self.model.forward(&m) - planned).norm());
            }
        }
    }
}

/// What became of the ball that started at `start`: where it is now (`place`, the world knows)
/// and the sorter's report of it — the target first seen nearest its start.
fn ball_report(
    report: &SortReport,
    color: &BallColor,
    start: &Vector3<f64>,
    place: &BallPlace,
    reachable: bool,
) -> BallReport {
    let bin = match place {
        BallPlace::InBin(b) => Some(b.clone()),
        _ => None,
    };
    let mine = report.ball_from([start.x, start.y], 15.0);
    let sorted = bin.as_deref() == Some(color.as_str());
    let error = match (mine, sorted) {
        (_, true) => None,
        (Some(BallReport { error: Some(why), .. }), _) => Some(why.clone()),
        (_, false) if !reachable => Some("out of reach".into()),
        _ => Some(match &report.stop_reason {
            Some(reason) => format!("sort stopped: {reason}"),
            None => "never sorted".into(),
        }),
    };
    BallReport {
        color: color.clone(),
        start_mm: [start.x, start.y],
        bin,
        sorted,
        reachable,
        attempts: mine.map_or(0, |b| b.attempts),
        error,
        t_s: mine.and_then(|b| b.t_s),
    }
}

/// What a real webcam frame, or another bench of the course, adds that an evaluation scene may
/// show: one effect per scene (or the light's all at once), so that `sim-eval` can say which one
/// a regression comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Effect {
    /// Diffuse light, raw frames.
    Plain,
    /// A darker limb (less ambient light).
    DarkLimb,
    /// The lamp's specular spot on every ball.
    Highlight,
    /// Balls' cast shadows on the board.
    Shadow,
    /// A matte, grainy surface.
    Texture,
    /// A soft (defocused) frame.
    Blur,
    /// MJPEG compression at quality 60.
    Jpeg,
    /// Auto-exposure overshooting under white light: twice the light, whites and balls clip.
    OverExposed,
    /// Under-exposure: a third of the light.
    UnderExposed,
    /// The camera's white balance drifted: a strong cast the board must correct.
    WhiteBalanceDrift,
    /// A dim room lit by a warm bulb: a third of the light, its blue half the red (yellow reads
    /// orange unless the cast is taken out).
    DimWarmLight,
    /// A cork table, and a cork mat under about half the balls: a background in orange's hue.
    CorkTable,
    /// A light wood table and mat: a background in yellow's hue, with grain.
    WoodTable,
    /// A white table and mat: brighter than the paper (the light dimmed until it no longer clips
    /// in every channel), shadows the only contrast below a ball.
    WhiteTable,
    /// Three lit red LEDs among the balls: small, round, red, clipped, with bloom.
    Leds,
    /// A screwdriver with a red handle lying among the balls.
    Tool,
    /// Holes drilled through the plate, cork showing through: small dark orange discs.
    Holes,
    /// Round things of no target colour: a purple cap and a pink foam ball.
    NonTargets,
    /// A black cable draped across a ball: the camera sees two pieces of it.
    Cable,
    /// Everything the light and the lens bring at once ([`Appearance::real`]).
    AllAtOnce,
}

impl Effect {
    /// Every effect, in the order reports list them.
    pub const ALL: [Effect; 20] = [
        Effect::Plain,
        Effect::DarkLimb,
        Effect::Highlight,
        Effect::Shadow,
        Effect::Texture,
        Effect::Blur,
        Effect::Jpeg,
        Effect::OverExposed,
        Effect::UnderExposed,
        Effect::WhiteBalanceDrift,
        Effect::DimWarmLight,
        Effect::CorkTable,
        Effect::WoodTable,
        Effect::WhiteTable,
        Effect::Leds,
        Effect::Tool,
        Effect::Holes,
        Effect::NonTargets,
        Effect::Cable,
        Effect::AllAtOnce,
    ];

    /// `spec` with this effect on.
    pub fn apply(self, spec: &mut SceneSpec) {
        let lighting = &mut spec.lighting;
        let look = &mut lighting.appearance;
        let around = &mut spec.surroundings;
        match self {
            Effect::Plain => {}
            Effect::DarkLimb => look.ambient = Appearance::real().ambient,
            Effect::Highlight => look.specular = Appearance::real().specular,
            Effect::Shadow => look.shadow = Appearance::real().shadow,
            Effect::Texture => look.texture = Appearance::real().texture,
            Effect::Blur => look.blur = 2,
            Effect::Jpeg => look.jpeg_quality = Some(60),
            Effect::OverExposed => (lighting.intensity, lighting.tint) = (2.0, [1.0; 3]),
            Effect::UnderExposed => lighting.intensity = 0.33,
            Effect::WhiteBalanceDrift => lighting.tint = [0.78, 1.0, 1.3],
            Effect::DimWarmLight => (lighting.intensity, lighting.tint) = (0.35, [1.25, 1.0, 0.62]),
            Effect::CorkTable => around.table = Surface::Cork,
            Effect::WoodTable => around.table = Surface::Wood,
            Effect::WhiteTable => {
                around.table = Surface::White;
                // Brighter than the paper: dimmed as random light is for the paper (clipping in
                // every channel is over-exposure's effect, not the table's).
                lighting.unclip(Surface::White.brightest());
            }
            Effect::Leds => around.leds = 3,
            Effect::Tool => around.tool = true,
            Effect::Holes => around.holes = 4,
            Effect::NonTargets => spec.distractor = true,
            Effect::Cable => around.cable = true,
            Effect::AllAtOnce => lighting.appearance = Appearance::real(),
        }
    }
}

/// A randomised scene of the evaluation (`sim-eval`): light from dim and warm to bright and
/// cold, noise, one to six balls, touching pairs and a distractor now and then, and one of the
/// [`Effect`]s (see [`evaluation_effect`]), lime or dark green balls (see
/// [`evaluation_green`]), on a table with the bins of `sorter`.
pub fn evaluation_scene(seed: u64, sorter: &SorterConfig) -> SceneSpec {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::SmallRng::seed_from_u64(seed);
    let mut spec = SceneSpec {
        seed,
        colors: ["red", "orange", "yellow", "green"]
            .map(hephaestus_vision::BallColor::from)
            .to_vec(),
        balls: rng.random_range(1..=6),
        lighting: Lighting::random(&mut rng),
        touching: rng.random::<f64>() < 0.3,
        distractor: rng.random::<f64>() < 0.3,
        green: evaluation_green(seed),
        surroundings: Default::default(),
        bins: sorter.bins_on_table(),
    };
    evaluation_effect(seed).apply(&mut spec);
    spec
}

/// The green scene `seed` of the evaluation's green balls are: the course's lime and another
/// workstation's dark green by turns of [`Effect::ALL`]'s length, so every effect meets both.
pub fn evaluation_green(seed: u64) -> GreenShade {
    GreenShade::ALL[((seed / Effect::ALL.len() as u64) % 2) as usize]
}

/// The effect scene `seed` of the evaluation shows: each in turn, so 200 scenes give each about
/// 10.
pub fn evaluation_effect(seed: u64) -> Effect {
    Effect::ALL[(seed % Effect::ALL.len() as u64) as usize]
}

/// The frame size of scene `seed` of the evaluation: 1920×1080 for one block of
/// [`Effect::ALL`]'s length in four, so every effect meets both sizes with both greens (about a
/// quarter of the scenes: 50 of `sim-eval`'s 200 with seed 1).
pub fn evaluation_frame(seed: u64) -> FrameSize {
    let block = seed / Effect::ALL.len() as u64;
    if block % 4 == 3 {
        FrameSize::FullHd
    } else {
        FrameSize::Svga
    }
}

/// The mounted camera's renderer for frames of `size` (its rays take a while to compute; share
/// one).
pub fn renderer(size: FrameSize) -> Arc<Renderer> {
    mounted_renderer(size)
}

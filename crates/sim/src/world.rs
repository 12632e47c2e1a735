//! The simulated world: the emulated arm (on virtual time, or the wall clock when another
//! process drives it), balls on the board, bins, gripper contact (a closing gripper captures a ball within reach of its jaws, a held ball moves with
//! the tool, an opened gripper drops it where it is: into a bin when over one), and the
//! camera. Nothing teleports: every ball moves only with the gripper or under gravity.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use hephaestus_kinematics::{ArmModel, IkSolver, JointVector};
use hephaestus_link::{PacketLink, RetryPolicy, SharedClock, VirtualClock};
use image::RgbImage;
use nalgebra::Vector3;
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

use crate::faults::FaultPlan;
use crate::firmware::{FirmwareTransport, VirtualFirmware};
use crate::hand::Hand;
use crate::props::{Surroundings, place_props};
use hephaestus_camera::{Board, BoardToRobot, pose_from};
use hephaestus_vision::BallColor;

use hephaestus_render::{
    Capsule, FrameSize, Lighting, Prop, Renderer, Scene, SimBall, Surface, mounted_camera,
};
use hephaestus_workspace::Bin;

/// Albedo of each ball colour under neutral light (the green the course's lime).
pub fn ball_rgb(color: &str) -> [u8; 3] {
    // A colour the course's kit does not have: a purple cap, say.
    const OTHER: [u8; 3] = [120, 40, 140];
    BallColor::from(color)
        .known()
        .and_then(|k| k.surface_rgb)
        .unwrap_or(OTHER)
}

/// Which green the green balls are: workstations differ.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum GreenShade {
    /// The course's lime green (hue 60–70° in the real frames before white balance).
    #[default]
    Lime,
    /// Another workstation's dark green (hue about 140°).
    Dark,
}

impl GreenShade {
    /// Both, in order.
    pub const ALL: [GreenShade; 2] = [GreenShade::Lime, GreenShade::Dark];

    /// Its name (`lime`, `dark`).
    pub fn name(self) -> &'static str {
        match self {
            GreenShade::Lime => "lime",
            GreenShade::Dark => "dark",
        }
    }

    /// The albedo a ball of `color` is painted with when the greens are this shade.
    pub fn ball_rgb(self, color: &str) -> [u8; 3] {
        match (self, color) {
            // Hue 142°, S 0.73, V 0.43: a dark green at the measured hue.
            (GreenShade::Dark, "green") => [30, 110, 60],
            _ => ball_rgb(color),
        }
    }
}

/// Where a ball is at the end.
#[derive(Debug, Clone, PartialEq)]
pub enum BallPlace {
    /// Where it was put.
    OnTable,
    /// In the gripper.
    Held,
    /// In the bin of this colour.
    InBin(BallColor),
}

/// The simulated workstation: the emulated arm, the balls, the bins, the light.
pub struct World {
    /// The arm.
    pub model: ArmModel,
    /// The emulated firmware the arm's link talks to.
    pub firmware: Arc<Mutex<VirtualFirmware>>,
    /// The virtual clock everything runs on.
    pub clock: Arc<VirtualClock>,
    /// The balls.
    pub balls: Vec<SimBall>,
    /// Where each ball is (parallel to `balls`).
    pub places: Vec<BallPlace>,
    /// The bins.
    pub bins: Vec<Bin>,
    /// Round objects that are not balls.
    pub clutter: Vec<SimBall>,
    /// What the table is made of.
    pub table: Surface,
    /// Other things on the table that are no balls (mats, holes, LEDs, a tool).
    pub props: Vec<Prop>,
    /// The light.
    pub lighting: Lighting,
    /// A closing gripper takes a ball whose centre is this close to the tool point (mm).
    pub capture_tolerance: f64,
    /// Make this many grasps miss (the jaws close beside the ball), to test recovery.
    pub missed_grasps: u32,
    /// How far the tool point was from the centre of each ball the jaws took (mm), in order.
    pub grasp_offsets_mm: Vec<f64>,
    /// A ball that will roll while the arm carries another, if one will.
    pub roll: Option<Roll>,
    /// Where the checkerboard is: on the table, or held up in front of the camera.
    pub board: BoardPlace,
    /// Where the board lies on the table, in the robot's frame: the configuration's default
    /// unless the bench was set up otherwise (what `calibrate arm-by-camera` finds).
    pub board_to_robot: BoardToRobot,
    /// How far each servo's zero is off (actuator angles, rad), as after a bad re-homing: the
    /// firmware reads `a` where a true zero would read `a − zero_error`.
    pub zero_error: JointVector,
    /// A person's hand in view, if one is.
    pub hand: Option<Hand>,
    /// The time the firmware runs on: `clock`, unless the world is driven on the wall clock.
    time: SharedClock,
    renderer: Arc<Renderer>,
    held: Option<usize>,
    /// When [`World::roll`]'s ball rolls (arm time), once the first grasp has said.
    rolls_at: Option<Duration>,
    events_seen: usize,
    frames: u64,
}

/// A ball on the table rolling once, a while after the jaws first took a ball (it rolls
/// between two frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Roll {
    /// Which ball (index into the world's balls).
    pub ball: usize,
    /// How far it rolls (mm).
    pub by_mm: Vector3<f64>,
    /// How long after the first grasp (s).
    pub after_s: f64,
}

/// Where the calibration board is.
#[derive(Debug, Clone, PartialEq)]
pub enum BoardPlace {
    /// Lying on the table, under the balls: the workspace.
    Table,
    /// Held up in front of the camera at this pose (board → camera), for intrinsics photos.
    Held(nalgebra::IsometryMatrix3<f64>),
}

/// What a random scene holds.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneSpec {
    /// Seed of placement, light and noise.
    pub seed: u64,
    /// Ball colours, used in turn.
    pub colors: Vec<BallColor>,
    /// How many balls.
    pub balls: usize,
    /// The light.
    pub lighting: Lighting,
    /// Place some balls touching each other.
    pub touching: bool,
    /// Add a coloured object that is not a ball.
    pub distractor: bool,
    /// Which green the green balls are.
    pub green: GreenShade,
    /// The table and what else lies on it.
    pub surroundings: Surroundings,
    /// The bins on the table (the `[sorter]` section's, as `SorterConfig::bins_on_table` stands
    /// them; `hephaestus_workspace::course_bins` for the built-in layout).
    pub bins: Vec<Bin>,
}

impl World {
    /// A world with the real arm at its homing pose and balls placed by `spec`.
    pub fn new(spec: &SceneSpec, renderer: Arc<Renderer>) -> World {
        Self::with_model(spec, renderer, ArmModel::hephaestus())
    }

    /// A world with the arm `model` (a user's `[arm]`) at its homing pose and balls placed by
    /// `spec` within its reach.
    pub fn with_model(spec: &SceneSpec, renderer: Arc<Renderer>, model: ArmModel) -> World {
        let clock = Arc::new(VirtualClock::new());
        let start = model.to_actuator(&model.homing_pose());
        let firmware = Arc::new(Mutex::new(VirtualFirmware::new(
            model.limits(),
            start,
            Duration::ZERO,
            FaultPlan::new(&[], spec.seed),
        )));
        let mut rng = SmallRng::seed_from_u64(spec.seed);
        let bins = spec.bins.clone();
        let balls = place_balls(&model, &bins, &[], spec, &mut rng);
        let clutter = if spec.distractor {
            // A purple cap, as round as a ball but of no class, drawn as it always was (the
            // evaluation's scenes stay the ones their seeds have named), and then another kit's
            // pink foam ball (hue ≈ 342°, beside red), which is no target, clear of the balls,
            // the cap and the bins.
            let cap = SimBall {
                color: "purple".into(),
                rgb: [110, 40, 150],
                center: Vector3::new(
                    rng.random_range(80.0..180.0),
                    rng.random_range(-100.0..100.0),
                    9.0,
                ),
                radius: 9.0,
            };
            let radius = 11.0;
            let foam = (0..100)
                .map(|_| {
                    Vector3::new(
                        rng.random_range(80.0..180.0),
                        rng.random_range(-100.0..100.0),
                        radius,
                    )
                })
                .find(|p| {
                    balls
                        .iter()
                        .chain([&cap])
                        .all(|b| (b.center - p).xy().norm() >= b.radius + radius + 4.0)
                        && bins.iter().all(|b| b.distance_xy(p.x, p.y) >= radius + 4.0)
                });
            let mut clutter = vec![cap];
            clutter.extend(foam.map(|center| SimBall {
                color: "pink".into(),
                rgb: [170, 40, 80],
                center,
                radius,
            }));
            clutter
        } else {
            Vec::new()
        };
        let props = place_props(&spec.surroundings, &balls, &clutter, &bins, &mut rng);
        let places = vec![BallPlace::OnTable; balls.len()];
        let time: SharedClock = clock.clone();
        World {
            model,
            firmware,
            clock,
            balls,
            places,
            bins,
            clutter,
            table: spec.surroundings.table,
            props,
            lighting: spec.lighting,
            capture_tolerance: 10.0,
            missed_grasps: 0,
            grasp_offsets_mm: Vec::new(),
            roll: None,
            board: BoardPlace::Table,
            board_to_robot: BoardToRobot::default(),
            zero_error: JointVector::zeros(),
            hand: None,
            time,
            renderer,
            held: None,
            rolls_at: None,
            events_seen: 0,
            frames: 0,
        }
    }

    /// Run the firmware on `clock` from now on (the wall clock, when the arm is driven over UDP
    /// by another process) instead of the world's virtual clock.
    pub fn run_on(&mut self, clock: SharedClock) {
        self.time = clock;
    }

    /// Put `spec.balls` more balls on the table, clear of those there and of the bins.
    pub fn add_balls(&mut self, spec: &SceneSpec) {
        let mut rng = SmallRng::seed_from_u64(spec.seed);
        let on_table: Vec<SimBall> = self
            .balls
            .iter()
            .zip(&self.places)
            .filter(|(_, p)| **p == BallPlace::OnTable)
            .map(|(b, _)| b.clone())
            .collect();
        let new = place_balls(&self.model, &self.bins, &on_table, spec, &mut rng);
        self.places.extend(new.iter().map(|_| BallPlace::OnTable));
        self.balls.extend(new);
    }

    /// The arm's link to this world's firmware (the real protocol, in-process).
    pub fn link(&self) -> PacketLink<FirmwareTransport> {
        PacketLink::new(
            FirmwareTransport::new(self.firmware.clone(), self.clock.clone()),
            self.model.actuator_limits(),
            RetryPolicy::default(),
        )
    }

    /// The joints as they truly are when the firmware reads `actuator` (its zero error taken
    /// off).
    pub fn true_joints(&self, actuator: &JointVector) -> JointVector {
        self.model.from_actuator(&(actuator - self.zero_error))
    }

    fn tool_at(&self, actuator: &JointVector) -> Vector3<f64> {
        self.model.forward(&self.true_joints(actuator))
    }

    /// A person puts a ball of `color` into the open gripper (its centre at the tool point),
    /// where the jaws hold it once they close; `false` (nothing changes) when the gripper is
    /// closed or already holds a ball.
    pub fn put_in_gripper(&mut self, color: &BallColor, green: GreenShade) -> bool {
        self.sync();
        let (opening, q) = match self.firmware.lock() {
            Ok(fw) => (fw.gripper(), fw.true_position()),
            Err(_) => return false,
        };
        if self.held.is_some() || opening < 90 {
            return false;
        }
        self.balls.push(SimBall {
            rgb: green.ball_rgb(color.as_str()),
            color: color.clone(),
            center: self.tool_at(&q),
            radius: 12.0,
        });
        self.places.push(BallPlace::Held);
        self.held = Some(self.balls.len() - 1);
        true
    }

    /// A person takes the ball out of the gripper (it leaves the world); whether there was one.
    pub fn take_from_gripper(&mut self) -> bool {
        self.sync();
        let Some(i) = self.held.take() else { return false };
        self.balls.remove(i);
        self.places.remove(i);
        true
    }

    /// Bring the world up to the firmware's present: grasps and releases in the order they
    /// happened, and the held ball with the tool.
    pub fn sync(&mut self) {
        let (events, now_q) = {
            let Ok(mut fw) = self.firmware.lock() else { return };
            fw.advance_to(self.time.now());
            (fw.gripper_events[self.events_seen..].to_vec(), fw.true_position())
        };
        self.events_seen += events.len();
        let mut open = true;
        for (at, opening, q) in events {
            let tool = self.tool_at(&q);
            let closing = opening < 90;
            if closing && open && self.held.is_none() && self.missed_grasps > 0 {
                self.missed_grasps -= 1;
            } else if closing && open && self.held.is_none() {
                let nearest = (0..self.balls.len())
                    .filter(|&i| self.places[i] == BallPlace::OnTable)
                    .min_by(|&a, &b| {
                        (self.balls[a].center - tool)
                            .norm()
                            .total_cmp(&(self.balls[b].center - tool).norm())
                    });
                if let Some(i) = nearest {
                    let d = (self.balls[i].center - tool).norm();
                    if d <= self.capture_tolerance {
                        self.grasp_offsets_mm.push(d);
                        if let Some(roll) = &self.roll {
                            let after = Duration::try_from_secs_f64(roll.after_s).unwrap_or_default();
                            self.rolls_at.get_or_insert(at + after);
                        }
                        self.held = Some(i);
                        self.places[i] = BallPlace::Held;
                    } else if d <= 2.5 * self.capture_tolerance {
                        // A near miss: the jaws push the ball aside, unless another ball is in the way.
                        let away = (self.balls[i].center - tool).xy().normalize() * 6.0;
                        let moved = self.balls[i].center + Vector3::new(away.x, away.y, 0.0);
                        let r = self.balls[i].radius;
                        let free = (0..self.balls.len())
                            .filter(|&j| j != i && self.places[j] == BallPlace::OnTable)
                            .all(|j| (self.balls[j].center - moved).norm() >= r + self.balls[j].radius);
                        if free {
                            self.balls[i].center = moved;
                        }
                    }
                }
            } else if !closing && let Some(i) = self.held.take() {
                self.drop_ball(i, tool);
            }
            open = !closing;
        }
        if let Some(i) = self.held {
            self.balls[i].center = self.tool_at(&now_q);
        }
        if let (Some(roll), Some(at)) = (self.roll, self.rolls_at)
            && self.time.now() >= at
            && self.places.get(roll.ball) == Some(&BallPlace::OnTable)
        {
            self.balls[roll.ball].center += Vector3::new(roll.by_mm.x, roll.by_mm.y, 0.0);
            self.roll = None;
        }
    }

    /// Let go of ball `i` at `p`: it falls straight down, into a bin when over one.
    fn drop_ball(&mut self, i: usize, p: Vector3<f64>) {
        let r = self.balls[i].radius;
        let bin = self.bins.iter().find(|b| b.contains_xy(p.x, p.y));
        match bin {
            Some(b) => {
                self.balls[i].center = Vector3::new(p.x, p.y, r);
                self.places[i] = BallPlace::InBin(b.color.clone());
            }
            None => {
                self.balls[i].center = Vector3::new(p.x, p.y, r);
                self.places[i] = BallPlace::OnTable;
            }
        }
    }

    /// The arm's links as capsules at its present pose.
    fn links(&self) -> Vec<Capsule> {
        let q = self
            .firmware
            .lock()
            .map(|fw| fw.true_position())
            .unwrap_or_default();
        let dark = [38, 40, 48];
        self.model
            .link_shapes(&self.true_joints(&q))
            .iter()
            .map(|s| Capsule {
                a: s.a,
                b: s.b,
                radius: s.radius,
                rgb: dark,
            })
            .collect()
    }

    /// Balls in the bins do not show: the bins' walls hide them.
    pub fn scene(&self) -> Scene {
        Scene {
            board: Board::printed(),
            board_to_robot: self.board_to_robot,
            balls: self
                .balls
                .iter()
                .zip(&self.places)
                .filter(|(_, p)| !matches!(p, BallPlace::InBin(_)))
                .map(|(b, _)| b.clone())
                .collect(),
            bins: self.bins.clone(),
            links: self
                .links()
                .into_iter()
                .chain(self.hand.iter().map(|h| h.arm))
                .collect(),
            clutter: self
                .clutter
                .iter()
                .chain(self.hand.iter().filter_map(|h| h.ball.as_ref()))
                .cloned()
                .collect(),
            table: self.table,
            props: self.props.clone(),
            lighting: self.lighting,
        }
    }

    /// A frame of the workspace as it was before the balls were put down (the extrinsics photo
    /// of a calibration session).
    pub fn empty_frame(&mut self) -> RgbImage {
        self.sync();
        let mut scene = self.scene();
        scene.balls.clear();
        scene.clutter.clear();
        scene.props.clear();
        self.frames += 1;
        self.renderer.render(&scene, self.frames)
    }

    /// A camera frame of the world now (the held-up board fills the view while it is held).
    pub fn frame(&mut self) -> RgbImage {
        self.sync();
        self.frames += 1;
        match &self.board {
            BoardPlace::Table => self.renderer.render(&self.scene(), self.frames),
            BoardPlace::Held(pose) => {
                let photo = self.renderer.render_board(&Board::printed(), pose, 30, 215, 120);
                image::DynamicImage::ImageLuma8(photo).to_rgb8()
            }
        }
    }

    /// The camera's renderer.
    pub fn renderer(&self) -> &Arc<Renderer> {
        &self.renderer
    }
}

/// The renderer of the camera as mounted, giving frames of `size` (shared: its per-pixel rays
/// are costly to compute).
pub fn mounted_renderer(size: FrameSize) -> Arc<Renderer> {
    let (camera, pose) = mounted_camera(size);
    Arc::new(Renderer::new(camera, pose))
}

/// Where a person holds `board` up in front of the mounted camera for intrinsics photo `a`
/// (any real number; nearby values give nearby poses): its centre 280–380 mm from the lens
/// and up to 45 mm off the axis, tilted up to about 30° (board → camera; the centre is the
/// middle of its inner corners).
pub fn held_board_pose(board: &Board, a: f64) -> nalgebra::IsometryMatrix3<f64> {
    let r = Vector3::new(0.4 * a.sin(), 0.4 * (1.3 * a).cos(), 0.5 * (0.7 * a).sin());
    let centre = Vector3::new(
        45.0 * (1.7 * a).sin(),
        35.0 * (1.1 * a).cos(),
        330.0 + 50.0 * (0.5 * a).sin(),
    );
    let middle = Vector3::new(
        (board.cols - 1) as f64 * board.square_mm / 2.0,
        (board.rows - 1) as f64 * board.square_mm / 2.0,
        0.0,
    );
    pose_from(&r, &(centre - nalgebra::Rotation3::new(r) * middle))
}

/// `spec.balls` balls within reach of `model`, clear of `others`, of each other and of the bins'
/// walls, standing on the table (at most 10 000 tries: a crowded table gets fewer).
fn place_balls(
    model: &ArmModel,
    bins: &[Bin],
    others: &[SimBall],
    spec: &SceneSpec,
    rng: &mut SmallRng,
) -> Vec<SimBall> {
    let radius = 12.0;
    let mut balls: Vec<SimBall> = Vec::new();
    let reachable = |p: &Vector3<f64>| {
        let seed = JointVector::zeros();
        [0.0, 45.0].iter().all(|dz| {
            model
                .solve_ik(&(p + Vector3::new(0.0, 0.0, *dz)), &seed, &IkSolver::Analytic)
                .is_ok()
        })
    };
    let mut tries = 0;
    while balls.len() < spec.balls && !spec.colors.is_empty() && tries < 10_000 {
        tries += 1;
        let color = spec.colors[balls.len() % spec.colors.len()].clone();
        let touching_pair = spec.touching && balls.len() % 2 == 1;
        let p = if touching_pair {
            let prev = balls[balls.len() - 1].center;
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            prev + Vector3::new(a.cos(), a.sin(), 0.0) * (2.0 * radius + 0.5)
        } else {
            Vector3::new(
                rng.random_range(70.0..185.0),
                rng.random_range(-105.0..105.0),
                radius,
            )
        };
        // Clear of the other balls, and standing on the table, not inside a bin's wall.
        let clear = balls
            .iter()
            .chain(others)
            .all(|b| (b.center - p).norm() >= 2.0 * radius + 0.4)
            && bins.iter().all(|b| b.distance_xy(p.x, p.y) >= radius + 0.5);
        if clear && reachable(&p) && p.xy().norm() > 70.0 {
            balls.push(SimBall {
                rgb: spec.green.ball_rgb(&color),
                color: color.clone(),
                center: p,
                radius,
            });
        }
    }
    balls
}

//! The simulated workspace: the printed board on the table, balls, bins, the arm's links, and
//! a camera that renders them by casting rays through a lens model with strong distortion.
//!
//! Frames are rendered as a real webcam would see them: Lambert-shaded balls and links, the
//! board with its missing squares, the coloured bins beside it, the table around; light of
//! any intensity and colour temperature, sensor noise and a little blur.

use hephaestus_camera::Board;
use hephaestus_camera::{BoardToRobot, Camera, Distortion};
use hephaestus_vision::BallColor;
use hephaestus_workspace::Bin;
use image::RgbImage;
use nalgebra::{IsometryMatrix3, Matrix3, Point3, Rotation3, Translation3, Vector2, Vector3};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

/// A ball in the world (robot frame, mm).
#[derive(Debug, Clone, PartialEq)]
pub struct SimBall {
    /// Its colour.
    pub color: BallColor,
    /// Albedo under neutral light.
    pub rgb: [u8; 3],
    /// Centre (robot frame, mm).
    pub center: Vector3<f64>,
    /// Radius (mm).
    pub radius: f64,
}

/// A capsule (segment with a radius), the shape of the arm's links.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end (robot frame, mm).
    pub a: Vector3<f64>,
    /// The other end (robot frame, mm).
    pub b: Vector3<f64>,
    /// Radius (mm).
    pub radius: f64,
    /// Colour as rendered.
    pub rgb: [u8; 3],
}

/// The light: overall intensity and per-channel gains (colour temperature).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Overall brightness (1 for normal light).
    pub intensity: f64,
    /// Per-channel gains: the colour temperature.
    pub tint: [f64; 3],
    /// Sensor noise, standard deviation in 8-bit levels.
    pub noise: f64,
    /// What the surfaces and the sensor add beyond diffuse light.
    pub look: Look,
}

/// What makes a rendered frame look like a real webcam's, each effect on its own so the
/// evaluation can tell which one a failure comes from. [`Look::plain`] is none of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    /// Light every surface gets whatever its normal; 0.5 is the lab's soft ceiling light, less
    /// gives balls a darker limb.
    pub ambient: f64,
    /// Strength of the balls' specular spot, the lamp's mirror image (0 for none).
    pub specular: f64,
    /// How much a ball's cast shadow darkens the table under it (0 for none).
    pub shadow: f64,
    /// Matte texture: per-pixel spread of the balls' albedo (share of it).
    pub texture: f64,
    /// Passes of the 3×3 defocus (1 as the lens is; more is a blurrier webcam).
    pub blur: u32,
    /// JPEG quality the frame is compressed at (`None`: raw frames).
    pub jpeg_quality: Option<u8>,
}

impl Look {
    /// Diffuse light, sharp raw frames: the simulator as it was first built.
    pub const fn plain() -> Look {
        Look {
            ambient: 0.5,
            specular: 0.0,
            shadow: 0.0,
            texture: 0.0,
            blur: 1,
            jpeg_quality: None,
        }
    }

    /// Every effect at once, at strengths measured on real frames: a desk lamp's highlight and
    /// shadow, a dark limb, a matte surface, a compressed, slightly soft frame.
    pub const fn real() -> Look {
        Look {
            ambient: 0.3,
            specular: 0.9,
            shadow: 0.5,
            texture: 0.05,
            blur: 2,
            jpeg_quality: Some(75),
        }
    }
}

impl Lighting {
    /// Neutral office light.
    pub fn normal() -> Self {
        Lighting {
            intensity: 1.0,
            tint: [1.0; 3],
            noise: 2.0,
            look: Look::plain(),
        }
    }

    /// A dim room.
    pub fn dim() -> Self {
        Lighting {
            intensity: 0.45,
            tint: [1.08, 1.0, 0.85],
            noise: 3.0,
            look: Look::plain(),
        }
    }

    /// A bright lamp.
    pub fn bright() -> Self {
        Lighting {
            intensity: 1.5,
            tint: [0.92, 1.0, 1.1],
            noise: 2.0,
            look: Look::plain(),
        }
    }

    /// Anything from dim and warm to bright and cold, as a webcam's auto-exposure delivers it:
    /// never so bright that the board's white clips in every channel (a frame whose whites all
    /// clip shows no cast at all; over-exposure is an effect of its own).
    pub fn random(rng: &mut SmallRng) -> Self {
        let warmth: f64 = rng.random_range(-1.0..1.0);
        let tint = [1.0 + 0.12 * warmth, 1.0, 1.0 - 0.2 * warmth];
        let dimmest = tint.iter().copied().fold(f64::INFINITY, f64::min);
        let unclipped = 245.0 / (BOARD_WHITE * 255.0 * dimmest);
        Lighting {
            intensity: rng.random_range(0.45..1.5f64).min(unclipped),
            tint,
            noise: rng.random_range(1.0..4.0),
            look: Look::plain(),
        }
    }
}

/// The frame sizes the mounted webcam delivers. 1920×1080 is what a webcam's 1080p mode gives:
/// the middle 16:9 band of the same lens's 4:3 picture at 2.4 times the 800×600 frame's
/// resolution (rows 75–525 of the 800×600 view: the board and the bins whole, the top of the
/// arm's reach cut off).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum FrameSize {
    /// 800×600, the course's.
    #[default]
    Svga,
    /// 1920×1080.
    FullHd,
}

impl FrameSize {
    /// Both, in order.
    pub const ALL: [FrameSize; 2] = [FrameSize::Svga, FrameSize::FullHd];

    /// Width and height (pixels).
    pub fn pixels(self) -> [u32; 2] {
        match self {
            FrameSize::Svga => [800, 600],
            FrameSize::FullHd => [1920, 1080],
        }
    }

    /// Its name (`800x600`, `1920x1080`).
    pub fn name(self) -> &'static str {
        match self {
            FrameSize::Svga => "800x600",
            FrameSize::FullHd => "1920x1080",
        }
    }

    /// The size of frames `pixels` wide and high, if one of these.
    pub fn of(pixels: [u32; 2]) -> Option<FrameSize> {
        FrameSize::ALL.into_iter().find(|f| f.pixels() == pixels)
    }

    /// Its pixels per 800×600 pixel.
    pub fn scale(self) -> f64 {
        match self {
            FrameSize::Svga => 1.0,
            FrameSize::FullHd => 2.4,
        }
    }

    /// Where pixel `p` of the 800×600 frame lies in this one.
    pub fn from_svga(self, p: [f64; 2]) -> [f64; 2] {
        let k = self.scale();
        let top = (600.0 * k - self.pixels()[1] as f64) / 2.0;
        [p[0] * k, p[1] * k - top]
    }
}

/// The camera as built: a wide-angle lens (fisheye model) on a mount near robot (230, 0, 260)
/// looking back and down at the board, giving frames of `size`. The simulator's truth; the
/// sorter never sees it.
pub fn mounted_camera(size: FrameSize) -> (Camera, IsometryMatrix3<f64>) {
    let k = size.scale();
    let [cx, cy] = size.from_svga([404.0, 297.0]);
    let camera = Camera {
        image_size: size.pixels(),
        fx: 540.0 * k,
        fy: 540.0 * k,
        cx,
        cy,
        distortion: Distortion::Fisheye {
            k1: -0.2,
            k2: -0.03,
            k3: 0.0,
            k4: 0.0,
        },
    };
    (
        camera,
        look_at(&Vector3::new(235.0, 4.0, 265.0), &Vector3::new(105.0, 0.0, 0.0)),
    )
}

/// The pose (robot → camera) of a camera at `eye` looking at `target`, image x level with the
/// table (camera axes: x right, y down, z forward).
pub fn look_at(eye: &Vector3<f64>, target: &Vector3<f64>) -> IsometryMatrix3<f64> {
    let z = (target - eye).normalize();
    let x = Vector3::new(0.0, 0.0, -1.0).cross(&z).normalize();
    let y = z.cross(&x);
    // Rows of R are the camera axes in robot coordinates.
    let r =
        Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]));
    IsometryMatrix3::from_parts(Translation3::from(-(r * eye)), r)
}

/// Everything the camera can see.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The printed board.
    pub board: Board,
    /// Where it lies in the robot frame.
    pub board_to_robot: BoardToRobot,
    /// The balls.
    pub balls: Vec<SimBall>,
    /// The bins.
    pub bins: Vec<Bin>,
    /// The arm's links as capsules.
    pub links: Vec<Capsule>,
    /// Other objects on the table (distractors), as spheres of a colour.
    pub clutter: Vec<SimBall>,
    /// The light.
    pub lighting: Lighting,
}

/// The printed pattern in board coordinates, looked up without any transform per pixel.
struct PrintedBoard {
    square: f64,
    cols: i64,
    rows: i64,
    /// Per square from (−1, −1): printed or left out (near the base).
    printed: Vec<bool>,
}

impl PrintedBoard {
    fn new(scene: &Scene) -> Self {
        let b = &scene.board;
        let (cols, rows) = (b.cols as i64, b.rows as i64);
        let mut printed = Vec::new();
        for cy in -1..rows {
            for cx in -1..cols {
                let centre = scene.board_to_robot.apply(&Vector3::new(
                    (cx as f64 + 0.5) * b.square_mm,
                    (cy as f64 + 0.5) * b.square_mm,
                    0.0,
                ));
                // Squares whose centre is within 60 mm of the base are not printed.
                printed.push(centre.xy().norm() >= 60.0);
            }
        }
        PrintedBoard {
            square: b.square_mm,
            cols,
            rows,
            printed,
        }
    }

    /// Dark square, white paper, or off the paper (`None`).
    #[inline]
    fn dark(&self, xb: f64, yb: f64) -> Option<bool> {
        let s = self.square;
        let margin = 12.0;
        if xb < -s - margin
            || yb < -s - margin
            || xb > self.cols as f64 * s + margin
            || yb > self.rows as f64 * s + margin
        {
            return None;
        }
        let (cx, cy) = ((xb / s).floor() as i64, (yb / s).floor() as i64);
        if cx < -1 || cy < -1 || cx >= self.cols || cy >= self.rows {
            return Some(false);
        }
        let printed = self.printed[((cy + 1) * (self.cols + 1) + cx + 1) as usize];
        Some(printed && (cx + cy).rem_euclid(2) == 0)
    }
}

/// Renders a fixed camera's view quickly: the rays of every pixel are computed once.
pub struct Renderer {
    /// The camera's model (its image size is the frames').
    pub camera: Camera,
    /// Robot → camera.
    pub pose: IsometryMatrix3<f64>,
    origin: Vector3<f64>,
    /// Unit ray per pixel in the robot frame (NaN where the lens gives none).
    rays: Vec<Vector3<f32>>,
    /// The table and board as this fixed camera sees them (albedo, distance), computed once:
    /// they never move, so each frame starts from a copy.
    background: std::sync::OnceLock<(Vec<[f32; 3]>, Vec<f32>)>,
}

const LIGHT: [f64; 3] = [0.3, -0.2, 0.93];

/// The albedo of the board's white paper (red and green; its blue is a touch lower).
const BOARD_WHITE: f64 = 0.86;

/// A ray's hit: distance along it and the surface normal there.
type Hit = (f64, Vector3<f64>);

impl Renderer {
    /// A renderer for `camera` at `pose` (robot → camera); its rays are computed once.
    pub fn new(camera: Camera, pose: IsometryMatrix3<f64>) -> Self {
        let [w, h] = camera.image_size;
        let origin = pose.inverse_transform_point(&Point3::origin()).coords;
        let rays = (0..h)
            .flat_map(|v| (0..w).map(move |u| (u, v)))
            .map(
                |(u, v)| match camera.unproject(&Vector2::new(u as f64, v as f64)) {
                    Some(d) => pose.rotation.inverse_transform_vector(&d).map(|x| x as f32),
                    None => Vector3::repeat(f32::NAN),
                },
            )
            .collect();
        Renderer {
            camera,
            pose,
            origin,
            rays,
            background: std::sync::OnceLock::new(),
        }
    }

    /// A board held at `board_pose` (board → camera) in front of this camera, as a gray photo:
    /// the calibration session. One ray per pixel, then the same light defocus as frames.
    pub fn render_board(
        &self,
        board: &Board,
        board_pose: &IsometryMatrix3<f64>,
        dark: u8,
        light: u8,
        background: u8,
    ) -> image::GrayImage {
        let [w, h] = self.camera.image_size;
        let origin = board_pose.inverse_transform_point(&Point3::origin()).coords;
        let margin = board.square_mm * 1.5;
        let (x1, y1) = (
            (board.cols - 1) as f64 * board.square_mm + margin,
            (board.rows - 1) as f64 * board.square_mm + margin,
        );
        let values: Vec<[f32; 3]> = self
            .rays
            .iter()
            .map(|d| {
                // Robot-frame ray → camera frame → board frame.
                let dc = self.pose.rotation * d.map(|x| x as f64);
                let db = board_pose.rotation.inverse_transform_vector(&dc);
                let v = if dc.x.is_nan() || db.z.abs() < 1e-12 {
                    background
                } else {
                    let t = -origin.z / db.z;
                    let p = origin + db * t;
                    if t <= 0.0 || p.x < -margin || p.y < -margin || p.x > x1 || p.y > y1 {
                        background
                    } else if board.is_dark(p.x, p.y) {
                        dark
                    } else {
                        light
                    }
                };
                [v as f32; 3]
            })
            .collect();
        let soft = blur3(&values, w as usize, h as usize);
        image::GrayImage::from_fn(w, h, |x, y| {
            image::Luma([soft[(y * w + x) as usize][0].round() as u8])
        })
    }

    /// The pixel where a robot-frame point appears.
    pub fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.camera.project(&(self.pose * Point3::from(*p)).coords)
    }

    /// Albedo and distance of the table and the printed board for every pixel.
    fn table_and_board(&self, scene: &Scene) -> (Vec<[f32; 3]>, Vec<f32>) {
        // A grey-brown bench: not saturated enough to pass for a ball's colour.
        let table = [0.34f32, 0.31, 0.28];
        let printed = PrintedBoard::new(scene);
        let to_board = scene
            .board_to_robot
            .to_matrix()
            .try_inverse()
            .unwrap_or_else(nalgebra::Matrix4::identity);
        let o = self.origin;
        self.rays
            .iter()
            .map(|d| {
                if d.z.is_nan() || d.z >= 0.0 {
                    return ([0.08, 0.08, 0.09], f32::INFINITY);
                }
                let t = -o.z / d.z as f64;
                let p = o + d.map(|x| x as f64) * t;
                let b = to_board.transform_point(&Point3::from(p));
                let c = match printed.dark(b.x, b.y) {
                    Some(true) => [0.1, 0.1, 0.11],
                    Some(false) => [BOARD_WHITE as f32, BOARD_WHITE as f32, 0.84],
                    None => table,
                };
                (c, t as f32)
            })
            .unzip()
    }

    /// Render `scene` (its board must be the printed one; bins, balls and links may be
    /// anything); `seed` drives the sensor noise.
    pub fn render(&self, scene: &Scene, seed: u64) -> RgbImage {
        let [w, h] = self.camera.image_size;
        let (w, h) = (w as usize, h as usize);
        let light = Vector3::from(LIGHT).normalize();
        let o = self.origin;
        let (background, background_depth) = self.background.get_or_init(|| self.table_and_board(scene));
        let mut color = background.clone();
        let mut depth = background_depth.clone();
        // Objects, each over the pixels its bounding sphere can cover.
        // Each object over the pixels of its image-space box: the projections of the ends of
        // its extent, grown by its projected radius.
        let look = scene.lighting.look;
        let mut draw = |ends: [Vector3<f64>; 2],
                        radius: f64,
                        hit: &dyn Fn(Vector3<f64>, Vector3<f64>) -> Option<Hit>,
                        albedo: [f32; 3],
                        glossy: bool| {
            let (Some(pa), Some(pb)) = (self.project(&ends[0]), self.project(&ends[1])) else {
                return;
            };
            let near = (ends[0] - o).norm().min((ends[1] - o).norm());
            if near <= radius {
                return;
            }
            let r_px = radius / (near - radius) * self.camera.fx.max(self.camera.fy) * 1.15 + 3.0;
            let (u0, u1) = (
                (pa.x.min(pb.x) - r_px).floor().max(0.0) as usize,
                ((pa.x.max(pb.x) + r_px).ceil().max(0.0) as usize).min(w - 1),
            );
            let (v0, v1) = (
                (pa.y.min(pb.y) - r_px).floor().max(0.0) as usize,
                ((pa.y.max(pb.y) + r_px).ceil().max(0.0) as usize).min(h - 1),
            );
            for v in v0..=v1 {
                for u in u0..=u1 {
                    let k = v * w + u;
                    let d = self.rays[k].map(|x| x as f64);
                    if d.x.is_nan() {
                        continue;
                    }
                    if let Some((t, n)) = hit(o, d)
                        && (t as f32) < depth[k]
                    {
                        depth[k] = t as f32;
                        // Diffuse room light: an ambient share, as under the lab's ceiling panels.
                        let shade = (look.ambient + (1.0 - look.ambient) * n.dot(&light).max(0.0)) as f32;
                        color[k] = albedo.map(|a| a * shade);
                        if glossy {
                            color[k] = gloss(color[k], &look, n, light, d, k);
                        }
                    }
                }
            }
        };
        let to_f = |rgb: [u8; 3]| rgb.map(|v| v as f32 / 255.0);
        for b in scene.balls.iter().chain(&scene.clutter) {
            let (c, r) = (b.center, b.radius);
            draw([c, c], r, &|o, d| sphere_hit(o, d, c, r), to_f(b.rgb), true);
        }
        for link in &scene.links {
            let l = *link;
            draw(
                [l.a, l.b],
                l.radius,
                &move |o, d| capsule_hit(o, d, &l),
                to_f(l.rgb),
                false,
            );
        }
        for bin in &scene.bins {
            let ([x, y], half) = (bin.center_mm, bin.half_size_mm);
            let lo = Vector3::new(x - half, y - half, 0.0);
            let hi = Vector3::new(x + half, y + half, bin.height_mm);
            let (mid, half) = ((lo + hi) / 2.0, (hi - lo).norm() / 2.0);
            draw(
                [mid, mid],
                half,
                &move |o, d| box_hit(o, d, lo, hi),
                to_f(bin.rgb),
                false,
            );
        }
        if look.shadow > 0.0 {
            self.cast_shadows(
                scene,
                &mut color,
                &depth,
                background_depth,
                light,
                look.shadow as f32,
            );
        }
        expose(&color, w, h, &scene.lighting, seed)
    }

    /// Darken the table and board where a ball stands between them and the light: each pixel
    /// still showing the background (`depth` = `background`) whose ray towards the light meets a
    /// ball, softly at the shadow's edge.
    fn cast_shadows(
        &self,
        scene: &Scene,
        color: &mut [[f32; 3]],
        depth: &[f32],
        background: &[f32],
        light: Vector3<f64>,
        strength: f32,
    ) {
        let [w, _] = self.camera.image_size;
        for b in scene.balls.iter().chain(&scene.clutter) {
            // The shadow's footprint on the table: the ball pushed along the light to z = 0.
            let foot = b.center - light * (b.center.z / light.z);
            let reach = b.radius / light.z + 2.0;
            let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .map(|(sx, sy)| self.project(&(foot + Vector3::new(sx * reach, sy * reach, 0.0))));
            let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
            for p in corners.iter().flatten() {
                (u0, v0, u1, v1) = (u0.min(p.x), v0.min(p.y), u1.max(p.x), v1.max(p.y));
            }
            if u0 > u1 {
                continue;
            }
            let [cw, ch] = self.camera.image_size.map(|v| v as f64 - 1.0);
            let (u0, u1) = (u0.max(0.0) as usize, u1.min(cw).max(0.0) as usize);
            let (v0, v1) = (v0.max(0.0) as usize, v1.min(ch).max(0.0) as usize);
            for v in v0..=v1 {
                for u in u0..=u1 {
                    let k = v * w as usize + u;
                    if depth[k] != background[k] || !depth[k].is_finite() {
                        continue;
                    }
                    let p = self.origin + self.rays[k].map(|x| x as f64) * depth[k] as f64;
                    let to_ball = b.center - p;
                    let along = to_ball.dot(&light);
                    if along <= 0.0 {
                        continue;
                    }
                    let miss = (to_ball - light * along).norm() / b.radius;
                    // Umbra inside 0.85 of the radius, penumbra out to 1.15.
                    let dark = strength * (1.0 - ((miss - 0.85) / 0.3).clamp(0.0, 1.0) as f32);
                    color[k] = color[k].map(|c| c * (1.0 - dark));
                }
            }
        }
    }
}

/// Standard normal samples, drawn once: sensor noise needs many and no exactness.
fn normal_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut rng = SmallRng::seed_from_u64(0x5eed);
        (0..65536)
            .map(|_| {
                let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-12), rng.random());
                ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
            })
            .collect()
    })
}

fn blur3(c: &[[f32; 3]], w: usize, h: usize) -> Vec<[f32; 3]> {
    let mut out = c.to_vec();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let k = y * w + x;
            let mut acc = [0.0f32; 3];
            for (dk, wt) in [(k - w, 1.0), (k - 1, 1.0), (k, 4.0), (k + 1, 1.0), (k + w, 1.0)] {
                for ch in 0..3 {
                    acc[ch] += c[dk][ch] * wt;
                }
            }
            out[k] = acc.map(|a| a / 8.0);
        }
    }
    out
}

fn sphere_hit(o: Vector3<f64>, d: Vector3<f64>, c: Vector3<f64>, r: f64) -> Option<(f64, Vector3<f64>)> {
    let oc = o - c;
    let b = oc.dot(&d);
    let disc = b * b - (oc.norm_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then(|| (t, (o + d * t - c) / r))
}

/// Ray–capsule intersection in closed form (cylinder body, then the end spheres).
fn capsule_hit(o: Vector3<f64>, d: Vector3<f64>, l: &Capsule) -> Option<(f64, Vector3<f64>)> {
    let ba = l.b - l.a;
    let oa = o - l.a;
    let baba = ba.dot(&ba);
    let bard = ba.dot(&d);
    let baoa = ba.dot(&oa);
    let rdoa = d.dot(&oa);
    let oaoa = oa.dot(&oa);
    let r = l.radius;
    let a = baba - bard * bard;
    let b = baba * rdoa - baoa * bard;
    let c = baba * oaoa - baoa * baoa - r * r * baba;
    let h = b * b - a * c;
    if h < 0.0 {
        return None;
    }
    let t = (-b - h.sqrt()) / a;
    let y = baoa + t * bard;
    if y > 0.0 && y < baba && t > 0.0 {
        let p = o + d * t;
        let axis = l.a + ba * (y / baba);
        return Some((t, (p - axis) / r));
    }
    // The end caps.
    let cap = if y <= 0.0 { l.a } else { l.b };
    sphere_hit(o, d, cap, r)
}

fn box_hit(
    o: Vector3<f64>,
    d: Vector3<f64>,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
) -> Option<(f64, Vector3<f64>)> {
    let (mut t0, mut t1, mut axis) = (0.0f64, f64::INFINITY, 0usize);
    for i in 0..3 {
        let inv = 1.0 / d[i];
        let (mut a, mut b) = ((lo[i] - o[i]) * inv, (hi[i] - o[i]) * inv);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        if a > t0 {
            t0 = a;
            axis = i;
        }
        t1 = t1.min(b);
        if t0 > t1 {
            return None;
        }
    }
    let mut n = Vector3::zeros();
    n[axis] = -d[axis].signum();
    Some((t0, n))
}

/// A ball's colour `c` at normal `n` seen along `d` with the look's specular spot (Blinn–Phong,
/// the lamp's mirror image blended towards white) and matte grain (fixed per pixel `k`).
fn gloss(
    c: [f32; 3],
    look: &Look,
    n: Vector3<f64>,
    light: Vector3<f64>,
    d: Vector3<f64>,
    k: usize,
) -> [f32; 3] {
    let mut c = c;
    if look.texture > 0.0 {
        let mut h = (k as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        h ^= h >> 31;
        h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 29;
        // Uniform in [−√3, √3): unit variance.
        let grain = ((h >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 3f64.sqrt();
        let g = (1.0 + look.texture * grain) as f32;
        c = c.map(|v| v * g);
    }
    if look.specular > 0.0 {
        let half = (light - d).normalize();
        let spot = (look.specular * n.dot(&half).max(0.0).powi(80)) as f32;
        c = c.map(|v| v + (1.0 - v) * spot.min(1.0));
    }
    c
}

/// `img` as a webcam's MJPEG stream delivers it: compressed at `quality` and decoded again.
fn jpeg(img: RgbImage, quality: u8) -> RgbImage {
    let mut bytes = Vec::new();
    let encoded = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality).encode_image(&img);
    match encoded.ok().and_then(|()| image::load_from_memory(&bytes).ok()) {
        Some(decoded) => decoded.to_rgb8(),
        // Encoding into memory cannot fail for an RGB image; keep the raw frame if it ever does.
        None => img,
    }
}

/// The sensor's part: the scene's radiance `color` (`w` × `h`) through the lens's defocus, the
/// light's gain, noise (`seed`), 8 bits and, when the look says so, JPEG.
fn expose(color: &[[f32; 3]], w: usize, h: usize, lighting: &Lighting, seed: u64) -> RgbImage {
    let look = &lighting.look;
    let mut blurred = blur3(color, w, h);
    for _ in 1..look.blur {
        blurred = blur3(&blurred, w, h);
    }
    let noise = lighting.noise as f32;
    let normals = normal_table();
    let mut state = (seed as u32).wrapping_mul(2_654_435_761) | 1;
    let gain = lighting.tint.map(|t| (t * lighting.intensity) as f32 * 255.0);
    let mut img = RgbImage::new(w as u32, h as u32);
    for (k, px) in img.pixels_mut().enumerate() {
        px.0 = std::array::from_fn(|c| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            let n = normals[(state & 0xffff) as usize];
            (blurred[k][c] * gain[c] + noise * n + 0.5).clamp(0.0, 255.0) as u8
        });
    }
    match look.jpeg_quality {
        Some(quality) => jpeg(img, quality),
        None => img,
    }
}

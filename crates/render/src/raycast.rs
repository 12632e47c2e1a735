//! The ray caster: every pixel's ray through the lens computed once, Lambert-shaded balls,
//! links and bins with the lamp's highlight, the board's squares, cast shadows.

use hephaestus_camera::{Board, BoardToRobot, Camera};
use image::RgbImage;
use nalgebra::{IsometryMatrix3, Point3, Vector2, Vector3};

use crate::exposure::{blur3, expose};
use crate::light::Appearance;
use crate::scene::{Capsule, PrintedBoard, Scene};
use crate::surface::{Prop, Surface};
use std::sync::{Arc, Mutex};

/// Renders a fixed camera's view quickly: the rays of every pixel are computed once.
pub struct Renderer {
    /// The camera's model (its image size is the frames').
    pub camera: Camera,
    /// Robot → camera.
    pub pose: IsometryMatrix3<f64>,
    origin: Vector3<f64>,
    /// Unit ray per pixel in the robot frame (NaN where the lens gives none).
    rays: Vec<Vector3<f32>>,
    /// The table and board as this fixed camera sees them, computed once per table surface and
    /// board placement: they never move, so each frame starts from a copy.
    backgrounds: Mutex<Vec<(Surface, BoardToRobot, Arc<Background>)>>,
}

/// The table and the board seen from the camera: each pixel's albedo and distance.
struct Background {
    albedo: Vec<[f32; 3]>,
    depth: Vec<f32>,
}

const LIGHT: [f64; 3] = [0.3, -0.2, 0.93];

/// The albedo of the board's white paper (red and green; its blue is a touch lower).
pub(crate) const BOARD_WHITE: f64 = 0.86;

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
            backgrounds: Mutex::new(Vec::new()),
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

    /// The table and board of `scene` as this camera sees them, computed on the first frame
    /// with its table's surface and its board where it lies.
    fn background(&self, scene: &Scene) -> Arc<Background> {
        let found = {
            let cache = self.backgrounds.lock().unwrap_or_else(|e| e.into_inner());
            cache
                .iter()
                .find(|(s, board, _)| *s == scene.table && *board == scene.board_to_robot)
                .map(|(_, _, b)| b.clone())
        };
        found.unwrap_or_else(|| {
            let made = Arc::new(self.table_and_board(scene));
            let mut cache = self.backgrounds.lock().unwrap_or_else(|e| e.into_inner());
            cache.push((scene.table, scene.board_to_robot, made.clone()));
            made
        })
    }

    /// Albedo and distance of the table and the printed board for every pixel.
    fn table_and_board(&self, scene: &Scene) -> Background {
        let printed = PrintedBoard::new(scene);
        let to_board = scene
            .board_to_robot
            .to_matrix()
            .try_inverse()
            .unwrap_or_else(nalgebra::Matrix4::identity);
        let o = self.origin;
        let (albedo, depth) = self
            .rays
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
                    None => scene.table.albedo(p.x, p.y),
                };
                (c, t as f32)
            })
            .unzip();
        Background { albedo, depth }
    }

    /// Render `scene` (its board must be the printed one; bins, balls and links may be
    /// anything); `seed` drives the sensor noise.
    pub fn render(&self, scene: &Scene, seed: u64) -> RgbImage {
        let [w, h] = self.camera.image_size;
        let (w, h) = (w as usize, h as usize);
        let light = Vector3::from(LIGHT).normalize();
        let o = self.origin;
        let background = self.background(scene);
        let background_depth = &background.depth;
        let mut color = background.albedo.clone();
        let mut depth = background_depth.clone();
        self.paint_flat(scene, &mut color, &depth);
        // Objects, each over the pixels its bounding sphere can cover.
        // Each object over the pixels of its image-space box: the projections of the ends of
        // its extent, grown by its projected radius.
        let look = scene.lighting.appearance;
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
        for prop in &scene.props {
            if let Prop::Led {
                center,
                radius,
                emission,
            } = prop
            {
                let (c, r) = (*center, *radius);
                // It glows the same all over: its normal is given as facing the lamp, so the
                // shading leaves its emission whole.
                let glow =
                    move |o: Vector3<f64>, d: Vector3<f64>| sphere_hit(o, d, c, r).map(|(t, _)| (t, light));
                draw([c, c], r, &glow, *emission, false);
            }
        }
        // The arm's links, and the rods lying on the table.
        let rods = scene.props.iter().filter_map(|p| match p {
            Prop::Rod(rod) => Some(rod),
            _ => None,
        });
        for link in scene.links.iter().chain(rods) {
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
        self.bloom(scene, &mut color);
        expose(&color, w, h, &scene.lighting, seed)
    }

    /// The pixels of `(x0, y0)`–`(x1, y1)` on the table (robot frame, mm) this camera sees, as
    /// an image-space box: the projections of the corners (the lens bends straight edges, so a
    /// margin of a few pixels).
    fn table_box(&self, lo: [f64; 2], hi: [f64; 2]) -> Option<(usize, usize, usize, usize)> {
        let [w, h] = self.camera.image_size.map(|v| v as f64 - 1.0);
        let (mut u0, mut v0, mut u1, mut v1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for (x, y) in [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])] {
            let p = self.project(&Vector3::new(x, y, 0.0))?;
            (u0, v0, u1, v1) = (u0.min(p.x), v0.min(p.y), u1.max(p.x), v1.max(p.y));
        }
        let margin = 4.0;
        let (u0, v0) = ((u0 - margin).max(0.0), (v0 - margin).max(0.0));
        let (u1, v1) = ((u1 + margin).min(w), (v1 + margin).min(h));
        (u0 <= u1 && v0 <= v1).then_some((u0 as usize, v0 as usize, u1 as usize, v1 as usize))
    }

    /// Mats and holes: flat on the table, painted over the background before anything stands
    /// on them (so balls hide them and shadows fall on them).
    fn paint_flat(&self, scene: &Scene, color: &mut [[f32; 3]], depth: &[f32]) {
        let w = self.camera.image_size[0] as usize;
        for prop in &scene.props {
            let Some((u0, v0, u1, v1)) = prop.footprint().and_then(|(lo, hi)| self.table_box(lo, hi)) else {
                continue;
            };
            for v in v0..=v1 {
                for u in u0..=u1 {
                    let k = v * w + u;
                    if !depth[k].is_finite() {
                        continue;
                    }
                    let p = self.origin + self.rays[k].map(|x| x as f64) * depth[k] as f64;
                    if let Some(albedo) = prop.flat_albedo(p.x, p.y) {
                        color[k] = albedo;
                    }
                }
            }
        }
    }

    /// The lens's bloom around each LED: its light scattered into the pixels beside its dome,
    /// fading over about its own radius.
    fn bloom(&self, scene: &Scene, color: &mut [[f32; 3]]) {
        let [w, h] = self.camera.image_size.map(|v| v as usize);
        for prop in &scene.props {
            let Prop::Led {
                center,
                radius,
                emission,
            } = prop
            else {
                continue;
            };
            let Some(c) = self.project(center) else {
                continue;
            };
            let r_px = radius / (center - self.origin).norm() * self.camera.fx;
            let reach = 4.0 * r_px;
            let (u0, u1) = (
                (c.x - reach).max(0.0) as usize,
                ((c.x + reach) as usize).min(w - 1),
            );
            let (v0, v1) = (
                (c.y - reach).max(0.0) as usize,
                ((c.y + reach) as usize).min(h - 1),
            );
            for v in v0..=v1 {
                for u in u0..=u1 {
                    let d = (u as f64 - c.x).hypot(v as f64 - c.y);
                    if d <= r_px || d > reach {
                        continue;
                    }
                    let fall = (0.6 * (-((d - r_px) / (0.8 * r_px)).powi(2)).exp()) as f32;
                    let k = v * w + u;
                    color[k] = std::array::from_fn(|i| color[k][i] + emission[i] * fall);
                }
            }
        }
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
    look: &Appearance,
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

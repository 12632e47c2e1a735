//! Checkerboard corner detection, in pure Rust, for partial boards under strong distortion.
//!
//! 1. Saddle points: on a lightly blurred image, X-junctions are where the Hessian determinant
//!    is most negative; local maxima of −det H are candidates.
//! 2. A ring test keeps true X-corners: intensities on a circle around the candidate must cross
//!    their mean exactly four times, in two roughly opposite pairs (two edges through the point).
//!    Text, QR codes and blobs fail it. The two edge directions come out of the same test.
//! 3. Sub-pixel refinement by the gradient-orthogonality condition (`cornerSubPix`).
//! 4. The grid grows from each corner outwards along its edges, one neighbour at a time,
//!    checking spacing, edge alignment and the alternating square colours; the largest
//!    consistent grid wins. Only local steps are used, so barrel distortion, missing squares and
//!    occlusion do not break it.
//! 5. Orientation is normalised so views agree: x along the longer side, axes right-handed with
//!    z into the board, and the square at the origin dark where the grid's shape allows telling.

use image::GrayImage;
use nalgebra::{Matrix2, Vector2};

/// Tuning of the detector; the defaults fit boards whose squares span 15–120 px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerParams {
    /// Gaussian blur before the saddle response (px).
    pub sigma: f32,
    /// Candidates must reach this fraction of the strongest response.
    pub min_response: f32,
    /// Radius of the ring test (px).
    pub ring_radius: f32,
    /// Least contrast across the ring (gray levels).
    pub min_contrast: f32,
    /// A board needs at least this many corners.
    pub min_corners: usize,
}

impl Default for CornerParams {
    fn default() -> Self {
        CornerParams {
            sigma: 1.5,
            min_response: 0.02,
            ring_radius: 7.0,
            min_contrast: 30.0,
            min_corners: 12,
        }
    }
}

/// One inner corner: its grid index (x, y) and sub-pixel position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardCorner {
    pub index: (usize, usize),
    pub pixel: Vector2<f64>,
}

/// A detected board.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardDetection {
    /// Extent of the grid found: inner corners along x and y (x the longer).
    pub cols: usize,
    pub rows: usize,
    pub corners: Vec<BoardCorner>,
    /// The grid's shape could not tell the origin from the opposite corner.
    pub ambiguous_origin: bool,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoardError {
    #[error(
        "no checkerboard found ({candidates} corner candidates, largest grid {largest} corners, {need} needed)"
    )]
    NotFound {
        candidates: usize,
        largest: usize,
        need: usize,
    },
    #[error("inconsistent grid: {0}")]
    Inconsistent(String),
}

/// A float image.
struct Plane {
    w: usize,
    h: usize,
    data: Vec<f32>,
}

impl Drop for Plane {
    fn drop(&mut self) {
        scratch::give(std::mem::take(&mut self.data));
    }
}

/// Reused float buffers: the detector runs on every frame, and fresh multi-megabyte buffers
/// each time cost page faults worth a tenth of its time.
mod scratch {
    use std::cell::RefCell;

    thread_local! {
        static POOL: RefCell<Vec<Vec<f32>>> = const { RefCell::new(Vec::new()) };
    }

    /// A zeroed buffer of `len` floats.
    pub fn take(len: usize) -> Vec<f32> {
        let mut v = POOL.with(|p| p.borrow_mut().pop()).unwrap_or_default();
        v.clear();
        v.resize(len, 0.0);
        v
    }

    pub fn give(v: Vec<f32>) {
        if v.capacity() > 0 {
            POOL.with(|p| {
                let mut pool = p.borrow_mut();
                if pool.len() < 8 {
                    pool.push(v);
                }
            });
        }
    }
}

impl Plane {
    fn from_gray(img: &GrayImage) -> Plane {
        Plane {
            w: img.width() as usize,
            h: img.height() as usize,
            data: img.as_raw().iter().map(|&v| v as f32).collect(),
        }
    }

    #[inline]
    fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.w + x]
    }

    /// Bilinear sample; `None` outside.
    fn sample(&self, x: f32, y: f32) -> Option<f32> {
        if x < 0.0 || y < 0.0 || x >= (self.w - 1) as f32 || y >= (self.h - 1) as f32 {
            return None;
        }
        let (x0, y0) = (x as usize, y as usize);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let a = self.at(x0, y0) * (1.0 - fx) + self.at(x0 + 1, y0) * fx;
        let b = self.at(x0, y0 + 1) * (1.0 - fx) + self.at(x0 + 1, y0 + 1) * fx;
        Some(a * (1.0 - fy) + b * fy)
    }

    /// Separable Gaussian blur; rows are padded once with their edge values so the inner
    /// loops run without bounds clamping (and vectorise).
    #[inline(always)]
    fn blur(&self, sigma: f32) -> Plane {
        let r = (3.0 * sigma).ceil() as usize;
        let k: Vec<f32> = (0..=2 * r)
            .map(|i| (-((i as f32 - r as f32).powi(2)) / (2.0 * sigma * sigma)).exp())
            .collect();
        let sum: f32 = k.iter().sum();
        let k: Vec<f32> = k.iter().map(|v| v / sum).collect();
        let (w, h) = (self.w, self.h);
        let mut tmp = scratch::take(w * h);
        let mut padded = vec![0.0f32; w + 2 * r];
        for y in 0..h {
            let row = &self.data[y * w..(y + 1) * w];
            padded[..r].fill(row[0]);
            padded[r..r + w].copy_from_slice(row);
            padded[r + w..].fill(row[w - 1]);
            let out = &mut tmp[y * w..(y + 1) * w];
            for (t, &kv) in k.iter().enumerate() {
                for (o, &v) in out.iter_mut().zip(&padded[t..t + w]) {
                    *o += v * kv;
                }
            }
        }
        // Row by row, each output row summing its 2r + 1 source rows while they are in cache.
        let mut out = scratch::take(w * h);
        for y in 0..h {
            let dst = &mut out[y * w..(y + 1) * w];
            for (t, &kv) in k.iter().enumerate() {
                let yy = (y + t).saturating_sub(r).min(h - 1);
                for (d, &v) in dst.iter_mut().zip(&tmp[yy * w..(yy + 1) * w]) {
                    *d += v * kv;
                }
            }
        }
        scratch::give(tmp);
        Plane { w, h, data: out }
    }

    /// Half resolution straight from the 8-bit image, each pixel the mean of a 2×2 block.
    #[inline(always)]
    fn downsample2(img: &GrayImage) -> Plane {
        let (sw, w, h) = (
            img.width() as usize,
            img.width() as usize / 2,
            img.height() as usize / 2,
        );
        let src = img.as_raw();
        let mut data = scratch::take(w * h);
        for y in 0..h {
            let (r0, r1) = (
                &src[2 * y * sw..(2 * y + 1) * sw],
                &src[(2 * y + 1) * sw..(2 * y + 2) * sw],
            );
            for (x, d) in data[y * w..(y + 1) * w].iter_mut().enumerate() {
                *d = 0.25
                    * (r0[2 * x] as f32 + r0[2 * x + 1] as f32 + r1[2 * x] as f32 + r1[2 * x + 1] as f32);
            }
        }
        Plane { w, h, data }
    }
}

/// The smoothed image the coarse stages work on, at 1/`scale` of full resolution, addressed
/// in full-resolution pixel coordinates.
struct Coarse {
    plane: Plane,
    scale: f64,
}

impl Coarse {
    fn sample(&self, x: f64, y: f64) -> Option<f32> {
        let s = self.scale;
        self.plane
            .sample(((x + 0.5) / s - 0.5) as f32, ((y + 0.5) / s - 0.5) as f32)
    }
}

/// A corner candidate that passed the ring test.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    p: Vector2<f64>,
    /// The two edge directions (unit, unsigned).
    edges: [Vector2<f64>; 2],
}

/// Detect the board in `img`.
pub fn detect_corners(img: &GrayImage, params: &CornerParams) -> Result<BoardDetection, BoardError> {
    if img.width() < 16 || img.height() < 16 {
        return Err(BoardError::NotFound {
            candidates: 0,
            largest: 0,
            need: params.min_corners,
        });
    }
    let (coarse, raw) = coarse_stage(img, params);
    let n_raw = raw.len();
    // The ring test is cheap and rejects most candidates: run it first, refine the rest.
    let mut cands: Vec<Candidate> = raw
        .into_iter()
        .filter(|p| ring(&coarse, *p, params).is_some())
        .filter_map(|p| {
            let p = refine(img, p, REFINE_HALF)?;
            ring(&coarse, p, params).map(|edges| Candidate { p, edges })
        })
        .collect();
    // Refinement can pull two candidates onto one corner.
    dedupe(&mut cands, 3.0);
    let grid = best_grid(&cands, &coarse, params);
    let largest = grid.len();
    if largest < params.min_corners {
        return Err(BoardError::NotFound {
            candidates: n_raw,
            largest,
            need: params.min_corners,
        });
    }
    normalise(grid)
}

/// Downsample, blur, saddle response: the whole-image work, compiled a second time for CPUs
/// with AVX2 and FMA (twice the lanes) and picked at run time; results are identical.
fn coarse_stage(img: &GrayImage, params: &CornerParams) -> (Coarse, Vec<Vector2<f64>>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has just been checked for AVX2 and FMA.
        return unsafe { coarse_stage_avx2(img, params) };
    }
    coarse_stage_portable(img, params)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn coarse_stage_avx2(img: &GrayImage, params: &CornerParams) -> (Coarse, Vec<Vector2<f64>>) {
    coarse_stage_portable(img, params)
}

#[inline(always)]
fn coarse_stage_portable(img: &GrayImage, params: &CornerParams) -> (Coarse, Vec<Vector2<f64>>) {
    // Corners are large features: find them at half resolution (a quarter of the work), refine
    // them at full resolution on the 8-bit image itself.
    let scale = if img.width().min(img.height()) >= 480 {
        2.0
    } else {
        1.0
    };
    let coarse_plane = if scale > 1.0 {
        Plane::downsample2(img)
    } else {
        Plane::from_gray(img)
    };
    let coarse = Coarse {
        plane: coarse_plane.blur(params.sigma / scale as f32),
        scale,
    };
    let raw: Vec<Vector2<f64>> = saddles(&coarse.plane, params)
        .into_iter()
        .map(|p| (p.add_scalar(0.5)) * scale - Vector2::repeat(0.5))
        .collect();
    (coarse, raw)
}

/// Local maxima of −det H above the threshold.
#[inline(always)]
fn saddles(s: &Plane, params: &CornerParams) -> Vec<Vector2<f64>> {
    let (w, h) = (s.w, s.h);
    let mut resp = scratch::take(w * h);
    let mut max = 0.0f32;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let c = s.at(x, y);
            let ixx = s.at(x + 1, y) - 2.0 * c + s.at(x - 1, y);
            let iyy = s.at(x, y + 1) - 2.0 * c + s.at(x, y - 1);
            let ixy =
                (s.at(x + 1, y + 1) - s.at(x + 1, y - 1) - s.at(x - 1, y + 1) + s.at(x - 1, y - 1)) / 4.0;
            let v = ixy * ixy - ixx * iyy;
            resp[y * w + x] = v;
            max = max.max(v);
        }
    }
    let thresh = max * params.min_response;
    let r = 3usize;
    let mut out = Vec::new();
    for y in r..h - r {
        for x in r..w - r {
            let v = resp[y * w + x];
            if v <= thresh {
                continue;
            }
            // Most pixels above the threshold sit on a peak's flank: the 3×3 check ends them.
            let around = [
                y * w + x - w - 1,
                y * w + x - w,
                y * w + x - w + 1,
                y * w + x - 1,
                y * w + x + 1,
                y * w + x + w - 1,
                y * w + x + w,
                y * w + x + w + 1,
            ];
            if around.iter().any(|&k| resp[k] > v) {
                continue;
            }
            let mut is_max = true;
            'win: for yy in y - r..=y + r {
                for xx in x - r..=x + r {
                    let o = resp[yy * w + xx];
                    if o > v || (o == v && (yy, xx) < (y, x)) {
                        is_max = false;
                        break 'win;
                    }
                }
            }
            if is_max {
                out.push(Vector2::new(x as f64, y as f64));
            }
        }
    }
    scratch::give(resp);
    out
}

/// Half-width of the refinement window (px).
const REFINE_HALF: i32 = 7;

/// Gaussian weights along one axis of the window, centred on the current estimate's
/// sub-pixel offset `o` from the window's central pixel (centring them on the rounded pixel
/// instead biases the answer by a few hundredths of a pixel).
fn axis_weights(half: i32, o: f64, out: &mut [f64]) {
    for (k, w) in out.iter_mut().enumerate() {
        let d = k as f64 - half as f64 - o;
        *w = (-(d * d) / (half as f64 * half as f64)).exp();
    }
}

/// Sub-pixel corner: the point p with every gradient g at q in the window orthogonal to q − p,
/// solved in least squares: p = (Σ w g gᵀ)⁻¹ Σ w g gᵀ q, iterated as the window follows p.
fn refine(img: &GrayImage, start: Vector2<f64>, half: i32) -> Option<Vector2<f64>> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let px = img.as_raw();
    let at = |x: usize, y: usize| px[y * w + x] as f64;
    let mut p = start;
    let n = (2 * half + 1) as usize;
    let (mut wx, mut wy) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..8 {
        let (cx, cy) = (p.x.round() as i64, p.y.round() as i64);
        if cx - (half as i64) < 1
            || cy - (half as i64) < 1
            || cx + half as i64 >= w as i64 - 1
            || cy + half as i64 >= h as i64 - 1
        {
            return None;
        }
        axis_weights(half, p.x - cx as f64, &mut wx);
        axis_weights(half, p.y - cy as f64, &mut wy);
        let mut a = Matrix2::<f64>::zeros();
        let mut b = Vector2::<f64>::zeros();
        for dy in -half..=half {
            for dx in -half..=half {
                let (x, y) = ((cx + dx as i64) as usize, (cy + dy as i64) as usize);
                let g1 = (at(x + 1, y) - at(x - 1, y)) * 0.5;
                let g2 = (at(x, y + 1) - at(x, y - 1)) * 0.5;
                let wgt = wx[(dx + half) as usize] * wy[(dy + half) as usize];
                let (gxx, gxy, gyy) = (g1 * g1 * wgt, g1 * g2 * wgt, g2 * g2 * wgt);
                a += Matrix2::new(gxx, gxy, gxy, gyy);
                b += Vector2::new(gxx * x as f64 + gxy * y as f64, gxy * x as f64 + gyy * y as f64);
            }
        }
        let next = a.try_inverse()? * b;
        let moved = (next - p).norm();
        if moved > half as f64 {
            return None;
        }
        p = next;
        if moved < 0.005 {
            break;
        }
    }
    ((p - start).norm() <= half as f64 + 1.0).then_some(p)
}

/// The ring test: four crossings in two opposite pairs; returns the two edge directions.
fn ring(img: &Coarse, p: Vector2<f64>, params: &CornerParams) -> Option<[Vector2<f64>; 2]> {
    const N: usize = 48;
    // Unit circle directions, computed once: trigonometry per sample would dominate the test.
    static CIRCLE: std::sync::OnceLock<[(f64, f64); N]> = std::sync::OnceLock::new();
    let circle = CIRCLE.get_or_init(|| {
        std::array::from_fn(|k| {
            let a = k as f64 * std::f64::consts::TAU / N as f64;
            (a.cos(), a.sin())
        })
    });
    let r = params.ring_radius as f64;
    let mut v = [0.0f32; N];
    for (s, (c, sn)) in v.iter_mut().zip(circle) {
        *s = img.sample(p.x + r * c, p.y + r * sn)?;
    }
    let (min, max) = v
        .iter()
        .fold((f32::MAX, f32::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
    if max - min < params.min_contrast {
        return None;
    }
    let mid = (min + max) / 2.0;
    let mut crossings = Vec::with_capacity(4);
    for k in 0..N {
        let (a, b) = (v[k] - mid, v[(k + 1) % N] - mid);
        if (a < 0.0) != (b < 0.0) {
            let frac = a / (a - b);
            crossings.push((k as f32 + frac) * std::f32::consts::TAU / N as f32);
        }
    }
    if crossings.len() != 4 {
        return None;
    }
    // Both sectors of each colour must be substantial (an X, not a T or a blob edge).
    let widths: Vec<f32> = (0..4)
        .map(|k| (crossings[(k + 1) % 4] - crossings[k]).rem_euclid(std::f32::consts::TAU))
        .collect();
    if widths.iter().any(|&w| w < 0.35) {
        return None;
    }
    let pi = std::f32::consts::PI;
    let opposite = |a: f32, b: f32| ((b - a).rem_euclid(std::f32::consts::TAU) - pi).abs();
    if opposite(crossings[0], crossings[2]) > 0.6 || opposite(crossings[1], crossings[3]) > 0.6 {
        return None;
    }
    let dir = |a: f32, b: f32| {
        // Average of direction a and the reverse of direction b.
        let (x, y) = (a.cos() - b.cos(), a.sin() - b.sin());
        Vector2::new(x as f64, y as f64).normalize()
    };
    Some([dir(crossings[0], crossings[2]), dir(crossings[1], crossings[3])])
}

fn dedupe(c: &mut Vec<Candidate>, min_dist: f64) {
    let mut keep: Vec<Candidate> = Vec::with_capacity(c.len());
    for cand in c.drain(..) {
        if keep.iter().all(|k| (k.p - cand.p).norm() >= min_dist) {
            keep.push(cand);
        }
    }
    *c = keep;
}

/// A grid node: candidate index, grid index, its signed axes, and spacing along each.
#[derive(Debug, Clone, Copy)]
struct Node {
    cand: usize,
    i: i32,
    j: i32,
    ex: Vector2<f64>,
    ey: Vector2<f64>,
    sx: Option<f64>,
    sy: Option<f64>,
}

/// Whether the square in the quadrant between +ex and +ey is darker than the next one.
fn quadrant_dark(img: &Coarse, p: Vector2<f64>, ex: Vector2<f64>, ey: Vector2<f64>, r: f64) -> Option<bool> {
    let a = p + (ex + ey).normalize() * r;
    let b = p + (ex - ey).normalize() * r;
    Some(img.sample(a.x, a.y)? < img.sample(b.x, b.y)?)
}

fn best_grid(c: &[Candidate], img: &Coarse, params: &CornerParams) -> Vec<(i32, i32, Vector2<f64>, bool)> {
    let mut best: Vec<Node> = Vec::new();
    let mut tried = vec![false; c.len()];
    // Seeds in order of how many candidates are close around them (board centre first).
    let mut order: Vec<usize> = (0..c.len()).collect();
    let crowd = |k: usize| c.iter().filter(|o| (o.p - c[k].p).norm() < 120.0).count();
    order.sort_by_key(|&k| std::cmp::Reverse(crowd(k)));
    for &seed in &order {
        if tried[seed] {
            continue;
        }
        let grid = grow(c, seed, img, params);
        for n in &grid {
            tried[n.cand] = true;
        }
        if grid.len() > best.len() {
            best = grid;
        }
        if best.len() * 2 > c.len() {
            break;
        }
    }
    let r = params.ring_radius as f64;
    best.iter()
        .map(|n| {
            (
                n.i,
                n.j,
                c[n.cand].p,
                quadrant_dark(img, c[n.cand].p, n.ex, n.ey, r).unwrap_or(false),
            )
        })
        .collect()
}

fn grow(c: &[Candidate], seed: usize, img: &Coarse, params: &CornerParams) -> Vec<Node> {
    use std::collections::{HashMap, VecDeque};
    let r = params.ring_radius as f64;
    let mut at: HashMap<(i32, i32), usize> = HashMap::new();
    let mut taken: HashMap<usize, (i32, i32)> = HashMap::new();
    let mut nodes: Vec<Node> = Vec::new();
    let [e1, e2] = c[seed].edges;
    nodes.push(Node {
        cand: seed,
        i: 0,
        j: 0,
        ex: e1,
        ey: e2,
        sx: None,
        sy: None,
    });
    at.insert((0, 0), 0);
    taken.insert(seed, (0, 0));
    let mut queue = VecDeque::from([0usize]);
    while let Some(k) = queue.pop_front() {
        let n = nodes[k];
        let p = c[n.cand].p;
        let Some(dark) = quadrant_dark(img, p, n.ex, n.ey, r) else {
            continue;
        };
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let key = (n.i + di, n.j + dj);
            if at.contains_key(&key) {
                continue;
            }
            let (axis, other, spacing) = if di != 0 {
                (n.ex * di as f64, n.ey, n.sx)
            } else {
                (n.ey * dj as f64, n.ex, n.sy)
            };
            // Nearest candidate in a cone along the edge, at the expected spacing when known.
            let mut pick: Option<(usize, f64)> = None;
            for (q, cand) in c.iter().enumerate() {
                if q == n.cand || taken.contains_key(&q) {
                    continue;
                }
                let d = cand.p - p;
                let dist = d.norm();
                if dist < 2.0 * r || dist > 250.0 {
                    continue;
                }
                let cos = d.dot(&axis) / dist;
                if cos < 0.92 {
                    continue;
                }
                // At the expected spacing; before it is known along this axis, near the spacing
                // along the other one (squares are square, foreshortened by at most ~2×).
                // Without this a step could leap over a hidden corner to the next one.
                match (spacing, if di != 0 { n.sy } else { n.sx }) {
                    (Some(s), _) if (dist - s).abs() > 0.3 * s => continue,
                    (None, Some(o)) if dist < 0.5 * o || dist > 1.6 * o => continue,
                    _ => {}
                }
                // The neighbour must have an edge along the step.
                let along = cand
                    .edges
                    .iter()
                    .map(|e| (e.dot(&d) / dist).abs())
                    .fold(0.0, f64::max);
                if along < 0.9 {
                    continue;
                }
                let score = dist * (2.0 - cos);
                if pick.is_none_or(|(_, s)| score < s) {
                    pick = Some((q, score));
                }
            }
            let Some((q, _)) = pick else { continue };
            let cand = c[q];
            let d = cand.p - p;
            let dist = d.norm();
            let dirn = d / dist;
            // Sign the neighbour's edges to agree with ours.
            let (ea, eb) = if cand.edges[0].dot(&dirn).abs() > cand.edges[1].dot(&dirn).abs() {
                (cand.edges[0], cand.edges[1])
            } else {
                (cand.edges[1], cand.edges[0])
            };
            let ea = if ea.dot(&axis) < 0.0 { -ea } else { ea };
            let eb = if eb.dot(&other) < 0.0 { -eb } else { eb };
            let (ex, ey) = if di != 0 {
                (ea * di as f64, eb)
            } else {
                (eb, ea * dj as f64)
            };
            // Squares alternate: the neighbour's (+x, +y) quadrant has the other colour.
            match quadrant_dark(img, cand.p, ex, ey, r) {
                Some(d2) if d2 != dark => {}
                _ => continue,
            }
            let (sx, sy) = if di != 0 {
                (Some(dist), n.sy.or(n.sx))
            } else {
                (n.sx.or(n.sy), Some(dist))
            };
            nodes.push(Node {
                cand: q,
                i: key.0,
                j: key.1,
                ex,
                ey,
                sx,
                sy,
            });
            at.insert(key, nodes.len() - 1);
            taken.insert(q, key);
            if di != 0 {
                nodes[k].sx.get_or_insert(dist);
            } else {
                nodes[k].sy.get_or_insert(dist);
            }
            queue.push_back(nodes.len() - 1);
        }
    }
    nodes
}

/// Indices from 0, x along the longer side, right-handed, dark origin square when decidable.
fn normalise(grid: Vec<(i32, i32, Vector2<f64>, bool)>) -> Result<BoardDetection, BoardError> {
    let (min_i, min_j) = grid
        .iter()
        .fold((i32::MAX, i32::MAX), |(a, b), g| (a.min(g.0), b.min(g.1)));
    let mut g: Vec<(i32, i32, Vector2<f64>, bool)> = grid
        .into_iter()
        .map(|(i, j, p, d)| (i - min_i, j - min_j, p, d))
        .collect();
    let extent =
        |g: &[(i32, i32, Vector2<f64>, bool)]| g.iter().fold((0, 0), |(a, b), x| (a.max(x.0), b.max(x.1)));
    let (mut mi, mut mj) = extent(&g);
    if mi < mj {
        for x in g.iter_mut() {
            (x.0, x.1) = (x.1, x.0);
            // Swapping axes swaps the quadrant's sides: (+y, +x) is the same square.
        }
        (mi, mj) = (mj, mi);
    }
    // Image directions of +x and +y, averaged over neighbours.
    let lookup: std::collections::HashMap<(i32, i32), Vector2<f64>> =
        g.iter().map(|x| ((x.0, x.1), x.2)).collect();
    let (mut dx, mut dy) = (Vector2::zeros(), Vector2::zeros());
    for x in &g {
        if let Some(q) = lookup.get(&(x.0 + 1, x.1)) {
            dx += q - x.2;
        }
        if let Some(q) = lookup.get(&(x.0, x.1 + 1)) {
            dy += q - x.2;
        }
    }
    if dx.x * dy.y - dx.y * dy.x < 0.0 {
        // Flip y: the (+x, +y) quadrant becomes (+x, −y), the square's neighbour: colour flips.
        for x in g.iter_mut() {
            x.1 = mj - x.1;
            x.3 = !x.3;
        }
    }
    // Colour of cell (0, 0) by majority: a corner (i, j) whose (+x, +y) square is dark says
    // cell (0, 0) is dark when i + j is even.
    let votes: i32 = g
        .iter()
        .map(|x| if x.3 == ((x.0 + x.1) % 2 == 0) { 1 } else { -1 })
        .sum();
    let (cols, rows) = (mi as usize + 1, mj as usize + 1);
    let ambiguous = (cols + rows) % 2 == 0;
    if votes < 0 && !ambiguous {
        for x in g.iter_mut() {
            (x.0, x.1) = (mi - x.0, mj - x.1);
        }
    }
    let mut corners: Vec<BoardCorner> = g
        .iter()
        .map(|x| BoardCorner {
            index: (x.0 as usize, x.1 as usize),
            pixel: x.2,
        })
        .collect();
    corners.sort_by_key(|c| (c.index.1, c.index.0));
    check_rows(&corners)?;
    prune_off_grid(&mut corners)?;
    Ok(BoardDetection {
        cols,
        rows,
        corners,
        ambiguous_origin: ambiguous,
    })
}

/// Rows and columns must bend smoothly: across the row, the second difference of three
/// neighbours stays small next to the spacing (distortion bends lines gently; a mis-assigned
/// corner kinks them).
fn check_rows(corners: &[BoardCorner]) -> Result<(), BoardError> {
    let at: std::collections::HashMap<(usize, usize), Vector2<f64>> =
        corners.iter().map(|c| (c.index, c.pixel)).collect();
    let (mut bad, mut total) = (0, 0);
    for c in corners {
        let (i, j) = c.index;
        for (a, b) in [
            ((i.wrapping_sub(1), j), (i + 1, j)),
            ((i, j.wrapping_sub(1)), (i, j + 1)),
        ] {
            if let (Some(pa), Some(pb)) = (at.get(&a), at.get(&b)) {
                total += 1;
                // Only the offset across the row is a kink: along it, perspective
                // foreshortening legitimately makes neighbouring steps differ.
                let second = pa + pb - c.pixel * 2.0;
                let along = (pb - pa).normalize();
                let across = (second - along * second.dot(&along)).norm();
                if across > 0.25 * (pb - pa).norm() / 2.0 {
                    bad += 1;
                }
            }
        }
    }
    if total > 0 && bad * 10 > total {
        return Err(BoardError::Inconsistent(format!(
            "{bad} of {total} corner triples kink (rows drifting)"
        )));
    }
    Ok(())
}

/// The grid index → pixel map of a real board is smooth even through a strong lens: a cubic
/// in (i, j) follows it to a pixel or two. Corners far off the fitted surface carry a wrong
/// index (a step that went astray around an occluder); drop them, refit, and give up on the
/// view when too many go.
fn prune_off_grid(corners: &mut Vec<BoardCorner>) -> Result<(), BoardError> {
    let basis = |i: f64, j: f64| {
        [
            1.0,
            i,
            j,
            i * i,
            i * j,
            j * j,
            i * i * i,
            i * i * j,
            i * j * j,
            j * j * j,
        ]
    };
    let original = corners.len();
    for _ in 0..4 {
        if corners.len() < 16 {
            return Ok(());
        }
        let a = nalgebra::DMatrix::from_fn(corners.len(), 10, |r, c| {
            let (i, j) = corners[r].index;
            basis(i as f64, j as f64)[c]
        });
        let bx = nalgebra::DVector::from_iterator(corners.len(), corners.iter().map(|c| c.pixel.x));
        let by = nalgebra::DVector::from_iterator(corners.len(), corners.iter().map(|c| c.pixel.y));
        let svd = a.clone().svd(true, true);
        let (Ok(cx), Ok(cy)) = (svd.solve(&bx, 1e-9), svd.solve(&by, 1e-9)) else {
            return Ok(());
        };
        let (px, py) = (&a * cx, &a * cy);
        let resid: Vec<f64> = (0..corners.len())
            .map(|r| (px[r] - bx[r]).hypot(py[r] - by[r]))
            .collect();
        // Spacing scale from the fitted surface's derivative is overkill: the median distance
        // of neighbours in the grid does.
        let mut steps: Vec<f64> = Vec::new();
        let at: std::collections::HashMap<(usize, usize), Vector2<f64>> =
            corners.iter().map(|c| (c.index, c.pixel)).collect();
        for c in corners.iter() {
            if let Some(q) = at.get(&(c.index.0 + 1, c.index.1)) {
                steps.push((q - c.pixel).norm());
            }
        }
        steps.sort_by(f64::total_cmp);
        let spacing = steps.get(steps.len() / 2).copied().unwrap_or(50.0);
        let limit = 0.2 * spacing;
        let worst = resid.iter().cloned().fold(0.0, f64::max);
        if worst <= limit {
            break;
        }
        // Drop the worst few at a time: one bad corner drags the fit towards itself.
        let cut = worst.max(limit) * 0.7;
        let mut k = 0;
        corners.retain(|_| {
            let keep = resid[k] <= cut.max(limit);
            k += 1;
            keep
        });
    }
    if corners.len() * 10 < original * 7 {
        return Err(BoardError::Inconsistent(format!(
            "only {} of {original} corners lie on one smooth grid",
            corners.len()
        )));
    }
    Ok(())
}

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

mod grid;
mod planes;
mod refine;
mod ring;
mod saddles;

use image::GrayImage;
use nalgebra::Vector2;

use grid::{GridCorner, grids, normalise};
use refine::{REFINE_HALF, refine};
use ring::ring;
use saddles::coarse_stage;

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
    /// Grid index (x, y) of the inner corner.
    pub index: (usize, usize),
    /// Where it is (sub-pixel).
    pub pixel: Vector2<f64>,
}

/// A detected board.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardDetection {
    /// Extent of the grid found: inner corners along x and y (x the longer).
    pub cols: usize,
    /// Inner corners along y.
    pub rows: usize,
    /// Every corner found, row by row.
    pub corners: Vec<BoardCorner>,
    /// The grid's shape could not tell the origin from the opposite corner.
    pub ambiguous_origin: bool,
}

/// Why no board was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoardError {
    #[error(
        "no checkerboard found ({candidates} corner candidates, largest grid {largest} corners, {need} needed)"
    )]
    /// No grid of enough corners.
    NotFound {
        /// Saddle-point candidates found.
        candidates: usize,
        /// Corners in the largest grid grown.
        largest: usize,
        /// Corners a board needs.
        need: usize,
    },
    /// A grid was grown, but it is not a board's (kinked rows, off a smooth grid).
    #[error("inconsistent grid: {0}")]
    Inconsistent(String),
}

/// A corner candidate that passed the ring test.
#[derive(Debug, Clone, Copy)]
pub(super) struct Candidate {
    p: Vector2<f64>,
    /// The two edge directions (unit, unsigned).
    edges: [Vector2<f64>; 2],
}

/// Detect the board in `img`.
///
/// A large frame is searched at its own resolution and at a half and a third of it: the
/// detector's blur and ring fit squares of 15–120 px, and at 1080p a board close to the lens has
/// larger ones, blurred edges and strong bending, which a coarser scale sees as the 800-wide
/// view does. The grid with the most corners wins (the finer scale on a tie); its corners are
/// refined again in the full frame. A grid found whole at full resolution (every corner of its
/// extent) is kept without the coarser searches.
pub fn detect_corners(img: &GrayImage, params: &CornerParams) -> Result<BoardDetection, BoardError> {
    let mut best = detect_at_scale(img, params);
    for k in [2u32, 3] {
        let whole = best.as_ref().is_ok_and(|b| b.corners.len() == b.cols * b.rows);
        if whole || img.width() < COARSER_SCALES_FROM_PX * k / 2 {
            break;
        }
        // `thumbnail` averages the pixels each output pixel covers, in integers: a tenth of a
        // filtered resize's time, and an area average is what a coarser sensor would see.
        let small = image::imageops::thumbnail(img, img.width() / k, img.height() / k);
        let Ok(found) = detect_at_scale(&small, params) else {
            continue;
        };
        let more = match &best {
            Ok(b) => found.corners.len() > b.corners.len(),
            Err(_) => true,
        };
        if more {
            best = Ok(to_full_frame(img, found, k));
        }
    }
    best
}

/// Frames at least this wide (px) are searched at a half of their resolution too, and those
/// half as wide again at a third.
const COARSER_SCALES_FROM_PX: u32 = 1200;

/// A detection in a frame scaled down `k` times, in the full frame's pixels: each corner mapped
/// back (pixel centres at integers in both) and refined there with a window `k` times as wide;
/// one the refinement loses keeps its mapped place.
fn to_full_frame(img: &GrayImage, mut found: BoardDetection, k: u32) -> BoardDetection {
    let k = f64::from(k);
    let half = ((REFINE_HALF as f64 * k).round() as i32).min(MAX_REFINE_HALF);
    for c in &mut found.corners {
        let mapped = (c.pixel + Vector2::new(0.5, 0.5)) * k - Vector2::new(0.5, 0.5);
        c.pixel = refine(img, mapped, half, FIRST_REFINE_ITERATIONS)
            .filter(|p| (p - mapped).norm() <= k)
            .unwrap_or(mapped);
    }
    found
}

/// Detect the board in `img` at its own resolution.
fn detect_at_scale(img: &GrayImage, params: &CornerParams) -> Result<BoardDetection, BoardError> {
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
            let p = refine(img, p, REFINE_HALF, FIRST_REFINE_ITERATIONS)?;
            ring(&coarse, p, params).map(|edges| Candidate { p, edges })
        })
        .collect();
    // Refinement can pull two candidates onto one corner.
    dedupe(&mut cands, 3.0);
    let (grids, largest) = grids(&cands, &coarse, params);
    let mut refused = None;
    for grid in grids {
        match normalise(refine_at_scale(img, grid)) {
            Ok(board) => return Ok(board),
            Err(e) => {
                refused.get_or_insert(e);
            }
        }
    }
    Err(refused.unwrap_or(BoardError::NotFound {
        candidates: n_raw,
        largest,
        need: params.min_corners,
    }))
}

/// Iterations of the first refinement, from the saddle's pixel.
const FIRST_REFINE_ITERATIONS: usize = 8;
/// Iterations of the second refinement: it starts on the corner, and two already settle it.
const SCALED_REFINE_ITERATIONS: usize = 3;
/// Largest refinement window half-width at the squares' scale (px).
const MAX_REFINE_HALF: i32 = 24;
/// Squares at least this large (spacing to the nearest neighbour, px) get the second, wider
/// refinement. Smaller ones keep the first pass's corners: on the real 800×600 photos, with
/// their strong fisheye bending the edges within a wider window, it raised the calibration's
/// RMS by 3–13 % (a quarter to a sixth of the spacing tried).
const LARGE_SQUARE_PX: f64 = 64.0;

/// The grid's corners refined again with a window scaled to the squares found (a quarter of
/// the spacing to the nearest grid neighbour on each side) where they are large: on
/// large squares the first pass's fixed 15 px window sees little of the four edges through a
/// defocused corner, and noise moves it by a pixel; a wider one averages that out. A corner the
/// wider window would move by more than 2 px (another edge in reach) keeps its first answer.
fn refine_at_scale(img: &GrayImage, grid: Vec<GridCorner>) -> Vec<GridCorner> {
    let at: std::collections::HashMap<(i32, i32), Vector2<f64>> =
        grid.iter().map(|&(i, j, p, _)| ((i, j), p)).collect();
    grid.iter()
        .map(|&(i, j, p, dark)| {
            let spacing = [(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .filter_map(|(di, dj)| at.get(&(i + di, j + dj)))
                .map(|q| (q - p).norm())
                .fold(f64::INFINITY, f64::min);
            let half = if spacing >= LARGE_SQUARE_PX {
                ((spacing / 4.0).floor() as i32).clamp(REFINE_HALF, MAX_REFINE_HALF)
            } else {
                REFINE_HALF
            };
            let refined = (half > REFINE_HALF)
                .then(|| refine(img, p, half, SCALED_REFINE_ITERATIONS))
                .flatten()
                .filter(|q| (q - p).norm() <= 2.0);
            (i, j, refined.unwrap_or(p), dark)
        })
        .collect()
}

pub(super) fn dedupe(c: &mut Vec<Candidate>, min_dist: f64) {
    let mut keep: Vec<Candidate> = Vec::with_capacity(c.len());
    for cand in c.drain(..) {
        if keep.iter().all(|k| (k.p - cand.p).norm() >= min_dist) {
            keep.push(cand);
        }
    }
    *c = keep;
}

/// A board seen head-on, with its corners' exact pixels: the fixture of every stage's tests.
#[cfg(test)]
pub(super) mod fixture {
    use image::GrayImage;
    use nalgebra::{Vector2, Vector3};

    use crate::board::Board;
    use crate::geometry::pose_from;
    use crate::model::{Camera, Distortion};

    /// Each corner's grid index and exact pixel.
    pub type Truth = Vec<((usize, usize), Vector2<f64>)>;

    /// 8 × 5 inner corners of 25 mm, 400 mm in front of a 640 × 480 pinhole (31 px squares),
    /// turned a little about the optical axis.
    pub fn view() -> (GrayImage, Truth) {
        let board = Board {
            cols: 8,
            rows: 5,
            square_mm: 25.0,
        };
        let camera = Camera {
            image_size: [640, 480],
            fx: 500.0,
            fy: 500.0,
            cx: 320.3,
            cy: 240.7,
            distortion: Distortion::none_pinhole(),
        };
        let rotation = Vector3::new(0.0, 0.0, 0.1);
        let centre = Vector3::new(87.5, 50.0, 0.0);
        let pose = pose_from(
            &rotation,
            &(Vector3::new(0.0, 0.0, 400.0) - nalgebra::Rotation3::new(rotation) * centre),
        );
        (
            board.render(&camera, &pose, 30, 220, 120),
            board.project_corners(&camera, &pose),
        )
    }
}

//! Calibration at the console: photos taken from the live camera (each searched for the board,
//! kept with the coverage of the image so far, saved as numbered PNGs when a folder is given),
//! the intrinsics solved from them, the extrinsics from the board lying on the table, and the
//! board's own frame drawn on the live picture (corner (0, 0), its axes, the corners
//! board-to-robot steps through).

use std::path::PathBuf;

use hephaestus_bench::{Calibration, Intrinsics};
use hephaestus_camera::{
    Board, BoardPose, Camera, Coverage, Distortion, Photo, PhotoOptions, WorkspaceGeometry, calibrate_photos,
    find_board, whole_board_pose,
};
use nalgebra::{Vector2, Vector3};
use serde::Serialize;

use crate::error::ApiError;
use crate::wire::{
    BoardReply, CalibrationReply, CameraSummary, Captured, CornerView, LensModel, PhotoView, Shot, Solved,
    ViewError,
};

/// The photos so far and what was solved from them.
#[derive(Default)]
pub(crate) struct Calibrating {
    photos: Vec<Photo>,
    coverage: Coverage,
    /// Where photos are saved (`photo-NNN.png`), when anywhere.
    dir: Option<PathBuf>,
    intrinsics: Option<Intrinsics>,
    /// The camera in use (loaded, or solved here) and the board's pose from its mount.
    camera: Option<Camera>,
    pose: Option<(BoardPose, f64)>,
}

/// A board as found in a frame, for the live picture.
#[derive(Debug, Serialize)]
pub(crate) struct Found {
    /// Inner corners along x and y.
    cols: usize,
    rows: usize,
    /// Every corner (px), row by row, with its grid index.
    corners: Vec<([usize; 2], [f64; 2])>,
}

/// The board of `photo`, or why there is none.
pub(crate) fn found(photo: &Photo) -> (Option<Found>, Option<String>) {
    match &photo.board {
        Ok(b) => (
            Some(Found {
                cols: b.cols,
                rows: b.rows,
                corners: b
                    .corners
                    .iter()
                    .map(|c| ([c.index.0, c.index.1], [c.pixel.x, c.pixel.y]))
                    .collect(),
            }),
            None,
        ),
        Err(miss) => (None, Some(miss.to_string())),
    }
}

/// The four outer corners of a found board (px), in order round it.
fn outline(photo: &Photo) -> Vec<[f64; 2]> {
    let Ok(b) = &photo.board else { return Vec::new() };
    let at = |i: usize, j: usize| {
        b.corners
            .iter()
            .find(|c| c.index == (i, j))
            .map(|c| [c.pixel.x, c.pixel.y])
    };
    let (c, r) = (b.cols.saturating_sub(1), b.rows.saturating_sub(1));
    [(0, 0), (c, 0), (c, r), (0, r)]
        .into_iter()
        .filter_map(|(i, j)| at(i, j))
        .collect()
}

impl Calibrating {
    /// Photos to be saved in `dir` (if any), with the loaded `calibration` in use.
    pub(crate) fn new(dir: Option<PathBuf>, calibration: Option<Calibration>) -> Calibrating {
        Calibrating {
            dir,
            camera: calibration.map(|c| c.camera),
            pose: calibration.map(|c| (c.pose, 0.0)),
            ..Default::default()
        }
    }

    /// The calibration a sort needs, once both halves are known.
    pub(crate) fn calibration(&self) -> Option<Calibration> {
        Some(Calibration {
            camera: self.camera?,
            pose: self.pose?.0,
        })
    }

    /// The camera and its pose in use from now on (a calibration made elsewhere, whole).
    pub(crate) fn install(&mut self, calibration: Calibration, rms_px: f64) {
        self.camera = Some(calibration.camera);
        self.pose = Some((calibration.pose, rms_px));
    }

    /// Keep `frame` as the next photo: searched for the board, saved when a folder is set
    /// (never over a photo there).
    pub(crate) fn capture(
        &mut self,
        frame: &image::RgbImage,
        options: &PhotoOptions,
    ) -> Result<Captured, ApiError> {
        let number = self.photos.len() + 1;
        let name = match &self.dir {
            Some(dir) => hephaestus_bench::save_new_photo(dir, frame)?
                .display()
                .to_string(),
            None => format!("photo {number}"),
        };
        let gray = image::DynamicImage::ImageRgb8(frame.clone()).to_luma8();
        let photo = find_board(name, &gray, options);
        if let Ok(b) = &photo.board {
            self.coverage.add(b.corners.iter().map(|c| c.pixel), photo.size);
        }
        let (board, miss) = found(&photo);
        let shot = Shot {
            name: photo.name.clone(),
            board,
            miss,
        };
        self.photos.push(photo);
        Ok(Captured {
            shot,
            photos: self.photos.len(),
            uncovered: self.coverage.uncovered(),
        })
    }

    /// Solve the intrinsics from the photos so far; the pose of the old camera is dropped.
    pub(crate) fn solve(&mut self, square_mm: f64, model: LensModel) -> Result<&Intrinsics, ApiError> {
        let mut options = PhotoOptions::new(square_mm);
        match model {
            LensModel::Pinhole => options.model = Distortion::none_pinhole(),
            LensModel::Fisheye => options.model = Distortion::none_fisheye(),
            LensModel::Auto => options.choose_model = true,
        }
        let fit = calibrate_photos(&self.photos, &options).map_err(ApiError::Photos)?;
        let intrinsics = Intrinsics {
            photos: self.photos.clone(),
            fit,
        };
        self.camera = Some(*intrinsics.camera());
        // A pose from another camera no longer holds.
        self.pose = None;
        Ok(self.intrinsics.insert(intrinsics))
    }

    /// The last solve as the API reports it.
    pub(crate) fn solved(intrinsics: &Intrinsics, square_mm: f64) -> Solved<'_> {
        let view_errors = intrinsics
            .fit
            .view_errors(&intrinsics.photos, square_mm)
            .into_iter()
            .map(|(name, rms_px, used)| ViewError { name, rms_px, used })
            .collect();
        Solved {
            intrinsics,
            text: intrinsics.to_string(),
            view_errors,
            toml: intrinsics.camera().to_toml(),
        }
    }

    /// The board's pose from `frame`, the board lying on the table: its RMS (px) and
    /// `extrinsics.toml`.
    pub(crate) fn extrinsics(
        &mut self,
        frame: &image::RgbImage,
        geometry: &WorkspaceGeometry,
    ) -> Result<(f64, String), ApiError> {
        let Some(camera) = self.camera else {
            return Err(ApiError::Unmet(
                "solve the intrinsics first: the pose needs the camera",
            ));
        };
        let gray = image::DynamicImage::ImageRgb8(frame.clone()).to_luma8();
        let board = printed_board(geometry);
        let options = PhotoOptions::new(geometry.square_mm);
        let (pose, rms) =
            whole_board_pose(&camera, &gray, &board, &options.corners).map_err(ApiError::Pose)?;
        self.pose = Some((pose, rms));
        let extrinsics = hephaestus_camera::Extrinsics::new(&pose, rms);
        Ok((rms, toml_text(&extrinsics)))
    }

    /// The RMS (px) of the pose in use, when solved here.
    pub(crate) fn pose_rms(&self) -> Option<f64> {
        self.pose.map(|p| p.1)
    }

    /// Every photo, the coverage, and what was solved.
    pub(crate) fn view(&self) -> CalibrationReply {
        let photos = self
            .photos
            .iter()
            .map(|p| PhotoView {
                name: p.name.clone(),
                corners: p.board.as_ref().ok().map(|b| b.corners.len()),
                miss: p.board.as_ref().err().map(ToString::to_string),
                outline: outline(p),
            })
            .collect();
        CalibrationReply {
            photos,
            uncovered: self.coverage.uncovered(),
            camera: self.camera.map(|c| CameraSummary {
                fx: c.fx,
                fy: c.fy,
                cx: c.cx,
                cy: c.cy,
                model: c.distortion.name(),
                image_size: c.image_size,
            }),
            extrinsics_rms_px: self.pose_rms(),
            solved: self.intrinsics.as_ref().map(|i| i.to_string()),
        }
    }

    /// Forget the photos (the camera and pose in use stay).
    pub(crate) fn clear(&mut self) {
        self.photos.clear();
        self.coverage = Coverage::default();
        self.intrinsics = None;
    }
}

/// `extrinsics.toml` as `calibrate extrinsics` writes it.
fn toml_text(e: &hephaestus_camera::Extrinsics) -> String {
    toml::to_string(e).unwrap_or_default()
}

/// The printed board, its squares as the configuration measures them.
pub(crate) fn printed_board(geometry: &WorkspaceGeometry) -> Board {
    Board {
        square_mm: geometry.square_mm,
        ..Board::printed()
    }
}

/// The board's frame: corner (0, 0), the ends of its x and y axes three squares out, and the
/// corners board-to-robot steps through, each with where the configured board-to-robot
/// transform puts it; with a calibration, where each is on the live picture (px).
pub(crate) fn board_frame(calibration: Option<&Calibration>, geometry: &WorkspaceGeometry) -> BoardReply {
    let board = printed_board(geometry);
    let pixel = |b: Vector2<f64>| {
        let c = calibration?;
        let p = c.pose * nalgebra::Point3::new(b.x, b.y, 0.0);
        c.camera.project(&p.coords).map(|px| [px.x, px.y])
    };
    let s = geometry.square_mm;
    let corners = ASSISTED_CORNERS
        .into_iter()
        .map(|(i, j)| {
            let b = board.corner(i, j);
            let robot = geometry.board_to_robot.apply(&Vector3::new(b.x, b.y, 0.0));
            CornerView {
                index: [i, j],
                board_mm: [b.x, b.y],
                pixel: pixel(b),
                robot_mm: [robot.x, robot.y, robot.z],
            }
        })
        .collect();
    BoardReply {
        origin: pixel(Vector2::zeros()),
        x_axis: pixel(Vector2::new(3.0 * s, 0.0)),
        y_axis: pixel(Vector2::new(0.0, 3.0 * s)),
        corners,
        touched: Vec::new(),
    }
}

/// The corners the board-to-robot assistant steps through: spread over the printed board as far
/// as the arm reaches (rows 4 and 5 at its ends are beyond it), three not on a line to fix the
/// fit and two more to check it.
pub(crate) const ASSISTED_CORNERS: [(usize, usize); 5] = [(0, 0), (8, 0), (8, 3), (0, 3), (4, 4)];

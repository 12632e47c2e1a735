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
use serde_json::{Value, json};

use crate::ApiError;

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

/// One photo as the page lists it.
#[derive(Serialize)]
struct PhotoView<'a> {
    name: &'a str,
    /// Inner corners found, when the board was.
    corners: Option<usize>,
    /// Why no board was found.
    miss: Option<String>,
    /// The board's corners in the photo (px), for the coverage map.
    outline: Vec<[f64; 2]>,
}

/// A board as found in a frame, for the live picture.
#[derive(Serialize)]
pub(crate) struct Found {
    /// Inner corners along x and y.
    cols: usize,
    rows: usize,
    /// Every corner (px), row by row, with its grid index.
    corners: Vec<([usize; 2], [f64; 2])>,
}

/// The board of `photo`, or why there is none.
pub(crate) fn found(photo: &Photo) -> Result<Found, String> {
    match &photo.board {
        Ok(b) => Ok(Found {
            cols: b.cols,
            rows: b.rows,
            corners: b
                .corners
                .iter()
                .map(|c| ([c.index.0, c.index.1], [c.pixel.x, c.pixel.y]))
                .collect(),
        }),
        Err(miss) => Err(miss.to_string()),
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

    /// Keep `frame` as the next photo: searched for the board, saved when a folder is set.
    pub(crate) fn capture(
        &mut self,
        frame: &image::RgbImage,
        options: &PhotoOptions,
    ) -> Result<Value, ApiError> {
        let number = self.photos.len() + 1;
        let name = match &self.dir {
            Some(dir) => {
                std::fs::create_dir_all(dir)
                    .map_err(|e| ApiError::new(500, &format!("{}: {e}", dir.display())))?;
                let file = hephaestus_bench::photo_file(dir, hephaestus_bench::next_photo_number(dir));
                hephaestus_config::files::save_image(&file, frame)
                    .map_err(|e| ApiError::new(500, &e.to_string()))?;
                file.display().to_string()
            }
            None => format!("photo {number}"),
        };
        let gray = image::DynamicImage::ImageRgb8(frame.clone()).to_luma8();
        let photo = find_board(name, &gray, options);
        if let Ok(b) = &photo.board {
            self.coverage.add(b.corners.iter().map(|c| c.pixel), photo.size);
        }
        let (board, miss) = match found(&photo) {
            Ok(board) => (Some(board), None),
            Err(miss) => (None, Some(miss)),
        };
        let shot = json!({ "name": photo.name, "board": board, "miss": miss });
        self.photos.push(photo);
        Ok(json!({ "shot": shot, "photos": self.photos.len(), "uncovered": self.coverage.uncovered() }))
    }

    /// Solve the intrinsics from the photos so far (`model`: pinhole, fisheye or auto).
    pub(crate) fn solve(&mut self, square_mm: f64, model: &str) -> Result<Value, ApiError> {
        let mut options = PhotoOptions::new(square_mm);
        match model {
            "pinhole" => options.model = Distortion::none_pinhole(),
            "fisheye" => options.model = Distortion::none_fisheye(),
            "auto" => options.choose_model = true,
            other => {
                return Err(ApiError::new(
                    400,
                    &format!("model must be pinhole, fisheye or auto, not `{other}`"),
                ));
            }
        }
        let fit = calibrate_photos(&self.photos, &options).map_err(|e| ApiError::new(409, &e.to_string()))?;
        let intrinsics = Intrinsics {
            photos: self.photos.clone(),
            fit,
        };
        let errors = intrinsics.fit.view_errors(&self.photos, square_mm);
        let mut report = serde_json::to_value(&intrinsics).unwrap_or(Value::Null);
        report["text"] = json!(intrinsics.to_string());
        report["view_errors"] = json!(
            errors
                .iter()
                .map(|(name, rms, used)| json!({ "name": name, "rms_px": rms, "used": used }))
                .collect::<Vec<_>>()
        );
        report["toml"] = json!(intrinsics.camera().to_toml());
        self.camera = Some(*intrinsics.camera());
        // A pose from another camera no longer holds.
        self.pose = None;
        self.intrinsics = Some(intrinsics);
        Ok(report)
    }

    /// The board's pose from `frame`, the board lying on the table.
    pub(crate) fn extrinsics(
        &mut self,
        frame: &image::RgbImage,
        geometry: &WorkspaceGeometry,
    ) -> Result<Value, ApiError> {
        let Some(camera) = self.camera else {
            return Err(ApiError::new(
                409,
                "solve the intrinsics first: the pose needs the camera",
            ));
        };
        let gray = image::DynamicImage::ImageRgb8(frame.clone()).to_luma8();
        let board = printed_board(geometry);
        let options = PhotoOptions::new(geometry.square_mm);
        let (pose, rms) = whole_board_pose(&camera, &gray, &board, &options.corners)
            .map_err(|e| ApiError::new(409, &format!("no board pose in this frame: {e}")))?;
        self.pose = Some((pose, rms));
        let extrinsics = hephaestus_camera::Extrinsics::new(&pose, rms);
        Ok(json!({
            "rms_px": rms,
            "toml": toml_text(&extrinsics),
        }))
    }

    /// Every photo, the coverage, and what was solved.
    pub(crate) fn view(&self) -> Value {
        let photos: Vec<PhotoView> = self
            .photos
            .iter()
            .map(|p| PhotoView {
                name: &p.name,
                corners: p.board.as_ref().ok().map(|b| b.corners.len()),
                miss: p.board.as_ref().err().map(ToString::to_string),
                outline: outline(p),
            })
            .collect();
        json!({
            "photos": photos,
            "uncovered": self.coverage.uncovered(),
            "camera": self.camera.map(|c| json!({
                "fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy,
                "model": c.distortion.name(), "image_size": c.image_size,
            })),
            "extrinsics_rms_px": self.pose.map(|p| p.1),
            "solved": self.intrinsics.as_ref().map(|i| i.to_string()),
        })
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
pub(crate) fn board_frame(calibration: Option<&Calibration>, geometry: &WorkspaceGeometry) -> Value {
    let board = printed_board(geometry);
    let pixel = |b: Vector2<f64>| {
        let c = calibration?;
        let p = c.pose * nalgebra::Point3::new(b.x, b.y, 0.0);
        c.camera.project(&p.coords).map(|px| [px.x, px.y])
    };
    let s = geometry.square_mm;
    let corners: Vec<Value> = ASSISTED_CORNERS
        .into_iter()
        .map(|(i, j)| {
            let b = board.corner(i, j);
            let robot = geometry.board_to_robot.apply(&Vector3::new(b.x, b.y, 0.0));
            json!({
                "index": [i, j],
                "board_mm": [b.x, b.y],
                "pixel": pixel(b),
                "robot_mm": [robot.x, robot.y, robot.z],
            })
        })
        .collect();
    json!({
        "origin": pixel(Vector2::zeros()),
        "x_axis": pixel(Vector2::new(3.0 * s, 0.0)),
        "y_axis": pixel(Vector2::new(0.0, 3.0 * s)),
        "corners": corners,
    })
}

/// The corners the board-to-robot assistant steps through: spread over the printed board as far
/// as the arm reaches (rows 4 and 5 at its ends are beyond it), three not on a line to fix the
/// fit and two more to check it.
pub(crate) const ASSISTED_CORNERS: [(usize, usize); 5] = [(0, 0), (8, 0), (8, 3), (0, 3), (4, 4)];

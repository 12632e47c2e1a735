//! From board photos to a calibrated camera, as one pipeline: find the board in each photo, turn
//! the boards into views, calibrate with outlier rejection, and say what became of each photo.
//! The command line, the examples and the simulator all calibrate through here.

use image::GrayImage;
use nalgebra::Vector2;
use serde::Serialize;

use crate::calibrate::{Calibration, CalibrationError, View, calibrate, calibrate_robust, extrinsics};
use crate::corners::{BoardDetection, BoardError, CornerParams, detect_corners};
use crate::geometry::BoardPose;
use crate::lattice::{Repair, repaired};
use crate::model::Camera;
use crate::model::Distortion;

/// How the photos are read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhotoOptions {
    /// The board's square side (mm).
    pub square_mm: f64,
    /// The lens model to fit (its coefficients are ignored: they start at zero).
    pub model: Distortion,
    /// Pick the model instead: pinhole or fisheye, whichever predicts views it was not fitted
    /// to better (see [`ModelChoice`]); `model` is then ignored.
    pub choose_model: bool,
    /// The largest grid of inner corners (columns, rows; columns the longer) the board has: a
    /// larger one found is a misdetection. `None` accepts any.
    pub max_grid: Option<(usize, usize)>,
    /// The corner detector's settings.
    pub corners: CornerParams,
}

impl PhotoOptions {
    /// A fisheye lens, any grid, the default corner detector.
    pub fn new(square_mm: f64) -> Self {
        PhotoOptions {
            square_mm,
            model: Distortion::none_fisheye(),
            choose_model: false,
            max_grid: None,
            corners: CornerParams::default(),
        }
    }
}

/// Pinhole or fisheye, by held-out error: each model is fitted with a quarter of the views left
/// out in turn, and scored by how well it places the left-out boards (their RMS reprojection
/// error with only their pose fitted). More coefficients always fit the views they were fitted
/// to better; only views left out tell a better lens model from an over-fitted one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelChoice {
    /// The model chosen, its coefficients zero (serialised by name: `pinhole` or `fisheye`).
    #[serde(serialize_with = "model_name")]
    pub chosen: Distortion,
    /// The pinhole model's mean held-out error (px).
    pub pinhole_heldout_px: f64,
    /// The fisheye model's (px).
    pub fisheye_heldout_px: f64,
}

fn model_name<S: serde::Serializer>(model: &Distortion, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(model.name())
}

impl std::fmt::Display for ModelChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (other, mine, theirs) = match self.chosen {
            Distortion::Pinhole { .. } => ("fisheye", self.pinhole_heldout_px, self.fisheye_heldout_px),
            Distortion::Fisheye { .. } => ("pinhole", self.fisheye_heldout_px, self.pinhole_heldout_px),
        };
        write!(
            f,
            "model: {} (error on views left out of the fit {mine:.3} px, {other} {theirs:.3} px)",
            self.chosen.name()
        )
    }
}

/// Folds of the held-out comparison (at most; one view a fold when there are fewer views).
const FOLDS: usize = 4;

/// Compare pinhole and fisheye on `views` (see [`ModelChoice`]); the fisheye is kept on a tie
/// within 2 % (the course's lenses are wide).
pub fn choose_model(views: &[View], image_size: [u32; 2]) -> Result<ModelChoice, CalibrationError> {
    let folds = FOLDS.min(views.len().saturating_sub(3)).max(1);
    let heldout = |model: Distortion| -> Result<f64, CalibrationError> {
        let (mut sum, mut n) = (0.0, 0usize);
        for fold in 0..folds {
            let train: Vec<View> = views
                .iter()
                .enumerate()
                .filter(|(i, _)| i % folds != fold)
                .map(|(_, v)| v.clone())
                .collect();
            let camera = calibrate(&train, image_size, model)?.camera;
            for v in views
                .iter()
                .enumerate()
                .filter(|(i, _)| i % folds == fold)
                .map(|(_, v)| v)
            {
                if let Some((_, rms)) = extrinsics(&camera, v) {
                    sum += rms;
                    n += 1;
                }
            }
        }
        Ok(if n == 0 { f64::INFINITY } else { sum / n as f64 })
    };
    let pinhole = heldout(Distortion::none_pinhole())?;
    let fisheye = heldout(Distortion::none_fisheye())?;
    Ok(ModelChoice {
        chosen: if fisheye <= pinhole * 1.02 {
            Distortion::none_fisheye()
        } else {
            Distortion::none_pinhole()
        },
        pinhole_heldout_px: pinhole,
        fisheye_heldout_px: fisheye,
    })
}

/// One photo's board, or why it has none.
#[derive(Debug, Clone, PartialEq)]
pub struct Photo {
    /// What the caller calls it (a file name).
    pub name: String,
    /// Its size (pixels).
    pub size: [u32; 2],
    /// The board found, or why none was.
    pub board: Result<BoardDetection, BoardMiss>,
}

/// Why a photo gives no board.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BoardMiss {
    /// The detector found none.
    #[error(transparent)]
    NotFound(#[from] BoardError),
    /// It found a grid larger than the board: a misdetection.
    #[error("grid {cols}×{rows} is larger than the board {max_cols}×{max_rows}")]
    LargerThanBoard {
        /// Found.
        cols: usize,
        /// Found.
        rows: usize,
        /// The board's.
        max_cols: usize,
        /// The board's.
        max_rows: usize,
    },
}

/// Find the board in one photo.
pub fn find_board(name: impl Into<String>, image: &GrayImage, options: &PhotoOptions) -> Photo {
    let board = detect_corners(image, &options.corners)
        .map_err(BoardMiss::from)
        .and_then(|d| match options.max_grid {
            Some((max_cols, max_rows)) if d.cols > max_cols || d.rows > max_rows => {
                Err(BoardMiss::LargerThanBoard {
                    cols: d.cols,
                    rows: d.rows,
                    max_cols,
                    max_rows,
                })
            }
            _ => Ok(d),
        });
    Photo {
        name: name.into(),
        size: [image.width(), image.height()],
        board,
    }
}

/// What became of one photo in the calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhotoReport {
    /// Its name.
    pub file: String,
    /// Whether it took part in the final calibration.
    pub used: bool,
    /// The grid of inner corners found (columns, rows).
    pub board: Option<[usize; 2]>,
    /// How many corners were found.
    pub corners: usize,
    /// Its RMS reprojection error under the final camera, when used (px).
    pub rms_px: Option<f64>,
    /// Why it was left out: no board, or its board rejected.
    pub rejected: Option<String>,
    /// What was done to its grid to make it fit one board (rows left out, rows moved back).
    pub repaired: Vec<String>,
}

/// A calibration from photos, with each photo's part in it.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoCalibration {
    /// The camera and its evidence; its views are `used`, in that order.
    pub calibration: Calibration,
    /// Every photo, in the order given.
    pub photos: Vec<PhotoReport>,
    /// The size all photos share.
    pub image_size: [u32; 2],
    /// Which photos (indices into `photos`) the calibration's views are.
    pub used: Vec<usize>,
    /// Photos with a board (indices into `photos`), used or not.
    pub with_board: Vec<usize>,
    /// How the model was chosen, when it was.
    pub model_choice: Option<ModelChoice>,
}

/// Points in an image (px).
pub type Pixels = Vec<Vector2<f64>>;

impl PhotoCalibration {
    /// The photo (an index into `photos`) whose view fits the camera best: the one a report
    /// shows.
    pub fn best_view(&self) -> Option<usize> {
        let view_rms = &self.calibration.view_rms;
        let (k, _) = view_rms.iter().enumerate().min_by(|x, y| x.1.total_cmp(y.1))?;
        self.used.get(k).copied()
    }

    /// Each photo with a board: its name, its error under the final camera (px), and whether
    /// it was used. A rejected view's error is its board's reprojection through the final
    /// camera at its own best pose, so a histogram shows both.
    pub fn view_errors(&self, photos: &[Photo], square_mm: f64) -> Vec<(String, f64, bool)> {
        let camera = &self.calibration.camera;
        self.with_board
            .iter()
            .filter_map(|&i| {
                let (photo, report) = (photos.get(i)?, self.photos.get(i)?);
                let board = fitting_grid(photo)?;
                let e = report.rms_px.or_else(|| {
                    extrinsics(camera, &View::from_detection(&board, square_mm)).map(|(_, e)| e)
                })?;
                Some((photo.name.clone(), e, report.used))
            })
            .collect()
    }

    /// The best view's detected corners and their reprojection through the final camera
    /// (pixels), for a picture of the fit.
    pub fn best_reprojection(&self, photos: &[Photo], square_mm: f64) -> Option<(Pixels, Pixels)> {
        let i = self.best_view()?;
        let k = self.used.iter().position(|&u| u == i)?;
        let view = View::from_detection(&fitting_grid(photos.get(i)?)?, square_mm);
        let pose = self.calibration.poses.get(k)?;
        let camera = &self.calibration.camera;
        let reprojected = view
            .board
            .iter()
            .filter_map(|b| camera.project(&(pose * nalgebra::Point3::new(b.x, b.y, 0.0)).coords))
            .collect();
        Some((view.image, reprojected))
    }
}

/// A photo's grid as the calibration used it: made to fit one board ([`repaired`]).
fn fitting_grid(photo: &Photo) -> Option<BoardDetection> {
    repaired(photo.board.as_ref().ok()?).map(|(d, _)| d)
}

/// Why photos could not calibrate a camera.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PhotoError {
    /// No photos were given.
    #[error("no photos given")]
    Empty,
    /// The photos are not all one size.
    #[error("{name} is {}×{}, the others {}×{}", .size[0], .size[1], .expected[0], .expected[1])]
    SizeMismatch {
        /// The odd photo.
        name: String,
        /// Its size.
        size: [u32; 2],
        /// The first photo's size.
        expected: [u32; 2],
    },
    /// Too few boards, or a degenerate set.
    #[error("{source}: a board was found in {found} of {total} images")]
    Calibration {
        /// What the calibration said.
        #[source]
        source: CalibrationError,
        /// Photos with a board.
        found: usize,
        /// Photos given.
        total: usize,
    },
}

/// Calibrate from `photos` (each from [`find_board`]), rejecting outlying views.
pub fn calibrate_photos(photos: &[Photo], options: &PhotoOptions) -> Result<PhotoCalibration, PhotoError> {
    let image_size = photos.first().ok_or(PhotoError::Empty)?.size;
    if let Some(odd) = photos.iter().find(|p| p.size != image_size) {
        return Err(PhotoError::SizeMismatch {
            name: odd.name.clone(),
            size: odd.size,
            expected: image_size,
        });
    }
    // Each grid made to fit one board first: a row not the board's, or matched a square off,
    // would pull every view's fit (see `lattice`).
    let grids: Vec<Result<(BoardDetection, Repair), String>> = photos
        .iter()
        .map(|p| match &p.board {
            Err(e) => Err(e.to_string()),
            Ok(d) => repaired(d).ok_or_else(|| {
                "its grid's corners fit no one board (too few left on one lattice)".to_owned()
            }),
        })
        .collect();
    let with_board: Vec<usize> = (0..photos.len()).filter(|&i| grids[i].is_ok()).collect();
    let views: Vec<View> = with_board
        .iter()
        .filter_map(|&i| grids[i].as_ref().ok())
        .map(|(d, _)| View::from_detection(d, options.square_mm))
        .collect();
    let failed = |source| PhotoError::Calibration {
        source,
        found: with_board.len(),
        total: photos.len(),
    };
    let choice = if options.choose_model {
        Some(choose_model(&views, image_size).map_err(failed)?)
    } else {
        None
    };
    let model = choice.as_ref().map_or(options.model, |c| c.chosen);
    let robust = calibrate_robust(&views, image_size, model).map_err(failed)?;
    let used: Vec<usize> = robust.used.iter().map(|&v| with_board[v]).collect();
    let reports = photos
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let view = with_board.iter().position(|&k| k == i);
            let in_cal = used.iter().position(|&k| k == i);
            let rejected = match (&grids[i], view) {
                (Err(e), _) => Some(e.clone()),
                (Ok(_), Some(v)) => robust
                    .rejected
                    .iter()
                    .find(|r| r.view == v)
                    .map(|r| r.reason.clone()),
                (Ok(_), None) => None,
            };
            PhotoReport {
                file: p.name.clone(),
                used: in_cal.is_some(),
                board: p.board.as_ref().ok().map(|d| [d.cols, d.rows]),
                corners: p.board.as_ref().map_or(0, |d| d.corners.len()),
                repaired: grids[i].as_ref().map(|(_, r)| r.clone()).unwrap_or_default(),
                rms_px: in_cal.map(|k| robust.calibration.view_rms[k]),
                rejected,
            }
        })
        .collect();
    Ok(PhotoCalibration {
        calibration: robust.calibration,
        photos: reports,
        image_size,
        used,
        with_board,
        model_choice: choice,
    })
}

/// Why a photo of the board lying on the table gives no pose.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PoseError {
    /// The photo is not the size the camera was calibrated at (its pixels would be read
    /// against the wrong principal point and focal length).
    #[error("the photo is {}×{}, the camera was calibrated at {}×{}", .photo[0], .photo[1], .camera[0], .camera[1])]
    SizeMismatch {
        /// The photo's size.
        photo: [u32; 2],
        /// The camera's.
        camera: [u32; 2],
    },
    /// No board in it.
    #[error(transparent)]
    NoBoard(#[from] BoardError),
    /// The board was found but its pose could not be solved.
    #[error("the board's pose could not be solved")]
    Unsolved,
    /// Only part of the board is in view (an edge row hidden would shift the grid's origin by a
    /// square).
    #[error("it shows {}×{} corners, not the whole {}×{}", .found[0], .found[1], .whole[0], .whole[1])]
    PartOfBoard {
        /// Inner corners found (columns, rows).
        found: [usize; 2],
        /// The whole board's.
        whole: [usize; 2],
    },
}

/// The pose of the board lying in view of the calibrated `camera` (board → camera) and its RMS
/// reprojection error (px), from one photo: the extrinsics of the mounted camera.
pub fn board_pose(
    camera: &Camera,
    image: &GrayImage,
    square_mm: f64,
    corners: &CornerParams,
) -> Result<(BoardPose, f64), PoseError> {
    board_pose_of(camera, image, square_mm, corners, None)
}

/// [`board_pose`], refusing a photo that shows less than the whole `board`.
pub fn whole_board_pose(
    camera: &Camera,
    image: &GrayImage,
    board: &crate::Board,
    corners: &CornerParams,
) -> Result<(BoardPose, f64), PoseError> {
    board_pose_of(
        camera,
        image,
        board.square_mm,
        corners,
        Some([board.cols, board.rows]),
    )
}

fn board_pose_of(
    camera: &Camera,
    image: &GrayImage,
    square_mm: f64,
    corners: &CornerParams,
    whole: Option<[usize; 2]>,
) -> Result<(BoardPose, f64), PoseError> {
    let photo = [image.width(), image.height()];
    if photo != camera.image_size {
        return Err(PoseError::SizeMismatch {
            photo,
            camera: camera.image_size,
        });
    }
    let detection = detect_corners(image, corners)?;
    let found = [detection.cols, detection.rows];
    if let Some(whole) = whole.filter(|w| *w != found) {
        return Err(PoseError::PartOfBoard { found, whole });
    }
    extrinsics(camera, &View::from_detection(&detection, square_mm)).ok_or(PoseError::Unsolved)
}

/// Which parts of the image (a 3×3 grid of ninths) the board has been seen in so far: a
/// calibration's photos should put it in every one, corners included, or the distortion far
/// from the centre is guessed.
///
/// ```
/// use hephaestus_camera::Coverage;
/// use nalgebra::Vector2;
/// let mut seen = Coverage::default();
/// seen.add([Vector2::new(10.0, 10.0), Vector2::new(790.0, 590.0)], [800, 600]);
/// assert_eq!(seen.uncovered().len(), 7);
/// assert!(!seen.uncovered().contains(&"top left"));
/// assert_eq!(seen.said(), "top, top right, left, middle, right, bottom left, bottom");
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Coverage {
    seen: [[bool; 3]; 3],
}

impl Coverage {
    const NAMES: [[&str; 3]; 3] = [
        ["top left", "top", "top right"],
        ["left", "middle", "right"],
        ["bottom left", "bottom", "bottom right"],
    ];

    /// Mark the ninths that these `pixels` of an image of `size` (width, height) fall in.
    pub fn add(&mut self, pixels: impl IntoIterator<Item = nalgebra::Vector2<f64>>, size: [u32; 2]) {
        let (w, h) = (f64::from(size[0].max(1)), f64::from(size[1].max(1)));
        for p in pixels {
            if !(p.x.is_finite() && p.y.is_finite()) {
                continue;
            }
            let col = ((3.0 * p.x / w).max(0.0) as usize).min(2);
            let row = ((3.0 * p.y / h).max(0.0) as usize).min(2);
            self.seen[row][col] = true;
        }
    }

    /// The ninths not seen yet, by name (`top left`, …, `bottom right`).
    pub fn uncovered(&self) -> Vec<&'static str> {
        (0..9)
            .filter(|k| !self.seen[k / 3][k % 3])
            .map(|k| Self::NAMES[k / 3][k % 3])
            .collect()
    }

    /// The ninths not seen yet, as a person reads them (`nothing` once all are).
    pub fn said(&self) -> String {
        let left = self.uncovered();
        if left.is_empty() {
            "nothing".into()
        } else {
            left.join(", ")
        }
    }
}

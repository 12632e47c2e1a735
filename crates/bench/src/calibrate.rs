//! The camera's calibration from photo files: the intrinsics from a folder of board photos, the
//! extrinsics from the one photo of the board lying on the table.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use hephaestus_camera::{
    Camera, CornerParams, Extrinsics, Photo, PhotoCalibration, PhotoOptions, PhotoReport, board_pose,
    calibrate_photos, find_board,
};
use hephaestus_config::files::load_image;
use rayon::prelude::*;
use serde::Serialize;

use crate::BenchError;

/// A camera calibrated from photo files, with every photo's part in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Intrinsics {
    /// Each photo as read and searched for the board, in the order given.
    pub photos: Vec<Photo>,
    /// The calibration and each photo's part in it.
    pub fit: PhotoCalibration,
}

impl Intrinsics {
    /// The calibrated camera.
    pub fn camera(&self) -> &Camera {
        &self.fit.calibration.camera
    }
}

/// The camera's fields (as `camera.toml` holds them), its RMS error, the standard errors of its
/// parameters and every view's report.
impl Serialize for Intrinsics {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Fields<'a> {
            #[serde(flatten)]
            camera: &'a Camera,
            rms_px: f64,
            std_errors: &'a [f64],
            views: &'a [PhotoReport],
            #[serde(skip_serializing_if = "Option::is_none")]
            model_choice: Option<&'a hephaestus_camera::ModelChoice>,
        }
        let c = &self.fit.calibration;
        Fields {
            camera: &c.camera,
            rms_px: c.rms,
            std_errors: &c.std_errors,
            views: &self.fit.photos,
            model_choice: self.fit.model_choice.as_ref(),
        }
        .serialize(s)
    }
}

impl fmt::Display for Intrinsics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (cal, size) = (&self.fit.calibration, self.fit.image_size);
        let cam = &cal.camera;
        writeln!(
            f,
            "{} camera {}×{}: fx {:.2}, fy {:.2}, cx {:.2}, cy {:.2}, distortion {:?}",
            cam.distortion.name(),
            size[0],
            size[1],
            cam.fx,
            cam.fy,
            cam.cx,
            cam.cy,
            cam.distortion.coefficients(),
        )?;
        if let Some(choice) = &self.fit.model_choice {
            writeln!(f, "{choice}")?;
        }
        let (used, with_board) = (self.fit.used.len(), self.fit.with_board.len());
        writeln!(
            f,
            "RMS {:.3} px over {used} views ({} images, board found in {with_board}, {} rejected)",
            cal.rms,
            self.photos.len(),
            with_board - used
        )?;
        // Each parameter with its standard error; one that is not even determined to its own
        // size is said to be guessed (a k3/k4 from too few views far from the centre).
        let names = ["fx", "fy", "cx", "cy"]
            .into_iter()
            .chain(cam.distortion.coefficient_names().iter().copied());
        let values = [cam.fx, cam.fy, cam.cx, cam.cy]
            .into_iter()
            .chain(cam.distortion.coefficients());
        write!(f, "standard errors:")?;
        let mut doubtful = Vec::new();
        for ((name, value), e) in names.zip(values).zip(&cal.std_errors) {
            write!(f, " {name} ±{e:.3}")?;
            if *e > value.abs() && !["fx", "fy", "cx", "cy"].contains(&name) {
                doubtful.push(name);
            }
        }
        writeln!(f)?;
        if !doubtful.is_empty() {
            writeln!(
                f,
                "warning: {} poorly determined (error larger than the value): add views with the board near the image's corners",
                doubtful.join(", ")
            )?;
        }
        for report in self.fit.photos.iter().filter(|r| !r.repaired.is_empty()) {
            writeln!(
                f,
                "  grid mended: {}: {}",
                report.file,
                report.repaired.join("; ")
            )?;
        }
        for report in self.fit.photos.iter().filter(|r| !r.used) {
            writeln!(
                f,
                "  not used: {}: {}",
                report.file,
                report.rejected.as_deref().unwrap_or("left out")
            )?;
        }
        Ok(())
    }
}

/// Calibrate a camera from the photo `files`: each read and searched for the board on every
/// core (the search is each photo's own), `on_photo` called as each is done, then the robust
/// fit. A file that cannot be read stops it with its name; photos without a board are reported
/// in the result, not errors.
///
/// A set `stop` (Ctrl-C) ends it before the next photo, with [`BenchError::Interrupted`].
pub fn calibrate_intrinsics(
    files: &[PathBuf],
    options: &PhotoOptions,
    stop: Option<&AtomicBool>,
    on_photo: &(dyn Fn() + Sync),
) -> Result<Intrinsics, BenchError> {
    let stopped = || stop.is_some_and(|s| s.load(Ordering::SeqCst));
    let photos = files
        .par_iter()
        .map(|f| {
            if stopped() {
                return Err(BenchError::Interrupted);
            }
            let gray = image::DynamicImage::ImageRgb8(load_image(f)?).to_luma8();
            on_photo();
            Ok(find_board(f.display().to_string(), &gray, options))
        })
        .collect::<Result<Vec<Photo>, BenchError>>()?;
    if stopped() {
        return Err(BenchError::Interrupted);
    }
    let fit = calibrate_photos(&photos, options)?;
    Ok(Intrinsics { photos, fit })
}

/// The board's pose from the photo at `path`, taken by the calibrated `camera` of the board
/// lying on the table, with squares of `square_mm`.
pub fn extrinsics_from_photo(camera: &Camera, path: &Path, square_mm: f64) -> Result<Extrinsics, BenchError> {
    let gray = image::DynamicImage::ImageRgb8(load_image(path)?).to_luma8();
    let (pose, rms) = board_pose(camera, &gray, square_mm, &CornerParams::default()).map_err(|source| {
        BenchError::Extrinsics {
            photo: path.to_owned(),
            source,
        }
    })?;
    Ok(Extrinsics::new(&pose, rms))
}

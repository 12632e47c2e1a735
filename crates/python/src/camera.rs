//! `detect`, `Camera` (load, undistort, locate) and `calibrate_intrinsics`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use hephaestus_bench::{BenchError, calibrate_intrinsics as calibrate};
use hephaestus_camera::{CornerParams, Distortion, PhotoOptions, UndistortMap, check_square_mm};
use hephaestus_config::Config;
use hephaestus_vision::Detector;
use image::RgbImage;
use nalgebra::Vector2;
use numpy::{PyArray3, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::{Kind, error};

/// An `(H, W, 3)` uint8 RGB array as an image.
fn image_of(array: &PyReadonlyArray3<'_, u8>) -> PyResult<RgbImage> {
    let (h, w, c) = match array.shape() {
        [h, w, c] => (*h, *w, *c),
        _ => unreachable!("a three-dimensional array"),
    };
    if c != 3 || h == 0 || w == 0 {
        return Err(PyValueError::new_err(format!(
            "image: expected an (H, W, 3) RGB array, got shape ({h}, {w}, {c})"
        )));
    }
    let side = hephaestus_camera::MAX_IMAGE_SIDE as usize;
    if h > side || w > side {
        return Err(PyValueError::new_err(format!(
            "image: {w}×{h} is larger than {side} pixels a side"
        )));
    }
    // Any layout numpy has (Fortran order, a crop, a reversed or transposed view) reads in row
    // order: the buffer as it lies only when it lies in row order (`as_slice` also takes a
    // Fortran-ordered buffer, whose bytes are in column order).
    let pixels = match array.is_c_contiguous().then(|| array.as_slice()) {
        Some(Ok(s)) => s.to_vec(),
        _ => array.as_array().iter().copied().collect(),
    };
    RgbImage::from_raw(w as u32, h as u32, pixels)
        .ok_or_else(|| PyValueError::new_err("image: the array does not hold its pixels"))
}

/// An image as an `(H, W, 3)` uint8 RGB array.
fn array_of<'py>(py: Python<'py>, image: RgbImage) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let (w, h) = image.dimensions();
    numpy::PyArray1::from_vec(py, image.into_raw()).reshape([h as usize, w as usize, 3])
}

/// The image file (PNG or JPEG) at `path` as an `(H, W, 3)` uint8 RGB array, read within the
/// bounds every command keeps (a regular file, at most 256 MiB, at most 16384 pixels a side).
#[pyfunction]
pub fn load_image<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let image = py
        .detach(|| hephaestus_config::files::load_image(&path))
        .map_err(|e| error(Kind::Camera, e))?;
    array_of(py, image)
}

/// PNG or JPEG bytes (a camera's `/frame.jpg`) as an `(H, W, 3)` uint8 RGB array.
#[pyfunction]
pub fn decode_image<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let image = py
        .detach(|| hephaestus_config::files::decode_image(data, Path::new("the image")))
        .map_err(|e| error(Kind::Camera, e))?;
    array_of(py, image)
}

/// The built-in detector, built once (its tables take a moment).
fn default_detector() -> PyResult<&'static Detector> {
    static DETECTOR: OnceLock<Detector> = OnceLock::new();
    if let Some(d) = DETECTOR.get() {
        return Ok(d);
    }
    let d = Config::default().detector().map_err(|e| error(Kind::Config, e))?;
    Ok(DETECTOR.get_or_init(|| d))
}

/// The balls in `image`, an `(H, W, 3)` uint8 RGB array, as `hephaestus detect --json` reports
/// them: a dict with `width`, `height`, `balls` (colour, pixel, radius…), `rejected` (each
/// region of a class's colour that is not a ball, with why), `white_balance` and `elapsed_ms`.
/// `config` is a configuration file whose `[vision]` section is used (the built-in otherwise).
/// With `camera` and `extrinsics` (`extrinsics.toml`) a ball's size at each pixel is known, as
/// with `detect --camera --extrinsics`: a region far from it is no ball (`wrong_size`).
#[pyfunction]
#[pyo3(signature = (image, config = None, camera = None, extrinsics = None))]
pub fn detect<'py>(
    py: Python<'py>,
    image: PyReadonlyArray3<'py, u8>,
    config: Option<PathBuf>,
    camera: Option<PyRef<'py, Camera>>,
    extrinsics: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let frame = image_of(&image)?;
    let loaded = config
        .as_deref()
        .map(|path| crate::config(Some(path)))
        .transpose()?;
    let own;
    let detector = match &loaded {
        Some(config) => {
            own = config.detector().map_err(|e| error(Kind::Config, e))?;
            &own
        }
        None => default_detector()?,
    };
    let sizing = match (camera, extrinsics) {
        (Some(camera), Some(extrinsics)) => {
            let camera = camera.camera;
            if camera.image_size != [frame.width(), frame.height()] {
                return Err(error(
                    Kind::Camera,
                    format!(
                        "the image is {}×{}, the camera was calibrated at {}×{}",
                        frame.width(),
                        frame.height(),
                        camera.image_size[0],
                        camera.image_size[1]
                    ),
                ));
            }
            let pose = hephaestus_config::load_extrinsics(&extrinsics)
                .map_err(|e| error(Kind::Config, e))?
                .pose()
                .map_err(|e| error(Kind::Config, e))?;
            let workspace = loaded
                .as_ref()
                .map_or_else(|| Config::default().workspace, |c| c.workspace);
            Some((camera, pose, workspace))
        }
        (None, None) => None,
        _ => return Err(PyValueError::new_err("camera and extrinsics go together")),
    };
    let (found, elapsed_ms) = py.detach(|| {
        let t0 = Instant::now();
        let found = match &sizing {
            Some((camera, pose, workspace)) => {
                detector.detect_expecting(&frame, &workspace.ball_size(camera, pose))
            }
            None => detector.detect(&frame),
        };
        (found, t0.elapsed().as_secs_f64() * 1e3)
    });
    let out = pythonize::pythonize(py, &found).map_err(|e| error(Kind::General, e))?;
    out.set_item("elapsed_ms", elapsed_ms)?;
    Ok(out)
}

/// A calibrated camera: its intrinsics and lens distortion (`camera.toml`).
#[pyclass(module = "hephaestus", frozen)]
pub struct Camera {
    camera: hephaestus_camera::Camera,
    undistort: OnceLock<UndistortMap>,
}

impl Camera {
    fn of(camera: hephaestus_camera::Camera) -> Camera {
        Camera {
            camera,
            undistort: OnceLock::new(),
        }
    }
}

#[pymethods]
impl Camera {
    /// The camera file at `path` (`hephaestus calibrate intrinsics --out`), checked.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Camera> {
        let camera = hephaestus_config::load_camera(&path).map_err(|e| error(Kind::Config, e))?;
        Ok(Camera::of(camera))
    }

    /// Write it to `path` as `camera.toml`, whole or not at all.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        hephaestus_config::files::write_atomic(&path, self.camera.to_toml().as_bytes())
            .map_err(|e| error(Kind::General, e))
    }

    /// `[width, height]` the calibration holds for (pixels).
    #[getter]
    fn image_size(&self) -> [u32; 2] {
        self.camera.image_size
    }

    /// The focal lengths and principal point `(fx, fy, cx, cy)` (pixels).
    #[getter]
    fn intrinsics(&self) -> (f64, f64, f64, f64) {
        let c = &self.camera;
        (c.fx, c.fy, c.cx, c.cy)
    }

    /// The lens model: `pinhole` or `fisheye`.
    #[getter]
    fn model(&self) -> &'static str {
        self.camera.distortion.name()
    }

    /// The distortion coefficients.
    #[getter]
    fn distortion(&self) -> Vec<f64> {
        self.camera.distortion.coefficients().to_vec()
    }

    /// Every field, as `camera.toml` holds them.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pythonize::pythonize(py, &self.camera).map_err(|e| error(Kind::General, e))
    }

    /// `image` (an `(H, W, 3)` uint8 RGB array of the camera's size) with the lens distortion
    /// removed, as a new array.
    fn undistort<'py>(
        &self,
        py: Python<'py>,
        image: PyReadonlyArray3<'py, u8>,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let frame = image_of(&image)?;
        let [w, h] = self.camera.image_size;
        if frame.dimensions() != (w, h) {
            return Err(error(
                Kind::Camera,
                format!(
                    "the image is {}×{}, the camera {w}×{h}",
                    frame.width(),
                    frame.height()
                ),
            ));
        }
        let flat = py.detach(|| {
            let map = self.undistort.get_or_init(|| UndistortMap::new(&self.camera));
            map.apply(&frame).map(RgbImage::into_raw)
        });
        let flat = flat.ok_or_else(|| error(Kind::Camera, "the undistortion map does not fit the image"))?;
        array_of(py, RgbImage::from_raw(w, h, flat).expect("the map's own size"))
    }

    /// Where the point seen at `pixel` (u, v), `height_mm` above the board, lies: a dict with
    /// `board_mm` (x, y on the board) and `robot_mm` (x, y, z in the robot frame), by the board
    /// pose of `extrinsics` (`extrinsics.toml`) and the workspace of `config` (the built-in by
    /// default). Raises `CameraError` when the pixel's ray does not meet the board.
    #[pyo3(signature = (pixel, extrinsics, height_mm = 0.0, config = None))]
    fn locate<'py>(
        &self,
        py: Python<'py>,
        pixel: [f64; 2],
        extrinsics: PathBuf,
        height_mm: f64,
        config: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if !(0.0..=1000.0).contains(&height_mm) || !pixel.iter().all(|p| p.is_finite()) {
            return Err(PyValueError::new_err("pixel must be finite and height_mm 0–1000"));
        }
        let pose = hephaestus_config::load_extrinsics(&extrinsics)
            .map_err(|e| error(Kind::Config, e))?
            .pose()
            .map_err(|e| error(Kind::Config, e))?;
        let workspace = crate::config(config.as_deref())?.workspace;
        let (board, robot) = workspace
            .locate(&self.camera, &pose, &Vector2::from(pixel), height_mm)
            .ok_or_else(|| {
                error(
                    Kind::Camera,
                    format!(
                        "the ray through pixel ({}, {}) does not meet the board",
                        pixel[0], pixel[1]
                    ),
                )
            })?;
        let out = PyDict::new(py);
        out.set_item("board_mm", [board.x, board.y])?;
        out.set_item("robot_mm", [robot.x, robot.y, robot.z])?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        let c = &self.camera;
        format!(
            "Camera({} {}×{}, fx={:.2}, fy={:.2}, cx={:.2}, cy={:.2})",
            c.distortion.name(),
            c.image_size[0],
            c.image_size[1],
            c.fx,
            c.fy,
            c.cx,
            c.cy
        )
    }
}

/// Calibrate a camera from checkerboard photos: `paths` are image files or folders of them
/// (natural order), `square_mm` the board's square (the configuration's by default), `model`
/// `fisheye`, `pinhole` or `auto` (the one with the lower error on views left out of the fit). The `Camera` and the report `hephaestus calibrate intrinsics --json`
/// prints (RMS error, standard errors, every view with why it was rejected).
#[pyfunction]
#[pyo3(signature = (paths, square_mm = None, model = "fisheye", config = None))]
pub fn calibrate_intrinsics<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    square_mm: Option<f64>,
    model: &str,
    config: Option<PathBuf>,
) -> PyResult<(Camera, Bound<'py, PyAny>)> {
    let square_mm = square_mm.unwrap_or(crate::config(config.as_deref())?.workspace.square_mm);
    check_square_mm("square_mm", square_mm).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let (model, choose_model) = match model {
        "fisheye" => (Distortion::none_fisheye(), false),
        "pinhole" => (Distortion::none_pinhole(), false),
        "auto" => (Distortion::none_fisheye(), true),
        other => {
            return Err(PyValueError::new_err(format!(
                "model: `{other}` is not fisheye, pinhole or auto"
            )));
        }
    };
    let files = hephaestus_config::files::image_files(&paths).map_err(|e| error(Kind::Camera, e))?;
    if files.is_empty() {
        return Err(PyValueError::new_err("no images given"));
    }
    let options = PhotoOptions {
        square_mm,
        model,
        choose_model,
        max_grid: None,
        corners: CornerParams::default(),
    };
    let calibrated = py
        .detach(|| calibrate(&files, &options, None, &|| {}))
        .map_err(|e: BenchError| error(Kind::Camera, e))?;
    let report = pythonize::pythonize(py, &calibrated).map_err(|e| error(Kind::General, e))?;
    Ok((Camera::of(*calibrated.camera()), report))
}

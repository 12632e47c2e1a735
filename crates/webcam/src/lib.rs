//! Frames from a webcam, for the real arm's sort: V4L2 capture (pure Rust, through `linuxvideo`)
//! on a background thread that always holds the newest frame, and decoding of the pixel formats
//! webcams offer (YUYV, MJPEG, RGB/BGR) into RGB; or a network camera over HTTP (a JPEG
//! snapshot endpoint or an MJPEG stream).
//!
//! Owns only the camera device or connection. It knows nothing of calibration or detection: it hands out
//! frames the size they were asked for, or a clear error.

mod controls;
mod decode;
mod info;
mod network;
#[cfg(target_os = "linux")]
mod v4l2;

use std::path::PathBuf;
use std::time::Duration;

pub use controls::{
    Control, Controls, WebcamConfig, application_order, control_key, list_controls, set_controls,
};
pub use decode::{PixelLayout, decode, truncated_jpeg};
pub use info::{CameraInfo, CameraList, FormatInfo};
pub use network::NetworkCamera;
#[cfg(target_os = "linux")]
pub use v4l2::{Webcam, list_cameras};

/// What went wrong with the webcam.
#[derive(Debug, thiserror::Error)]
pub enum WebcamError {
    /// The device could not be opened.
    #[error("cannot open the webcam {path}: {source}")]
    Open {
        /// The device.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The device is not a video capture device.
    #[error("{path} is not a video capture device ({source})")]
    NotCapture {
        /// The device.
        path: PathBuf,
        /// What the capability query said.
        source: std::io::Error,
    },
    #[error(
        "{path} offers none of the pixel formats this reads (YUYV, MJPG, JPEG, RGB3, BGR3); it offers {offered}"
    )]
    /// The device offers no pixel format this reads.
    NoFormat {
        /// The device.
        path: PathBuf,
        /// The formats it offers.
        offered: String,
    },
    #[error(
        "{path} gives {got_w}×{got_h} frames, not the {want_w}×{want_h} asked for (the size the camera was calibrated at)"
    )]
    /// The device will not give frames of the calibrated size.
    WrongSize {
        /// The device.
        path: PathBuf,
        /// Width asked for.
        want_w: u32,
        /// Height asked for.
        want_h: u32,
        /// Width it gives.
        got_w: u32,
        /// Height it gives.
        got_h: u32,
    },
    /// No frame came within the timeout.
    #[error("no frame from the webcam within {0:?}")]
    Timeout(Duration),
    /// The stream broke off.
    #[error("the webcam stopped: {0}")]
    Stream(String),
    /// A frame is not what its format says (its size, its layout).
    #[error("bad frame: {0}")]
    Decode(String),
    /// A compressed frame the decoder refused.
    #[error("bad frame: {0}")]
    Image(#[from] image::ImageError),
    /// A network camera could not be reached or answered with no frame.
    #[error("the camera at {url}: {source}")]
    Network {
        /// Its URL.
        url: String,
        /// What went wrong: the HTTP client's or the system's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Not a camera URL this client can ask (`http://HOST[:PORT]/PATH`).
    #[error("{url:?} is no camera URL: {why}")]
    BadUrl {
        /// As given.
        url: String,
        /// What is wrong with it.
        why: String,
    },
    /// A control could not be set: no such key, a value out of its range, or the device refused.
    #[error("{0}")]
    Control(String),
    /// Not Linux: no V4L2.
    #[error("V4L2 webcams need Linux")]
    Unsupported,
}

/// Where frames come from: a V4L2 device or a network camera's URL.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraSource {
    /// A webcam, e.g. `/dev/video0`.
    Device(PathBuf),
    /// A JPEG snapshot endpoint or an MJPEG stream, `http://HOST:PORT/PATH`.
    Url(String),
}

impl CameraSource {
    /// The camera a device path or a URL names (the device when both are given); none for
    /// neither.
    pub fn either(device: Option<&std::path::Path>, url: Option<&str>) -> Option<CameraSource> {
        match (device, url) {
            (Some(path), _) => Some(CameraSource::Device(path.to_owned())),
            (None, Some(url)) => Some(CameraSource::Url(url.to_owned())),
            (None, None) => None,
        }
    }
}

impl std::fmt::Display for CameraSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CameraSource::Device(path) => write!(f, "{}", path.display()),
            CameraSource::Url(url) => f.write_str(url),
        }
    }
}

/// An open camera of either kind.
pub enum OpenCamera {
    /// A V4L2 webcam.
    Webcam(Webcam),
    /// A network camera.
    Network(NetworkCamera),
}

impl OpenCamera {
    /// Open `source` for frames of `options`' size.
    pub fn open(source: &CameraSource, options: WebcamOptions) -> Result<OpenCamera, WebcamError> {
        Ok(match source {
            CameraSource::Device(path) => OpenCamera::Webcam(Webcam::open(path, options)?),
            CameraSource::Url(url) => OpenCamera::Network(NetworkCamera::open(url, options)?),
        })
    }

    /// The newest frame, taken after this call.
    pub fn frame(&mut self) -> Result<image::RgbImage, WebcamError> {
        match self {
            OpenCamera::Webcam(w) => w.frame(),
            OpenCamera::Network(n) => n.frame(),
        }
    }

    /// The newest frame already captured and how long ago, without waiting: a V4L2 webcam's
    /// capture thread holds one; a network camera cannot say when its frames were taken.
    pub fn newest(&self) -> Option<(image::RgbImage, Duration)> {
        match self {
            OpenCamera::Webcam(w) => w.newest(),
            OpenCamera::Network(_) => None,
        }
    }
}

/// How to open a webcam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WebcamOptions {
    /// Frame size to ask for; opening fails when the device will not give it.
    pub width: u32,
    /// Frame height to ask for.
    pub height: u32,
    /// Longest wait for a frame before [`WebcamError::Timeout`].
    pub timeout: Duration,
}

impl WebcamOptions {
    /// Options for frames of `width` × `height` and the default timeout.
    pub fn new(width: u32, height: u32) -> Self {
        WebcamOptions {
            width,
            height,
            timeout: Duration::from_secs(2),
        }
    }
}

/// Where V4L2 is not, there are no V4L2 cameras to list.
#[cfg(not(target_os = "linux"))]
pub fn list_cameras() -> Result<Vec<Result<CameraInfo, WebcamError>>, WebcamError> {
    Err(WebcamError::Unsupported)
}

/// Where V4L2 is not, opening fails with [`WebcamError::Unsupported`].
#[cfg(not(target_os = "linux"))]
pub struct Webcam(());

#[cfg(not(target_os = "linux"))]
impl Webcam {
    pub fn open(_path: &std::path::Path, _options: WebcamOptions) -> Result<Webcam, WebcamError> {
        Err(WebcamError::Unsupported)
    }

    pub fn frame(&mut self) -> Result<image::RgbImage, WebcamError> {
        Err(WebcamError::Unsupported)
    }

    pub fn newest(&self) -> Option<(image::RgbImage, Duration)> {
        None
    }
}

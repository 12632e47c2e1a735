//! V4L2 capture on a thread of its own: a webcam queues frames whether or not they are read, so
//! a reader that dequeued on demand would get one from before the arm last moved. The thread
//! keeps only the newest frame; [`Webcam::frame`] waits for one captured after it was called.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, mpsc};
use std::time::{Duration, Instant};

use image::RgbImage;
use linuxvideo::format::{PixFormat, PixelFormat};
use linuxvideo::{BufType, Device};

use crate::{CameraInfo, FormatInfo, PixelLayout, WebcamError, WebcamOptions, decode};

/// The newest frame, as the device gave it.
#[derive(Default)]
struct Latest {
    at: Option<Instant>,
    bytes: Vec<u8>,
    /// Set when the stream fails; the thread has ended.
    failed: Option<String>,
}

struct Shared {
    latest: Mutex<Latest>,
    fresh: Condvar,
    stop: AtomicBool,
}

/// An open webcam, streaming.
pub struct Webcam {
    path: PathBuf,
    shared: Arc<Shared>,
    layout: PixelLayout,
    width: u32,
    height: u32,
    stride: usize,
    options: WebcamOptions,
}

impl Webcam {
    /// Open the capture device at `path` (e.g. `/dev/video0`), in the most preferred pixel
    /// format it offers, at exactly the size of `options`.
    pub fn open(path: &Path, options: WebcamOptions) -> Result<Webcam, WebcamError> {
        let (tx, rx) = mpsc::channel();
        let shared = Arc::new(Shared {
            latest: Mutex::new(Latest::default()),
            fresh: Condvar::new(),
            stop: AtomicBool::new(false),
        });
        let thread_shared = shared.clone();
        let thread_path = path.to_path_buf();
        // The stream lives and dies on this thread (its buffers are mapped memory, not Send).
        std::thread::Builder::new()
            .name("webcam".into())
            .spawn(move || capture(&thread_path, options, &thread_shared, tx))
            .map_err(|e| WebcamError::Stream(format!("cannot start the capture thread: {e}")))?;
        let (layout, width, height, stride) = rx
            .recv()
            .map_err(|_| WebcamError::Stream("the capture thread ended while opening".into()))??;
        tracing::info!(path = %path.display(), ?layout, width, height, "webcam streaming");
        Ok(Webcam {
            path: path.to_path_buf(),
            shared,
            layout,
            width,
            height,
            stride,
            options,
        })
    }

    /// The device's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The pixel format in use.
    pub fn layout(&self) -> PixelLayout {
        self.layout
    }

    /// The newest frame captured, as RGB, and how long ago it came, without waiting for one:
    /// `None` before the first or once the stream has failed.
    pub fn newest(&self) -> Option<(RgbImage, Duration)> {
        let guard = self.shared.latest.lock().ok()?;
        if guard.failed.is_some() {
            return None;
        }
        let age = guard.at?.elapsed();
        let frame = decode(self.layout, self.width, self.height, self.stride, &guard.bytes).ok()?;
        Some((frame, age))
    }

    /// A frame captured after this call, as RGB; an error when none comes within the timeout or
    /// the stream has failed.
    pub fn frame(&mut self) -> Result<RgbImage, WebcamError> {
        let asked = Instant::now();
        let timeout = self.options.timeout;
        let guard = self
            .shared
            .latest
            .lock()
            .map_err(|_| WebcamError::Stream("capture thread panicked".into()))?;
        let (guard, waited) = self
            .shared
            .fresh
            .wait_timeout_while(guard, timeout, |l| {
                l.failed.is_none() && l.at.is_none_or(|t| t < asked)
            })
            .map_err(|_| WebcamError::Stream("capture thread panicked".into()))?;
        if let Some(why) = &guard.failed {
            return Err(WebcamError::Stream(why.clone()));
        }
        if waited.timed_out() {
            return Err(WebcamError::Timeout(timeout));
        }
        decode(self.layout, self.width, self.height, self.stride, &guard.bytes)
    }
}

impl Drop for Webcam {
    fn drop(&mut self) {
        // The thread sees this after its next frame; it is not joined, so that a camera that
        // has stopped sending cannot hang the caller.
        self.shared.stop.store(true, Ordering::Relaxed);
    }
}

/// "Inappropriate ioctl for device" (the same number on every Linux architecture).
pub(crate) const ENOTTY: i32 = 25;

/// What was negotiated: pixel layout, width, height, bytes per row.
type Negotiated = (PixelLayout, u32, u32, usize);
type Opened = Result<Negotiated, WebcamError>;

fn open_stream(
    path: &Path,
    options: WebcamOptions,
) -> Result<(linuxvideo::stream::ReadStream, Negotiated), WebcamError> {
    let not_capture = |source| WebcamError::NotCapture {
        path: path.to_path_buf(),
        source,
    };
    // Opening already asks the device what it is: ENOTTY means it is no V4L2 device.
    let device = Device::open(path).map_err(|source| match source.raw_os_error() {
        Some(ENOTTY) => not_capture(source),
        _ => WebcamError::Open {
            path: path.to_path_buf(),
            source,
        },
    })?;
    device.capabilities().map_err(not_capture)?;
    if !device
        .supported_buf_types()
        .contains(linuxvideo::BufTypes::VIDEO_CAPTURE)
    {
        return Err(not_capture(std::io::Error::other("no video capture")));
    }
    let offered: Vec<[u8; 4]> = device
        .formats(BufType::VIDEO_CAPTURE)
        .map(|f| f.map(|f| f.pixel_format().as_fourcc()))
        .collect::<Result<_, _>>()
        .map_err(not_capture)?;
    let Some((fourcc, layout)) = PixelLayout::choose(&offered) else {
        return Err(WebcamError::NoFormat {
            path: path.to_path_buf(),
            offered: offered
                .iter()
                .map(|f| String::from_utf8_lossy(f).into_owned())
                .collect::<Vec<_>>()
                .join(", "),
        });
    };
    let want = PixFormat::new(options.width, options.height, PixelFormat::from_fourcc(fourcc));
    let capture = device.video_capture(want).map_err(not_capture)?;
    let got = capture.format();
    if (got.width(), got.height()) != (options.width, options.height) {
        return Err(WebcamError::WrongSize {
            path: path.to_path_buf(),
            want_w: options.width,
            want_h: options.height,
            got_w: got.width(),
            got_h: got.height(),
        });
    }
    let format = (layout, got.width(), got.height(), got.bytes_per_line() as usize);
    let stream = capture
        .into_stream()
        .map_err(|e| WebcamError::Stream(format!("cannot start streaming: {e}")))?;
    Ok((stream, format))
}

fn capture(path: &Path, options: WebcamOptions, shared: &Shared, opened: mpsc::Sender<Opened>) {
    let mut stream = match open_stream(path, options) {
        Ok((stream, format)) => {
            let _ = opened.send(Ok(format));
            stream
        }
        Err(e) => {
            let _ = opened.send(Err(e));
            return;
        }
    };
    while !shared.stop.load(Ordering::Relaxed) {
        let got = stream.dequeue(|buf| {
            if buf.is_error() {
                // A corrupted transfer: skip it; the next frame follows within a frame time.
                return Ok(false);
            }
            if let Ok(mut latest) = shared.latest.lock() {
                latest.bytes.clear();
                latest.bytes.extend_from_slice(&buf);
                latest.at = Some(Instant::now());
            }
            Ok(true)
        });
        match got {
            Ok(true) => shared.fresh.notify_all(),
            Ok(false) => {}
            Err(e) => {
                if let Ok(mut latest) = shared.latest.lock() {
                    latest.failed = Some(format!("{}: {e}", path.display()));
                }
                shared.fresh.notify_all();
                return;
            }
        }
    }
}

/// The V4L2 capture devices on this machine (devices that are not cameras, such as a webcam's
/// metadata node, are left out; one that cannot be opened, busy or not permitted, is listed by
/// `Err` with its path).
pub fn list_cameras() -> Result<Vec<Result<CameraInfo, WebcamError>>, WebcamError> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir("/dev")
        .map_err(|source| WebcamError::Open {
            path: "/dev".into(),
            source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("video"))
        })
        .collect();
    paths.sort();
    let mut found = Vec::new();
    for path in paths {
        match describe(&path) {
            Ok(Some(info)) => found.push(Ok(info)),
            Ok(None) => {}
            Err(e) => found.push(Err(e)),
        }
    }
    Ok(found)
}

fn describe(path: &Path) -> Result<Option<CameraInfo>, WebcamError> {
    let device = Device::open(path).map_err(|source| WebcamError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let not_capture = |source| WebcamError::NotCapture {
        path: path.to_path_buf(),
        source,
    };
    let caps = device.capabilities().map_err(not_capture)?;
    if !device
        .supported_buf_types()
        .contains(linuxvideo::BufTypes::VIDEO_CAPTURE)
    {
        return Ok(None);
    }
    let mut formats = Vec::new();
    for desc in device.formats(BufType::VIDEO_CAPTURE) {
        let pixel_format = desc.map_err(not_capture)?.pixel_format();
        let fourcc = pixel_format.as_fourcc();
        let (mut sizes, mut range) = (Vec::new(), None);
        match device.frame_sizes(pixel_format) {
            Ok(linuxvideo::format::FrameSizes::Discrete(list)) => {
                for s in list {
                    let fps = match device.frame_intervals(pixel_format, s.width(), s.height()) {
                        Ok(linuxvideo::format::FrameIntervals::Discrete(ivals)) => ivals
                            .iter()
                            .filter(|i| i.fract().numerator() > 0)
                            .map(|i| i.fract().denominator() as f64 / i.fract().numerator() as f64)
                            .collect(),
                        _ => Vec::new(),
                    };
                    sizes.push((s.width(), s.height(), fps));
                }
            }
            Ok(
                linuxvideo::format::FrameSizes::Stepwise(r) | linuxvideo::format::FrameSizes::Continuous(r),
            ) => {
                range = Some(format!(
                    "{}x{}-{}x{} (step {}x{})",
                    r.min_width(),
                    r.min_height(),
                    r.max_width(),
                    r.max_height(),
                    r.step_width(),
                    r.step_height()
                ));
            }
            Err(_) => {}
        }
        formats.push(FormatInfo {
            fourcc: String::from_utf8_lossy(&fourcc).into_owned(),
            readable: PixelLayout::from_fourcc(fourcc).is_some(),
            sizes,
            range,
        });
    }
    Ok(Some(CameraInfo {
        path: path.to_path_buf(),
        name: caps.card().to_owned(),
        driver: caps.driver().to_owned(),
        formats,
    }))
}

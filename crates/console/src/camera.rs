//! The camera's thread: the newest frame always at hand with what the detector made of it, for
//! the live picture, the masks, the corners and the sort. The detector can be changed while it
//! runs (the page's sliders); JPEGs are encoded once per frame, whoever asks.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use hephaestus_sorter::FrameSource;
use hephaestus_vision::{Detections, Detector, VisionConfig, VisionError};
use hephaestus_webcam::{OpenCamera, WebcamError};
use image::RgbImage;

use crate::error::ApiError;

/// How long a sort waits for a frame before it says the camera is gone.
const FRAME_WAIT: Duration = Duration::from_secs(5);

/// A newest frame older than this is no live picture: the state says the camera is stale.
pub(crate) const STALE: Duration = Duration::from_secs(1);

/// The spacing of the frames a recording keeps (5 a second).
const RECORDED_EVERY: Duration = Duration::from_millis(200);

/// An encoded picture, shared by every request for it.
pub(crate) type Encoded = Arc<Vec<u8>>;

/// A frame and what was found in it.
#[derive(Clone)]
pub(crate) struct Latest {
    /// Counts frames from 1.
    pub(crate) seq: u64,
    /// When it arrived.
    pub(crate) taken: Instant,
    pub(crate) frame: Arc<RgbImage>,
    pub(crate) detections: Arc<Detections>,
    /// The JPEGs of this frame, plain and with the detections drawn, once asked for.
    jpeg: [Arc<Mutex<Option<Encoded>>>; 2],
}

/// The camera's side of the console, shared by its thread and every request.
pub(crate) struct Camera {
    latest: Mutex<Option<Latest>>,
    fresh: Condvar,
    detector: Mutex<Arc<Detector>>,
    /// Why the last frame could not be had, if it could not.
    pub(crate) fault: Mutex<Option<String>>,
    /// When the frames of the last second arrived (for the fps).
    times: Mutex<std::collections::VecDeque<Instant>>,
}

impl Camera {
    pub(crate) fn new(vision: VisionConfig) -> Result<Camera, VisionError> {
        Ok(Camera {
            latest: Mutex::new(None),
            fresh: Condvar::new(),
            detector: Mutex::new(Arc::new(Detector::new(vision)?)),
            fault: Mutex::new(None),
            times: Mutex::default(),
        })
    }

    /// The detector in use.
    pub(crate) fn detector(&self) -> Option<Arc<Detector>> {
        self.detector.lock().ok().map(|d| d.clone())
    }

    /// Detect with `detector` from the next frame on.
    pub(crate) fn use_detector(&self, detector: Detector) {
        if let Ok(mut d) = self.detector.lock() {
            *d = Arc::new(detector);
        }
    }

    /// Frames that arrived in the last second: 0 when the camera has stopped giving them.
    pub(crate) fn fps(&self) -> f64 {
        let Ok(times) = self.times.lock() else { return 0.0 };
        times
            .iter()
            .filter(|t| t.elapsed() < Duration::from_secs(1))
            .count() as f64
    }

    /// How long ago the newest frame arrived.
    pub(crate) fn age(&self) -> Option<Duration> {
        self.latest().map(|l| l.taken.elapsed())
    }

    /// The newest frame.
    pub(crate) fn latest(&self) -> Option<Latest> {
        self.latest.lock().ok()?.clone()
    }

    /// The first frame newer than `seq`, waiting up to `wait` for it.
    pub(crate) fn after(&self, seq: u64, wait: Duration) -> Option<Latest> {
        let latest = self.latest.lock().ok()?;
        let (latest, _) = self
            .fresh
            .wait_timeout_while(latest, wait, |l| l.as_ref().is_none_or(|l| l.seq <= seq))
            .ok()?;
        latest.clone().filter(|l| l.seq > seq)
    }

    /// Take frames from `camera` until `shutdown`, each detected as it comes (and, when the
    /// console records, one every [`RECORDED_EVERY`] recorded).
    pub(crate) fn run(&self, mut camera: OpenCamera, shutdown: &AtomicBool, live: &hephaestus_ros2::Live) {
        let mut seq = 0;
        let mut recorded: Option<Instant> = None;
        while !shutdown.load(Ordering::SeqCst) {
            let frame = match camera.frame() {
                Ok(f) => f,
                Err(e) => {
                    self.failed(&e);
                    std::thread::sleep(Duration::from_millis(200));
                    continue;
                }
            };
            let Some(detector) = self.detector() else { return };
            let detections = detector.detect(&frame);
            seq += 1;
            let now = Instant::now();
            if let Ok(mut times) = self.times.lock() {
                while times.front().is_some_and(|t| now - *t >= Duration::from_secs(1)) {
                    times.pop_front();
                }
                times.push_back(now);
            }
            if let Ok(mut fault) = self.fault.lock() {
                *fault = None;
            }
            let fresh = Latest {
                seq,
                taken: now,
                frame: Arc::new(frame),
                detections: Arc::new(detections),
                jpeg: Default::default(),
            };
            if live.is_recording() && recorded.is_none_or(|t| now - t >= RECORDED_EVERY) {
                // Its JPEG is made once, for the recording and every request alike.
                if let Ok(jpeg) = fresh.jpeg(false) {
                    live.image(jpeg.to_vec());
                    recorded = Some(now);
                }
            }
            if let Ok(mut latest) = self.latest.lock() {
                *latest = Some(fresh);
            }
            self.fresh.notify_all();
        }
    }

    fn failed(&self, e: &WebcamError) {
        tracing::warn!("camera: {e}");
        if let Ok(mut fault) = self.fault.lock() {
            *fault = Some(e.to_string());
        }
    }
}

impl Latest {
    /// This frame as a JPEG, with the detections drawn when `overlay`.
    pub(crate) fn jpeg(&self, overlay: bool) -> Result<Arc<Vec<u8>>, ApiError> {
        let slot = &self.jpeg[usize::from(overlay)];
        let mut cached = slot.lock().map_err(|_| ApiError::Stopped)?;
        if let Some(j) = cached.as_ref() {
            return Ok(j.clone());
        }
        let drawn;
        let image = if overlay {
            drawn =
                hephaestus_viz::detection_overlay(&self.frame, &self.detections).map_err(ApiError::Draw)?;
            &drawn
        } else {
            &*self.frame
        };
        let jpeg = Arc::new(encode_jpeg(image)?);
        *cached = Some(jpeg.clone());
        Ok(jpeg)
    }
}

/// `image` as a JPEG of the quality a live picture needs.
pub(crate) fn encode_jpeg(image: &RgbImage) -> Result<Vec<u8>, ApiError> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 80)
        .encode_image(image)
        .map_err(ApiError::Encode)?;
    Ok(out)
}

/// The console's camera as the sorter's frame source: each frame is one taken after the call.
#[derive(Clone)]
pub(crate) struct Frames(pub(crate) Arc<Camera>);

impl Frames {
    /// The detector a sort starting now should use.
    pub(crate) fn detector(&self) -> Result<Detector, ApiError> {
        self.0.detector().map(|d| (*d).clone()).ok_or(ApiError::Stopped)
    }
}

/// Why the console's camera gave no frame.
#[derive(Debug, thiserror::Error)]
#[error("no frame from the camera in {:.0} s{}", FRAME_WAIT.as_secs_f64(), .0.as_deref().map(|f| format!(": {f}")).unwrap_or_default())]
pub(crate) struct NoFrame(Option<String>);

impl FrameSource for Frames {
    type Error = NoFrame;

    fn frame(&mut self) -> Result<RgbImage, NoFrame> {
        // The frame being taken now may have started before the call: the one after it.
        let now = self.0.latest().map_or(0, |l| l.seq);
        match self.0.after(now + 1, FRAME_WAIT) {
            Some(l) => Ok((*l.frame).clone()),
            None => Err(NoFrame(self.0.fault.lock().ok().and_then(|f| f.clone()))),
        }
    }
}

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

/// How long a sort waits for a frame before it says the camera is gone.
const FRAME_WAIT: Duration = Duration::from_secs(5);

/// An encoded picture, shared by every request for it.
pub(crate) type Encoded = Arc<Vec<u8>>;

/// A frame and what was found in it.
#[derive(Clone)]
pub(crate) struct Latest {
    /// Counts frames from 1.
    pub(crate) seq: u64,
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
    /// Frames taken in the last second (for the page's fps).
    pub(crate) fps: Mutex<f64>,
}

impl Camera {
    pub(crate) fn new(vision: VisionConfig) -> Result<Camera, VisionError> {
        Ok(Camera {
            latest: Mutex::new(None),
            fresh: Condvar::new(),
            detector: Mutex::new(Arc::new(Detector::new(vision)?)),
            fault: Mutex::new(None),
            fps: Mutex::new(0.0),
        })
    }

    /// The detector in use.
    pub(crate) fn detector(&self) -> Option<Arc<Detector>> {
        self.detector.lock().ok().map(|d| d.clone())
    }

    /// Detect with `vision` from the next frame on; refused (and nothing changed) when it is
    /// not a valid `[vision]`.
    pub(crate) fn set_vision(&self, vision: VisionConfig) -> Result<(), VisionError> {
        let detector = Detector::new(vision)?;
        if let Ok(mut d) = self.detector.lock() {
            *d = Arc::new(detector);
        }
        Ok(())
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

    /// Take frames from `camera` until `shutdown`, each detected as it comes.
    pub(crate) fn run(&self, mut camera: OpenCamera, shutdown: &AtomicBool) {
        let mut seq = 0;
        let mut times: Vec<Instant> = Vec::new();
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
            times.retain(|t| now - *t < Duration::from_secs(1));
            times.push(now);
            if let Ok(mut fps) = self.fps.lock() {
                *fps = times.len() as f64;
            }
            if let Ok(mut fault) = self.fault.lock() {
                *fault = None;
            }
            if let Ok(mut latest) = self.latest.lock() {
                *latest = Some(Latest {
                    seq,
                    frame: Arc::new(frame),
                    detections: Arc::new(detections),
                    jpeg: Default::default(),
                });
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
    pub(crate) fn jpeg(&self, overlay: bool) -> Result<Arc<Vec<u8>>, String> {
        let slot = &self.jpeg[usize::from(overlay)];
        let mut cached = slot.lock().map_err(|_| "the camera stopped".to_owned())?;
        if let Some(j) = cached.as_ref() {
            return Ok(j.clone());
        }
        let drawn;
        let image = if overlay {
            drawn = hephaestus_viz::detection_overlay(&self.frame, &self.detections)
                .map_err(|e| e.to_string())?;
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
pub(crate) fn encode_jpeg(image: &RgbImage) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 80)
        .encode_image(image)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

/// The console's camera as the sorter's frame source: each frame is one taken after the call.
#[derive(Clone)]
pub(crate) struct Frames(pub(crate) Arc<Camera>);

impl Frames {
    /// The detector a sort starting now should use.
    pub(crate) fn detector(&self) -> Result<Detector, String> {
        self.0
            .detector()
            .map(|d| (*d).clone())
            .ok_or_else(|| "the camera stopped".to_owned())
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

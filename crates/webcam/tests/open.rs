//! Opening fails clearly on what is not a webcam. (Streaming from a real device is exercised by
//! `hephaestus sort --camera-device`; no V4L2 device exists in CI.)

#![cfg(target_os = "linux")]

use std::path::Path;

use hephaestus_webcam::{Webcam, WebcamError, WebcamOptions};

#[test]
fn a_missing_device_names_its_path() {
    let err = Webcam::open(Path::new("/dev/video-none"), WebcamOptions::new(800, 600))
        .err()
        .expect("no such device");
    assert!(matches!(err, WebcamError::Open { .. }), "{err:?}");
    assert!(err.to_string().contains("/dev/video-none"), "{err}");
}

#[test]
fn a_file_that_is_not_a_video_device_is_refused() {
    let err = Webcam::open(Path::new("/dev/null"), WebcamOptions::new(800, 600))
        .err()
        .expect("not a webcam");
    assert!(matches!(err, WebcamError::NotCapture { .. }), "{err:?}");
    assert!(err.to_string().contains("not a video capture device"), "{err}");
}

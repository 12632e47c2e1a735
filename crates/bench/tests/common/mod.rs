//! What the bench's tests (and the accuracy example) share: HTTP to the emulated workstation,
//! and its camera calibrated through the network camera client.
#![allow(dead_code, clippy::unwrap_used)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use hephaestus_bench::{Calibration, open_camera};
use hephaestus_camera::{CornerParams, PhotoOptions, board_pose, calibrate_photos, find_board};
use hephaestus_config::Config;
use hephaestus_webcam::CameraSource;

/// One HTTP/1.0 request (the body comes whole): status and body, within bounded waits.
pub fn http(addr: SocketAddr, method: &str, path: &str) -> (u16, Vec<u8>) {
    let mut stream = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(stream, "{method} {path} HTTP/1.0\r\nContent-Length: 0\r\n\r\n").unwrap();
    let mut reply = Vec::new();
    stream.read_to_end(&mut reply).unwrap();
    let head = reply.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let status = String::from_utf8_lossy(&reply[..head])
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    (status, reply[head + 4..].to_vec())
}

pub fn post(addr: SocketAddr, path: &str) {
    let (status, body) = http(addr, "POST", path);
    assert_eq!(status, 200, "{path}: {}", String::from_utf8_lossy(&body));
}

/// Intrinsics from frames of the board held up before the camera, then the board's pose from
/// the empty workspace: as a user calibrates, through the network camera client.
pub fn calibrate(station: SocketAddr, source: &CameraSource, config: &Config) -> Calibration {
    let mut camera = open_camera(source, [800, 600], &config.webcam).unwrap();
    let options = PhotoOptions::new(config.workspace.square_mm);
    let mut photos = Vec::new();
    for k in 0..12 {
        post(station, "/board?pose=random");
        let gray = image::DynamicImage::ImageRgb8(camera.frame().unwrap()).to_luma8();
        photos.push(find_board(format!("view {k}"), &gray, &options));
    }
    let intrinsics = calibrate_photos(&photos, &options).unwrap().calibration;
    assert!(intrinsics.rms < 0.5, "RMS {} px", intrinsics.rms);
    post(station, "/board?pose=table");
    let gray = image::DynamicImage::ImageRgb8(camera.frame().unwrap()).to_luma8();
    let (pose, rms) = board_pose(
        &intrinsics.camera,
        &gray,
        config.workspace.square_mm,
        &CornerParams::default(),
    )
    .unwrap();
    assert!(rms < 1.0, "extrinsics RMS {rms} px");
    Calibration {
        camera: intrinsics.camera,
        pose,
    }
}

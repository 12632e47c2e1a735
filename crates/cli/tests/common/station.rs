//! An emulated workstation (`emulate --world`) in a child process, as the cross-process tests
//! drive it: its HTTP controls, its truth, and the camera calibrated through the real commands.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use super::{json, s};

/// An emulated workstation in a child process, ended by its own id when dropped.
pub struct Station {
    _child: super::Running,
    /// The firmware's link, `udp://…`.
    pub udp: String,
    /// The camera's base URL, `http://…`.
    pub http: String,
}

/// Start one, with `extra` arguments to `emulate`.
pub fn station(extra: &[&str]) -> Station {
    let mut args = vec!["--udp", "127.0.0.1:0", "--world", "--camera-http", "127.0.0.1:0"];
    args.extend_from_slice(extra);
    let (child, v) = super::emulator(&args);
    let (udp, http) = (v["udp"].as_str().unwrap(), v["http"].as_str().unwrap());
    assert!(udp.starts_with("udp://") && http.starts_with("http://"), "{v}");
    Station {
        _child: child,
        udp: udp.to_owned(),
        http: http.to_owned(),
    }
}

/// One HTTP/1.0 request to the station (so the body comes whole, not chunked): status and body
/// (a bounded wait).
pub fn http(station: &Station, method: &str, path: &str) -> (u16, Vec<u8>) {
    let host = station.http.trim_start_matches("http://");
    let mut stream = TcpStream::connect(host).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(
        stream,
        "{method} {path} HTTP/1.0\r\nHost: {host}\r\nContent-Length: 0\r\n\r\n"
    )
    .unwrap();
    let mut reply = Vec::new();
    stream.read_to_end(&mut reply).unwrap();
    let head_end = reply.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let status = String::from_utf8_lossy(&reply[..head_end])
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    (status, reply[head_end + 4..].to_vec())
}

pub fn post(station: &Station, path: &str) {
    let (status, body) = http(station, "POST", path);
    assert_eq!(status, 200, "{path}: {}", String::from_utf8_lossy(&body));
}

/// The world's whole truth (`GET /truth`).
pub fn world(station: &Station) -> Value {
    let (status, body) = http(station, "GET", "/truth");
    assert_eq!(status, 200);
    serde_json::from_slice(&body).unwrap()
}

/// The balls of the world's truth.
pub fn truth(station: &Station) -> Vec<Value> {
    let (status, body) = http(station, "GET", "/truth");
    assert_eq!(status, 200);
    let v: Value = serde_json::from_slice(&body).unwrap();
    v["balls"].as_array().unwrap().clone()
}

/// `camera capture --once` of the station's `frame` URL into `file`.
fn capture_once(frame: &str, file: &Path) {
    json(&[
        "camera",
        "capture",
        "--camera-url",
        frame,
        "--once",
        s(file),
        "--json",
    ]);
}

/// Intrinsics from photos of the board held up, then the board's pose from the empty
/// workspace: the files `camera.toml` and `extrinsics.toml` in `dir`.
pub fn calibrate(station: &Station, dir: &Path) {
    let frame = format!("{}/frame.jpg", station.http);
    let photos = dir.join("photos");
    std::fs::create_dir_all(&photos).unwrap();
    for k in 0..12 {
        post(station, "/board?pose=random");
        let file = photos.join(format!("view-{k:02}.png"));
        capture_once(&frame, &file);
    }
    let camera = dir.join("camera.toml");
    let intrinsics = json(&[
        "calibrate",
        "intrinsics",
        s(&photos),
        "--out",
        s(&camera),
        "--json",
    ]);
    assert!(intrinsics["rms_px"].as_f64().unwrap() < 0.5, "{intrinsics}");
    post(station, "/board?pose=table");
    let empty = dir.join("empty.png");
    capture_once(&frame, &empty);
    let extrinsics = dir.join("extrinsics.toml");
    json(&[
        "calibrate",
        "extrinsics",
        s(&empty),
        "--camera",
        s(&camera),
        "--out",
        s(&extrinsics),
        "--json",
    ]);
}

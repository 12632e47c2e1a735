//! The emulated workstation's camera under hostile clients: it stays up and keeps serving.

#![allow(clippy::unwrap_used)]

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use hephaestus_kinematics::ArmModel;
use hephaestus_sim::FaultPlan;
use hephaestus_workstation::{Workstation, WorkstationOptions};

fn station() -> Workstation {
    station_set_up(None, Default::default())
}

/// A workstation with its board at `board_to_robot` (none: the default's) and its servos'
/// zero off by `zero_error`.
fn station_set_up(
    board_to_robot: Option<hephaestus_camera::BoardToRobot>,
    zero_error: hephaestus_kinematics::JointVector,
) -> Workstation {
    Workstation::spawn(WorkstationOptions {
        udp: "127.0.0.1:0".into(),
        http: "127.0.0.1:0".into(),
        seed: 1,
        model: ArmModel::hephaestus(),
        faults: FaultPlan::new(&[], 1),
        bins: hephaestus_workspace::course_bins(),
        board_to_robot,
        zero_error,
    })
    .unwrap()
}

fn exchange(addr: std::net::SocketAddr, raw: &[u8]) -> Vec<u8> {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(raw).unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    out
}

#[test]
fn a_huge_content_length_and_a_burst_of_abandoned_frames_leave_the_camera_serving() {
    let ws = station();
    let addr = ws.http_addr();
    // Once this aborted the whole emulator allocating the declared body.
    let refused = exchange(
        addr,
        b"POST /balls?n=1 HTTP/1.1\r\nHost: x\r\nContent-Length: 1000000000000\r\n\r\n",
    );
    assert!(
        refused.starts_with(b"HTTP/1.1 413"),
        "{}",
        String::from_utf8_lossy(&refused)
    );
    // 200 frame requests, each abandoned at once: served from one render, not 200.
    for _ in 0..200 {
        let mut s = TcpStream::connect(addr).unwrap();
        let _ = s.write_all(b"GET /frame.jpg HTTP/1.1\r\nHost: x\r\n\r\n");
    }
    // While the burst holds the connections it may be turned away (closed at once, past the
    // cap); within seconds it is served again.
    let t0 = Instant::now();
    let frame = loop {
        let frame = exchange(
            addr,
            b"GET /frame.jpg HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n",
        );
        if frame.starts_with(b"HTTP/1.1 200") || t0.elapsed() > Duration::from_secs(5) {
            break frame;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(
        frame.starts_with(b"HTTP/1.1 200"),
        "{}",
        String::from_utf8_lossy(&frame[..frame.len().min(200)])
    );
    assert!(frame.windows(2).any(|w| w == [0xFF, 0xD8]), "a JPEG");
    assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    let put = exchange(
        addr,
        b"POST /balls?n=2 HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 0\r\n\r\n",
    );
    assert!(String::from_utf8_lossy(&put).contains("2 balls put down"));
}

/// `METHOD PATH` with no body: the status and the reply's text.
fn ask(addr: std::net::SocketAddr, method: &str, path: &str) -> (u16, String) {
    let raw =
        format!("{method} {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 0\r\n\r\n");
    let reply = String::from_utf8_lossy(&exchange(addr, raw.as_bytes())).into_owned();
    let status = reply
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    (status, reply)
}

#[test]
fn a_hand_puts_a_ball_in_the_open_gripper_and_takes_it_out_and_a_hand_comes_into_view() {
    let ws = station();
    let addr = ws.http_addr();
    let held = |ws: &Workstation| ws.truth().unwrap().balls.len();
    // The gripper starts open: a ball goes in, at the tool, and moves with it.
    assert_eq!(ask(addr, "POST", "/gripper/ball?color=red").0, 200);
    assert_eq!(held(&ws), 1);
    let truth = ws.truth().unwrap();
    let tool = ws.model().unwrap().forward(&truth.joints);
    let at = nalgebra::Vector3::from(truth.balls[0].position_mm);
    assert!((at - tool).norm() < 1e-6, "{at} vs {tool}");
    // Full, it takes no second ball; without a colour, none at all.
    assert_eq!(ask(addr, "POST", "/gripper/ball?color=red").0, 409);
    assert_eq!(ask(addr, "POST", "/gripper/ball").0, 400);
    assert_eq!(ask(addr, "POST", "/gripper/empty").0, 200);
    assert_eq!(held(&ws), 0);
    assert_eq!(ask(addr, "POST", "/gripper/empty").0, 409);
    // A hand in front of a point: the frame changes; it goes again.
    let before = ws.frame_jpeg().unwrap();
    assert_eq!(ask(addr, "POST", "/hand?x=150&y=0&z=60&color=red").0, 200);
    let with_hand = ws.frame_jpeg().unwrap();
    assert_ne!(before, with_hand);
    assert_eq!(ask(addr, "POST", "/hand?x=150&y=nan&z=60").0, 400);
    assert_eq!(ask(addr, "POST", "/hand?x=1e9&y=0&z=60").0, 400);
    assert_eq!(ask(addr, "POST", "/hand?away").0, 200);
    assert_eq!(ask(addr, "GET", "/gripper/ball").0, 405);
}

#[test]
fn a_board_laid_elsewhere_and_servos_off_zero_are_the_world_s_truth() {
    let moved = hephaestus_camera::BoardToRobot::default().moved(12.0, -7.0, 3f64.to_radians());
    let error = hephaestus_kinematics::JointVector::new(0.02, -0.01, 0.015);
    let ws = station_set_up(Some(moved), error);
    let truth = ws.truth().unwrap();
    assert_eq!(truth.board_to_robot, moved);
    // The firmware reads the homing pose; the joints truly are that less the zero error.
    let model = ws.model().unwrap();
    let reads = model.homing_pose();
    assert!((truth.joints - (reads - error)).norm() < 1e-9, "{}", truth.joints);
    let (status, body) = ask(ws.http_addr(), "GET", "/truth");
    assert_eq!(status, 200);
    assert!(body.contains("\"board_to_robot\":[["), "{body}");
}

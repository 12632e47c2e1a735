//! The emulated workstation's camera under hostile clients: it stays up and keeps serving.

#![allow(clippy::unwrap_used)]

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use hephaestus_kinematics::ArmModel;
use hephaestus_sim::FaultPlan;
use hephaestus_workstation::{Workstation, WorkstationOptions};

fn station() -> Workstation {
    Workstation::spawn(WorkstationOptions {
        udp: "127.0.0.1:0".into(),
        http: "127.0.0.1:0".into(),
        seed: 1,
        model: ArmModel::hephaestus(),
        faults: FaultPlan::new(&[], 1),
        bins: hephaestus_workspace::course_bins(),
        board_to_robot: None,
        zero_error: Default::default(),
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

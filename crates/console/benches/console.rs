//! The console's figures (issue #25), on the simulated bench as `hephaestus console` runs it:
//! the live picture's frame interval (≥ 10 fps: ≤ 100 ms), the state events' interval (≥ 20 Hz:
//! ≤ 50 ms), a state request's round trip, and click-to-stop: from `POST /api/stop` during a
//! long move to the last motion of the emulated arm (its truth, not the console's reading).

#![allow(clippy::unwrap_used, missing_docs)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../tests/common/flood.rs"]
mod flood;
use hephaestus_config::Config;
use serde_json::Value;

/// The control secret the benchmark took (moves need it).
static CONTROL: std::sync::OnceLock<String> = std::sync::OnceLock::new();

fn ask(addr: SocketAddr, method: &str, path: &str, body: &str) -> Vec<u8> {
    let mut s = TcpStream::connect(addr).unwrap();
    let control = CONTROL
        .get()
        .map(|c| format!("X-Control: {c}\r\n"))
        .unwrap_or_default();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n{control}Content-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    raw[split + 4..].to_vec()
}

fn json(addr: SocketAddr, path: &str) -> Value {
    serde_json::from_slice(&ask(addr, "GET", path, "")).unwrap()
}

fn true_y(truth: SocketAddr) -> f64 {
    json(truth, "/truth")["arm"]["tool_mm"][1].as_f64().unwrap()
}

fn bench(c: &mut Criterion) {
    let sim =
        hephaestus_scenario::simulated_console(Config::default(), 3, |o| o.listen = "127.0.0.1:0".into())
            .unwrap();
    let (addr, truth) = (sim.console.addr(), sim.workstation.http_addr());
    sim.workstation.put_balls(4, 5);
    let taken: Value =
        serde_json::from_slice(&ask(addr, "POST", "/api/control", r#"{"name": "bench"}"#)).unwrap();
    let _ = CONTROL.set(taken["secret"].as_str().unwrap().to_owned());
    let frame_of = || json(addr, "/api/state")["camera"]["frame"].as_u64().unwrap_or(0);
    while frame_of() < 5 {
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut group = c.benchmark_group("console");
    group.sample_size(10).measurement_time(Duration::from_secs(8));
    group.bench_function("frame_interval_800x600", |b| {
        b.iter_custom(|n| {
            let (first, t) = (frame_of(), Instant::now());
            while frame_of() < first + n {
                std::thread::sleep(Duration::from_millis(2));
            }
            t.elapsed()
        })
    });
    group.bench_function("state_request", |b| b.iter(|| ask(addr, "GET", "/api/state", "")));
    group.bench_function("state_event_interval", |b| {
        b.iter_custom(|n| {
            let mut s = TcpStream::connect(addr).unwrap();
            write!(s, "GET /api/events HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
            let mut lines = BufReader::new(s).lines().map_while(Result::ok);
            lines.find(|l| l.starts_with("data:"));
            let t = Instant::now();
            let mut seen = 0;
            while seen < n {
                if lines.next().is_some_and(|l| l.starts_with("data:")) {
                    seen += 1;
                }
            }
            t.elapsed()
        })
    });
    group.sample_size(10).measurement_time(Duration::from_secs(40));
    group.bench_function("click_to_stop", |b| {
        b.iter_custom(|n| {
            let mut total = Duration::ZERO;
            for _ in 0..n {
                ask(addr, "POST", "/api/move", r#"{"tool_mm": [60, 120, 60]}"#);
                let mover = std::thread::spawn(move || {
                    ask(addr, "POST", "/api/move", r#"{"tool_mm": [60, -120, 60]}"#)
                });
                while true_y(truth) > 80.0 {
                    std::thread::sleep(Duration::from_millis(2));
                }
                let clicked = Instant::now();
                ask(addr, "POST", "/api/stop", "");
                // The last instant the arm moved, watched for half a second.
                let (mut last_y, mut last_move) = (true_y(truth), clicked);
                while clicked.elapsed() < Duration::from_millis(500) {
                    let y = true_y(truth);
                    if (y - last_y).abs() > 0.05 {
                        last_move = Instant::now();
                    }
                    last_y = y;
                    std::thread::sleep(Duration::from_millis(2));
                }
                total += last_move - clicked;
                mover.join().unwrap();
            }
            total
        })
    });
    // STOP while other clients hold every other resource (issue #37): its round trip.
    group.sample_size(20).measurement_time(Duration::from_secs(5));
    for kind in flood::Kind::ALL {
        let flooded = flood::start(addr, kind);
        group.bench_function(format!("stop_under_{}", kind.name()), |b| {
            b.iter(|| ask(addr, "POST", "/api/stop", ""))
        });
        drop(flooded);
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

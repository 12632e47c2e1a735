//! The control loop's tick jitter with and without a live ROS 2 session (issue #38), under a
//! router that stops reading: a 100 Hz loop shaped as the arm's (`Arm::follow`: sleep until the
//! tick, then the tick's work — here what a watched link adds to it, the joint state handed to
//! the topics' thread, and five camera pictures a second, full-HD JPEG's size) runs for a while with no session, with a session whose router reads,
//! and with one whose router has stopped reading (a TCP relay in front of it that no longer
//! reads what the bench sends). Each tick's lateness is kept; the percentiles are printed.
//!
//! A distribution, not a mean: criterion's model (one figure per routine) does not fit, so this
//! bench has its own harness. `cargo bench -p hephaestus-ros2 --features zenoh --bench tick_jitter`

#![allow(clippy::unwrap_used, missing_docs)]

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hephaestus_kinematics::{ArmModel, JointVector};
use hephaestus_ros2::live::{Commands, LiveOptions, Session};
use hephaestus_ros2::{RecordOptions, Recorder};
use zenoh::Wait;

const RATE_HZ: f64 = 100.0;
const SECONDS: f64 = 10.0;

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A zenoh session listening (a router) or connecting (a client) at `endpoint`.
fn zenoh_session(mode: &str, endpoint: &str) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", &format!("\"{mode}\"")).unwrap();
    let key = if mode == "router" {
        "listen/endpoints"
    } else {
        "connect/endpoints"
    };
    c.insert_json5(key, &format!("[\"{endpoint}\"]")).unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    zenoh::open(c).wait().unwrap()
}

/// A TCP relay from `listen` to `to`; once `stalled`, it stops reading what its clients send.
fn relay(listen: u16, to: u16, stalled: Arc<AtomicBool>) {
    let listener = TcpListener::bind(("127.0.0.1", listen)).unwrap();
    std::thread::spawn(move || {
        for client in listener.incoming().flatten() {
            let server = TcpStream::connect(("127.0.0.1", to)).unwrap();
            let (mut c_in, mut s_out) = (client.try_clone().unwrap(), server.try_clone().unwrap());
            let stalled = stalled.clone();
            std::thread::spawn(move || {
                let mut buf = [0u8; 16384];
                loop {
                    if stalled.load(Ordering::SeqCst) {
                        std::thread::sleep(Duration::from_millis(50));
                        continue;
                    }
                    match c_in.read(&mut buf) {
                        Ok(0) | Err(_) => return,
                        Ok(n) => {
                            if s_out.write_all(&buf[..n]).is_err() {
                                return;
                            }
                        }
                    }
                }
            });
            let (mut s_in, mut c_out) = (server, client);
            std::thread::spawn(move || {
                let _ = std::io::copy(&mut s_in, &mut c_out);
            });
        }
    });
}

/// Run the loop; each tick's lateness (µs), sorted.
fn ticks(live: &hephaestus_ros2::Live) -> Vec<f64> {
    let period = Duration::from_secs_f64(1.0 / RATE_HZ);
    let n = (SECONDS * RATE_HZ) as u32;
    let start = Instant::now();
    let mut late = Vec::with_capacity(n as usize);
    for k in 0..n {
        let due = start + period * k;
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        late.push(Instant::now().duration_since(due).as_secs_f64() * 1e6);
        let q = JointVector::new(0.001 * f64::from(k), 0.4, -0.2);
        live.joints(q, JointVector::zeros());
        // The camera's five pictures a second, as large as a full-HD JPEG.
        if k % 20 == 0 {
            live.image(vec![0x5a; 200_000]);
        }
    }
    late.sort_by(f64::total_cmp);
    late
}

fn report(what: &str, late: &[f64]) {
    let at = |p: f64| late[((late.len() - 1) as f64 * p).round() as usize];
    println!(
        "{what:<40} p50 {:7.0} µs   p99 {:7.0} µs   max {:7.0} µs   ({} ticks at {RATE_HZ} Hz)",
        at(0.5),
        at(0.99),
        at(1.0),
        late.len()
    );
}

fn recorder() -> Recorder {
    let model = ArmModel::hephaestus();
    let mut options = RecordOptions::new(None, &model, Default::default(), 15.0);
    options.namespace = "bench".into();
    Recorder::start(options).unwrap()
}

fn main() {
    // `cargo bench` passes `--bench`; this harness takes no options.
    let alone = recorder();
    report("no session", &ticks(&alone.live()));
    drop(alone.finish());

    let router_port = free_port();
    let relay_port = free_port();
    let router = zenoh_session("router", &format!("tcp/127.0.0.1:{router_port}"));
    let reader = zenoh_session("client", &format!("tcp/127.0.0.1:{router_port}"));
    let received = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let counted = received.clone();
    let _sub = (reader.declare_subscriber("**"))
        .callback(move |_| {
            counted.fetch_add(1, Ordering::SeqCst);
        })
        .wait()
        .unwrap();
    let stalled = Arc::new(AtomicBool::new(false));
    relay(relay_port, router_port, stalled.clone());
    let options = LiveOptions {
        endpoint: format!("tcp/127.0.0.1:{relay_port}"),
        domain: 0,
        namespace: "bench".into(),
        node: hephaestus_ros2::keys::NODE,
        commands: false,
    };
    let commands = Commands {
        stop: Some(Arc::new(AtomicBool::new(false))),
        trajectories: None,
        say: Arc::new(|line| eprintln!("{line}")),
    };
    let session = Session::open(&options, commands).unwrap();
    let t = Instant::now();
    while session.node().is_none() && t.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let topics = recorder();
    topics.live().add_outlet(session.outlet());
    report("--ros2, the router reading", &ticks(&topics.live()));
    let before = received.load(Ordering::SeqCst);
    stalled.store(true, Ordering::SeqCst);
    report("--ros2, the router no longer reading", &ticks(&topics.live()));
    let during = received.load(Ordering::SeqCst) - before;
    println!("samples the ROS side got: {before} while the router read, {during} after it stopped reading");
    drop(topics.finish());
    drop(session);
    drop(router);
}

//! Floods of other clients, as the console's STOP must outlast them (issue #37): shared by the
//! tests (`locked.rs`) and the benchmarks (`benches/console.rs`).

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// What the other clients do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// 140 event streams opened and never read.
    IdleStreams,
    /// 200 request heads that never end (slowloris), more than the connection cap.
    SlowHeads,
    /// 16 clients asking for masks and frames as fast as they can.
    MasksAndFrames,
}

impl Kind {
    pub const ALL: [Kind; 3] = [Kind::IdleStreams, Kind::SlowHeads, Kind::MasksAndFrames];

    pub fn name(self) -> &'static str {
        match self {
            Kind::IdleStreams => "idle_streams",
            Kind::SlowHeads => "slow_heads",
            Kind::MasksAndFrames => "mask_and_frame_requests",
        }
    }
}

/// A flood under way; ended when dropped.
pub struct Flood {
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
    _held: Vec<TcpStream>,
}

impl Drop for Flood {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// `GET path` on a connection of its own, its answer read whole and dropped.
fn get(addr: SocketAddr, path: &str) {
    let Ok(mut s) = TcpStream::connect(addr) else {
        return;
    };
    let _ = write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    );
    let _ = s.read_to_end(&mut Vec::new());
}

/// Start `kind` against the console at `addr` (settled for 300 ms before it returns).
pub fn start(addr: SocketAddr, kind: Kind) -> Flood {
    let stop = Arc::new(AtomicBool::new(false));
    let mut held = Vec::new();
    let mut threads = Vec::new();
    match kind {
        Kind::IdleStreams => {
            for _ in 0..140 {
                if let Ok(mut s) = TcpStream::connect(addr) {
                    let _ = write!(s, "GET /api/events HTTP/1.1\r\nHost: {addr}\r\n\r\n");
                    held.push(s);
                }
            }
        }
        Kind::SlowHeads => {
            for _ in 0..200 {
                if let Ok(mut s) = TcpStream::connect(addr) {
                    let _ = s.write_all(b"GET /api/mask.png HTTP/1.1\r\nHost: ");
                    held.push(s);
                }
            }
        }
        Kind::MasksAndFrames => {
            for k in 0..16 {
                let stop = stop.clone();
                threads.push(std::thread::spawn(move || {
                    let path = if k % 2 == 0 {
                        "/api/mask.png"
                    } else {
                        "/api/frame.jpg"
                    };
                    while !stop.load(Ordering::SeqCst) {
                        get(addr, path);
                    }
                }));
            }
        }
    }
    std::thread::sleep(Duration::from_millis(300));
    Flood {
        stop,
        threads,
        _held: held,
    }
}

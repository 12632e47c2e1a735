//! Streamed replies (server-sent events, MJPEG): chunks as the producer makes them, headers
//! passed both ways, a stream that outlives the connection timeout, and a client that stops
//! reading or goes away ends its producer (the console stops the arm on that).

#![allow(clippy::unwrap_used)]

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use hephaestus_serve::{Limits, Reply, Server};

/// Set when dropped: the producer's end.
struct Ended(Arc<AtomicBool>);

impl Drop for Ended {
    fn drop(&mut self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

/// A server whose `/count` streams `tick N\n` every 20 ms (forever, or `limit` chunks), and whose
/// other paths echo the `x-probe` header back in one of their own.
fn server(limits: Limits, limit: Option<usize>) -> (Server, Arc<AtomicBool>, Arc<AtomicUsize>) {
    let ended = Arc::new(AtomicBool::new(false));
    let made = Arc::new(AtomicUsize::new(0));
    let (e, m) = (ended.clone(), made.clone());
    let server = Server::spawn("127.0.0.1:0", limits, move |request| {
        if request.path == "/count" {
            let guard = Ended(e.clone());
            let made = m.clone();
            let mut n = 0usize;
            return Reply::stream("text/plain", move || {
                let _held = &guard;
                std::thread::sleep(Duration::from_millis(20));
                n += 1;
                made.fetch_add(1, Ordering::SeqCst);
                (limit.is_none_or(|l| n <= l)).then(|| format!("tick {n}\n").into_bytes())
            });
        }
        let probe = request.header("X-Probe").unwrap_or("none").to_owned();
        Reply::text(200, "plain").with_header("x-echo", probe)
    })
    .unwrap();
    (server, ended, made)
}

fn connect(server: &Server, path: &str) -> TcpStream {
    let mut s = TcpStream::connect(server.addr()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: x\r\nX-Probe: hello\r\n\r\n").unwrap();
    s
}

/// Read until `needle` has arrived (bounded by the socket's timeout).
fn read_until(s: &mut TcpStream, needle: &str) -> String {
    let mut out = Vec::new();
    let mut buf = [0u8; 1024];
    while !String::from_utf8_lossy(&out).contains(needle) {
        match s.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => out.extend_from_slice(&buf[..n]),
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[test]
fn headers_pass_both_ways() {
    let (server, _, _) = server(Limits::default(), None);
    let mut s = connect(&server, "/plain");
    let answer = read_until(&mut s, "plain\n");
    assert!(answer.contains("x-echo: hello"), "{answer}");
}

#[test]
fn a_stream_sends_chunks_as_made_and_ends_with_its_producer() {
    let (server, ended, _) = server(Limits::default(), Some(3));
    let mut s = connect(&server, "/count");
    let answer = read_until(&mut s, "\r\n0\r\n\r\n");
    for k in 1..=3 {
        assert!(answer.contains(&format!("tick {k}\n")), "{answer}");
    }
    assert!(!answer.contains("tick 4"), "{answer}");
    let t = Instant::now();
    while !ended.load(Ordering::SeqCst) && t.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(ended.load(Ordering::SeqCst), "the producer was never dropped");
}

#[test]
fn a_stream_outlives_the_connection_timeout() {
    let limits = Limits {
        connection_timeout: Duration::from_millis(200),
        ..Limits::default()
    };
    let (server, _, _) = server(limits, None);
    let mut s = connect(&server, "/count");
    // 30 chunks of 20 ms: three times the connection's timeout.
    let answer = read_until(&mut s, "tick 30\n");
    assert!(answer.contains("tick 30\n"), "{answer}");
}

#[test]
fn a_client_that_goes_away_or_stops_reading_ends_its_producer() {
    let (server, ended, _) = server(Limits::default(), None);
    let mut s = connect(&server, "/count");
    read_until(&mut s, "tick 2\n");
    drop(s);
    let t = Instant::now();
    while !ended.load(Ordering::SeqCst) && t.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        ended.load(Ordering::SeqCst),
        "a closed client's producer still runs"
    );

    // A client that stays connected and never reads: the socket's buffers fill, then the
    // producer waits a second on a chunk and is ended.
    let stalled = Arc::new(AtomicBool::new(false));
    let flag = stalled.clone();
    let big = Server::spawn("127.0.0.1:0", Limits::default(), move |_| {
        let guard = Ended(flag.clone());
        Reply::stream("application/octet-stream", move || {
            let _held = &guard;
            Some(vec![0u8; 256 << 10])
        })
    })
    .unwrap();
    let _silent = connect(&big, "/any");
    let t = Instant::now();
    while !stalled.load(Ordering::SeqCst) && t.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        stalled.load(Ordering::SeqCst),
        "a client that never reads holds its producer"
    );
}

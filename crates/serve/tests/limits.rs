//! Hostile clients against the server's limits: each case once took a service down or held up
//! every other client (issue #23's crashes and hangs on the emulated camera).

#![allow(clippy::unwrap_used)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use hephaestus_serve::{Limits, Reply, Server};

/// A server that answers `GET /n` with how many requests it has handled.
fn counting(limits: Limits) -> (Server, Arc<AtomicUsize>) {
    let handled = Arc::new(AtomicUsize::new(0));
    let count = handled.clone();
    let server = Server::spawn("127.0.0.1:0", limits, move |request| {
        let n = count.fetch_add(1, Ordering::SeqCst) + 1;
        if request.path == "/slow" {
            std::thread::sleep(Duration::from_millis(200));
        }
        Reply::text(200, &format!("{n} {}", request.body.len()))
    })
    .unwrap();
    (server, handled)
}

/// One request on a fresh connection, its whole answer (bounded in time).
fn ask(addr: SocketAddr, raw: &[u8]) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s.write_all(raw).unwrap();
    let mut out = Vec::new();
    let mut buf = [0u8; 4096];
    while let Ok(n) = s.read(&mut buf) {
        if n == 0 {
            break;
        }
        out.extend_from_slice(&buf[..n]);
        if out.windows(4).any(|w| w == b"\r\n\r\n") && out.ends_with(b"\n") && !out.ends_with(b"\r\n\r\n") {
            break;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn get(addr: SocketAddr) -> String {
    ask(addr, b"GET /n HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
}

#[test]
fn a_huge_declared_body_is_refused_without_allocating_and_the_server_lives() {
    let (server, _) = counting(Limits::default());
    for length in ["1000000000000", "18446744073709551615", "99999999999999999999999"] {
        let raw = format!("POST /balls?n=1 HTTP/1.1\r\nHost: x\r\nContent-Length: {length}\r\n\r\n");
        let answer = ask(server.addr(), raw.as_bytes());
        // Refused as too large (413), or by hyper itself as no valid length (400, 431).
        assert!(answer.starts_with("HTTP/1.1 4"), "{length}: {answer}");
    }
    assert!(get(server.addr()).starts_with("HTTP/1.1 200"));
    // A body within the limit arrives whole.
    let body = "x".repeat(1000);
    let raw =
        format!("POST /n HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 1000\r\n\r\n{body}");
    assert!(ask(server.addr(), raw.as_bytes()).ends_with(" 1000\n"));
}

#[test]
fn a_body_that_never_comes_or_a_client_that_never_reads_holds_up_no_one_else() {
    let limits = Limits {
        body_timeout: Duration::from_millis(500),
        ..Limits::default()
    };
    let (server, _) = counting(limits);
    let addr = server.addr();
    // A declared body that never arrives.
    let mut silent = TcpStream::connect(addr).unwrap();
    silent
        .write_all(b"POST /n HTTP/1.1\r\nHost: x\r\nContent-Length: 10\r\n\r\n")
        .unwrap();
    // Fifty pipelined frames, never read.
    let mut greedy = TcpStream::connect(addr).unwrap();
    greedy
        .write_all(&b"GET /n HTTP/1.1\r\nHost: x\r\n\r\n".repeat(50))
        .unwrap();
    // Half a POST, then gone.
    for _ in 0..50 {
        let mut half = TcpStream::connect(addr).unwrap();
        half.write_all(b"POST /n HTTP/1.1\r\nHost: x\r\nContent-Len")
            .unwrap();
    }
    let t0 = Instant::now();
    assert!(get(addr).starts_with("HTTP/1.1 200"));
    assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());
    // The silent one is told, after its body's time.
    silent.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut buf = [0u8; 256];
    let n = silent.read(&mut buf).unwrap();
    assert!(String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 408"));
    drop(greedy);
}

#[test]
fn a_head_past_its_size_or_its_time_ends_that_connection_only() {
    let limits = Limits {
        header_timeout: Duration::from_millis(300),
        ..Limits::default()
    };
    let (server, _) = counting(limits);
    let addr = server.addr();
    // A 1 MB header line.
    let mut big = TcpStream::connect(addr).unwrap();
    let line = format!("GET /n HTTP/1.1\r\nX-Junk: {}\r\n\r\n", "j".repeat(1 << 20));
    let _ = big.write_all(line.as_bytes());
    // Idle connections, more than a few.
    let idle: Vec<TcpStream> = (0..100).map(|_| TcpStream::connect(addr).unwrap()).collect();
    assert!(get(addr).starts_with("HTTP/1.1 200"));
    // After their head's time the idle ones are closed by the server.
    std::thread::sleep(Duration::from_millis(800));
    let mut first = &idle[0];
    first.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let mut buf = [0u8; 64];
    assert!(matches!(first.read(&mut buf), Ok(0) | Err(_)), "closed");
}

#[test]
fn past_the_connection_cap_a_waiting_connection_makes_way_and_busy_ones_do_not() {
    let limits = Limits {
        max_connections: 8,
        max_busy: 8,
        header_timeout: Duration::from_secs(30),
        ..Limits::default()
    };
    let (server, _) = counting(limits);
    let addr = server.addr();
    // Eight connections that never send a head (slowloris): the cap is full of them.
    let mut hogs: Vec<TcpStream> = (0..8).map(|_| TcpStream::connect(addr).unwrap()).collect();
    std::thread::sleep(Duration::from_millis(300));
    // A ninth is served: the oldest hog made way for it.
    assert!(get(addr).starts_with("HTTP/1.1 200"));
    let mut closed = 0;
    for h in &mut hogs {
        h.set_read_timeout(Some(Duration::from_millis(300))).unwrap();
        let mut buf = [0u8; 16];
        if matches!(h.read(&mut buf), Ok(0)) {
            closed += 1;
        }
    }
    assert!(closed >= 1, "a hog made way");
    // Eight busy requests (each handler 200 ms) are never closed for a newcomer: it is.
    let slow: Vec<_> = (0..8)
        .map(|_| {
            std::thread::spawn(move || {
                ask(
                    addr,
                    b"GET /slow HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n",
                )
            })
        })
        .collect();
    std::thread::sleep(Duration::from_millis(60));
    for s in slow {
        assert!(
            s.join().unwrap().starts_with("HTTP/1.1 200"),
            "a busy one was served whole"
        );
    }
    assert!(
        get(addr).starts_with("HTTP/1.1 200"),
        "the service is there after"
    );
}

/// The median of `n` round trips of `raw` to `addr`, each on a connection of its own.
fn median_answer(addr: SocketAddr, raw: &[u8], expect: &str, n: usize) -> Duration {
    let mut took: Vec<Duration> = (0..n)
        .map(|_| {
            let t = Instant::now();
            let answer = ask(addr, raw);
            assert!(answer.starts_with(expect), "{answer}");
            t.elapsed()
        })
        .collect();
    took.sort();
    took[n / 2]
}

const STOP: &[u8] = b"POST /stop HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Length: 0\r\n\r\n";

/// A server whose `/slow` holds a turn for 2 s, `/stream` streams forever and `/stop` is
/// urgent; it counts the stops it handled.
fn with_urgent_stop(limits: Limits) -> (Server, Arc<AtomicUsize>) {
    let stops = Arc::new(AtomicUsize::new(0));
    let count = stops.clone();
    let server = Server::spawn_with_urgent(
        "127.0.0.1:0",
        limits,
        |method, path| method == "POST" && path == "/stop",
        move |request| match request.path.as_str() {
            "/stop" => {
                count.fetch_add(1, Ordering::SeqCst);
                Reply::text(200, "stopped")
            }
            "/slow" => {
                std::thread::sleep(Duration::from_secs(2));
                Reply::text(200, "slow")
            }
            "/stream" => Reply::stream("text/event-stream", || {
                std::thread::sleep(Duration::from_millis(20));
                Some(b"data: x\n\n".to_vec())
            }),
            _ => Reply::text(200, "plain"),
        },
    )
    .unwrap();
    (server, stops)
}

#[test]
fn an_urgent_request_is_handled_ahead_of_a_flood_that_holds_every_turn() {
    let (server, stops) = with_urgent_stop(Limits {
        max_busy: 2,
        ..Limits::default()
    });
    let addr = server.addr();
    // Forty slow requests: two hold the turns for 2 s each, the rest queue for 40 s.
    let flood: Vec<TcpStream> = (0..40)
        .map(|_| {
            let mut s = TcpStream::connect(addr).unwrap();
            s.write_all(b"GET /slow HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
            s
        })
        .collect();
    std::thread::sleep(Duration::from_millis(100));
    let took = median_answer(addr, STOP, "HTTP/1.1 200", 5);
    assert!(
        took < Duration::from_millis(100),
        "STOP took {took:?} behind the flood"
    );
    assert_eq!(stops.load(Ordering::SeqCst), 5);
    drop(flood);
}

#[test]
fn idle_streams_and_slow_heads_past_every_cap_leave_a_slot_for_stop() {
    let (server, stops) = with_urgent_stop(Limits::default());
    let addr = server.addr();
    // 140 event streams nobody reads: eight are served, the rest refused (429) and closed.
    let mut streams: Vec<TcpStream> = (0..140)
        .map(|_| {
            let mut s = TcpStream::connect(addr).unwrap();
            s.write_all(b"GET /stream HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
            s
        })
        .collect();
    // 200 slow heads, a byte at a time, more than the connection cap.
    let slow: Vec<TcpStream> = (0..200)
        .map(|_| {
            let mut s = TcpStream::connect(addr).unwrap();
            let _ = s.write_all(b"POST /st");
            s
        })
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let took = median_answer(addr, STOP, "HTTP/1.1 200", 5);
    assert!(took < Duration::from_millis(100), "STOP took {took:?}");
    assert_eq!(stops.load(Ordering::SeqCst), 5);
    // Eight streams were served at most; the rest were refused (429) or, when the slow heads
    // needed their connections first, closed: none holds a slot it was not given.
    let (mut served, mut ended) = (0, 0);
    for s in &mut streams {
        s.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
        let mut buf = [0u8; 64];
        match s.read(&mut buf) {
            Ok(n) if String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 200") => served += 1,
            Ok(n) if n == 0 || String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 429") => ended += 1,
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => ended += 1,
            _ => {}
        }
    }
    assert!(served <= 8, "{served} of 140 streams served");
    assert!(
        ended >= 100,
        "{ended} of 140 streams refused or closed ({served} served)"
    );
    drop(slow);
}

#[test]
fn a_request_abandoned_while_it_waits_its_turn_is_never_handled() {
    let limits = Limits {
        max_busy: 1,
        ..Limits::default()
    };
    let (server, handled) = counting(limits);
    let addr = server.addr();
    // One slow request holds the only turn; twenty more wait, then hang up.
    let mut slow = TcpStream::connect(addr).unwrap();
    slow.write_all(b"GET /slow HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        .unwrap();
    std::thread::sleep(Duration::from_millis(50));
    for _ in 0..20 {
        let mut s = TcpStream::connect(addr).unwrap();
        s.write_all(b"GET /n HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    }
    std::thread::sleep(Duration::from_millis(600));
    let answered = handled.load(Ordering::SeqCst);
    assert!(answered < 21, "{answered} handled: the abandoned ones were not");
    assert!(get(addr).starts_with("HTTP/1.1 200"));
}

//! A console over the emulated workstation, in this process (its firmware over UDP and its
//! camera over HTTP on loopback, reached through the real link and camera client, as
//! `hephaestus console` runs it), and a plain HTTP client for it.

#![allow(dead_code, clippy::unwrap_used)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use hephaestus_config::Config;
use hephaestus_console::Console;
use hephaestus_workstation::Workstation;
use serde_json::Value;

pub struct Bench {
    pub console: Console,
    pub workstation: Arc<Workstation>,
    pub addr: SocketAddr,
}

/// What to set up.
#[derive(Default)]
pub struct Setup {
    pub config_path: Option<PathBuf>,
    pub token: Option<String>,
    pub calibrate: bool,
    pub balls: usize,
    /// Where to listen (loopback, any port, when none).
    pub listen: Option<String>,
}

pub fn bench(setup: Setup) -> Bench {
    let config = match &setup.config_path {
        Some(p) => Config::load(p).unwrap(),
        None => Config::default(),
    };
    let sim = hephaestus_scenario::simulated_console(config, 3, |o| {
        o.listen = setup.listen.clone().unwrap_or_else(|| "127.0.0.1:0".into());
        o.token = setup.token.clone();
        o.config_path = setup.config_path.clone();
    })
    .unwrap();
    let (console, workstation) = (sim.console, sim.workstation);
    if setup.calibrate {
        console.calibrate_by_hand(14).unwrap();
    }
    if setup.balls > 0 {
        workstation.put_balls(setup.balls, 5);
    }
    let addr = console.addr();
    let bench = Bench {
        console,
        workstation,
        addr,
    };
    // The first frame is there before a test asks for it.
    let t = Instant::now();
    while bench.get("/api/frame.jpg").status != 200 && t.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    bench
}

pub struct Answer {
    pub status: u16,
    pub head: String,
    pub body: Vec<u8>,
}

impl Answer {
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body)
            .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&self.body)))
    }

    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// One request on its own connection; `headers` are whole lines (`X-Client: a`).
pub fn ask(addr: SocketAddr, method: &str, path: &str, headers: &[&str], body: &str) -> Answer {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(150))).unwrap();
    let mut head = format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
    for h in headers {
        head += h;
        head += "\r\n";
    }
    if !body.is_empty() || method != "GET" {
        head += &format!(
            "Content-Type: application/json\r\nContent-Length: {}\r\n",
            body.len()
        );
    }
    head += "\r\n";
    s.write_all(head.as_bytes()).unwrap();
    s.write_all(body.as_bytes()).unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").unwrap_or(raw.len());
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let mut body = raw[(split + 4).min(raw.len())..].to_vec();
    if head.to_ascii_lowercase().contains("transfer-encoding: chunked") {
        body = dechunk(&body);
    }
    Answer { status, head, body }
}

fn dechunk(mut raw: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = raw.windows(2).position(|w| w == b"\r\n") {
        let n = usize::from_str_radix(String::from_utf8_lossy(&raw[..eol]).trim(), 16).unwrap_or(0);
        if n == 0 || raw.len() < eol + 4 + n {
            break;
        }
        out.extend_from_slice(&raw[eol + 2..eol + 2 + n]);
        raw = &raw[eol + 2 + n + 2..];
    }
    out
}

impl Bench {
    pub fn get(&self, path: &str) -> Answer {
        ask(self.addr, "GET", path, &[], "")
    }

    /// A POST (or PUT) from client `client`.
    pub fn send(&self, method: &str, path: &str, client: &str, body: &str) -> Answer {
        let who = format!("X-Client: {client}");
        ask(self.addr, method, path, &[&who], body)
    }

    pub fn post(&self, path: &str, client: &str, body: &str) -> Answer {
        self.send("POST", path, client, body)
    }

    pub fn state(&self) -> Value {
        self.get("/api/state").json()
    }

    pub fn tool(&self) -> [f64; 3] {
        let s = self.state();
        [0, 1, 2].map(|i| s["tool_mm"][i].as_f64().unwrap())
    }

    /// The emulated world's own account of the arm: the joints as the firmware holds them.
    pub fn truth(&self) -> Value {
        let addr = self.workstation.http_addr();
        ask(addr, "GET", "/truth", &[], "").json()
    }
}

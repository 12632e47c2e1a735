//! A console over the emulated workstation, in this process (its firmware over UDP and its
//! camera over HTTP on loopback, reached through the real link and camera client, as
//! `hephaestus console` runs it), and a plain HTTP client for it.

#![allow(dead_code, clippy::unwrap_used)]

pub mod flood;

use std::collections::HashMap;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use hephaestus_config::Config;
use hephaestus_console::Console;
use hephaestus_workstation::Workstation;
use serde_json::Value;

pub struct Bench {
    pub console: Console,
    pub workstation: Arc<Workstation>,
    pub addr: SocketAddr,
    /// The control secrets the clients of this test took, by their names.
    secrets: Mutex<HashMap<String, String>>,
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
    /// Record the session as MCAP here.
    pub mcap: Option<PathBuf>,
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
        o.topics = setup.mcap.clone().map(|path| {
            let c = Config::default();
            let model = c.arm_model().unwrap();
            hephaestus_ros2::RecordOptions::new(
                Some(path),
                &model,
                c.workspace.board_to_robot,
                c.workspace.ball_radius_mm,
            )
        });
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
        secrets: Mutex::default(),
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

    /// Client `who`'s control secret: the one it took, or one it takes now, as the page does
    /// before its first command (none when another client holds control).
    pub fn secret(&self, who: &str) -> Option<String> {
        if let Some(s) = self.secrets.lock().unwrap().get(who) {
            return Some(s.clone());
        }
        let body = serde_json::json!({ "name": who }).to_string();
        let taken = ask(self.addr, "POST", "/api/control", &[], &body);
        if taken.status != 200 {
            return None;
        }
        let secret = taken.json()["secret"].as_str().unwrap().to_owned();
        self.secrets
            .lock()
            .unwrap()
            .insert(who.to_owned(), secret.clone());
        Some(secret)
    }

    /// Client `who` lost its control: the next command takes it anew.
    pub fn forget(&self, who: &str) {
        self.secrets.lock().unwrap().remove(who);
    }

    /// A POST (or PUT) from client `who`, with its control secret when it has (or can take)
    /// one.
    pub fn send(&self, method: &str, path: &str, who: &str, body: &str) -> Answer {
        let header = self.secret(who).map(|s| format!("X-Control: {s}"));
        let headers: Vec<&str> = header.iter().map(String::as_str).collect();
        ask(self.addr, method, path, &headers, body)
    }

    pub fn post(&self, path: &str, who: &str, body: &str) -> Answer {
        self.send("POST", path, who, body)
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

/// The controlling page of a test of a long move: control taken as `page`, the tool at the
/// move's start, its events read (and acknowledged) for half a second.
pub fn reading_page(b: &Bench) -> (String, EventReader) {
    let start = b.post("/api/move", "page", r#"{"tool_mm": [60, 120, 60]}"#);
    assert_eq!(start.status, 200, "{}", start.text());
    let secret = b.secret("page").unwrap();
    let mut events = EventReader::open(b.addr, Some(&secret));
    events.read_for(Duration::from_millis(500), true);
    (secret, events)
}

/// The examples of `docs/CONSOLE_API.md`: for each `### METHOD PATH`, its `Body:` and `Reply:`
/// (with whether it is abridged).
pub struct Documented {
    sections: HashMap<String, Section>,
}

/// A section's body example, and its reply example with whether it is abridged.
type Section = (Option<Value>, Option<(Value, bool)>);

impl Documented {
    pub fn read() -> Documented {
        let doc = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/CONSOLE_API.md"));
        let mut sections = HashMap::new();
        for section in doc.split("\n### ").skip(1) {
            let (head, rest) = section.split_once('\n').unwrap();
            let (mut body, mut reply) = (None, None);
            let mut label = "";
            let mut lines = rest.lines();
            while let Some(line) = lines.next() {
                if line.starts_with("## ") {
                    break;
                }
                if line.starts_with("Body") || line.starts_with("Reply") {
                    label = line;
                }
                if line == "```json" {
                    let block: Vec<&str> = lines.by_ref().take_while(|l| *l != "```").collect();
                    let value: Value = serde_json::from_str(&block.join("\n"))
                        .unwrap_or_else(|e| panic!("{head}: an example that is no JSON: {e}"));
                    if label.starts_with("Body") {
                        body = Some(value);
                    } else {
                        reply = Some((value, label.contains("abridged")));
                    }
                }
            }
            sections.insert(head.trim().to_owned(), (body, reply));
        }
        Documented { sections }
    }

    /// The documented body of `route` (`METHOD PATH`).
    pub fn body(&self, route: &str) -> String {
        let (body, _) = &self.sections[route];
        body.as_ref()
            .unwrap_or_else(|| panic!("{route} documents no body"))
            .to_string()
    }

    /// `answer` to `route` has the documented reply's shape.
    pub fn check(&self, route: &str, answer: &Answer) {
        let (_, reply) = self
            .sections
            .get(route)
            .unwrap_or_else(|| panic!("{route} is not documented"));
        let (doc, abridged) = reply
            .as_ref()
            .unwrap_or_else(|| panic!("{route} documents no reply"));
        assert_eq!(answer.status, 200, "{route}: {}", answer.text());
        if let Err(at) = same_shape(doc, &answer.json(), route, *abridged) {
            panic!(
                "docs/CONSOLE_API.md's {route} is not what it answers: {at}\nanswered {}",
                answer.text()
            );
        }
    }
}

/// Whether `real` has `doc`'s shape: the same keys (only some of them, when `abridged`), the
/// same kinds of value; `null` on either side matches anything (a value that may be absent);
/// arrays by their first elements; a tagged enum (a `kind`) by its tag only.
fn same_shape(doc: &Value, real: &Value, at: &str, abridged: bool) -> Result<(), String> {
    match (doc, real) {
        (Value::Null, _) | (_, Value::Null) => Ok(()),
        (Value::Object(d), Value::Object(r)) => {
            if d.contains_key("kind") && r.contains_key("kind") {
                return Ok(());
            }
            for k in d.keys() {
                if !r.contains_key(k) {
                    return Err(format!("{at}.{k} is documented but not answered"));
                }
            }
            if !abridged {
                for k in r.keys() {
                    if !d.contains_key(k) {
                        return Err(format!("{at}.{k} is answered but not documented"));
                    }
                }
            }
            for (k, v) in d {
                same_shape(v, &r[k], &format!("{at}.{k}"), false)?;
            }
            Ok(())
        }
        (Value::Array(d), Value::Array(r)) => match (d.first(), r.first()) {
            (Some(a), Some(b)) => same_shape(a, b, &format!("{at}[0]"), false),
            _ => Ok(()),
        },
        (Value::Number(_), Value::Number(_))
        | (Value::String(_), Value::String(_))
        | (Value::Bool(_), Value::Bool(_)) => Ok(()),
        _ => Err(format!("{at}: documented {doc}, answered {real}")),
    }
}

/// An event stream read by hand, as a page reads it: each event's id noted, and (when asked)
/// acknowledged with the controller's secret a few times a second.
pub struct EventReader {
    stream: TcpStream,
    addr: SocketAddr,
    secret: Option<String>,
    pub last_id: u64,
    pub events: usize,
    pending: String,
}

impl EventReader {
    /// `GET /api/events` with `secret` as `X-Control` (a watcher's stream without).
    pub fn open(addr: SocketAddr, secret: Option<&str>) -> EventReader {
        let mut stream = TcpStream::connect(addr).unwrap();
        let control = secret.map(|s| format!("X-Control: {s}\r\n")).unwrap_or_default();
        write!(
            stream,
            "GET /api/events HTTP/1.1\r\nHost: {addr}\r\n{control}\r\n"
        )
        .unwrap();
        stream.set_read_timeout(Some(Duration::from_millis(100))).unwrap();
        EventReader {
            stream,
            addr,
            secret: secret.map(str::to_owned),
            last_id: 0,
            events: 0,
            pending: String::new(),
        }
    }

    /// Read for `how_long`, acknowledging what was read every 200 ms when `ack`.
    pub fn read_for(&mut self, how_long: Duration, ack: bool) {
        let t = Instant::now();
        let mut acked = Instant::now() - Duration::from_secs(1);
        let mut buf = [0u8; 8192];
        while t.elapsed() < how_long {
            if let Ok(n) = self.stream.read(&mut buf) {
                assert!(n > 0, "the event stream ended");
                self.pending.push_str(&String::from_utf8_lossy(&buf[..n]));
                for line in self.pending.split('\n') {
                    if let Some(id) = line.strip_prefix("id: ").and_then(|v| v.trim().parse().ok()) {
                        self.last_id = id;
                        self.events += 1;
                    }
                }
                let keep = self.pending.rfind('\n').map_or(0, |i| i + 1);
                self.pending.drain(..keep);
            }
            if ack && self.last_id > 0 && acked.elapsed() >= Duration::from_millis(200) {
                acked = Instant::now();
                let control = format!("X-Control: {}", self.secret.as_deref().unwrap_or(""));
                let body = format!("{{\"id\": {}}}", self.last_id);
                ask(self.addr, "POST", "/api/control/ack", &[&control], &body);
            }
        }
    }
}

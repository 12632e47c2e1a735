//! The bench's channels served live to the Foxglove app over the Foxglove WebSocket protocol
//! (the Foxglove SDK's server): the same topics as the recording and the zenoh session, CDR
//! with their `ros2msg` schemas, so the app's "Open connection" shows the arm, the camera and
//! the balls as they happen. Each channel's last message is sent to a client as it subscribes:
//! the URDF (latched), and the balls and the sorter's state, which come only as they change, are
//! in the app's panels whenever it connects or subscribes late (a stream's last message is a
//! period old at most).
//!
//! On loopback the SDK's server is bound where asked. Anywhere else the console's token rule
//! holds: the SDK's server listens on loopback only, and a gate in front of it lets through
//! only the WebSocket upgrades that carry the token (`ws://HOST:PORT/?token=…`), compared in
//! constant time; the rest get 401 and are closed. The SDK knows nothing of tokens, which is
//! why the gate is written here.

use std::collections::HashMap;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ::foxglove::websocket::{ChannelView, Client, ServerListener};
use ::foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use subtle::ConstantTimeEq;

use crate::keys::Qos;
use crate::recorder::Outlet;

/// Connections the gate carries at once; more are refused.
const MAX_GATED: usize = 16;
/// The most an upgrade request's head may be.
const MAX_HEAD: usize = 8 * 1024;
/// How long a client has to send its upgrade request.
const HEAD_TIMEOUT: Duration = Duration::from_secs(5);

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FoxgloveError {
    /// Not `HOST:PORT` with an IP address.
    #[error("--foxglove `{0}`: not an address and port (e.g. 127.0.0.1:8765)")]
    Address(String),
    /// Off loopback without a token.
    #[error("--foxglove {0}: beyond loopback the Foxglove server needs a token")]
    NeedsToken(SocketAddr),
    /// The SDK's server or the gate could not listen.
    #[error("--foxglove {addr}: {why}")]
    Listen {
        /// Where.
        addr: String,
        /// Why not.
        why: String,
    },
}

/// Each topic's channel and last message (its CDR, its log time), by topic.
type Latched = Arc<Mutex<HashMap<String, (Arc<RawChannel>, Vec<u8>, u64)>>>;

/// Sends a topic's last message to the client that subscribes to it.
struct SendLatched(Latched);

impl ServerListener for SendLatched {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let latched = self.0.lock().ok().and_then(|l| l.get(channel.topic()).cloned());
        if let Some((raw, cdr, ns)) = latched {
            let meta = PartialMetadata { log_time: Some(ns) };
            raw.log_with_meta_to_sink(&cdr, meta, client.sink_id());
        }
    }
}

/// The Foxglove server while it runs; stopped (its clients closed) when dropped.
pub struct FoxgloveServer {
    context: Arc<Context>,
    latched: Latched,
    server: Option<::foxglove::WebSocketServerHandle>,
    addr: SocketAddr,
    token: Option<String>,
    gate_closing: Arc<AtomicBool>,
}

impl FoxgloveServer {
    /// Serve at `addr` (`127.0.0.1:8765` is the app's default); beyond loopback `token` is
    /// required of every client.
    pub fn start(addr: &str, token: Option<&str>) -> Result<FoxgloveServer, FoxgloveError> {
        let want: SocketAddr = addr
            .parse()
            .map_err(|_| FoxgloveError::Address(addr.to_owned()))?;
        let loopback = want.ip().is_loopback();
        let token = match (loopback, token) {
            (true, _) => None,
            (false, Some(t)) => Some(t.to_owned()),
            (false, None) => return Err(FoxgloveError::NeedsToken(want)),
        };
        let listen_failed = |why: String| FoxgloveError::Listen {
            addr: addr.to_owned(),
            why,
        };
        // The gate first: the address asked for is taken before anything else starts.
        let gate = match &token {
            Some(_) => Some(TcpListener::bind(want).map_err(|e| listen_failed(e.to_string()))?),
            None => None,
        };
        let context = Context::new();
        let latched = Latched::default();
        let (host, port) = match &gate {
            Some(_) => ("127.0.0.1".to_owned(), 0),
            None => (want.ip().to_string(), want.port()),
        };
        let server = WebSocketServer::new()
            .name("hephaestus")
            .bind(host, port)
            .context(&context)
            .listener(Arc::new(SendLatched(latched.clone())))
            .start_blocking()
            .map_err(|e| listen_failed(e.to_string()))?;
        let inner = SocketAddr::from(([127, 0, 0, 1], server.port()));
        let gate_closing = Arc::new(AtomicBool::new(false));
        let addr = match (gate, &token) {
            (Some(listener), Some(t)) => {
                let bound = listener.local_addr().map_err(|e| listen_failed(e.to_string()))?;
                let (t, closing) = (t.clone(), gate_closing.clone());
                std::thread::Builder::new()
                    .name("foxglove-gate".into())
                    .spawn(move || gate_loop(&listener, inner, &t, &closing))
                    .map_err(|e| listen_failed(e.to_string()))?;
                bound
            }
            _ => SocketAddr::new(want.ip(), server.port()),
        };
        Ok(FoxgloveServer {
            context,
            latched,
            server: Some(server),
            addr,
            token,
            gate_closing,
        })
    }

    /// Where the app connects: `ws://HOST:PORT` (with `?token=…` beyond loopback).
    pub fn url(&self) -> String {
        match &self.token {
            Some(t) => format!("ws://{}/?token={t}", self.addr),
            None => format!("ws://{}", self.addr),
        }
    }

    /// The address it serves at.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// An outlet the bench's topics go out through, each a channel of its own.
    pub fn outlet(&self) -> Box<dyn Outlet> {
        Box::new(FoxgloveOutlet {
            context: self.context.clone(),
            latched: self.latched.clone(),
            channels: HashMap::new(),
        })
    }
}

impl Drop for FoxgloveServer {
    fn drop(&mut self) {
        self.gate_closing.store(true, Ordering::SeqCst);
        // Wake the gate's accept so it sees it is closing.
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_millis(200));
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
    }
}

/// The topics as Foxglove channels, made as each first comes.
struct FoxgloveOutlet {
    context: Arc<Context>,
    latched: Latched,
    channels: HashMap<String, Option<Arc<RawChannel>>>,
}

impl Outlet for FoxgloveOutlet {
    fn put(&mut self, topic: &str, ty: &'static str, _qos: Qos, ns: u64, cdr: &[u8]) {
        let context = &self.context;
        let channel = self.channels.entry(topic.to_owned()).or_insert_with(|| {
            let schema = Schema::new(ty, "ros2msg", crate::types::msgdef(ty).into_bytes());
            let built = context
                .channel_builder(topic)
                .message_encoding("cdr")
                .schema(schema)
                .build_raw();
            // A channel the SDK refuses is said once; its topic is not served.
            built
                .map_err(|e| tracing::warn!("Foxglove: no channel for {topic}: {e}"))
                .ok()
        });
        if let Some(channel) = channel {
            // Every topic's, not only the transient-local ones': a client subscribes a while
            // after a channel is advertised, and a topic sent only as it changes (the balls)
            // would stay empty for it until the next change.
            if let Ok(mut latched) = self.latched.lock() {
                match latched.get_mut(topic) {
                    Some(last) => {
                        last.1.clear();
                        last.1.extend_from_slice(cdr);
                        last.2 = ns;
                    }
                    None => {
                        latched.insert(topic.to_owned(), (channel.clone(), cdr.to_vec(), ns));
                    }
                }
            }
            channel.log_with_meta(cdr, PartialMetadata { log_time: Some(ns) });
        }
    }
}

/// Accept clients at the gate, each on a thread of its own, at most [`MAX_GATED`] at once.
fn gate_loop(listener: &TcpListener, inner: SocketAddr, token: &str, closing: &AtomicBool) {
    let open = Arc::new(AtomicUsize::new(0));
    for client in listener.incoming() {
        if closing.load(Ordering::SeqCst) {
            return;
        }
        let Ok(client) = client else { continue };
        if open.fetch_add(1, Ordering::SeqCst) >= MAX_GATED {
            open.fetch_sub(1, Ordering::SeqCst);
            let _ = refuse(client, "503 Service Unavailable", "too many clients\n");
            continue;
        }
        let (token, open) = (token.to_owned(), open.clone());
        let spawned = std::thread::Builder::new()
            .name("foxglove-client".into())
            .spawn(move || {
                if let Err(e) = carry(client, inner, &token) {
                    tracing::debug!("Foxglove gate: {e}");
                }
                open.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            tracing::warn!("Foxglove gate: no thread for a client");
        }
    }
}

fn refuse(mut client: TcpStream, status: &str, why: &str) -> std::io::Result<()> {
    let reply = format!(
        "HTTP/1.1 {status}\r\nContent-Type: text/plain\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{why}",
        why.len()
    );
    client.write_all(reply.as_bytes())
}

/// Read the upgrade request's head (bounded in size and time); through to the SDK's server if
/// it carries the token, refused if not.
fn carry(mut client: TcpStream, inner: SocketAddr, token: &str) -> std::io::Result<()> {
    client.set_read_timeout(Some(HEAD_TIMEOUT))?;
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 1024];
    while !head.windows(4).any(|w| w == b"\r\n\r\n") {
        if head.len() > MAX_HEAD {
            return refuse(client, "431 Request Header Fields Too Large", "a head too long\n");
        }
        let n = client.read(&mut buf)?;
        if n == 0 {
            return Ok(());
        }
        head.extend_from_slice(&buf[..n]);
    }
    if !carries_token(&head, token) {
        return refuse(
            client,
            "401 Unauthorized",
            "this Foxglove server needs its token: ws://HOST:PORT/?token=TOKEN\n",
        );
    }
    client.set_read_timeout(None)?;
    let mut server = TcpStream::connect(inner)?;
    server.write_all(&head)?;
    let (mut from_client, mut to_server) = (client.try_clone()?, server.try_clone()?);
    let upstream = std::thread::spawn(move || {
        let _ = std::io::copy(&mut from_client, &mut to_server);
        let _ = to_server.shutdown(std::net::Shutdown::Write);
    });
    let _ = std::io::copy(&mut server, &mut client);
    let _ = client.shutdown(std::net::Shutdown::Both);
    let _ = upstream.join();
    Ok(())
}

/// Whether the request line's query has `token=TOKEN` (constant time in the token).
fn carries_token(head: &[u8], token: &str) -> bool {
    let line = head.split(|&b| b == b'\r').next().unwrap_or_default();
    let line = String::from_utf8_lossy(line);
    let Some(target) = line.split(' ').nth(1) else {
        return false;
    };
    let Some((_, query)) = target.split_once('?') else {
        return false;
    };
    query
        .split('&')
        .filter_map(|pair| pair.strip_prefix("token="))
        .any(|given| bool::from(given.as_bytes().ct_eq(token.as_bytes())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_token_is_looked_for_in_the_request_lines_query_only() {
        let t = "0123456789abcdef0123456789abcdef";
        let ok = format!("GET /?token={t} HTTP/1.1\r\nHost: x\r\n\r\n");
        assert!(carries_token(ok.as_bytes(), t));
        let among = format!("GET /?a=1&token={t} HTTP/1.1\r\n\r\n");
        assert!(carries_token(among.as_bytes(), t));
        for bad in [
            "GET / HTTP/1.1\r\n\r\n".to_owned(),
            "GET /?token= HTTP/1.1\r\n\r\n".to_owned(),
            format!("GET /?token={}x HTTP/1.1\r\n\r\n", t),
            format!("GET / HTTP/1.1\r\nX-Token: token={t}\r\n\r\n"),
            format!("GET /?xtoken={t} HTTP/1.1\r\n\r\n"),
        ] {
            assert!(!carries_token(bad.as_bytes(), t), "{bad}");
        }
    }

    #[test]
    fn beyond_loopback_a_token_is_required_and_bad_addresses_are_named() {
        assert!(matches!(
            FoxgloveServer::start("0.0.0.0:0", None),
            Err(FoxgloveError::NeedsToken(_))
        ));
        for bad in ["localhost", "8765", "host:8765", ""] {
            assert!(matches!(
                FoxgloveServer::start(bad, None),
                Err(FoxgloveError::Address(_))
            ));
        }
    }
}

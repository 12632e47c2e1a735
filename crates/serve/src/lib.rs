//! A small HTTP/1.1 server for the bench's own services (the emulated workstation's camera,
//! the console): blocking handlers behind hyper on a tokio runtime of its own, with the limits
//! a service on a lab network needs. No client can take it down or hold up the others: headers
//! are bounded in size and in time, a body is bounded before it is read (a declared
//! `Content-Length` allocates nothing), handlers run a few at a time, and a request abandoned
//! while it waits for its turn is never handled. An accept error (out of file descriptors)
//! waits and goes on.
//!
//! Connections are capped; past the cap a connection that only waits (for a head, a body or
//! its turn; the slowloris kind) makes way for the newcomer, the oldest of the address that
//! holds the most first, while streams are capped per address and in all: a slot is always
//! there for a request the handler must see. The requests a service names urgent (the
//! console's STOP) skip the queue of turns and are handled at once.
//!
//! A reply is a whole body, or a stream ([`Reply::stream`]: server-sent events, MJPEG) that a
//! producer of its own feeds chunk by chunk until it says the end or the client stops reading
//! for a second; a connection that streams outlives the connection timeout.
//!
//! Owns the HTTP plumbing only; what a path answers is the handler's.
//!
//! ```
//! use hephaestus_serve::{Limits, Reply, Server};
//! let server = Server::spawn("127.0.0.1:0", Limits::default(), |request| {
//!     Reply::text(200, &format!("you asked for {}", request.path))
//! })?;
//! assert!(server.addr().port() > 0);
//! # Ok::<(), std::io::Error>(())
//! ```

use std::convert::Infallible;
use std::net::SocketAddr;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use http_body_util::{BodyExt, Either, Full, Limited};
use hyper::body::{Bytes, Frame, Incoming};
use hyper::header::{CONNECTION, CONTENT_LENGTH, CONTENT_TYPE};
use hyper::service::service_fn;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::sync::{Semaphore, oneshot};

mod registry;

use registry::{Conn, Phase, Registry, StreamSlot};

/// What a server allows each client.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Connections open at once; past it a waiting one makes way for a newcomer (or, when none
    /// waits, the newcomer is closed as it arrives).
    pub max_connections: usize,
    /// Handlers running at once (the others wait their turn).
    pub max_busy: usize,
    /// Urgent requests handled at once (beside the turns of the others).
    pub max_urgent: usize,
    /// Streamed replies open at once, in all.
    pub max_streams: usize,
    /// Streamed replies open at once to one address (a stream past it is answered 429).
    pub max_streams_per_addr: usize,
    /// Bytes of a request's head (request line and headers).
    pub max_header_bytes: usize,
    /// Bytes of a request's body.
    pub max_body_bytes: u64,
    /// Time for a request's head to arrive.
    pub header_timeout: Duration,
    /// Time for a request's body to arrive.
    pub body_timeout: Duration,
    /// Time a connection stays open, whatever it does.
    pub connection_timeout: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_connections: 128,
            max_busy: 4,
            max_urgent: 4,
            max_streams: 32,
            max_streams_per_addr: 8,
            max_header_bytes: 16 << 10,
            max_body_bytes: 64 << 10,
            header_timeout: Duration::from_secs(5),
            body_timeout: Duration::from_secs(5),
            connection_timeout: Duration::from_secs(60),
        }
    }
}

/// A request as a handler sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// `GET`, `POST`, …
    pub method: String,
    /// The path, without the query.
    pub path: String,
    /// The query, without the `?` (empty when none).
    pub query: String,
    /// The headers, names in lower case, values that are not text left out.
    pub headers: Vec<(String, String)>,
    /// The body (at most [`Limits::max_body_bytes`]).
    pub body: Vec<u8>,
}

impl Request {
    /// The value of query parameter `key`, as written.
    pub fn param(&self, key: &str) -> Option<&str> {
        self.query
            .split('&')
            .filter_map(|kv| kv.split_once('='))
            .find(|(k, _)| *k == key)
            .map(|(_, v)| v)
    }

    /// The value of header `name` (any case), the first if it is repeated.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// What feeds a streamed reply: the next chunk (waiting for it as long as it likes), or `None`
/// at the end. Dropped when the stream ends, for whatever reason, so a guard it holds tells
/// its owner the client has gone.
pub type Producer = Box<dyn FnMut() -> Option<Vec<u8>> + Send>;

/// How long a streaming client may leave a chunk unread before its stream is ended.
pub const STREAM_STALL: Duration = Duration::from_secs(1);

/// A handler's answer.
pub struct Reply {
    /// The HTTP status.
    pub status: u16,
    /// Its `Content-Type`.
    pub content_type: &'static str,
    /// Its body (empty for a stream).
    pub body: Vec<u8>,
    /// Headers beside `Content-Type` (`Cache-Control`, …).
    pub headers: Vec<(&'static str, String)>,
    /// The producer of a streamed body.
    pub stream: Option<Producer>,
}

impl std::fmt::Debug for Reply {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Reply")
            .field("status", &self.status)
            .field("content_type", &self.content_type)
            .field("body", &self.body.len())
            .field("headers", &self.headers)
            .field("stream", &self.stream.is_some())
            .finish()
    }
}

impl Reply {
    /// An answer of `status` with `body` of `content_type`.
    pub fn bytes(status: u16, content_type: &'static str, body: Vec<u8>) -> Reply {
        Reply {
            status,
            content_type,
            body,
            headers: Vec::new(),
            stream: None,
        }
    }

    /// A plain-text answer (a line).
    pub fn text(status: u16, message: &str) -> Reply {
        Reply::bytes(
            status,
            "text/plain; charset=utf-8",
            format!("{message}\n").into_bytes(),
        )
    }

    /// A 200 answer streamed chunk by chunk from `producer`, on a thread of its own (the
    /// server's handlers are free again at once), until it returns `None`, the client goes
    /// away, or the client leaves a chunk unread for [`STREAM_STALL`].
    pub fn stream(
        content_type: &'static str,
        producer: impl FnMut() -> Option<Vec<u8>> + Send + 'static,
    ) -> Reply {
        Reply {
            stream: Some(Box::new(producer)),
            ..Reply::bytes(200, content_type, Vec::new())
        }
    }

    /// With header `name: value` too.
    pub fn with_header(mut self, name: &'static str, value: impl Into<String>) -> Reply {
        self.headers.push((name, value.into()));
        self
    }
}

/// A running server; stops when dropped.
pub struct Server {
    addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

type Handler = Arc<dyn Fn(Request) -> Reply + Send + Sync>;
type Urgent = Arc<dyn Fn(&str, &str) -> bool + Send + Sync>;

/// What every connection shares.
struct Shared {
    limits: Limits,
    handler: Handler,
    urgent: Urgent,
    busy: Arc<Semaphore>,
    urgent_turns: Arc<Semaphore>,
    registry: Arc<Registry>,
}

impl Server {
    /// Listen on `addr` (port 0: any free one) and answer every request with `handler`.
    pub fn spawn(
        addr: &str,
        limits: Limits,
        handler: impl Fn(Request) -> Reply + Send + Sync + 'static,
    ) -> std::io::Result<Server> {
        Self::spawn_with_urgent(addr, limits, |_, _| false, handler)
    }

    /// As [`Server::spawn`], and the requests `urgent(method, path)` picks are handled as soon
    /// as their head and body are in, ahead of the queue of the others' turns (at most
    /// [`Limits::max_urgent`] at once): a STOP is not kept waiting behind a flood.
    pub fn spawn_with_urgent(
        addr: &str,
        limits: Limits,
        urgent: impl Fn(&str, &str) -> bool + Send + Sync + 'static,
        handler: impl Fn(Request) -> Reply + Send + Sync + 'static,
    ) -> std::io::Result<Server> {
        let listener = std::net::TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .thread_name("http")
            .enable_all()
            .build()?;
        let (stop, stopped) = oneshot::channel();
        let shared = Arc::new(Shared {
            limits,
            handler: Arc::new(handler),
            urgent: Arc::new(urgent),
            busy: Arc::new(Semaphore::new(limits.max_busy.max(1))),
            urgent_turns: Arc::new(Semaphore::new(limits.max_urgent.max(1))),
            registry: Arc::new(Registry::new(
                limits.max_connections,
                limits.max_streams,
                limits.max_streams_per_addr,
            )),
        });
        let thread = std::thread::Builder::new()
            .name("http-accept".into())
            .spawn(move || {
                runtime.block_on(accept(listener, shared, stopped));
                // Connections still open end with the runtime, now.
                runtime.shutdown_background();
            })?;
        Ok(Server {
            addr,
            stop: Some(stop),
            thread: Some(thread),
        })
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serve until the process ends.
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

async fn accept(listener: std::net::TcpListener, shared: Arc<Shared>, mut stopped: oneshot::Receiver<()>) {
    let Ok(listener) = tokio::net::TcpListener::from_std(listener) else {
        return;
    };
    loop {
        tokio::select! {
            _ = &mut stopped => return,
            accepted = listener.accept() => match accepted {
                Ok((stream, peer)) => {
                    // Every slot busy (none only waiting): the connection is closed at once.
                    let Some(conn) = shared.registry.admit(peer.ip()) else { continue };
                    tokio::spawn(connection(stream, conn, shared.clone()));
                }
                // Out of descriptors (or a connection reset before it was taken): wait for
                // one to be freed rather than spin, and go on.
                Err(_) => tokio::time::sleep(Duration::from_millis(50)).await,
            },
        }
    }
}

/// Takes the connection out of the registry when it ends, however it ends.
struct Leave(Arc<Registry>, Arc<Conn>);

impl Drop for Leave {
    fn drop(&mut self) {
        self.0.leave(&self.1);
    }
}

async fn connection(stream: tokio::net::TcpStream, conn: Arc<Conn>, shared: Arc<Shared>) {
    let _leave = Leave(shared.registry.clone(), conn.clone());
    let limits = shared.limits;
    let (served, for_service) = (shared.clone(), conn.clone());
    let service = service_fn(move |request| {
        let (shared, conn) = (served.clone(), for_service.clone());
        async move { Ok::<_, Infallible>(respond(request, shared, conn).await) }
    });
    let serving = hyper::server::conn::http1::Builder::new()
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout)
        .max_buf_size(limits.max_header_bytes.max(8192))
        .serve_connection(TokioIo::new(stream), service);
    tokio::pin!(serving);
    loop {
        tokio::select! {
            _ = &mut serving => return,
            () = conn.evicted() => return,
            _ = tokio::time::sleep(limits.connection_timeout) => {
                if !shared.registry.streaming(&conn) {
                    return;
                }
            }
        }
    }
}

/// A streamed body: the chunks a producer thread sends.
struct Streamed(tokio::sync::mpsc::Receiver<Bytes>);

impl hyper::body::Body for Streamed {
    type Data = Bytes;
    type Error = Infallible;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, Infallible>>> {
        self.0
            .poll_recv(cx)
            .map(|chunk| chunk.map(|c| Ok(Frame::data(c))))
    }
}

type Body = Either<Full<Bytes>, Streamed>;

/// Run `producer` on a thread of its own into a body, holding its stream's `slot` until it ends.
fn streamed(mut producer: Producer, slot: StreamSlot) -> Streamed {
    let (tx, rx) = tokio::sync::mpsc::channel::<Bytes>(2);
    let spawned = std::thread::Builder::new()
        .name("http-stream".into())
        .spawn(move || {
            let _slot = slot;
            'chunks: while let Some(chunk) = producer() {
                let mut chunk = Bytes::from(chunk);
                let since = Instant::now();
                loop {
                    match tx.try_send(chunk) {
                        Ok(()) => break,
                        Err(tokio::sync::mpsc::error::TrySendError::Full(back))
                            if since.elapsed() < STREAM_STALL =>
                        {
                            chunk = back;
                            std::thread::sleep(Duration::from_millis(5));
                        }
                        // Gone, or not reading: the stream ends (and the producer with it).
                        Err(_) => break 'chunks,
                    }
                }
            }
        });
    // A thread that could not start dropped its sender: the client sees the body end at once.
    drop(spawned);
    Streamed(rx)
}

fn reply(reply: Reply, close: bool) -> hyper::Response<Body> {
    reply_streaming(reply, close, None)
}

fn reply_streaming(mut reply: Reply, close: bool, slot: Option<StreamSlot>) -> hyper::Response<Body> {
    let body = match (reply.stream.take(), slot) {
        (Some(producer), Some(slot)) => Either::Right(streamed(producer, slot)),
        _ => Either::Left(Full::new(Bytes::from(reply.body))),
    };
    let mut response = hyper::Response::new(body);
    *response.status_mut() =
        hyper::StatusCode::from_u16(reply.status).unwrap_or(hyper::StatusCode::INTERNAL_SERVER_ERROR);
    response.headers_mut().insert(
        CONTENT_TYPE,
        hyper::header::HeaderValue::from_static(reply.content_type),
    );
    for (name, value) in &reply.headers {
        // A value that is no header value is the handler's mistake: left out, not a failure.
        if let Ok(value) = hyper::header::HeaderValue::from_str(value) {
            response.headers_mut().insert(*name, value);
        }
    }
    if close {
        response
            .headers_mut()
            .insert(CONNECTION, hyper::header::HeaderValue::from_static("close"));
    }
    response
}

async fn respond(
    request: hyper::Request<Incoming>,
    shared: Arc<Shared>,
    conn: Arc<Conn>,
) -> hyper::Response<Body> {
    let limits = shared.limits;
    let (parts, body) = request.into_parts();
    let declared = parts
        .headers
        .get(CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .map(|v| v.trim().parse::<u64>());
    let too_large = || {
        let why = format!("a request body is at most {} bytes", limits.max_body_bytes);
        reply(Reply::text(413, &why), true)
    };
    match declared {
        Some(Ok(n)) if n > limits.max_body_bytes => return too_large(),
        Some(Err(_)) => return reply(Reply::text(400, "Content-Length is not a number"), true),
        _ => {}
    }
    let limited = Limited::new(body, usize::try_from(limits.max_body_bytes).unwrap_or(usize::MAX));
    let body = match tokio::time::timeout(limits.body_timeout, limited.collect()).await {
        Ok(Ok(collected)) => collected.to_bytes().to_vec(),
        Ok(Err(_)) => return too_large(),
        Err(_) => return reply(Reply::text(408, "the request body did not arrive in time"), true),
    };
    // Its turn (an urgent request's comes at once): a client that went away, or made way for
    // another, while waiting is never handled.
    let turns = if (shared.urgent)(parts.method.as_str(), parts.uri.path()) {
        &shared.urgent_turns
    } else {
        &shared.busy
    };
    let Ok(turn) = turns.clone().acquire_owned().await else {
        return reply(Reply::text(503, "the server is stopping"), true);
    };
    shared.registry.set(&conn, Phase::Handling);
    let request = Request {
        method: parts.method.as_str().to_owned(),
        path: parts.uri.path().to_owned(),
        query: parts.uri.query().unwrap_or("").to_owned(),
        headers: parts
            .headers
            .iter()
            .filter_map(|(k, v)| Some((k.as_str().to_owned(), v.to_str().ok()?.to_owned())))
            .collect(),
        body,
    };
    let handler = shared.handler.clone();
    let answered = tokio::task::spawn_blocking(move || {
        let _turn = turn;
        handler(request)
    })
    .await;
    let answer = match answered {
        Ok(r) if r.stream.is_some() => match shared.registry.open_stream(&conn) {
            Some(slot) => return reply_streaming(r, false, Some(slot)),
            // Its producer (and what it holds) goes with the refused reply.
            None => reply(
                Reply::text(429, "too many streams open from this address; close one"),
                true,
            ),
        },
        Ok(r) => reply(r, false),
        Err(_) => reply(Reply::text(500, "the handler failed"), true),
    };
    shared.registry.set(&conn, Phase::Waiting);
    answer
}

//! A small HTTP/1.1 server for the bench's own services (the emulated workstation's camera,
//! the console): blocking handlers behind hyper on a tokio runtime of its own, with the limits
//! a service on a lab network needs. No client can take it down or hold up the others: headers
//! are bounded in size and in time, a body is bounded before it is read (a declared
//! `Content-Length` allocates nothing), connections are capped (one past the cap is closed at
//! once, idle ones time out), handlers run a few at a time, and a request abandoned while it
//! waits for its turn is never handled. An accept error (out of file descriptors) waits and
//! goes on.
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
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use http_body_util::{BodyExt, Full, Limited};
use hyper::body::{Bytes, Incoming};
use hyper::header::{CONNECTION, CONTENT_LENGTH, CONTENT_TYPE};
use hyper::service::service_fn;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::sync::{OwnedSemaphorePermit, Semaphore, oneshot};

/// What a server allows each client.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Connections open at once; one more is closed as it arrives.
    pub max_connections: usize,
    /// Handlers running at once (the others wait their turn).
    pub max_busy: usize,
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
}

/// A handler's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// The HTTP status.
    pub status: u16,
    /// Its `Content-Type`.
    pub content_type: &'static str,
    /// Its body.
    pub body: Vec<u8>,
}

impl Reply {
    /// A plain-text answer (a line).
    pub fn text(status: u16, message: &str) -> Reply {
        Reply {
            status,
            content_type: "text/plain; charset=utf-8",
            body: format!("{message}\n").into_bytes(),
        }
    }
}

/// A running server; stops when dropped.
pub struct Server {
    addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

type Handler = Arc<dyn Fn(Request) -> Reply + Send + Sync>;

impl Server {
    /// Listen on `addr` (port 0: any free one) and answer every request with `handler`.
    pub fn spawn(
        addr: &str,
        limits: Limits,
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
        let handler: Handler = Arc::new(handler);
        let thread = std::thread::Builder::new()
            .name("http-accept".into())
            .spawn(move || {
                runtime.block_on(accept(listener, limits, handler, stopped));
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

async fn accept(
    listener: std::net::TcpListener,
    limits: Limits,
    handler: Handler,
    mut stopped: oneshot::Receiver<()>,
) {
    let Ok(listener) = tokio::net::TcpListener::from_std(listener) else {
        return;
    };
    let connections = Arc::new(Semaphore::new(limits.max_connections));
    let busy = Arc::new(Semaphore::new(limits.max_busy.max(1)));
    loop {
        tokio::select! {
            _ = &mut stopped => return,
            accepted = listener.accept() => match accepted {
                Ok((stream, _)) => {
                    // Past the cap the connection is closed at once: the others are served.
                    let Ok(permit) = connections.clone().try_acquire_owned() else { continue };
                    tokio::spawn(connection(stream, permit, limits, handler.clone(), busy.clone()));
                }
                // Out of descriptors (or a connection reset before it was taken): wait for
                // one to be freed rather than spin, and go on.
                Err(_) => tokio::time::sleep(Duration::from_millis(50)).await,
            },
        }
    }
}

async fn connection(
    stream: tokio::net::TcpStream,
    _permit: OwnedSemaphorePermit,
    limits: Limits,
    handler: Handler,
    busy: Arc<Semaphore>,
) {
    let service = service_fn(move |request| {
        let (handler, busy) = (handler.clone(), busy.clone());
        async move { Ok::<_, Infallible>(respond(request, limits, handler, busy).await) }
    });
    let serving = hyper::server::conn::http1::Builder::new()
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout)
        .max_buf_size(limits.max_header_bytes.max(8192))
        .serve_connection(TokioIo::new(stream), service);
    let _ = tokio::time::timeout(limits.connection_timeout, serving).await;
}

fn reply(reply: Reply, close: bool) -> hyper::Response<Full<Bytes>> {
    let mut response = hyper::Response::new(Full::new(Bytes::from(reply.body)));
    *response.status_mut() =
        hyper::StatusCode::from_u16(reply.status).unwrap_or(hyper::StatusCode::INTERNAL_SERVER_ERROR);
    response.headers_mut().insert(
        CONTENT_TYPE,
        hyper::header::HeaderValue::from_static(reply.content_type),
    );
    if close {
        response
            .headers_mut()
            .insert(CONNECTION, hyper::header::HeaderValue::from_static("close"));
    }
    response
}

async fn respond(
    request: hyper::Request<Incoming>,
    limits: Limits,
    handler: Handler,
    busy: Arc<Semaphore>,
) -> hyper::Response<Full<Bytes>> {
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
    // Its turn: a client that went away while waiting is never handled.
    let Ok(turn) = busy.acquire_owned().await else {
        return reply(Reply::text(503, "the server is stopping"), true);
    };
    let request = Request {
        method: parts.method.as_str().to_owned(),
        path: parts.uri.path().to_owned(),
        query: parts.uri.query().unwrap_or("").to_owned(),
        body,
    };
    let answered = tokio::task::spawn_blocking(move || {
        let _turn = turn;
        handler(request)
    })
    .await;
    match answered {
        Ok(r) => reply(r, false),
        Err(_) => reply(Reply::text(500, "the handler failed"), true),
    }
}

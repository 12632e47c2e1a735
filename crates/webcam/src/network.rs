//! Frames from a network camera: a JPEG snapshot endpoint (one GET per frame) or an MJPEG
//! stream (`multipart/x-mixed-replace`, one long GET whose parts are JPEGs, read on a
//! background thread that keeps the newest), as phones' and IP webcams' apps serve them. An
//! answer that is not a 2xx is an error, never a photo; a stream part must begin with the
//! boundary the stream declared; a stream that ends (the phone's app restarting) is asked for
//! again, waiting longer each time it fails, and frames come again once it is back.

use std::io::{BufRead, BufReader, Read};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use image::RgbImage;

use crate::{WebcamError, WebcamOptions};

/// The most bytes one frame may take: a 4K JPEG is a few MiB; anything past this is not a frame.
const MAX_FRAME_BYTES: u64 = 32 << 20;
/// The most a decoded frame may allocate (16384² RGB is 768 MiB: refused).
const MAX_DECODED_BYTES: u64 = 256 << 20;
/// The longest header line of a stream part.
const MAX_LINE: usize = 4096;
/// The first and the longest wait before a stream that ended is asked for again.
const RECONNECT_FIRST: Duration = Duration::from_millis(100);
const RECONNECT_MOST: Duration = Duration::from_secs(5);

/// A camera reached over HTTP.
pub struct NetworkCamera {
    url: String,
    options: WebcamOptions,
    source: Source,
}

enum Source {
    /// One GET per frame.
    Snapshot(ureq::Agent),
    /// The newest part of a stream, kept by its reader thread.
    Stream(Arc<Newest>),
}

/// The newest JPEG of a stream, counted, and why the stream is down while it is.
#[derive(Default)]
struct Newest {
    state: Mutex<(u64, Option<Vec<u8>>, Option<String>)>,
    arrived: Condvar,
}

impl Newest {
    /// The stream is down for `why` (or up again: `None`).
    fn down(&self, why: Option<String>) {
        if let Ok(mut s) = self.state.lock() {
            s.2 = why;
        }
        self.arrived.notify_all();
    }
}

impl NetworkCamera {
    /// Connect to `url` (`http://HOST:PORT/PATH`) and take a first frame, which must be
    /// `options`' size (the size the camera was calibrated at).
    pub fn open(url: &str, options: WebcamOptions) -> Result<NetworkCamera, WebcamError> {
        check_url(url)?;
        let agent = agent(options.timeout, Some(options.timeout));
        let mut response = get(&agent, url)?;
        let content_type = response
            .headers()
            .get("content-type")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_owned();
        // The first frame, checked: the answer to this request, or a stream's first part
        // (whenever it came: the stream is checked, not waited on).
        let (source, first) = if let Some(boundary) = multipart_boundary(&content_type) {
            // A stream is one body that never ends: asked for again without a time for the
            // whole body, each frame waited for (at most `timeout`) as it is read.
            drop(response);
            let streaming = self::agent(options.timeout, None);
            let response = get(&streaming, url)?;
            let newest = Arc::new(Newest::default());
            let reader = BufReader::new(response.into_body().into_reader());
            let keep = newest.clone();
            let at = url.to_owned();
            std::thread::Builder::new()
                .name("network-camera".into())
                .spawn(move || follow_stream(reader, &boundary, &keep, &streaming, &at))
                .map_err(|e| network(url, e))?;
            let first = part_after(&newest, 0, options.timeout)?;
            (Source::Stream(newest), first)
        } else {
            (Source::Snapshot(agent), read_body(url, &mut response)?)
        };
        frame_of(url, &first, options)?;
        Ok(NetworkCamera {
            url: url.to_owned(),
            options,
            source,
        })
    }

    /// A frame taken after this call.
    pub fn frame(&mut self) -> Result<RgbImage, WebcamError> {
        let bytes = match &self.source {
            Source::Snapshot(agent) => {
                let mut response = get(agent, &self.url)?;
                read_body(&self.url, &mut response)?
            }
            Source::Stream(newest) => {
                let seen = newest.state.lock().map(|s| s.0).unwrap_or(0);
                part_after(newest, seen, self.options.timeout)?
            }
        };
        frame_of(&self.url, &bytes, self.options)
    }
}

/// `url` as a camera's: `http://HOST[:PORT]/PATH`, parsed (a malformed one is bad input, not
/// a camera that did not answer).
fn check_url(url: &str) -> Result<(), WebcamError> {
    let bad = |why: &str| WebcamError::BadUrl {
        url: url.to_owned(),
        why: why.to_owned(),
    };
    if !url.starts_with("http://") {
        return Err(bad(
            "only http:// URLs are served by cameras on a LAN (no TLS here)",
        ));
    }
    let uri: ureq::http::Uri = url
        .parse()
        .map_err(|e: ureq::http::uri::InvalidUri| bad(&e.to_string()))?;
    if uri.host().is_none_or(str::is_empty) {
        return Err(bad("it names no host"));
    }
    // The parser keeps a port past 65535 as written; a socket has none.
    let port = uri
        .authority()
        .and_then(|a| a.as_str().rsplit_once(':'))
        .map(|(_, p)| p);
    if port.is_some_and(|p| !p.ends_with(']') && p.parse::<u16>().is_err()) {
        return Err(bad("its port is not 0–65535"));
    }
    Ok(())
}

/// An HTTP client waiting at most `timeout` to connect and for an answer's head, and `body`
/// for a whole body (none: a stream's).
fn agent(timeout: Duration, body: Option<Duration>) -> ureq::Agent {
    ureq::Agent::config_builder()
        // A camera answers with its frames; a redirect (to a login page) is no frame.
        .max_redirects(0)
        // A camera is on the bench's own network (or loopback): never behind the proxy the
        // environment names for the internet (`http_proxy`), which would not reach it.
        .proxy(None)
        .timeout_connect(Some(timeout))
        .timeout_recv_response(Some(timeout))
        .timeout_recv_body(body)
        .build()
        .into()
}

/// `GET url`, answered with a 2xx: any other status is an error naming it, never a photo.
fn get(agent: &ureq::Agent, url: &str) -> Result<ureq::http::Response<ureq::Body>, WebcamError> {
    let response = agent.get(url).call().map_err(|e| network(url, e))?;
    let status = response.status();
    if !status.is_success() {
        return Err(network(url, format!("the camera answered {status}, not a frame")));
    }
    Ok(response)
}

fn network(url: &str, e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> WebcamError {
    WebcamError::Network {
        url: url.to_owned(),
        source: e.into(),
    }
}

/// The boundary of a `multipart/x-mixed-replace; boundary=…` stream.
fn multipart_boundary(content_type: &str) -> Option<String> {
    let (kind, params) = content_type.split_once(';')?;
    if !kind.trim().eq_ignore_ascii_case("multipart/x-mixed-replace") {
        return None;
    }
    params.split(';').find_map(|p| {
        let (k, v) = p.split_once('=')?;
        let v = v.trim().trim_matches('"');
        (k.trim().eq_ignore_ascii_case("boundary") && !v.is_empty())
            .then(|| v.trim_start_matches("--").to_owned())
    })
}

fn read_body(url: &str, response: &mut ureq::http::Response<ureq::Body>) -> Result<Vec<u8>, WebcamError> {
    response
        .body_mut()
        .with_config()
        .limit(MAX_FRAME_BYTES)
        .read_to_vec()
        .map_err(|e| network(url, e))
}

/// Wait (at most `timeout`) for a part later than the `seen`-th; when none comes and the stream
/// is down, why.
fn part_after(newest: &Newest, seen: u64, timeout: Duration) -> Result<Vec<u8>, WebcamError> {
    let deadline = Instant::now() + timeout;
    let stopped = || WebcamError::Stream("the stream reader stopped".into());
    let mut state = newest.state.lock().map_err(|_| stopped())?;
    loop {
        if state.0 > seen
            && let Some(bytes) = &state.1
        {
            return Ok(bytes.clone());
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(match &state.2 {
                Some(why) => WebcamError::Stream(why.clone()),
                None => WebcamError::Timeout(timeout),
            });
        }
        state = newest.arrived.wait_timeout(state, left).map_err(|_| stopped())?.0;
    }
}

/// Read the stream into `newest` for as long as the camera that reads it is there; each time it
/// ends or breaks, ask `url` for it again through `agent`, the wait doubling from
/// [`RECONNECT_FIRST`] to [`RECONNECT_MOST`] while it stays down.
fn follow_stream(
    reader: impl BufRead + 'static,
    boundary: &str,
    newest: &Arc<Newest>,
    agent: &ureq::Agent,
    url: &str,
) {
    let mut stream: Result<(Box<dyn BufRead>, String), WebcamError> =
        Ok((Box::new(reader), boundary.to_owned()));
    let mut wait = RECONNECT_FIRST;
    loop {
        let why = match stream {
            Ok((mut reader, boundary)) => {
                let (why, parts) = read_stream(&mut reader, &boundary, newest);
                if parts > 0 {
                    wait = RECONNECT_FIRST;
                }
                why
            }
            Err(e) => e.to_string(),
        };
        if Arc::strong_count(newest) == 1 {
            return;
        }
        newest.down(Some(format!(
            "{why}; asking for it again in {:.1} s",
            wait.as_secs_f64()
        )));
        // Slept in steps, so a camera dropped meanwhile ends the thread soon.
        let until = Instant::now() + wait;
        while Instant::now() < until {
            if Arc::strong_count(newest) == 1 {
                return;
            }
            std::thread::sleep(Duration::from_millis(20).min(until - Instant::now()));
        }
        wait = (wait * 2).min(RECONNECT_MOST);
        stream = get(agent, url).and_then(|r| {
            let declared = (r.headers().get("content-type"))
                .and_then(|v| v.to_str().ok())
                .and_then(multipart_boundary)
                .ok_or_else(|| network(url, "the camera no longer answers with a stream"))?;
            Ok((
                Box::new(BufReader::new(r.into_body().into_reader())) as Box<dyn BufRead>,
                declared,
            ))
        });
    }
}

/// Read parts of a multipart stream into `newest` until it ends or breaks, or the camera that
/// reads them is gone: why it stopped, and how many parts came.
fn read_stream(reader: &mut dyn BufRead, boundary: &str, newest: &Arc<Newest>) -> (String, u64) {
    let marker = format!("--{boundary}");
    let mut parts = 0;
    // A part read to its end without a length ends on the next one's boundary line.
    let mut bounded = false;
    let why = loop {
        if Arc::strong_count(newest) == 1 {
            break "the camera was closed".to_owned();
        }
        match next_part(reader, &marker, &mut bounded) {
            Ok(Some(bytes)) => {
                parts += 1;
                if let Ok(mut s) = newest.state.lock() {
                    s.0 += 1;
                    s.1 = Some(bytes);
                    s.2 = None;
                }
                newest.arrived.notify_all();
            }
            Ok(None) => break "the camera ended its stream".to_owned(),
            Err(e) => break e.to_string(),
        }
    };
    (why, parts)
}

/// Why a stream's part is no frame.
#[derive(Debug, thiserror::Error)]
enum PartError {
    /// The connection failed mid-part.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// A line (or a body without a length) longer than any frame.
    #[error("a stream part runs on past any camera frame")]
    RunsOn,
    /// A `Content-Length` that is no number.
    #[error("bad Content-Length `{0}`")]
    BadLength(String),
    /// A declared length no frame has.
    #[error("a {0}-byte part is no camera frame")]
    TooLarge(u64),
    /// A part that does not begin with the boundary the stream declared.
    #[error("a stream part without the declared boundary `{marker}` (it began `{began}`)")]
    NoBoundary {
        /// The boundary line expected.
        marker: String,
        /// The line that came instead (its start).
        began: String,
    },
}

/// One line with its line end, of at most `limit` bytes; empty at the end of the stream.
fn read_line(reader: &mut dyn BufRead, limit: u64) -> Result<Vec<u8>, PartError> {
    let mut line = Vec::new();
    reader.take(limit + 1).read_until(b'\n', &mut line)?;
    if line.len() as u64 > limit {
        return Err(PartError::RunsOn);
    }
    Ok(line)
}

/// The next part's body. A part is the boundary line, its headers, a blank line, and either
/// `Content-Length` bytes or (without one) everything up to the line that starts the next part;
/// the stream reader is left just past a boundary line either way. `None` when the stream
/// ends (or its closing boundary, `--BOUNDARY--`, comes); a part that does not begin with the
/// declared boundary is an error, not a frame.
///
/// `bounded` says the boundary line of this part was read already (by the part before, read to
/// its end without a length); it is set when this one ends so.
fn next_part(
    reader: &mut dyn BufRead,
    marker: &str,
    bounded: &mut bool,
) -> Result<Option<Vec<u8>>, PartError> {
    let is_boundary = |line: &[u8]| line.starts_with(marker.as_bytes());
    let is_closing = |line: &[u8]| {
        let text = String::from_utf8_lossy(line);
        text.trim_end() == format!("{marker}--")
    };
    let mut length = None;
    let mut seen = std::mem::take(bounded);
    loop {
        let line = read_line(reader, MAX_LINE as u64)?;
        if line.is_empty() {
            return Ok(None);
        }
        let text = String::from_utf8_lossy(&line);
        let text = text.trim_end();
        if is_boundary(&line) {
            if is_closing(&line) {
                return Ok(None);
            }
            seen = true;
            continue;
        }
        if !seen {
            // The blank line after the previous part's body, then the boundary, must come.
            if text.is_empty() {
                continue;
            }
            return Err(PartError::NoBoundary {
                marker: marker.to_owned(),
                began: text.chars().take(40).collect(),
            });
        }
        if text.is_empty() {
            break;
        }
        if let Some((k, v)) = text.split_once(':')
            && k.trim().eq_ignore_ascii_case("content-length")
        {
            length = Some(
                v.trim()
                    .parse::<u64>()
                    .map_err(|_| PartError::BadLength(v.trim().to_owned()))?,
            );
        }
    }
    let body = match length {
        Some(n) if n > MAX_FRAME_BYTES => return Err(PartError::TooLarge(n)),
        Some(n) => {
            let mut body = vec![0; n as usize];
            reader.read_exact(&mut body)?;
            body
        }
        None => {
            let mut body = Vec::new();
            loop {
                let line = read_line(reader, MAX_FRAME_BYTES - body.len() as u64)?;
                if line.is_empty() {
                    break;
                }
                if is_boundary(&line) {
                    // The next part begins (unless this was the stream's closing boundary).
                    *bounded = !is_closing(&line);
                    break;
                }
                body.extend_from_slice(&line);
            }
            // The line end before the boundary belongs to the boundary.
            for end in [b'\n', b'\r'] {
                if body.last() == Some(&end) {
                    body.pop();
                }
            }
            body
        }
    };
    Ok(Some(body))
}

/// A JPEG (or any format the image crate reads) into RGB, within an allocation bound.
fn decode_jpeg(bytes: &[u8]) -> Result<RgbImage, WebcamError> {
    if crate::truncated_jpeg(bytes) {
        return Err(WebcamError::Decode(format!(
            "the camera sent a JPEG cut short ({} bytes, no end marker)",
            bytes.len()
        )));
    }
    let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| WebcamError::Image(image::ImageError::IoError(e)))?;
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_DECODED_BYTES);
    reader.limits(limits);
    reader
        .decode()
        .map(|img| img.to_rgb8())
        .map_err(WebcamError::from)
}

/// `bytes` decoded, and of the size `options` ask for.
fn frame_of(url: &str, bytes: &[u8], options: WebcamOptions) -> Result<RgbImage, WebcamError> {
    let frame = decode_jpeg(bytes)?;
    if (frame.width(), frame.height()) == (options.width, options.height) {
        Ok(frame)
    } else {
        Err(WebcamError::WrongSize {
            path: url.into(),
            want_w: options.width,
            want_h: options.height,
            got_w: frame.width(),
            got_h: frame.height(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::net::TcpListener;

    fn jpeg(width: u32, height: u32, shade: u8) -> Vec<u8> {
        let img = RgbImage::from_pixel(width, height, image::Rgb([shade, 100, 50]));
        let mut out = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90)
            .encode_image(&img)
            .expect("encodes");
        out
    }

    /// Serve each connection with `respond`'s bytes (given the connection's number), then close.
    fn serve(respond: impl Fn(usize) -> Vec<u8> + Send + 'static) -> String {
        let listener = TcpListener::bind("127.0.0.1:0").expect("binds");
        let addr = listener.local_addr().expect("has an address");
        std::thread::spawn(move || {
            for (k, stream) in listener.incoming().enumerate() {
                let Ok(mut stream) = stream else { return };
                let mut request = [0u8; 1024];
                let _ = stream.read(&mut request);
                let _ = stream.write_all(&respond(k));
            }
        });
        format!("http://{addr}/frame.jpg")
    }

    fn snapshot(body: &[u8]) -> Vec<u8> {
        let mut r = format!(
            "HTTP/1.1 200 OK\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
            body.len()
        )
        .into_bytes();
        r.extend_from_slice(body);
        r
    }

    fn options() -> WebcamOptions {
        WebcamOptions {
            width: 32,
            height: 24,
            timeout: Duration::from_secs(2),
        }
    }

    #[test]
    fn snapshots_are_fetched_anew_for_each_frame() {
        let url = serve(|k| snapshot(&jpeg(32, 24, 40 * k as u8)));
        let mut camera = NetworkCamera::open(&url, options()).expect("opens");
        let a = camera.frame().expect("a frame");
        let b = camera.frame().expect("another");
        assert_eq!(a.dimensions(), (32, 24));
        // Connection 0 was the check at opening; frames 1 and 2 differ in shade.
        assert!(a.get_pixel(5, 5)[0].abs_diff(b.get_pixel(5, 5)[0]) > 20);
    }

    /// A stream's answer: parts of `shades`, with or without their lengths, then its closing
    /// boundary.
    fn stream_of(shades: &[u8], with_length: bool) -> Vec<u8> {
        let mut r =
            b"HTTP/1.1 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=frame\r\n\r\n".to_vec();
        for &shade in shades {
            let body = jpeg(32, 24, shade);
            r.extend_from_slice(b"--frame\r\nContent-Type: image/jpeg\r\n");
            if with_length {
                r.extend_from_slice(format!("Content-Length: {}\r\n", body.len()).as_bytes());
            }
            r.extend_from_slice(b"\r\n");
            r.extend_from_slice(&body);
            r.extend_from_slice(b"\r\n");
        }
        r.extend_from_slice(b"--frame--\r\n");
        r
    }

    #[test]
    fn a_stream_that_ends_is_asked_for_again_and_its_frames_come_back() {
        for with_length in [true, false] {
            // Connections 0 (the look at opening) and 1: one stream; 2: the app restarted, its
            // stream again; then the app is gone (503).
            let url = serve(move |k| match k {
                0 | 1 => stream_of(&[10, 120, 240], with_length),
                2 => stream_of(&[30, 60, 90], with_length),
                _ => b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\n\r\n".to_vec(),
            });
            let mut camera = NetworkCamera::open(&url, options()).expect("opens");
            let mut shades = Vec::new();
            let t = Instant::now();
            let end = loop {
                match camera.frame() {
                    Ok(f) => shades.push(f.get_pixel(5, 5)[0]),
                    Err(e) => break e,
                }
                assert!(t.elapsed() < Duration::from_secs(20), "{shades:?}");
            };
            // Frames of the second stream came after the first ended.
            assert!(shades.iter().any(|&s| s < 100), "{with_length}: {shades:?}");
            let said = end.to_string();
            assert!(
                said.contains("503") && said.contains("asking for it again"),
                "{said}"
            );
        }
    }

    #[test]
    fn a_part_without_the_declared_boundary_is_no_frame() {
        let url = serve(|_| {
            let body = jpeg(32, 24, 90);
            let mut r = b"HTTP/1.1 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=frame\r\n\r\n--other\r\nContent-Type: image/jpeg\r\n\r\n".to_vec();
            r.extend_from_slice(&body);
            r
        });
        let e = NetworkCamera::open(&url, options()).err().expect("refused");
        assert!(
            e.to_string().contains("without the declared boundary `--frame`"),
            "{e}"
        );
    }

    #[test]
    fn a_stream_runs_past_the_timeout_frame_by_frame() {
        // A part every 100 ms for 3 s: longer than the 1 s a frame may take.
        let listener = TcpListener::bind("127.0.0.1:0").expect("binds");
        let addr = listener.local_addr().expect("has an address");
        std::thread::spawn(move || {
            for stream in listener.incoming() {
                let Ok(mut stream) = stream else { return };
                let mut request = [0u8; 1024];
                let _ = stream.read(&mut request);
                std::thread::spawn(move || {
                    let head =
                        b"HTTP/1.1 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=f\r\n\r\n";
                    if stream.write_all(head).is_err() {
                        return;
                    }
                    for k in 0..30u8 {
                        let body = jpeg(32, 24, k * 8);
                        let mut part = format!(
                            "--f\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\n\r\n",
                            body.len()
                        )
                        .into_bytes();
                        part.extend_from_slice(&body);
                        part.extend_from_slice(b"\r\n");
                        if stream.write_all(&part).is_err() {
                            return;
                        }
                        std::thread::sleep(Duration::from_millis(100));
                    }
                });
            }
        });
        let options = WebcamOptions {
            timeout: Duration::from_secs(1),
            ..options()
        };
        let mut camera = NetworkCamera::open(&format!("http://{addr}/stream"), options).expect("opens");
        let t0 = Instant::now();
        let mut frames = 0;
        while t0.elapsed() < Duration::from_millis(2500) {
            camera.frame().expect("a frame, however long the stream has run");
            frames += 1;
        }
        assert!(frames >= 15, "{frames} frames in 2.5 s");
    }

    #[test]
    fn a_malformed_url_is_bad_input_before_any_connection() {
        for url in [
            "http://[::1",
            "http://exa mple/x",
            "ftp://x/y",
            "http://127.0.0.1:99999/x",
            "http:///x",
        ] {
            match NetworkCamera::open(url, options()) {
                Err(WebcamError::BadUrl { .. }) => {}
                other => panic!("{url}: {:?}", other.err()),
            }
        }
    }

    #[test]
    fn bad_answers_are_clear_errors() {
        let wrong_size = serve(|_| snapshot(&jpeg(64, 48, 0)));
        let e = NetworkCamera::open(&wrong_size, options())
            .err()
            .expect("refused");
        assert!(e.to_string().contains("64×48"), "{e}");
        let not_jpeg = serve(|_| snapshot(b"<html>login</html>"));
        let e = NetworkCamera::open(&not_jpeg, options()).err().expect("refused");
        // The decoder's own error, kept as the source.
        assert!(matches!(e, WebcamError::Image(_)), "{e}");
        assert!(std::error::Error::source(&e).is_some(), "{e}");
        let huge = serve(|_| {
            b"HTTP/1.1 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=b\r\n\r\n--b\r\nContent-Length: 99999999999\r\n\r\n".to_vec()
        });
        let e = NetworkCamera::open(&huge, options()).err().expect("refused");
        assert!(e.to_string().contains("no camera frame"), "{e}");
        // Whatever the body, an answer that is not a 2xx is no photo.
        for status in [
            "404 Not Found",
            "302 Found",
            "500 Internal Server Error",
            "101 Switching Protocols",
        ] {
            let answer =
                format!("HTTP/1.1 {status}\r\nContent-Type: image/jpeg\r\nContent-Length: 0\r\n\r\n");
            let url = serve(move |_| answer.clone().into_bytes());
            let e = NetworkCamera::open(&url, options()).err().expect("refused");
            assert!(e.to_string().contains(&status[..3]), "{status}: {e}");
        }
        let e = NetworkCamera::open("https://example.com/x.jpg", options())
            .err()
            .expect("refused");
        assert!(e.to_string().contains("http://"), "{e}");
    }
}

//! Frames from a network camera: a JPEG snapshot endpoint (one GET per frame) or an MJPEG
//! stream (`multipart/x-mixed-replace`, one long GET whose parts are JPEGs, read on a
//! background thread that keeps the newest), as phones' and IP webcams' apps serve them.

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

/// The newest JPEG of a stream, counted, or why the stream ended.
#[derive(Default)]
struct Newest {
    state: Mutex<(u64, Option<Vec<u8>>, Option<String>)>,
    arrived: Condvar,
}

impl NetworkCamera {
    /// Connect to `url` (`http://HOST:PORT/PATH`) and take a first frame, which must be
    /// `options`' size (the size the camera was calibrated at).
    pub fn open(url: &str, options: WebcamOptions) -> Result<NetworkCamera, WebcamError> {
        check_url(url)?;
        let agent = agent(options.timeout, Some(options.timeout));
        let mut response = agent.get(url).call().map_err(|e| network(url, e))?;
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
            let response = self::agent(options.timeout, None)
                .get(url)
                .call()
                .map_err(|e| network(url, e))?;
            let newest = Arc::new(Newest::default());
            let reader = BufReader::new(response.into_body().into_reader());
            let keep = newest.clone();
            std::thread::Builder::new()
                .name("network-camera".into())
                .spawn(move || read_stream(reader, &boundary, &keep))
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
                let mut response = agent.get(&self.url).call().map_err(|e| network(&self.url, e))?;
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
        .timeout_connect(Some(timeout))
        .timeout_recv_response(Some(timeout))
        .timeout_recv_body(body)
        .build()
        .into()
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

/// Wait (at most `timeout`) for a part later than the `seen`-th.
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
        if let Some(why) = &state.2 {
            return Err(WebcamError::Stream(why.clone()));
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(WebcamError::Timeout(timeout));
        }
        state = newest.arrived.wait_timeout(state, left).map_err(|_| stopped())?.0;
    }
}

/// Read parts of a multipart stream into `newest` until it ends or breaks, or the camera that
/// reads them is gone (then `newest` is held by this thread alone).
fn read_stream(mut reader: impl BufRead, boundary: &str, newest: &Arc<Newest>) {
    let marker = format!("--{boundary}");
    let why = loop {
        if Arc::strong_count(newest) == 1 {
            return;
        }
        match next_part(&mut reader, &marker) {
            Ok(Some(bytes)) => {
                if let Ok(mut s) = newest.state.lock() {
                    s.0 += 1;
                    s.1 = Some(bytes);
                }
                newest.arrived.notify_all();
            }
            Ok(None) => break "the camera ended its stream".to_owned(),
            Err(e) => break e,
        }
    };
    if let Ok(mut s) = newest.state.lock() {
        s.2 = Some(why);
    }
    newest.arrived.notify_all();
}

/// One line with its line end, of at most `limit` bytes; empty at the end of the stream.
fn read_line(reader: &mut impl BufRead, limit: u64) -> Result<Vec<u8>, String> {
    let mut line = Vec::new();
    reader
        .take(limit + 1)
        .read_until(b'\n', &mut line)
        .map_err(|e| e.to_string())?;
    if line.len() as u64 > limit {
        return Err("a stream part runs on past any camera frame".into());
    }
    Ok(line)
}

/// The next part's body. A part is its headers, a blank line, and either `Content-Length`
/// bytes or (without one) everything up to the line that starts the next part; the stream
/// reader is left just past a boundary line either way. `None` when the stream ends.
fn next_part(reader: &mut impl BufRead, marker: &str) -> Result<Option<Vec<u8>>, String> {
    let is_boundary = |line: &[u8]| line.starts_with(marker.as_bytes());
    let mut length = None;
    let mut headers = 0;
    loop {
        let line = read_line(reader, MAX_LINE as u64)?;
        if line.is_empty() {
            return Ok(None);
        }
        let text = String::from_utf8_lossy(&line);
        let text = text.trim_end();
        if is_boundary(&line) || (headers == 0 && text.is_empty()) {
            // The boundary before this part (or the blank line after the previous one).
            continue;
        }
        if text.is_empty() {
            break;
        }
        headers += 1;
        if let Some((k, v)) = text.split_once(':')
            && k.trim().eq_ignore_ascii_case("content-length")
        {
            length = Some(
                v.trim()
                    .parse::<u64>()
                    .map_err(|_| format!("bad Content-Length `{v}`"))?,
            );
        }
    }
    let body = match length {
        Some(n) if n > MAX_FRAME_BYTES => return Err(format!("a {n}-byte part is no camera frame")),
        Some(n) => {
            let mut body = vec![0; n as usize];
            reader.read_exact(&mut body).map_err(|e| e.to_string())?;
            body
        }
        None => {
            let mut body = Vec::new();
            loop {
                let line = read_line(reader, MAX_FRAME_BYTES - body.len() as u64)?;
                if line.is_empty() || is_boundary(&line) {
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

    #[test]
    fn streams_give_their_newest_part_with_or_without_lengths() {
        for with_length in [true, false] {
            let url = serve(move |_| {
                let mut r =
                    b"HTTP/1.1 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=frame\r\n\r\n"
                        .to_vec();
                for shade in [10u8, 120, 240] {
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
            });
            let mut camera = NetworkCamera::open(&url, options()).expect("opens");
            // The stream ends after three parts: frames come until then, then a clear error.
            let mut shades = Vec::new();
            let end = loop {
                match camera.frame() {
                    Ok(f) => shades.push(f.get_pixel(5, 5)[0]),
                    Err(e) => break e,
                }
            };
            assert!(shades.len() <= 2, "{shades:?}");
            assert!(
                shades.iter().all(|&s| s > 60),
                "only parts after the first: {shades:?}"
            );
            assert!(end.to_string().contains("ended its stream"), "{end}");
        }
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
        let not_found = serve(|_| b"HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\n\r\n".to_vec());
        let e = NetworkCamera::open(&not_found, options()).err().expect("refused");
        assert!(e.to_string().contains("404"), "{e}");
        let e = NetworkCamera::open("https://example.com/x.jpg", options())
            .err()
            .expect("refused");
        assert!(e.to_string().contains("http://"), "{e}");
    }
}

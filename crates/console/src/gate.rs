//! Who may ask at all, checked before any route: the Host a loopback console answers to (its own
//! address, `localhost` and the other loopback names: a page of another site whose name is
//! rebound to 127.0.0.1 is turned away), the token (compared in constant time; weak ones
//! refused when the console starts), and a browser's fetch metadata: an API request made by a
//! page of another site, or of another port of this host, is refused whatever its method, so
//! no other page can move the arm, hold control or read the camera.
//!
//! The page itself gets the token once, in its address (`/?token=…`), trades it for a cookie
//! (`HttpOnly`, `SameSite=Strict`, named after the port) and loses it from the address bar;
//! scripts send `Authorization: Bearer TOKEN`.

use std::net::SocketAddr;

use hephaestus_serve::Request;
use subtle::ConstantTimeEq;

use crate::error::ApiError;

/// The least a token must hold: 16 random bytes' worth.
const TOKEN_BITS: f64 = 128.0;

/// Why a token was refused when the console started.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the token {0}; give one with 16 random bytes' worth (e.g. `openssl rand -hex 16`: 32 hex digits)")]
pub struct WeakToken(String);

/// Whether `token` may guard a console: URL-safe characters only, and at least 128 bits as its
/// alphabet counts them, with no character over a third of it (`aaaa…` holds no secret).
pub fn check_token(token: &str) -> Result<(), WeakToken> {
    if token.is_empty() {
        return Err(WeakToken("is empty".into()));
    }
    if let Some(c) = token
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.' | '~')))
    {
        return Err(WeakToken(format!(
            "has `{c}`: only letters, digits and - _ . ~ pass through a URL unchanged"
        )));
    }
    let has = |f: fn(&char) -> bool| token.chars().any(|c| f(&c));
    let hex_only = token
        .chars()
        .all(|c| c.is_ascii_digit() || ('a'..='f').contains(&c));
    let alphabet = if hex_only {
        16.0
    } else {
        let mut n = 0.0;
        if has(char::is_ascii_digit) {
            n += 10.0;
        }
        if has(char::is_ascii_lowercase) {
            n += 26.0;
        }
        if has(char::is_ascii_uppercase) {
            n += 26.0;
        }
        if has(|c| !c.is_ascii_alphanumeric()) {
            n += 4.0;
        }
        n
    };
    let bits = token.len() as f64 * f64::log2(alphabet);
    if bits < TOKEN_BITS {
        return Err(WeakToken(format!(
            "holds about {bits:.0} bits ({} characters of {alphabet:.0} kinds)",
            token.len()
        )));
    }
    let most = token
        .bytes()
        .map(|b| token.bytes().filter(|&c| c == b).count())
        .max()
        .unwrap_or(0);
    if most > (token.len() / 3).max(4) {
        return Err(WeakToken(format!(
            "repeats one character {most} times in {}",
            token.len()
        )));
    }
    Ok(())
}

/// `bytes` random bytes from the system, in hex.
pub(crate) fn random_hex(bytes: usize) -> std::io::Result<String> {
    use std::io::Read;
    let mut raw = vec![0u8; bytes];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut raw)?;
    Ok(raw.iter().map(|b| format!("{b:02x}")).collect())
}

/// Whether two secrets are the same, in time that does not depend on where they differ.
pub(crate) fn same_secret(a: &str, b: &str) -> bool {
    a.as_bytes().ct_eq(b.as_bytes()).into()
}

/// The console's door.
pub(crate) struct Gate {
    /// The token every request must carry, if any.
    pub(crate) token: Option<String>,
    /// The names a loopback console answers to (`127.0.0.1:PORT`, its own address, …); empty
    /// beyond loopback (the token guards it there).
    pub(crate) hosts: Vec<String>,
    /// The port, which names the page's cookie.
    pub(crate) port: u16,
}

impl Gate {
    /// The door of a console bound to `addr` (its port known), with `token`.
    pub(crate) fn new(addr: SocketAddr, token: Option<String>) -> Gate {
        let port = addr.port();
        let hosts = if addr.ip().is_loopback() {
            let own = match addr {
                SocketAddr::V4(a) => a.ip().to_string(),
                SocketAddr::V6(a) => format!("[{}]", a.ip()),
            };
            let mut names = vec![own, "127.0.0.1".into(), "localhost".into(), "[::1]".into()];
            names.dedup();
            names.iter().map(|n| format!("{n}:{port}")).collect()
        } else {
            Vec::new()
        };
        Gate { token, hosts, port }
    }

    /// The page's cookie that carries the token.
    pub(crate) fn cookie_name(&self) -> String {
        format!("hephaestus-token-{}", self.port)
    }

    /// `Set-Cookie` for the page that brought the right token in its address.
    pub(crate) fn cookie(&self) -> Option<String> {
        let token = self.token.as_ref()?;
        Some(format!(
            "{}={token}; HttpOnly; SameSite=Strict; Path=/",
            self.cookie_name()
        ))
    }

    /// Whether `request` may be answered at all; `page` for the page's own files, which any
    /// site may link to (they hold no state).
    pub(crate) fn check(&self, request: &Request, page: bool) -> Result<(), ApiError> {
        let host = request.header("host").unwrap_or("");
        if !self.hosts.is_empty() && !self.hosts.iter().any(|h| h == host) {
            return Err(ApiError::Host {
                host: host.to_owned(),
                expected: self.hosts[0].clone(),
            });
        }
        if let Some(token) = &self.token
            && !self.presented(request).is_some_and(|t| same_secret(t, token))
        {
            return Err(ApiError::Token);
        }
        if page {
            return Ok(());
        }
        // A browser says whose page asks (Sec-Fetch-Site, and Origin on most requests): only
        // the console's own, or a person typing the address.
        match request.header("sec-fetch-site") {
            None | Some("same-origin" | "none") => {}
            Some(other) => return Err(ApiError::CrossSite(format!("a {other} page"))),
        }
        if let Some(origin) = request.header("origin")
            && origin != format!("http://{host}")
        {
            return Err(ApiError::CrossSite(origin.to_owned()));
        }
        Ok(())
    }

    /// The token the request carries: `Authorization: Bearer`, `?token=`, or the page's cookie.
    fn presented<'r>(&self, request: &'r Request) -> Option<&'r str> {
        let bearer = request
            .header("authorization")
            .and_then(|a| a.strip_prefix("Bearer "));
        let cookie = request.header("cookie").and_then(|c| {
            let name = self.cookie_name();
            c.split(';')
                .filter_map(|kv| kv.trim().split_once('='))
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v)
        });
        bearer.or_else(|| request.param("token")).or(cookie)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(headers: &[(&str, &str)], query: &str) -> Request {
        Request {
            method: "GET".into(),
            path: "/api/state".into(),
            query: query.into(),
            headers: headers
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            body: Vec::new(),
        }
    }

    #[test]
    fn weak_tokens_are_refused_and_random_ones_pass() {
        for weak in [
            "",
            "s3cret",
            "0123456789abcdef0123456789abcde",
            "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa",
            "correct horse battery staple",
            "abcdefghijklmnopqrstuvw",
        ] {
            assert!(check_token(weak).is_err(), "{weak:?} passed");
        }
        let made = random_hex(16).unwrap();
        assert_eq!(made.len(), 32);
        check_token(&made).unwrap();
        check_token("Xq3_vN8-kR2pL9sT4wYb7z").unwrap();
    }

    #[test]
    fn a_loopback_console_answers_to_its_own_names_and_address() {
        let gate = Gate::new("127.0.0.2:8123".parse().unwrap(), None);
        for ok in ["127.0.0.2:8123", "127.0.0.1:8123", "localhost:8123"] {
            gate.check(&request(&[("host", ok)], ""), false).unwrap();
        }
        for bad in ["evil.example:8123", "127.0.0.2:9999", ""] {
            assert!(matches!(
                gate.check(&request(&[("host", bad)], ""), false),
                Err(ApiError::Host { .. })
            ));
        }
    }

    #[test]
    fn the_token_comes_as_a_bearer_a_parameter_or_the_cookie_and_another_site_is_refused() {
        let token = random_hex(16).unwrap();
        let gate = Gate::new("127.0.0.1:8000".parse().unwrap(), Some(token.clone()));
        let host = ("host", "127.0.0.1:8000");
        let bearer = format!("Bearer {token}");
        let cookie = format!("a=b; hephaestus-token-8000={token}");
        gate.check(&request(&[host, ("authorization", &bearer)], ""), false)
            .unwrap();
        gate.check(&request(&[host], &format!("token={token}")), false)
            .unwrap();
        gate.check(&request(&[host, ("cookie", &cookie)], ""), false)
            .unwrap();
        let other_port = format!("hephaestus-token-9000={token}");
        for refused in [
            request(&[host], ""),
            request(&[host], "token=wrong"),
            request(&[host, ("cookie", &other_port)], ""),
        ] {
            assert!(matches!(gate.check(&refused, false), Err(ApiError::Token)));
        }
        for (k, v) in [
            ("sec-fetch-site", "cross-site"),
            ("sec-fetch-site", "same-site"),
            ("origin", "http://evil.example"),
            ("origin", "null"),
        ] {
            let r = request(&[host, ("authorization", &bearer), (k, v)], "");
            assert!(
                matches!(gate.check(&r, false), Err(ApiError::CrossSite(_))),
                "{k}: {v}"
            );
            // The page's own files may be linked to from anywhere.
            gate.check(&r, true).unwrap();
        }
        let own = request(
            &[
                host,
                ("authorization", &bearer),
                ("origin", "http://127.0.0.1:8000"),
                ("sec-fetch-site", "same-origin"),
            ],
            "",
        );
        gate.check(&own, false).unwrap();
    }
}

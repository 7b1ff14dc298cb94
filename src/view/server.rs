//! HTTP plumbing: one thread per request, the token check, query strings, replies and errors
//! as JSON `{"error": "..."}` with a status that says whose fault it was.

use super::{routes, View};
use crate::error::Error;
use std::collections::HashMap;
use std::io::Read;
use std::sync::Arc;

/// The largest request body accepted (edits of a project are a few kilobytes).
const MAX_BODY: u64 = 1 << 20;

/// A request as the routes see it: method, path, decoded query and body.
pub struct Request {
    pub method: String,
    pub path: String,
    pub query: HashMap<String, String>,
    pub body: Vec<u8>,
}

/// What a route answers.
pub enum Reply {
    Json(serde_json::Value),
    /// Bytes with their content type.
    Bytes(Vec<u8>, &'static str),
    /// An error: HTTP status and a message for the page.
    Fail(u16, String),
}

impl Reply {
    pub fn bad(message: impl Into<String>) -> Reply {
        Reply::Fail(400, message.into())
    }
}

impl From<Error> for Reply {
    /// Settings, images and mismatches are the request's fault; the rest the server's.
    fn from(e: Error) -> Reply {
        let status = match &e {
            Error::Settings(_)
            | Error::Mismatch(_)
            | Error::BadImage { .. }
            | Error::Unsupported { .. } => 400,
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => 404,
            _ => 500,
        };
        Reply::Fail(status, e.to_string())
    }
}

impl Request {
    /// The query parameter `key`, or a 400 naming it.
    pub fn param(&self, key: &str) -> Result<&str, Reply> {
        self.query
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| Reply::bad(format!("{}: missing parameter `{key}`", self.path)))
    }

    /// The query parameter `key` as a number.
    pub fn number<T: std::str::FromStr>(&self, key: &str) -> Result<T, Reply> {
        let text = self.param(key)?;
        text.parse().map_err(|_| {
            Reply::bad(format!(
                "{}: parameter `{key}` = '{text}' is not a number",
                self.path
            ))
        })
    }

    /// The body as JSON (an empty body is `{}`).
    pub fn json(&self) -> Result<serde_json::Value, Reply> {
        if self.body.is_empty() {
            return Ok(serde_json::json!({}));
        }
        serde_json::from_slice(&self.body)
            .map_err(|e| Reply::bad(format!("{}: the body is not JSON: {e}", self.path)))
    }
}

/// `%XX` and `+` decoded; malformed escapes are kept as written.
fn decode(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'+' => out.push(b' '),
            b'%' if i + 2 < bytes.len() => {
                let hex = |c: u8| (c as char).to_digit(16);
                match (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                    (Some(h), Some(l)) => {
                        out.push((h * 16 + l) as u8);
                        i += 2;
                    }
                    _ => out.push(b'%'),
                }
            }
            b => out.push(b),
        }
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Splits `/path?a=1&b=2` into the decoded path and parameters.
pub fn split_url(url: &str) -> (String, HashMap<String, String>) {
    let (path, query) = url.split_once('?').unwrap_or((url, ""));
    let params = query
        .split('&')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (k, v) = p.split_once('=').unwrap_or((p, ""));
            (decode(k), decode(v))
        })
        .collect();
    (decode(path), params)
}

/// Equal strings, in a time that does not depend on where they differ.
fn same_token(given: &str, token: &str) -> bool {
    given.len() == token.len()
        && given
            .bytes()
            .zip(token.bytes())
            .fold(0u8, |acc, (a, b)| acc | (a ^ b))
            == 0
}

/// Serves requests until the listener closes, each on its own thread (long work runs as jobs,
/// so a request thread never waits on another).
pub fn run(server: tiny_http::Server, view: Arc<View>) {
    for request in server.incoming_requests() {
        let view = view.clone();
        std::thread::spawn(move || answer(&view, request));
    }
}

fn answer(view: &Arc<View>, mut request: tiny_http::Request) {
    let (path, query) = split_url(request.url());
    let reply = if !query
        .get("token")
        .is_some_and(|t| same_token(t, &view.token))
    {
        Reply::Fail(
            403,
            "this page needs the token of the address `tecpiv view` printed".into(),
        )
    } else {
        let mut body = Vec::new();
        let read = request
            .as_reader()
            .take(MAX_BODY + 1)
            .read_to_end(&mut body);
        if read.is_err() || body.len() as u64 > MAX_BODY {
            Reply::Fail(413, format!("{path}: the body is unreadable or over 1 MiB"))
        } else {
            let req = Request {
                method: request.method().as_str().to_string(),
                path,
                query,
                body,
            };
            routes::route(view, &req)
        }
    };
    let (status, bytes, kind) = match reply {
        Reply::Json(v) => (200, v.to_string().into_bytes(), "application/json"),
        Reply::Bytes(b, kind) => (200, b, kind),
        Reply::Fail(status, message) => (
            status,
            serde_json::json!({ "error": message })
                .to_string()
                .into_bytes(),
            "application/json",
        ),
    };
    let mut response = tiny_http::Response::from_data(bytes).with_status_code(status);
    for (name, value) in [
        ("Content-Type", kind),
        ("Cache-Control", "no-store"),
        ("X-Content-Type-Options", "nosniff"),
        ("Referrer-Policy", "no-referrer"),
    ] {
        if let Ok(h) = tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes()) {
            response.add_header(h);
        }
    }
    let _ = request.respond(response);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queries_are_decoded() {
        let (path, q) = split_url("/api/file?path=results%2Fa%20b.png&token=ab+c&x=");
        assert_eq!(path, "/api/file");
        assert_eq!(q["path"], "results/a b.png");
        assert_eq!(q["token"], "ab c");
        assert_eq!(q["x"], "");
        assert_eq!(split_url("/%zz").0, "/%zz");
        assert_eq!(split_url("/a%2").0, "/a%2");
    }

    #[test]
    fn tokens_compare_whole() {
        assert!(same_token("abc", "abc"));
        assert!(!same_token("abd", "abc"));
        assert!(!same_token("ab", "abc"));
        assert!(!same_token("", "abc"));
    }
}

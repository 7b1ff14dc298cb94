//! A small WebDriver client (the W3C protocol as JSON over HTTP) for Debian's chromium and
//! chromedriver: sessions, elements, clicks at viewport points, scripts and screenshots.

use super::http::{base64, request};
use serde_json::{json, Value};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub const CHROMIUM: &str = "/usr/bin/chromium";
pub const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

/// A headless chromium driven by its own chromedriver; both end with this value.
pub struct Browser {
    driver: Child,
    addr: String,
    session: String,
    _profile: tempfile::TempDir,
}

/// `None` (after saying why) where chromium or chromedriver is missing, unless
/// `TECPIV_REQUIRE_BROWSER=1`, where a missing browser fails the test.
pub fn browser() -> Option<Browser> {
    let missing: Vec<&str> = [CHROMIUM, CHROMEDRIVER]
        .into_iter()
        .filter(|p| !Path::new(p).is_file())
        .collect();
    if !missing.is_empty() {
        assert!(
            std::env::var("TECPIV_REQUIRE_BROWSER").map_or(true, |v| v != "1"),
            "TECPIV_REQUIRE_BROWSER=1 but {} missing (apt-get install chromium chromium-driver)",
            missing.join(" and ")
        );
        eprintln!("browser tests need {}: not run", missing.join(" and "));
        return None;
    }
    Some(Browser::start())
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

impl Browser {
    fn start() -> Browser {
        let port = free_port();
        let driver = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start chromedriver");
        let addr = format!("127.0.0.1:{port}");
        let deadline = Instant::now() + Duration::from_secs(20);
        while request(&addr, "GET", "/status", b"").map_or(true, |r| {
            !r.json()["value"]["ready"].as_bool().unwrap_or(false)
        }) {
            assert!(Instant::now() < deadline, "chromedriver did not start");
            std::thread::sleep(Duration::from_millis(100));
        }
        let profile = tempfile::tempdir().unwrap();
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": CHROMIUM,
                "args": ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                         "--window-size=1500,1100", "--force-device-scale-factor=1",
                         format!("--user-data-dir={}", profile.path().display())],
            },
        }}});
        let mut browser = Browser {
            driver,
            addr,
            session: String::new(),
            _profile: profile,
        };
        let v = browser.send("POST", "/session", caps);
        browser.session = v["sessionId"].as_str().expect("a session").to_string();
        browser
    }

    fn send(&self, method: &str, path: &str, body: Value) -> Value {
        let bytes = if method == "GET" {
            Vec::new()
        } else {
            body.to_string().into_bytes()
        };
        let r = request(&self.addr, method, path, &bytes).expect("chromedriver answers");
        let v = r.json();
        assert!(r.status < 300, "{method} {path}: {}", r.text());
        v["value"].clone()
    }

    fn session(&self, method: &str, path: &str, body: Value) -> Value {
        self.send(method, &format!("/session/{}{path}", self.session), body)
    }

    pub fn goto(&self, url: &str) {
        self.session("POST", "/url", json!({ "url": url }));
    }

    /// The element `css` selects (the first).
    pub fn find(&self, css: &str) -> String {
        let v = self.session(
            "POST",
            "/element",
            json!({"using": "css selector", "value": css}),
        );
        v[ELEMENT]
            .as_str()
            .unwrap_or_else(|| panic!("{css}: {v}"))
            .to_string()
    }

    pub fn click(&self, css: &str) {
        let e = self.find(css);
        self.session("POST", &format!("/element/{e}/click"), json!({}));
    }

    /// Runs `script` (a function body; `arguments` as given) and returns its value.
    pub fn script(&self, script: &str, args: Value) -> Value {
        self.session(
            "POST",
            "/execute/sync",
            json!({"script": script, "args": args}),
        )
    }

    /// Runs `script`, which calls `arguments[arguments.length - 1]` with its result.
    pub fn script_async(&self, script: &str, args: Value) -> Value {
        self.session(
            "POST",
            "/execute/async",
            json!({"script": script, "args": args}),
        )
    }

    /// A left click at the viewport point (x, y), as the mouse makes it.
    pub fn click_at(&self, x: i64, y: i64) {
        self.session(
            "POST",
            "/actions",
            json!({"actions": [{
                "type": "pointer", "id": "mouse", "parameters": {"pointerType": "mouse"},
                "actions": [
                    {"type": "pointerMove", "duration": 0, "x": x, "y": y, "origin": "viewport"},
                    {"type": "pointerDown", "button": 0},
                    {"type": "pointerUp", "button": 0},
                ],
            }]}),
        );
        self.session("DELETE", "/actions", json!({}));
    }

    /// Presses and releases `key` (a WebDriver key code such as "\u{E014}", arrow right).
    pub fn press(&self, key: &str) {
        self.session(
            "POST",
            "/actions",
            json!({"actions": [{
                "type": "key", "id": "keyboard",
                "actions": [{"type": "keyDown", "value": key}, {"type": "keyUp", "value": key}],
            }]}),
        );
        self.session("DELETE", "/actions", json!({}));
    }

    /// Waits until `script` returns a truthy value; fails after `seconds` with `what`.
    pub fn wait_for(&self, script: &str, seconds: u64, what: &str) -> Value {
        let deadline = Instant::now() + Duration::from_secs(seconds);
        loop {
            let v = self.script(script, json!([]));
            if !(v.is_null() || v == json!(false) || v == json!("") || v == json!(0)) {
                return v;
            }
            let status = self.script(
                "return document.getElementById('status').textContent",
                json!([]),
            );
            assert!(
                Instant::now() < deadline,
                "{what}: not after {seconds} s (page status: {status})"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// A PNG of the page as shown.
    pub fn screenshot(&self) -> Vec<u8> {
        base64(
            self.session("GET", "/screenshot", json!({}))
                .as_str()
                .expect("base64"),
        )
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let _ = request(
                &self.addr,
                "DELETE",
                &format!("/session/{}", self.session),
                b"",
            );
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

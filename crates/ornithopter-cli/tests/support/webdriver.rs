//! A small WebDriver client for the viewer's browser tests: Debian's chromium driven by
//! chromedriver over plain HTTP on localhost (a few requests; no client crate, whose
//! async stack would cost more to compile than this file). Shared by the unit test in
//! `src/report/viewer3d/tests/browser.rs` and the integration test `tests/viewer3d.rs`.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

/// W3C WebDriver's key for an element reference.
pub const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

pub fn find_program(names: &[&str]) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for n in names {
            let p = dir.join(n);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// One HTTP/1.1 exchange; returns the status and the body. chromedriver keeps the
/// connection open whatever the request says, so the body is read by its length.
pub fn http(
    port: u16,
    method: &str,
    path: &str,
    body: Option<&Value>,
) -> Result<(u16, Vec<u8>), String> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).map_err(|e| format!("connect: {e}"))?;
    s.set_read_timeout(Some(Duration::from_secs(60)))
        .map_err(|e| e.to_string())?;
    let body = body.map(Value::to_string).unwrap_or_default();
    let req = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json; charset=utf-8\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).map_err(|e| e.to_string())?;
    let mut raw = Vec::new();
    let mut buf = [0u8; 65536];
    let (split, length) = loop {
        let n = s.read(&mut buf).map_err(|e| format!("read: {e}"))?;
        if n == 0 {
            return Err(format!(
                "{method} {path}: connection closed before the headers"
            ));
        }
        raw.extend_from_slice(&buf[..n]);
        if let Some(split) = raw.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&raw[..split]).to_ascii_lowercase();
            let length = head
                .lines()
                .find_map(|l| l.strip_prefix("content-length:"))
                .and_then(|v| v.trim().parse::<usize>().ok())
                .ok_or_else(|| format!("{method} {path}: no content-length in {head:?}"))?;
            break (split, length);
        }
    };
    while raw.len() < split + 4 + length {
        let n = s.read(&mut buf).map_err(|e| format!("read: {e}"))?;
        if n == 0 {
            return Err(format!("{method} {path}: body cut short"));
        }
        raw.extend_from_slice(&buf[..n]);
    }
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status: u16 = head
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .ok_or_else(|| format!("bad status line in {head:?}"))?;
    Ok((status, raw[split + 4..split + 4 + length].to_vec()))
}

/// A chromedriver process with one headless chromium session; both end on drop.
pub struct Browser {
    driver: Child,
    port: u16,
    session: String,
}

impl Browser {
    pub fn start(chromium: &Path, chromedriver: &Path) -> Result<Self, String> {
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_err(|e| e.to_string())?
            .port();
        let driver = Command::new(chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| format!("cannot start {}: {e}", chromedriver.display()))?;
        let mut b = Browser {
            driver,
            port,
            session: String::new(),
        };
        let t0 = Instant::now();
        while http(port, "GET", "/status", None).is_err() {
            if t0.elapsed() > Duration::from_secs(20) {
                return Err("chromedriver did not answer within 20 s".into());
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let caps = json!({"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": chromium,
                // --no-sandbox: CI runs as root, where chromium's sandbox refuses to start.
                "args": ["--headless=new", "--no-sandbox", "--disable-gpu",
                         "--disable-dev-shm-usage", "--window-size=1100,1100",
                         "--force-device-scale-factor=1"]
            }
        }}});
        let v = b.raw("POST", "/session", Some(&caps))?;
        b.session = v["sessionId"]
            .as_str()
            .ok_or_else(|| format!("no session id in {v}"))?
            .to_string();
        Ok(b)
    }

    pub fn raw(&self, method: &str, path: &str, body: Option<&Value>) -> Result<Value, String> {
        let (status, body) = http(self.port, method, path, body)?;
        let v: Value = serde_json::from_slice(&body)
            .map_err(|e| format!("{method} {path}: bad JSON ({e})"))?;
        if status != 200 {
            return Err(format!("{method} {path}: HTTP {status}: {}", v["value"]));
        }
        Ok(v["value"].clone())
    }

    pub fn cmd(&self, method: &str, path: &str, body: Value) -> Value {
        let p = format!("/session/{}{path}", self.session);
        let body = (method == "POST").then_some(&body);
        self.raw(method, &p, body).unwrap_or_else(|e| panic!("{e}"))
    }

    pub fn js(&self, script: &str) -> Value {
        self.cmd(
            "POST",
            "/execute/sync",
            json!({"script": script, "args": []}),
        )
    }

    pub fn js_async(&self, script: &str) -> Value {
        self.cmd(
            "POST",
            "/execute/async",
            json!({"script": script, "args": []}),
        )
    }

    pub fn element(&self, css: &str) -> Value {
        let v = self.cmd(
            "POST",
            "/element",
            json!({"using": "css selector", "value": css}),
        );
        assert!(v[ELEMENT].is_string(), "find {css}: {v}");
        v[ELEMENT].clone()
    }

    pub fn click(&self, css: &str) {
        let id = self.element(css);
        self.cmd(
            "POST",
            &format!("/element/{}/click", id.as_str().unwrap()),
            json!({}),
        );
    }

    pub fn wait_for(&self, what: &str, script: &str) {
        let t0 = Instant::now();
        while self.js(script) != Value::Bool(true) {
            assert!(
                t0.elapsed() < Duration::from_secs(15),
                "timed out waiting for {what}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    pub fn screenshot(&self, path: &Path) {
        let v = self.cmd("GET", "/screenshot", json!(null));
        let png = base64_decode(v.as_str().expect("base64 PNG"));
        assert!(png.starts_with(b"\x89PNG"), "screenshot is not a PNG");
        std::fs::write(path, png).unwrap();
    }

    /// A screenshot of the element `css` alone, as the browser rendered it: written to
    /// `path` and returned (PNG bytes).
    pub fn element_screenshot(&self, css: &str, path: &Path) -> Vec<u8> {
        let id = self.element(css);
        let v = self.cmd(
            "GET",
            &format!("/element/{}/screenshot", id.as_str().unwrap()),
            json!(null),
        );
        let png = base64_decode(v.as_str().expect("base64 PNG"));
        assert!(png.starts_with(b"\x89PNG"), "screenshot is not a PNG");
        std::fs::write(path, &png).unwrap();
        png
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let _ = self.raw("DELETE", &format!("/session/{}", self.session), None);
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

pub fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("bad base64 byte {c}"),
    };
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=' && c != b'\n').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let v: Vec<u32> = chunk.iter().map(|&c| val(c) as u32).collect();
        let n = v.iter().fold(0u32, |a, &x| (a << 6) | x) << (6 * (4 - v.len()));
        let b = n.to_be_bytes();
        out.extend_from_slice(&b[1..v.len()]);
    }
    out
}

/// The viewer's state the tests read: attributes the script sets after every frame.
pub fn state(b: &Browser) -> Value {
    b.js("var r=document.querySelector('section.viewer3d');\
         return {ready:r.dataset.ready, time:+r.dataset.time, az:+r.dataset.az, el:+r.dataset.el,\
         zoom:+r.dataset.zoom, frames:+r.dataset.frames, playing:r.dataset.playing,\
         shown:r.querySelector('.v3d-time').textContent,\
         errors:r.querySelector('.v3d-errors').textContent};")
}

/// Pixel statistics of the (first) viewer's canvas: non-white pixels, pixels within 60
/// per channel of each of `colours` (legend and path), and a checksum to tell frames
/// apart.
pub fn pixels(b: &Browser, colours: &[[u8; 3]]) -> Value {
    b.js(&format!(
        "var c=document.querySelector('section.viewer3d canvas'),x=c.getContext('2d');\
         var d=x.getImageData(0,0,c.width,c.height).data,ink=0,sum=0;\
         var cols={cols},near=cols.map(function(){{return 0;}});\
         for(var i=0;i<d.length;i+=4){{\
           if(d[i]<250||d[i+1]<250||d[i+2]<250)ink++;\
           sum=(sum*31+d[i]+7*d[i+1]+13*d[i+2])%1000000007;\
           for(var k=0;k<cols.length;k++){{if(Math.abs(d[i]-cols[k][0])<60&&Math.abs(d[i+1]-cols[k][1])<60&&Math.abs(d[i+2]-cols[k][2])<60)near[k]++;}}}}\
         return {{ink:ink,total:d.length/4,near:near,sum:sum}};",
        cols = json!(colours)
    ))
}

/// chromium and chromedriver from `PATH`, or `None` after saying why the test is
/// skipped. Under `CI=true` their absence fails the test instead (`.ci/run` installs
/// them).
pub fn find_browser(test: &str) -> Option<(PathBuf, PathBuf)> {
    let chromium = find_program(&["chromium", "chromium-browser"]);
    let driver = find_program(&["chromedriver"]);
    match (chromium, driver) {
        (Some(c), Some(d)) => Some((c, d)),
        _ => {
            let msg = "chromium and chromedriver are not installed (Debian: apt-get install chromium chromium-driver; .ci/run does this)";
            if std::env::var("CI").as_deref() == Ok("true") {
                panic!("{test}: CI=true but {msg}");
            }
            eprintln!("SKIPPED {test}: {msg}");
            None
        }
    }
}

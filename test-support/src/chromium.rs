//! Headless Chromium for the page tests (`sms-sim view`, issue 27), driven over the DevTools
//! protocol on a pipe (`--remote-debugging-pipe`: the browser reads commands on its fd 3 and
//! writes answers and events on fd 4, each message one JSON text ended by a NUL byte). No
//! WebSocket, no port, no driver binary: the pipe ends are the child's stdin and stdout, moved
//! to fds 3 and 4 by `sh` before it execs the browser.
//!
//! The browser is `$CHROMIUM` or `chromium` (Debian's package), started as the issue's notes
//! say it runs here: headless, no sandbox (root in CI), WebGL through SwiftShader, no
//! background networking, a fresh profile directory, removed on drop.

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// A browser with one page attached.
pub struct Browser {
    child: Child,
    to_browser: ChildStdin,
    from_browser: Receiver<Value>,
    next_id: u64,
    session: Option<String>,
    /// Every event received so far (the protocol's `method` and `params`).
    pub events: Vec<Value>,
    profile: PathBuf,
    size: (u32, u32),
}

/// A decoded screenshot, RGBA 8 bits per channel.
pub struct Screenshot {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
    /// The PNG as the browser sent it.
    pub png: Vec<u8>,
}

impl Screenshot {
    /// (r, g, b) at pixel (x, y), or `None` outside the image.
    pub fn pixel(&self, x: f64, y: f64) -> Option<[u8; 3]> {
        let (xi, yi) = (x.floor(), y.floor());
        if xi < 0.0 || yi < 0.0 || xi >= self.width as f64 || yi >= self.height as f64 {
            return None;
        }
        let k = 4 * (yi as usize * self.width as usize + xi as usize);
        Some([self.rgba[k], self.rgba[k + 1], self.rgba[k + 2]])
    }
}

/// The flags of a headless run on this kind of machine (Debian's chromium, as root).
fn flags(profile: &std::path::Path, width: u32, height: u32) -> Vec<String> {
    [
        "--headless",
        "--no-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--no-default-browser-check",
        "--hide-scrollbars",
        "--mute-audio",
        "--remote-debugging-pipe",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([
        format!("--user-data-dir={}", profile.display()),
        format!("--window-size={width},{height}"),
        "about:blank".to_string(),
    ])
    .collect()
}

impl Browser {
    /// Start the browser with a `width` x `height` window and attach to its blank page.
    pub fn launch(width: u32, height: u32) -> Result<Browser, String> {
        let exe = std::env::var("CHROMIUM").unwrap_or_else(|_| "chromium".to_string());
        static LAUNCHED: AtomicUsize = AtomicUsize::new(0);
        let profile = std::env::temp_dir().join(format!(
            "sms-chromium-{}-{}",
            std::process::id(),
            LAUNCHED.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&profile);
        std::fs::create_dir_all(&profile).map_err(|e| format!("{}: {e}", profile.display()))?;
        let log = std::fs::File::create(profile.join("stderr.log"))
            .map_err(|e| format!("chromium log: {e}"))?;
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(r#"exec "$0" "$@" 3<&0 4>&1 0</dev/null 1>/dev/null"#)
            .arg(&exe)
            .args(flags(&profile, width, height))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(log)
            .spawn()
            .map_err(|e| format!("cannot start {exe}: {e} (set CHROMIUM to the browser's path)"))?;
        let to_browser = child.stdin.take().ok_or("no pipe to the browser")?;
        let stdout = child.stdout.take().ok_or("no pipe from the browser")?;
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            let mut buf = Vec::new();
            while matches!(r.read_until(0, &mut buf), Ok(n) if n > 0) {
                buf.pop();
                if let Ok(v) = serde_json::from_slice::<Value>(&buf) {
                    if tx.send(v).is_err() {
                        break;
                    }
                }
                buf.clear();
            }
        });
        let mut b = Browser {
            child,
            to_browser,
            from_browser: rx,
            next_id: 0,
            session: None,
            events: Vec::new(),
            profile,
            size: (width, height),
        };
        b.attach().map_err(|e| format!("{e}\n{}", b.log_tail()))?;
        Ok(b)
    }

    fn attach(&mut self) -> Result<(), String> {
        let targets = self.call_browser("Target.getTargets", json!({}))?;
        let page = targets["targetInfos"]
            .as_array()
            .and_then(|t| t.iter().find(|t| t["type"] == "page"))
            .ok_or("the browser has no page target")?["targetId"]
            .clone();
        let attached = self.call_browser(
            "Target.attachToTarget",
            json!({"targetId": page, "flatten": true}),
        )?;
        self.session = attached["sessionId"].as_str().map(str::to_string);
        for domain in ["Page.enable", "Network.enable", "Runtime.enable"] {
            self.call(domain, json!({}))?;
        }
        // The viewport is the window size exactly (headless keeps room for a window frame).
        self.call(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": self.size.0, "height": self.size.1, "deviceScaleFactor": 1, "mobile": false}),
        )?;
        Ok(())
    }

    /// The last lines the browser wrote on stderr (for error messages).
    pub fn log_tail(&self) -> String {
        let text = std::fs::read_to_string(self.profile.join("stderr.log")).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(15)..].join("\n")
    }

    fn send(&mut self, method: &str, params: Value, session: bool) -> Result<Value, String> {
        self.next_id += 1;
        let id = self.next_id;
        let mut msg = json!({"id": id, "method": method, "params": params});
        if session {
            msg["sessionId"] = json!(self.session.clone().ok_or("no page attached")?);
        }
        let mut bytes = serde_json::to_vec(&msg).map_err(|e| e.to_string())?;
        bytes.push(0);
        self.to_browser
            .write_all(&bytes)
            .and_then(|_| self.to_browser.flush())
            .map_err(|e| format!("{method}: the browser's pipe: {e}"))?;
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.from_browser.recv_timeout(left) {
                Ok(v) if v["id"] == id => {
                    return match v.get("error") {
                        Some(e) => Err(format!("{method}: {e}")),
                        None => Ok(v["result"].clone()),
                    };
                }
                Ok(v) => self.events.push(v),
                Err(RecvTimeoutError::Timeout) => {
                    return Err(format!("{method}: no answer in 120 s"))
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(format!("{method}: the browser closed its pipe"))
                }
            }
        }
    }

    fn call_browser(&mut self, method: &str, params: Value) -> Result<Value, String> {
        self.send(method, params, false)
    }

    /// A command to the attached page.
    pub fn call(&mut self, method: &str, params: Value) -> Result<Value, String> {
        self.send(method, params, true)
    }

    /// Navigate to `url` and wait for its load event.
    pub fn open(&mut self, url: &str) -> Result<(), String> {
        let already = self.events.len();
        self.call("Page.navigate", json!({"url": url}))?;
        self.wait_event("Page.loadEventFired", already, Duration::from_secs(120))
    }

    fn wait_event(&mut self, method: &str, after: usize, timeout: Duration) -> Result<(), String> {
        let deadline = Instant::now() + timeout;
        loop {
            if self.events[after..].iter().any(|e| e["method"] == method) {
                return Ok(());
            }
            let left = deadline.saturating_duration_since(Instant::now());
            match self.from_browser.recv_timeout(left) {
                Ok(v) => self.events.push(v),
                Err(_) => return Err(format!("no {method} within {timeout:?}")),
            }
        }
    }

    /// The value of the JavaScript expression `expr` in the page (promises awaited); an
    /// exception is an error with its text.
    pub fn eval(&mut self, expr: &str) -> Result<Value, String> {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "returnByValue": true, "awaitPromise": true}),
        )?;
        if let Some(e) = r.get("exceptionDetails") {
            return Err(format!("{expr}: {e}"));
        }
        Ok(r["result"]["value"].clone())
    }

    /// Poll `expr` every 20 ms until it is true; the time it took.
    pub fn wait_until(&mut self, expr: &str, timeout: Duration) -> Result<Duration, String> {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if self.eval(expr)? == json!(true) {
                return Ok(start.elapsed());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Err(format!("{expr}: not true within {timeout:?}"))
    }

    /// Every URL the page asked the network stack for (`Network.requestWillBeSent`).
    pub fn requested_urls(&self) -> Vec<String> {
        self.events
            .iter()
            .filter(|e| e["method"] == "Network.requestWillBeSent")
            .filter_map(|e| e["params"]["request"]["url"].as_str().map(str::to_string))
            .collect()
    }

    /// Uncaught exceptions and console errors of the page.
    pub fn page_errors(&self) -> Vec<String> {
        self.events
            .iter()
            .filter_map(|e| match e["method"].as_str() {
                Some("Runtime.exceptionThrown") => {
                    Some(e["params"]["exceptionDetails"].to_string())
                }
                Some("Runtime.consoleAPICalled") if e["params"]["type"] == "error" => {
                    Some(e["params"]["args"].to_string())
                }
                _ => None,
            })
            .collect()
    }

    /// A PNG screenshot of the viewport, decoded.
    pub fn screenshot(&mut self) -> Result<Screenshot, String> {
        let r = self.call("Page.captureScreenshot", json!({"format": "png"}))?;
        let b64 = r["data"].as_str().ok_or("no screenshot data")?;
        let bytes = decode_base64(b64).ok_or("screenshot: bad base64")?;
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes.clone()));
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = decoder
            .read_info()
            .map_err(|e| format!("screenshot: {e}"))?;
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader
            .next_frame(&mut buf)
            .map_err(|e| format!("screenshot: {e}"))?;
        let rgba = match info.color_type {
            png::ColorType::Rgba => buf[..info.buffer_size()].to_vec(),
            png::ColorType::Rgb => buf[..info.buffer_size()]
                .chunks(3)
                .flat_map(|c| [c[0], c[1], c[2], 255])
                .collect(),
            other => return Err(format!("screenshot: colour type {other:?}")),
        };
        Ok(Screenshot {
            width: info.width,
            height: info.height,
            rgba,
            png: bytes,
        })
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.send("Browser.close", json!({}), false);
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// Standard base64 (RFC 4648 section 4, padded) to bytes; `None` on a bad character.
fn decode_base64(text: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let t: Vec<u8> = text.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    let mut out = Vec::with_capacity(t.len() / 4 * 3);
    for quad in t.chunks(4) {
        let data: Vec<u8> = quad.iter().copied().take_while(|&c| c != b'=').collect();
        let mut n = 0u32;
        for &c in &data {
            n = (n << 6) | value(c)?;
        }
        n <<= 6 * (4 - data.len()) as u32;
        let bytes = n.to_be_bytes();
        out.extend_from_slice(&bytes[1..data.len()]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_decodes_rfc_vectors() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(super::decode_base64(coded).unwrap(), plain.as_bytes());
        }
    }
}

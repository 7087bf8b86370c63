//! The host's end of the real time base's link: the image's UART as a QEMU character device
//! on a Unix socket in the working directory (`-chardev socket,path=...`), QEMU connecting to
//! the host's listener. A thread reads the byte stream, cuts it into frames
//! (`FrameReader`) and hands each, stamped with its arrival, to the session.

use crate::link::{Command, Final, FrameReader, Hello, Kind, ReaderCounts, Ready, MAX_FRAME};
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::Child;
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The socket's name in the working directory.
pub const SOCKET: &str = "uart.sock";

/// A frame from the image and when its last byte arrived (a few per tick: their size does not
/// matter).
#[derive(Clone, Copy, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Arrived {
    Hello(Hello),
    Ready(Ready),
    Command(Command, Instant),
    Final(Final),
}

pub struct UartLink {
    stream: UnixStream,
    rx: Receiver<Arrived>,
    counts: Arc<Mutex<ReaderCounts>>,
    reader: Option<JoinHandle<()>>,
}

/// The listener QEMU's chardev connects to, and the chardev's `-serial` option.
pub fn listen(work: &Path) -> Result<(UnixListener, String), String> {
    let path: PathBuf = work.join(SOCKET);
    let _ = std::fs::remove_file(&path);
    let l = UnixListener::bind(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((l, format!("unix:{}", path.display())))
}

impl UartLink {
    /// QEMU's connection (waiting while it starts, up to `timeout`).
    pub fn accept(
        l: &UnixListener,
        qemu: &mut Child,
        timeout: Duration,
    ) -> Result<UartLink, String> {
        l.set_nonblocking(true).map_err(|e| e.to_string())?;
        let start = Instant::now();
        let stream = loop {
            match l.accept() {
                Ok((s, _)) => break s,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) => return Err(format!("the UART socket: {e}")),
            }
            if let Ok(Some(st)) = qemu.try_wait() {
                return Err(format!("QEMU ended ({st}) before it connected its UART"));
            }
            if start.elapsed() > timeout {
                return Err("QEMU did not connect its UART".into());
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        stream.set_nonblocking(false).map_err(|e| e.to_string())?;
        let (tx, rx) = channel();
        let counts = Arc::new(Mutex::new(ReaderCounts::default()));
        let mut input = stream.try_clone().map_err(|e| e.to_string())?;
        let shared = Arc::clone(&counts);
        let reader = std::thread::spawn(move || {
            let mut r = FrameReader::<MAX_FRAME>::new();
            let mut buf = [0u8; 4096];
            while let Ok(n) = input.read(&mut buf) {
                if n == 0 {
                    break;
                }
                let now = Instant::now();
                let mut out = Vec::new();
                r.push_slice(&buf[..n], |r, h| {
                    let f = match h.kind {
                        Kind::Hello => r.payload().map(Arrived::Hello),
                        Kind::Ready => r.payload().map(Arrived::Ready),
                        Kind::Command => r.payload().map(|c| Arrived::Command(c, now)),
                        Kind::Final => r.payload().map(Arrived::Final),
                        _ => None,
                    };
                    out.extend(f);
                });
                if let Ok(mut c) = shared.lock() {
                    *c = r.counts();
                }
                for f in out {
                    if tx.send(f).is_err() {
                        return;
                    }
                }
            }
        });
        Ok(UartLink {
            stream,
            rx,
            counts,
            reader: Some(reader),
        })
    }

    pub fn send(&mut self, bytes: &[u8]) -> Result<(), String> {
        self.stream
            .write_all(bytes)
            .map_err(|e| format!("the UART socket: {e}"))
    }

    /// The next frame from the image, waiting at most `wait`.
    pub fn next(&self, wait: Duration) -> Result<Option<Arrived>, String> {
        match self.rx.recv_timeout(wait) {
            Ok(f) => Ok(Some(f)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => Err("the UART socket closed".into()),
        }
    }

    /// A frame already arrived, if any.
    pub fn try_next(&self) -> Option<Arrived> {
        self.rx.try_recv().ok()
    }

    pub fn counts(&self) -> ReaderCounts {
        self.counts.lock().map(|c| *c).unwrap_or_default()
    }
}

impl Drop for UartLink {
    fn drop(&mut self) {
        let _ = self.stream.shutdown(std::net::Shutdown::Both);
        if let Some(h) = self.reader.take() {
            let _ = h.join();
        }
    }
}

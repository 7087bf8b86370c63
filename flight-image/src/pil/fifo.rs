//! The host's end of the virtual time base's link: the two named pipes in QEMU's working
//! directory (`flight_image::link::chunk`), one chunk per exchange.
//!
//! Both pipes are opened read-write here, so that neither open blocks and QEMU's opens (read
//! only, write only) find a peer; a read waits with `poll` in slices, checking that QEMU still
//! runs, so that an image that dies does not hang the host.

use crate::link::chunk::{ChunkHeader, MAX_CHUNK, RX_PIPE, TX_PIPE};
use crate::record::{bytes_of, from_bytes};
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::Path;
use std::process::Child;
use std::time::{Duration, Instant};

/// A chunk the image wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Chunk {
    pub head: ChunkHeader,
    pub bytes: Vec<u8>,
}

pub struct FifoLink {
    /// Host -> image.
    rx: File,
    /// Image -> host.
    tx: File,
}

fn mkfifo(path: &Path) -> Result<(), String> {
    let _ = std::fs::remove_file(path);
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    // SAFETY: a NUL-terminated path.
    if unsafe { libc::mkfifo(c.as_ptr(), 0o600) } != 0 {
        return Err(format!(
            "mkfifo {}: {}",
            path.display(),
            std::io::Error::last_os_error()
        ));
    }
    Ok(())
}

impl FifoLink {
    /// Make the pipes in `work` (before QEMU starts) and open them.
    pub fn create(work: &Path) -> Result<FifoLink, String> {
        let open = |name: &str| -> Result<File, String> {
            let p = work.join(name);
            mkfifo(&p)?;
            OpenOptions::new()
                .read(true)
                .write(true)
                .open(&p)
                .map_err(|e| format!("{}: {e}", p.display()))
        };
        Ok(FifoLink {
            rx: open(RX_PIPE)?,
            tx: open(TX_PIPE)?,
        })
    }

    /// Write one chunk of `bytes` for the image.
    pub fn send(&mut self, bytes: &[u8]) -> Result<(), String> {
        if bytes.len() > MAX_CHUNK {
            return Err(format!(
                "a chunk of {} bytes (at most {MAX_CHUNK})",
                bytes.len()
            ));
        }
        let head = ChunkHeader {
            len: bytes.len() as u32,
            ..ChunkHeader::default()
        };
        let mut b = bytes_of(&head).to_vec();
        b.extend_from_slice(bytes);
        self.rx
            .write_all(&b)
            .map_err(|e| format!("the link's pipe to the image: {e}"))
    }

    /// The image's next chunk, waiting at most `timeout` of host time while `qemu` runs.
    pub fn receive(&mut self, qemu: &mut Child, timeout: Duration) -> Result<Chunk, String> {
        let mut head = [0u8; std::mem::size_of::<ChunkHeader>()];
        self.read_exact(&mut head, qemu, timeout)?;
        let head: ChunkHeader = from_bytes(&head).ok_or("a short chunk header")?;
        if head.len as usize > 1 << 16 {
            return Err(format!("a chunk of {} bytes from the image", head.len));
        }
        let mut bytes = vec![0u8; head.len as usize];
        self.read_exact(&mut bytes, qemu, timeout)?;
        Ok(Chunk { head, bytes })
    }

    fn read_exact(
        &mut self,
        buf: &mut [u8],
        qemu: &mut Child,
        timeout: Duration,
    ) -> Result<(), String> {
        let start = Instant::now();
        let mut done = 0;
        while done < buf.len() {
            if wait_readable(&self.tx, Duration::from_millis(100))? {
                let n = self
                    .tx
                    .read(&mut buf[done..])
                    .map_err(|e| format!("the link's pipe from the image: {e}"))?;
                done += n;
                continue;
            }
            if let Ok(Some(status)) = qemu.try_wait() {
                return Err(format!(
                    "QEMU ended ({status}) while the host waited for the image"
                ));
            }
            if start.elapsed() > timeout {
                return Err(format!(
                    "no chunk from the image for {:.0} s of host time",
                    timeout.as_secs_f64()
                ));
            }
        }
        Ok(())
    }
}

/// Whether `f` has bytes to read within `wait`.
fn wait_readable(f: &File, wait: Duration) -> Result<bool, String> {
    let mut p = libc::pollfd {
        fd: f.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd.
    let r = unsafe { libc::poll(&mut p, 1, wait.as_millis() as libc::c_int) };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() == std::io::ErrorKind::Interrupted {
            return Ok(false);
        }
        return Err(format!("poll: {e}"));
    }
    Ok(r > 0 && p.revents & libc::POLLIN != 0)
}

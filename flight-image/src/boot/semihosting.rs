//! Semihosting calls (ARM, "Semihosting for AArch32 and AArch64", version 2): the parameter
//! block is an array of machine words; the trap instruction is the target's (`boot::trap`).
//! Shared by the images, each of which uses a part of it.

#![allow(dead_code)]

use crate::boot::trap;

const SYS_OPEN: usize = 0x01;
const SYS_CLOSE: usize = 0x02;
const SYS_WRITE0: usize = 0x04;
const SYS_WRITE: usize = 0x05;
const SYS_READ: usize = 0x06;
const SYS_EXIT_EXTENDED: usize = 0x20;
/// `ADP_Stopped_ApplicationExit`: with SYS_EXIT_EXTENDED, QEMU exits with the subcode.
const ADP_STOPPED_APPLICATION_EXIT: usize = 0x20026;

/// fopen modes of SYS_OPEN.
pub const MODE_READ_BINARY: usize = 1;
pub const MODE_WRITE_BINARY: usize = 5;

/// An open host file.
pub struct File(usize);

impl File {
    /// Open `name` (relative to QEMU's working directory).
    pub fn open(name: &str, mode: usize) -> Option<File> {
        let mut path = [0u8; 64];
        let n = name.len().min(path.len() - 1);
        path[..n].copy_from_slice(&name.as_bytes()[..n]);
        let block = [path.as_ptr() as usize, mode, n];
        // SAFETY: the block and the NUL-terminated name outlive the call.
        let h = unsafe { trap(SYS_OPEN, block.as_ptr() as usize) };
        (h as isize != -1).then_some(File(h))
    }

    /// The host handle, the file kept open for the life of the image.
    pub fn into_raw(self) -> usize {
        let h = self.0;
        core::mem::forget(self);
        h
    }

    /// The file of a handle [`Self::into_raw`] gave, not closed when dropped.
    pub fn borrow_raw(h: usize) -> core::mem::ManuallyDrop<File> {
        core::mem::ManuallyDrop::new(File(h))
    }

    /// Fill `buf`, in as many reads as it takes (a read from a pipe returns what is there);
    /// an error at the end of the file.
    pub fn read_exact(&self, buf: &mut [u8]) -> Result<(), &'static [u8]> {
        let mut done = 0;
        while done < buf.len() {
            let rest = &mut buf[done..];
            let block = [self.0, rest.as_mut_ptr() as usize, rest.len()];
            // SAFETY: the host writes at most rest.len() bytes into rest.
            let not_read = unsafe { trap(SYS_READ, block.as_ptr() as usize) };
            if not_read >= rest.len() {
                return Err(b"semihosting: a file ended early\n\0");
            }
            done += rest.len() - not_read;
        }
        Ok(())
    }

    pub fn write(&self, buf: &[u8]) -> Result<(), &'static [u8]> {
        let block = [self.0, buf.as_ptr() as usize, buf.len()];
        // SAFETY: the host reads buf.len() bytes from buf.
        let not_written = unsafe { trap(SYS_WRITE, block.as_ptr() as usize) };
        if not_written == 0 {
            Ok(())
        } else {
            Err(b"semihosting: a write failed\n\0")
        }
    }
}

impl Drop for File {
    fn drop(&mut self) {
        let block = [self.0];
        // SAFETY: closes a handle SYS_OPEN returned.
        unsafe { trap(SYS_CLOSE, block.as_ptr() as usize) };
    }
}

/// Print a NUL-terminated message on QEMU's console.
pub fn write0(msg: &[u8]) {
    // SAFETY: every message passed here ends in NUL.
    unsafe { trap(SYS_WRITE0, msg.as_ptr() as usize) };
}

/// End the emulation with exit status `code`.
pub fn exit(code: usize) -> ! {
    let block = [ADP_STOPPED_APPLICATION_EXIT, code];
    // SAFETY: the block outlives the call, which does not return.
    unsafe { trap(SYS_EXIT_EXTENDED, block.as_ptr() as usize) };
    loop {
        core::hint::spin_loop();
    }
}

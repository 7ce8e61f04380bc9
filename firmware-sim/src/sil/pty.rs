//! A real pseudo-terminal pair configured as a 115200 baud 8N1 serial line (raw mode, no
//! flow control, as the Kobuki reference driver opens its port: docs/kobuki-protocol.md §5), so
//! that the SIL bytes cross the kernel's tty layer as they would on the robot.
//!
//! The device side writes to and reads from the master, the firmware side the slave. The
//! kernel delivers pty bytes asynchronously; to keep episodes reproducible, a read waits
//! (up to [`SETTLE`]) until every byte written to the other end has arrived.

use crate::serial::{KOBUKI_BAUD, check, configure_raw, read_available, write_all_nonblocking};
use std::fs::File;
use std::io::{self, Read, Write};
use std::os::fd::{AsRawFd, FromRawFd};
use std::time::{Duration, Instant};

/// Longest wait for bytes in flight through the kernel.
const SETTLE: Duration = Duration::from_millis(200);

/// One end of the pair.
#[derive(Debug)]
struct End {
    file: File,
}

/// A pseudo-terminal pair.
#[derive(Debug)]
pub struct PtyPair {
    master: End,
    slave: End,
    /// The slave's device path (what a driver would open, e.g. /dev/pts/3).
    pub path: String,
    to_slave: usize,
    to_master: usize,
}

impl PtyPair {
    /// Opens a pair and configures both ends.
    pub fn open() -> io::Result<Self> {
        let (mut master, mut slave) = (0, 0);
        let mut name = [0 as libc::c_char; 128];
        // SAFETY: openpty writes two descriptors and a NUL-terminated name into the buffers.
        unsafe {
            check(
                libc::openpty(&mut master, &mut slave, name.as_mut_ptr(), std::ptr::null(), std::ptr::null()),
                "openpty",
            )?;
        }
        configure_raw(master, KOBUKI_BAUD)?;
        configure_raw(slave, KOBUKI_BAUD)?;
        // SAFETY: NUL-terminated by openpty.
        let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }.to_string_lossy().into_owned();
        // SAFETY: both descriptors were just opened and are owned by nothing else.
        let (master, slave) = unsafe { (File::from_raw_fd(master), File::from_raw_fd(slave)) };
        Ok(PtyPair {
            master: End { file: master },
            slave: End { file: slave },
            path,
            to_slave: 0,
            to_master: 0,
        })
    }

    fn write(end: &mut End, bytes: &[u8]) -> io::Result<()> {
        write_all_nonblocking(&mut end.file, bytes)
    }

    fn read(end: &mut End, expected: &mut usize, out: &mut Vec<u8>) -> io::Result<()> {
        let mut buf = [0u8; 4096];
        let start = Instant::now();
        while *expected > 0 {
            match end.file.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => {
                    out.extend_from_slice(&buf[..n]);
                    *expected = expected.saturating_sub(n);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock && start.elapsed() < SETTLE => {
                    std::thread::yield_now()
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    return Err(io::Error::new(
                        io::ErrorKind::TimedOut,
                        format!("{expected} bytes lost in the pty"),
                    ));
                }
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// The device writes (to the firmware).
    pub fn device_send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.to_slave += bytes.len();
        Self::write(&mut self.master, bytes)
    }

    /// The device writes what the line takes now, without waiting; returns the bytes it did
    /// not take (lost, as on a serial line whose reader is too slow).
    pub fn device_send_available(&mut self, bytes: &[u8]) -> io::Result<usize> {
        let mut rest = bytes;
        while !rest.is_empty() {
            match self.master.file.write(rest) {
                Ok(0) => break,
                Ok(n) => rest = rest.get(n..).unwrap_or(&[]),
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(rest.len())
    }

    /// The firmware writes (to the device).
    pub fn firmware_send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.to_master += bytes.len();
        Self::write(&mut self.slave, bytes)
    }

    /// What the firmware has received.
    pub fn firmware_receive(&mut self, out: &mut Vec<u8>) -> io::Result<()> {
        Self::read(&mut self.slave, &mut self.to_slave, out)
    }

    /// What the device has received.
    pub fn device_receive(&mut self, out: &mut Vec<u8>) -> io::Result<()> {
        Self::read(&mut self.master, &mut self.to_master, out)
    }

    /// What the device has received so far, without waiting: for a device that runs in real
    /// time beside a driver in another process (`sil::realtime`).
    pub fn device_read_available(&mut self, out: &mut Vec<u8>) -> io::Result<usize> {
        read_available(&mut self.master.file, out)
    }

    /// Bytes the device sent that the firmware side has not read yet.
    pub fn pending_for_firmware(&self) -> io::Result<usize> {
        let mut pending: libc::c_int = 0;
        // SAFETY: FIONREAD writes one int for an open terminal descriptor.
        check(unsafe { libc::ioctl(self.slave.file.as_raw_fd(), libc::FIONREAD, &mut pending) }, "FIONREAD")?;
        Ok(pending.max(0) as usize)
    }

    /// The firmware side's descriptor (for checking its line settings).
    pub fn firmware_fd(&self) -> libc::c_int {
        self.slave.file.as_raw_fd()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_cross_both_ways_unchanged_on_a_raw_115200_8n1_line() {
        let mut pty = PtyPair::open().unwrap();
        assert!(pty.path.starts_with("/dev/"), "{}", pty.path);
        let all: Vec<u8> = (0..=255u8).cycle().take(3000).collect();
        pty.device_send(&all).unwrap();
        let mut got = Vec::new();
        pty.firmware_receive(&mut got).unwrap();
        assert_eq!(got, all, "raw mode: no byte is translated (CR, LF, 0x11/0x13, ...)");
        pty.firmware_send(b"\xAA\x55\x0D\x0A").unwrap();
        let mut back = Vec::new();
        pty.device_receive(&mut back).unwrap();
        assert_eq!(back, b"\xAA\x55\x0D\x0A");
        // SAFETY: reading the attributes of an open descriptor into a zeroed struct.
        let tio = unsafe {
            let mut tio: libc::termios = std::mem::zeroed();
            assert_eq!(libc::tcgetattr(pty.firmware_fd(), &mut tio), 0);
            tio
        };
        // SAFETY: plain reads of the struct.
        let speed = unsafe { libc::cfgetospeed(&tio) };
        assert_eq!(speed, libc::B115200);
        assert_eq!(tio.c_cflag & libc::CSIZE, libc::CS8);
        assert_eq!(tio.c_cflag & (libc::PARENB | libc::CSTOPB), 0);
    }
}

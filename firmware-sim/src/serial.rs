//! Serial lines on Linux: a tty opened and set up as the Kobuki reference driver opens its
//! port (raw mode, 8N1, no flow control, 115200 baud: docs/kobuki-protocol.md §5), and read
//! and written without blocking, so that one thread can serve the base and the laser.
//!
//! The Hokuyo's USB port is a CDC-ACM device (`/dev/ttyACM0`) that speaks SCIP 2.0 at any
//! configured baud rate (docs/scip2.md); raw mode matters there too, since the scan data
//! holds every printable byte and line feeds that a cooked tty would translate.

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The line speed of the Kobuki's serial port and of the SIL links.
pub const KOBUKI_BAUD: libc::speed_t = libc::B115200;

/// Longest wait for room in the kernel's output buffer before a write fails.
const WRITE_WAIT: Duration = Duration::from_millis(200);

/// A serial device that could not be used.
#[derive(Debug)]
#[non_exhaustive]
pub enum SerialError {
    /// The device could not be opened (missing, or no permission: the user must be in the
    /// `dialout` group).
    Open {
        /// The device.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// The device is not a terminal, or refused the line settings.
    Configure {
        /// The device.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
}

impl fmt::Display for SerialError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SerialError::Open { path, source } if source.kind() == io::ErrorKind::PermissionDenied => {
                write!(f, "cannot open {}: {source} (add the user to the dialout group)", path.display())
            }
            SerialError::Open { path, source } => write!(f, "cannot open {}: {source}", path.display()),
            SerialError::Configure { path, source } => {
                write!(f, "{} is not a usable serial line: {source}", path.display())
            }
        }
    }
}

impl std::error::Error for SerialError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SerialError::Open { source, .. } | SerialError::Configure { source, .. } => Some(source),
        }
    }
}

/// `ret` of a libc call as a result that names the call.
pub(crate) fn check(ret: libc::c_int, what: &str) -> io::Result<()> {
    if ret < 0 {
        let e = io::Error::last_os_error();
        Err(io::Error::new(e.kind(), format!("{what}: {e}")))
    } else {
        Ok(())
    }
}

/// Sets `fd` to raw 8N1 at `baud`, no flow control, non-blocking.
pub fn configure_raw(fd: libc::c_int, baud: libc::speed_t) -> io::Result<()> {
    // SAFETY: `fd` is an open descriptor owned by the caller; `tio` is a plain C struct filled
    // by tcgetattr before use; fcntl only reads and sets the descriptor's flags.
    unsafe {
        let mut tio: libc::termios = std::mem::zeroed();
        check(libc::tcgetattr(fd, &mut tio), "tcgetattr")?;
        libc::cfmakeraw(&mut tio);
        tio.c_cflag &= !(libc::PARENB | libc::CSTOPB | libc::CSIZE | libc::CRTSCTS);
        tio.c_cflag |= libc::CS8 | libc::CLOCAL | libc::CREAD;
        tio.c_iflag &= !(libc::IXON | libc::IXOFF | libc::IXANY);
        check(libc::cfsetispeed(&mut tio, baud), "cfsetispeed")?;
        check(libc::cfsetospeed(&mut tio, baud), "cfsetospeed")?;
        check(libc::tcsetattr(fd, libc::TCSANOW, &tio), "tcsetattr")?;
        let flags = libc::fcntl(fd, libc::F_GETFL);
        check(flags, "fcntl")?;
        check(libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK), "fcntl")
    }
}

/// Writes all of `bytes` to a non-blocking descriptor, waiting up to [`WRITE_WAIT`] for room.
pub fn write_all_nonblocking(file: &mut File, bytes: &[u8]) -> io::Result<()> {
    let mut rest = bytes;
    let start = Instant::now();
    while !rest.is_empty() {
        match file.write(rest) {
            Ok(0) => return Err(io::Error::new(io::ErrorKind::WriteZero, "the line took no bytes")),
            Ok(n) => rest = &rest[n..],
            Err(e) if e.kind() == io::ErrorKind::WouldBlock && start.elapsed() < WRITE_WAIT => {
                std::thread::sleep(Duration::from_micros(200))
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// Appends whatever bytes have arrived on a non-blocking descriptor to `out`, without
/// waiting; returns how many.
pub fn read_available(file: &mut File, out: &mut Vec<u8>) -> io::Result<usize> {
    let mut buf = [0u8; 4096];
    let mut total = 0;
    loop {
        match file.read(&mut buf) {
            Ok(0) => return Ok(total),
            Ok(n) => {
                out.extend_from_slice(&buf[..n]);
                total += n;
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(total),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// An open serial line.
#[derive(Debug)]
pub struct Serial {
    file: File,
    path: PathBuf,
}

impl Serial {
    /// Opens `path` (not as the controlling terminal) and sets it to raw 8N1 at `baud`.
    pub fn open(path: &Path, baud: libc::speed_t) -> Result<Self, SerialError> {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOCTTY | libc::O_NONBLOCK)
            .open(path)
            .map_err(|source| SerialError::Open { path: path.to_owned(), source })?;
        configure_raw(file.as_raw_fd(), baud)
            .map_err(|source| SerialError::Configure { path: path.to_owned(), source })?;
        // What arrived before this driver started is stale (half a packet, an old scan).
        // SAFETY: tcflush on the descriptor just configured.
        check(unsafe { libc::tcflush(file.as_raw_fd(), libc::TCIOFLUSH) }, "tcflush")
            .map_err(|source| SerialError::Configure { path: path.to_owned(), source })?;
        Ok(Serial { file, path: path.to_owned() })
    }

    /// The device's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends the bytes that have arrived to `out`; returns how many.
    pub fn read_available(&mut self, out: &mut Vec<u8>) -> io::Result<usize> {
        read_available(&mut self.file, out)
    }

    /// Writes all of `bytes`.
    pub fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        write_all_nonblocking(&mut self.file, bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_device_and_a_file_that_is_no_terminal_are_typed_errors_naming_the_path() {
        let missing = Path::new("/dev/no-such-serial-device");
        match Serial::open(missing, KOBUKI_BAUD) {
            Err(e @ SerialError::Open { .. }) => {
                assert!(e.to_string().contains("/dev/no-such-serial-device"))
            }
            other => panic!("{other:?}"),
        }
        let plain = tempfile::NamedTempFile::new().unwrap();
        match Serial::open(plain.path(), KOBUKI_BAUD) {
            Err(e @ SerialError::Configure { .. }) => {
                assert!(e.to_string().contains(&plain.path().display().to_string()), "{e}")
            }
            other => panic!("{other:?}"),
        }
    }
}

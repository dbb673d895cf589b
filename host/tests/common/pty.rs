//! A pseudo-terminal pair standing in for the capture board's serial port, for the tests that
//! run `record` and `track --port` for real.

use nix::fcntl::OFlag;
use nix::pty::{grantpt, posix_openpt, ptsname_r, unlockpt};
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};
use std::fs::File;
use std::os::fd::{FromRawFd, IntoRawFd};
use std::path::PathBuf;

pub struct Pty {
    /// The board's end (non-blocking, so a stuck reader cannot hang the test).
    pub master: File,
    /// Held open so the slave tty keeps its raw settings and buffered bytes.
    pub _slave: File,
    pub path: PathBuf,
}

/// Both ends are close-on-exec from the start: `openpty` would hand out inheritable descriptors,
/// and a child (of this or a parallel test) that inherited a master would keep the "board"
/// alive after the test closed it.
pub fn pty() -> Pty {
    let master = posix_openpt(OFlag::O_RDWR | OFlag::O_NOCTTY | OFlag::O_CLOEXEC | OFlag::O_NONBLOCK)
        .expect("posix_openpt");
    grantpt(&master).unwrap();
    unlockpt(&master).unwrap();
    let path = PathBuf::from(ptsname_r(&master).unwrap());
    // std opens with O_CLOEXEC.
    let slave = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(&path)
        .unwrap();
    let mut t = tcgetattr(&slave).unwrap();
    cfmakeraw(&mut t);
    tcsetattr(&slave, SetArg::TCSANOW, &t).unwrap();
    // SAFETY: the descriptor comes straight from posix_openpt and has no other owner.
    let master = unsafe { File::from_raw_fd(master.into_raw_fd()) };
    Pty {
        master,
        _slave: slave,
        path,
    }
}

//! Waiting for a file descriptor to become readable with `ppoll`, whose timeout is a
//! high-resolution timer (socket timeouts such as SO_RCVTIMEO are whole jiffies, up to 4 ms).
//! No allocation: usable in a real-time cycle.

use std::os::fd::RawFd;

use iceoryx2::prelude::FileDescriptorBased;

use crate::Listener;

/// Waits up to `timeout_ns` for `fd` to be readable; `Ok(false)` on timeout or a signal.
pub fn wait_readable(fd: RawFd, timeout_ns: u64) -> std::io::Result<bool> {
    let mut poll_fd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let timeout = libc::timespec {
        tv_sec: (timeout_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (timeout_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: one valid pollfd, a valid timespec, and no signal mask.
    let rc = unsafe { libc::ppoll(&mut poll_fd, 1, &timeout, std::ptr::null()) };
    match rc {
        -1 => {
            let error = std::io::Error::last_os_error();
            if error.kind() == std::io::ErrorKind::Interrupted {
                Ok(false)
            } else {
                Err(error)
            }
        }
        0 => Ok(false),
        _ => Ok(true),
    }
}

/// Waits up to `timeout_ns` for a notification on `listener`, without consuming it (take it with
/// `try_wait_all`). iceoryx2's own `timed_wait_all` allocates on every call; this does not.
pub fn wait_notified(listener: &Listener, timeout_ns: u64) -> bool {
    // SAFETY: the descriptor is only polled, never closed or read here, and `listener` outlives
    // the call.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    wait_readable(fd, timeout_ns).unwrap_or(false)
}

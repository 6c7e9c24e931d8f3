//! SIGINT and SIGTERM as a flag the loops poll, so every process shuts down cleanly (ports
//! dropped, files written) instead of dying mid-cycle.

use std::sync::atomic::{AtomicBool, Ordering};

static TERMINATION_REQUESTED: AtomicBool = AtomicBool::new(false);
static DUMP_REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_termination_signal(_signal: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    TERMINATION_REQUESTED.store(true, Ordering::SeqCst);
}

extern "C" fn on_dump_signal(_signal: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    DUMP_REQUESTED.store(true, Ordering::SeqCst);
}

fn install(signal: libc::c_int, handler: extern "C" fn(libc::c_int)) -> std::io::Result<()> {
    // SAFETY: the sigaction struct is zero-initialised and then filled with a handler that only
    // performs an atomic store, which is async-signal-safe.
    let rc = unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = handler as *const () as libc::sighandler_t;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(signal, &action, std::ptr::null_mut())
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Installs the handler for SIGINT and SIGTERM. Call once at setup.
pub fn install_termination_handler() -> std::io::Result<()> {
    install(libc::SIGINT, on_termination_signal)?;
    install(libc::SIGTERM, on_termination_signal)
}

/// Installs the handler for SIGUSR1, which requests a dump (of histograms, for instance).
pub fn install_dump_handler() -> std::io::Result<()> {
    install(libc::SIGUSR1, on_dump_signal)
}

/// Whether a dump was requested since the last call; clears the request.
pub fn take_dump_request() -> bool {
    DUMP_REQUESTED.swap(false, Ordering::SeqCst)
}

/// Whether SIGINT or SIGTERM has arrived.
pub fn termination_requested() -> bool {
    TERMINATION_REQUESTED.load(Ordering::SeqCst)
}

/// Requests termination from inside the process (as a signal would).
pub fn request_termination() {
    TERMINATION_REQUESTED.store(true, Ordering::SeqCst);
}

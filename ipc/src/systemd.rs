//! systemd's service notifications (sd_notify(3)): readiness, stopping, status and the watchdog,
//! as datagrams to `$NOTIFY_SOCKET`. Written here instead of linking libsystemd: the protocol is
//! one `KEY=VALUE` datagram to a Unix socket (a path, or an abstract name starting with `@`).
//!
//! Outside systemd (`$NOTIFY_SOCKET` unset) every call does nothing, so the same binaries run by
//! hand, under `proprio demo` and under `Type=notify` units.
//!
//! The watchdog is fed from a thread of its own, never from the hot loop: the loop only bumps a
//! [`Heartbeat`] (one relaxed atomic add, no system call), and the thread sends `WATCHDOG=1` every
//! half interval only if the heartbeat moved since its last look. A stalled loop therefore stops
//! the feeding and systemd restarts the service.

use std::io;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// A connection to systemd's notification socket.
pub struct SystemdNotifier {
    socket: UnixDatagram,
    addr: SocketAddr,
}

impl SystemdNotifier {
    /// The notifier of `$NOTIFY_SOCKET`, or `None` when not started by systemd.
    pub fn from_env() -> io::Result<Option<Self>> {
        match std::env::var_os("NOTIFY_SOCKET") {
            None => Ok(None),
            Some(path) => Self::connect(&path.to_string_lossy()).map(Some),
        }
    }

    /// A notifier for the socket `path` (`@name` for the abstract namespace).
    pub fn connect(path: &str) -> io::Result<Self> {
        let addr = match path.strip_prefix('@') {
            Some(name) => SocketAddr::from_abstract_name(name.as_bytes())?,
            None => SocketAddr::from_pathname(path)?,
        };
        Ok(Self {
            socket: UnixDatagram::unbound()?,
            addr,
        })
    }

    /// Sends one notification, e.g. `READY=1`.
    pub fn send(&self, state: &str) -> io::Result<()> {
        self.socket
            .send_to_addr(state.as_bytes(), &self.addr)
            .map(drop)
    }
}

/// Tells systemd (if it started us) that setup is complete. Returns whether it did.
pub fn notify_ready(status: &str) -> io::Result<bool> {
    notify(&format!("READY=1\nSTATUS={status}"))
}

/// Tells systemd (if it started us) that the process is stopping.
pub fn notify_stopping() -> io::Result<bool> {
    notify("STOPPING=1")
}

fn notify(state: &str) -> io::Result<bool> {
    match SystemdNotifier::from_env()? {
        Some(notifier) => notifier.send(state).map(|()| true),
        None => Ok(false),
    }
}

/// The watchdog interval systemd asks for (`$WATCHDOG_USEC`, for this process when
/// `$WATCHDOG_PID` is set), or `None`.
pub fn watchdog_interval() -> Option<Duration> {
    if let Some(pid) = std::env::var_os("WATCHDOG_PID")
        && pid.to_string_lossy().parse::<u32>().ok() != Some(std::process::id())
    {
        return None;
    }
    let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.parse().ok()?;
    (usec > 0).then(|| Duration::from_micros(usec))
}

/// What a process calls once its setup is complete: tells systemd it is ready (if systemd
/// started it) and starts feeding the watchdog from `heartbeat` (if the unit asks for one).
/// Failures are reported on stderr and leave the process running: systemd then times the unit
/// out, which is the visible outcome.
pub fn announce_ready(name: &'static str, heartbeat: &Heartbeat) -> Option<Watchdog> {
    if let Err(e) = notify_ready("running") {
        eprintln!("{name}: cannot notify systemd: {e}");
    }
    match start_watchdog(name, heartbeat.clone()) {
        Ok(watchdog) => watchdog,
        Err(e) => {
            eprintln!("{name}: cannot start the watchdog feeder: {e}");
            None
        }
    }
}

/// A counter the hot loop bumps once per cycle; the watchdog thread reads it.
#[derive(Clone, Debug, Default)]
pub struct Heartbeat(Arc<AtomicU64>);

impl Heartbeat {
    /// A new heartbeat at 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// One beat: a relaxed atomic add, allocation- and syscall-free.
    #[inline]
    pub fn beat(&self) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }

    /// Beats so far.
    pub fn count(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// The running watchdog feeder; dropping it stops the thread.
pub struct Watchdog {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Starts feeding systemd's watchdog, if it asked for one: every half `interval`, `WATCHDOG=1`
/// when `heartbeat` moved since the last look. `name` is used in the log line of a stall.
pub fn start_watchdog(name: &'static str, heartbeat: Heartbeat) -> io::Result<Option<Watchdog>> {
    let (Some(notifier), Some(interval)) = (SystemdNotifier::from_env()?, watchdog_interval())
    else {
        return Ok(None);
    };
    Ok(Some(spawn_feeder(name, notifier, interval / 2, heartbeat)))
}

/// Feeds `notifier` every `every` while `heartbeat` moves.
pub fn spawn_feeder(
    name: &'static str,
    notifier: SystemdNotifier,
    every: Duration,
    heartbeat: Heartbeat,
) -> Watchdog {
    let stop = Arc::new(AtomicBool::new(false));
    let stop_flag = stop.clone();
    let thread = std::thread::spawn(move || {
        let mut last = heartbeat.count();
        let mut stalled = false;
        while !stop_flag.load(Ordering::Relaxed) {
            std::thread::sleep(every);
            let now = heartbeat.count();
            if now != last {
                let _ = notifier.send("WATCHDOG=1");
                stalled = false;
            } else if !stalled {
                eprintln!("{name}: watchdog: the loop made no progress for {every:?}; not feeding");
                stalled = true;
            }
            last = now;
        }
    });
    Watchdog {
        stop,
        thread: Some(thread),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notifications_reach_the_socket_and_the_watchdog_feeds_only_a_live_loop() {
        let dir = std::env::temp_dir().join(format!("proprio-notify-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("notify.sock");
        let _ = std::fs::remove_file(&path);
        let systemd = UnixDatagram::bind(&path).unwrap();
        systemd
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        let notifier = SystemdNotifier::connect(path.to_str().unwrap()).unwrap();
        notifier.send("READY=1").unwrap();
        let mut buf = [0u8; 64];
        let n = systemd.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"READY=1");

        let heartbeat = Heartbeat::new();
        let notifier = SystemdNotifier::connect(path.to_str().unwrap()).unwrap();
        let feeder = spawn_feeder(
            "test",
            notifier,
            Duration::from_millis(20),
            heartbeat.clone(),
        );
        for _ in 0..10 {
            heartbeat.beat();
            std::thread::sleep(Duration::from_millis(10));
        }
        let n = systemd.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"WATCHDOG=1");
        // A stalled loop: after the last feed in flight, nothing more comes.
        std::thread::sleep(Duration::from_millis(60));
        systemd.set_nonblocking(true).unwrap();
        while systemd.recv(&mut buf).is_ok() {}
        std::thread::sleep(Duration::from_millis(100));
        assert!(systemd.recv(&mut buf).is_err(), "fed while stalled");
        drop(feeder);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn abstract_socket_names_are_understood() {
        let name = format!("proprio-notify-test-{}", std::process::id());
        let addr = SocketAddr::from_abstract_name(name.as_bytes()).unwrap();
        let systemd = UnixDatagram::bind_addr(&addr).unwrap();
        systemd
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        SystemdNotifier::connect(&format!("@{name}"))
            .unwrap()
            .send("STOPPING=1")
            .unwrap();
        let mut buf = [0u8; 32];
        let n = systemd.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"STOPPING=1");
    }
}

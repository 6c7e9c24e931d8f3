//! Progress of long runs on standard error: a bar redrawn in place on a terminal, a line every
//! tenth of the way otherwise (logs, CI).

use std::io::{IsTerminal, Write};
use std::time::Instant;

/// One task's progress.
pub struct Progress {
    label: String,
    total: usize,
    started: Instant,
    terminal: bool,
    last_tenth: usize,
}

impl Progress {
    /// Starts showing `label`, out of `total`.
    pub fn new(label: &str, total: usize) -> Self {
        Self {
            label: label.to_string(),
            total: total.max(1),
            started: Instant::now(),
            terminal: std::io::stderr().is_terminal(),
            last_tenth: 0,
        }
    }

    /// Shows `done` of the total, with `note`.
    pub fn show(&mut self, done: usize, note: &str) {
        if self.terminal {
            let line = self.line(done, note);
            let _ = write!(std::io::stderr(), "\r{line}\x1b[K");
        } else {
            let tenth = done * 10 / self.total;
            if tenth > self.last_tenth {
                self.last_tenth = tenth;
                eprintln!("{}", self.line(done, note));
            }
        }
    }

    /// The final state, on its own line.
    pub fn finish(&mut self, done: usize, note: &str) {
        let line = self.line(done, note);
        if self.terminal {
            eprintln!("\r{line}\x1b[K");
        } else {
            eprintln!("{line}");
        }
    }

    fn line(&self, done: usize, note: &str) -> String {
        const WIDTH: usize = 30;
        let filled = (done * WIDTH / self.total).min(WIDTH);
        let elapsed = self.started.elapsed().as_secs_f64();
        let eta = if done > 0 {
            format!(
                "{:.0} s left",
                elapsed * (self.total - done.min(self.total)) as f64 / done as f64
            )
        } else {
            "…".to_string()
        };
        format!(
            "{} [{}{}] {done}/{} {note}, {eta}",
            self.label,
            "#".repeat(filled),
            " ".repeat(WIDTH - filled),
            self.total
        )
    }
}

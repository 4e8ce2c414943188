//! The progress bar of a run: variants done, simulated occupant-seconds per wall-clock second, and
//! the time left at that rate. On a terminal one line is redrawn; otherwise (CI, a log file) a line is
//! printed per batch.

use std::io::{IsTerminal, Write};
use std::time::Instant;

pub struct Progress {
    total: usize,
    done: usize,
    simulated_s: f64,
    started: Instant,
    enabled: bool,
    terminal: bool,
}

impl Progress {
    /// A bar over `total` variants; `enabled` false keeps it silent (tests, `--quiet`).
    pub fn new(total: usize, already_done: usize, enabled: bool) -> Progress {
        Progress {
            total,
            done: already_done,
            simulated_s: 0.0,
            started: Instant::now(),
            enabled,
            terminal: std::io::stderr().is_terminal(),
        }
    }

    /// Records `variants` more done, each through `duration_s` of excitation, and redraws.
    pub fn advance(&mut self, variants: usize, duration_s: f64) {
        self.done += variants;
        self.simulated_s += variants as f64 * duration_s;
        if !self.enabled {
            return;
        }
        let line = self.line();
        let mut err = std::io::stderr();
        if self.terminal {
            let _ = write!(err, "\r{line}\x1b[K");
            if self.done >= self.total {
                let _ = writeln!(err);
            }
        } else {
            let _ = writeln!(err, "{line}");
        }
        let _ = err.flush();
    }

    /// `[########------------] 12/40 variants · 85.3 occupant-s/s · 0:42 left`.
    pub fn line(&self) -> String {
        const WIDTH: usize = 24;
        let fraction = if self.total == 0 { 1.0 } else { self.done as f64 / self.total as f64 };
        let filled = ((fraction * WIDTH as f64).round() as usize).min(WIDTH);
        let wall = self.started.elapsed().as_secs_f64().max(1e-9);
        let rate = self.simulated_s / wall;
        let per_variant = if self.simulated_s > 0.0 { self.simulated_s / self.done.max(1) as f64 } else { 0.0 };
        let left_s =
            if rate > 0.0 { (self.total - self.done.min(self.total)) as f64 * per_variant / rate } else { 0.0 };
        format!(
            "[{}{}] {}/{} variants · {:.1} occupant-s/s · {} left",
            "#".repeat(filled),
            "-".repeat(WIDTH - filled),
            self.done,
            self.total,
            rate,
            clock(left_s)
        )
    }
}

/// `m:ss` or `h:mm:ss`.
fn clock(seconds: f64) -> String {
    let s = seconds.round() as u64;
    if s >= 3600 {
        format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
    } else {
        format!("{}:{:02}", s / 60, s % 60)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_counts_variants_and_formats_time() {
        let mut p = Progress::new(40, 0, false);
        p.advance(10, 5.0);
        let line = p.line();
        assert!(line.starts_with("[######------------------] 10/40 variants"), "{line}");
        assert_eq!(clock(42.0), "0:42");
        assert_eq!(clock(3725.0), "1:02:05");
    }
}

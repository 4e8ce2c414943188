//! The progress bar of a run: variants done, simulated occupant-seconds per wall-clock second, and
//! the time left at that rate. On a terminal one line is redrawn; otherwise (CI, a log file) a line is
//! printed per batch.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// The progress of the run in this process and a request to stop it, for a caller on another thread:
/// the Python package polls it for a notebook's progress bar and asks for a stop on Ctrl-C. A run
/// checks the request before each batch and stops with its finished batches kept (`--resume` finishes
/// it).
pub struct RunControl {
    done: AtomicUsize,
    total: AtomicUsize,
    stop: AtomicBool,
}

/// The one [`RunControl`] of this process.
pub static CONTROL: RunControl =
    RunControl { done: AtomicUsize::new(0), total: AtomicUsize::new(0), stop: AtomicBool::new(false) };

impl RunControl {
    /// Asks the running run (or the next one) to stop before its next batch.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    pub fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// (variants done, variants in the run) of the latest run.
    pub fn counts(&self) -> (usize, usize) {
        (self.done.load(Ordering::SeqCst), self.total.load(Ordering::SeqCst))
    }

    /// Clears the counts and the stop request for a new run.
    pub fn reset(&self) {
        self.done.store(0, Ordering::SeqCst);
        self.total.store(0, Ordering::SeqCst);
        self.stop.store(false, Ordering::SeqCst);
    }
}

pub struct Progress {
    total: usize,
    done: usize,
    /// Variants done by this process (a resumed run's earlier ones are in `done` only).
    done_here: usize,
    simulated_s: f64,
    started: Instant,
    enabled: bool,
    terminal: bool,
}

impl Progress {
    /// A bar over `total` variants; `enabled` false keeps it silent (tests, `--quiet`).
    pub fn new(total: usize, already_done: usize, enabled: bool) -> Progress {
        CONTROL.total.store(total, Ordering::SeqCst);
        CONTROL.done.store(already_done, Ordering::SeqCst);
        Progress {
            total,
            done: already_done,
            done_here: 0,
            simulated_s: 0.0,
            started: Instant::now(),
            enabled,
            terminal: std::io::stderr().is_terminal(),
        }
    }

    /// Records `variants` more done, each through `duration_s` of excitation, and redraws.
    pub fn advance(&mut self, variants: usize, duration_s: f64) {
        self.done += variants;
        self.done_here += variants;
        CONTROL.done.store(self.done, Ordering::SeqCst);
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
        self.line_at(self.started.elapsed().as_secs_f64())
    }

    /// The line after `wall_s` seconds of this process: the rate and the time left count only the
    /// variants it ran, so that a resumed run's time left is not shortened by the ones done before.
    fn line_at(&self, wall_s: f64) -> String {
        const WIDTH: usize = 24;
        let fraction = if self.total == 0 { 1.0 } else { self.done as f64 / self.total as f64 };
        let filled = ((fraction * WIDTH as f64).round() as usize).min(WIDTH);
        let rate = self.simulated_s / wall_s.max(1e-9);
        let per_variant = if self.done_here > 0 { self.simulated_s / self.done_here as f64 } else { 0.0 };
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

    /// Resumed with 8 of 10 done, one more 10 s variant in 5 s: 2 occupant-s/s, and the last variant's
    /// 10 s take 5 s more.
    #[test]
    fn a_resumed_run_counts_only_its_own_variants_for_the_time_left() {
        let mut p = Progress::new(10, 8, false);
        p.advance(1, 10.0);
        assert_eq!(p.line_at(5.0), "[######################--] 9/10 variants · 2.0 occupant-s/s · 0:05 left");
    }
}

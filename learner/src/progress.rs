//! A progress bar for long work on stderr (offline training's updates).

use std::io::Write;
use std::time::{Duration, Instant};

/// A progress bar on stderr, `updates 12000/50000  [####....]  24 %  3.1 k/s
/// ETA 12 s`: redrawn in place four times a second on a terminal, a line
/// every five seconds otherwise (a log file).
pub(crate) struct ProgressBar {
    total: u64,
    start: Instant,
    last: Instant,
    on: bool,
    terminal: bool,
}

impl ProgressBar {
    pub(crate) fn new(total: u64, on: bool) -> Self {
        use std::io::IsTerminal;
        let terminal = std::io::stderr().is_terminal();
        ProgressBar { total, start: Instant::now(), last: Instant::now(), on, terminal }
    }

    pub(crate) fn tick(&mut self, done: u64) {
        let every = if self.terminal { Duration::from_millis(250) } else { Duration::from_secs(5) };
        if !self.on || self.last.elapsed() < every {
            return;
        }
        self.last = Instant::now();
        self.draw(done);
    }

    fn draw(&self, done: u64) {
        let secs = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = done as f64 / secs;
        let eta = if rate > 0.0 { (self.total - done) as f64 / rate } else { f64::INFINITY };
        let pct = 100.0 * done as f64 / self.total.max(1) as f64;
        let width = 30;
        let filled = (width as f64 * done as f64 / self.total.max(1) as f64) as usize;
        let bar: String = "#".repeat(filled) + &".".repeat(width - filled.min(width));
        let mut err = std::io::stderr().lock();
        let (start, end) = if self.terminal { ("\r", "") } else { ("", "\n") };
        let _ = write!(
            err,
            "{start}updates {done}/{}  [{bar}] {pct:>3.0} %  {:.1} k/s  ETA {eta:.0} s  {end}",
            self.total,
            rate / 1e3
        );
        let _ = err.flush();
    }

    pub(crate) fn finish(&self) {
        if self.on {
            self.draw(self.total);
            if self.terminal {
                eprintln!();
            }
        }
    }
}

//! What `flowgrasp experiments` shows while it runs: on a terminal, one bar per running job
//! (its elapsed time and the last line its run logged: the phase it is in) under an overall
//! bar with the runs done and the ETA; the one-line result of each finished run above the
//! bars. Elsewhere (a pipe, a CI log) only the result lines, as plain text.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often a job's bar looks at its run's log.
const TAIL_EVERY: Duration = Duration::from_millis(250);
/// The bytes of the log's end that hold its last line.
const TAIL_BYTES: u64 = 4096;
/// The longest log line a job's bar shows.
const SHOWN_CHARS: usize = 70;

pub struct Board {
    /// None when standard error is not a terminal.
    bars: Option<(MultiProgress, ProgressBar)>,
}

impl Board {
    pub fn new(runs: usize) -> Self {
        Self::with_bars(runs, std::io::stderr().is_terminal())
    }

    fn with_bars(runs: usize, bars: bool) -> Self {
        let bars = bars.then(|| {
            let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
            let overall = multi.add(ProgressBar::new(runs as u64));
            overall.set_style(style(
                "{bar:30.cyan/blue} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
            ));
            overall.enable_steady_tick(Duration::from_millis(500));
            (multi, overall)
        });
        Board { bars }
    }

    /// A bar for a run starting now, showing the last line of its log `log`.
    pub fn job(&self, label: String, log: PathBuf) -> JobBar {
        let Some((multi, overall)) = &self.bars else {
            return JobBar::default();
        };
        let bar = multi.insert_before(overall, ProgressBar::new_spinner());
        bar.set_style(style("{spinner} {prefix} {elapsed:>4} {wide_msg}"));
        bar.set_prefix(label);
        let stop = Arc::new(AtomicBool::new(false));
        let (flag, shown) = (stop.clone(), bar.clone());
        let thread = std::thread::spawn(move || {
            while !flag.load(Ordering::Relaxed) {
                if let Some(line) = last_line(&log) {
                    shown.set_message(line.chars().take(SHOWN_CHARS).collect::<String>());
                }
                shown.tick();
                std::thread::sleep(TAIL_EVERY);
            }
        });
        JobBar {
            bar: Some(bar),
            stop,
            thread: Some(thread),
        }
    }

    /// A run finished: its result line, and one more run on the overall bar.
    pub fn finished(&self, line: &str) {
        match &self.bars {
            Some((multi, overall)) => {
                overall.inc(1);
                if multi.println(line).is_err() {
                    eprintln!("{line}");
                }
            }
            None => eprintln!("{line}"),
        }
    }

    pub fn finish(self) {
        if let Some((multi, overall)) = self.bars {
            overall.finish_and_clear();
            let _ = multi.clear();
        }
    }
}

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar())
}

/// A running job's bar; dropping it removes the bar.
#[derive(Default)]
pub struct JobBar {
    bar: Option<ProgressBar>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for JobBar {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// The last non-empty line of the file at `path` (None while it is empty or unreadable).
fn last_line(path: &Path) -> Option<String> {
    let mut file = std::fs::File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    file.seek(SeekFrom::Start(len.saturating_sub(TAIL_BYTES)))
        .ok()?;
    let mut tail = Vec::new();
    file.read_to_end(&mut tail).ok()?;
    String::from_utf8_lossy(&tail)
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .map(String::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_line_of_a_growing_log() {
        let dir = tempfile::tempdir().expect("temp dir");
        let log = dir.path().join("run.log");
        assert_eq!(last_line(&log), None);
        std::fs::write(&log, "").expect("write");
        assert_eq!(last_line(&log), None);
        let long = "x".repeat(5000);
        std::fs::write(&log, format!("{long}\n[    1.000 s] phase slosh\n\n")).expect("write");
        assert_eq!(
            last_line(&log).as_deref(),
            Some("[    1.000 s] phase slosh")
        );
    }

    #[test]
    fn without_a_terminal_there_are_no_bars() {
        let board = Board::with_bars(2, false);
        let job = board.job("gt seed 1".into(), PathBuf::from("missing.log"));
        assert!(job.bar.is_none() && job.thread.is_none());
        drop(job);
        board.finish();
    }
}

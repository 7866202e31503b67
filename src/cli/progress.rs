//! The progress bar of long runs: events, events/s and event time, shown once a run has
//! lasted a second, and only on a terminal.

use flowgrasp_engine::dataflow::Monitor;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub struct Progress {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

pub fn start(monitor: Arc<Monitor>) -> Progress {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let thread = std::thread::spawn(move || {
        let started = Instant::now();
        let mut bar: Option<ProgressBar> = None;
        while !flag.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(100));
            let elapsed = started.elapsed();
            if elapsed < Duration::from_secs(1) {
                continue;
            }
            let bar = bar.get_or_insert_with(|| {
                let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
                bar.set_style(
                    ProgressStyle::with_template("{spinner} {elapsed} {msg}")
                        .unwrap_or_else(|_| ProgressStyle::default_spinner()),
                );
                bar
            });
            let events = monitor.events();
            let rate = events as f64 / elapsed.as_secs_f64();
            bar.set_message(format!(
                "{events} events, {:.2} M events/s, event time {:.3} s",
                rate / 1e6,
                monitor.event_time() as f64 / 1e6
            ));
            bar.tick();
        }
        if let Some(bar) = bar {
            bar.finish_and_clear();
        }
    });
    Progress {
        stop,
        thread: Some(thread),
    }
}

impl Progress {
    pub fn finish(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

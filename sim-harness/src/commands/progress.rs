//! The progress of a run of seeds on the terminal: a bar, or (a log, CI) a line every 10 s.

use causal_probe_sim::study::Progress;
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::Mutex;
use std::time::Instant;

/// A progress bar per run of seeds, on stderr.
#[derive(Default)]
pub struct Bars {
    bar: Mutex<Option<ProgressBar>>,
}

impl Progress for Bars {
    fn start(&self, label: &str, total: u64) {
        if let Ok(mut slot) = self.bar.lock() {
            *slot = Some(progress(total, label));
        }
    }
    fn advance(&self, n: u64) {
        if let Ok(slot) = self.bar.lock()
            && let Some(bar) = slot.as_ref()
        {
            bar.inc(n);
        }
    }
    fn finish(&self) {
        if let Ok(mut slot) = self.bar.lock()
            && let Some(bar) = slot.take()
        {
            bar.finish_and_clear();
        }
    }
    fn note(&self, line: &str) {
        println!("{line}");
    }
}

/// A progress bar on a terminal; elsewhere (a log, CI) a line every 10 s: done, total, ETA.
fn progress(total: u64, what: &str) -> ProgressBar {
    use std::io::IsTerminal as _;
    if !std::io::stderr().is_terminal() {
        let pb = ProgressBar::hidden();
        pb.set_length(total);
        let (bar, what) = (pb.clone(), what.to_string());
        std::thread::spawn(move || progress_lines(&bar, &what));
        return pb;
    }
    let pb = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} rollouts, eta {eta}") {
        pb.set_style(style);
    }
    pb.set_message(what.to_string());
    pb
}

/// Prints `bar`'s progress every 10 s until it finishes (for output that is not a terminal).
fn progress_lines(bar: &ProgressBar, what: &str) {
    let started = Instant::now();
    loop {
        for _ in 0..100 {
            std::thread::sleep(std::time::Duration::from_millis(100));
            if bar.is_finished() {
                return;
            }
        }
        let (done, total) = (bar.position(), bar.length().unwrap_or(0));
        let secs = started.elapsed().as_secs_f64();
        let eta = if done > 0 {
            secs * (total.saturating_sub(done)) as f64 / done as f64
        } else {
            f64::NAN
        };
        eprintln!("{what}: {done}/{total} rollouts, {secs:.0} s elapsed, eta {eta:.0} s");
    }
}

//! The archive-level progress bar: trials done, failed and left, and the ETA; log lines are
//! printed above it. Ctrl-C stops a run between trials.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;
use bodykit_mosh::batch::run::Counts;
use indicatif::{ProgressBar, ProgressStyle};

/// A flag the first Ctrl-C sets (the trials in flight finish, their claims are released); a
/// second one exits at once, leaving claims a rerun on this host takes over.
pub fn interrupt() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("Ctrl-C: finishing the trials in flight (again to quit now)");
    })
    .context("installing the Ctrl-C handler")?;
    Ok(stop)
}

pub struct Bar(ProgressBar);

impl Bar {
    /// A bar over `total` trials.
    pub fn new(total: usize) -> Bar {
        let bar = ProgressBar::new(total as u64);
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} {elapsed} eta {eta}")
                .unwrap_or(ProgressStyle::default_bar()),
        );
        bar.set_message("stage I");
        Bar(bar)
    }

    /// Shows `c`.
    pub fn show(&self, c: &Counts) {
        self.0.set_position((c.done + c.failed + c.busy) as u64);
        self.0.set_message(format!(
            "{} done, {} failed, {} left",
            c.done,
            c.failed,
            c.left()
        ));
    }

    /// Prints `what: line` above the bar.
    pub fn log(&self, what: &str, line: &str) {
        self.0.suspend(|| eprintln!("{what}: {line}"));
    }

    /// Leaves the bar where it ended.
    pub fn finish(&self) {
        self.0.abandon();
    }
}

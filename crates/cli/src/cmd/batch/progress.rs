//! The archive-level progress bar: trials done, failed and left, and the ETA; log lines are
//! printed above it.

use bodykit_mosh::batch::run::Counts;
use indicatif::{ProgressBar, ProgressStyle};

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

//! A Ctrl-C flag and one progress bar per stage, behind the libraries' staged progress
//! callbacks `(stage, done, total)` (training, the RGB-D fit).

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

pub struct StageBars {
    stop: Arc<AtomicBool>,
    bar: Mutex<Option<(String, ProgressBar)>>,
}

impl StageBars {
    /// Installs the Ctrl-C handler.
    pub fn new() -> anyhow::Result<StageBars> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst))
            .context("installing the Ctrl-C handler")?;
        Ok(StageBars {
            stop,
            bar: Mutex::new(None),
        })
    }

    /// Shows (stage, done, total) on the stage's bar, starting a new bar when the stage
    /// changes; breaks once Ctrl-C was pressed.
    pub fn report(&self, stage: &str, done: usize, total: usize) -> ControlFlow<()> {
        if self.stop.load(Ordering::SeqCst) {
            return ControlFlow::Break(());
        }
        let mut bar = self.bar.lock().unwrap_or_else(|e| e.into_inner());
        if bar.as_ref().is_none_or(|(s, _)| s != stage) {
            if let Some((_, b)) = bar.take() {
                b.finish();
            }
            let b = ProgressBar::new(total as u64).with_message(stage.to_string());
            b.set_style(
                ProgressStyle::with_template("{msg:32} [{bar:40}] {pos}/{len} {elapsed}")
                    .unwrap_or(ProgressStyle::default_bar()),
            );
            *bar = Some((stage.to_string(), b));
        }
        if let Some((_, b)) = bar.as_ref() {
            b.set_position(done as u64);
        }
        ControlFlow::Continue(())
    }

    /// Leaves the last bar where it stopped.
    pub fn close(&self) {
        if let Some((_, b)) = self.bar.lock().unwrap_or_else(|e| e.into_inner()).take() {
            b.abandon();
        }
    }
}

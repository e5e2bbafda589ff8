//! Long calls run with the GIL released on a worker thread while the calling thread relays
//! their progress to a Python callback and watches for Ctrl-C (KeyboardInterrupt).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use pyo3::prelude::*;

/// How often the calling thread checks for signals while the worker runs.
const POLL: Duration = Duration::from_millis(50);

/// A message from the worker.
pub enum Event<P, R> {
    /// A progress value for the callback.
    Progress(P),
    /// The worker's result.
    Done(PyResult<R>),
}

/// Runs `work` on its own thread, passing each progress value it sends to `on_progress`
/// (with the GIL held) and returning its result. On Ctrl-C (or an exception from
/// `on_progress`) this raises at once and sets the flag `work` was given, so a worker that
/// polls it stops early; one that cannot (MoSh) finishes in the background, unseen.
pub fn run<P: Send + 'static, R: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(mpsc::Sender<Event<P, R>>, Arc<AtomicBool>) + Send + 'static,
    mut on_progress: impl FnMut(Python<'_>, P) -> PyResult<()>,
) -> PyResult<R> {
    let (tx, rx) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let worker_stop = stop.clone();
    std::thread::spawn(move || work(tx, worker_stop));
    let mut rx = Some(rx);
    let result = loop {
        let receiver = rx.take().expect("the receiver is put back each turn");
        let (event, receiver) = py.detach(move || (receiver.recv_timeout(POLL), receiver));
        rx = Some(receiver);
        let step = match event {
            // Signals are checked after each progress value too: a worker that reports more
            // often than POLL would otherwise never let Ctrl-C through.
            Ok(Event::Progress(p)) => on_progress(py, p).and_then(|()| py.check_signals()),
            Ok(Event::Done(result)) => break result,
            Err(mpsc::RecvTimeoutError::Timeout) => py.check_signals(),
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                Err(crate::errors::Error::new_err("the worker thread panicked"))
            }
        };
        if let Err(e) = step {
            break Err(e);
        }
    };
    if result.is_err() {
        stop.store(true, Ordering::Relaxed);
    }
    result
}

//! Ctrl-C during a solve: the solve runs off the GIL on a worker thread while
//! the calling thread, Python's main thread as a rule, checks for signals.
//!
//! Python runs signal handlers only on its main thread and only while that
//! thread holds the GIL, so a solve that releases the GIL on the main thread
//! would not hear Ctrl-C until it returns. Here the calling thread waits in
//! short slices, checks signals between them, and on a signal raises the
//! solve's [`Interrupt`]: the SQP stops at its next iteration
//! (`Status::Interrupted`) and the signal's exception (`KeyboardInterrupt`)
//! is raised once the worker has returned.

use std::sync::{Condvar, Mutex};
use std::time::Duration;

use pyo3::prelude::*;
use vmc_core::nlp::Interrupt;

/// How often the waiting thread checks for signals.
const POLL: Duration = Duration::from_millis(50);

/// Stack of the worker thread: the main thread's usual size, since the
/// solve ran there before.
const STACK: usize = 8 << 20;

/// Runs `work` without the GIL on a worker thread and returns its result;
/// a signal whose handler raises (Ctrl-C) cancels `interrupt` and is raised
/// after `work` returns. A panic in `work` resumes on this thread (PyO3
/// turns it into `PanicException`, as for a solve on this thread).
pub(crate) fn detach_interruptible<R, F>(
    py: Python<'_>,
    interrupt: &Interrupt,
    work: F,
) -> PyResult<R>
where
    R: Send,
    F: FnOnce() -> R + Send,
{
    // `true` once the worker is done; the condition wakes the waiting thread
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|scope| {
        let finished = &done;
        let worker = std::thread::Builder::new()
            .name("vmc-solve".into())
            .stack_size(STACK)
            .spawn_scoped(scope, move || {
                // set `done` even when `work` panics
                struct Notify<'a>(&'a (Mutex<bool>, Condvar));
                impl Drop for Notify<'_> {
                    fn drop(&mut self) {
                        *self.0.0.lock().unwrap_or_else(|e| e.into_inner()) = true;
                        self.0.1.notify_all();
                    }
                }
                let _notify = Notify(finished);
                work()
            });
        let worker = match worker {
            Ok(w) => w,
            Err(e) => {
                return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                    "could not start the solve's thread: {e}"
                )));
            }
        };
        let mut raised: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                let (lock, wake) = &done;
                let guard = lock.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) = wake
                    .wait_timeout_while(guard, POLL, |done| !*done)
                    .unwrap_or_else(|e| e.into_inner());
                *guard
            });
            if finished {
                break;
            }
            if raised.is_none()
                && let Err(e) = py.check_signals()
            {
                interrupt.cancel();
                raised = Some(e);
            }
        }
        let r = match worker.join() {
            Ok(r) => r,
            Err(payload) => std::panic::resume_unwind(payload),
        };
        match raised {
            Some(e) => Err(e),
            None => Ok(r),
        }
    })
}

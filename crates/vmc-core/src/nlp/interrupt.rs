//! A request to stop a running solve from outside it.
//!
//! The SQP polls its [`Interrupt`] once per iteration, before the next QP,
//! and ends with [`super::Status::Interrupted`] and its best iterate when
//! the interrupt is raised. Raising it is thread safe: another thread calls
//! [`Interrupt::cancel`] (a multistart stopping an attempt that cannot win,
//! a binding that saw Ctrl-C), or the interrupt carries a poll that the
//! solver asks each time.

use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A poll asked once per SQP iteration; `true` stops the solve.
pub type Poll = dyn Fn() -> bool + Send + Sync;

/// A cancellation token for [`super::SqpSolver`]: a shared flag and an
/// optional poll. The default never interrupts. Clones share the flag, so
/// a clone kept by another thread can cancel the solve.
#[derive(Clone, Default)]
pub struct Interrupt {
    flag: Option<Arc<AtomicBool>>,
    poll: Option<Arc<Poll>>,
}

impl Interrupt {
    /// An interrupt that [`Interrupt::cancel`] raises.
    pub fn new() -> Self {
        Self {
            flag: Some(Arc::new(AtomicBool::new(false))),
            poll: None,
        }
    }

    /// An interrupt raised by [`Interrupt::cancel`] or when `poll` returns
    /// `true`.
    pub fn with_poll(poll: impl Fn() -> bool + Send + Sync + 'static) -> Self {
        Self {
            flag: Some(Arc::new(AtomicBool::new(false))),
            poll: Some(Arc::new(poll)),
        }
    }

    /// An interrupt raised when `self` is, or when `poll` returns `true`.
    /// Cancelling the result does not cancel `self`.
    #[must_use]
    pub fn or_poll(&self, poll: impl Fn() -> bool + Send + Sync + 'static) -> Self {
        let outer = self.clone();
        Self::with_poll(move || outer.is_raised() || poll())
    }

    /// Raises the interrupt: a solve polling it stops at its next iteration.
    /// Does nothing on the default interrupt, which has no flag.
    pub fn cancel(&self) {
        if let Some(f) = &self.flag {
            f.store(true, Ordering::SeqCst);
        }
    }

    /// `true` once [`Interrupt::cancel`] was called or the poll says so.
    pub fn is_raised(&self) -> bool {
        self.flag.as_ref().is_some_and(|f| f.load(Ordering::SeqCst))
            || self.poll.as_ref().is_some_and(|p| p())
    }

    /// `true` for an interrupt that can be raised (not the default).
    pub fn is_armed(&self) -> bool {
        self.flag.is_some()
    }
}

impl fmt::Debug for Interrupt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.flag, &self.poll) {
            (None, _) => f.write_str("Interrupt(none)"),
            (Some(_), None) => f.write_str("Interrupt(flag)"),
            (Some(_), Some(_)) => f.write_str("Interrupt(flag, poll)"),
        }
    }
}

/// Settings compare equal whatever their interrupts: an interrupt is a
/// handle to a running solve, not a setting of it.
impl PartialEq for Interrupt {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flag_and_derived_interrupts_follow_their_source() {
        let a = Interrupt::new();
        let b = a.clone();
        let derived = a.or_poll(|| false);
        assert!(!a.is_raised() && !derived.is_raised());
        b.cancel();
        assert!(a.is_raised() && derived.is_raised());
        // cancelling a derived interrupt leaves its source alone
        let c = Interrupt::new();
        let d = c.or_poll(|| false);
        d.cancel();
        assert!(d.is_raised() && !c.is_raised());
        // the default has nothing to raise
        let none = Interrupt::default();
        none.cancel();
        assert!(!none.is_raised() && !none.is_armed());
    }
}

//! Cooperative interruption of long computations.
//!
//! A caller that wants to stop a computation early (the Python bindings, on
//! Ctrl-C) creates an [`Interrupt`], runs the work inside [`Interrupt::scope`],
//! and calls [`Interrupt::request`] from another thread. The long loops of the
//! core (series terms, squarings, the jobs of a batch) look at
//! [`requested`] between matrix products and stop early; the entry point then
//! returns [`Error::Interrupted`](crate::Error::Interrupted). A loop cut short
//! leaves a partial value behind, which is never returned: a request is never
//! withdrawn, so the check after the loop sees it too.
//!
//! The token belongs to the thread that runs the work; the parallel parts of
//! the core hand it to their tasks ([`current`], then `scope` in each task).
//! Without a scope, [`requested`] is always false.
//!
//! ```
//! use ivexpm::interrupt::{requested, Interrupt};
//! let token = Interrupt::new();
//! token.scope(|| assert!(!requested()));
//! token.request();
//! token.scope(|| assert!(requested()));
//! assert!(!requested()); // outside the scope
//! ```

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A request to stop, shared between the thread that asks and the threads that work.
#[derive(Clone, Debug, Default)]
pub struct Interrupt(Option<Arc<AtomicBool>>);

thread_local! {
    static CURRENT: RefCell<Interrupt> = const { RefCell::new(Interrupt(None)) };
}

impl Interrupt {
    /// A token that has not been requested yet.
    pub fn new() -> Self {
        Interrupt(Some(Arc::new(AtomicBool::new(false))))
    }

    /// Asks the work running under this token to stop.
    pub fn request(&self) {
        if let Some(flag) = &self.0 {
            flag.store(true, Ordering::Relaxed);
        }
    }

    /// Whether [`request`](Self::request) was called.
    pub fn is_requested(&self) -> bool {
        self.0.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// Runs `f` with this token as the calling thread's current one.
    pub fn scope<T>(&self, f: impl FnOnce() -> T) -> T {
        let previous = CURRENT.with(|c| c.replace(self.clone()));
        // Restored on unwind too, so a panic does not leave the token behind.
        struct Restore(Option<Interrupt>);
        impl Drop for Restore {
            fn drop(&mut self) {
                if let Some(p) = self.0.take() {
                    CURRENT.with(|c| *c.borrow_mut() = p);
                }
            }
        }
        let _restore = Restore(Some(previous));
        f()
    }
}

/// The calling thread's current token (one that is never requested outside a scope).
pub fn current() -> Interrupt {
    CURRENT.with(|c| c.borrow().clone())
}

/// Whether the calling thread's current token has been requested.
#[inline]
pub fn requested() -> bool {
    CURRENT.with(|c| c.borrow().is_requested())
}

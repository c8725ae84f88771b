//! Cancellation passed in: one [`Cancel`] token per run, cloned into every source that runs
//! SUMO. Cancelling it ends every SUMO child of those sources promptly (their waits and reads
//! poll it, every 10–50 ms) and makes them return [`BridgeError::Cancelled`].

use crate::error::{BridgeError, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A cancellation token: clones share one flag. Cancel it from anywhere (a Ctrl-C handler,
/// another thread); whatever was handed a clone stops at its next poll.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A token that is not cancelled.
    pub fn new() -> Self {
        Self::default()
    }

    /// Cancels every holder of this token (and of its clones). Cannot be undone.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether this token (or a clone of it) has been cancelled.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }

    /// `Err(Cancelled)` once cancelled.
    pub fn check(&self) -> Result<()> {
        if self.is_cancelled() {
            Err(BridgeError::Cancelled)
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_flag() {
        let run = Cancel::new();
        let source = run.clone();
        assert!(!source.is_cancelled() && source.check().is_ok());
        run.cancel();
        assert!(source.is_cancelled());
        assert!(matches!(source.check(), Err(BridgeError::Cancelled)));
    }
}

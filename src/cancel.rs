//! The stop flag every long job polls: zero while it may run, the number of the signal that
//! asked it to stop once one did. A job given [`NEVER`] runs to its end.

use std::sync::atomic::AtomicUsize;

/// A stop flag that is never raised.
pub static NEVER: AtomicUsize = AtomicUsize::new(0);

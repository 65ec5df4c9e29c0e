//! The operator's log: one line per event on stderr, `onboard: ...`.
//!
//! Lines are written straight to the locked stderr (no buffer, no allocation), so logging in
//! the loop leaves the heap alone.

/// Writes one line `onboard: <args>` to stderr; a closed stderr is ignored.
pub fn line(args: core::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    // Nothing to be done when stderr is gone; the loop goes on.
    let _ = writeln!(err, "onboard: {args}");
}

/// `log!("...", args)`: [`line`] with `format_args!`.
macro_rules! log {
    ($($arg:tt)*) => {
        $crate::log::line(format_args!($($arg)*))
    };
}

pub(crate) use log;

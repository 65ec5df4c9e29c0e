//! SIGINT and SIGTERM, never lost (docs/protocol.md, "Stopping").
//!
//! iceoryx2 catches SIGINT and SIGTERM in one global slot (`iceoryx2-bb-posix`'s
//! `SignalHandler`). `Node::wait` and a WaitSet's wake-up read it and clear it, and so does
//! every shared-memory segment iceoryx2 makes: it clears the slot before it zeroes the segment
//! (`SignalHandler::call_and_fetch`), to catch a `SIGBUS`. A signal that comes while a process
//! opens its ports is therefore cleared before anything reads it, and the process runs on
//! (measured with iceoryx2 0.10: an onboard sent SIGINT the moment its services were made
//! ran on for minutes, until it was killed).
//!
//! [`install`] keeps a flag of this process's own: `signal-hook` puts a handler in front of
//! iceoryx2's that sets it, and then calls iceoryx2's, so iceoryx2's own waits still end on
//! the signal. The flag is never cleared. iceoryx2 installs its handler only once, the first
//! time it looks at signals, and without calling the one before it; so [`install`] makes it
//! look first, and chains in front of it after.

use core::time::Duration;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, LazyLock, Mutex};

use iceoryx2::prelude::*;

/// Set by SIGINT or SIGTERM once [`install`] ran; never cleared.
static REQUESTED: LazyLock<Arc<AtomicBool>> = LazyLock::new(|| Arc::new(AtomicBool::new(false)));

/// The handlers could not be installed.
#[derive(Debug, thiserror::Error)]
#[error("cannot install the SIGINT and SIGTERM handlers: {reason}")]
pub struct InstallError {
    /// The operating system's error.
    reason: std::io::Error,
}

/// Whether [`install`] ran.
static INSTALLED: Mutex<bool> = Mutex::new(false);

/// Installs the handlers that keep SIGINT and SIGTERM (see the module's header), once: a
/// later call does nothing. Call it before any iceoryx2 node exists: at the start of `main`,
/// or where a process that worked without shared resources until then opens its ports
/// (`host-sim fly` after its rehearsal, which a signal ends at once).
pub fn install() -> Result<(), InstallError> {
    let mut installed = INSTALLED.lock().unwrap_or_else(|e| e.into_inner());
    if *installed {
        return Ok(());
    }
    // iceoryx2 installs its handlers here, if it has not yet; a signal caught by them since
    // is read once, below, after ours are in place.
    let before = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&REQUESTED))
            .map_err(|reason| InstallError { reason })?;
    }
    if before {
        REQUESTED.store(true, Ordering::Relaxed);
    }
    *installed = true;
    Ok(())
}

/// Whether SIGINT or SIGTERM came since [`install`] (always false without it).
pub fn termination_requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// The process was asked to end: SIGINT or SIGTERM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("SIGINT or SIGTERM")]
pub struct Terminated;

/// `node.wait(timeout)`, and `Err` also when SIGINT or SIGTERM came at any time since
/// [`install`], not only during the wait.
pub fn wait(node: &Node<ipc::Service>, timeout: Duration) -> Result<(), Terminated> {
    if termination_requested() || node.wait(timeout).is_err() || termination_requested() {
        return Err(Terminated);
    }
    Ok(())
}

//! SIGINT (Ctrl-C) and SIGTERM end a run cleanly: the handler only sets a
//! flag (all a signal handler may safely do); the loop reads it before each
//! tick and stops as at its end, so files are flushed and closed and the
//! summary is printed.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Routes SIGINT and SIGTERM to the flag (once, at start).
pub fn install() {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// Whether a signal asked the run to end.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

//! Ctrl-C and SIGTERM: the first sets the process's stop flag (every loop ends at its next step
//! boundary, outputs complete), a second exits at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The process's stop flag, set by the first Ctrl-C or SIGTERM (the handler is installed on the
/// first call; every call returns the same flag).
pub fn install_ctrlc() -> Arc<AtomicBool> {
    static STOP: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    STOP.get_or_init(install_handler).clone()
}

fn install_handler() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // Ignore install errors (a handler may already exist, e.g. inside a test harness). The first
    // Ctrl-C (or SIGTERM) sets the flag — a run stops at the next step boundary, the debugger's
    // window closes, every output flushed; a second one exits at once, for whatever still waits
    // after it (a viewer that takes no frames).
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            eprintln!("interrupted twice: exiting now (outputs already written are complete; the last ones may not be)");
            std::process::exit(130);
        }
    });
    stop
}

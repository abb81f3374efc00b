//! SIGINT and SIGTERM: the first asks the runner to stop after the chunk in flight (finished
//! chunks are kept for `--resume`); a second one ends the process at once. `scancel`, batch
//! time limits and preemption send SIGTERM, so a Slurm task stops as cleanly as a Ctrl-C.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use signal_hook::consts::{SIGINT, SIGPIPE, SIGTERM};

/// Set by the first SIGINT or SIGTERM.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// The signal that set [`STOP`].
static WHICH: AtomicUsize = AtomicUsize::new(0);

/// Installs the handlers (once per process; later calls do nothing).
pub fn install() {
    static DONE: std::sync::Once = std::sync::Once::new();
    DONE.call_once(|| {
        for sig in [SIGINT, SIGTERM] {
            // Registered first, so it sees STOP as the previous signal left it: armed from the
            // second signal on.
            let _ = signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, &STOP);
            let _ = signal_hook::flag::register_usize(sig, &WHICH, sig as usize);
            let _ = signal_hook::flag::register(sig, &STOP);
        }
    });
}

/// The exit status after a stop on request: 130 after SIGINT, 143 after SIGTERM.
pub fn exit_status() -> u8 {
    match WHICH.load(Ordering::SeqCst) as i32 {
        SIGTERM => 143,
        _ => 130,
    }
}

/// A closed stdout (`dhis status | head -1`) ends the process quietly, as it does any Unix
/// filter, instead of a failed write panicking (Rust ignores SIGPIPE by default).
pub fn default_sigpipe() {
    static ALWAYS: AtomicBool = AtomicBool::new(true);
    let _ = signal_hook::flag::register_conditional_default(SIGPIPE, &ALWAYS);
}

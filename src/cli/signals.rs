//! Process signals for the command line: SIGINT and SIGTERM request a clean
//! stop of the running script (it stops on a sweep boundary, writes its final
//! checkpoint and exits 130 or 143), each reported as the signal it was.
//!
//! [`on_signals`] is the reusable part: it runs a callback on a watcher
//! thread for each listed signal, so a caller can add its own (the ensemble
//! runner's SIGUSR1, say) without touching the stop handling.

use crate::script::{request_stop, StopSignal};
use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// Run `f(signal)` on a background thread each time one of `signals` arrives.
///
/// The callback runs on an ordinary thread (signal-hook's self-pipe), not in
/// the signal handler, so it may do anything a thread may; keep it short,
/// since signals arriving meanwhile are coalesced.
pub fn on_signals(signals: &[i32], mut f: impl FnMut(i32) + Send + 'static) -> std::io::Result<()> {
    let mut it = Signals::new(signals)?;
    std::thread::Builder::new()
        .name("flippy-signals".into())
        .spawn(move || {
            for sig in it.forever() {
                f(sig);
            }
        })?;
    Ok(())
}

/// Install the SIGINT / SIGTERM stop request once per process. The handler
/// only records the request; the script checks it between sweeps and in the
/// engine's progress hook.
pub fn install_stop_handler() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let r = on_signals(&[SIGINT, SIGTERM], |sig| {
            request_stop(if sig == SIGTERM {
                StopSignal::Terminate
            } else {
                StopSignal::Interrupt
            })
        });
        if let Err(e) = r {
            eprintln!("warning: cannot watch SIGINT/SIGTERM ({e}); an interrupt will kill the run without a checkpoint");
        }
    });
}

//! SIGINT, SIGTERM and SIGHUP, handled alike: the first asks the run to halt its running
//! nodes (deepest first), stop the robot and the drivers, print its summary and exit
//! with 128 + the signal; a second exits at once, after telling the robot to stop.
//!
//! A supervisor (systemd, a launch file) sends SIGTERM and a closed terminal SIGHUP, so
//! they must stop a robot exactly as Ctrl-C does.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, Mutex, Weak};

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use tines_host::ServiceTable;

/// The first signal received (0: none).
static RECEIVED: AtomicI32 = AtomicI32::new(0);

/// The services to stop when a second signal forces the exit (set once they exist).
/// Weak, so that the session's normal shutdown still destroys them.
static SERVICES: Mutex<Option<Weak<ServiceTable>>> = Mutex::new(None);

pub fn name(sig: i32) -> &'static str {
    match sig {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}

/// The first signal received, if any.
pub fn received() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Lets a forced exit stop these services' robots.
pub fn guard_services(s: &Arc<ServiceTable>) {
    *SERVICES.lock().unwrap_or_else(|e| e.into_inner()) = Some(Arc::downgrade(s));
}

/// Tells every Robot service known to [`guard_services`] to stop; for exits that skip
/// the normal shutdown.
pub fn stop_robots_now() {
    let services = SERVICES.lock().unwrap_or_else(|e| e.into_inner()).clone();
    if let Some(s) = services.and_then(|w| w.upgrade()) {
        for (name, e) in s.stop_robots() {
            eprintln!("tines: robot `{name}` did not accept stop: {e}");
        }
    }
}

/// Installs the handler thread; `stop` is set on the first signal. `what` says what the
/// first signal does, for its message.
pub fn install(stop: Arc<AtomicBool>, what: &'static str) -> Result<(), String> {
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])
        .map_err(|e| format!("cannot install the signal handlers: {e}"))?;
    std::thread::Builder::new()
        .name("tines-signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                if RECEIVED
                    .compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst)
                    .is_ok()
                {
                    eprintln!(
                        "tines: {} received: {what}; send it again to exit at once",
                        name(sig)
                    );
                    stop.store(true, Ordering::SeqCst);
                } else {
                    eprintln!(
                        "tines: {} received again: stopping the robot and exiting now, without halting",
                        name(sig)
                    );
                    stop_robots_now();
                    let first = RECEIVED.load(Ordering::SeqCst);
                    std::process::exit(128 + first);
                }
            }
        })
        .map_err(|e| format!("cannot start the signal thread: {e}"))?;
    Ok(())
}

//! The host's function table, kept once the host first hands it over.

use std::sync::atomic::{AtomicPtr, Ordering};

use tines_abi as abi;

static HOST: AtomicPtr<abi::tines_host_api> = AtomicPtr::new(std::ptr::null_mut());

/// Records the host API (every create call passes it) and sets up forwarding.
pub(crate) fn install(api: *const abi::tines_host_api) {
    if api.is_null() {
        return;
    }
    if HOST.swap(api as *mut _, Ordering::AcqRel).is_null() {
        crate::trace::install_forwarding();
    }
}

/// The host API, once any node or service has been created.
#[inline]
pub fn api() -> Option<&'static abi::tines_host_api> {
    let p = HOST.load(Ordering::Acquire);
    // SAFETY: the host keeps its API table alive for the life of the process.
    unsafe { p.as_ref() }
}

/// Engine clock in seconds: the simulated or monotonic time of the run ticking on this
/// thread (monotonic process time on other threads).
pub fn now() -> f64 {
    api().map(|h| unsafe { (h.now)() }).unwrap_or(0.0)
}

/// Logs `msg` at ERROR level through the host (target `tines::plugin`), where no tracing
/// subscriber of the plugin's own would see it.
pub(crate) fn log_error(msg: &str) {
    if let Some(h) = api() {
        // SAFETY: the table's functions take views valid for the call.
        unsafe {
            (h.log)(
                abi::TINES_LEVEL_ERROR,
                abi::tines_str::from_static("tines::plugin"),
                abi::tines_str::borrow(msg),
                abi::tines_str::EMPTY,
            )
        };
    }
}

//! What FMUs say through their logger callbacks, kept per instance so that an error can quote
//! the FMU's own words.

use std::collections::HashMap;
use std::ffi::{CStr, CString};
use std::sync::{Mutex, OnceLock};

use fmi::fmi3;

/// Collects what FMUs say through the logger callback (the `fmi` crate forwards it to the
/// `log` facade with the instance name as target), so errors can quote the FMU's own words.
struct FmuLog;

fn messages() -> &'static Mutex<HashMap<String, String>> {
    static M: OnceLock<Mutex<HashMap<String, String>>> = OnceLock::new();
    M.get_or_init(|| Mutex::new(HashMap::new()))
}

impl log::Log for FmuLog {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }
    fn log(&self, record: &log::Record) {
        if !self.enabled(record.metadata()) {
            return;
        }
        let text = record.args().to_string();
        if std::env::var_os("COSIM_FMU_LOG").is_some() {
            eprintln!("[{}] {}: {text}", record.target(), record.level());
        }
        if let Ok(mut m) = messages().lock() {
            m.insert(record.target().to_string(), text);
        }
    }
    fn flush(&self) {}
}

pub(crate) fn install_logger() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if log::set_logger(&FmuLog).is_ok() {
            log::set_max_level(log::LevelFilter::Warn);
        }
    });
}

pub(crate) fn last_message(instance: &str) -> Option<String> {
    messages().lock().ok().and_then(|mut m| m.remove(instance))
}

/// The FMI 3.0 logger: the environment is the instance's name, so a message is kept for that
/// instance's next error, as the FMI 2.0 path keeps them.
pub(crate) unsafe extern "C" fn log_fmi3(
    environment: *mut std::ffi::c_void,
    status: fmi3::binding::fmi3Status,
    category: fmi3::binding::fmi3String,
    message: fmi3::binding::fmi3String,
) {
    let _ = std::panic::catch_unwind(|| {
        if environment.is_null() || message.is_null() {
            return;
        }
        // SAFETY: the environment is the CString `start` boxed for this instance; the strings
        // are C strings for the duration of the call.
        let name = unsafe { &*(environment as *const CString) }.to_string_lossy().into_owned();
        // SAFETY: the environment is the instance's boxed CString (see `start_with`); the strings
        // are C strings for the call.
        let text = unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned();
        let category = if category.is_null() {
            String::new()
        } else {
            // SAFETY: the environment is the instance's boxed CString (see `start_with`); the
            // strings are C strings for the call.
            unsafe { CStr::from_ptr(category) }.to_string_lossy().into_owned()
        };
        if status >= fmi3::binding::fmi3Status_fmi3Warning {
            if std::env::var_os("COSIM_FMU_LOG").is_some() {
                eprintln!("[{name}] {category}: {text}");
            }
            if let Ok(mut m) = messages().lock() {
                m.insert(name, text);
            }
        }
    });
}

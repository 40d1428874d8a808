//! Logging through the importer's `fmi2CallbackLogger` only (never stdout/stderr), with the
//! categories of `fmu::LOG_CATEGORIES`.

use std::ffi::{CStr, CString, c_void};
use std::fmt;

use super::types::{Fmi2CallbackLogger, Fmi2Status};
use crate::fmu::LOG_CATEGORIES;

/// Index into `LOG_CATEGORIES`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Category {
    Warning = 0,
    Discard = 1,
    Error = 2,
    Fatal = 3,
    All = 4,
    Calls = 5,
}

impl Category {
    fn c_name(self) -> &'static CStr {
        match self {
            Category::Warning => c"logStatusWarning",
            Category::Discard => c"logStatusDiscard",
            Category::Error => c"logStatusError",
            Category::Fatal => c"logStatusFatal",
            Category::All => c"logAll",
            Category::Calls => c"logCalls",
        }
    }
}

/// Longest message passed to the importer, in bytes; longer ones are cut (with "…").
const MESSAGE_CAPACITY: usize = 2048;

pub(crate) struct Logger {
    callback: Option<Fmi2CallbackLogger>,
    environment: *mut c_void,
    instance_name: CString,
    enabled: [bool; LOG_CATEGORIES.len()],
    /// Preallocated so that logging needs no allocation.
    buffer: Vec<u8>,
}

// SAFETY: `environment` is an opaque token handed back to the importer's own callback; the
// FMI standard lets an instance be used from another thread than the one that created it
// (never two at a time), which is exactly what `Send` allows.
unsafe impl Send for Logger {}

impl Logger {
    /// Status categories start enabled, so that errors reach the user even when the importer
    /// does not turn logging on; `logCalls` follows `logging_on`.
    pub(crate) fn new(
        callback: Option<Fmi2CallbackLogger>,
        environment: *mut c_void,
        instance_name: CString,
        logging_on: bool,
    ) -> Self {
        let mut enabled = [true; LOG_CATEGORIES.len()];
        enabled[Category::All as usize] = logging_on;
        enabled[Category::Calls as usize] = logging_on;
        Self {
            callback,
            environment,
            instance_name,
            enabled,
            buffer: Vec::with_capacity(MESSAGE_CAPACITY + 1),
        }
    }

    pub(crate) fn is_enabled(&self, category: Category) -> bool {
        self.callback.is_some() && self.enabled[category as usize]
    }

    /// `fmi2SetDebugLogging`: no names switches every category; `logAll` switches every
    /// category; an unknown name changes nothing and is returned.
    pub(crate) fn set_debug_logging<'a>(
        &mut self,
        logging_on: bool,
        names: &[&'a [u8]],
    ) -> Result<(), &'a [u8]> {
        let mut chosen = [names.is_empty(); LOG_CATEGORIES.len()];
        for &name in names {
            let index = LOG_CATEGORIES
                .iter()
                .position(|(known, _)| known.as_bytes() == name)
                .ok_or(name)?;
            if index == Category::All as usize {
                chosen = [true; LOG_CATEGORIES.len()];
            }
            chosen[index] = true;
        }
        for (enabled, chosen) in self.enabled.iter_mut().zip(chosen) {
            if chosen {
                *enabled = logging_on;
            }
        }
        Ok(())
    }

    /// Pass a message to the importer if its category is enabled.
    pub(crate) fn log(&mut self, status: Fmi2Status, category: Category, message: fmt::Arguments) {
        if !self.is_enabled(category) {
            return;
        }
        let Some(callback) = self.callback else {
            return;
        };
        self.buffer.clear();
        let mut writer = EscapingWriter {
            out: &mut self.buffer,
            full: false,
        };
        let _ = fmt::write(&mut writer, message);
        self.buffer.push(0);
        // SAFETY: the callback is the importer's fmi2CallbackLogger as given to
        // fmi2Instantiate; all string arguments are NUL-terminated and live for the call,
        // and the message has every `%` doubled, so a printf-like logger finds no
        // conversion and reads no variadic argument.
        unsafe {
            callback(
                self.environment,
                self.instance_name.as_ptr(),
                status as i32,
                category.c_name().as_ptr(),
                self.buffer.as_ptr().cast(),
            );
        }
    }
}

/// Writes `%` as `%%` (the logger is printf-like) and `#` as `##` (FMI 2.0 reserves `#` for
/// `#r12#` value-reference tokens), drops NULs, and stops at `MESSAGE_CAPACITY`.
struct EscapingWriter<'a> {
    out: &'a mut Vec<u8>,
    full: bool,
}

impl fmt::Write for EscapingWriter<'_> {
    fn write_str(&mut self, text: &str) -> fmt::Result {
        for c in text.chars() {
            if self.full {
                return Ok(());
            }
            let mut utf8 = [0; 4];
            let encoded: &[u8] = match c {
                '%' => b"%%",
                '#' => b"##",
                '\0' => b"",
                _ => c.encode_utf8(&mut utf8).as_bytes(),
            };
            if self.out.len() + encoded.len() > MESSAGE_CAPACITY - 3 {
                self.out.extend_from_slice("…".as_bytes());
                self.full = true;
                return Ok(());
            }
            self.out.extend_from_slice(encoded);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn escaped(text: &str) -> String {
        let mut out = Vec::new();
        let _ = fmt::write(
            &mut EscapingWriter {
                out: &mut out,
                full: false,
            },
            format_args!("{text}"),
        );
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn percent_and_hash_are_doubled() {
        assert_eq!(escaped("50% of #r3#"), "50%% of ##r3##");
        assert_eq!(escaped("a\0b"), "ab");
    }

    #[test]
    fn long_messages_are_cut_on_a_character_boundary() {
        let text = "ü".repeat(MESSAGE_CAPACITY);
        let out = escaped(&text);
        assert!(out.len() <= MESSAGE_CAPACITY);
        assert!(out.ends_with('…'));
    }

    #[test]
    fn categories_switch_as_asked() {
        let mut logger = Logger::new(None, std::ptr::null_mut(), c"x".into(), false);
        assert!(logger.enabled[Category::Error as usize]);
        assert!(!logger.enabled[Category::Calls as usize]);
        logger.set_debug_logging(true, &[b"logCalls"]).unwrap();
        assert!(logger.enabled[Category::Calls as usize]);
        assert_eq!(
            logger.set_debug_logging(false, &[b"logAll", b"nonsense"]),
            Err(&b"nonsense"[..])
        );
        assert!(
            logger.enabled[Category::Calls as usize],
            "unchanged on error"
        );
        logger.set_debug_logging(false, &[b"logAll"]).unwrap();
        assert!(logger.enabled.iter().all(|&on| !on));
        logger.set_debug_logging(true, &[]).unwrap();
        assert!(logger.enabled.iter().all(|&on| on));
    }
}

//! Panics never cross the C boundary: every export runs its body under [`guard`], which
//! catches the unwind and hands the panic message back so it can go to the importer's
//! logger instead of stderr.
//!
//! The default panic hook prints to stderr, which an FMU must not do. [`install_hook`]
//! installs (once per process, in this library's own copy of std) a hook that, on threads
//! currently inside an FMI call, records the message in a thread-local slot instead;
//! anywhere else it defers to the previous hook, so a Rust host linking the rlib keeps its
//! own panic output. This is the only process-wide state in the library, and it holds no
//! model data.

use std::cell::{Cell, RefCell};
use std::panic::{self, AssertUnwindSafe};
use std::sync::Once;

thread_local! {
    static DEPTH: Cell<u32> = const { Cell::new(0) };
    static LAST_PANIC: RefCell<String> = const { RefCell::new(String::new()) };
}

static INSTALL: Once = Once::new();

pub(crate) fn install_hook() {
    INSTALL.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if DEPTH.with(Cell::get) > 0 {
                let location = info
                    .location()
                    .map(|l| format!(" at {}:{}", l.file(), l.line()))
                    .unwrap_or_default();
                let payload = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".to_owned());
                LAST_PANIC.with(|slot| *slot.borrow_mut() = format!("{payload}{location}"));
            } else {
                previous(info);
            }
        }));
    });
}

/// Run `body`; a panic in it becomes `Err(message)`.
pub(crate) fn guard<R>(body: impl FnOnce() -> R) -> Result<R, String> {
    DEPTH.with(|depth| depth.set(depth.get() + 1));
    let result = panic::catch_unwind(AssertUnwindSafe(body));
    DEPTH.with(|depth| depth.set(depth.get() - 1));
    result.map_err(|_| {
        LAST_PANIC.with(|slot| {
            let message = std::mem::take(&mut *slot.borrow_mut());
            if message.is_empty() {
                "panic".to_owned()
            } else {
                message
            }
        })
    })
}

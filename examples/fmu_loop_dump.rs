//! Print the τ and q histories of the cross-platform closed loops (`tests/common`'s
//! [`LOOPS`]: every arm, six laws, 2 s at 1 kHz) run through the library at
//! `$ROBOFMU_LIBRARY`, one line per loop: its name, then every value's IEEE-754 bits in hex.
//! `scripts/windows.sh` runs it natively on the shipped linux64 `.so` and under Wine on the
//! shipped win64 `.dll` and compares the two outputs byte for byte.

#[path = "../tests/common/mod.rs"]
mod common;

use std::fmt::Write as _;

use common::LOOPS;

const STEPS: usize = 2000;

fn main() {
    for spec in LOOPS {
        let mut line = spec.name();
        for bits in spec.history(STEPS) {
            let _ = write!(line, " {bits:016x}");
        }
        println!("{line}");
    }
}

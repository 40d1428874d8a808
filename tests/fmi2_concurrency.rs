//! Instances of the same and of different FMUs stepped from many threads of one process at
//! once, as parallel masters and parallel simulation runs do: every closed loop must give
//! the bits of its serial run. FMI 2.0 lets the importer use each instance from one thread
//! at a time; the library promises nothing less and nothing more: instances share no
//! mutable state (the catalogue's model descriptions are built once and then only read).

mod common;

use std::sync::{Arc, Barrier};

use common::{LOOPS, LoopSpec};

/// Communication steps per loop (1 ms each).
const STEPS: usize = 1500;
/// Threads at once: every loop of [`LOOPS`] twice, so that each FMU runs in two threads
/// (two instances of one FMU) beside four other FMUs of the same arm and other arms.
const COPIES: usize = 2;

#[test]
fn concurrent_closed_loops_equal_their_serial_runs_bit_for_bit() {
    let serial: Vec<Vec<u64>> = LOOPS.iter().map(|spec| spec.history(STEPS)).collect();
    let threads = LOOPS.len() * COPIES;
    assert!(threads >= 8);
    let start = Arc::new(Barrier::new(threads));
    let handles: Vec<_> = (0..COPIES)
        .flat_map(|_| LOOPS)
        .map(|spec: LoopSpec| {
            let start = Arc::clone(&start);
            std::thread::spawn(move || {
                // All threads instantiate and step at the same moment.
                start.wait();
                (spec, spec.history(STEPS))
            })
        })
        .collect();
    for handle in handles {
        let (spec, history) = handle.join().expect("a loop thread panicked");
        let index = LOOPS.iter().position(|known| *known == spec).unwrap();
        assert!(
            history == serial[index],
            "{}: a concurrent run differs from the serial one",
            spec.name()
        );
    }
    println!("{threads} threads × {STEPS} steps, each equal to its serial run bit for bit");
}

#[test]
fn instantiate_and_free_race_with_stepping() {
    // Instantiation (which reads the shared catalogue) and freeing in some threads while
    // others step: nothing in one instance's life may disturb another's.
    let spec = LOOPS[4];
    let serial = spec.history(300);
    let handles: Vec<_> = (0..8)
        .map(|thread| {
            std::thread::spawn(move || {
                if thread % 2 == 0 {
                    spec.history(300)
                } else {
                    for _ in 0..40 {
                        for model in ["ur10_plant", "ur10_marfbl", "rr_trajectory", "scara_asmc"] {
                            drop(common::Instance::new(model));
                        }
                    }
                    Vec::new()
                }
            })
        })
        .collect();
    for (thread, handle) in handles.into_iter().enumerate() {
        let history = handle.join().unwrap();
        if thread % 2 == 0 {
            assert!(history == serial, "thread {thread} differs from the serial run");
        }
    }
}

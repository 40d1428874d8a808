//! fmi2DoStep, fmi2GetReal and fmi2SetReal do not allocate: the exported functions are
//! called through the rlib under a counting global allocator. One test per file, so no
//! other test thread allocates while counting.

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

use std::ffi::CString;
use std::ptr;

use robofmu::fmi2::types::{Fmi2CallbackFunctions, Fmi2Status};
use robofmu::fmi2::*;
use robofmu::fmu::{FmuKind, Robot, runtime_description};

#[test]
fn stepping_getting_and_setting_do_not_allocate() {
    let definition = FmuKind::Trajectory(Robot::builtin("ur10").unwrap())
        .definition()
        .unwrap();
    let description = runtime_description(definition.as_ref()).unwrap();
    let guid = CString::new(description.guid.clone()).unwrap();
    let outputs: Vec<u32> = description
        .model_variables
        .variables
        .iter()
        .filter(|v| v.causality == modeldesc::Causality::Output)
        .map(|v| v.value_reference)
        .collect();
    let omega = description.value_reference("omega[1]").unwrap();
    let callbacks = Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: ptr::null_mut(),
    };
    let mut values = vec![0.0; outputs.len()];
    unsafe {
        let c = fmi2Instantiate(c"x".as_ptr(), 1, guid.as_ptr(), ptr::null(), &callbacks, 0, 0);
        assert!(!c.is_null());

        let before = counting_alloc::allocations();
        for _ in 0..100 {
            assert_eq!(fmi2SetReal(c, &omega, 1, &1.5), Fmi2Status::Ok);
        }
        assert_eq!(counting_alloc::allocations(), before, "fmi2SetReal allocated");

        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Fmi2Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Fmi2Status::Ok);

        let before = counting_alloc::allocations();
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            assert_eq!(fmi2DoStep(c, t, 1e-3, 0), Fmi2Status::Ok);
            let status = fmi2GetReal(c, outputs.as_ptr(), outputs.len(), values.as_mut_ptr());
            assert_eq!(status, Fmi2Status::Ok);
        }
        assert_eq!(
            counting_alloc::allocations(),
            before,
            "fmi2DoStep or fmi2GetReal allocated"
        );
        assert!(values.iter().all(|v| v.is_finite()));
        fmi2FreeInstance(c);
    }
}

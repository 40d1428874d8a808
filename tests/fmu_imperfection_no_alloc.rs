//! With a torque limit, measurement noise and a delay switched on, a plant–controller
//! loop of fmi2SetReal, fmi2GetReal and fmi2DoStep still does not allocate (the delay line
//! is allocated in fmi2ExitInitializationMode). The exported functions are called through
//! the rlib under a counting global allocator; one test per file, so no other test thread
//! allocates while counting.

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

use std::ffi::CString;
use std::ptr;

use robofmu::fmi2::types::{Fmi2CallbackFunctions, Fmi2Component, Fmi2Status};
use robofmu::fmi2::*;
use robofmu::fmu::{FmuKind, Robot, runtime_description};

const N: usize = 6;

struct Fmu {
    c: Fmi2Component,
    description: modeldesc::FmiModelDescription,
}

impl Fmu {
    fn new(kind: FmuKind) -> Fmu {
        let definition = kind.definition().unwrap();
        let description = runtime_description(definition.as_ref()).unwrap();
        let guid = CString::new(description.guid.clone()).unwrap();
        let callbacks = Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: ptr::null_mut(),
        };
        // SAFETY (test code): valid strings and callbacks (copied by the FMU).
        let c = unsafe { fmi2Instantiate(c"x".as_ptr(), 1, guid.as_ptr(), ptr::null(), &callbacks, 0, 0) };
        assert!(!c.is_null());
        Fmu { c, description }
    }

    fn vrs(&self, name: &str) -> Vec<u32> {
        (1..=N)
            .map(|i| self.description.value_reference(&format!("{name}[{i}]")).unwrap())
            .collect()
    }

    fn set_all(&self, name: &str, value: f64) {
        for vr in self.vrs(name) {
            // SAFETY (test code): a live instance, one value reference and value.
            assert_eq!(unsafe { fmi2SetReal(self.c, &vr, 1, &value) }, Fmi2Status::Ok, "{name}");
        }
    }

    fn set_integer(&self, name: &str, value: i32) {
        let vr = self.description.value_reference(name).unwrap();
        // SAFETY (test code): as above.
        assert_eq!(
            unsafe { fmi2SetInteger(self.c, &vr, 1, &value) },
            Fmi2Status::Ok,
            "{name}"
        );
    }

    fn initialize(&self) {
        // SAFETY (test code): a live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), Fmi2Status::Ok);
            assert_eq!(fmi2EnterInitializationMode(self.c), Fmi2Status::Ok);
            assert_eq!(fmi2ExitInitializationMode(self.c), Fmi2Status::Ok);
        }
    }
}

#[test]
fn a_loop_with_limit_noise_and_delay_does_not_allocate() {
    let plant = Fmu::new(FmuKind::Plant(Robot::builtin("ur10").unwrap()));
    let controller = Fmu::new(FmuKind::Controller(
        Robot::builtin("ur10").unwrap(),
        robofmu::control::Law::Rfbl,
    ));
    plant.set_all("torque_limit", 20.0);
    plant.set_all("noise_q_std", 1e-3);
    plant.set_all("noise_qd_std", 1e-2);
    plant.set_integer("noise_seed", 4);
    controller.set_integer("delay_steps", 7);
    plant.initialize();
    controller.initialize();
    let outputs: Vec<u32> = plant.vrs("q").into_iter().chain(plant.vrs("qd")).collect();
    let inputs: Vec<u32> = controller.vrs("q").into_iter().chain(controller.vrs("qd")).collect();
    let (controller_tau, plant_tau) = (controller.vrs("tau"), plant.vrs("tau"));
    let mut measured = vec![0.0; 2 * N];
    let mut tau = vec![0.0; N];
    let before = counting_alloc::allocations();
    // SAFETY (test code): live instances, buffers of the lengths passed.
    unsafe {
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            assert_eq!(
                fmi2GetReal(plant.c, outputs.as_ptr(), 2 * N, measured.as_mut_ptr()),
                Fmi2Status::Ok
            );
            assert_eq!(
                fmi2SetReal(controller.c, inputs.as_ptr(), 2 * N, measured.as_ptr()),
                Fmi2Status::Ok
            );
            assert_eq!(
                fmi2GetReal(controller.c, controller_tau.as_ptr(), N, tau.as_mut_ptr()),
                Fmi2Status::Ok
            );
            assert_eq!(
                fmi2SetReal(plant.c, plant_tau.as_ptr(), N, tau.as_ptr()),
                Fmi2Status::Ok
            );
            assert_eq!(fmi2DoStep(plant.c, t, 1e-3, 0), Fmi2Status::Ok);
            assert_eq!(fmi2DoStep(controller.c, t, 1e-3, 0), Fmi2Status::Ok);
        }
    }
    assert_eq!(counting_alloc::allocations(), before, "the loop allocated");
    assert!(measured.iter().chain(&tau).all(|v| v.is_finite()));
    // The commanded effort exceeds the limit: the clamping ran.
    assert!(tau.iter().any(|v| v.abs() > 20.0), "{tau:?}");
    // SAFETY (test code): live instances, freed once.
    unsafe {
        fmi2FreeInstance(plant.c);
        fmi2FreeInstance(controller.c);
    }
}

//! The exported C API of the FMI 2.0 shell, driven like a master would.
mod common;

use common::*;
use fmi2_shell::ffi::*;

fmi2_shell::export_fmi2!(TestUnit);

#[test]
fn all_34_functions_are_exported() {
    let f: [usize; 34] = [
        fmi2GetTypesPlatform as *const () as usize,
        fmi2GetVersion as *const () as usize,
        fmi2SetDebugLogging as *const () as usize,
        fmi2Instantiate as *const () as usize,
        fmi2FreeInstance as *const () as usize,
        fmi2SetupExperiment as *const () as usize,
        fmi2EnterInitializationMode as *const () as usize,
        fmi2ExitInitializationMode as *const () as usize,
        fmi2Terminate as *const () as usize,
        fmi2Reset as *const () as usize,
        fmi2GetReal as *const () as usize,
        fmi2GetInteger as *const () as usize,
        fmi2GetBoolean as *const () as usize,
        fmi2GetString as *const () as usize,
        fmi2SetReal as *const () as usize,
        fmi2SetInteger as *const () as usize,
        fmi2SetBoolean as *const () as usize,
        fmi2SetString as *const () as usize,
        fmi2GetFMUstate as *const () as usize,
        fmi2SetFMUstate as *const () as usize,
        fmi2FreeFMUstate as *const () as usize,
        fmi2SerializedFMUstateSize as *const () as usize,
        fmi2SerializeFMUstate as *const () as usize,
        fmi2DeSerializeFMUstate as *const () as usize,
        fmi2GetDirectionalDerivative as *const () as usize,
        fmi2SetRealInputDerivatives as *const () as usize,
        fmi2GetRealOutputDerivatives as *const () as usize,
        fmi2DoStep as *const () as usize,
        fmi2CancelStep as *const () as usize,
        fmi2GetStatus as *const () as usize,
        fmi2GetRealStatus as *const () as usize,
        fmi2GetIntegerStatus as *const () as usize,
        fmi2GetBooleanStatus as *const () as usize,
        fmi2GetStringStatus as *const () as usize,
    ];
    let distinct: std::collections::HashSet<usize> = f.iter().copied().collect();
    assert_eq!(distinct.len(), FMI2_CS_FUNCTIONS.len());
    // The signatures are the standard's: they coerce to the function-pointer types.
    let _: fmi2DoStepTYPE = fmi2DoStep;
    let _: fmi2InstantiateTYPE = fmi2Instantiate;
    let _: fmi2GetRealTYPE = fmi2GetReal;
    let _: fmi2SerializeFMUstateTYPE = fmi2SerializeFMUstate;
    let v = unsafe { std::ffi::CStr::from_ptr(fmi2GetVersion()) };
    assert_eq!(v.to_str().unwrap(), "2.0");
}

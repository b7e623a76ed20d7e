//! Opening any FMI 2.0 co-simulation FMU: unzip safely, read `modelDescription.xml`, load
//! `binaries/linux64/<modelIdentifier>.so` with libloading and resolve every fmi2 symbol.

use super::archive;
use fmi2_shell::ffi::*;
use modeldescription::ModelDescription;
use std::ffi::{c_char, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

#[derive(Debug, thiserror::Error)]
pub enum FmuError {
    #[error(transparent)]
    Archive(#[from] archive::ArchiveError),
    #[error("{file}: modelDescription.xml: {why}")]
    Description { file: String, why: String },
    #[error("{file}: cannot load {lib}: {why}")]
    Library {
        file: String,
        lib: String,
        why: String,
    },
    #[error("{file}: {lib} lacks the FMI 2.0 function `{symbol}`")]
    MissingSymbol {
        file: String,
        lib: String,
        symbol: String,
    },
    #[error("{unit}: {call} returned {status}{}", if .messages.is_empty() { String::new() } else { format!(": {}", .messages) })]
    Call {
        unit: String,
        call: String,
        status: String,
        messages: String,
    },
    #[error("{unit}: no variable named `{name}`")]
    NoVariable { unit: String, name: String },
}

/// The 34 functions of FMI 2.0 co-simulation, resolved from the library.
#[allow(non_snake_case)]
pub struct Api {
    pub fmi2GetTypesPlatform: fmi2GetTypesPlatformTYPE,
    pub fmi2GetVersion: fmi2GetVersionTYPE,
    pub fmi2SetDebugLogging: fmi2SetDebugLoggingTYPE,
    pub fmi2Instantiate: fmi2InstantiateTYPE,
    pub fmi2FreeInstance: fmi2FreeInstanceTYPE,
    pub fmi2SetupExperiment: fmi2SetupExperimentTYPE,
    pub fmi2EnterInitializationMode: fmi2EnterInitializationModeTYPE,
    pub fmi2ExitInitializationMode: fmi2ExitInitializationModeTYPE,
    pub fmi2Terminate: fmi2TerminateTYPE,
    pub fmi2Reset: fmi2ResetTYPE,
    pub fmi2GetReal: fmi2GetRealTYPE,
    pub fmi2GetInteger: fmi2GetIntegerTYPE,
    pub fmi2GetBoolean: fmi2GetBooleanTYPE,
    pub fmi2GetString: fmi2GetStringTYPE,
    pub fmi2SetReal: fmi2SetRealTYPE,
    pub fmi2SetInteger: fmi2SetIntegerTYPE,
    pub fmi2SetBoolean: fmi2SetBooleanTYPE,
    pub fmi2SetString: fmi2SetStringTYPE,
    pub fmi2GetFMUstate: fmi2GetFMUstateTYPE,
    pub fmi2SetFMUstate: fmi2SetFMUstateTYPE,
    pub fmi2FreeFMUstate: fmi2FreeFMUstateTYPE,
    pub fmi2SerializedFMUstateSize: fmi2SerializedFMUstateSizeTYPE,
    pub fmi2SerializeFMUstate: fmi2SerializeFMUstateTYPE,
    pub fmi2DeSerializeFMUstate: fmi2DeSerializeFMUstateTYPE,
    pub fmi2GetDirectionalDerivative: fmi2GetDirectionalDerivativeTYPE,
    pub fmi2SetRealInputDerivatives: fmi2SetRealInputDerivativesTYPE,
    pub fmi2GetRealOutputDerivatives: fmi2GetRealOutputDerivativesTYPE,
    pub fmi2DoStep: fmi2DoStepTYPE,
    pub fmi2CancelStep: fmi2CancelStepTYPE,
    pub fmi2GetStatus: fmi2GetStatusTYPE,
    pub fmi2GetRealStatus: fmi2GetRealStatusTYPE,
    pub fmi2GetIntegerStatus: fmi2GetIntegerStatusTYPE,
    pub fmi2GetBooleanStatus: fmi2GetBooleanStatusTYPE,
    pub fmi2GetStringStatus: fmi2GetStringStatusTYPE,
}

/// An opened FMU: its unpacked folder, model description and loaded library.
pub struct Fmu {
    /// The `.fmu` file (for messages).
    pub file: PathBuf,
    /// Where it was unpacked (removed on drop when we made it).
    pub dir: PathBuf,
    pub description: ModelDescription,
    pub api: Api,
    /// Keeps the library loaded while `api` is used.
    _lib: libloading::Library,
    _tmp: Option<TempDir>,
}

/// A folder removed on drop.
struct TempDir(PathBuf);
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

impl Fmu {
    /// Open `file`, unpacking into a fresh temporary folder.
    pub fn open(file: &Path) -> Result<Fmu, FmuError> {
        static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "hotbed-fmu-{}-{n}-{}",
            std::process::id(),
            file.file_stem().and_then(|s| s.to_str()).unwrap_or("fmu")
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let tmp = TempDir(dir.clone());
        archive::extract(file, &dir)?;
        let mut fmu = Fmu::open_dir(file, &dir)?;
        fmu._tmp = Some(tmp);
        Ok(fmu)
    }

    /// Load an FMU that is already unpacked in `dir`.
    pub fn open_dir(file: &Path, dir: &Path) -> Result<Fmu, FmuError> {
        let f = file.display().to_string();
        let md_path = dir.join("modelDescription.xml");
        let text = std::fs::read_to_string(&md_path).map_err(|e| FmuError::Description {
            file: f.clone(),
            why: format!("cannot read: {e}"),
        })?;
        let description = ModelDescription::from_xml(&text).map_err(|e| FmuError::Description {
            file: f.clone(),
            why: e.to_string(),
        })?;
        let cs = description
            .co_simulation
            .as_ref()
            .ok_or_else(|| FmuError::Description {
                file: f.clone(),
                why: "no <CoSimulation> element: not a co-simulation FMU".into(),
            })?;
        let lib_rel = format!("binaries/linux64/{}.so", cs.model_identifier);
        let lib_path = dir.join(&lib_rel);
        // SAFETY: loading a library runs its initialisers; an FMU is trusted code by design.
        let lib =
            unsafe { libloading::Library::new(&lib_path) }.map_err(|e| FmuError::Library {
                file: f.clone(),
                lib: lib_rel.clone(),
                why: e.to_string(),
            })?;
        // Resolve `name` with the FMI 2.0 signature `ty`, or name the missing symbol.
        macro_rules! sym {
            ($name:ident : $ty:ident) => {{
                // SAFETY: the symbol's type is the FMI 2.0 signature of that name.
                let s: Result<libloading::Symbol<$ty>, _> =
                    unsafe { lib.get(concat!(stringify!($name), "\0").as_bytes()) };
                match s {
                    Ok(s) => *s,
                    Err(_) => {
                        return Err(FmuError::MissingSymbol {
                            file: f.clone(),
                            lib: lib_rel.clone(),
                            symbol: stringify!($name).into(),
                        })
                    }
                }
            }};
        }
        let api = Api {
            fmi2GetTypesPlatform: sym!(fmi2GetTypesPlatform: fmi2GetTypesPlatformTYPE),
            fmi2GetVersion: sym!(fmi2GetVersion: fmi2GetVersionTYPE),
            fmi2SetDebugLogging: sym!(fmi2SetDebugLogging: fmi2SetDebugLoggingTYPE),
            fmi2Instantiate: sym!(fmi2Instantiate: fmi2InstantiateTYPE),
            fmi2FreeInstance: sym!(fmi2FreeInstance: fmi2FreeInstanceTYPE),
            fmi2SetupExperiment: sym!(fmi2SetupExperiment: fmi2SetupExperimentTYPE),
            fmi2EnterInitializationMode: sym!(
                fmi2EnterInitializationMode: fmi2EnterInitializationModeTYPE
            ),
            fmi2ExitInitializationMode: sym!(
                fmi2ExitInitializationMode: fmi2ExitInitializationModeTYPE
            ),
            fmi2Terminate: sym!(fmi2Terminate: fmi2TerminateTYPE),
            fmi2Reset: sym!(fmi2Reset: fmi2ResetTYPE),
            fmi2GetReal: sym!(fmi2GetReal: fmi2GetRealTYPE),
            fmi2GetInteger: sym!(fmi2GetInteger: fmi2GetIntegerTYPE),
            fmi2GetBoolean: sym!(fmi2GetBoolean: fmi2GetBooleanTYPE),
            fmi2GetString: sym!(fmi2GetString: fmi2GetStringTYPE),
            fmi2SetReal: sym!(fmi2SetReal: fmi2SetRealTYPE),
            fmi2SetInteger: sym!(fmi2SetInteger: fmi2SetIntegerTYPE),
            fmi2SetBoolean: sym!(fmi2SetBoolean: fmi2SetBooleanTYPE),
            fmi2SetString: sym!(fmi2SetString: fmi2SetStringTYPE),
            fmi2GetFMUstate: sym!(fmi2GetFMUstate: fmi2GetFMUstateTYPE),
            fmi2SetFMUstate: sym!(fmi2SetFMUstate: fmi2SetFMUstateTYPE),
            fmi2FreeFMUstate: sym!(fmi2FreeFMUstate: fmi2FreeFMUstateTYPE),
            fmi2SerializedFMUstateSize: sym!(
                fmi2SerializedFMUstateSize: fmi2SerializedFMUstateSizeTYPE
            ),
            fmi2SerializeFMUstate: sym!(fmi2SerializeFMUstate: fmi2SerializeFMUstateTYPE),
            fmi2DeSerializeFMUstate: sym!(fmi2DeSerializeFMUstate: fmi2DeSerializeFMUstateTYPE),
            fmi2GetDirectionalDerivative: sym!(
                fmi2GetDirectionalDerivative: fmi2GetDirectionalDerivativeTYPE
            ),
            fmi2SetRealInputDerivatives: sym!(
                fmi2SetRealInputDerivatives: fmi2SetRealInputDerivativesTYPE
            ),
            fmi2GetRealOutputDerivatives: sym!(
                fmi2GetRealOutputDerivatives: fmi2GetRealOutputDerivativesTYPE
            ),
            fmi2DoStep: sym!(fmi2DoStep: fmi2DoStepTYPE),
            fmi2CancelStep: sym!(fmi2CancelStep: fmi2CancelStepTYPE),
            fmi2GetStatus: sym!(fmi2GetStatus: fmi2GetStatusTYPE),
            fmi2GetRealStatus: sym!(fmi2GetRealStatus: fmi2GetRealStatusTYPE),
            fmi2GetIntegerStatus: sym!(fmi2GetIntegerStatus: fmi2GetIntegerStatusTYPE),
            fmi2GetBooleanStatus: sym!(fmi2GetBooleanStatus: fmi2GetBooleanStatusTYPE),
            fmi2GetStringStatus: sym!(fmi2GetStringStatus: fmi2GetStringStatusTYPE),
        };
        Ok(Fmu {
            file: file.to_path_buf(),
            dir: dir.to_path_buf(),
            description,
            api,
            _lib: lib,
            _tmp: None,
        })
    }

    /// `file://` URI of the unpacked resources folder.
    pub fn resource_uri(&self) -> String {
        format!("file://{}", self.dir.join("resources").display())
    }
}

/// Messages the FMU logged, kept per instance so an error names them.
#[derive(Default)]
pub struct LogBook {
    pub instance: String,
    pub lines: Mutex<Vec<(i32, String)>>,
}

impl LogBook {
    /// The error-level messages logged since the last call, joined.
    pub fn take_errors(&self) -> String {
        let mut lines = self.lines.lock().unwrap_or_else(|e| e.into_inner());
        let errs: Vec<String> = lines
            .iter()
            .filter(|(s, _)| *s >= fmi2Warning.0)
            .map(|(_, m)| m.clone())
            .collect();
        lines.clear();
        errs.join("; ")
    }
}

extern "C" {
    /// The C-variadic logger of src/master/logger.c.
    fn hotbed_fmi2_logger(
        env: *mut std::ffi::c_void,
        instance: *const c_char,
        status: fmi2Status,
        category: *const c_char,
        message: *const c_char,
        ...
    );
}

/// The component environment handed to the C logger: the Rust sink and the instance's log book.
#[repr(C)]
pub struct LogEnv {
    sink: unsafe extern "C" fn(*const LogBook, *const c_char, i32, *const c_char, *const c_char),
    book: *const LogBook,
}

impl LogEnv {
    /// An environment forwarding to `book` (which must outlive it).
    pub fn new(book: &LogBook) -> LogEnv {
        LogEnv {
            sink: master_log,
            book,
        }
    }
}

/// Called by the C logger with the formatted message: forward to `log` and keep it.
unsafe extern "C" fn master_log(
    book: *const LogBook,
    instance: *const c_char,
    status: i32,
    category: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: the FMU passes NUL-terminated strings (the C shim guarantees `message`).
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let (instance, category, message) = (text(instance), text(category), text(message));
    let _ = std::panic::catch_unwind(|| {
        match status {
            0 => log::debug!("[{instance}] {category}: {message}"),
            1 => log::warn!("[{instance}] {category}: {message}"),
            _ => log::error!("[{instance}] {category}: {message}"),
        }
        if !book.is_null() {
            // SAFETY: book is the LogBook of a live instance (LogEnv::new's contract).
            let book = unsafe { &*book };
            book.lines
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .push((status, message));
        }
    });
}

/// The master's callbacks: the logger forwards to Rust logging and keeps messages in `book`
/// (which must outlive every instance made with them).
pub fn callbacks(env: &LogEnv) -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: Some(hotbed_fmi2_logger),
        allocateMemory: Some(calloc_cb),
        freeMemory: Some(free_cb),
        stepFinished: None,
        componentEnvironment: env as *const LogEnv as *mut std::ffi::c_void,
    }
}

/// One instance of an FMU.
pub struct FmuInstance {
    pub fmu: Arc<Fmu>,
    pub name: String,
    comp: fmi2Component,
    book: Box<LogBook>,
    _env: Box<LogEnv>,
    /// Keeps the callback struct alive (some FMUs keep the pointer).
    _callbacks: Box<fmi2CallbackFunctions>,
    _strings: Vec<CString>,
}

// SAFETY: an instance is used by one thread at a time (the master moves it between threads, never
// shares it); FMI 2.0 allows calls on one instance from any single thread at a time.
unsafe impl Send for FmuInstance {}

impl FmuInstance {
    /// fmi2Instantiate (co-simulation, not visible, logging on).
    pub fn instantiate(fmu: Arc<Fmu>, name: &str) -> Result<FmuInstance, FmuError> {
        let book = Box::new(LogBook {
            instance: name.to_string(),
            lines: Mutex::new(Vec::new()),
        });
        let env = Box::new(LogEnv::new(&book));
        let callbacks = Box::new(callbacks(&env));
        let cname = CString::new(name).unwrap_or_default();
        let guid = CString::new(fmu.description.guid.clone()).unwrap_or_default();
        let uri = CString::new(fmu.resource_uri()).unwrap_or_default();
        // SAFETY: all pointers are valid NUL-terminated strings / a live callback struct.
        let comp = unsafe {
            (fmu.api.fmi2Instantiate)(
                cname.as_ptr(),
                fmi2CoSimulation,
                guid.as_ptr(),
                uri.as_ptr(),
                &*callbacks,
                fmi2False,
                fmi2True,
            )
        };
        if comp.is_null() {
            return Err(FmuError::Call {
                unit: name.into(),
                call: "fmi2Instantiate".into(),
                status: "NULL".into(),
                messages: book.take_errors(),
            });
        }
        Ok(FmuInstance {
            fmu,
            name: name.to_string(),
            comp,
            book,
            _env: env,
            _callbacks: callbacks,
            _strings: vec![cname, guid, uri],
        })
    }

    /// The raw component pointer (for calls not wrapped here).
    pub fn component(&self) -> fmi2Component {
        self.comp
    }

    /// Turn a status into a Result naming the call and the logged messages.
    pub fn check(&self, call: &str, s: fmi2Status) -> Result<(), FmuError> {
        if s == fmi2OK || s == fmi2Warning {
            Ok(())
        } else {
            Err(FmuError::Call {
                unit: self.name.clone(),
                call: call.into(),
                status: s.name(),
                messages: self.book.take_errors(),
            })
        }
    }

    /// Messages the instance logged so far (and clears them).
    pub fn take_messages(&self) -> String {
        self.book.take_errors()
    }
}

impl Drop for FmuInstance {
    fn drop(&mut self) {
        // SAFETY: comp came from fmi2Instantiate of this library and is freed once.
        unsafe { (self.fmu.api.fmi2FreeInstance)(self.comp) };
    }
}

unsafe extern "C" fn calloc_cb(n: usize, size: usize) -> *mut std::ffi::c_void {
    extern "C" {
        fn calloc(n: usize, size: usize) -> *mut std::ffi::c_void;
    }
    calloc(n, size)
}
unsafe extern "C" fn free_cb(p: *mut std::ffi::c_void) {
    extern "C" {
        fn free(p: *mut std::ffi::c_void);
    }
    free(p)
}

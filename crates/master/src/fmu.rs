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
    /// FMI 2.0 §4.2.3: fmi2DoStep returned fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated)
    /// is true: the unit asks to end the simulation; `time` is its fmi2LastSuccessfulTime.
    #[error("{unit}: asks to terminate the simulation (fmi2Discard, fmi2Terminated) at t = {time} s{}", if .messages.is_empty() { String::new() } else { format!(": {}", .messages) })]
    Terminated {
        unit: String,
        time: f64,
        messages: String,
    },
    /// A call refused by the master before reaching the FMU (buffer lengths, NUL in a string,
    /// a capability the FMU does not declare).
    #[error("{unit}: {call}: {why}")]
    Refused {
        unit: String,
        call: String,
        why: String,
    },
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
    _tmp: Option<crate::tempdir::TempDir>,
}

impl Fmu {
    /// Open `file`, unpacking into a fresh temporary folder with an unpredictable name
    /// (removed when the `Fmu` is dropped, on every error path, and on SIGINT/SIGTERM).
    pub fn open(file: &Path) -> Result<Fmu, FmuError> {
        let tmp =
            crate::tempdir::TempDir::new(&crate::tempdir::temp_prefix("fmu")).map_err(|e| {
                FmuError::Description {
                    file: file.display().to_string(),
                    why: format!("cannot make a temporary folder to unpack it: {e}"),
                }
            })?;
        let dir = tmp.path().to_path_buf();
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
        let id = &cs.model_identifier;
        if !is_c_identifier(id) {
            return Err(FmuError::Description {
                file: f.clone(),
                why: format!(
                    "<CoSimulation modelIdentifier=\"{}\">: not a C identifier \
                     ([A-Za-z_][A-Za-z0-9_]*), refused",
                    id.escape_default()
                ),
            });
        }
        let lib_rel = format!("binaries/linux64/{id}.so");
        let lib_path = library_inside(dir, &lib_rel).map_err(|why| FmuError::Library {
            file: f.clone(),
            lib: lib_rel.clone(),
            why: format!("<CoSimulation modelIdentifier=\"{id}\">: {why}"),
        })?;
        // SAFETY: loading a library runs its initialisers. The path was checked above to be a
        // file inside the extraction folder named by a C-identifier modelIdentifier; beyond
        // that, an FMU's binary is trusted code by the design of FMI.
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
        // Not FMI, optional: an FMU built on hotbed's shell polls this process's stop flag in
        // long steps (SIGINT / SIGTERM end them, see `fmi2_shell::stop`); others lack it.
        // SAFETY: the symbol of that name has the signature `ShareStopFlagTYPE`; the flag is a
        // static of this process, alive as long as the library.
        unsafe {
            let share: Result<libloading::Symbol<fmi2_shell::stop::ShareStopFlagTYPE>, _> =
                lib.get(b"hotbedShareStopFlag\0");
            if let Ok(share) = share {
                share(fmi2_shell::stop::flag());
            }
        }
        Ok(Fmu {
            file: file.to_path_buf(),
            dir: dir.to_path_buf(),
            description,
            api,
            _lib: lib,
            _tmp: None,
        })
    }

    /// `file:` URI of the unpacked resources folder (FMI 2.0 §2.1.7: fmuResourceLocation is
    /// an RFC 3986 URI), every byte outside the unreserved set and `/` percent-encoded, so
    /// a path with a space, `%` or non-ASCII characters reaches the FMU intact.
    pub fn resource_uri(&self) -> String {
        let abs = std::path::absolute(self.dir.join("resources"))
            .unwrap_or_else(|_| self.dir.join("resources"));
        file_uri(&abs)
    }
}

/// `file://` + the percent-encoded absolute `path` (`file:///a%20b/c`).
pub fn file_uri(path: &Path) -> String {
    #[cfg(unix)]
    let bytes = {
        use std::os::unix::ffi::OsStrExt;
        path.as_os_str().as_bytes().to_vec()
    };
    #[cfg(not(unix))]
    let bytes = path.to_string_lossy().replace('\\', "/").into_bytes();
    let mut s = String::from("file://");
    if bytes.first() != Some(&b'/') {
        s.push('/');
    }
    for b in bytes {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~' | b'/') {
            s.push(b as char);
        } else {
            s.push_str(&format!("%{b:02X}"));
        }
    }
    s
}

/// Whether `s` is a C identifier, `[A-Za-z_][A-Za-z0-9_]*` (FMI 2.0 §2.2.1: modelIdentifier is
/// the prefix of the C function names and the file name of the binary).
pub fn is_c_identifier(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(a) if a.is_ascii_alphabetic() || a == '_')
        && c.all(|a| a.is_ascii_alphanumeric() || a == '_')
}

/// `dir/rel` canonicalised, if it is a regular file that stays under `dir` once every link is
/// resolved (a link planted in the archive or the folder cannot lead outside).
fn library_inside(dir: &Path, rel: &str) -> Result<PathBuf, String> {
    let root = dir
        .canonicalize()
        .map_err(|e| format!("extraction folder {}: {e}", dir.display()))?;
    let p = dir
        .join(rel)
        .canonicalize()
        .map_err(|e| format!("not found in the archive: {e}"))?;
    if !p.starts_with(&root) {
        return Err(format!(
            "resolves to {}, outside the extraction folder {}: refused",
            p.display(),
            root.display()
        ));
    }
    if !p.is_file() {
        return Err("not a regular file".into());
    }
    Ok(p)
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

/// Where an instance stands in the FMI 2.0 co-simulation state machine (§4.2.4), as far as the
/// master needs it: to call fmi2Terminate before fmi2FreeInstance when, and only when, the
/// standard allows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Instantiated, or in initialization mode.
    Setup,
    /// stepComplete (after fmi2ExitInitializationMode or a successful fmi2DoStep).
    Stepping,
    /// stepFailed (fmi2DoStep returned fmi2Discard): fmi2Terminate is allowed.
    StepFailed,
    /// fmi2Terminate was called.
    Terminated,
    /// An fmi2Error / fmi2Fatal was returned: only fmi2FreeInstance (and fmi2Reset) are left.
    Failed,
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
    phase: Phase,
    /// The noSetFMUStatePriorToCurrentPoint passed to fmi2DoStep: true unless a scheme that
    /// may roll back (fmi2SetFMUstate to an earlier point) drives this instance.
    no_set_prior: bool,
}

// SAFETY: an instance is used by one thread at a time (the master moves it between threads, never
// shares it); FMI 2.0 allows calls on one instance from any single thread at a time.
unsafe impl Send for FmuInstance {}

/// `s` as a C string, or an error naming the call and what the string is.
pub fn c_string(unit: &str, call: &str, what: &str, s: &str) -> Result<CString, FmuError> {
    CString::new(s).map_err(|e| FmuError::Refused {
        unit: unit.into(),
        call: call.into(),
        why: format!(
            "{what} {:?} contains a NUL byte at {}: FMI strings are NUL-terminated, refused",
            s,
            e.nul_position()
        ),
    })
}

impl FmuInstance {
    /// fmi2Instantiate (co-simulation, not visible, logging on).
    pub fn instantiate(fmu: Arc<Fmu>, name: &str) -> Result<FmuInstance, FmuError> {
        let book = Box::new(LogBook {
            instance: name.to_string(),
            lines: Mutex::new(Vec::new()),
        });
        let env = Box::new(LogEnv::new(&book));
        let callbacks = Box::new(callbacks(&env));
        let call = "fmi2Instantiate";
        let cname = c_string(name, call, "instanceName", name)?;
        let guid = c_string(name, call, "guid", &fmu.description.guid)?;
        let uri = c_string(name, call, "fmuResourceLocation", &fmu.resource_uri())?;
        // SAFETY: fmi2Instantiate has the FMI 2.0 signature (resolved by name from the FMU's
        // library, which `fmu` keeps loaded); the three strings are NUL-terminated CStrings and
        // the callback struct is boxed, all owned by the returned instance, so they outlive
        // every call the FMU may make with them.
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
                call: call.into(),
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
            phase: Phase::Setup,
            no_set_prior: true,
        })
    }

    /// The raw component pointer (for calls not wrapped here).
    pub fn component(&self) -> fmi2Component {
        self.comp
    }

    /// Where the instance stands.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Record a phase change (by the wrappers of the calls that change it).
    pub fn set_phase(&mut self, p: Phase) {
        self.phase = p;
    }

    /// The noSetFMUStatePriorToCurrentPoint to pass to fmi2DoStep.
    pub fn no_set_prior(&self) -> bool {
        self.no_set_prior
    }

    /// Say whether a scheme may set an earlier FMU state after the coming steps.
    pub fn set_may_roll_back(&mut self, may: bool) {
        self.no_set_prior = !may;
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

    /// As [`Self::check`], and an error status (fmi2Error, fmi2Fatal) marks the instance failed.
    pub fn check_mut(&mut self, call: &str, s: fmi2Status) -> Result<(), FmuError> {
        if s == fmi2Error || s == fmi2Fatal {
            self.phase = Phase::Failed;
        }
        self.check(call, s)
    }

    /// Messages the instance logged so far (and clears them).
    pub fn take_messages(&self) -> String {
        self.book.take_errors()
    }
}

impl Drop for FmuInstance {
    fn drop(&mut self) {
        // FMI 2.0 §4.2.4: fmi2Terminate ends the simulation before fmi2FreeInstance; it is
        // allowed in stepComplete and stepFailed, not after an error.
        if matches!(self.phase, Phase::Stepping | Phase::StepFailed) {
            // SAFETY: comp is a live instance of this library (freed only below); fmi2Terminate
            // has the FMI 2.0 signature.
            let s = unsafe { (self.fmu.api.fmi2Terminate)(self.comp) };
            if s != fmi2OK && s != fmi2Warning {
                log::warn!(
                    "{}: fmi2Terminate before fmi2FreeInstance returned {}",
                    self.name,
                    s.name()
                );
            }
        }
        // SAFETY: comp came from fmi2Instantiate of this library and is freed once, here.
        unsafe { (self.fmu.api.fmi2FreeInstance)(self.comp) };
    }
}

/// allocateMemory: C's calloc, as FMI 2.0 §2.1.5 specifies.
unsafe extern "C" fn calloc_cb(n: usize, size: usize) -> *mut std::ffi::c_void {
    extern "C" {
        fn calloc(n: usize, size: usize) -> *mut std::ffi::c_void;
    }
    // SAFETY: calloc accepts any sizes (and returns NULL if it cannot allocate).
    unsafe { calloc(n, size) }
}
/// freeMemory: C's free.
unsafe extern "C" fn free_cb(p: *mut std::ffi::c_void) {
    extern "C" {
        fn free(p: *mut std::ffi::c_void);
    }
    // SAFETY: the FMU frees only what allocateMemory (calloc) gave it, or NULL.
    unsafe { free(p) }
}

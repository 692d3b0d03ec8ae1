//! The master side of FMI: load any FMI 2.0 or FMI 3.0 co-simulation FMU with the `fmi`
//! crate, instantiate it, and read and write its variables by name. This is the one place FMUs are
//! imported; `cosim --via-fmu` and the Zenoh nodes both use it.
//!
//! Nothing here knows a particular model. [`Binding`] connects an FMU to the Rust structs of a
//! model crate through that model's own declaration table (`fmu_export::Model::variables`),
//! so a host never repeats the variables' names.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use std::ffi::{CStr, CString};

use fmi::fmi2;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::schema::ScalarVariableElement;
use fmi::fmi3;
use fmi::fmi3::import::Fmi3Import;
use fmi::traits::{FmiImport, FmiStatus};
use fmu_export::{Access, Model};
use serde::Serialize;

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

fn install_logger() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if log::set_logger(&FmuLog).is_ok() {
            log::set_max_level(log::LevelFilter::Warn);
        }
    });
}

fn last_message(instance: &str) -> Option<String> {
    messages().lock().ok().and_then(|mut m| m.remove(instance))
}

/// What a variable holds, in either version: FMI 2.0 Real / FMI 3.0 Float64, FMI 2.0 Integer
/// / FMI 3.0 Int32, Enumeration (FMI 2.0 sets it as an Integer, FMI 3.0 as an Int64), FMI 3.0
/// UInt64 and Boolean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
    Enumeration,
    UInt64,
    Boolean,
}

/// A value to set on an FMU variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
    UInt64(u64),
}

/// The FMI version of an FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    V2,
    V3,
}

impl std::fmt::Display for FmiVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FmiVersion::V2 => "FMI 2.0",
            FmiVersion::V3 => "FMI 3.0",
        })
    }
}

/// The importer of one version: the `fmi` crate unpacks the archive and reads the model
/// description; the library's C binding, loaded through it once, makes and drives every
/// instance. (The crate's FMI 2.0 instance loads the library again for each instance, which
/// cost more than a whole short run; its FMI 3.0 instance has no FMU-state calls and its
/// logger cannot tell instances apart.)
// One per library: the size of a variant costs nothing.
#[allow(clippy::large_enum_variant)]
enum Import {
    /// `_unpacked` owns the unpacked archive the binding's library was loaded from.
    V2 {
        _unpacked: Box<Fmi2Import>,
        binding: fmi2::binding::Fmi2Binding,
        guid: CString,
        resources: CString,
    },
    V3 {
        _unpacked: Box<Fmi3Import>,
        binding: fmi3::binding::Fmi3Binding,
        token: CString,
        resources: CString,
    },
}

/// An unpacked FMU, shareable between threads; instantiate it as often as needed.
pub struct FmuLibrary {
    path: PathBuf,
    import: Import,
    model_identifier: String,
    /// (value reference, kind, causality) by name.
    variables: HashMap<String, (u32, Kind, String)>,
    feedthrough: bool,
}

// SAFETY: the FMI 3.0 binding is a table of function pointers into a loaded library; the
// instances made through it are not shared (each `FmuInstance` is used by one thread at a time).
unsafe impl Send for FmuLibrary {}
unsafe impl Sync for FmuLibrary {}

/// The modelDescription.xml of an FMU archive.
fn model_description_text(path: &Path) -> Result<String, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut entry = zip.by_name("modelDescription.xml").map_err(|e| format!("{}: {e}", path.display()))?;
    let mut text = String::new();
    std::io::Read::read_to_string(&mut entry, &mut text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(text)
}

/// The version from the root element's `fmiVersion`.
fn fmi_version(xml: &str) -> Result<FmiVersion, String> {
    let value = attribute(xml.split("<fmiModelDescription").nth(1).unwrap_or(""), "fmiVersion");
    match value.as_deref() {
        Some(v) if v.starts_with("2.") => Ok(FmiVersion::V2),
        Some(v) if v.starts_with("3.") => Ok(FmiVersion::V3),
        other => Err(format!("fmiVersion {other:?} is neither 2.0 nor 3.x")),
    }
}

/// The value of attribute `name` in the first tag of `tag_text` (quoted either way).
fn attribute(tag_text: &str, name: &str) -> Option<String> {
    let tag = &tag_text[..tag_text.find('>').unwrap_or(tag_text.len())];
    let at =
        tag.match_indices(&format!("{name}=")).find(|(i, _)| *i == 0 || tag[..*i].ends_with(char::is_whitespace))?.0;
    let quoted = &tag[at + name.len() + 1..];
    let quote = quoted.chars().next()?;
    let close = quoted[1..].find(quote)?;
    Some(quoted[1..1 + close].to_string())
}

/// Whether an output of `<ModelStructure>` lists dependencies or has no `dependencies`
/// attribute at all (which means every input): FMI 2.0's `<Outputs><Unknown …/>`, FMI 3.0's
/// `<Output …/>`.
fn outputs_depend_on_inputs(xml: &str) -> bool {
    let (start, end, tag) = match xml.find("<Outputs>") {
        Some(start) => (start, xml[start..].find("</Outputs>").map_or(xml.len(), |e| start + e), "<Unknown"),
        None => match xml.find("<ModelStructure") {
            Some(start) => (start, xml[start..].find("</ModelStructure>").map_or(xml.len(), |e| start + e), "<Output "),
            None => return false,
        },
    };
    xml[start..end].split(tag).skip(1).any(|rest| match attribute(rest, "dependencies") {
        None => true,
        Some(deps) => !deps.trim().is_empty(),
    })
}

/// The `binaries/` folder this host loads libraries from, in each version's naming.
fn host_platform(version: FmiVersion) -> &'static str {
    match version {
        FmiVersion::V2 if cfg!(windows) => "win64",
        FmiVersion::V2 if cfg!(target_os = "macos") => "darwin64",
        FmiVersion::V2 => "linux64",
        FmiVersion::V3 => fmi3::platform_folder(std::env::consts::OS, std::env::consts::ARCH).unwrap_or("x86_64-linux"),
    }
}

/// The FMU at `path` as an archive of what simulating it on this host needs, the compressed
/// bytes copied as they are: the importer unpacks every entry, and the other platforms'
/// binaries are most of an FMU's bytes, unpacked for every sweep and never loaded here.
fn archive_for_this_host(path: &Path, platform: &str) -> Result<Vec<u8>, String> {
    let io = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let file = std::fs::File::open(path).map_err(|e| io(&e))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| io(&e))?;
    let mut out = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(|e| io(&e))?;
        // What a simulation reads: the model description, this platform's binary and the
        // resources. Documentation, sources, other platforms and `extra/` (our reference
        // trajectories, half a megabyte) would only be inflated and written to be ignored.
        let name = entry.name();
        let needed = name == "modelDescription.xml"
            || name.strip_prefix("binaries/").is_some_and(|rest| rest.starts_with(&format!("{platform}/")))
            || name.starts_with("resources/");
        if needed {
            out.raw_copy_file(entry).map_err(|e| io(&e))?;
        }
    }
    Ok(out.finish().map_err(|e| io(&e))?.into_inner())
}

/// FMI 3.0 Enumeration variables, read from the XML: `fmi-schema` 0.8 has no such element and
/// leaves them out of its model variables.
fn fmi3_enumerations(xml: &str) -> Vec<(String, u32, String)> {
    xml.split("<Enumeration ")
        .skip(1)
        .filter_map(|tag| {
            let name = attribute(tag, "name")?;
            let vr = attribute(tag, "valueReference")?.parse().ok()?;
            Some((name, vr, attribute(tag, "causality").unwrap_or_else(|| "local".into())))
        })
        .collect()
}

/// The functions of `$binding` among `$f…` that the binary does not export (a binding holds
/// each as a `Result`).
macro_rules! missing {
    ($binding:expr; $($f:ident),* $(,)?) => {{
        let b = $binding;
        let mut missing = Vec::new();
        $( if b.$f.is_err() { missing.push(stringify!($f)); } )*
        missing
    }};
}

/// The FMI 2.0 functions this host calls that the binary does not export.
fn missing_fmi2(b: &fmi::fmi2::binding::Fmi2Binding) -> Vec<&'static str> {
    missing!(b;
        fmi2Instantiate,
        fmi2FreeInstance,
        fmi2SetupExperiment,
        fmi2EnterInitializationMode,
        fmi2ExitInitializationMode,
        fmi2DoStep,
        fmi2GetReal,
        fmi2SetReal,
        fmi2GetInteger,
        fmi2SetInteger,
        fmi2FreeFMUstate
    )
}

/// The FMI 3.0 functions this host calls that the binary does not export.
fn missing_fmi3(b: &fmi3::binding::Fmi3Binding) -> Vec<&'static str> {
    missing!(b;
        fmi3InstantiateCoSimulation,
        fmi3FreeInstance,
        fmi3EnterInitializationMode,
        fmi3ExitInitializationMode,
        fmi3DoStep,
        fmi3GetFloat64,
        fmi3SetFloat64,
        fmi3GetInt32,
        fmi3SetInt32,
        fmi3SetInt64,
        fmi3SetUInt64,
        fmi3GetBoolean
    )
}

fn refuse_missing(path: &Path, missing: Vec<&str>) -> Result<(), String> {
    match missing.is_empty() {
        true => Ok(()),
        false => Err(format!("{}: its binary does not export {}", path.display(), missing.join(", "))),
    }
}

impl FmuLibrary {
    /// Loads an FMI 2.0 or FMI 3.0 co-simulation FMU (the version from its model description).
    pub fn load(path: &Path) -> Result<Arc<Self>, String> {
        install_logger();
        let xml = model_description_text(path)?;
        let version = fmi_version(&xml).map_err(|e| format!("{}: {e}", path.display()))?;
        let archive = archive_for_this_host(path, host_platform(version))?;
        let cannot = |e: &dyn std::fmt::Display| format!("cannot load FMU {}: {e}", path.display());
        let mut variables = HashMap::new();
        let (import, model_identifier) = match version {
            FmiVersion::V2 => {
                let import: Fmi2Import = fmi::import::new(std::io::Cursor::new(archive)).map_err(|e| cannot(&e))?;
                let md = import.model_description();
                let cs = md
                    .co_simulation
                    .as_ref()
                    .ok_or_else(|| format!("{} is not a co-simulation FMU", path.display()))?;
                for v in &md.model_variables.variables {
                    let kind = match v.elem {
                        ScalarVariableElement::Real(_) => Kind::Real,
                        ScalarVariableElement::Integer(_) => Kind::Integer,
                        ScalarVariableElement::Enumeration => Kind::Enumeration,
                        _ => continue,
                    };
                    variables.insert(v.name.clone(), (v.value_reference, kind, v.causality.to_string()));
                }
                let id = cs.model_identifier.clone();
                // The importer binds each function lazily and panics on the first call of one
                // the binary lacks: a broken FMU is refused here instead, naming them.
                let binding = import.binding(&id).map_err(|e| cannot(&e))?;
                refuse_missing(path, missing_fmi2(&binding))?;
                let guid = CString::new(md.guid.as_str()).map_err(|e| cannot(&e))?;
                let resources = CString::new(import.canonical_resource_path_string()).map_err(|e| cannot(&e))?;
                (Import::V2 { _unpacked: Box::new(import), binding, guid, resources }, id)
            }
            FmiVersion::V3 => {
                let import: Fmi3Import = fmi::import::new(std::io::Cursor::new(archive)).map_err(|e| cannot(&e))?;
                let md = import.model_description();
                let cs = md
                    .co_simulation
                    .as_ref()
                    .ok_or_else(|| format!("{} is not a co-simulation FMU", path.display()))?;
                use fmi::fmi3::schema::Variable as V;
                for v in &md.model_variables.variables {
                    let (name, vr, causality, kind) = match v {
                        V::Float64(f) => (&f.name, f.value_reference, f.causality, Kind::Real),
                        V::Int32(i) => (&i.name, i.value_reference, i.causality, Kind::Integer),
                        V::UInt64(u) => (&u.name, u.value_reference, u.causality, Kind::UInt64),
                        V::Boolean(b) => (&b.name, b.value_reference, b.causality, Kind::Boolean),
                        _ => continue,
                    };
                    let causality = causality.map_or("local".to_string(), |c| format!("{c:?}").to_lowercase());
                    variables.insert(name.clone(), (vr, kind, causality));
                }
                for (name, vr, causality) in fmi3_enumerations(&xml) {
                    variables.insert(name, (vr, Kind::Enumeration, causality));
                }
                let binding = import.binding(&cs.model_identifier).map_err(|e| cannot(&e))?;
                refuse_missing(path, missing_fmi3(&binding))?;
                let token = CString::new(md.instantiation_token.as_str()).map_err(|e| cannot(&e))?;
                // The standard's resourcePath ends with a separator.
                let mut resources = import.canonical_resource_path_string();
                resources.push(std::path::MAIN_SEPARATOR);
                let resources = CString::new(resources).map_err(|e| cannot(&e))?;
                let id = cs.model_identifier.clone();
                (Import::V3 { _unpacked: Box::new(import), binding, token, resources }, id)
            }
        };
        // `fmi-schema` reads an absent and an empty `dependencies` alike, so the attribute is
        // looked up in the XML itself.
        let feedthrough = outputs_depend_on_inputs(&xml);
        Ok(Arc::new(Self { path: path.to_path_buf(), import, model_identifier, variables, feedthrough }))
    }

    pub fn version(&self) -> FmiVersion {
        match self.import {
            Import::V2 { .. } => FmiVersion::V2,
            Import::V3 { .. } => FmiVersion::V3,
        }
    }

    /// The co-simulation model identifier (the name of its shared library).
    pub fn model_identifier(&self) -> &str {
        &self.model_identifier
    }

    pub fn variable(&self, name: &str) -> Result<(u32, Kind), String> {
        self.variables
            .get(name)
            .map(|(vr, kind, _)| (*vr, *kind))
            .ok_or_else(|| format!("{} has no variable `{name}`", self.path.display()))
    }

    /// Names of the variables with the given causality ("input", "output", "parameter").
    pub fn names_with_causality(&self, causality: &str) -> Vec<String> {
        let mut named: Vec<(u32, &String)> =
            self.variables.iter().filter(|(_, (_, _, c))| c == causality).map(|(n, (vr, _, _))| (*vr, n)).collect();
        named.sort();
        named.into_iter().map(|(_, n)| n.clone()).collect()
    }

    /// Whether any output depends on an input at the same communication point, from
    /// ModelStructure. An output without a `dependencies` attribute depends on every input
    /// (FMI 2.0 §2.2.8, FMI 3.0 §2.4.8); `dependencies=""` means none.
    pub fn has_feedthrough(&self) -> bool {
        self.feedthrough
    }

    /// Instantiates, sets `parameters`, and initialises at `start_time`.
    pub fn start(
        self: &Arc<Self>,
        instance_name: &str,
        parameters: &[(String, Value)],
        start_time: f64,
    ) -> Result<FmuInstance, String> {
        let instance = match &self.import {
            Import::V2 { binding, guid, resources, .. } => {
                let name = CString::new(instance_name).map_err(|e| format!("{instance_name}: {e}"))?;
                // The `fmi` crate's callbacks: its logger forwards to the `log` facade with the
                // instance's name as target, which `FmuLog` keeps for that instance's errors.
                let callbacks = Box::new(fmi2::CallbackFunctions::default());
                // SAFETY: the strings are valid C strings that outlive the call; the callbacks
                // are boxed and kept alive with the instance (the FMU may keep their address);
                // `CallbackFunctions` is the `repr(C)` image of fmi2CallbackFunctions.
                let ptr = unsafe {
                    binding.fmi2Instantiate(
                        name.as_ptr(),
                        fmi2::binding::fmi2Type_fmi2CoSimulation,
                        guid.as_ptr(),
                        resources.as_ptr(),
                        &*callbacks as *const fmi2::CallbackFunctions as *const fmi2::binding::fmi2CallbackFunctions,
                        0,
                        0,
                    )
                };
                if ptr.is_null() {
                    let why = last_message(instance_name).unwrap_or_default();
                    return Err(format!("{instance_name}: fmi2Instantiate failed: {why}"));
                }
                Instance::V2 { ptr, _callbacks: callbacks }
            }
            Import::V3 { binding, token, resources, .. } => {
                let name = Box::new(CString::new(instance_name).map_err(|e| format!("{instance_name}: {e}"))?);
                // SAFETY: the arguments are valid C strings that outlive the call; the
                // environment is the instance's name, boxed and kept alive with the instance.
                let ptr = unsafe {
                    binding.fmi3InstantiateCoSimulation(
                        name.as_ptr(),
                        token.as_ptr(),
                        resources.as_ptr(),
                        false,
                        false,
                        false,
                        false,
                        std::ptr::null(),
                        0,
                        &*name as *const CString as *mut std::ffi::c_void,
                        Some(log_fmi3),
                        None,
                    )
                };
                if ptr.is_null() {
                    let why = last_message(instance_name).unwrap_or_default();
                    return Err(format!("{instance_name}: fmi3InstantiateCoSimulation failed: {why}"));
                }
                Instance::V3 { ptr, _name: name }
            }
        };
        let mut fmu = FmuInstance { library: Arc::clone(self), instance, name: instance_name.to_string() };
        for (name, value) in parameters {
            fmu.set(name, *value)?;
        }
        match fmu.instance {
            Instance::V2 { .. } => {
                // SAFETY (each call): the instance is live.
                fmu.call2("fmi2SetupExperiment", |b, p| unsafe {
                    b.fmi2SetupExperiment(p, 0, 0.0, start_time, 0, 0.0)
                })?;
                fmu.call2("fmi2EnterInitializationMode", |b, p| unsafe { b.fmi2EnterInitializationMode(p) })?;
                fmu.call2("fmi2ExitInitializationMode", |b, p| unsafe { b.fmi2ExitInitializationMode(p) })?;
            }
            Instance::V3 { .. } => {
                let b = fmu.binding3();
                let ptr = fmu.ptr3();
                let enter = unsafe { b.fmi3EnterInitializationMode(ptr, false, 0.0, start_time, false, 0.0) };
                fmu.check3(enter, "fmi3EnterInitializationMode")?;
                let exit = unsafe { b.fmi3ExitInitializationMode(ptr) };
                fmu.check3(exit, "fmi3ExitInitializationMode")?;
            }
        }
        Ok(fmu)
    }
}

/// The FMI 3.0 logger: the environment is the instance's name, so a message is kept for that
/// instance's next error, as the FMI 2.0 path keeps them.
unsafe extern "C" fn log_fmi3(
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
        let text = unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned();
        let category = if category.is_null() {
            String::new()
        } else {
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

// One per instance, never in a collection: the size of a variant costs nothing.
#[allow(clippy::large_enum_variant)]
enum Instance {
    /// `_callbacks` are the instance's fmi2CallbackFunctions, alive as long as the instance.
    V2 { ptr: fmi2::binding::fmi2Component, _callbacks: Box<fmi2::CallbackFunctions> },
    /// `_name` is the logger's environment, alive as long as the instance.
    V3 { ptr: fmi3::binding::fmi3Instance, _name: Box<CString> },
}

/// One running FMU instance.
pub struct FmuInstance {
    library: Arc<FmuLibrary>,
    instance: Instance,
    name: String,
}

// SAFETY: an instance is used by one thread at a time (`&mut self` for every call); FMI allows
// an instance to be called from another thread than the one that made it, one call at a time.
unsafe impl Send for FmuInstance {}

impl Drop for FmuInstance {
    fn drop(&mut self) {
        // SAFETY: the instance was made by this binding and is freed once, here.
        match self.instance {
            Instance::V2 { ptr, .. } => unsafe { self.binding2().fmi2FreeInstance(ptr) },
            Instance::V3 { ptr, .. } => unsafe { self.binding3().fmi3FreeInstance(ptr) },
        }
    }
}

impl FmuInstance {
    #[inline]
    fn check<T, E: std::fmt::Display>(&self, r: Result<T, E>, function: &str) -> Result<T, String> {
        r.map_err(|e| match last_message(&self.name) {
            Some(m) => format!("{}: {function} returned {e}: {m}", self.name),
            None => format!("{}: {function} returned {e}", self.name),
        })
    }

    #[inline]
    fn check3(&self, status: fmi3::binding::fmi3Status, function: &str) -> Result<(), String> {
        let r = fmi::fmi3::Fmi3Status::from(status).ok();
        self.check(r, function).map(|_| ())
    }

    /// One FMI 3.0 call on this instance through the library's binding, its status checked.
    #[inline]
    fn call3(
        &self,
        function: &str,
        call: impl FnOnce(&fmi3::binding::Fmi3Binding, fmi3::binding::fmi3Instance) -> fmi3::binding::fmi3Status,
    ) -> Result<(), String> {
        let status = call(self.binding3(), self.ptr3());
        self.check3(status, function)
    }

    #[inline]
    fn check2(&self, status: fmi2::binding::fmi2Status, function: &str) -> Result<(), String> {
        let r = fmi2::Fmi2Status::from(status).ok();
        self.check(r, function).map(|_| ())
    }

    /// One FMI 2.0 call on this instance through the library's binding, its status checked.
    #[inline]
    fn call2(
        &self,
        function: &str,
        call: impl FnOnce(&fmi2::binding::Fmi2Binding, fmi2::binding::fmi2Component) -> fmi2::binding::fmi2Status,
    ) -> Result<(), String> {
        let status = call(self.binding2(), self.ptr2());
        self.check2(status, function)
    }

    #[inline]
    fn binding2(&self) -> &fmi2::binding::Fmi2Binding {
        match &self.library.import {
            Import::V2 { binding, .. } => binding,
            Import::V3 { .. } => unreachable!("an FMI 2.0 instance comes from an FMI 2.0 library"),
        }
    }

    #[inline]
    fn ptr2(&self) -> fmi2::binding::fmi2Component {
        match self.instance {
            Instance::V2 { ptr, .. } => ptr,
            Instance::V3 { .. } => std::ptr::null_mut(),
        }
    }

    #[inline]
    fn binding3(&self) -> &fmi3::binding::Fmi3Binding {
        match &self.library.import {
            Import::V3 { binding, .. } => binding,
            Import::V2 { .. } => unreachable!("an FMI 3.0 instance comes from an FMI 3.0 library"),
        }
    }

    #[inline]
    fn ptr3(&self) -> fmi3::binding::fmi3Instance {
        match self.instance {
            Instance::V3 { ptr, .. } => ptr,
            Instance::V2 { .. } => std::ptr::null_mut(),
        }
    }

    /// The value reference of `name`, which must be of type `kind`.
    pub fn reference(&self, name: &str, kind: Kind) -> Result<u32, String> {
        let (vr, k) = self.library.variable(name)?;
        if k != kind {
            return Err(format!("`{name}` is {k:?}, expected {kind:?}"));
        }
        Ok(vr)
    }

    pub fn set(&mut self, name: &str, value: Value) -> Result<(), String> {
        let (vr, kind) = self.library.variable(name)?;
        let as_i32 = |v: i64| i32::try_from(v).map_err(|_| format!("`{name}` = {v} does not fit an FMI 2.0 Integer"));
        let v3 = matches!(self.instance, Instance::V3 { .. });
        match (kind, value) {
            (Kind::Real, Value::Real(v)) => self.set_reals(&[vr], &[v]),
            (Kind::Real, Value::Integer(v)) => self.set_reals(&[vr], &[v as f64]),
            (Kind::Integer | Kind::Enumeration, Value::Integer(v)) if !v3 => {
                let v = as_i32(v)?;
                // SAFETY: the instance is live; one reference, one value.
                self.call2("fmi2SetInteger", |b, p| unsafe { b.fmi2SetInteger(p, &vr, 1, &v) })
            }
            (Kind::Integer, Value::Integer(v)) => {
                let v = i32::try_from(v).map_err(|_| format!("`{name}` = {v} does not fit an Int32"))?;
                self.call3("fmi3SetInt32", |b, p| unsafe { b.fmi3SetInt32(p, &vr, 1, &v, 1) })
            }
            (Kind::Enumeration, Value::Integer(v)) => {
                self.call3("fmi3SetInt64", |b, p| unsafe { b.fmi3SetInt64(p, &vr, 1, &v, 1) })
            }
            (Kind::UInt64, Value::Integer(v)) => {
                let v = u64::try_from(v).map_err(|_| format!("`{name}` = {v} must be >= 0"))?;
                self.set(name, Value::UInt64(v))
            }
            (Kind::UInt64, Value::UInt64(v)) => {
                self.call3("fmi3SetUInt64", |b, p| unsafe { b.fmi3SetUInt64(p, &vr, 1, &v, 1) })
            }
            (Kind::Integer, Value::UInt64(v)) => {
                self.set(name, Value::Integer(i64::try_from(v).map_err(|_| format!("`{name}` = {v} is too large"))?))
            }
            (k, v) => Err(format!("`{name}` is {k:?} and cannot take {v:?}")),
        }
    }

    #[inline]
    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        match self.instance {
            // SAFETY (each call below): the instance is live and the slices hold the counts given
            // (FMI 2.0 takes one count: the lengths are checked equal first).
            Instance::V2 { .. } => {
                same_length(vrs.len(), values.len())?;
                self.call2("fmi2SetReal", |b, p| unsafe { b.fmi2SetReal(p, vrs.as_ptr(), vrs.len(), values.as_ptr()) })
            }
            Instance::V3 { .. } => self.call3("fmi3SetFloat64", |b, p| unsafe {
                b.fmi3SetFloat64(p, vrs.as_ptr(), vrs.len(), values.as_ptr(), values.len())
            }),
        }
    }

    #[inline]
    pub fn get_reals(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), String> {
        match self.instance {
            Instance::V2 { .. } => {
                same_length(vrs.len(), values.len())?;
                self.call2("fmi2GetReal", |b, p| unsafe {
                    b.fmi2GetReal(p, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
                })
            }
            Instance::V3 { .. } => self.call3("fmi3GetFloat64", |b, p| unsafe {
                b.fmi3GetFloat64(p, vrs.as_ptr(), vrs.len(), values.as_mut_ptr(), values.len())
            }),
        }
    }

    /// FMI 2.0 Integers (also its Enumerations and flags), FMI 3.0 Int32s.
    #[inline]
    pub fn get_integers(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<(), String> {
        match self.instance {
            Instance::V2 { .. } => {
                same_length(vrs.len(), values.len())?;
                self.call2("fmi2GetInteger", |b, p| unsafe {
                    b.fmi2GetInteger(p, vrs.as_ptr(), vrs.len(), values.as_mut_ptr())
                })
            }
            Instance::V3 { .. } => self.call3("fmi3GetInt32", |b, p| unsafe {
                b.fmi3GetInt32(p, vrs.as_ptr(), vrs.len(), values.as_mut_ptr(), values.len())
            }),
        }
    }

    /// FMI 3.0 Booleans (FMI 2.0 FMUs declare their flags as Integers).
    #[inline]
    pub fn get_booleans(&mut self, vrs: &[u32], values: &mut [bool]) -> Result<(), String> {
        match self.instance {
            Instance::V2 { .. } => Err("FMI 2.0 flags are Integers: read them with get_integers".into()),
            Instance::V3 { .. } => self.call3("fmi3GetBoolean", |b, p| unsafe {
                b.fmi3GetBoolean(p, vrs.as_ptr(), vrs.len(), values.as_mut_ptr(), values.len())
            }),
        }
    }

    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        match self.instance {
            // SAFETY: the instance is live.
            Instance::V2 { .. } => self.call2("fmi2DoStep", |b, p| unsafe { b.fmi2DoStep(p, t, h, 1) }),
            Instance::V3 { ptr, .. } => {
                let (mut event, mut terminate, mut early, mut reached) = (false, false, false, t);
                let status = unsafe {
                    self.binding3().fmi3DoStep(ptr, t, h, true, &mut event, &mut terminate, &mut early, &mut reached)
                };
                self.check3(status, "fmi3DoStep")?;
                if event || terminate || early {
                    return Err(format!(
                        "{}: fmi3DoStep from t = {t} asked for event handling, termination or returned early (at {reached}), which this master does not do",
                        self.name
                    ));
                }
                Ok(())
            }
        }
    }
}

/// FMI 2.0's get and set functions take one count for both arrays.
fn same_length(references: usize, values: usize) -> Result<(), String> {
    match references == values {
        true => Ok(()),
        false => Err(format!("{references} value references for {values} values")),
    }
}

/// Turns a parameter given by name (`feedback = "polynomial"`) into the FMU's Integer value:
/// what a model calls its choices is the model's to say (see [`named_by`]).
pub type Named<'a> = &'a dyn Fn(&str, &str) -> Result<i64, String>;

/// The [`Named`] of a model crate: its choice parameters, from its declaration table.
pub fn named_by<M: Model>(parameter: &str, text: &str) -> Result<i64, String> {
    fmu_export::parse_named::<M>(parameter, text).map(i64::from)
}

/// The parameters of a serialisable parameter struct as FMU values, by field name: numbers
/// become Real or Integer as the FMU declares them; a name becomes its index by `named`.
pub fn parameters_of<T: Serialize>(
    params: &T,
    library: &FmuLibrary,
    named: Named,
) -> Result<Vec<(String, Value)>, String> {
    let json = serde_json::to_value(params).map_err(|e| e.to_string())?;
    let object = json.as_object().ok_or("parameters are not a table")?;
    let mut out = Vec::with_capacity(object.len());
    for (name, value) in object {
        let (_, kind) = library.variable(name)?;
        let v = match (kind, value) {
            (Kind::Real, serde_json::Value::Number(n)) => {
                Value::Real(n.as_f64().ok_or_else(|| format!("`{name}` is not a number"))?)
            }
            (Kind::Integer | Kind::Enumeration, serde_json::Value::Number(n)) => {
                Value::Integer(n.as_i64().ok_or_else(|| format!("`{name}` = {n} is not an integer"))?)
            }
            (Kind::UInt64, serde_json::Value::Number(n)) => {
                Value::UInt64(n.as_u64().ok_or_else(|| format!("`{name}` = {n} is not an unsigned integer"))?)
            }
            (Kind::Enumeration | Kind::Integer, serde_json::Value::String(s)) => Value::Integer(named(name, s)?),
            (_, other) => return Err(format!("parameter `{name}` = {other} has no FMU representation")),
        };
        out.push((name.clone(), v));
    }
    Ok(out)
}

/// An FMU bound to the Rust structs of the model crate `M` it was built from: the inputs,
/// Real outputs and Integer and Boolean outputs of `M`'s declaration table, resolved once to the
/// FMU's value references, with buffers sized once, so a step moves whole structs and allocates
/// nothing.
pub struct Binding<M: Model> {
    input_refs: Vec<u32>,
    input_getters: Vec<fn(&M::Inputs) -> f64>,
    input_values: Vec<f64>,
    real_refs: Vec<u32>,
    real_setters: Vec<fn(&mut M::Outputs, f64)>,
    real_values: Vec<f64>,
    /// The Integer outputs, and in FMI 2.0 the flags too (Integers there, 1 or 0): one call.
    integer_refs: Vec<u32>,
    integer_setters: Vec<IntegerSetter<M>>,
    integer_values: Vec<i32>,
    /// FMI 3.0's Boolean outputs.
    boolean_refs: Vec<u32>,
    boolean_setters: Vec<fn(&mut M::Outputs, bool)>,
    boolean_values: Vec<bool>,
}

enum IntegerSetter<M: Model> {
    Count(fn(&mut M::Outputs, i32)),
    Flag(fn(&mut M::Outputs, bool)),
}

impl<M: Model> Binding<M> {
    /// Resolves every input and output of `M` in `fmu` (in the table's order, which is the
    /// order of every call), failing if the FMU lacks one or declares it with another type.
    pub fn new(fmu: &FmuInstance) -> Result<Self, String> {
        let v3 = fmu.library.version() == FmiVersion::V3;
        let mut b = Binding {
            input_refs: Vec::new(),
            input_getters: Vec::new(),
            input_values: Vec::new(),
            real_refs: Vec::new(),
            real_setters: Vec::new(),
            real_values: Vec::new(),
            integer_refs: Vec::new(),
            integer_setters: Vec::new(),
            integer_values: Vec::new(),
            boolean_refs: Vec::new(),
            boolean_setters: Vec::new(),
            boolean_values: Vec::new(),
        };
        for v in M::variables() {
            match &v.access {
                Access::RealInput { get, .. } => {
                    b.input_refs.push(fmu.reference(v.name, Kind::Real)?);
                    b.input_getters.push(*get);
                }
                Access::RealOutput { set, .. } => {
                    b.real_refs.push(fmu.reference(v.name, Kind::Real)?);
                    b.real_setters.push(*set);
                }
                Access::IntegerOutput { set, .. } => {
                    b.integer_refs.push(fmu.reference(v.name, Kind::Integer)?);
                    b.integer_setters.push(IntegerSetter::Count(*set));
                }
                Access::BooleanOutput { set, .. } if v3 => {
                    b.boolean_refs.push(fmu.reference(v.name, Kind::Boolean)?);
                    b.boolean_setters.push(*set);
                }
                Access::BooleanOutput { set, .. } => {
                    b.integer_refs.push(fmu.reference(v.name, Kind::Integer)?);
                    b.integer_setters.push(IntegerSetter::Flag(*set));
                }
                Access::RealParameter { .. }
                | Access::IntegerParameter { .. }
                | Access::UInt64Parameter { .. }
                | Access::EnumerationParameter { .. } => {}
            }
        }
        b.input_values = vec![0.0; b.input_refs.len()];
        b.real_values = vec![0.0; b.real_refs.len()];
        b.integer_values = vec![0; b.integer_refs.len()];
        b.boolean_values = vec![false; b.boolean_refs.len()];
        Ok(b)
    }

    /// Sets every input of `inputs` with one set call.
    pub fn set_inputs(&mut self, fmu: &mut FmuInstance, inputs: &M::Inputs) -> Result<(), String> {
        for (value, get) in self.input_values.iter_mut().zip(&self.input_getters) {
            *value = get(inputs);
        }
        fmu.set_reals(&self.input_refs, &self.input_values)
    }

    /// Reads every output into `outputs`: one get of the Reals, then one of the Integers and
    /// one of the Booleans if the model has such outputs.
    pub fn read_outputs(&mut self, fmu: &mut FmuInstance, outputs: &mut M::Outputs) -> Result<(), String> {
        fmu.get_reals(&self.real_refs, &mut self.real_values)?;
        for (value, set) in self.real_values.iter().zip(&self.real_setters) {
            set(outputs, *value);
        }
        if !self.integer_refs.is_empty() {
            fmu.get_integers(&self.integer_refs, &mut self.integer_values)?;
            for (value, set) in self.integer_values.iter().zip(&self.integer_setters) {
                match set {
                    IntegerSetter::Count(set) => set(outputs, *value),
                    IntegerSetter::Flag(set) => set(outputs, *value != 0),
                }
            }
        }
        if !self.boolean_refs.is_empty() {
            fmu.get_booleans(&self.boolean_refs, &mut self.boolean_values)?;
            for (value, set) in self.boolean_values.iter().zip(&self.boolean_setters) {
                set(outputs, *value);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{archive_for_this_host, fmi3_enumerations, host_platform, outputs_depend_on_inputs, FmiVersion};
    use std::io::{Read, Write};

    #[test]
    fn the_archive_for_this_host_leaves_out_only_the_other_platforms_binaries() {
        let path = std::env::temp_dir().join(format!("fmu-host-platforms-{}.fmu", std::process::id()));
        let entries = [
            ("modelDescription.xml", "<fmiModelDescription/>"),
            ("binaries/linux64/M.so", "linux"),
            ("binaries/win64/M.dll", "windows"),
            ("binaries/darwin64/M.dylib", "mac"),
            ("resources/table.csv", "t,u"),
        ];
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
        for (name, text) in entries {
            zip.start_file(name, zip::write::SimpleFileOptions::default()).unwrap();
            zip.write_all(text.as_bytes()).unwrap();
        }
        zip.finish().unwrap();
        let kept = zip::ZipArchive::new(std::io::Cursor::new(
            archive_for_this_host(&path, host_platform(FmiVersion::V2)).unwrap(),
        ))
        .unwrap();
        let _ = std::fs::remove_file(&path);
        let mut names: Vec<&str> = kept.file_names().collect();
        names.sort();
        let binary = entries
            .iter()
            .find(|(n, _)| n.starts_with(&format!("binaries/{}/", host_platform(FmiVersion::V2))))
            .unwrap()
            .0;
        assert_eq!(names, {
            let mut want = vec!["modelDescription.xml", "resources/table.csv", binary];
            want.sort();
            want
        });
        // The copied entries still read back (their compressed bytes were copied as they are).
        let mut kept = kept;
        let mut text = String::new();
        kept.by_name("resources/table.csv").unwrap().read_to_string(&mut text).unwrap();
        assert_eq!(text, "t,u");
    }

    #[test]
    fn an_absent_dependencies_attribute_means_every_input() {
        let md = |unknowns: &str| {
            format!("<fmiModelDescription><ModelStructure><Outputs>{unknowns}</Outputs></ModelStructure></fmiModelDescription>")
        };
        assert!(!outputs_depend_on_inputs(&md(r#"<Unknown index="3" dependencies=""/>"#)));
        assert!(outputs_depend_on_inputs(&md(r#"<Unknown index="3"/>"#)));
        assert!(outputs_depend_on_inputs(&md(r#"<Unknown index="3" dependencies="1 2"/>"#)));
        assert!(outputs_depend_on_inputs(&md(r#"<Unknown index="2" dependencies=''/><Unknown index="3" />"#)));
        assert!(!outputs_depend_on_inputs("<fmiModelDescription/>"));
        // FMI 3.0: <Output> elements, dependencies by value reference.
        let md3 = |outputs: &str| {
            format!("<fmiModelDescription><ModelStructure>{outputs}<InitialUnknown valueReference=\"3\"/></ModelStructure></fmiModelDescription>")
        };
        assert!(!outputs_depend_on_inputs(&md3(r#"<Output valueReference="3" dependencies=""/>"#)));
        assert!(outputs_depend_on_inputs(&md3(r#"<Output valueReference="3"/>"#)));
        assert!(outputs_depend_on_inputs(&md3(r#"<Output valueReference="3" dependencies="0 1"/>"#)));
    }

    #[test]
    fn fmi3_enumeration_variables_are_read_from_the_xml() {
        let xml = r#"<ModelVariables><Float64 name="x" valueReference="0"/>
<Enumeration name="feedback" valueReference="3" causality="parameter" variability="fixed" declaredType="FeedbackMode" start="0"/>
<Enumeration name='mode' valueReference='7'/></ModelVariables>"#;
        assert_eq!(
            fmi3_enumerations(xml),
            [("feedback".to_string(), 3, "parameter".to_string()), ("mode".to_string(), 7, "local".to_string())]
        );
    }
}

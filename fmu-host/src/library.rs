//! [`FmuLibrary`]: an FMU unpacked once, its binary bound once and checked, instantiated as
//! often as needed.

use std::collections::HashMap;
use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use fmi::fmi2;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::schema::ScalarVariableElement;
use fmi::fmi3;
use fmi::fmi3::import::Fmi3Import;
use fmi::traits::FmiImport;

use crate::archive::{
    archive_for_this_host, fmi3_enumerations, fmi_version, host_platform, model_description_text,
    outputs_depend_on_inputs,
};
use crate::instance::{FmuInstance, Instance};
use crate::log::{install_logger, last_message, log_fmi3};
use crate::{FmiVersion, HostError, Kind, Value};

/// The importer of one version: the `fmi` crate unpacks the archive and reads the model
/// description; the library's C binding, loaded through it once, makes and drives every
/// instance. (The crate's FMI 2.0 instance loads the library again for each instance, which
/// cost more than a whole short run; its FMI 3.0 instance has no FMU-state calls and its
/// logger cannot tell instances apart.)
// One per library: the size of a variant costs nothing.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Import {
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
    pub(crate) import: Import,
    model_identifier: String,
    /// (value reference, kind, causality) by name.
    variables: HashMap<String, (u32, Kind, String)>,
    feedthrough: bool,
}

// SAFETY: the FMI 3.0 binding is a table of function pointers into a loaded library; the
// instances made through it are not shared (each `FmuInstance` is used by one thread at a time).
unsafe impl Send for FmuLibrary {}
// SAFETY: as for Send; what threads share is read-only after loading.
unsafe impl Sync for FmuLibrary {}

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

fn refuse_missing(path: &Path, missing: Vec<&str>) -> Result<(), HostError> {
    match missing.is_empty() {
        true => Ok(()),
        false => Err(HostError::Load(format!("{}: its binary does not export {}", path.display(), missing.join(", ")))),
    }
}

impl FmuLibrary {
    /// Loads an FMI 2.0 or FMI 3.0 co-simulation FMU (the version from its model description).
    pub fn load(path: &Path) -> Result<Arc<Self>, HostError> {
        install_logger();
        let xml = model_description_text(path)?;
        let version = fmi_version(&xml)
            .map_err(|v| HostError::Load(format!("{}: fmiVersion {v:?} is neither 2.0 nor 3.x", path.display())))?;
        let archive = archive_for_this_host(path, host_platform(version))?;
        let cannot = |e: &dyn std::fmt::Display| HostError::Load(format!("cannot load FMU {}: {e}", path.display()));
        let not_cs = || HostError::Load(format!("{} is not a co-simulation FMU", path.display()));
        let mut variables = HashMap::new();
        let (import, model_identifier) = match version {
            FmiVersion::V2 => {
                let import: Fmi2Import = fmi::import::new(std::io::Cursor::new(archive)).map_err(|e| cannot(&e))?;
                let md = import.model_description();
                let cs = md.co_simulation.as_ref().ok_or_else(not_cs)?;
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
                let cs = md.co_simulation.as_ref().ok_or_else(not_cs)?;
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

    pub fn variable(&self, name: &str) -> Result<(u32, Kind), HostError> {
        self.variables
            .get(name)
            .map(|(vr, kind, _)| (*vr, *kind))
            .ok_or_else(|| HostError::Variable(format!("{} has no variable `{name}`", self.path.display())))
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

    /// Instantiates, sets `parameters` by name, and initialises at `start_time`.
    pub fn start(
        self: &Arc<Self>,
        instance_name: &str,
        parameters: &[(String, Value)],
        start_time: f64,
    ) -> Result<FmuInstance, HostError> {
        self.start_with(instance_name, start_time, |fmu| {
            parameters.iter().try_for_each(|(name, value)| fmu.set(name, *value))
        })
    }

    /// Instantiates, lets `set_parameters` set what it will (e.g. [`crate::Binding::set_parameters`]),
    /// and initialises at `start_time`.
    pub fn start_with(
        self: &Arc<Self>,
        instance_name: &str,
        start_time: f64,
        set_parameters: impl FnOnce(&mut FmuInstance) -> Result<(), HostError>,
    ) -> Result<FmuInstance, HostError> {
        let instance = match &self.import {
            Import::V2 { binding, guid, resources, .. } => {
                let name = CString::new(instance_name)
                    .map_err(|e| HostError::Variable(format!("instance name {instance_name:?}: {e}")))?;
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
                    return Err(HostError::Call(format!("{instance_name}: fmi2Instantiate failed: {why}")));
                }
                Instance::V2 { ptr, _callbacks: callbacks }
            }
            Import::V3 { binding, token, resources, .. } => {
                let name = Box::new(
                    CString::new(instance_name)
                        .map_err(|e| HostError::Variable(format!("instance name {instance_name:?}: {e}")))?,
                );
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
                    return Err(HostError::Call(format!("{instance_name}: fmi3InstantiateCoSimulation failed: {why}")));
                }
                Instance::V3 { ptr, _name: name }
            }
        };
        let mut fmu = FmuInstance { library: Arc::clone(self), instance, name: instance_name.to_string() };
        set_parameters(&mut fmu)?;
        fmu.initialize(start_time)?;
        Ok(fmu)
    }
}

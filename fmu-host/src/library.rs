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
use crate::log::install_logger;
use crate::{FmiVersion, HostError, Kind};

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
    /// canBeInstantiatedOnlyOncePerProcess: the FMU keeps state of its own beyond its instances.
    once_per_process: bool,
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
        let once_per_process;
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
                once_per_process = cs.can_be_instantiated_only_once_per_process.unwrap_or(false);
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
                    let causality = causality.map_or_else(|| "local".to_string(), |c| format!("{c:?}").to_lowercase());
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
                once_per_process = cs.can_be_instantiated_only_once_per_process.unwrap_or(false);
                (Import::V3 { _unpacked: Box::new(import), binding, token, resources }, id)
            }
        };
        // `fmi-schema` reads an absent and an empty `dependencies` alike, so the attribute is
        // looked up in the XML itself.
        let feedthrough = outputs_depend_on_inputs(&xml);
        Ok(Arc::new(Self {
            path: path.to_path_buf(),
            import,
            model_identifier,
            variables,
            feedthrough,
            once_per_process,
        }))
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

    /// The value reference of `name`, which must be of type `kind`.
    pub fn reference(&self, name: &str, kind: Kind) -> Result<u32, HostError> {
        let (vr, k) = self.variable(name)?;
        match k == kind {
            true => Ok(vr),
            false => Err(HostError::Variable(format!("`{name}` is {k:?}, expected {kind:?}"))),
        }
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

    /// Whether the FMU says it can be instantiated only once per process
    /// (`canBeInstantiatedOnlyOncePerProcess`): then each instance needs a load of its own.
    pub fn once_per_process(&self) -> bool {
        self.once_per_process
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{Read, Write};

    /// A copy of the packaged controller FMU at `out` with `canBeInstantiatedOnlyOncePerProcess`
    /// set to `flag`.
    fn controller_with_flag(flag: &str, out: &Path) {
        let packaged = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/MpcDepthPitch.fmu");
        let mut archive = zip::ZipArchive::new(std::fs::File::open(packaged).unwrap()).unwrap();
        let mut copy = zip::ZipWriter::new(std::fs::File::create(out).unwrap());
        for i in 0..archive.len() {
            let mut entry = archive.by_index(i).unwrap();
            let name = entry.name().to_string();
            if entry.is_dir() {
                copy.add_directory(name, zip::write::SimpleFileOptions::default()).unwrap();
                continue;
            }
            let mut bytes = Vec::new();
            entry.read_to_end(&mut bytes).unwrap();
            if name == "modelDescription.xml" {
                let xml = String::from_utf8(bytes).unwrap();
                let attribute = "canBeInstantiatedOnlyOncePerProcess=\"false\"";
                assert!(xml.contains(attribute));
                bytes = xml.replace(attribute, &format!("canBeInstantiatedOnlyOncePerProcess=\"{flag}\"")).into_bytes();
            }
            copy.start_file(name, zip::write::SimpleFileOptions::default()).unwrap();
            copy.write_all(&bytes).unwrap();
        }
        copy.finish().unwrap();
    }

    #[test]
    #[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
    fn an_fmu_says_whether_it_can_be_instantiated_only_once_per_process() {
        let dir = std::env::temp_dir().join(format!("fmu-host-once-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (flag, once) in [("false", false), ("true", true)] {
            let path = dir.join(format!("Mpc-{flag}.fmu"));
            controller_with_flag(flag, &path);
            assert_eq!(FmuLibrary::load(&path).unwrap().once_per_process(), once, "{flag}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

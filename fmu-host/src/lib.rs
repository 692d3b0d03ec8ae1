//! The master side of FMI: load any FMI 2.0 co-simulation FMU with the `fmi` crate,
//! instantiate it, and read and write its variables by name. This is the one place FMUs are
//! imported; `cosim --via-fmu` and the Zenoh nodes both use it.
//!
//! Nothing here knows a particular model. [`Binding`] connects an FMU to the Rust structs of a
//! model crate through that model's own declaration table (`fmi2_export::Model::variables`),
//! so a host never repeats the variables' names.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::schema::ScalarVariableElement;
use fmi::traits::{FmiImport, FmiInstance};
use fmi2_export::{Access, Model};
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

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
}

/// A value to set on an FMU variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
}

/// An unpacked FMU, shareable between threads; instantiate it as often as needed.
pub struct FmuLibrary {
    path: PathBuf,
    import: Fmi2Import,
    variables: HashMap<String, (u32, Kind)>,
    feedthrough: bool,
}

/// The modelDescription.xml of an FMU archive.
fn model_description_text(path: &Path) -> Result<String, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut entry = zip.by_name("modelDescription.xml").map_err(|e| format!("{}: {e}", path.display()))?;
    let mut text = String::new();
    std::io::Read::read_to_string(&mut entry, &mut text).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(text)
}

/// Whether an `<Unknown>` of `<ModelStructure><Outputs>` lists dependencies or has no
/// `dependencies` attribute at all (which means every input).
fn outputs_depend_on_inputs(xml: &str) -> bool {
    let Some(start) = xml.find("<Outputs>") else { return false };
    let end = xml[start..].find("</Outputs>").map_or(xml.len(), |e| start + e);
    xml[start..end].split("<Unknown").skip(1).any(|tag| {
        let tag = &tag[..tag.find('>').unwrap_or(tag.len())];
        match tag.find("dependencies=") {
            None => true,
            Some(i) => {
                let quoted = &tag[i + "dependencies=".len()..];
                let close = quoted[1..].find(&quoted[..1]).unwrap_or(0);
                !quoted[1..1 + close].trim().is_empty()
            }
        }
    })
}

/// The `binaries/` folder the `fmi` importer loads this host's library from.
const HOST_PLATFORM: &str = if cfg!(windows) {
    "win64"
} else if cfg!(target_os = "macos") {
    "darwin64"
} else {
    "linux64"
};

/// The FMU at `path` as an archive without the other platforms' binaries, their compressed
/// bytes copied as they are: the importer unpacks every entry, and the Windows DLLs are most
/// of an FMU's bytes, unpacked for every sweep and never loaded on Linux (and the reverse).
fn archive_for_this_host(path: &Path) -> Result<Vec<u8>, String> {
    let io = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let file = std::fs::File::open(path).map_err(|e| io(&e))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| io(&e))?;
    let mut out = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(|e| io(&e))?;
        let name = entry.name();
        let other_platform =
            name.strip_prefix("binaries/").is_some_and(|rest| !rest.starts_with(&format!("{HOST_PLATFORM}/")));
        if !other_platform {
            out.raw_copy_file(entry).map_err(|e| io(&e))?;
        }
    }
    Ok(out.finish().map_err(|e| io(&e))?.into_inner())
}

impl FmuLibrary {
    pub fn load(path: &Path) -> Result<Arc<Self>, String> {
        install_logger();
        let archive = archive_for_this_host(path)?;
        let import: Fmi2Import = fmi::import::new(std::io::Cursor::new(archive))
            .map_err(|e| format!("cannot load FMU {}: {e}", path.display()))?;
        let md = import.model_description();
        if md.co_simulation.is_none() {
            return Err(format!("{} is not a co-simulation FMU", path.display()));
        }
        let variables = md
            .model_variables
            .variables
            .iter()
            .filter_map(|v| {
                let kind = match v.elem {
                    ScalarVariableElement::Real(_) => Kind::Real,
                    ScalarVariableElement::Integer(_) => Kind::Integer,
                    _ => return None,
                };
                Some((v.name.clone(), (v.value_reference, kind)))
            })
            .collect();
        // `fmi-schema` reads an absent and an empty `dependencies` alike, so the attribute is
        // looked up in the XML itself.
        let xml = model_description_text(path)?;
        let feedthrough = outputs_depend_on_inputs(&xml);
        Ok(Arc::new(Self { path: path.to_path_buf(), import, variables, feedthrough }))
    }

    pub fn model_name(&self) -> &str {
        &self.import.model_description().model_name
    }

    /// The co-simulation model identifier (the name of its shared library).
    pub fn model_identifier(&self) -> &str {
        self.import.model_description().co_simulation.as_ref().map_or("", |cs| cs.model_identifier.as_str())
    }

    pub fn variable(&self, name: &str) -> Result<(u32, Kind), String> {
        self.variables.get(name).copied().ok_or_else(|| format!("{} has no variable `{name}`", self.path.display()))
    }

    /// Names of the variables with the given causality ("input", "output", "parameter").
    pub fn names_with_causality(&self, causality: &str) -> Vec<String> {
        self.import
            .model_description()
            .model_variables
            .variables
            .iter()
            .filter(|v| v.causality.to_string() == causality)
            .map(|v| v.name.clone())
            .collect()
    }

    /// Whether any output depends on an input at the same communication point, from
    /// ModelStructure/Outputs. An output without a `dependencies` attribute depends on every
    /// input (FMI 2.0 §2.2.8); `dependencies=""` means none.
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
        let instance = self
            .import
            .instantiate_cs(instance_name, false, false)
            .map_err(|e| format!("{instance_name}: fmi2Instantiate failed: {e}"))?;
        let mut fmu = FmuInstance { library: Arc::clone(self), instance, name: instance_name.to_string() };
        for (name, value) in parameters {
            fmu.set(name, *value)?;
        }
        let enter = FmiInstance::enter_initialization_mode(&mut fmu.instance, None, start_time, None);
        fmu.check(enter, "fmi2EnterInitializationMode")?;
        let exit = FmiInstance::exit_initialization_mode(&mut fmu.instance);
        fmu.check(exit, "fmi2ExitInitializationMode")?;
        Ok(fmu)
    }
}

/// One running FMU instance.
pub struct FmuInstance {
    library: Arc<FmuLibrary>,
    instance: InstanceCS,
    name: String,
}

impl FmuInstance {
    fn check<T, E: std::fmt::Display>(&self, r: Result<T, E>, function: &str) -> Result<T, String> {
        r.map_err(|e| match last_message(&self.name) {
            Some(m) => format!("{}: {function} returned {e}: {m}", self.name),
            None => format!("{}: {function} returned {e}", self.name),
        })
    }

    pub fn library(&self) -> &Arc<FmuLibrary> {
        &self.library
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
        match (kind, value) {
            (Kind::Real, Value::Real(v)) => {
                let r = self.instance.set_real(&[vr], &[v]);
                self.check(r, "fmi2SetReal").map(|_| ())
            }
            (Kind::Integer, Value::Integer(v)) => {
                let v = i32::try_from(v).map_err(|_| format!("`{name}` = {v} does not fit an FMI Integer"))?;
                let r = self.instance.set_integer(&[vr], &[v]);
                self.check(r, "fmi2SetInteger").map(|_| ())
            }
            (Kind::Real, Value::Integer(v)) => {
                let r = self.instance.set_real(&[vr], &[v as f64]);
                self.check(r, "fmi2SetReal").map(|_| ())
            }
            (Kind::Integer, Value::Real(v)) => Err(format!("`{name}` is an Integer, got {v}")),
        }
    }

    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        let r = self.instance.set_real(vrs, values);
        self.check(r, "fmi2SetReal").map(|_| ())
    }

    pub fn get_reals(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), String> {
        let r = self.instance.get_real(vrs, values);
        self.check(r, "fmi2GetReal").map(|_| ())
    }

    pub fn get_integers(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<(), String> {
        let r = self.instance.get_integer(vrs, values);
        self.check(r, "fmi2GetInteger").map(|_| ())
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        let r = self.instance.do_step(t, h, true);
        self.check(r, "fmi2DoStep").map(|_| ())
    }
}

/// Turns a parameter given by name (`feedback = "polynomial"`) into the FMU's Integer value:
/// what a model calls its choices is the model's to say (see [`named_by`]).
pub type Named<'a> = &'a dyn Fn(&str, &str) -> Result<i64, String>;

/// The [`Named`] of a model crate: its choice parameters, from its declaration table.
pub fn named_by<M: Model>(parameter: &str, text: &str) -> Result<i64, String> {
    fmi2_export::parse_named::<M>(parameter, text).map(i64::from)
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
            (Kind::Integer, serde_json::Value::Number(n)) => {
                Value::Integer(n.as_i64().ok_or_else(|| format!("`{name}` = {n} is not an integer"))?)
            }
            (Kind::Integer, serde_json::Value::String(s)) => Value::Integer(named(name, s)?),
            (_, other) => return Err(format!("parameter `{name}` = {other} has no FMU representation")),
        };
        out.push((name.clone(), v));
    }
    Ok(out)
}

/// An FMU bound to the Rust structs of the model crate `M` it was built from: the inputs,
/// Real outputs and Integer outputs of `M`'s declaration table, resolved once to the FMU's value
/// references, with buffers sized once, so a step moves whole structs and allocates nothing.
pub struct Binding<M: Model> {
    input_refs: Vec<u32>,
    input_getters: Vec<fn(&M::Inputs) -> f64>,
    input_values: Vec<f64>,
    real_refs: Vec<u32>,
    real_setters: Vec<fn(&mut M::Outputs, f64)>,
    real_values: Vec<f64>,
    integer_refs: Vec<u32>,
    integer_setters: Vec<fn(&mut M::Outputs, i32)>,
    integer_values: Vec<i32>,
}

impl<M: Model> Binding<M> {
    /// Resolves every input and output of `M` in `fmu` (in the table's order, which is the
    /// order of every call), failing if the FMU lacks one or declares it with another type.
    pub fn new(fmu: &FmuInstance) -> Result<Self, String> {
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
                    b.integer_setters.push(*set);
                }
                Access::RealParameter { .. } | Access::IntegerParameter { .. } => {}
            }
        }
        b.input_values = vec![0.0; b.input_refs.len()];
        b.real_values = vec![0.0; b.real_refs.len()];
        b.integer_values = vec![0; b.integer_refs.len()];
        Ok(b)
    }

    /// Sets every input of `inputs` with one fmi2SetReal.
    pub fn set_inputs(&mut self, fmu: &mut FmuInstance, inputs: &M::Inputs) -> Result<(), String> {
        for (value, get) in self.input_values.iter_mut().zip(&self.input_getters) {
            *value = get(inputs);
        }
        fmu.set_reals(&self.input_refs, &self.input_values)
    }

    /// Reads every output into `outputs` (one fmi2GetReal, then one fmi2GetInteger if the
    /// model has Integer outputs).
    pub fn read_outputs(&mut self, fmu: &mut FmuInstance, outputs: &mut M::Outputs) -> Result<(), String> {
        fmu.get_reals(&self.real_refs, &mut self.real_values)?;
        for (value, set) in self.real_values.iter().zip(&self.real_setters) {
            set(outputs, *value);
        }
        if !self.integer_refs.is_empty() {
            fmu.get_integers(&self.integer_refs, &mut self.integer_values)?;
            for (value, set) in self.integer_values.iter().zip(&self.integer_setters) {
                set(outputs, *value);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{archive_for_this_host, outputs_depend_on_inputs, HOST_PLATFORM};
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
        let kept = zip::ZipArchive::new(std::io::Cursor::new(archive_for_this_host(&path).unwrap())).unwrap();
        let _ = std::fs::remove_file(&path);
        let mut names: Vec<&str> = kept.file_names().collect();
        names.sort();
        let binary = entries.iter().find(|(n, _)| n.starts_with(&format!("binaries/{HOST_PLATFORM}/"))).unwrap().0;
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
    }
}

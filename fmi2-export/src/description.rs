//! `modelDescription.xml` from a model's variable declarations, written with `fmi-schema`.
//!
//! Two things `fmi-schema` 0.8 cannot express are patched on the serialised text, each in one
//! place below: it orders `LogCategories`/`DefaultExperiment` before `UnitDefinitions`/
//! `TypeDefinitions` (the FMI 2.0 schema's sequence is the other way round), and it drops an
//! empty `dependencies` list, which in FMI 2.0 means "depends on no input" (absent means "on
//! all"), and it writes an empty `<Derivatives/>`, which the schema rejects. Units reach the variables through declared types, since its `Real` element has no
//! `unit` attribute.

use std::collections::BTreeMap;

use fmi_schema::fmi2 as schema;
use hard_xml::XmlWrite;

use crate::{Access, Model, Quantity};

/// A GUID derived from everything the binary and the XML must agree on (identifier, version
/// and each variable's name, reference and kind), so a stale XML is caught at instantiation.
pub fn guid<M: Model>() -> String {
    let mut text = format!("{}|{}|{}", M::INFO.model_identifier, M::INFO.model_name, M::INFO.version);
    for (vr, v) in crate::numbered::<M>() {
        let kind = match v.access {
            Access::RealParameter { .. } => "rp",
            Access::IntegerParameter { .. } => "ip",
            Access::RealInput { .. } => "ri",
            Access::RealOutput { .. } => "ro",
            Access::IntegerOutput { .. } => "io",
        };
        text.push_str(&format!("|{}:{}:{}", v.name, vr, kind));
    }
    // Two FNV-1a passes with different offsets give 128 bits.
    let fnv = |offset: u64| text.bytes().fold(offset, |h, b| (h ^ b as u64).wrapping_mul(0x100000001b3));
    let (a, b) = (fnv(0xcbf29ce484222325), fnv(0x84222325cbf29ce4));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// Log categories declared in the model description, in the order of `instance::LogCategory`.
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    ("logStatusError", "Errors: misuse of the API, invalid parameters or inputs, failed steps"),
    ("logStatusWarning", "Warnings"),
    ("logAll", "Every call on an instance (its function name), for debugging"),
];

fn quantities<M: Model>() -> Vec<&'static Quantity> {
    let mut seen: BTreeMap<&str, &'static Quantity> = BTreeMap::new();
    for q in M::variables().iter().filter_map(|v| v.quantity) {
        seen.entry(q.type_name).or_insert(q);
    }
    seen.into_values().collect()
}

fn unit_definitions(qs: &[&'static Quantity]) -> schema::UnitDefinitions {
    let mut units: BTreeMap<&str, &crate::Unit> = BTreeMap::new();
    for q in qs {
        units.entry(q.unit.name).or_insert(&q.unit);
    }
    let nz = |e: i32| (e != 0).then_some(e);
    schema::UnitDefinitions {
        units: units
            .values()
            .map(|u| schema::Fmi2Unit {
                name: u.name.to_string(),
                base_unit: Some(schema::BaseUnit {
                    kg: nz(u.kg),
                    m: nz(u.m),
                    s: nz(u.s),
                    rad: nz(u.rad),
                    ..Default::default()
                }),
                display_unit: u
                    .display
                    .iter()
                    .map(|(name, factor)| schema::DisplayUnit {
                        name: name.to_string(),
                        factor: Some(*factor),
                        ..Default::default()
                    })
                    .collect(),
            })
            .collect(),
    }
}

fn type_definitions(qs: &[&'static Quantity]) -> schema::TypeDefinitions {
    schema::TypeDefinitions {
        types: qs
            .iter()
            .map(|q| schema::SimpleType {
                name: q.type_name.to_string(),
                description: None,
                elem: schema::SimpleTypeElement::Real(schema::RealAttributes {
                    quantity: Some(q.quantity.to_string()),
                    unit: Some(q.unit.name.to_string()),
                    display_unit: if q.display { q.unit.display.map(|d| d.0.to_string()) } else { None },
                    ..Default::default()
                }),
            })
            .collect(),
    }
}

fn scalar_variable<M: Model>(value_reference: u32, v: &crate::Variable<M>) -> schema::ScalarVariable {
    use schema::{Causality, Initial, Variability};
    let params = M::Params::default();
    let inputs = M::Inputs::default();
    let declared_type = v.quantity.map(|q| q.type_name.to_string());
    let real = |start: Option<f64>| {
        schema::ScalarVariableElement::Real(schema::Real {
            declared_type: declared_type.clone(),
            start,
            ..Default::default()
        })
    };
    let integer =
        |start: Option<i32>| schema::ScalarVariableElement::Integer(schema::Integer { declared_type: None, start });
    let (causality, variability, initial, elem) = match &v.access {
        Access::RealParameter { get, .. } => {
            (Causality::Parameter, Variability::Fixed, Some(Initial::Exact), real(Some(get(&params))))
        }
        Access::IntegerParameter { get, .. } => {
            (Causality::Parameter, Variability::Fixed, Some(Initial::Exact), integer(Some(get(&params))))
        }
        Access::RealInput { get, .. } => (Causality::Input, Variability::Continuous, None, real(Some(get(&inputs)))),
        Access::RealOutput { discrete, .. } => (
            Causality::Output,
            if *discrete { Variability::Discrete } else { Variability::Continuous },
            Some(Initial::Calculated),
            real(None),
        ),
        Access::IntegerOutput { .. } => {
            (Causality::Output, Variability::Discrete, Some(Initial::Calculated), integer(None))
        }
    };
    schema::ScalarVariable {
        name: v.name.to_string(),
        value_reference,
        description: Some(v.description.to_string()),
        causality,
        variability: Some(variability),
        initial,
        elem,
    }
}

/// The complete `modelDescription.xml`.
pub fn model_description_xml<M: Model>() -> String {
    let info = M::INFO;
    let vars = M::variables();
    // ModelStructure indices are 1-based positions in ModelVariables.
    let index_of = |i: usize| (i + 1) as u32;
    let inputs: Vec<u32> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.access, Access::RealInput { .. }))
        .map(|(i, _)| index_of(i))
        .collect();
    let outputs: Vec<u32> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.access, Access::RealOutput { .. } | Access::IntegerOutput { .. }))
        .map(|(i, _)| index_of(i))
        .collect();
    let output_deps = if info.outputs_depend_on_inputs { inputs.clone() } else { Vec::new() };
    let unknown = |index: u32, deps: &[u32]| schema::Fmi2VariableDependency {
        index,
        dependencies: deps.to_vec(),
        dependencies_kind: Vec::new(),
    };

    let md = schema::Fmi2ModelDescription {
        fmi_version: "2.0".into(),
        model_name: info.model_name.into(),
        guid: guid::<M>(),
        description: Some(info.description.into()),
        author: Some(info.author.into()),
        version: Some(info.version.into()),
        generation_tool: Some(format!("fmi2-export {}", env!("CARGO_PKG_VERSION"))),
        variable_naming_convention: Some("flat".into()),
        number_of_event_indicators: Some(0),
        co_simulation: Some(schema::CoSimulation {
            model_identifier: info.model_identifier.into(),
            needs_execution_tool: Some(false),
            can_handle_variable_communication_step_size: Some(info.can_handle_variable_communication_step_size),
            can_interpolate_inputs: Some(false),
            max_output_derivative_order: Some(0),
            can_run_asynchronuously: Some(false),
            can_be_instantiated_only_once_per_process: Some(false),
            can_not_use_memory_management_functions: Some(true),
            can_get_and_set_fmu_state: Some(true),
            can_serialize_fmu_state: Some(true),
            provides_directional_derivative: Some(false),
            ..Default::default()
        }),
        log_categories: Some(schema::LogCategories {
            categories: LOG_CATEGORIES
                .iter()
                .map(|(name, description)| schema::Category {
                    name: name.to_string(),
                    description: Some(description.to_string()),
                })
                .collect(),
        }),
        default_experiment: Some(schema::DefaultExperiment {
            start_time: Some(info.default_start),
            stop_time: Some(info.default_stop),
            step_size: Some(info.default_step),
            tolerance: None,
        }),
        model_variables: schema::ModelVariables {
            variables: crate::numbered::<M>().map(|(vr, v)| scalar_variable(vr, v)).collect(),
        },
        model_structure: schema::ModelStructure {
            outputs: schema::Outputs { unknowns: outputs.iter().map(|&i| unknown(i, &output_deps)).collect() },
            derivatives: schema::Derivatives::default(),
            // Outputs are calculated in initialisation mode; dependencies absent = on all
            // inputs and exact parameters, which is true.
            initial_unknowns: schema::InitialUnknowns { unknowns: outputs.iter().map(|&i| unknown(i, &[])).collect() },
        },
        ..Default::default()
    };
    let mut xml = md.to_string().expect("the model description serialises");

    // Patch 1: the schema's element order.
    let qs = quantities::<M>();
    let units = unit_definitions(&qs).to_string().expect("units serialise");
    let types = type_definitions(&qs).to_string().expect("types serialise");
    let at = xml.find("<LogCategories").expect("log categories are present");
    xml.insert_str(at, &format!("{units}{types}"));

    // Patch 2: outputs without feedthrough depend on no input.
    if !info.outputs_depend_on_inputs {
        let (head, tail) = xml.split_at(xml.find("<Outputs>").expect("outputs present"));
        let end = tail.find("</Outputs>").expect("outputs closed");
        let patched = tail[..end].replace("\"/>", "\" dependencies=\"\"/>");
        xml = format!("{head}{patched}{}", &tail[end..]);
    }
    // Patch 3: a co-simulation FMU has no continuous states, and the schema does not allow an
    // empty <Derivatives/> (its Unknown is required).
    let xml = xml.replace("<Derivatives/>", "").replace("><", ">\n<");
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{xml}\n")
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// `documentation/index.html`: the model's own text (`ModelInfo::documentation_html`) followed
/// by a table of every variable, generated from the same declarations as the XML.
pub fn documentation_html<M: Model>() -> String {
    let intro_html = M::INFO.documentation_html;
    let info = M::INFO;
    let params = M::Params::default();
    let inputs = M::Inputs::default();
    let mut rows = String::new();
    for (vr, v) in crate::numbered::<M>() {
        let (causality, start) = match &v.access {
            Access::RealParameter { get, .. } => ("parameter", get(&params).to_string()),
            Access::IntegerParameter { get, .. } => ("parameter", get(&params).to_string()),
            Access::RealInput { get, .. } => ("input", get(&inputs).to_string()),
            Access::RealOutput { .. } | Access::IntegerOutput { .. } => ("output", String::new()),
        };
        let kind = if v.is_real() { "Real" } else { "Integer" };
        let unit = v.quantity.map_or(String::new(), |q| match (q.display, q.unit.display) {
            (true, Some((d, _))) => format!("{} (shown in {d})", q.unit.name),
            _ => q.unit.name.to_string(),
        });
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{causality}</td><td>{kind}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name), vr, escape(&unit), escape(&start), escape(v.description)
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{name}</title>\n<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:.2em .5em;text-align:left;vertical-align:top}}</style></head>\n<body><h1>{name}</h1>\n<p>{desc}</p>\n{intro_html}\n<h2>Variables</h2>\n<table><tr><th>name</th><th>value reference</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>\n{rows}</table>\n<h2>Co-simulation</h2><p>FMI 2.0 co-simulation; default experiment {start}–{stop} s with a step of {step} s. canHandleVariableCommunicationStepSize = {var}, canGetAndSetFMUstate = true, canSerializeFMUstate = true, canBeInstantiatedOnlyOncePerProcess = false. GUID {guid}.</p>\n</body></html>\n",
        name = escape(info.model_name),
        desc = escape(info.description),
        start = info.default_start,
        stop = info.default_stop,
        step = info.default_step,
        var = info.can_handle_variable_communication_step_size,
        guid = guid::<M>(),
    )
}

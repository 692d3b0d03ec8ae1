//! FMI 2.0 `modelDescription.xml` from a model's variable declarations, written with
//! `fmi-schema`.
//!
//! What `fmi-schema` 0.8 cannot express is patched on the serialised text, each in one place
//! below: it orders `LogCategories`/`DefaultExperiment` before `UnitDefinitions`/
//! `TypeDefinitions` (the FMI 2.0 schema's sequence is the other way round); its Enumeration
//! elements carry neither items nor attributes; it drops an empty `dependencies` list, which in
//! FMI 2.0 means "depends on no input" (absent means "on all"); and it writes an empty
//! `<Derivatives/>`, which the schema rejects. Units reach the variables through declared
//! types, since its `Real` element has no `unit` attribute.

use std::collections::BTreeMap;

use fmi_schema::fmi2 as schema;
use hard_xml::XmlWrite;

use crate::{token as guid, xml_escape, Access, Model, Quantity};

pub(crate) fn quantities<M: Model>() -> Vec<&'static Quantity> {
    let mut seen: BTreeMap<&str, &'static Quantity> = BTreeMap::new();
    for q in M::variables().iter().filter_map(|v| v.quantity) {
        seen.entry(q.type_name).or_insert(q);
    }
    seen.into_values().collect()
}

/// The units of the declared types, each once, by name.
pub(crate) fn units(qs: &[&'static Quantity]) -> Vec<&'static crate::Unit> {
    let mut units: BTreeMap<&str, &'static crate::Unit> = BTreeMap::new();
    for q in qs {
        units.entry(q.unit.name).or_insert(&q.unit);
    }
    units.into_values().collect()
}

/// What both versions' model descriptions say alike, set on `$md` (either version's
/// fmi-schema type, whose fields have the same names): the model's name, description, author
/// and version, the generating tool, the flat naming convention, the log categories and the
/// default experiment.
macro_rules! common_description {
    ($schema:ident, $md:ident, $info:expr) => {{
        let info: &$crate::ModelInfo = $info;
        $md.model_name = info.model_name.into();
        $md.description = Some(info.description.into());
        $md.author = Some(info.author.into());
        $md.version = Some(info.version.into());
        $md.generation_tool = Some(format!("fmu-export {}", env!("CARGO_PKG_VERSION")));
        $md.variable_naming_convention = Some("flat".into());
        $md.log_categories = Some($schema::LogCategories {
            categories: $crate::LOG_CATEGORIES
                .iter()
                .map(|(name, description)| {
                    // FMI 3.0's categories have annotations too; FMI 2.0's have nothing more.
                    #[allow(clippy::needless_update)]
                    $schema::Category {
                        name: name.to_string(),
                        description: Some(description.to_string()),
                        ..Default::default()
                    }
                })
                .collect(),
        });
        $md.default_experiment = Some($schema::DefaultExperiment {
            start_time: Some(info.default_start),
            stop_time: Some(info.default_stop),
            step_size: Some(info.default_step),
            ..Default::default()
        });
    }};
}
pub(crate) use common_description;

/// `UnitDefinitions` in either version's schema types, whose fields have the same names.
macro_rules! unit_definitions {
    ($schema:ident, $unit:ident { $($extra:tt)* }, $qs:expr) => {{
        let nz = |e: i32| (e != 0).then_some(e);
        $schema::UnitDefinitions {
            units: $crate::fmi2::description::units($qs)
                .into_iter()
                .map(|u| $schema::$unit {
                    name: u.name.to_string(),
                    base_unit: Some($schema::BaseUnit {
                        kg: nz(u.kg),
                        m: nz(u.m),
                        s: nz(u.s),
                        rad: nz(u.rad),
                        ..Default::default()
                    }),
                    display_unit: u
                        .display
                        .iter()
                        .map(|(name, factor)| $schema::DisplayUnit {
                            name: name.to_string(),
                            factor: Some(*factor),
                            ..Default::default()
                        })
                        .collect(),
                    $($extra)*
                })
                .collect(),
        }
    }};
}
pub(crate) use unit_definitions;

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
    // An Enumeration is written as an Integer with its declaredType and renamed in
    // `model_description_xml` (fmi-schema's Enumeration element has no attributes).
    let integer = |start: Option<i32>, declared_type: Option<&str>| {
        schema::ScalarVariableElement::Integer(schema::Integer {
            declared_type: declared_type.map(str::to_string),
            start,
        })
    };
    let parameter = (Causality::Parameter, Variability::Fixed, Some(Initial::Exact));
    let (causality, variability, initial, elem) = match &v.access {
        Access::RealParameter { get, .. } => (parameter.0, parameter.1, parameter.2, real(Some(get(&params)))),
        Access::IntegerParameter { get, .. } => {
            (parameter.0, parameter.1, parameter.2, integer(Some(get(&params)), None))
        }
        Access::UInt64Parameter { get, .. } => {
            let start = i32::try_from(get(&params)).unwrap_or(i32::MAX);
            (parameter.0, parameter.1, parameter.2, integer(Some(start), None))
        }
        Access::EnumerationParameter { get, enumeration, .. } => {
            let start = i32::try_from(get(&params)).unwrap_or(0);
            (parameter.0, parameter.1, parameter.2, integer(Some(start), Some(enumeration.type_name)))
        }
        Access::RealInput { get, .. } => (Causality::Input, Variability::Continuous, None, real(Some(get(&inputs)))),
        Access::RealOutput { discrete, .. } => (
            Causality::Output,
            if *discrete { Variability::Discrete } else { Variability::Continuous },
            Some(Initial::Calculated),
            real(None),
        ),
        Access::IntegerOutput { .. } | Access::BooleanOutput { .. } => {
            (Causality::Output, Variability::Discrete, Some(Initial::Calculated), integer(None, None))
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

/// The name of the Integer view of Enumeration parameter `name` (FMI 2.0 only).
pub fn integer_view_name(name: &str) -> String {
    format!("{name}_index")
}

/// An Enumeration parameter once more as an Integer with the same value reference: FMI 2.0
/// counts Integer and Enumeration as one base type, so the two are alias variables, and tools
/// that read no FMI 2.0 Enumeration (libcosim 0.11 ignores them, and so cannot set the mode at
/// all) can set the index. FMI 3.0 tools all read Enumerations: no view there.
///
/// An alias set holds at most one variable with a start value, and at most one that a master
/// may set (FMI 2.0.4 §2.2.7): the Enumeration is the parameter, and the view is a calculated
/// parameter without a start, in InitialUnknowns with the Enumeration as its one dependency.
/// Setting the view's value reference sets the parameter, as for any alias.
fn integer_view<M: Model>(value_reference: u32, v: &crate::Variable<M>) -> Option<schema::ScalarVariable> {
    let Access::EnumerationParameter { enumeration, .. } = &v.access else { return None };
    Some(schema::ScalarVariable {
        name: integer_view_name(v.name),
        value_reference,
        description: Some(format!(
            "`{}` as an Integer (the same variable, its {} by index: {}), for FMI 2.0 tools that do not read \
                Enumerations",
            v.name,
            enumeration.description,
            enumeration.items().map(|(i, n, _)| format!("{i} {n}")).collect::<Vec<_>>().join(", ")
        )),
        causality: schema::Causality::CalculatedParameter,
        variability: Some(schema::Variability::Fixed),
        initial: Some(schema::Initial::Calculated),
        elem: schema::ScalarVariableElement::Integer(schema::Integer { declared_type: None, start: None }),
    })
}

/// The enumeration types of the model's choice parameters, each once, by type name.
pub(crate) fn enumerations<M: Model>() -> Vec<crate::Enumeration> {
    let mut seen: BTreeMap<&str, crate::Enumeration> = BTreeMap::new();
    for v in M::variables() {
        if let Access::EnumerationParameter { enumeration, .. } = v.access {
            seen.entry(enumeration.type_name).or_insert(enumeration);
        }
    }
    seen.into_values().collect()
}

/// `<Item …/>` of each item, for both versions (the same element and attributes).
pub(crate) fn items_xml(e: &crate::Enumeration) -> String {
    e.items()
        .map(|(value, name, description)| {
            format!(
                "<Item name=\"{}\" value=\"{value}\" description=\"{}\"/>",
                xml_escape(name),
                xml_escape(description)
            )
        })
        .collect()
}

/// The complete `modelDescription.xml`: what fmi-schema writes, then the patches it needs.
pub fn model_description_xml<M: Model>() -> String {
    let info = M::INFO;
    let mut md = schema::Fmi2ModelDescription {
        fmi_version: "2.0".into(),
        guid: guid::<M>(),
        number_of_event_indicators: Some(0),
        co_simulation: Some(co_simulation(&info)),
        model_variables: schema::ModelVariables {
            // The Integer views of the enumerations go last, so the positions ModelStructure
            // refers to stay those of the table.
            variables: crate::numbered::<M>()
                .map(|(vr, v)| scalar_variable(vr, v))
                .chain(crate::numbered::<M>().filter_map(|(vr, v)| integer_view(vr, v)))
                .collect(),
        },
        model_structure: model_structure::<M>(),
        ..Default::default()
    };
    common_description!(schema, md, &info);
    patched::<M>(md.to_string().expect("the model description serialises"))
}

/// What the co-simulation FMU can do.
fn co_simulation(info: &crate::ModelInfo) -> schema::CoSimulation {
    schema::CoSimulation {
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
    }
}

/// The outputs and what they depend on, in step mode and in initialisation mode.
fn model_structure<M: Model>() -> schema::ModelStructure {
    let vars = M::variables();
    // ModelStructure indices are 1-based positions in ModelVariables.
    let index_of = |i: usize| (i + 1) as u32;
    let positions = |keep: fn(&crate::Variable<M>) -> bool| -> Vec<u32> {
        vars.iter().enumerate().filter(|(_, v)| keep(v)).map(|(i, _)| index_of(i)).collect()
    };
    let inputs = positions(|v| matches!(v.access, Access::RealInput { .. }));
    let outputs = positions(|v| v.causality() == "output");
    let unknown = |index: u32, deps: &[u32]| schema::Fmi2VariableDependency {
        index,
        dependencies: deps.to_vec(),
        dependencies_kind: Vec::new(),
    };
    // Without feedthrough the outputs depend on no input, and in initialisation mode on the
    // parameters alone. With it, dependencies absent = on all inputs and exact parameters,
    // which is true.
    let (output_deps, initial_deps) = if M::INFO.outputs_depend_on_inputs {
        (inputs, Vec::new())
    } else {
        (Vec::new(), positions(|v| v.causality() == "parameter"))
    };
    // Each Integer view (after the table, in its order) is calculated from its Enumeration.
    let views = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.access, Access::EnumerationParameter { .. }))
        .enumerate()
        .map(|(k, (i, _))| unknown(index_of(vars.len() + k), &[index_of(i)]));
    schema::ModelStructure {
        outputs: schema::Outputs { unknowns: outputs.iter().map(|&i| unknown(i, &output_deps)).collect() },
        derivatives: schema::Derivatives::default(),
        initial_unknowns: schema::InitialUnknowns {
            unknowns: outputs.iter().map(|&i| unknown(i, &initial_deps)).chain(views).collect(),
        },
    }
}

/// `xml` with `dependencies=""` on each `<Unknown …/>` of `section` that has no dependencies
/// attribute (fmi-schema drops an empty list).
fn empty_dependencies_written(xml: &str, section: &str) -> String {
    let Some(start) = xml.find(&format!("<{section}>")) else { return xml.to_string() };
    let end = start + xml[start..].find(&format!("</{section}>")).expect("a section is closed");
    let body: Vec<String> = xml[start..end]
        .split_inclusive("/>")
        .map(|unknown| match unknown.contains("dependencies=") {
            true => unknown.to_string(),
            false => unknown.replacen("\"/>", "\" dependencies=\"\"/>", 1),
        })
        .collect();
    format!("{}{}{}", &xml[..start], body.concat(), &xml[end..])
}

/// fmi-schema's serialisation made a valid FMI 2.0 model description.
fn patched<M: Model>(mut xml: String) -> String {
    // Patch 1: the schema's element order.
    let qs = quantities::<M>();
    let units = unit_definitions!(schema, Fmi2Unit {}, &qs).to_string().expect("units serialise");
    let mut types = type_definitions(&qs).to_string().expect("types serialise");
    // Patch 1b: fmi-schema's Enumeration has neither items nor attributes: the enumeration
    // types are written here, and each Enumeration variable, serialised as an Integer with its
    // declaredType, is renamed (the two elements take the same attributes).
    for e in enumerations::<M>() {
        let simple_type = format!(
            "<SimpleType name=\"{}\" description=\"{}\"><Enumeration>{}</Enumeration></SimpleType>",
            xml_escape(e.type_name),
            xml_escape(e.description),
            items_xml(&e)
        );
        types.insert_str(types.rfind("</TypeDefinitions>").expect("types closed"), &simple_type);
        let integer = format!("<Integer declaredType=\"{}\"", e.type_name);
        xml = xml.replace(&integer, &format!("<Enumeration declaredType=\"{}\"", e.type_name));
    }
    let at = xml.find("<LogCategories").expect("log categories are present");
    xml.insert_str(at, &format!("{units}{types}"));

    // Patch 2: without feedthrough the outputs depend on no input, and in initialisation mode
    // on the parameters alone (on nothing, for a model without parameters): an empty list is
    // written `dependencies=""`, never left out (which would mean "on every known").
    if !M::INFO.outputs_depend_on_inputs {
        for section in ["Outputs", "InitialUnknowns"] {
            xml = empty_dependencies_written(&xml, section);
        }
    }
    // Patch 3: a co-simulation FMU has no continuous states, and the schema does not allow an
    // empty <Derivatives/> (its Unknown is required).
    let xml = xml.replace("<Derivatives/>", "").replace("><", ">\n<");
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{xml}\n")
}

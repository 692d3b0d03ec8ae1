//! FMI 3.0 `modelDescription.xml` from the same declarations as FMI 2.0, written with
//! `fmi-schema`.
//!
//! What `fmi-schema` 0.8 cannot express is patched on the serialised text, in one place below:
//! it has no Enumeration variable, so each is written as an Int64 with its declaredType (the
//! two elements take the same attributes here) and renamed. Units reach the variables through
//! declared types (`Float64Type`), since its `Float64` element has no `unit` attribute.

use fmi_schema::fmi3 as schema;
use fmi_schema::utils::AttrList;

use crate::fmi2::description::{common_description, enumerations, quantities, unit_definitions};
use crate::{token, xml_escape, Access, Model};

/// The value reference of `time`, the independent variable FMI 3.0 requires to be declared.
/// It sits far above the model's own variables, which are at most
/// [`MAX_VALUE_REFERENCE`](crate::MAX_VALUE_REFERENCE).
pub const TIME_VALUE_REFERENCE: u32 = 1_000_000;

fn type_definitions<M: Model>(qs: &[&'static crate::Quantity]) -> schema::TypeDefinitions {
    let floats = qs.iter().map(|q| {
        schema::TypeDefinition::Float64(schema::Float64Type {
            name: q.type_name.to_string(),
            quantity: Some(q.quantity.to_string()),
            unit: Some(q.unit.name.to_string()),
            display_unit: if q.display { q.unit.display.map(|d| d.0.to_string()) } else { None },
            ..Default::default()
        })
    });
    let enums = enumerations::<M>().into_iter().map(|e| {
        schema::TypeDefinition::Enumeration(schema::EnumerationType {
            name: e.type_name.to_string(),
            // No description on the type: the variable's says what it is, and fmpy up to 0.3.20
            // cannot read an EnumerationType that has one.
            description: None,
            annotations: None,
            quantity: None,
            items: e
                .items()
                .map(|(value, name, description)| schema::EnumerationItem {
                    name: name.to_string(),
                    value,
                    description: Some(description.to_string()),
                    annotations: None,
                })
                .collect(),
        })
    });
    schema::TypeDefinitions { type_definitions: floats.chain(enums).collect() }
}

fn variable<M: Model>(vr: u32, v: &crate::Variable<M>) -> schema::Variable {
    use schema::{Causality, Initial, Variability};
    let params = M::Params::default();
    let inputs = M::Inputs::default();
    let name = v.name.to_string();
    let description = Some(v.description.to_string());
    let declared_type = v.quantity.map(|q| q.type_name.to_string());
    let float = |causality, variability, start: Option<f64>, initial| {
        let mut f = schema::FmiFloat64::new(
            name.clone(),
            vr,
            description.clone(),
            causality,
            variability,
            start.map(|s| vec![s]),
            initial,
        );
        f.declared_type = declared_type.clone();
        schema::Variable::Float64(f)
    };
    let fixed = (Causality::Parameter, Variability::Fixed, Some(Initial::Exact));
    let output = (Causality::Output, Variability::Discrete, Some(Initial::Calculated));
    // A fixed parameter of schema type `$t` (variant `$variant`), started at its default.
    macro_rules! fixed_parameter {
        ($variant:ident, $t:ident, $start:expr) => {
            schema::Variable::$variant(schema::$t::new(
                name,
                vr,
                description,
                fixed.0,
                fixed.1,
                Some(vec![$start]),
                fixed.2,
            ))
        };
    }
    match &v.access {
        Access::RealParameter { get, .. } => float(fixed.0, fixed.1, Some(get(&params)), fixed.2),
        Access::RealInput { get, .. } => float(Causality::Input, Variability::Continuous, Some(get(&inputs)), None),
        Access::RealOutput { discrete, .. } => {
            let variability = if *discrete { Variability::Discrete } else { Variability::Continuous };
            float(Causality::Output, variability, None, Some(Initial::Calculated))
        }
        Access::IntegerParameter { get, .. } => fixed_parameter!(Int32, FmiInt32, get(&params)),
        Access::UInt64Parameter { get, .. } => fixed_parameter!(UInt64, FmiUInt64, get(&params)),
        Access::EnumerationParameter { get, enumeration, .. } => {
            // Written as an Int64 and renamed in `model_description_xml`.
            let mut e =
                schema::FmiInt64::new(name, vr, description, fixed.0, fixed.1, Some(vec![get(&params)]), fixed.2);
            e.declared_type = Some(enumeration.type_name.to_string());
            schema::Variable::Int64(e)
        }
        // Counts and flags are calculated at each sample (discrete).
        Access::IntegerOutput { .. } => {
            schema::Variable::Int32(schema::FmiInt32::new(name, vr, description, output.0, output.1, None, output.2))
        }
        Access::BooleanOutput { .. } => schema::Variable::Boolean(schema::FmiBoolean::new(
            name,
            vr,
            description,
            output.0,
            output.1,
            None,
            output.2,
        )),
    }
}

/// The complete FMI 3.0 `modelDescription.xml`: what fmi-schema writes, with its Enumerations
/// patched.
pub fn model_description_xml<M: Model>() -> String {
    let info = M::INFO;
    // `time` is declared with the unit of seconds.
    let mut qs = quantities::<M>();
    if !qs.iter().any(|q| q.type_name == crate::units::TIME.type_name) {
        qs.push(&crate::units::TIME);
    }
    let mut md = schema::Fmi3ModelDescription {
        fmi_version: "3.0".into(),
        instantiation_token: token::<M>(),
        co_simulation: Some(co_simulation(&info)),
        unit_definitions: Some(unit_definitions!(schema, Fmi3Unit { annotations: None }, &qs)),
        type_definitions: Some(type_definitions::<M>(&qs)),
        model_variables: schema::ModelVariables { variables: variables::<M>() },
        model_structure: schema::ModelStructure { unknowns: unknowns::<M>() },
        ..Default::default()
    };
    common_description!(schema, md, &info);
    let mut xml = fmi_schema::serialize(&md, true).expect("the model description serialises");
    // The patch: Enumeration variables (see the module's text).
    for (_, v) in crate::numbered::<M>() {
        if let Access::EnumerationParameter { .. } = v.access {
            let int64 = format!("<Int64 name=\"{}\" ", xml_escape(v.name));
            xml = xml.replacen(&int64, &format!("<Enumeration name=\"{}\" ", xml_escape(v.name)), 1);
        }
    }
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{}\n", xml.replace("><", ">\n<"))
}

/// What the co-simulation FMU can do.
fn co_simulation(info: &crate::ModelInfo) -> schema::Fmi3CoSimulation {
    schema::Fmi3CoSimulation {
        model_identifier: info.model_identifier.into(),
        needs_execution_tool: Some(false),
        can_be_instantiated_only_once_per_process: Some(false),
        can_get_and_set_fmu_state: Some(true),
        can_serialize_fmu_state: Some(true),
        provides_directional_derivatives: Some(false),
        provides_adjoint_derivatives: Some(false),
        can_handle_variable_communication_step_size: Some(info.can_handle_variable_communication_step_size),
        max_output_derivative_order: Some(0),
        provides_intermediate_update: Some(false),
        might_return_early_from_do_step: Some(false),
        has_event_mode: Some(false),
        ..Default::default()
    }
}

/// `time`, then the model's variables.
fn variables<M: Model>() -> Vec<schema::Variable> {
    let time = schema::FmiFloat64::new(
        "time".into(),
        TIME_VALUE_REFERENCE,
        Some("Simulation time".into()),
        schema::Causality::Independent,
        schema::Variability::Continuous,
        None,
        None,
    );
    let mut variables = vec![schema::Variable::Float64(schema::FmiFloat64 {
        declared_type: Some(crate::units::TIME.type_name.into()),
        ..time
    })];
    variables.extend(crate::numbered::<M>().map(|(vr, v)| variable(vr, v)));
    variables
}

/// The outputs and what they depend on, in Step Mode and in Initialization Mode.
fn unknowns<M: Model>() -> Vec<schema::VariableDependency> {
    let numbered: Vec<_> = crate::numbered::<M>().collect();
    let inputs: Vec<u32> =
        numbered.iter().filter(|(_, v)| matches!(v.access, Access::RealInput { .. })).map(|(vr, _)| *vr).collect();
    let outputs: Vec<u32> = numbered.iter().filter(|(_, v)| v.causality() == "output").map(|(vr, _)| *vr).collect();
    // In FMI 3.0 dependencies are value references; an empty list is "on no input".
    let output_deps = if M::INFO.outputs_depend_on_inputs { inputs } else { Vec::new() };
    let unknown = |vr: u32, deps: Option<Vec<u32>>| schema::Fmi3Unknown {
        value_reference: vr,
        dependencies: deps.map(AttrList),
        ..Default::default()
    };
    // In Initialization Mode, without feedthrough, the outputs depend on the parameters alone.
    // With it, dependencies absent = on all inputs and exact parameters, which is true.
    let initial_deps = (!M::INFO.outputs_depend_on_inputs).then(|| {
        numbered.iter().filter(|(_, v)| v.causality() == "parameter").map(|(vr, _)| *vr).collect::<Vec<u32>>()
    });
    let mut unknowns: Vec<schema::VariableDependency> =
        outputs.iter().map(|&vr| schema::VariableDependency::Output(unknown(vr, Some(output_deps.clone())))).collect();
    unknowns.extend(
        outputs.iter().map(|&vr| schema::VariableDependency::InitialUnknown(unknown(vr, initial_deps.clone()))),
    );
    unknowns
}

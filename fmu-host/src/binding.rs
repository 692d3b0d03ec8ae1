//! [`Binding`]: the inputs and outputs of a model crate's structs moved through an FMU by the
//! model's own declaration table, the parameters included.

use fmu_export::{Access, Model};

use crate::{FmiVersion, FmuInstance, FmuLibrary, HostError, Kind, Value};

/// The index of the choice `text` of the parameter `parameter` of model crate `M` (a name or
/// an index, as every choice is written), from its declaration table: what a model calls its
/// choices is the model's to say.
pub fn named_by<M: Model>(parameter: &str, text: &str) -> Result<i64, HostError> {
    fmu_export::parse_named::<M>(parameter, text).map(i64::from).map_err(|e| HostError::Variable(e.to_string()))
}

/// An FMU bound to the Rust structs of the model crate `M` it was built from: the parameters,
/// inputs, Real outputs and Integer and Boolean outputs of `M`'s declaration table, resolved once
/// to the FMU's value references, with buffers sized once, so a step moves whole structs and
/// allocates nothing. Resolved from the library, it serves every instance of it.
#[derive(Clone)]
pub struct Binding<M: Model> {
    /// Each parameter: where it is in the FMU, and how its value is read from `M::Params`.
    parameters: Vec<(u32, Kind, &'static str, ParameterGetter<M>)>,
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

// Function pointers only: a derive would ask `M: Clone` of the model.
impl<M: Model> Clone for IntegerSetter<M> {
    fn clone(&self) -> Self {
        match self {
            Self::Count(f) => Self::Count(*f),
            Self::Flag(f) => Self::Flag(*f),
        }
    }
}

/// How a parameter's value is read from the model's parameter struct, by its declared type.
enum ParameterGetter<M: Model> {
    Real(fn(&M::Params) -> f64),
    Integer(fn(&M::Params) -> i32),
    UInt64(fn(&M::Params) -> u64),
    Choice(fn(&M::Params) -> i64),
}

impl<M: Model> Clone for ParameterGetter<M> {
    fn clone(&self) -> Self {
        match self {
            Self::Real(f) => Self::Real(*f),
            Self::Integer(f) => Self::Integer(*f),
            Self::UInt64(f) => Self::UInt64(*f),
            Self::Choice(f) => Self::Choice(*f),
        }
    }
}

impl<M: Model> Binding<M> {
    /// Resolves every variable of `M` in `library` (in the table's order, which is the order
    /// of every call), failing if the FMU lacks one or declares it with another type.
    pub fn new(library: &FmuLibrary) -> Result<Self, HostError> {
        let v3 = library.version() == FmiVersion::V3;
        let reference = |name: &str, kind: Kind| library.reference(name, kind);
        let mut b = Binding {
            parameters: Vec::new(),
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
                    b.input_refs.push(reference(v.name, Kind::Real)?);
                    b.input_getters.push(*get);
                }
                Access::RealOutput { set, .. } => {
                    b.real_refs.push(reference(v.name, Kind::Real)?);
                    b.real_setters.push(*set);
                }
                Access::IntegerOutput { set, .. } => {
                    b.integer_refs.push(reference(v.name, Kind::Integer)?);
                    b.integer_setters.push(IntegerSetter::Count(*set));
                }
                Access::BooleanOutput { set, .. } if v3 => {
                    b.boolean_refs.push(reference(v.name, Kind::Boolean)?);
                    b.boolean_setters.push(*set);
                }
                Access::BooleanOutput { set, .. } => {
                    b.integer_refs.push(reference(v.name, Kind::Integer)?);
                    b.integer_setters.push(IntegerSetter::Flag(*set));
                }
                Access::RealParameter { get, .. } => b.parameter(library, v.name, ParameterGetter::Real(*get))?,
                Access::IntegerParameter { get, .. } => b.parameter(library, v.name, ParameterGetter::Integer(*get))?,
                Access::UInt64Parameter { get, .. } => b.parameter(library, v.name, ParameterGetter::UInt64(*get))?,
                Access::EnumerationParameter { get, .. } => {
                    b.parameter(library, v.name, ParameterGetter::Choice(*get))?
                }
            }
        }
        b.input_values = vec![0.0; b.input_refs.len()];
        b.real_values = vec![0.0; b.real_refs.len()];
        b.integer_values = vec![0; b.integer_refs.len()];
        b.boolean_values = vec![false; b.boolean_refs.len()];
        Ok(b)
    }

    fn parameter(
        &mut self,
        library: &FmuLibrary,
        name: &'static str,
        get: ParameterGetter<M>,
    ) -> Result<(), HostError> {
        let (vr, kind) = library.variable(name)?;
        self.parameters.push((vr, kind, name, get));
        Ok(())
    }

    /// Sets every parameter of `params` on `fmu` (before its initialisation), each converted to
    /// the type the FMU declares.
    pub fn set_parameters(&self, fmu: &mut FmuInstance, params: &M::Params) -> Result<(), HostError> {
        for (vr, kind, name, get) in &self.parameters {
            let value = match get {
                ParameterGetter::Real(get) => Value::Real(get(params)),
                ParameterGetter::Integer(get) => Value::Integer(get(params).into()),
                ParameterGetter::UInt64(get) => Value::UInt64(get(params)),
                ParameterGetter::Choice(get) => Value::Integer(get(params)),
            };
            fmu.set_at(*vr, *kind, name, value)?;
        }
        Ok(())
    }

    /// Sets every input of `inputs` with one set call.
    pub fn set_inputs(&mut self, fmu: &mut FmuInstance, inputs: &M::Inputs) -> Result<(), HostError> {
        for (value, get) in self.input_values.iter_mut().zip(&self.input_getters) {
            *value = get(inputs);
        }
        fmu.set_reals(&self.input_refs, &self.input_values)
    }

    /// Reads every output into `outputs`: one get of the Reals, then one of the Integers and
    /// one of the Booleans if the model has such outputs.
    pub fn read_outputs(&mut self, fmu: &mut FmuInstance, outputs: &mut M::Outputs) -> Result<(), HostError> {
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

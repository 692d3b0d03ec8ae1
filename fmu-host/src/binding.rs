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

/// The inputs and outputs of the model crate `M`'s declaration table, in the table's order, as
/// the accessors that move them between `M`'s structs and flat value arrays, each with its value
/// reference, and the arrays sized once: what a host needs to move whole structs through an
/// instance with one call a type. [`Binding`] resolves them in an FMU; a caller that drives an
/// `fmu_export` instance directly resolves them to the table's own positions.
pub struct Ports<M: Model> {
    input_refs: Vec<u32>,
    input_getters: Vec<fn(&M::Inputs) -> f64>,
    input_values: Vec<f64>,
    real_refs: Vec<u32>,
    real_setters: Vec<fn(&mut M::Outputs, f64)>,
    real_values: Vec<f64>,
    /// The Integer outputs, and with `flags_as_integers` (FMI 2.0) the flags too (Integers
    /// there, 1 or 0): one call.
    integer_refs: Vec<u32>,
    integer_setters: Vec<IntegerSetter<M>>,
    integer_values: Vec<i32>,
    /// FMI 3.0's Boolean outputs.
    boolean_refs: Vec<u32>,
    boolean_setters: Vec<fn(&mut M::Outputs, bool)>,
    boolean_values: Vec<bool>,
}

// Function pointers and numbers only: a derive would ask `M: Clone` of the model.
impl<M: Model> Clone for Ports<M> {
    fn clone(&self) -> Self {
        Self {
            input_refs: self.input_refs.clone(),
            input_getters: self.input_getters.clone(),
            input_values: self.input_values.clone(),
            real_refs: self.real_refs.clone(),
            real_setters: self.real_setters.clone(),
            real_values: self.real_values.clone(),
            integer_refs: self.integer_refs.clone(),
            integer_setters: self.integer_setters.clone(),
            integer_values: self.integer_values.clone(),
            boolean_refs: self.boolean_refs.clone(),
            boolean_setters: self.boolean_setters.clone(),
            boolean_values: self.boolean_values.clone(),
        }
    }
}

impl<M: Model> Ports<M> {
    /// Resolves each input and output of `M`'s table with `reference` (its name and the kind it
    /// is read as); Boolean outputs are read as Integers with `flags_as_integers`.
    pub fn resolve<E>(
        flags_as_integers: bool,
        mut reference: impl FnMut(&'static str, Kind) -> Result<u32, E>,
    ) -> Result<Self, E> {
        let mut ports = Ports {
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
                    ports.input_refs.push(reference(v.name, Kind::Real)?);
                    ports.input_getters.push(*get);
                }
                Access::RealOutput { set, .. } => {
                    ports.real_refs.push(reference(v.name, Kind::Real)?);
                    ports.real_setters.push(*set);
                }
                Access::IntegerOutput { set, .. } => {
                    ports.integer_refs.push(reference(v.name, Kind::Integer)?);
                    ports.integer_setters.push(IntegerSetter::Count(*set));
                }
                Access::BooleanOutput { set, .. } if flags_as_integers => {
                    ports.integer_refs.push(reference(v.name, Kind::Integer)?);
                    ports.integer_setters.push(IntegerSetter::Flag(*set));
                }
                Access::BooleanOutput { set, .. } => {
                    ports.boolean_refs.push(reference(v.name, Kind::Boolean)?);
                    ports.boolean_setters.push(*set);
                }
                _ => {}
            }
        }
        ports.input_values = vec![0.0; ports.input_refs.len()];
        ports.real_values = vec![0.0; ports.real_refs.len()];
        ports.integer_values = vec![0; ports.integer_refs.len()];
        ports.boolean_values = vec![false; ports.boolean_refs.len()];
        Ok(ports)
    }

    /// The inputs of `inputs` as one set call takes them: the value references and the values.
    pub fn gather_inputs(&mut self, inputs: &M::Inputs) -> (&[u32], &[f64]) {
        for (value, get) in self.input_values.iter_mut().zip(&self.input_getters) {
            *value = get(inputs);
        }
        (&self.input_refs, &self.input_values)
    }

    /// The Real outputs' value references and the buffer one get call fills, for
    /// [`Ports::scatter_reals`].
    pub fn reals(&mut self) -> (&[u32], &mut [f64]) {
        (&self.real_refs, &mut self.real_values)
    }

    /// The Integer outputs (and flags, see [`Ports::resolve`]) as [`Ports::reals`]; empty if the
    /// model has none.
    pub fn integers(&mut self) -> (&[u32], &mut [i32]) {
        (&self.integer_refs, &mut self.integer_values)
    }

    /// The Boolean outputs as [`Ports::reals`]; empty unless they are read as Booleans.
    pub fn booleans(&mut self) -> (&[u32], &mut [bool]) {
        (&self.boolean_refs, &mut self.boolean_values)
    }

    /// Copies the Reals read into `outputs`.
    pub fn scatter_reals(&self, outputs: &mut M::Outputs) {
        for (value, set) in self.real_values.iter().zip(&self.real_setters) {
            set(outputs, *value);
        }
    }

    /// Copies the Integers read into `outputs` (a flag is 1 or 0 there).
    pub fn scatter_integers(&self, outputs: &mut M::Outputs) {
        for (value, set) in self.integer_values.iter().zip(&self.integer_setters) {
            match set {
                IntegerSetter::Count(set) => set(outputs, *value),
                IntegerSetter::Flag(set) => set(outputs, *value != 0),
            }
        }
    }

    /// Copies the Booleans read into `outputs`.
    pub fn scatter_booleans(&self, outputs: &mut M::Outputs) {
        for (value, set) in self.boolean_values.iter().zip(&self.boolean_setters) {
            set(outputs, *value);
        }
    }
}

/// An FMU bound to the Rust structs of the model crate `M` it was built from: the parameters and
/// the [`Ports`] of `M`'s declaration table, resolved once to the FMU's value references, so a
/// step moves whole structs and allocates nothing. Resolved from the library, it serves every
/// instance of it.
#[derive(Clone)]
pub struct Binding<M: Model> {
    /// Each parameter: where it is in the FMU, and how its value is read from `M::Params`.
    parameters: Vec<(u32, Kind, &'static str, ParameterGetter<M>)>,
    ports: Ports<M>,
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
        let ports = Ports::resolve(!v3, |name, kind| library.reference(name, kind))?;
        let mut b = Binding { parameters: Vec::new(), ports };
        for v in M::variables() {
            match &v.access {
                Access::RealParameter { get, .. } => b.parameter(library, v.name, ParameterGetter::Real(*get))?,
                Access::IntegerParameter { get, .. } => b.parameter(library, v.name, ParameterGetter::Integer(*get))?,
                Access::UInt64Parameter { get, .. } => b.parameter(library, v.name, ParameterGetter::UInt64(*get))?,
                Access::EnumerationParameter { get, .. } => {
                    b.parameter(library, v.name, ParameterGetter::Choice(*get))?
                }
                _ => {}
            }
        }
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
        let (refs, values) = self.ports.gather_inputs(inputs);
        fmu.set_reals(refs, values)
    }

    /// Reads every output into `outputs`: one get of the Reals, then one of the Integers and
    /// one of the Booleans if the model has such outputs.
    pub fn read_outputs(&mut self, fmu: &mut FmuInstance, outputs: &mut M::Outputs) -> Result<(), HostError> {
        let (refs, values) = self.ports.reals();
        fmu.get_reals(refs, values)?;
        self.ports.scatter_reals(outputs);
        let (refs, values) = self.ports.integers();
        if !refs.is_empty() {
            fmu.get_integers(refs, values)?;
            self.ports.scatter_integers(outputs);
        }
        let (refs, values) = self.ports.booleans();
        if !refs.is_empty() {
            fmu.get_booleans(refs, values)?;
            self.ports.scatter_booleans(outputs);
        }
        Ok(())
    }
}

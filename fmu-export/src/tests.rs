//! The export layer on a tiny model of its own, through the C entry points' bodies (`api::*`)
//! as a master would call them: the state table, misuse, the instance and state registries,
//! state round trips.

use std::ffi::CString;
use std::ptr::{null, null_mut};

use serde::{Deserialize, Serialize};

use crate::calls::Fmi2;
use crate::fmi2::{api, sys};
use crate::shared;
use crate::units::DIMENSIONLESS;
use crate::{Model, ModelInfo, Variable};

/// ẋ = k·u, y = x: an integrator with one parameter, one input and one output.
#[derive(Debug, Clone)]
struct Integrator {
    x: f64,
    k: f64,
    /// The last step's input was huge: [`Model::warning`] says so once.
    huge: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Params {
    k: f64,
    mode: Mode,
    seed: u64,
}

impl Default for Params {
    fn default() -> Self {
        Params { k: 2.0, mode: Mode::Fast, seed: 0 }
    }
}

#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
struct Inputs {
    u: f64,
}

#[derive(Debug, Clone, Copy)]
struct Outputs {
    y: f64,
    positive: bool,
}

static VARIABLES: &[Variable<Integrator>] = &[
    crate::real_parameter!(0, k, DIMENSIONLESS, "Gain"),
    crate::real_input!(1, u, DIMENSIONLESS, "Input"),
    crate::real_output!(2, y, DIMENSIONLESS, discrete = false, "The integral of k·u"),
    crate::choice_parameter!(3, mode: Mode, "A mode"),
    crate::uint64_parameter!(4, seed, "A seed"),
    crate::flag_output!(5, positive, "y > 0"),
];

impl Model for Integrator {
    type Params = Params;
    type Inputs = Inputs;
    type Outputs = Outputs;
    type Memory = f64;
    type Error = String;
    const INFO: ModelInfo = ModelInfo {
        model_name: "Integrator",
        model_identifier: "Integrator",
        description: "test model",
        author: "tests",
        version: "1",
        can_handle_variable_communication_step_size: true,
        outputs_depend_on_inputs: false,
        default_start: 0.0,
        default_stop: 1.0,
        default_step: 0.1,
        documentation_html: "",
    };
    fn variables() -> &'static [Variable<Self>] {
        VARIABLES
    }
    fn build(p: &Params, _start: f64) -> Result<Self, String> {
        if p.k.abs() > 10.0 {
            return Err(format!("parameter `k` = {} must be within ±10", p.k));
        }
        Ok(Integrator { x: 0.0, k: p.k, huge: false })
    }
    fn outputs(&mut self, _: &Inputs, _: f64, _: bool) -> Result<Outputs, String> {
        Ok(Outputs { y: self.x, positive: self.x > 0.0 })
    }
    fn do_step(&mut self, i: &Inputs, _: f64, h: f64) -> Result<(), String> {
        self.x += self.k * i.u * h;
        self.huge = i.u.abs() > HUGE;
        Ok(())
    }
    fn warning(&mut self) -> Option<String> {
        std::mem::take(&mut self.huge).then(|| format!("|u| > {HUGE}"))
    }
    fn memory(&self) -> f64 {
        self.x
    }
    fn restore(p: &Params, s: f64, x: f64) -> Result<Self, String> {
        Self::build(p, s).map(|m| Integrator { x, ..m })
    }
}

type M = Integrator;

/// An input above this makes the step warn.
const HUGE: f64 = 1e6;

/// Held by each test that takes FMU states, so one can count the live states of this model.
static STATES_TESTS: std::sync::Mutex<()> = std::sync::Mutex::new(());
const OK: sys::fmi2Status = sys::fmi2Status_fmi2OK;
const ERROR: sys::fmi2Status = sys::fmi2Status_fmi2Error;

fn callbacks() -> sys::fmi2CallbackFunctions {
    sys::fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: null_mut(),
    }
}

fn instantiate(cb: &sys::fmi2CallbackFunctions) -> sys::fmi2Component {
    let name = CString::new("i").unwrap();
    let guid = CString::new(crate::token::<M>()).unwrap();
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe { api::instantiate::<M>(name.as_ptr(), sys::fmi2Type_fmi2CoSimulation, guid.as_ptr(), null(), cb, 0, 0) }
}

fn get(c: sys::fmi2Component, vr: u32) -> (sys::fmi2Status, f64) {
    let mut v = [f64::NAN];
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    let s = unsafe { api::get_real::<M>(c, &vr, 1, v.as_mut_ptr()) };
    (s, v[0])
}

fn set(c: sys::fmi2Component, vr: u32, v: f64) -> sys::fmi2Status {
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe { api::set_real::<M>(c, &vr, 1, &v) }
}

fn start(c: sys::fmi2Component) {
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        assert_eq!(api::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(api::enter_initialization_mode::<M>(c), OK);
        assert_eq!(shared::exit_initialization_mode::<M, Fmi2>(c), OK);
    }
}

#[test]
fn calls_out_of_order_are_errors_and_reset_recovers() {
    let cb = callbacks();
    let c = instantiate(&cb);
    assert!(!c.is_null());
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        assert_eq!(api::do_step::<M>(c, 0.0, 0.1, 1), ERROR, "doStep before initialisation");
        assert_eq!(api::do_step::<M>(c, 0.0, 0.1, 1), ERROR, "still in the error state");
        assert_eq!(shared::reset::<M, Fmi2>(c), OK);
        start(c);
        assert_eq!(api::enter_initialization_mode::<M>(c), ERROR, "twice");
        assert_eq!(shared::reset::<M, Fmi2>(c), OK);
        start(c);
        assert_eq!(set(c, 0, 3.0), ERROR, "a parameter after initialisation");
        assert_eq!(shared::reset::<M, Fmi2>(c), OK);
        start(c);
        assert_eq!(set(c, 1, f64::NAN), ERROR, "a NaN input");
        assert_eq!(shared::reset::<M, Fmi2>(c), OK);
        start(c);
        assert_eq!(get(c, 9).0, ERROR, "an unknown value reference");
        shared::free_instance::<M, Fmi2>(c);
        shared::free_instance::<M, Fmi2>(c); // twice: harmless
        assert_eq!(api::do_step::<M>(c, 0.0, 0.1, 1), ERROR, "a freed instance");
        assert_eq!(api::do_step::<M>(null_mut(), 0.0, 0.1, 1), ERROR, "NULL");
    }
}

#[test]
fn invalid_parameters_fail_where_the_model_is_built() {
    let cb = callbacks();
    let c = instantiate(&cb);
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        assert_eq!(set(c, 0, 11.0), OK, "set while instantiated; checked at the build");
        assert_eq!(api::setup_experiment::<M>(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(api::enter_initialization_mode::<M>(c), ERROR);
        shared::free_instance::<M, Fmi2>(c);
    }
}

#[test]
fn states_round_trip_and_foreign_states_are_refused() {
    let _states = STATES_TESTS.lock().unwrap_or_else(|p| p.into_inner());
    let cb = callbacks();
    let (a, b) = (instantiate(&cb), instantiate(&cb));
    start(a);
    start(b);
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        assert_eq!(set(a, 1, 1.0), OK);
        assert_eq!(api::do_step::<M>(a, 0.0, 0.5, 1), OK);
        let mut state: sys::fmi2FMUstate = null_mut();
        assert_eq!(shared::get_fmu_state::<M, Fmi2>(a, &mut state), OK);
        assert_eq!(api::do_step::<M>(a, 0.5, 0.5, 1), OK);
        assert_eq!(get(a, 2), (OK, 2.0));
        // Restored into another instance: it continues from x = 1 at t = 0.5.
        assert_eq!(shared::set_fmu_state::<M, Fmi2>(b, state), OK);
        assert_eq!(get(b, 2), (OK, 1.0));
        let mut size = 0usize;
        assert_eq!(shared::serialized_fmu_state_size::<M, Fmi2>(b, state, &mut size), OK);
        let mut bytes = vec![0 as sys::fmi2Byte; size];
        assert_eq!(shared::serialize_fmu_state::<M, Fmi2>(b, state, bytes.as_mut_ptr() as *mut u8, size), OK);
        let mut copy: sys::fmi2FMUstate = null_mut();
        assert_eq!(shared::deserialize_fmu_state::<M, Fmi2>(b, bytes.as_ptr() as *const u8, size, &mut copy), OK);
        assert_eq!(shared::set_fmu_state::<M, Fmi2>(a, copy), OK);
        assert_eq!(get(a, 2), (OK, 1.0));
        // A pointer that is not a live state of this library.
        let mut fake = 0u64;
        assert_eq!(shared::set_fmu_state::<M, Fmi2>(a, &mut fake as *mut u64 as sys::fmi2FMUstate), ERROR);
        assert_eq!(shared::free_fmu_state::<M, Fmi2>(b, &mut state), OK);
        assert!(state.is_null());
        assert_eq!(shared::reset::<M, Fmi2>(b), OK);
        assert_eq!(shared::free_fmu_state::<M, Fmi2>(b, &mut copy), OK);
        shared::free_instance::<M, Fmi2>(a);
        shared::free_instance::<M, Fmi2>(b);
    }
}

/// (status, category, message) of every FMI 2.0 log line, by the componentEnvironment it
/// came with.
static LOG2: std::sync::Mutex<Vec<(usize, sys::fmi2Status, String, String)>> = std::sync::Mutex::new(Vec::new());

unsafe extern "C" fn logger2(
    env: sys::fmi2ComponentEnvironment,
    _: sys::fmi2String,
    status: sys::fmi2Status,
    category: sys::fmi2String,
    message: sys::fmi2String,
) {
    // SAFETY: the FMU passes valid C strings.
    let text = |p| unsafe { std::ffi::CStr::from_ptr(p) }.to_string_lossy().into_owned();
    LOG2.lock().unwrap().push((env as usize, status, text(category), text(message)));
}

/// The lines instance `env` logged, and an instance with that logger.
fn logged2(env: usize) -> Vec<(sys::fmi2Status, String, String)> {
    LOG2.lock().unwrap().iter().filter(|l| l.0 == env).map(|l| (l.1, l.2.clone(), l.3.clone())).collect()
}

fn instantiate_logged(env: usize, logging_on: bool) -> sys::fmi2Component {
    // fmi2CallbackLogger is variadic, which stable Rust cannot define: a plain function stands in.
    let plain: unsafe extern "C" fn(_, _, _, _, _) = logger2;
    type Variadic = unsafe extern "C" fn(
        sys::fmi2ComponentEnvironment,
        sys::fmi2String,
        sys::fmi2Status,
        sys::fmi2String,
        sys::fmi2String,
        ...
    );
    // SAFETY: the FMU passes the fixed arguments only (its text is pre-formatted), and every C
    // ABI passes fixed arguments alike to a variadic and a plain function: fmpy's ctypes logger
    // relies on the same.
    let variadic: Variadic = unsafe { std::mem::transmute(plain) };
    let cb = sys::fmi2CallbackFunctions {
        logger: Some(variadic),
        componentEnvironment: env as *mut std::ffi::c_void,
        ..callbacks()
    };
    let (name, guid) = (CString::new("logged").unwrap(), CString::new(crate::token::<M>()).unwrap());
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        api::instantiate::<M>(
            name.as_ptr(),
            sys::fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            null(),
            &cb,
            0,
            logging_on.into(),
        )
    }
}

#[test]
fn no_step_may_end_past_the_stop_time_beyond_the_tolerance() {
    let cb = callbacks();
    let c = instantiate(&cb);
    let with_stop = |stop: f64| {
        // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
        unsafe {
            assert_eq!(shared::reset::<M, Fmi2>(c), OK);
            assert_eq!(api::setup_experiment::<M>(c, 0, 0.0, 0.0, 1, stop), OK);
            assert_eq!(api::enter_initialization_mode::<M>(c), OK);
            assert_eq!(shared::exit_initialization_mode::<M, Fmi2>(c), OK);
        }
    };
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        with_stop(0.05);
        assert_eq!(api::do_step::<M>(c, 0.0, 0.1, 1), ERROR, "past the stop time");
        with_stop(0.1);
        assert_eq!(api::do_step::<M>(c, 0.0, 0.1, 1), OK, "exactly at it");
        assert_eq!(api::do_step::<M>(c, 0.1, 1e-6, 1), ERROR, "a step after it");
        // Ten steps of 0.1 sum to 0.9999999999999999 and a master may round the other way.
        with_stop(1.0 - 1e-12);
        (0..10).for_each(|k| assert_eq!(api::do_step::<M>(c, k as f64 * 0.1, 0.1, 1), OK, "step {k}"));
        with_stop(0.1 - 1e-6);
        assert_eq!(api::do_step::<M>(c, 0.0, 0.1, 1), ERROR, "1e-6 past, beyond the tolerance");
        // No stop time defined: no limit.
        assert_eq!(shared::reset::<M, Fmi2>(c), OK);
        start(c);
        assert_eq!(api::do_step::<M>(c, 0.0, 1e3, 1), OK);
        shared::free_instance::<M, Fmi2>(c);
    }
    // The stop time travels with an FMU state.
    let mut core = crate::instance::Core::<M>::new();
    core.stop_time = Some(2.5);
    assert_eq!(crate::instance::Core::<M>::deserialize(&core.serialize().unwrap()).unwrap().stop_time, Some(2.5));
}

#[test]
fn a_warning_reaches_the_logger_only_with_logging_on_and_its_category_enabled() {
    let huge_step = |c| {
        assert_eq!(set(c, 1, 2.0 * HUGE), OK);
        // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
        assert_eq!(unsafe { api::do_step::<M>(c, 0.0, 0.1, 1) }, OK);
    };
    // Logging off: a call that does not fail never calls the logger.
    let off = instantiate_logged(0x2100, false);
    start(off);
    huge_step(off);
    assert_eq!(logged2(0x2100), []);
    // A failing call still says why.
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    assert_eq!(unsafe { api::do_step::<M>(off, 0.0, 0.1, 1) }, ERROR);
    assert!(matches!(&logged2(0x2100)[..], [(ERROR, c, _)] if c == "logStatusError"), "{:?}", logged2(0x2100));
    // Logging on, every category: the warning, once.
    let on = instantiate_logged(0x2200, true);
    start(on);
    huge_step(on);
    let warnings: Vec<_> = logged2(0x2200).into_iter().filter(|l| l.0 == sys::fmi2Status_fmi2Warning).collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert_eq!(warnings[0].1, "logStatusWarning");
    // Logging on with the error category alone: no warning, no call trace.
    let errors_only = instantiate_logged(0x2300, true);
    let category = CString::new("logStatusError").unwrap();
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    assert_eq!(unsafe { shared::set_debug_logging::<M, Fmi2>(errors_only, true, 1, &category.as_ptr()) }, OK);
    let traced = logged2(0x2300).len(); // fmi2Instantiate and fmi2SetDebugLogging, in logAll
    start(errors_only);
    huge_step(errors_only);
    assert_eq!(logged2(0x2300)[traced..], []);
    for c in [off, on, errors_only] {
        // SAFETY: test code: each handle is freed once.
        unsafe { shared::free_instance::<M, Fmi2>(c) };
    }
}

#[test]
fn a_hash_sign_from_the_user_is_written_twice() {
    let c = instantiate_logged(0x2400, false);
    let category = CString::new("cat#x").unwrap();
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    assert_eq!(unsafe { shared::set_debug_logging::<M, Fmi2>(c, true, 1, &category.as_ptr()) }, ERROR);
    let lines = logged2(0x2400);
    assert_eq!(lines.len(), 1);
    assert!(lines[0].2.contains("`cat##x`"), "{}", lines[0].2);
    assert!(!lines[0].2.replace("##", "").contains('#'), "{}", lines[0].2);
    // SAFETY: test code: freed once.
    unsafe { shared::free_instance::<M, Fmi2>(c) };
}

#[test]
fn free_instance_frees_the_states_it_holds_and_refuses_them_after() {
    let _states = STATES_TESTS.lock().unwrap_or_else(|p| p.into_inner());
    let cb = callbacks();
    let before = shared::live_states::<M>();
    let survivor = instantiate(&cb);
    start(survivor);
    let mut stale: sys::fmi2FMUstate = null_mut();
    for round in 0..1500 {
        let c = instantiate(&cb);
        start(c);
        let mut held = [null_mut(); 3];
        // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
        unsafe {
            for s in &mut held {
                assert_eq!(shared::get_fmu_state::<M, Fmi2>(c, s), OK);
            }
            shared::free_instance::<M, Fmi2>(c);
        }
        assert_eq!(shared::live_states::<M>(), before, "round {round}");
        stale = held[0];
    }
    // A state freed with its instance is refused, by another instance, with the reason, even
    // after new states were made (a handle is never handed out twice).
    let env = 0x2500;
    let other = instantiate_logged(env, false);
    start(other);
    let mut fresh: Vec<sys::fmi2FMUstate> = vec![null_mut(); 50];
    // SAFETY: test code: the stale pointer is only compared against the registry.
    unsafe {
        for s in &mut fresh {
            assert_eq!(shared::get_fmu_state::<M, Fmi2>(survivor, s), OK);
        }
        assert!(!fresh.contains(&stale));
        assert_eq!(shared::set_fmu_state::<M, Fmi2>(other, stale), ERROR);
        assert_eq!(shared::free_fmu_state::<M, Fmi2>(survivor, &mut stale), ERROR);
        for s in &mut fresh {
            assert_eq!(shared::free_fmu_state::<M, Fmi2>(survivor, s), OK);
        }
    }
    let freed = "the FMU state is freed (by freeFMUState, or with the instance that held it)";
    assert!(logged2(env)[0].2.contains(freed), "{:?}", logged2(env));
    // A pointer this FMU never handed out is refused as such.
    let mut never = 0u64;
    // SAFETY: test code: the pointer is only compared against the registry.
    assert_eq!(unsafe { shared::set_fmu_state::<M, Fmi2>(survivor, &mut never as *mut u64 as _) }, ERROR);
    // A state another live instance made may still be set (a master may branch runs).
    let mut branch: sys::fmi2FMUstate = null_mut();
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        assert_eq!(shared::get_fmu_state::<M, Fmi2>(survivor, &mut branch), OK);
        assert_eq!(shared::reset::<M, Fmi2>(other), OK);
        assert_eq!(shared::set_fmu_state::<M, Fmi2>(other, branch), OK);
        shared::free_instance::<M, Fmi2>(other);
        shared::free_instance::<M, Fmi2>(survivor);
    }
    assert_eq!(shared::live_states::<M>(), before);
}

#[test]
fn many_instances_are_each_reached_and_foreign_or_freed_handles_refused() {
    let cb = callbacks();
    // Many live at once, called in turn (each call finds another instance than the last).
    let many: Vec<_> = (0..300).map(|_| instantiate(&cb)).collect();
    assert!(many.iter().all(|c| !c.is_null()));
    many.iter().for_each(|&c| start(c));
    for (i, &c) in many.iter().enumerate().rev() {
        assert_eq!(set(c, 1, i as f64), OK);
    }
    for (i, &c) in many.iter().enumerate() {
        // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
        assert_eq!(unsafe { api::do_step::<M>(c, 0.0, 0.5, 1) }, OK);
        assert_eq!(get(c, 2), (OK, 2.0 * 0.5 * i as f64), "instance {i}");
    }
    // Pointers that are no instance of ours: a heap address, an instance's address plus one.
    let foreign = Box::into_raw(Box::new([0u64; 8])) as sys::fmi2Component;
    assert_eq!(get(foreign, 2).0, ERROR);
    assert_eq!(get((many[0] as usize + 1) as sys::fmi2Component, 2).0, ERROR);
    // SAFETY: made by Box::into_raw above and never kept by the FMU.
    drop(unsafe { Box::from_raw(foreign as *mut [u64; 8]) });
    // SAFETY: test code: each handle is freed once.
    many.iter().for_each(|&c| unsafe { shared::free_instance::<M, Fmi2>(c) });
    assert!(many.iter().all(|&c| get(c, 2).0 == ERROR), "freed");
}

/// Lines in any order, numbers with gaps: each number finds its own line.
static SHUFFLED: &[Variable<Integrator>] = &[
    crate::real_output!(2, y, DIMENSIONLESS, discrete = false, "The integral of k·u"),
    crate::real_parameter!(7, k, DIMENSIONLESS, "Gain"),
    crate::real_input!(0, u, DIMENSIONLESS, "Input"),
];

#[test]
fn a_value_reference_finds_its_line_wherever_it_stands() {
    assert_eq!(crate::check_table(SHUFFLED), Ok(()));
    let index = crate::reference_index(SHUFFLED);
    let name = |vr: usize| index.get(vr).and_then(|&p| SHUFFLED.get(usize::from(p))).map(|v| v.name);
    assert_eq!(
        (0..9).map(name).collect::<Vec<_>>(),
        [Some("u"), None, Some("y"), None, None, None, None, Some("k"), None]
    );
}

static TWICE: &[Variable<Integrator>] =
    &[crate::real_parameter!(3, k, DIMENSIONLESS, "Gain"), crate::real_input!(3, u, DIMENSIONLESS, "Input")];

static TOO_HIGH: &[Variable<Integrator>] = &[crate::real_parameter!(65_535, k, DIMENSIONLESS, "Gain")];

#[test]
fn a_value_reference_used_twice_or_too_high_is_refused() {
    assert_eq!(crate::check_table(TWICE), Err("`k` and `u` both have value reference 3".to_string()));
    assert_eq!(crate::check_table(TOO_HIGH), Err("`k` has value reference 65535, above 65534".to_string()));
}

#[test]
fn value_references_are_written_and_names_are_the_fields() {
    let numbered: Vec<(u32, &str)> = crate::numbered::<M>().map(|(vr, v)| (vr, v.name)).collect();
    assert_eq!(numbered, [(0, "k"), (1, "u"), (2, "y"), (3, "mode"), (4, "seed"), (5, "positive")]);
    assert_eq!(crate::check_table(VARIABLES), Ok(()));
    // A host rebuilds the outputs through the declared setter.
    let mut o = Outputs { y: 0.0, positive: false };
    if let crate::Access::RealOutput { set, get, .. } = &VARIABLES[2].access {
        set(&mut o, 1.5);
        assert_eq!(get(&o), 1.5);
    } else {
        panic!("y is a Real output");
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Mode {
    Slow,
    Fast,
    Off,
}

impl crate::Choice for Mode {
    const WHAT: &'static str = "mode";
    const TYPE_NAME: &'static str = "Mode";
    const ALL: &'static [Self] = &[Mode::Slow, Mode::Fast, Mode::Off];
    fn describe(self) -> &'static str {
        "a mode"
    }
    fn name(self) -> &'static str {
        match self {
            Mode::Slow => "slow",
            Mode::Fast => "fast",
            Mode::Off => "off",
        }
    }
}

#[test]
fn a_choice_parses_names_and_indices_with_messages_listing_all() {
    use crate::Choice;
    assert_eq!(Mode::Off.index(), 2);
    assert_eq!(Mode::parse_name("fast"), Ok(Mode::Fast));
    assert_eq!(Mode::parse_index("mode", 0), Ok(Mode::Slow));
    let refused = |message: &str| crate::ExportError::Argument(message.into());
    assert_eq!(Mode::parse_name("warp").unwrap_err(), refused("unknown mode `warp` (expected slow, fast or off)"));
    assert_eq!(
        Mode::parse_index("parameter `mode`", 3).unwrap_err(),
        refused("parameter `mode` = 3 is not one of 0 (slow), 1 (fast), 2 (off)")
    );
    assert_eq!(
        Mode::parse_index("mode", -1).unwrap_err(),
        refused("mode = -1 is not one of 0 (slow), 1 (fast), 2 (off)")
    );
}

mod fmi3;

//! The same model through the FMI 3.0 entry points' bodies.

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

use super::M;
use crate::calls::Fmi3;
use crate::fmi3::api;
use crate::fmi3::description::TIME_VALUE_REFERENCE;
use crate::fmi3::sys;
use crate::shared;

const OK: sys::fmi3Status = sys::fmi3Status_fmi3OK;
const ERROR: sys::fmi3Status = sys::fmi3Status_fmi3Error;

/// (environment, status, category, message) of every log line.
static LOG: Mutex<Vec<(usize, u32, String, String)>> = Mutex::new(Vec::new());

unsafe extern "C" fn logger(
    env: *mut c_void,
    status: sys::fmi3Status,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    let text = |p| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
    LOG.lock().unwrap().push((env as usize, status, text(category), text(message)));
}

/// The error messages instance `env` logged.
fn logged(env: usize) -> Vec<String> {
    all_logged(env).into_iter().filter(|(s, _, _)| *s == ERROR).map(|(_, _, m)| m).collect()
}

/// (status, category, message) of every line instance `env` logged.
fn all_logged(env: usize) -> Vec<(u32, String, String)> {
    LOG.lock().unwrap().iter().filter(|l| l.0 == env).map(|l| (l.1, l.2.clone(), l.3.clone())).collect()
}

fn instantiate(env: usize, event_mode: bool) -> sys::fmi3Instance {
    instantiate_with(env, event_mode, &crate::token::<M>())
}

fn instantiate_with(env: usize, event_mode: bool, token: &str) -> sys::fmi3Instance {
    instantiate_logging(env, event_mode, token, false)
}

fn instantiate_logging(env: usize, event_mode: bool, token: &str, logging_on: bool) -> sys::fmi3Instance {
    let (name, token) = (CString::new("i3").unwrap(), CString::new(token).unwrap());
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        api::instantiate_co_simulation::<M>(
            name.as_ptr(),
            token.as_ptr(),
            null(),
            false,
            logging_on,
            event_mode,
            false,
            null(),
            0,
            env as *mut c_void,
            Some(logger),
            None,
        )
    }
}

fn get(c: sys::fmi3Instance, vr: u32) -> (sys::fmi3Status, f64) {
    let mut v = [f64::NAN];
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    let s = unsafe { api::get::<M, f64>(c, "fmi3GetFloat64", &vr, 1, v.as_mut_ptr(), 1) };
    (s, v[0])
}

fn step(c: sys::fmi3Instance, t: f64, h: f64) -> (sys::fmi3Status, [bool; 3], f64) {
    let (mut flags, mut reached) = ([true; 3], f64::NAN);
    let [a, b, d] = &mut flags;
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    let s = unsafe { api::do_step::<M>(c, t, h, false, a, b, d, &mut reached) };
    (s, flags, reached)
}

#[test]
fn the_fmi3_life_cycle_with_typed_access_and_the_out_arguments() {
    let c = instantiate(31, false);
    assert!(!c.is_null());
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        assert_eq!(step(c, 0.0, 0.1).0, ERROR, "doStep in Instantiated");
        assert!(logged(31).iter().any(|m| m.contains("fmi3DoStep is not allowed in state `Instantiated`")));
        assert_eq!(shared::reset::<M, Fmi3>(c), OK);
        let seed = u64::MAX - 5;
        assert_eq!(api::set::<M, u64>(c, "fmi3SetUInt64", &4, 1, &seed, 1), OK, "the whole 64-bit range");
        assert_eq!(api::set::<M, i64>(c, "fmi3SetInt64", &3, 1, &2, 1), OK, "an Enumeration by index");
        assert_eq!(api::set::<M, i64>(c, "fmi3SetInt64", &3, 1, &3, 1), ERROR, "an index past the items");
        assert_eq!(shared::reset::<M, Fmi3>(c), OK);
        assert_eq!(api::enter_initialization_mode::<M>(c, false, 0.0, 1.0, false, 0.0), OK);
        assert_eq!(shared::exit_initialization_mode::<M, Fmi3>(c), OK);
        assert_eq!(get(c, TIME_VALUE_REFERENCE), (OK, 1.0), "time starts at the start time");
        assert_eq!(api::set::<M, f64>(c, "fmi3SetFloat64", &1, 1, &1.0, 1), OK);
        assert_eq!(step(c, 1.0, 0.5), (OK, [false; 3], 1.5));
        assert_eq!(get(c, 2), (OK, 1.0));
        let mut flag = [false];
        assert_eq!(api::get::<M, bool>(c, "fmi3GetBoolean", &5, 1, flag.as_mut_ptr(), 1), OK);
        assert!(flag[0]);
        // A type another function's, nValues off, a fixed parameter, time set.
        let mut wide = [0i64; 2];
        assert_eq!(api::get::<M, i64>(c, "fmi3GetInt64", &2, 1, wide.as_mut_ptr(), 1), ERROR);
        assert_eq!(shared::reset::<M, Fmi3>(c), OK);
        assert_eq!(api::enter_initialization_mode::<M>(c, false, 0.0, 0.0, false, 0.0), OK);
        assert_eq!(shared::exit_initialization_mode::<M, Fmi3>(c), OK);
        assert_eq!(api::get::<M, f64>(c, "fmi3GetFloat64", [0, 2].as_ptr(), 2, [0.0; 3].as_mut_ptr(), 3), ERROR);
        assert_eq!(shared::reset::<M, Fmi3>(c), OK);
        assert_eq!(api::enter_initialization_mode::<M>(c, false, 0.0, 0.0, false, 0.0), OK);
        assert_eq!(shared::exit_initialization_mode::<M, Fmi3>(c), OK);
        assert_eq!(api::set::<M, f64>(c, "fmi3SetFloat64", &0, 1, &3.0, 1), ERROR, "k in Step Mode");
        assert!(logged(31)
            .iter()
            .any(|m| m.contains("set it before fmi3ExitInitializationMode (state is `Step Mode`)")));
        assert_eq!(shared::reset::<M, Fmi3>(c), OK);
        assert_eq!(api::set::<M, f64>(c, "fmi3SetFloat64", &TIME_VALUE_REFERENCE, 1, &3.0, 1), ERROR);
        shared::free_instance::<M, Fmi3>(c);
        shared::free_instance::<M, Fmi3>(c); // twice: harmless
        assert_eq!(step(c, 0.0, 0.1).0, ERROR, "a freed instance");
    }
    // Each of the six refusals logged once, with this instance's environment.
    assert_eq!(logged(31).len(), 6, "{:?}", logged(31));
}

#[test]
fn a_get_that_cannot_have_its_outputs_fails_on_them_first() {
    // An unknown reference before an output, in Instantiated: the outputs' refusal is the
    // error, as when every get evaluated them before reading a value.
    let c = instantiate(34, false);
    let mut v = [0.0; 2];
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    let s = unsafe { api::get::<M, f64>(c, "fmi3GetFloat64", [99, 2].as_ptr(), 2, v.as_mut_ptr(), 2) };
    assert_eq!(s, ERROR);
    assert_eq!(logged(34).len(), 1, "{:?}", logged(34));
    assert!(logged(34)[0].contains("reading an output is not allowed in state `instantiated`"), "{:?}", logged(34));
    // SAFETY: test code: the instance is live.
    unsafe { shared::free_instance::<M, Fmi3>(c) };
}

#[test]
fn event_mode_and_a_stale_token_are_refused_at_instantiation() {
    assert!(instantiate(32, true).is_null());
    assert!(logged(32).iter().any(|m| m.contains("hasEventMode is false")));
    let c = instantiate_with(33, false, "{stale}");
    assert!(c.is_null());
    assert!(logged(33).iter().any(|m| m.contains("instantiationToken {stale} does not match")));
}

#[test]
fn fmi3_states_round_trip_and_do_step_out_arguments_may_not_be_null() {
    let _states = super::STATES_TESTS.lock().unwrap_or_else(|p| p.into_inner());
    let c = instantiate(34, false);
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        assert_eq!(api::enter_initialization_mode::<M>(c, false, 0.0, 0.0, false, 0.0), OK);
        assert_eq!(shared::exit_initialization_mode::<M, Fmi3>(c), OK);
        assert_eq!(api::set::<M, f64>(c, "fmi3SetFloat64", &1, 1, &1.0, 1), OK);
        let mut state: sys::fmi3FMUState = null_mut();
        assert_eq!(shared::get_fmu_state::<M, Fmi3>(c, &mut state), OK);
        let mut size = 0;
        assert_eq!(shared::serialized_fmu_state_size::<M, Fmi3>(c, state, &mut size), OK);
        let mut bytes = vec![0u8; size];
        assert_eq!(shared::serialize_fmu_state::<M, Fmi3>(c, state, bytes.as_mut_ptr(), size), OK);
        assert_eq!(step(c, 0.0, 0.5).0, OK);
        let mut copy: sys::fmi3FMUState = null_mut();
        assert_eq!(shared::deserialize_fmu_state::<M, Fmi3>(c, bytes.as_ptr(), size, &mut copy), OK);
        assert_eq!(shared::set_fmu_state::<M, Fmi3>(c, copy), OK);
        assert_eq!(get(c, 2), (OK, 0.0));
        assert_eq!(step(c, 0.0, 0.5), (OK, [false; 3], 0.5), "the restored run repeats");
        let mut reached = 0.0;
        assert_eq!(api::do_step::<M>(c, 0.5, 0.5, false, null_mut(), null_mut(), null_mut(), &mut reached), ERROR);
        assert_eq!(shared::free_fmu_state::<M, Fmi3>(c, &mut state), OK);
        assert_eq!(shared::free_fmu_state::<M, Fmi3>(c, &mut copy), OK);
        shared::free_instance::<M, Fmi3>(c);
    }
}

/// Enters Step Mode with the stop time `stop`, if any.
fn start(c: sys::fmi3Instance, stop: Option<f64>) {
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    unsafe {
        assert_eq!(shared::reset::<M, Fmi3>(c), OK);
        assert_eq!(api::enter_initialization_mode::<M>(c, false, 0.0, 0.0, stop.is_some(), stop.unwrap_or(0.0)), OK);
        assert_eq!(shared::exit_initialization_mode::<M, Fmi3>(c), OK);
    }
}

#[test]
fn fmi3_refuses_a_step_past_the_stop_time_and_takes_one_at_it() {
    let c = instantiate(40, false);
    start(c, Some(0.05));
    assert_eq!(step(c, 0.0, 0.1).0, ERROR, "past");
    assert!(logged(40)[0].contains("ends at 0.1, past the stop time 0.05"), "{:?}", logged(40));
    start(c, Some(0.1));
    assert_eq!(step(c, 0.0, 0.1), (OK, [false; 3], 0.1), "exactly at it");
    start(c, Some(0.1 - 1e-12));
    assert_eq!(step(c, 0.0, 0.1).0, OK, "within the tolerance");
    start(c, Some(0.1 - 1e-6));
    assert_eq!(step(c, 0.0, 0.1).0, ERROR, "beyond it");
    start(c, None);
    assert_eq!(step(c, 0.0, 1e3).0, OK, "no stop time: no limit");
    // SAFETY: test code: freed once.
    unsafe { shared::free_instance::<M, Fmi3>(c) };
}

#[test]
fn fmi3_logs_a_warning_only_with_logging_on_and_escapes_hash_signs() {
    let token = crate::token::<M>();
    let huge_step = |c| {
        let u = 2.0 * super::HUGE;
        // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
        assert_eq!(unsafe { api::set::<M, f64>(c, "fmi3SetFloat64", &1, 1, &u, 1) }, OK);
        assert_eq!(step(c, 0.0, 0.1).0, OK);
    };
    let off = instantiate_logging(41, false, &token, false);
    start(off, None);
    huge_step(off);
    assert_eq!(all_logged(41), [], "logging off: no logger call for a call that does not fail");
    let on = instantiate_logging(42, false, &token, true);
    start(on, None);
    huge_step(on);
    let warnings: Vec<_> = all_logged(42).into_iter().filter(|l| l.0 == sys::fmi3Status_fmi3Warning).collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert_eq!(warnings[0].1, "logStatusWarning");
    // A category the master names comes back with its '#' doubled.
    let category = CString::new("cat#x").unwrap();
    // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
    assert_eq!(unsafe { shared::set_debug_logging::<M, Fmi3>(off, true, 1, &category.as_ptr()) }, ERROR);
    assert!(logged(41)[0].contains("`cat##x`"), "{:?}", logged(41));
    for c in [off, on] {
        // SAFETY: test code: each freed once.
        unsafe { shared::free_instance::<M, Fmi3>(c) };
    }
}

#[test]
fn fmi3_free_instance_frees_its_states() {
    let _states = super::STATES_TESTS.lock().unwrap_or_else(|p| p.into_inner());
    let before = shared::live_states::<M>();
    let mut stale: sys::fmi3FMUState = null_mut();
    for _ in 0..1500 {
        let c = instantiate(43, false);
        start(c, None);
        // SAFETY: test code: every pointer passed is valid for the call, as the standard requires of a master.
        unsafe {
            for _ in 0..3 {
                stale = null_mut();
                assert_eq!(shared::get_fmu_state::<M, Fmi3>(c, &mut stale), OK);
            }
            shared::free_instance::<M, Fmi3>(c);
        }
    }
    assert_eq!(shared::live_states::<M>(), before);
    let other = instantiate(44, false);
    start(other, None);
    // SAFETY: test code: the stale pointer is only compared against the registry.
    assert_eq!(unsafe { shared::set_fmu_state::<M, Fmi3>(other, stale) }, ERROR);
    assert!(
        logged(44)[0].contains("is freed (by freeFMUState, or with the instance that held it)"),
        "{:?}",
        logged(44)
    );
    // SAFETY: test code: freed once.
    unsafe { shared::free_instance::<M, Fmi3>(other) };
}

#[test]
fn both_descriptions_come_from_the_one_table() {
    let (v2, v3) = (
        crate::fmi2::description::model_description_xml::<M>(),
        crate::fmi3::description::model_description_xml::<M>(),
    );
    assert!(v2.contains(r#"<Enumeration declaredType="Mode""#) && v2.contains(r#"<Item name="off" value="2""#));
    assert!(v3.contains(r#"<Enumeration name="mode" valueReference="3""#), "{v3}");
    assert!(v3.contains(r#"<EnumerationType name="Mode""#) && v3.contains(r#"<Item name="off" value="2""#));
    assert!(v3.contains(r#"<UInt64 name="seed" valueReference="4""#) && v3.contains(r#"<Boolean name="positive""#));
    assert!(v3.contains(&format!(r#"name="time" valueReference="{TIME_VALUE_REFERENCE}""#)));
    assert!(v2.contains(&crate::token::<M>()) && v3.contains(&crate::token::<M>()));
}

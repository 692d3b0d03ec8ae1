"""The FMI 2.0 API under misuse and bad input, several instances, reset, and FMU state
save/restore/serialisation, driven through fmpy's low-level FMU2Slave."""

import ctypes
import math
import os
import shutil
import subprocess
import sys
import textwrap

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, free)

from conftest import Log


class Slave:
    """An FMU2Slave with a recording logger and variables by name."""

    def __init__(self, path, log, name="instance", logging_on=False):
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log = log
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = log.callback
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy   # formats printf-style messages
            addLoggerProxy(ctypes.byref(self.callbacks))
        except Exception:
            pass
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def start(self, **params):
        self.fmu.setupExperiment(startTime=0.0)
        for k, v in params.items():
            if isinstance(v, int):
                self.fmu.setInteger([self.vr[k]], [v])
            else:
                self.fmu.setReal([self.vr[k]], [v])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, **values):
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))

    def close(self):
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def expect_error(call, log, *needles):
    """The call fails with fmi2Error and a logged line names the cause."""
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == 3, f"status {e.value.status}, expected fmi2Error"
    text = "\n".join(log.errors())
    for n in needles:
        assert n in text, f"`{n}` not in the log:\n{text}"


def test_do_step_before_initialisation(fmus, log):
    s = Slave(fmus[0], log)
    expect_error(lambda: s.fmu.doStep(0.0, 0.1), log, "fmi2DoStep", "not allowed in state `instantiated`")
    s.close()


def test_unknown_value_reference(fmus, log):
    s = Slave(fmus[0], log).start()
    expect_error(lambda: s.fmu.getReal([999]), log, "unknown value reference 999")
    s.close()


def test_type_mismatch_is_named(fmus, log):
    s = Slave(fmus[1], log).start()
    expect_error(lambda: s.fmu.getReal([s.vr["qp_iterations"]]), log, "`qp_iterations`", "is an Integer")
    s.close()


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_input(fmus, log, value):
    s = Slave(fmus[0], log).start()
    expect_error(lambda: s.set(T_vf=value), log, "`T_vf`", "not a finite number")
    # After fmi2Error the instance refuses to step until it is reset.
    expect_error(lambda: s.fmu.doStep(0.0, 0.1), log, "not allowed in state `error`")
    s.fmu.reset()
    s.start()
    s.fmu.doStep(0.0, 0.1)
    s.close()


@pytest.mark.parametrize("params,needle", [
    ({"Nc": 100}, "`Nc`"),
    ({"dt": 0.0}, "`dt`"),
    ({"dt": -0.1}, "`dt`"),
    ({"u_min": 12.0}, "`u_min`"),
    ({"poly_len_z": 2}, "`poly_len_z`"),
    ({"feedback": 7}, "`feedback`"),
    ({"Np": -1}, "`Np`"),
])
def test_invalid_controller_parameter(fmus, log, params, needle):
    s = Slave(fmus[1], log)
    def go():
        s.start(**params)
    expect_error(go, log, needle)
    s.close()


def test_invalid_plant_parameter(fmus, log):
    s = Slave(fmus[0], log)
    expect_error(lambda: s.start(m_z=-1.0), log, "`m_z`")
    s.close()


def test_parameters_are_fixed_after_initialisation(fmus, log):
    s = Slave(fmus[1], log).start()
    expect_error(lambda: s.fmu.setReal([s.vr["r_w"]], [1.0]), log, "`r_w` is fixed")
    s.close()


def test_a_step_that_skips_a_controller_sample_is_refused(fmus, log):
    s = Slave(fmus[1], log).start()
    expect_error(lambda: s.fmu.doStep(0.0, 0.2), log, "would skip the controller sample at t = 0.1")
    s.close()
    # Half steps are fine: the outputs hold between samples.
    s = Slave(fmus[1], log).start()
    s.set(z_meas=0.2)
    first = s.get("T_vf")
    s.fmu.doStep(0.0, 0.05)
    s.set(z_meas=0.9)
    assert s.get("T_vf") == first            # held between grid points
    s.fmu.doStep(0.05, 0.05)
    assert s.get("T_vf") == first            # at t = 0.1, held until an input is set there
    s.set(z_meas=0.9)
    assert s.get("T_vf") != first            # then the solve of the new sample
    s.close()


def test_the_controller_holds_its_committed_command_until_new_inputs_arrive(fmus, log):
    """The rule a Jacobi master (step, read, set) relies on: the outputs read before the new
    sample's inputs are set are the command committed at the last sample, and doStep commits
    exactly the solve that was read after the inputs were set."""
    s = Slave(fmus[1], log)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.setInteger([s.vr["feedback"]], [0])
    s.fmu.enterInitializationMode()
    s.set(z_meas=0.3)                        # inputs set in initialisation mode, as libcosim does
    assert s.get("T_vf", "T_vr") == [0.0, 0.0]
    s.fmu.exitInitializationMode()
    assert s.get("T_vf", "T_vr") == [0.0, 0.0]     # u_start until a sample is committed
    s.fmu.doStep(0.0, 0.1)                   # commits the solve from z_meas = 0.3
    held = s.get("T_vf", "T_vr", "dT_vf", "dT_vr")
    assert held[0] >= 0.7 and held[1] >= 0.7 # the first sample lifts u onto u_min
    s.set(z_meas=0.6)
    solved = s.get("T_vf", "T_vr")
    assert solved != held[:2]
    s.fmu.doStep(0.1, 0.1)
    assert s.get("T_vf", "T_vr") == solved   # the committed command is the solve read at 0.1
    s.close()


def test_setting_inputs_twice_is_harmless(fmus, log):
    a, b = Slave(fmus[1], log, "a").start(feedback=2), Slave(fmus[1], log, "b").start(feedback=2)
    for k in range(20):
        a.set(z_meas=0.9)           # a wrong value, corrected before the step
        a.get("T_vf")
        a.set(z_meas=0.01 * k)
        b.set(z_meas=0.01 * k)
        assert a.get("T_vf", "T_vr") == b.get("T_vf", "T_vr")
        a.fmu.doStep(k * 0.1, 0.1)
        b.fmu.doStep(k * 0.1, 0.1)
    a.close()
    b.close()


def test_unsupported_functions_answer_with_error(fmus, log):
    s = Slave(fmus[0], log).start()
    expect_error(lambda: s.fmu.cancelStep(), log, "fmi2CancelStep", "not supported")
    s.close()


def test_free_instance_twice_or_on_null_never_crashes(fmus):
    # In a child process, so that a crash would show as a failed exit status.
    script = textwrap.dedent(f"""
        import ctypes, sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        from conftest import Log
        from test_fmu_api import Slave
        s = Slave({fmus[0]!r}, Log()).start()
        f = s.fmu.dll.fmi2FreeInstance
        f.argtypes = [ctypes.c_void_p]
        f(s.fmu.component)
        f(s.fmu.component)          # twice
        f(None)                     # NULL
        step = s.fmu.dll.fmi2DoStep
        step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        print("status", step(s.fmu.component, 0.0, 0.1, 1), step(None, 0.0, 0.1, 1))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "status 3 3" in out.stdout
    assert "freed twice" in out.stderr and "NULL" in out.stderr and "not live" in out.stderr


def run_plant(s, steps, thrust=(3.0, 1.0), t0=0.0):
    trace = []
    for k in range(steps):
        s.set(T_vf=thrust[0], T_vr=thrust[1])
        s.fmu.doStep(t0 + k * 0.1, 0.1)
        trace.append(s.get("z", "theta", "z_meas"))
    return trace


def test_two_instances_in_one_process_do_not_interfere(fmus, log):
    solo_a = Slave(fmus[0], log, "solo-a").start(sigma_z=1e-3, seed=1)
    ref_a = run_plant(solo_a, 50, (3.0, 1.0))
    solo_a.close()
    a = Slave(fmus[0], log, "a").start(sigma_z=1e-3, seed=1)
    b = Slave(fmus[0], log, "b").start(sigma_z=1e-3, seed=2)
    trace_a = []
    for k in range(50):
        b.set(T_vf=9.0, T_vr=9.0)
        b.fmu.doStep(k * 0.1, 0.1)
        trace_a += run_plant(a, 1, (3.0, 1.0), t0=k * 0.1)
    assert trace_a == ref_a
    a.close()
    b.close()


def test_reset_gives_a_fresh_run(fmus, log):
    s = Slave(fmus[0], log).start(sigma_z=1e-3, seed=4)
    first = run_plant(s, 30)
    s.fmu.reset()
    s.start(sigma_z=1e-3, seed=4)
    assert run_plant(s, 30) == first
    s.close()


def closed_loop(plant, controller, k0, k1, trace):
    for k in range(k0, k1):
        z, w, theta, q, zm, thm = plant.get("z", "w", "theta", "q", "z_meas", "theta_meas")
        controller.set(z_meas=zm, theta_meas=thm, w_meas=w, q_meas=q)
        u = controller.get("T_vf", "T_vr")
        trace.append((z, theta, *u))
        plant.set(T_vf=u[0], T_vr=u[1])
        plant.fmu.doStep(k * 0.1, 0.1)
        controller.fmu.doStep(k * 0.1, 0.1)
    return trace


@pytest.mark.parametrize("feedback", [1, 2, 3])
def test_fmu_state_save_and_restore_continue_bit_for_bit(fmus, log, feedback):
    plant = Slave(fmus[0], log, "plant").start(sigma_z=1e-3, sigma_theta=1e-3, seed=0)
    ctl = Slave(fmus[1], log, "controller").start(feedback=feedback, sigma_z_model=1e-3, sigma_theta_model=1e-3)
    closed_loop(plant, ctl, 0, 300, [])                       # to t = 30 s
    saved = plant.fmu.getFMUstate(), ctl.fmu.getFMUstate()
    first = closed_loop(plant, ctl, 300, 600, [])
    plant.fmu.setFMUstate(saved[0])
    ctl.fmu.setFMUstate(saved[1])
    again = closed_loop(plant, ctl, 300, 600, [])
    assert again == first

    # The same through serialise/deserialise into new instances.
    blobs = plant.fmu.serializeFMUstate(saved[0]), ctl.fmu.serializeFMUstate(saved[1])
    plant2 = Slave(fmus[0], log, "plant2").start()
    ctl2 = Slave(fmus[1], log, "controller2").start()
    s0, s1 = plant2.fmu.deSerializeFMUstate(blobs[0]), ctl2.fmu.deSerializeFMUstate(blobs[1])
    plant2.fmu.setFMUstate(s0)
    ctl2.fmu.setFMUstate(s1)
    assert closed_loop(plant2, ctl2, 300, 600, []) == first
    for s, st in ((plant, saved[0]), (ctl, saved[1]), (plant2, s0), (ctl2, s1)):
        s.fmu.freeFMUstate(st)
        s.close()


def test_corrupt_serialised_state_is_refused(fmus, log):
    s = Slave(fmus[1], log).start()
    expect_error(lambda: s.fmu.deSerializeFMUstate(b"not a state"), log, "not a serialised MpcDepthPitch state")
    s.close()


def test_wrong_guid_is_refused(fmus, log):
    md = read_model_description(fmus[0])
    d = extract(fmus[0])
    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=d,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    cb = fmi2CallbackFunctions()
    cb.logger = log.callback
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    with pytest.raises(Exception):
        fmu.instantiate(callbacks=cb)
    assert any("GUID {00000000-0000-0000-0000-000000000000} does not match" in m for m in log.errors()), log.errors()
    shutil.rmtree(d, ignore_errors=True)


# Hostile input: each case found by a random walk of FMI calls; each must fail clearly, fast,
# and leave the instance's last good state.

def test_a_huge_step_is_refused_at_once(fmus, log):
    s = Slave(fmus[0], log).start()
    for h in (1e300, 1e5):
        expect_error(lambda: s.fmu.doStep(0.0, h), log, "sub-steps", "1000000")
        s.fmu.reset()
        s.start()
    s.close()


@pytest.mark.parametrize("params,needle", [({"max_step": 1e-300}, "`max_step`"), ({"sigma_z": 1e308}, "`sigma_z`"),
                                           ({"C_Dw": 1e307}, "`C_Dw`")])
def test_plant_parameters_that_would_hang_or_overflow_are_refused(fmus, log, params, needle):
    s = Slave(fmus[0], log)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.setReal([s.vr[k] for k in params], list(params.values()))
    expect_error(s.fmu.enterInitializationMode, log, needle)
    s.close()


def test_an_edited_serialised_state_is_validated(fmus, log):
    import json
    s = Slave(fmus[0], log).start()
    s.fmu.doStep(0.0, 0.1)
    state = s.fmu.getFMUstate()
    blob = json.loads(bytes(s.fmu.serializeFMUstate(state)))
    for edit in ({"max_step": -1.0}, {"m_z": -167.5}, {"rho": -1000.0}):
        bad = json.loads(json.dumps(blob))
        bad["params"].update(edit)
        bad["memory"]["params"].update(edit)
        expect_error(lambda: s.fmu.deSerializeFMUstate(json.dumps(bad).encode()), log, f"`{next(iter(edit))}`")
    s.fmu.freeFMUstate(state)
    s.close()


def test_the_controller_never_commits_a_non_finite_command(fmus, log):
    s = Slave(fmus[1], log).start()
    s.set(theta_meas=1e308, q_meas=-1e308)
    expect_error(lambda: s.get("T_vf", "T_vr"), log, "theta_meas", "outside")
    s.fmu.reset()
    s.start()
    s.set(z_meas=0.0)
    assert all(math.isfinite(v) for v in s.get("T_vf", "T_vr", "dT_vf", "dT_vr"))
    s.close()


def test_a_foreign_fmu_state_is_refused(fmus, log):
    plant, ctl = Slave(fmus[0], log, "p").start(), Slave(fmus[1], log, "c").start()
    state = plant.fmu.getFMUstate()
    expect_error(lambda: ctl.fmu.setFMUstate(state), log, "FMU state was not made by this FMU")
    plant.fmu.freeFMUstate(state)
    plant.close()
    ctl.close()


def test_the_largest_horizons_are_refused_with_the_bound(fmus, log):
    s = Slave(fmus[1], log)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.setInteger([s.vr["Np"], s.vr["Nc"]], [2000, 2000])
    expect_error(s.fmu.enterInitializationMode, log, "`Np`", "500")
    s.close()


def test_a_state_captured_in_the_error_state_round_trips(fmus, log):
    s = Slave(fmus[1], log)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.setInteger([s.vr["Nc"], s.vr["constrained_moves"]], [6, 8])
    expect_error(s.fmu.enterInitializationMode, log, "constrained_moves")
    state = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(state)
    again = s.fmu.deSerializeFMUstate(blob)      # every state the FMU hands out comes back
    s.fmu.setFMUstate(again)
    s.fmu.reset()                                # and the instance is usable after a reset
    s.start()
    assert s.get("T_vf") == [0.0]
    s.fmu.freeFMUstate(state)
    s.fmu.freeFMUstate(again)
    s.close()


@pytest.mark.parametrize("logging_on", [False, True])
def test_hildreth_stopping_at_its_limit_is_visible_and_warned_once(fmus, log, logging_on):
    """The output says it at every sample; the log says it once, and only with logging on
    (with it off the FMU may call the logger only for a call that fails)."""
    plant = Slave(fmus[0], log, "plant").start(sigma_z=1e-3, sigma_theta=1e-3, seed=0)
    ctl = Slave(fmus[1], log, "controller", logging_on).start(feedback=1, qp_max_iter=2)
    unconverged = 0
    for k in range(300):
        z, w, theta, q, zm, thm = plant.get("z", "w", "theta", "q", "z_meas", "theta_meas")
        ctl.set(z_meas=zm, theta_meas=thm, w_meas=w, q_meas=q)
        u = ctl.get("T_vf", "T_vr")
        unconverged += ctl.fmu.getInteger([ctl.vr["qp_converged"]])[0] == 0
        plant.set(T_vf=u[0], T_vr=u[1])
        plant.fmu.doStep(k * 0.1, 0.1)
        ctl.fmu.doStep(k * 0.1, 0.1)
    warnings = [m for s, _, m in log.messages if s == 1]
    assert unconverged > 10, unconverged
    if logging_on:
        assert len(warnings) == 1 and "iteration limit (qp_max_iter = 2)" in warnings[0], warnings
    else:
        assert log.messages == []
    plant.close()
    ctl.close()

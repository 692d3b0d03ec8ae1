"""What FMI 3.0 adds or does differently, driven through fmpy's FMU3Slave: typed access (Float64,
Int32, UInt64, Int64 for Enumerations, Boolean), the 64-bit seed, fmi3DoStep's out-arguments,
the independent variable `time`, FMU states, and the refusals of what these FMUs do not have;
and the enumerations both versions declare."""

import os
import shutil
import subprocess
import sys

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback
from fmpy.fmi1 import FMICallException

from fmpy_cosim import choices

MODES = ["full-state", "difference", "polynomial", "kalman", "poly-kalman"]


class Slave3:
    """An FMU3Slave with a recording logger and variables by name."""

    def __init__(self, path, name="s", event_mode=False, token=None):
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []
        self.fmu = FMU3Slave(guid=token or self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)

        def logger(env, status, category, message):
            self.messages.append((status, message.decode()))
        self.fmu.instantiate(eventModeUsed=event_mode, logMessage=logger)

    def errors(self):
        return "\n".join(m for s, m in self.messages if s >= 3)

    def init(self, **params):
        for k, v in params.items():
            self.fmu.setFloat64([self.vr[k]], [float(v)])
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()
        return self

    def close(self):
        try:
            self.fmu.freeInstance()
        finally:
            shutil.rmtree(self.dir, ignore_errors=True)


def expect_error(call, slave, *needles):
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == 3, f"status {e.value.status}, expected fmi3Error"
    for n in needles:
        assert n in slave.errors(), f"`{n}` not in the log:\n{slave.errors()}"


@pytest.fixture
def plant(fmus3):
    s = Slave3(fmus3[0], "plant")
    yield s
    s.close()


@pytest.fixture
def controller(fmus3):
    s = Slave3(fmus3[1], "controller")
    yield s
    s.close()


def test_fmpy_validation_reports_nothing_for_all_four_fmus(fmus, fmus3):
    from fmpy.validation import validate_fmu
    for path in (*fmus, *fmus3):
        assert validate_fmu(path) == [], path


@pytest.mark.parametrize("version", [2, 3])
def test_choices_are_enumerations_whose_items_are_the_names(fmus, fmus3, version):
    md = read_model_description((fmus if version == 2 else fmus3)[1])
    v = {x.name: x for x in md.modelVariables}
    assert v["feedback"].type == "Enumeration" and v["feedback"].declaredType.name == "FeedbackMode"
    assert choices(v["feedback"]) == {m: i for i, m in enumerate(MODES)}
    assert choices(v["qp_solver"]) == {"hildreth": 0, "active-set": 1}
    # The names are no longer kept in a description string.
    assert "one of" not in v["feedback"].description
    assert all(item.description for item in v["feedback"].declaredType.items)


def test_fmi2_gives_each_enumeration_an_integer_view_for_tools_without_enumerations(fmus):
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(fmus[1])
    v = {x.name: x for x in md.modelVariables}
    for name in ("feedback", "qp_solver"):
        view = v[name + "_index"]
        # Integer and Enumeration are one base type in FMI 2.0: the same value reference makes
        # them alias variables, one value. The Enumeration is the parameter with the start; the
        # view is a calculated parameter (an alias set has one of each, FMI 2.0.4 §2.2.7).
        assert (view.type, view.valueReference, view.start) == ("Integer", v[name].valueReference, None)
        assert (view.causality, view.variability, view.initial) == ("calculatedParameter", "fixed", "calculated")
        assert v[name].start is not None and v[name].causality == "parameter"
    directory = extract(fmus[1])
    try:
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier="MpcDepthPitch", instanceName="view")
        fmu.instantiate()
        fmu.setInteger([v["feedback_index"].valueReference], [3])
        assert fmu.getInteger([v["feedback"].valueReference]) == [3]
        fmu.freeInstance()
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    # FMI 3.0 tools read Enumerations: no view there.
    fmi3_controller = read_model_description(fmus[1].replace("/fmu/", "/fmu/fmi3/"))
    assert "feedback_index" not in {x.name for x in fmi3_controller.modelVariables}


def test_fmpy_info_reads_the_fmi3_pair_with_both_platforms(fmus3):
    for path in fmus3:
        fmpy = os.path.join(os.path.dirname(sys.executable), "fmpy")
        out = subprocess.run([fmpy, "info", path], capture_output=True, text=True, check=True).stdout
        assert "FMI Version        3.0" in out and "Co-Simulation" in out, out
        # fmpy names the platform tuples x86_64-linux and x86_64-windows by FMI 2.0's names.
        assert "linux64" in out and "win64" in out, out


def test_the_types_fmi3_adds(plant, controller, fmus3):
    md = read_model_description(fmus3[0])
    types = {v.name: v.type for v in md.modelVariables}
    assert types["seed"] == "UInt64" and types["time"] == "Float64"
    types = {v.name: v.type for v in read_model_description(fmus3[1]).modelVariables}
    assert (types["qp_converged"], types["qp_iterations"], types["Np"]) == ("Boolean", "Int32", "Int32")
    controller.init()
    assert controller.fmu.getBoolean([controller.vr["qp_converged"]]) == [True]
    assert controller.fmu.getInt32([controller.vr["Np"]]) == [80]
    assert controller.fmu.getInt64([controller.vr["feedback"]]) == [0]
    expect_error(lambda: controller.fmu.getInt32([controller.vr["qp_converged"]]), controller,
                 "`qp_converged`", "is a Boolean", "fmi3GetInt32")


def test_the_full_64_bit_seed_draws_its_own_noise(fmus3):
    def first_measurements(seed):
        s = Slave3(fmus3[0], "plant")
        try:
            s.fmu.setUInt64([s.vr["seed"]], [seed])
            s.init(sigma_z=1e-3, sigma_theta=1e-3)
            assert s.fmu.getUInt64([s.vr["seed"]]) == [seed]
            return s.fmu.getFloat64([s.vr["z_meas"], s.vr["theta_meas"]])
        finally:
            s.close()
    low, high = first_measurements(12345), first_measurements(2**63 + 12345)
    assert low != high                                   # the top bit is not dropped
    assert first_measurements(2**64 - 1) == first_measurements(2**64 - 1)


def test_an_enumeration_is_set_by_index_and_refuses_others(fmus3):
    s = Slave3(fmus3[1], "controller")
    try:
        s.fmu.setInt64([s.vr["feedback"]], [2])
        assert s.fmu.getInt64([s.vr["feedback"]]) == [2]
        expect_error(lambda: s.fmu.setInt64([s.vr["feedback"]], [5]), s,
                     "parameter `feedback` = 5 is not one of 0 (full-state), 1 (difference)")
    finally:
        s.close()


def test_do_step_reports_a_completed_step_and_time_follows(plant):
    plant.init()
    assert plant.fmu.getFloat64([plant.vr["time"]]) == [0.0]
    for k in range(3):
        event, terminate, early, reached = plant.fmu.doStep(currentCommunicationPoint=0.1 * k,
                                                            communicationStepSize=0.1)
        assert (event, terminate, early) == (False, False, False)
        assert reached == 0.1 * k + 0.1
    assert plant.fmu.getFloat64([plant.vr["time"]]) == [reached]
    expect_error(lambda: plant.fmu.setFloat64([plant.vr["time"]], [0.0]), plant, "`time` is the independent variable")


def test_parameters_are_fixed_in_step_mode(controller):
    controller.init()
    expect_error(lambda: controller.fmu.setFloat64([controller.vr["r_w"]], [1.0]), controller,
                 "`r_w` is fixed", "fmi3ExitInitializationMode", "Step Mode")


def test_what_these_fmus_do_not_have_is_refused_with_the_reason(fmus3, controller):
    controller.init()
    expect_error(controller.fmu.enterEventMode, controller, "hasEventMode is false")
    expect_error(controller.fmu.enterStepMode, controller, "hasEventMode is false")
    with pytest.raises(Exception, match="Failed to instantiate"):
        Slave3(fmus3[1], "evented", event_mode=True)
    with pytest.raises(Exception, match="Failed to instantiate"):
        Slave3(fmus3[1], "stale", token="{00000000-0000-0000-0000-000000000000}")


def test_a_call_before_initialisation_names_the_state(plant):
    expect_error(lambda: plant.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1), plant,
                 "fmi3DoStep is not allowed in state `Instantiated`")


@pytest.mark.parametrize("feedback", [2, 3])
def test_fmu_state_save_serialise_and_restore_continue_bit_for_bit(fmus3, feedback):
    plant, ctl = Slave3(fmus3[0], "plant"), Slave3(fmus3[1], "controller")
    try:
        plant.fmu.setUInt64([plant.vr["seed"]], [7])
        plant.init(sigma_z=1e-3, sigma_theta=1e-3)
        ctl.fmu.setInt64([ctl.vr["feedback"]], [feedback])
        ctl.init(sigma_z_model=1e-3, sigma_theta_model=1e-3)
        ins = [ctl.vr[n] for n in ("z_meas", "theta_meas", "w_meas", "q_meas")]

        def run(k0, n):
            out = []
            for k in range(k0, k0 + n):
                y = plant.fmu.getFloat64([plant.vr[n] for n in ("z_meas", "theta_meas", "w", "q")])
                ctl.fmu.setFloat64(ins, y)
                u = ctl.fmu.getFloat64([ctl.vr["T_vf"], ctl.vr["T_vr"]])
                plant.fmu.setFloat64([plant.vr["T_vf"], plant.vr["T_vr"]], u)
                plant.fmu.doStep(currentCommunicationPoint=0.1 * k, communicationStepSize=0.1)
                ctl.fmu.doStep(currentCommunicationPoint=0.1 * k, communicationStepSize=0.1)
                out.append((*y, *u))
            return out
        run(0, 20)
        saved = [ctl.fmu.serializeFMUState(ctl.fmu.getFMUState()), plant.fmu.serializeFMUState(plant.fmu.getFMUState())]
        first = run(20, 30)
        ctl.fmu.setFMUState(ctl.fmu.deserializeFMUState(saved[0]))
        plant.fmu.setFMUState(plant.fmu.deserializeFMUState(saved[1]))
        assert run(20, 30) == first
    finally:
        plant.close()
        ctl.close()


def test_fmi3_and_fmi2_fly_the_same_loop_bit_for_bit(fmus, fmus3):
    from fmpy_cosim import cosimulate
    for mode in ("difference", "kalman"):
        assert cosimulate(*fmus3, feedback=mode, sigma=1e-3, seed=4, duration=20.0) == \
            cosimulate(*fmus, feedback=mode, sigma=1e-3, seed=4, duration=20.0), mode


def test_the_example_script_runs_the_fmi3_pair(fmus3, tmp_path):
    root = os.path.join(os.path.dirname(__file__), "..")
    subprocess.run([sys.executable, os.path.join(root, "examples", "fmpy_cosim.py"), "--fmu-dir",
                    os.path.dirname(fmus3[0]), "--feedback", "polynomial", "--sigma", "1e-3", "--duration", "10",
                    "--out", str(tmp_path)], check=True, capture_output=True)
    assert (tmp_path / "trajectory.csv").read_text().count("\n") == 102

"""Rules of the FMI standard that hold in both versions, each driven through fmpy on the
shipped FMUs, in FMI 2.0 and FMI 3.0: no step past the stop time, no logger call with logging
off for a call that does not fail, a literal '#' written '##', FMU states freed with their
instance, and the model descriptions' alias sets and initial dependencies."""

import os
import shutil
import xml.etree.ElementTree as ET
import zipfile
from collections import defaultdict

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave


class Unit:
    """One instance of either version, with every log line it sent: (status, category, text)."""

    def __init__(self, path, version, logging_on=False, directory=None, name="unit"):
        self.md = read_model_description(path)
        self.version = version
        self.owns_directory = directory is None
        self.dir = directory or extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.lines = []
        identifier = self.md.coSimulation.modelIdentifier
        if version == 2:
            from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=identifier,
                                 instanceName=name)
            self.callbacks = fmi2CallbackFunctions()
            self.callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda env, name, status, category, message:
                    self.lines.append((status, category.decode(), message.decode())))
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        else:
            self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir, modelIdentifier=identifier,
                                 instanceName=name)
            self.fmu.instantiate(loggingOn=logging_on, logMessage=lambda env, status, category, message:
                                 self.lines.append((status, category.decode(), message.decode())))

    def set(self, name, value):
        vr = [self.vr[name]]
        if self.version == 2:
            (self.fmu.setInteger if isinstance(value, int) else self.fmu.setReal)(vr, [value])
        elif self.types[name] in ("Float64", "Real"):
            self.fmu.setFloat64(vr, [float(value)])
        else:
            self.fmu.setInt32(vr, [value])

    def start(self, stop=None, **params):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0, stopTime=stop)
        for name, value in params.items():
            self.set(name, value)
        if self.version == 2:
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0, stopTime=stop)
        self.fmu.exitInitializationMode()
        return self

    def step(self, t, h):
        return self.fmu.doStep(t, h)

    def errors(self):
        return [m for s, _, m in self.lines if s >= 3]

    def close(self):
        self.fmu.freeInstance()
        if self.owns_directory:
            shutil.rmtree(self.dir, ignore_errors=True)


def expect_error(call, unit, needle):
    with pytest.raises(FMICallException) as e:
        call()
    assert e.value.status == 3, f"status {e.value.status}, expected Error"
    assert any(needle in m for m in unit.errors()), unit.errors()


@pytest.mark.parametrize("which", [0, 1], ids=["plant", "controller"])
def test_no_step_ends_past_the_stop_time(both_fmus, which):
    version, pair = both_fmus
    unit = Unit(pair[which], version)
    try:
        unit.start(stop=0.05)
        expect_error(lambda: unit.step(0.0, 0.1), unit, "ends at 0.1, past the stop time 0.05")
        for stop in (0.1, 0.1 - 1e-12):   # exactly at it, and within the tolerance
            unit.fmu.reset()
            unit.start(stop=stop)
            unit.step(0.0, 0.1)
        unit.fmu.reset()
        unit.start(stop=0.1 - 1e-6)
        expect_error(lambda: unit.step(0.0, 0.1), unit, "past the stop time")
        # A run of 300 steps of 0.1 s to a stop time of 30 s, the time summed as masters do.
        unit.fmu.reset()
        unit.start(stop=30.0)
        t = 0.0
        for _ in range(300):
            unit.step(t, 0.1)
            t += 0.1
    finally:
        unit.close()


@pytest.mark.parametrize("logging_on", [False, True])
def test_a_warning_goes_to_the_logger_only_with_logging_on(both_fmus, logging_on):
    """The issue's reproducer: the QP stops at its iteration limit in the first step."""
    version, pair = both_fmus
    unit = Unit(pair[1], version, logging_on)
    try:
        unit.start(qp_max_iter=1)
        unit.set("z_ref", 10.0)
        unit.step(0.0, 0.1)
        warnings = [(c, m) for s, c, m in unit.lines if s == 1]
        if logging_on:
            assert len(warnings) == 1 and warnings[0][0] == "logStatusWarning", unit.lines
            assert "iteration limit" in warnings[0][1]
        else:
            assert unit.lines == []
        # The output says it whatever the log does.
        converged = unit.vr["qp_converged"]
        assert (unit.fmu.getInteger if version == 2 else unit.fmu.getBoolean)([converged]) in ([0], [False])
        # With logging on and only the error category enabled, no warning either.
        unit.fmu.reset()
        unit.fmu.setDebugLogging(True, ["logStatusError"])
        before = len(unit.lines)
        unit.start(qp_max_iter=1)
        unit.set("z_ref", 10.0)
        unit.step(0.0, 0.1)
        assert unit.lines[before:] == []
    finally:
        unit.close()


def test_a_hash_sign_in_a_message_is_doubled(both_fmus):
    version, pair = both_fmus
    unit = Unit(pair[0], version)
    try:
        expect_error(lambda: unit.fmu.setDebugLogging(True, ["cat#x"]), unit, "unknown log category `cat##x`")
        assert all("#" not in m.replace("##", "") for _, _, m in unit.lines), unit.lines
    finally:
        unit.close()


@pytest.mark.parametrize("which", [0, 1], ids=["plant", "controller"])
def test_states_are_freed_with_their_instance_and_refused_after(both_fmus, which):
    version, pair = both_fmus
    # Both instances from one directory: one shared library, so the pointer is one it made.
    directory = extract(pair[which])
    try:
        other = Unit(pair[which], version, directory=directory, name="other").start()
        for _ in range(20):
            held = Unit(pair[which], version, directory=directory, name="held").start()
            states = [held.fmu.getFMUState() for _ in range(3)]
            held.fmu.freeInstance()   # the states go with it
        expect_error(lambda: other.fmu.setFMUState(states[0]), other, "is freed (by freeFMUState, or with the instance")
        other.fmu.freeInstance()
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def test_an_alias_set_has_one_start_and_one_settable_variable(fmus):
    """FMI 2.0.4 §2.2.7, as a model description checker reads it."""
    for path in fmus:
        sets = defaultdict(list)
        for v in read_model_description(path).modelVariables:
            sets[("Integer" if v.type == "Enumeration" else v.type, v.valueReference)].append(v)
        for key, alias_set in sets.items():
            names = [v.name for v in alias_set]
            assert sum(v.start is not None for v in alias_set) <= 1, names
            assert sum(v.causality in ("parameter", "input") for v in alias_set) <= 1, names


def test_the_plants_initial_outputs_depend_on_parameters_only(fmus, fmus3):
    for path in (fmus[0], fmus3[0]):
        md = read_model_description(path)
        parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
        assert md.initialUnknowns, path
        for u in md.initialUnknowns:
            assert u.dependencies, (path, u.variable.name)
            assert {d.name for d in u.dependencies} <= parameters, (path, u.variable.name)


def test_the_fmi3_enumeration_types_carry_no_description(fmus3):
    """fmpy up to 0.3.20 cannot read an EnumerationType with a description."""
    with zipfile.ZipFile(fmus3[1]) as z:
        md = ET.fromstring(z.read("modelDescription.xml"))
    types = md.findall("TypeDefinitions/EnumerationType")
    assert types and all("description" not in t.attrib for t in types)
    assert all(item.get("description") for t in types for item in t.findall("Item"))


def test_the_ssp_carries_omsimulators_master(fmus):
    ssp = os.path.join(os.path.dirname(fmus[0]), "DepthPitchLoop.ssp")
    with zipfile.ZipFile(ssp) as z:
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
    master = ssd.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']"
                      "/oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", ns)
    assert master is not None and float(master.get("stepSize")) == 0.1
    # The annotation closes the system: after its connections, as SSP 1.0 orders them.
    assert [c.tag.split("}")[1] for c in ssd.find("ssd:System", ns)] == ["Elements", "Connections", "Annotations"]

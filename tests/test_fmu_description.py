"""The FMUs as a foreign tool sees them: fmpy's validation, `fmpy info`, the capability flags."""

import os
import subprocess
import sys

from fmpy import read_model_description
from fmpy.validation import validate_fmu


def test_fmpy_validation_reports_no_problem(fmus):
    for path in fmus:
        assert validate_fmu(path) == [], path


def test_capability_flags_are_the_ones_implemented(fmus):
    plant, controller = (read_model_description(p) for p in fmus)
    assert plant.modelName == "Delphin2DepthPitch" and controller.modelName == "MpcDepthPitch"
    assert plant.coSimulation.modelIdentifier == "Delphin2DepthPitch"
    assert controller.coSimulation.modelIdentifier == "MpcDepthPitch"
    for md in (plant, controller):
        cs = md.coSimulation
        assert md.modelExchange is None
        assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
        assert cs.canBeInstantiatedOnlyOncePerProcess is False
        assert cs.canHandleVariableCommunicationStepSize
        assert not cs.providesDirectionalDerivative
        de = md.defaultExperiment
        assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 120.0, 0.1)


def test_every_variable_has_a_description_and_every_real_a_unit(fmus):
    for path in fmus:
        md = read_model_description(path)
        for v in md.modelVariables:
            assert v.description, v.name
            if v.type == "Real":
                unit = v.unit or (v.declaredType.unit if v.declaredType else None)
                assert unit, f"{v.name} has no unit"
        pitch = [v for v in md.modelVariables if "theta" in v.name and v.type == "Real"]
        assert pitch and all(v.declaredType.displayUnit == "deg" for v in pitch)


def test_model_structure_lists_the_true_dependencies(fmus):
    plant, controller = (read_model_description(p) for p in fmus)
    assert {u.variable.name for u in plant.outputs} == {"z", "w", "theta", "q", "z_meas", "theta_meas"}
    assert all(u.dependencies == [] for u in plant.outputs)   # no direct feedthrough
    inputs = {v.name for v in controller.modelVariables if v.causality == "input"}
    for u in controller.outputs:
        assert {d.name for d in u.dependencies} == inputs, u.variable.name


def test_fmpy_info_shows_units_descriptions_experiment_and_flags(fmus):
    fmpy = os.path.join(os.path.dirname(sys.executable), "fmpy")
    out = subprocess.run([fmpy, "info", fmus[1]], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    for needle in ["MpcDepthPitch", "Co-Simulation", "Stop Time", "120", "Step Size", "0.1",
                   "z_meas", "Measured depth", " m ", "T_vf", " N "]:
        assert needle in text, f"`{needle}` not in fmpy info:\n{text}"

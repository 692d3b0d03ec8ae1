#!/usr/bin/env python3
"""Run the Delphin2 plant and MPC controller FMUs in libcosim (through libcosimpy), either from
the SSP system `target/fmu/DepthPitchLoop.ssp` or wired by its API, and write the samples.

libcosim's fixed-step master is Jacobi-style: every FMU steps, then outputs are passed to the
inputs. The controller holds its last committed command until its inputs of a new sample are set,
so the plant flies each command one sample later: the loop is `cosim run --delay-steps 1`.

    python examples/libcosim_cosim.py --ssp target/fmu/DepthPitchLoop.ssp --out out/libcosim.csv
    python examples/libcosim_cosim.py --fmu-dir target/fmu --feedback kalman --sigma 1e-3 --seed 0 \\
        --out out/libcosim.csv

Writes a CSV with t, the plant's z, w, theta, q, z_meas, theta_meas and the controller's
T_vf, T_vr, dT_vf, dT_vr, each row read after the step that reaches t.
"""

import argparse
import csv
import io
import os
import zipfile
from xml.etree import ElementTree

from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

KALMAN_SIGMA_FLOOR = 1e-5   # as `cosim`: keeps the filter's R positive definite at σ = 0
STEP_NS = 100_000_000        # 0.1 s, libcosim counts time in integer nanoseconds


def choice(archive, member, parameter, name):
    """The value of an Enumeration parameter given by `name`, from the items of its declared type
    in the FMU's own description. `archive` is the FMU, or the .ssp holding it as `member`."""
    with zipfile.ZipFile(archive) as z:
        fmu = io.BytesIO(z.read(member)) if member else archive
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    variable = next(v for v in root.iter("ScalarVariable") if v.get("name") == parameter)
    declared = variable.find("Enumeration").get("declaredType")
    simple_type = next(t for t in root.iter("SimpleType") if t.get("name") == declared)
    names = {item.get("name"): int(item.get("value")) for item in simple_type.iter("Item")}
    if name not in names:
        raise SystemExit(f"unknown {parameter} `{name}` (the FMU lists {', '.join(names)})")
    return names[name]


def references(execution, index):
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def real_outputs(execution, index):
    """The Real outputs of a slave, in the order of its model description."""
    return [v.name.decode() for v in execution.slave_variables(index)
            if v.causality == CosimVariableCausality.OUTPUT.value and v.type == CosimVariableType.REAL.value]


def from_api(fmu_dir, feedback, sigma, seed, z_ref=1.0, theta_ref=0.0):
    """Both FMUs added and connected by the API; full-state feedback gets the true z, theta."""
    ex = CosimExecution.from_step_size(STEP_NS)
    plant = ex.add_local_slave(CosimLocalSlave(os.path.join(fmu_dir, "Delphin2DepthPitch.fmu"), "plant"))
    controller_fmu = os.path.join(fmu_dir, "MpcDepthPitch.fmu")
    controller = ex.add_local_slave(CosimLocalSlave(controller_fmu, "controller"))
    p, c = references(ex, plant), references(ex, controller)
    measured = {"z": "z", "theta": "theta"} if feedback == "full-state" else {"z": "z_meas", "theta": "theta_meas"}
    wiring = [(plant, p[measured["z"]], controller, c["z_meas"]),
              (plant, p[measured["theta"]], controller, c["theta_meas"]),
              (plant, p["w"], controller, c["w_meas"]), (plant, p["q"], controller, c["q_meas"]),
              (controller, c["T_vf"], plant, p["T_vf"]), (controller, c["T_vr"], plant, p["T_vr"])]
    for source, output, target, input_ in wiring:
        assert ex.connect_real_variables(source, output, target, input_) == 0
    for name, value in [("sigma_z", sigma), ("sigma_theta", sigma)]:
        ex.real_initial_value(plant, p[name], float(value))
    ex.integer_initial_value(plant, p["seed"], int(seed))
    # libcosim 0.11 does not read FMI 2.0 Enumerations: the mode is set through the Integer view.
    ex.integer_initial_value(controller, c["feedback_index"], choice(controller_fmu, None, "feedback", feedback))
    for name, value in [("sigma_z_model", max(sigma, KALMAN_SIGMA_FLOOR)),
                        ("sigma_theta_model", max(sigma, KALMAN_SIGMA_FLOOR)),
                        ("z_ref", z_ref), ("theta_ref", theta_ref)]:
        ex.real_initial_value(controller, c[name], float(value))
    return ex, plant, controller


def from_ssp(ssp_path, feedback=None):
    """The SSP system as shipped (its parameter set: the paper's Fig. 7 scenario); `feedback`
    overrides the controller's mode (the wiring feeds it the measured depth and pitch)."""
    ex = CosimExecution.from_ssp_file(ssp_path)
    plant = ex.slave_index_from_instance_name("plant")
    controller = ex.slave_index_from_instance_name("controller")
    # libcosim 0.11 reads no FMI 2.0 Enumeration, so it skips the .ssp's binding of `feedback`
    # (with a warning). The mode goes through its Integer view, an alias: the same variable.
    if feedback is not None:
        index = choice(ssp_path, "resources/MpcDepthPitch.fmu", "feedback", feedback)
    else:
        index = bound_integer(ssp_path, "controller", "feedback")
    ex.integer_initial_value(controller, references(ex, controller)["feedback_index"], index)
    return ex, plant, controller


def bound_integer(ssp_path, component, parameter):
    """The Integer value the .ssp binds to `component`'s `parameter`."""
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    with zipfile.ZipFile(ssp_path) as z:
        root = ElementTree.fromstring(z.read("SystemStructure.ssd"))
    element = root.find(f".//ssd:Component[@name='{component}']//ssv:Parameter[@name='{parameter}']/ssv:Integer", ns)
    if element is None:
        raise SystemExit(f"{ssp_path} binds no Integer `{parameter}` to `{component}`")
    return int(element.get("value"))


def simulate(ex, plant, controller, duration=120.0):
    """Steps the execution to `duration` and returns one dict per step, read after it."""
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    p, c = references(ex, plant), references(ex, controller)
    plant_out, controller_out = real_outputs(ex, plant), real_outputs(ex, controller)
    p_refs, c_refs = [p[n] for n in plant_out], [c[n] for n in controller_out]
    rows = []
    for k in range(1, round(duration / 0.1) + 1):
        assert ex.step(1), f"libcosim failed at step {k}"
        values = observer.last_real_values(plant, p_refs) + observer.last_real_values(controller, c_refs)
        rows.append(dict(zip(["t"] + plant_out + controller_out, [k * 0.1] + list(values))))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ssp", help="run this .ssp (otherwise the FMUs of --fmu-dir by the API)")
    ap.add_argument("--fmu-dir", default="target/fmu")
    ap.add_argument("--feedback",
                    help="a name of the controller's `feedback` parameter; default: polynomial (the .ssp's own)")
    ap.add_argument("--sigma", type=float, default=1e-3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    log_output_level(CosimLogLevel.WARNING)
    if a.ssp:
        ex, plant, controller = from_ssp(a.ssp, a.feedback)
    else:
        ex, plant, controller = from_api(a.fmu_dir, a.feedback or "polynomial", a.sigma, a.seed)
    rows = simulate(ex, plant, controller, a.duration)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    tmp = a.out + ".partial"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: repr(v) for k, v in r.items()})
    os.replace(tmp, a.out)


if __name__ == "__main__":
    main()

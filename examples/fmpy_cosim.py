#!/usr/bin/env python3
"""Co-simulate the Delphin2 plant FMU and the MPC controller FMU with fmpy (FMI 2.0's FMU2Slave
or FMI 3.0's FMU3Slave, whichever version the FMUs are).

The loop follows the step order of docs/model.md §3, the same as `cosim run`, so for equal parameters
and seed the trajectory is bit-for-bit that of `cosim run` (and `cosim run --via-fmu`):

  1. read the plant outputs at t
  2. set them as controller inputs, read the thrust commands
  3. set the (optionally delayed) commands as plant inputs
  4. doStep the plant, then the controller

    python examples/fmpy_cosim.py --feedback polynomial --sigma 1e-3 --seed 0 --out out/fmpy
    python examples/fmpy_cosim.py --fmu-dir target/fmu/fmi3 --feedback polynomial --out out/fmpy3

writes trajectory.csv (the columns of `cosim run`) and, with matplotlib installed, trajectory.png.
"""

import argparse
import csv
import math
import os
import shutil

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

COLUMNS = ["t", "z", "w", "theta", "q", "z_meas", "theta_meas", "z_ref", "theta_ref",
           "T_vf", "T_vr", "dT_vf", "dT_vr", "qp_iterations"]
# The Kalman filter is told the sensor σ, with a floor that keeps its covariance positive
# definite at σ = 0 (as `cosim` does).
KALMAN_SIGMA_FLOOR = 1e-5


def choices(variable):
    """The items of an Enumeration variable, name -> value, from its declared type."""
    return {item.name: int(item.value) for item in variable.declaredType.items}


# The element names of each version for what the loop reads: (real, count).
TYPES = {"2": ("Real", "Integer"), "3": ("Float64", "Int32")}


class Unit:
    """One FMU instance of either FMI version, with variables read and written by name."""

    def __init__(self, path, instance_name, parameters, start_time=0.0):
        self.description = read_model_description(path)
        self.version = self.description.fmiVersion[0]
        self.directory = extract(path)
        self.variables = {v.name: v for v in self.description.modelVariables}
        slave = FMU3Slave if self.version == "3" else FMU2Slave
        self.fmu = slave(guid=self.description.guid,
                         unzipDirectory=self.directory,
                         modelIdentifier=self.description.coSimulation.modelIdentifier,
                         instanceName=instance_name)
        self.fmu.instantiate()
        if self.version == "2":
            self.fmu.setupExperiment(startTime=start_time)
        for name, value in parameters.items():
            self.set(name, value)
        if self.version == "3":
            self.fmu.enterInitializationMode(startTime=start_time)
        else:
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def refs(self, names):
        return [self.variables[n].valueReference for n in names]

    def names(self, causality, kind=None):
        """The variables of one causality (and kind: "real" or "count"), in the order of the model
        description."""
        wanted = None if kind is None else TYPES[self.version][0 if kind == "real" else 1]
        return [v.name for v in self.description.modelVariables
                if v.causality == causality and wanted in (None, v.type)]

    def get_reals(self, refs):
        return self.fmu.getFloat64(refs) if self.version == "3" else self.fmu.getReal(refs)

    def set_reals(self, refs, values):
        if self.version == "3":
            self.fmu.setFloat64(refs, values)
        else:
            self.fmu.setReal(refs, values)

    def get_counts(self, refs):
        return self.fmu.getInt32(refs) if self.version == "3" else self.fmu.getInteger(refs)

    def set(self, name, value):
        v = self.variables[name]
        if v.type == "Enumeration":                 # by name ("polynomial") or by value
            value = choices(v)[value] if isinstance(value, str) else int(value)
            if self.version == "3":
                self.fmu.setInt64([v.valueReference], [value])
            else:
                self.fmu.setInteger([v.valueReference], [value])
        elif v.type in ("Integer", "Int32"):
            (self.fmu.setInt32 if self.version == "3" else self.fmu.setInteger)([v.valueReference], [int(value)])
        elif v.type == "UInt64":
            self.fmu.setUInt64([v.valueReference], [int(value)])
        else:
            self.set_reals([v.valueReference], [float(value)])

    def do_step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.directory, ignore_errors=True)


def cosimulate(plant_fmu, controller_fmu, feedback="polynomial", sigma=0.0, seed=0,
               duration=120.0, dt=0.1, delay_steps=0, z_ref=1.0, theta_ref=0.0,
               plant_parameters=None, controller_parameters=None):
    """Runs the closed loop and returns one dict per sample, t = 0 … duration."""
    plant = Unit(plant_fmu, "plant", {"sigma_z": sigma, "sigma_theta": sigma, "seed": seed,
                                      **(plant_parameters or {})})
    controller = Unit(controller_fmu, "controller", {
        "feedback": feedback, "dt": dt,
        "sigma_z_model": max(sigma, KALMAN_SIGMA_FLOOR),
        "sigma_theta_model": max(sigma, KALMAN_SIGMA_FLOOR),
        **(controller_parameters or {})})
    # The wiring: each controller input from a plant output or a constant. Full-state feedback
    # gets the true depth and pitch; the other modes get the sensor's.
    measured = {"z": "z", "theta": "theta"} if feedback == "full-state" else {"z": "z_meas", "theta": "theta_meas"}
    wiring = {"z_meas": measured["z"], "theta_meas": measured["theta"], "w_meas": "w", "q_meas": "q"}
    constants = {"z_ref": z_ref, "theta_ref": theta_ref}
    try:
        # Every variable list comes from the model descriptions, in their order.
        plant_outputs, plant_inputs = plant.names("output"), plant.names("input")
        controller_inputs = controller.names("input")
        controller_outputs = controller.names("output", "real")
        controller_counts = controller.names("output", "count")
        p_out, p_in = plant.refs(plant_outputs), plant.refs(plant_inputs)
        c_in, c_out = controller.refs(controller_inputs), controller.refs(controller_outputs)
        c_count = controller.refs(controller_counts)
        u_start = (controller_parameters or {}).get("u_start", 0.0)
        in_flight = []
        rows = []
        n = round(duration / dt)
        for k in range(n + 1):
            t = k * dt
            y = dict(zip(plant_outputs, plant.get_reals(p_out)))
            controller.set_reals(c_in, [y[wiring[n]] if n in wiring else constants[n] for n in controller_inputs])
            u = dict(zip(controller_outputs, controller.get_reals(c_out)))
            u.update(zip(controller_counts, controller.get_counts(c_count)))
            row = {"t": t, **y, **constants, **u}
            rows.append({c: row[c] for c in COLUMNS})
            if k == n:
                break
            in_flight.append([u[name] for name in plant_inputs])   # the commands named as the plant's inputs
            applied = in_flight.pop(0) if len(in_flight) > delay_steps else [u_start, u_start]
            plant.set_reals(p_in, applied)
            plant.do_step(t, dt)
            controller.do_step(t, dt)
        return rows
    finally:
        plant.close()
        controller.close()


def population_std(values):
    mean = sum(values) / len(values)
    return math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))


def statistics(rows):
    """σ of true depth, true pitch and Δu (both thrusters pooled) over t >= 25% of the run."""
    n = len(rows) - 1
    window = rows[(n + 3) // 4:]
    return {
        "sigma_z": population_std([r["z"] for r in window]),
        "sigma_theta": population_std([r["theta"] for r in window]),
        "sigma_du": population_std([x for r in window for x in (r["dT_vf"], r["dT_vr"])]),
    }


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu-dir", default=os.path.join(here, "..", "target", "fmu"),
                    help="where the two FMUs are: target/fmu (FMI 2.0) or target/fmu/fmi3 (FMI 3.0)")
    ap.add_argument("--plant", help="the plant FMU (default: Delphin2DepthPitch.fmu in --fmu-dir)")
    ap.add_argument("--controller", help="the controller FMU (default: MpcDepthPitch.fmu in --fmu-dir)")
    ap.add_argument("--feedback", default="polynomial",
                    help="a name the controller's `feedback` parameter lists (full-state, difference, polynomial, ...)")
    ap.add_argument("--sigma", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--delay-steps", type=int, default=0)
    ap.add_argument("--out", default="out/fmpy")
    args = ap.parse_args()
    args.plant = args.plant or os.path.join(args.fmu_dir, "Delphin2DepthPitch.fmu")
    args.controller = args.controller or os.path.join(args.fmu_dir, "MpcDepthPitch.fmu")

    rows = cosimulate(args.plant, args.controller, args.feedback, args.sigma, args.seed,
                      args.duration, delay_steps=args.delay_steps)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "trajectory.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows({k: repr(v) for k, v in r.items()} for r in rows)
    print(statistics(rows))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    t = [r["t"] for r in rows]
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(9, 10))
    ax[0].plot(t, [r["z"] for r in rows], label="z")
    ax[0].plot(t, [r["z_ref"] for r in rows], "--", label="z_ref")
    ax[0].set_ylabel("depth z [m]")
    ax[1].plot(t, [math.degrees(r["theta"]) for r in rows], label="θ")
    ax[1].set_ylabel("pitch θ [deg]")
    ax[2].plot(t, [r["T_vf"] for r in rows], label="T_vf")
    ax[2].plot(t, [r["T_vr"] for r in rows], label="T_vr")
    ax[2].set_ylabel("thrust [N]")
    ax[3].plot(t, [r["dT_vf"] for r in rows], label="ΔT_vf")
    ax[3].plot(t, [r["dT_vr"] for r in rows], label="ΔT_vr")
    ax[3].set_ylabel("Δu [N]")
    ax[3].set_xlabel("t [s]")
    for a in ax:
        a.legend(loc="upper right")
        a.grid(True)
    fig.suptitle(f"{args.feedback} feedback, σ_n = {args.sigma}, seed {args.seed} (fmpy)")
    fig.tight_layout()
    fig.savefig(os.path.join(args.out, "trajectory.png"), dpi=100)


if __name__ == "__main__":
    main()

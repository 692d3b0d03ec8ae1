"""The two FMUs stepped together by an fmpy master (examples/fmpy_cosim.py) against `cosim`, in
both FMI versions (FMU2Slave, FMU3Slave)."""

import csv
import os

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmpy_cosim import COLUMNS, cosimulate, statistics

MODES = ["full-state", "difference", "polynomial", "kalman", "poly-kalman"]


def read_csv(path):
    with open(path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def assert_bit_identical(fmpy_rows, csv_rows, what):
    assert len(fmpy_rows) == len(csv_rows), what
    for k, (a, b) in enumerate(zip(fmpy_rows, csv_rows)):
        for c in COLUMNS:
            # Python parses Rust's shortest round-trip repr back to the same double.
            assert float(a[c]) == b[c], f"{what}: {c} differs at sample {k}: {a[c]!r} vs {b[c]!r}"


def test_noise_free_full_state_step_reaches_one_metre(fmus):
    rows = cosimulate(*fmus, feedback="full-state", sigma=0.0)
    z = np.array([r["z"] for r in rows])
    theta = np.array([r["theta"] for r in rows])
    assert len(rows) == 1201
    assert abs(z[-1] - 1.0) < 1e-3
    assert (z.max() - 1.0) / 1.0 < 0.10                       # overshoot under 10%
    outside = np.nonzero(np.abs(z - 1.0) > 0.02)[0]
    assert rows[outside[-1] + 1]["t"] < 30.0                  # settled in the 2% band
    assert np.abs(theta).max() < 0.02


def via_fmu(version):
    """`cosim` flags for a run through the FMUs of FMI version `version`."""
    return ["--via-fmu", "--fmi", str(version)]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("sigma", [0.0, 1e-3])
def test_fmpy_master_equals_cosim_bit_for_bit(both_fmus, cosim, tmp_path, mode, sigma):
    version, fmus = both_fmus
    seed = 3
    fmpy_rows = cosimulate(*fmus, feedback=mode, sigma=sigma, seed=seed)
    for via in ([], via_fmu(version)):
        out = tmp_path / ("fmu" if via else "in-process")
        cosim("run", "--feedback", mode, "--sigma", repr(sigma), "--seed", str(seed), "--out", str(out), *via)
        assert_bit_identical(fmpy_rows, read_csv(out / "trajectory.csv"), f"{mode}, σ={sigma}, {via or 'in process'}")


def test_delayed_commands_equal_cosim_bit_for_bit(fmus, cosim, tmp_path):
    fmpy_rows = cosimulate(*fmus, feedback="polynomial", sigma=1e-3, seed=1, duration=30.0, delay_steps=3)
    cosim("run", "--feedback", "polynomial", "--sigma", "1e-3", "--seed", "1", "--duration", "30",
          "--delay-steps", "3", "--out", str(tmp_path))
    assert_bit_identical(fmpy_rows, read_csv(tmp_path / "trajectory.csv"), "delay 3")


def test_polynomial_filter_beats_difference_feedback_through_the_fmus(fmus):
    def mean_stats(mode, sigma):
        stats = [statistics(cosimulate(*fmus, feedback=mode, sigma=sigma, seed=s)) for s in range(5)]
        return {k: np.mean([st[k] for st in stats]) for k in stats[0]}

    clean = mean_stats("difference", 0.0)
    diff = mean_stats("difference", 1e-3)
    poly = mean_stats("polynomial", 1e-3)
    assert diff["sigma_z"] >= 50 * clean["sigma_z"], (diff, clean)
    assert diff["sigma_z"] >= 3 * poly["sigma_z"], (diff, poly)
    assert diff["sigma_du"] >= 2 * poly["sigma_du"], (diff, poly)


def test_simulate_fmu_runs_the_plant_alone_with_an_input_table(fmus):
    # Thrusts that balance the 5 N of buoyancy and the pitch moment keep the vehicle still.
    f = 5.0 * 0.49 / 1.04
    table = np.array([(0.0, f, 5.0 - f), (20.0, f, 5.0 - f)], dtype=[("time", float), ("T_vf", float), ("T_vr", float)])
    result = simulate_fmu(fmus[0], start_values={"z_start": 2.0}, input=table, stop_time=20.0, output_interval=0.1)
    assert abs(result["z"][-1] - 2.0) < 1e-9 and abs(result["theta"][-1]) < 1e-9
    # More thrust dives the vehicle (z positive down).
    table["T_vf"] += 2.0
    table["T_vr"] += 2.0
    dive = simulate_fmu(fmus[0], input=table, stop_time=20.0, output_interval=0.1)
    assert dive["z"][-1] > 0.5 and dive["w"][-1] > 0


def test_simulate_fmu_runs_the_controller_alone_with_a_table_of_measurements(fmus):
    # The vehicle "sits" at 0.5 m: the controller pushes down, within its limits.
    table = np.array([(0.0, 0.5, 0.0), (10.0, 0.5, 0.0)],
                     dtype=[("time", float), ("z_meas", float), ("theta_meas", float)])
    result = simulate_fmu(fmus[1], start_values={"feedback": 1}, input=table, stop_time=10.0, output_interval=0.1)
    t_vf, t_vr = result["T_vf"], result["T_vr"]
    # simulate_fmu records the outputs after each doStep, before it sets the next sample's
    # inputs, so it sees the held command: u_start = 0 first, then each sample's command.
    assert t_vf[0] == 0.0 and t_vr[0] == 0.0
    t_vf, t_vr = t_vf[1:], t_vr[1:]
    for u in (t_vf, t_vr):
        assert np.all((u >= 0.7) & (u <= 10.0)), u
        assert np.all(np.abs(np.diff(u)) <= 2 + 1e-12)
    assert t_vf[-1] > 5.0 and t_vr[-1] > 5.0, (t_vf[-1], t_vr[-1])
    assert t_vr.max() == 10.0   # the thrust limit is reached and held exactly


GOLDEN = os.path.join(os.path.dirname(__file__), "golden")


def golden_lines():
    """Every case of tests/golden/cases.txt: (golden file, the cosim arguments that write it)."""
    with open(os.path.join(GOLDEN, "cases.txt")) as f:
        lines = [line for line in f if line.strip() and not line.startswith("#")]
    return [(name.strip(), command.split()) for name, command in (line.split(":", 1) for line in lines)]


def golden_cases():
    """tests/golden/cases.txt: (file, cosim subcommand, {flag: value}), the closed loops and the
    plant alone (the tuner's golden file is cosim's own; tests/golden.rs holds it to the FMUs)."""
    cases = []
    for name, words in golden_lines():
        flags, i = {}, 1
        while i < len(words):               # --flag value or --flag=value
            key, _, value = words[i].lstrip("-").partition("=")
            if not value:
                i += 1
                value = words[i]
            flags[key] = value
            i += 1
        if words[0] in ("run", "plant"):
            cases.append((name, words[0], flags))
    return cases


def drive_plant(plant_fmu, table, sigma, seed, duration, dt=0.1):
    """The plant FMU alone in fmpy, each table row held until the next (as `cosim plant`)."""
    from fmpy_cosim import Unit
    plant = Unit(plant_fmu, "plant", {"sigma_z": sigma, "sigma_theta": sigma, "seed": seed})
    try:
        outs = plant.refs(["z", "w", "theta", "q", "z_meas", "theta_meas"])
        ins = plant.refs(["T_vf", "T_vr"])
        rows = []
        for k in range(round(duration / dt) + 1):
            t = k * dt
            u = [r for r in table if r["t"] <= t + 1e-9][-1]
            values = plant.get_reals(outs)
            rows.append(dict(zip(["t", "T_vf", "T_vr", "z", "w", "theta", "q", "z_meas", "theta_meas"],
                                 [t, u["T_vf"], u["T_vr"], *values])))
            if k == round(duration / dt):
                break
            plant.set_reals(ins, [u["T_vf"], u["T_vr"]])
            plant.do_step(t, dt)
        return rows
    finally:
        plant.close()


@pytest.mark.parametrize("name,command,flags", golden_cases(), ids=[c[0] for c in golden_cases()])
def test_fmpy_reproduces_the_golden_files(both_fmus, name, command, flags):
    _, fmus = both_fmus
    golden = read_csv(os.path.join(GOLDEN, name))
    if command == "plant":
        table = read_csv(os.path.join(os.path.dirname(GOLDEN), "..", flags["thrust"]))
        rows = drive_plant(fmus[0], table, float(flags["sigma"]), int(flags["seed"]), float(flags["duration"]))
    else:
        rows = cosimulate(*fmus, feedback=flags["feedback"], sigma=float(flags["sigma"]),
                          seed=int(flags.get("seed", 0)))
    assert len(rows) == len(golden), name
    for k, (a, b) in enumerate(zip(rows, golden)):
        for c, v in b.items():
            assert float(a[c]) == v, f"{name}: {c} differs at sample {k}: {a[c]!r} vs {v!r}"


def test_the_fmus_ship_the_golden_files_as_their_reference(both_fmus):
    import zipfile
    _, fmus = both_fmus
    shipped = {fmus[0]: ["thrust_table.csv", "plant_thrust_table.csv"],
               fmus[1]: ["full_state_noise_free.csv", "polynomial_sigma_1e-3_seed_0.csv"]}
    for fmu, names in shipped.items():
        with zipfile.ZipFile(fmu) as z:
            assert "extra/reference/README.txt" in z.namelist()
            for n in names:
                with open(os.path.join(GOLDEN, n), "rb") as f:
                    assert z.read("extra/reference/" + n) == f.read(), (fmu, n)


@pytest.mark.parametrize("mode", MODES)
def test_the_active_set_solver_through_fmpy_equals_cosim_bit_for_bit(both_fmus, cosim, tmp_path, mode):
    version, fmus = both_fmus
    rows = cosimulate(*fmus, feedback=mode, sigma=1e-3, seed=2, controller_parameters={"qp_solver": "active-set"})
    for via in ([], via_fmu(version)):
        out = tmp_path / ("fmu" if via else "in-process")
        cosim("run", "--feedback", mode, "--sigma", "1e-3", "--seed", "2", "--qp-solver", "active-set",
              "--out", str(out), *via)
        assert_bit_identical(rows, read_csv(out / "trajectory.csv"), f"active set, {mode}, {via or 'in process'}")

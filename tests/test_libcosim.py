"""A second FMI importer with a Jacobi master: libcosim (through libcosimpy) runs both FMUs,
from the shipped SSP system and wired by its API. Each run is a child process, because libcosim
aborts the whole process on an FMU error instead of raising.

A Jacobi master reads the controller before it sets the inputs of the new sample, so the
controller holds its committed command and the loop is `cosim run --delay-steps 1`. libcosim's
step sizes wobble in the last bits (they come from integer nanoseconds), so the comparison is to
1e-9 m, not bit for bit.
"""

import csv
import os
import subprocess
import sys
import zipfile

import pytest

from conftest import ROOT

SSP = os.path.join(ROOT, "target", "fmu", "DepthPitchLoop.ssp")
RUNNER = os.path.join(ROOT, "examples", "libcosim_cosim.py")
MODES = ["full-state", "difference", "polynomial", "kalman", "poly-kalman"]


def read_csv(path):
    with open(path) as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def libcosim(tmp_path, *args):
    out = tmp_path / "libcosim.csv"
    run = subprocess.run([sys.executable, RUNNER, *args, "--out", str(out)], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert run.returncode == 0, f"libcosim run {args} exited {run.returncode}:\n{run.stderr[-3000:]}"
    return read_csv(out)


def one_sample_late(cosim, tmp_path, feedback, sigma, seed):
    out = tmp_path / "cosim"
    cosim("run", "--feedback", feedback, "--sigma", repr(sigma), "--seed", str(seed), "--delay-steps", "1",
          "--out", str(out))
    return read_csv(out / "trajectory.csv")


def assert_matches_delay_one(lib_rows, ref_rows, what):
    """libcosim's row read after the step to t(k) against `cosim --delay-steps 1` at sample k:
    the plant's depth within 1e-9 m, and the controller shows the command it committed at k − 1
    (the held command), never a solve from stale inputs."""
    assert len(lib_rows) == 1200 and len(ref_rows) == 1201, what
    dz = max(abs(r["z"] - ref_rows[k + 1]["z"]) for k, r in enumerate(lib_rows))
    assert dz <= 1e-9, f"{what}: max |Δz| = {dz:.3e} m against cosim run --delay-steps 1"
    du = max(abs(r["T_vf"] - ref_rows[k]["T_vf"]) + abs(r["T_vr"] - ref_rows[k]["T_vr"])
             for k, r in enumerate(lib_rows))
    assert du <= 1e-6, f"{what}: the held command differs from the committed one by {du:.3e} N"
    return dz


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("sigma", [0.0, 1e-3])
def test_libcosim_api_equals_cosim_with_one_sample_of_delay(fmus, cosim, tmp_path, mode, sigma):
    rows = libcosim(tmp_path, "--fmu-dir", os.path.dirname(fmus[0]), "--feedback", mode, "--sigma", repr(sigma),
                    "--seed", "0")
    dz = assert_matches_delay_one(rows, one_sample_late(cosim, tmp_path, mode, sigma, 0), f"{mode}, σ = {sigma}")
    print(f"libcosim API, {mode}, σ_n = {sigma}: max |Δz| = {dz:.3e} m")


@pytest.mark.parametrize("mode", [None, "difference", "kalman"])
def test_libcosim_runs_the_ssp_system(fmus, cosim, tmp_path, mode):
    assert os.path.exists(SSP), f"{SSP} is missing: run `cargo xtask fmus`"
    rows = libcosim(tmp_path, "--ssp", SSP, *(["--feedback", mode] if mode else []))
    # The .ssp's parameter set is the paper's Fig. 7: polynomial feedback, σ_n = 1e-3, seed 0.
    ref = one_sample_late(cosim, tmp_path, mode or "polynomial", 1e-3, 0)
    dz = assert_matches_delay_one(rows, ref, f".ssp, {mode or 'as shipped'}")
    print(f"libcosim .ssp, {mode or 'polynomial'}, σ_n = 1e-3: max |Δz| = {dz:.3e} m")


def test_the_ssp_archive_holds_the_system_and_both_fmus(fmus):
    with zipfile.ZipFile(SSP) as z:
        names = set(z.namelist())
        assert names == {"SystemStructure.ssd", "resources/Delphin2DepthPitch.fmu", "resources/MpcDepthPitch.fmu"}
        for fmu in fmus:
            with open(fmu, "rb") as f:
                assert z.read("resources/" + os.path.basename(fmu)) == f.read()


def test_the_system_structure_is_valid_ssp_1_0(fmus):
    # fmpy ships the SSP 1.0 schemas; nothing is fetched.
    import fmpy
    from lxml import etree
    schema_dir = os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema")
    schema = etree.XMLSchema(etree.parse(os.path.join(schema_dir, "SystemStructureDescription.xsd")))
    with zipfile.ZipFile(SSP) as z:
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
    assert schema.validate(ssd), schema.error_log
    # Every connector named in a connection is declared, and every declared variable exists in
    # its FMU's model description.
    from fmpy import read_model_description
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    variables = {os.path.basename(f).replace(".fmu", ""): {v.name for v in read_model_description(f).modelVariables}
                 for f in fmus}
    for component in ssd.iterfind(".//ssd:Component", ns):
        model = os.path.basename(component.get("source")).replace(".fmu", "")
        for connector in component.iterfind(".//ssd:Connector", ns):
            assert connector.get("name") in variables[model], connector.get("name")
        for parameter in component.iterfind(".//ssv:Parameter", ns):
            assert parameter.get("name") in variables[model], parameter.get("name")

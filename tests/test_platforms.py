"""The FMUs on every platform they carry a binary for, against the golden files:

- win64, under wine: `cosim` built for Windows (the same loop and the same fmu-host that load
  the `.dll` out of each FMU) reproduces every golden file byte for byte, in process and
  through the FMUs of both FMI versions (`binaries/win64/`, `binaries/x86_64-windows/`);
- win64 under wine and linux64 natively: a plain-C master (tests/c_master/master.c, written
  against the FMI 2.0 C API alone) reproduces the closed loops and the plant alone value for
  value.

`cargo xtask test` builds the masters and the wine prefix and sets PLATFORM_TESTS=required, so
that a missing one fails; run alone, pytest skips these tests when they are not built.
"""

import csv
import os
import subprocess
import zipfile

import pytest
from fmpy import read_model_description

from conftest import CONTROLLER_FMU, CONTROLLER_FMU3, PLANT_FMU, PLANT_FMU3, ROOT
from fmpy_cosim import KALMAN_SIGMA_FLOOR, choices
from test_cosimulation import GOLDEN, golden_cases, golden_lines

TARGET = os.path.join(ROOT, "target")
FMUS = {"Delphin2DepthPitch": PLANT_FMU, "MpcDepthPitch": CONTROLLER_FMU}
FMUS3 = {"Delphin2DepthPitch": PLANT_FMU3, "MpcDepthPitch": CONTROLLER_FMU3}
# The file each cosim subcommand writes the golden file's contents to.
WRITTEN = {"run": "trajectory.csv", "plant": "plant.csv", "tune-filter": "tune.csv"}


def built(variable, default):
    path = os.environ.get(variable, default)
    if not os.path.exists(path):
        if os.environ.get("PLATFORM_TESTS") == "required":
            pytest.fail(f"{path} ({variable}) is missing")
        pytest.skip(f"{path} is missing: `cargo xtask test` builds it")
    return path


def wine(*args, **kwargs):
    """Runs a Windows program under wine in the project's own prefix."""
    loader = built("WINE", "/usr/lib/wine/wine64")
    env = dict(os.environ,
               WINEPREFIX=os.environ.get("WINEPREFIX", os.path.join(TARGET, "wine")),
               WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    return subprocess.run([loader, *args], env=env, capture_output=True, text=True, timeout=600, **kwargs)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("identifier", sorted(FMUS))
def test_each_fmu_carries_a_linux_and_a_windows_binary(identifier, version):
    fmu = (FMUS if version == 2 else FMUS3)[identifier]
    folders = ("linux64", "win64") if version == 2 else ("x86_64-linux", "x86_64-windows")
    with zipfile.ZipFile(fmu) as z:
        binaries = sorted(n for n in z.namelist() if n.startswith("binaries/"))
        assert binaries == [f"binaries/{folders[0]}/{identifier}.so", f"binaries/{folders[1]}/{identifier}.dll"]
        assert z.read(binaries[0])[:4] == b"\x7fELF"
        assert z.read(binaries[1])[:2] == b"MZ"
    with zipfile.ZipFile(FMUS[identifier]) as z2, zipfile.ZipFile(FMUS3[identifier]) as z3:
        # One library a platform exports both versions' APIs: the same bytes in both archives.
        assert z2.read(f"binaries/win64/{identifier}.dll") == z3.read(f"binaries/x86_64-windows/{identifier}.dll")
    assert read_model_description(fmu).coSimulation.modelIdentifier == identifier


@pytest.mark.parametrize("via_fmu", [None, 2, 3], ids=["in-process", "via-fmu", "via-fmu-fmi3"])
@pytest.mark.parametrize("name,args", golden_lines(), ids=[c[0] for c in golden_lines()])
def test_cosim_for_windows_reproduces_the_golden_files_under_wine(name, args, via_fmu, tmp_path):
    cosim = built("COSIM_WIN64", os.path.join(TARGET, "x86_64-pc-windows-gnu", "release", "cosim.exe"))
    fmu_dir = os.path.dirname(PLANT_FMU if via_fmu == 2 else PLANT_FMU3)
    extra = ["--via-fmu", "--fmi", str(via_fmu), "--fmu-dir", fmu_dir] if via_fmu else []
    out = wine(cosim, *args, "--out", str(tmp_path), *extra, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    with open(tmp_path / WRITTEN[args[0]], "rb") as got, open(os.path.join(GOLDEN, name), "rb") as want:
        got, want = got.read(), want.read()
    if got != want:
        line = next(i for i, (a, b) in enumerate(zip(got.splitlines(), want.splitlines())) if a != b)
        pytest.fail(f"{name}: line {line + 1} differs under wine:\n  got  {got.splitlines()[line]!r}\n"
                    f"  want {want.splitlines()[line]!r}")


def unzipped(fmu, directory):
    with zipfile.ZipFile(fmu) as z:
        z.extractall(directory)
    return str(directory)


def c_master_arguments(command, flags, plant_dir, controller_dir):
    """The C master's arguments for one golden case, the parameters as fmpy_cosim sets them."""
    sigma, seed = float(flags.get("sigma", 0)), int(flags.get("seed", 0))
    plant = ["--plant", f"sigma_z={sigma!r}", "--plant", f"sigma_theta={sigma!r}", "--plant", f"seed={seed}"]
    duration = ["--duration", flags.get("duration", "120")]
    if command == "plant":
        return ["plant", plant_dir, os.path.join(ROOT, flags["thrust"]), *duration, *plant]
    description = read_model_description(CONTROLLER_FMU)
    feedback = choices(next(v for v in description.modelVariables if v.name == "feedback"))[flags["feedback"]]
    model_sigma = max(sigma, KALMAN_SIGMA_FLOOR)
    controller = ["--controller", f"feedback={feedback}", "--controller", "dt=0.1",
                  "--controller", f"sigma_z_model={model_sigma!r}",
                  "--controller", f"sigma_theta_model={model_sigma!r}"]
    # Full-state feedback gets the true depth and pitch, the other modes the sensor's.
    truth = ["--true-depth-pitch"] if flags["feedback"] == "full-state" else []
    return ["loop", plant_dir, controller_dir, *duration, *plant, *controller, *truth]


@pytest.mark.parametrize("platform", ["linux64", "win64"])
@pytest.mark.parametrize("name,command,flags", golden_cases(), ids=[c[0] for c in golden_cases()])
def test_a_plain_c_master_reproduces_the_golden_files(platform, name, command, flags, tmp_path):
    plant_dir = unzipped(PLANT_FMU, tmp_path / "plant")
    controller_dir = unzipped(CONTROLLER_FMU, tmp_path / "controller")
    args = c_master_arguments(command, flags, plant_dir, controller_dir)
    if platform == "win64":
        out = wine(built("C_MASTER_WIN64", os.path.join(TARGET, "c-master", "master.exe")), *args)
    else:
        master = built("C_MASTER", os.path.join(TARGET, "c-master", "master"))
        out = subprocess.run([master, *args], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(out.stdout.splitlines()))
    with open(os.path.join(GOLDEN, name)) as f:
        golden = list(csv.DictReader(f))
    assert len(rows) == len(golden), f"{name}: {len(rows)} rows against {len(golden)}"
    for k, (got, want) in enumerate(zip(rows, golden)):
        assert list(got) == list(want), f"{name}: columns {list(got)}"
        for column, value in want.items():
            # %.17g and Rust's shortest form both read back to the very double.
            assert float(got[column]) == float(value), \
                f"{name} ({platform}): {column} differs at sample {k}: {got[column]} vs {value}"

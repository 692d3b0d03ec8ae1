"""The FMUs on every platform they carry a binary for, against the golden files:

- win64, under wine: `cosim` built for Windows (the same loop and the same fmu-host that load
  the `.dll` out of each FMU) reproduces every golden file byte for byte, in process and
  through the FMUs of both FMI versions (`binaries/win64/`, `binaries/x86_64-windows/`);
- linux64 natively, win64 under wine and aarch64 under qemu-aarch64: a plain-C master
  (tests/c_master/master.c, written against the FMI 2.0 and FMI 3.0 C APIs alone) reproduces the
  closed loops and the plant alone value for value, through both versions' FMUs (aarch64: FMI
  3.0's `binaries/aarch64-linux/`, the only version that names the platform).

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
def test_each_fmu_carries_a_binary_for_every_platform_its_version_names(identifier, version):
    fmu = (FMUS if version == 2 else FMUS3)[identifier]
    expected = {f"binaries/linux64/{identifier}.so": b"\x7fELF", f"binaries/win64/{identifier}.dll": b"MZ"}
    if version == 3:
        expected = {f"binaries/{folder}/{identifier}.{ext}": magic for folder, ext, magic in
                    [("x86_64-linux", "so", b"\x7fELF"), ("x86_64-windows", "dll", b"MZ"),
                     ("aarch64-linux", "so", b"\x7fELF")]}
    with zipfile.ZipFile(fmu) as z:
        binaries = sorted(n for n in z.namelist() if n.startswith("binaries/"))
        assert binaries == sorted(expected)
        for name, magic in expected.items():
            assert z.read(name)[:len(magic)] == magic, name
        if version == 3:   # e_machine: x86-64 (62) and AArch64 (183)
            assert z.read(f"binaries/x86_64-linux/{identifier}.so")[18] == 62
            assert z.read(f"binaries/aarch64-linux/{identifier}.so")[18] == 183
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


@pytest.mark.parametrize("platform,version", [("linux64", 2), ("linux64", 3), ("win64", 2), ("win64", 3),
                                              ("aarch64", 3)])
@pytest.mark.parametrize("name,command,flags", golden_cases(), ids=[c[0] for c in golden_cases()])
def test_a_plain_c_master_reproduces_the_golden_files(platform, version, name, command, flags, tmp_path):
    fmus = FMUS if version == 2 else FMUS3
    plant_dir = unzipped(fmus["Delphin2DepthPitch"], tmp_path / "plant")
    controller_dir = unzipped(fmus["MpcDepthPitch"], tmp_path / "controller")
    args = c_master_arguments(command, flags, plant_dir, controller_dir)
    if platform == "win64":
        out = wine(built("C_MASTER_WIN64", os.path.join(TARGET, "c-master", "master.exe")), *args)
    elif platform == "aarch64":
        master = built("C_MASTER_AARCH64", os.path.join(TARGET, "c-master", "master-aarch64"))
        qemu = os.environ.get("QEMU_AARCH64", "qemu-aarch64")
        sysroot = built("AARCH64_SYSROOT", "/usr/aarch64-linux-gnu")
        out = subprocess.run([qemu, "-L", sysroot, master, *args], capture_output=True, text=True, timeout=600)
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

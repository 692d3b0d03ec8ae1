"""Shared fixtures: the packaged FMUs, the cosim binary, and a logger that records what an
FMU says through the FMI callback."""

import ctypes
import os
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(ROOT, "examples"))

PLANT_FMU = os.path.join(ROOT, "target", "fmu", "Delphin2DepthPitch.fmu")
CONTROLLER_FMU = os.path.join(ROOT, "target", "fmu", "MpcDepthPitch.fmu")
PLANT_FMU3 = os.path.join(ROOT, "target", "fmu", "fmi3", "Delphin2DepthPitch.fmu")
CONTROLLER_FMU3 = os.path.join(ROOT, "target", "fmu", "fmi3", "MpcDepthPitch.fmu")
COSIM = os.path.join(ROOT, "target", "release", "cosim")


@pytest.fixture(scope="session")
def fmus():
    for path in (PLANT_FMU, CONTROLLER_FMU):
        assert os.path.exists(path), f"{path} is missing: run `cargo xtask fmus` (cargo xtask test does)"
    return PLANT_FMU, CONTROLLER_FMU


@pytest.fixture(scope="session")
def fmus3():
    """The FMI 3.0 pair."""
    for path in (PLANT_FMU3, CONTROLLER_FMU3):
        assert os.path.exists(path), f"{path} is missing: run `cargo xtask fmus` (cargo xtask test does)"
    return PLANT_FMU3, CONTROLLER_FMU3


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def both_fmus(request, fmus, fmus3):
    """Each FMI version's pair in turn, with its version."""
    return request.param, (fmus if request.param == 2 else fmus3)


@pytest.fixture(scope="session")
def cosim():
    assert os.path.exists(COSIM), f"{COSIM} is missing: build with `cargo build --release -p cosim`"

    def run(*args):
        out = subprocess.run([COSIM, *args], capture_output=True, text=True, cwd=ROOT)
        assert out.returncode == 0, out.stderr
        return out
    return run


class Log:
    """An fmi2CallbackLogger that keeps every message with its status."""

    def __init__(self):
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE
        self.messages = []

        def logger(env, name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))
        self.callback = fmi2CallbackLoggerTYPE(logger)

    def text(self):
        return "\n".join(m for _, _, m in self.messages)

    def errors(self):
        return [m for s, _, m in self.messages if s == 3]


@pytest.fixture
def log():
    return Log()

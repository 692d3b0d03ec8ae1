"""The seeded random walk of FMI calls (tests/fmi_fuzz.py) over both FMUs, in each FMI version:
about 10⁵ calls a version in batches, each in a child process so that a crash is reported with
the calls that led to it, and one batch twice to hold the walk to bit-for-bit replay."""

import os
import re
import subprocess
import sys

import pytest

FUZZ = os.path.join(os.path.dirname(__file__), "fmi_fuzz.py")
BATCHES, CALLS = 4, 25_000


def walk(seed, calls=CALLS, fmi=2):
    run = subprocess.run([sys.executable, FUZZ, "--fmi", str(fmi), "--seed", str(seed), "--calls", str(calls)],
                         capture_output=True, text=True, timeout=600)
    if run.returncode < 0:
        pytest.fail(f"batch {seed} crashed with signal {-run.returncode}; replay with "
                    f"`python tests/fmi_fuzz.py --fmi {fmi} --seed {seed} --calls {calls} --trace`\n"
                    f"{run.stderr[-2000:]}")
    assert run.returncode == 0, run.stdout[-4000:]
    m = re.search(r"calls=(\d+) digest=([0-9a-f]+)", run.stdout)
    assert m, run.stdout
    return int(m.group(1)), m.group(2), run.stdout


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("seed", range(BATCHES))
def test_random_fmi_calls_keep_every_promise(fmus, fmus3, seed, fmi):
    calls, _, out = walk(seed, fmi=fmi)
    assert calls >= CALLS
    # The walk reached every kind of call it is made of.
    names = ["DoStep", "SetReal", "GetReal", "SetInteger", "DeSerializeFMUstate", "SetFMUstate", "Reset", "Terminate"]
    for name in names + (["fmi3EnterEventMode", "fmi3GetFloat64", "fmi3GetBoolean"] if fmi == 3 else []):
        m = re.search(rf"\b{name}=(\d+)", out)
        assert m and int(m.group(1)) > 0, name


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_walk_replays_bit_for_bit(fmus, fmus3, fmi):
    assert walk(11, 10_000, fmi)[1] == walk(11, 10_000, fmi)[1]

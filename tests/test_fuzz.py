"""The seeded random walk of FMI calls (tests/fmi_fuzz.py) over both FMUs: about 10⁵ calls in
batches, each in a child process so that a crash is reported with the calls that led to it,
and one batch twice to hold the walk to bit-for-bit replay."""

import os
import re
import subprocess
import sys

import pytest

FUZZ = os.path.join(os.path.dirname(__file__), "fmi_fuzz.py")
BATCHES, CALLS = 4, 25_000


def walk(seed, calls=CALLS):
    run = subprocess.run([sys.executable, FUZZ, "--seed", str(seed), "--calls", str(calls)],
                         capture_output=True, text=True, timeout=600)
    if run.returncode < 0:
        pytest.fail(f"batch {seed} crashed with signal {-run.returncode}; replay with "
                    f"`python tests/fmi_fuzz.py --seed {seed} --calls {calls} --trace`\n{run.stderr[-2000:]}")
    assert run.returncode == 0, run.stdout[-4000:]
    m = re.search(r"calls=(\d+) digest=([0-9a-f]+)", run.stdout)
    assert m, run.stdout
    return int(m.group(1)), m.group(2), run.stdout


@pytest.mark.parametrize("seed", range(BATCHES))
def test_random_fmi_calls_keep_every_promise(fmus, seed):
    calls, _, out = walk(seed)
    assert calls >= CALLS
    # The walk reached every kind of call it is made of.
    for name in ["DoStep", "SetReal", "GetReal", "DeSerializeFMUstate", "SetFMUstate", "Reset", "Terminate"]:
        assert re.search(rf"\b{name}=(\d+)", out) and int(re.search(rf"\b{name}=(\d+)", out).group(1)) > 0, name


def test_the_walk_replays_bit_for_bit(fmus):
    assert walk(11, 10_000)[1] == walk(11, 10_000)[1]

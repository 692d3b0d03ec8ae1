"""The README's fmpy snippet, run as a user would paste it: it must print the golden file's depth
at 120 s, so the snippet cannot drift from the FMUs."""

import csv
import os
import re
import subprocess
import sys

from conftest import ROOT


def test_the_readme_fmpy_snippet_prints_the_golden_depth(fmus):
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        blocks = re.findall(r"```python\n(.*?)```", f.read(), re.S)
    assert len(blocks) == 1, "the README has one Python snippet"
    ran = subprocess.run([sys.executable, "-c", blocks[0]], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert ran.returncode == 0, ran.stderr
    with open(os.path.join(ROOT, "tests", "golden", "full_state_noise_free.csv"), newline="") as f:
        last = list(csv.DictReader(f))[-1]
    assert last["t"] == "120.0"
    assert ran.stdout.strip() == last["z"], (ran.stdout, last["z"])

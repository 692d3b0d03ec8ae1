#!/usr/bin/env python3
"""Benchmark (not a test): wall time of the 120 s fmpy co-simulation loop over both FMUs.

    target/venv/bin/python tests/bench_fmpy.py [--runs 5]
"""
import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples"))
from fmpy_cosim import cosimulate  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..")
ap = argparse.ArgumentParser()
ap.add_argument("--runs", type=int, default=5)
args = ap.parse_args()
fmus = [os.path.join(ROOT, "target", "fmu", f) for f in ("Delphin2DepthPitch.fmu", "MpcDepthPitch.fmu")]
times = []
for _ in range(args.runs + 1):
    start = time.perf_counter()
    cosimulate(*fmus, feedback="polynomial", sigma=1e-3, seed=0)
    times.append(time.perf_counter() - start)
times = times[1:]  # the first run warms the caches
print(f"fmpy 120 s loop (1200 samples, polynomial, σ_n = 1e-3): median {statistics.median(times) * 1e3:.1f} ms, "
      f"min {min(times) * 1e3:.1f} ms, max {max(times) * 1e3:.1f} ms over {args.runs} runs")

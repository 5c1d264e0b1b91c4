#!/usr/bin/env python3
"""spa.BodyModel.forward from Python against the numpy reference (tests/body/smplx_reference.py)
and against the C++ forward (`spa bench body`), in one run on one model file (issue #19).

    PYTHONPATH=build/python /usr/bin/python3 bench/python_forward.py [--model M.npz] [--reps 10]

Prints a markdown table: forwards per second at batch 1 and 64 (with pose correctives) and the
Python call's overhead over the C++ forward (the conversions in and out: checks, copies).
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import spa

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "body"))
import smplx_reference  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--model", help="model .npz (default: a synthetic one, made with spa-cli)")
ap.add_argument("--reps", type=int, default=10)
ap.add_argument("--cli", default=os.path.join(ROOT, "build", "spa-cli"))
args = ap.parse_args()
model_path = args.model
if not model_path:
    model_path = os.path.join(tempfile.mkdtemp(prefix="spa_bench_py_"), "model.npz")
    subprocess.run([args.cli, "make-body-model", "--out", model_path, "--quiet"], check=True)


def median_seconds(fn, reps):
    fn()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


model = spa.BodyModel(model_path, use_pca=False)
ref = smplx_reference.Model(model_path)
rng = np.random.default_rng(0)
rows = {}
for B in (1, 64):
    p = smplx_reference.random_params(B, 10, 10, rng)
    p32 = {k: v.astype(np.float32) for k, v in p.items()}
    rows[B] = (median_seconds(lambda: model.forward(**p32), args.reps),
               median_seconds(lambda: ref.forward(p), max(3, args.reps // 3)))
# The C++ forward on the same file, same machine, same run: `spa bench body`'s table
# (| batch | correctives | spa fwd/s | numpy fwd/s | spa / numpy | spa ms/fwd |).
cpp = {}
r = subprocess.run([args.cli, "bench", "body", "--model", model_path, "--reps", str(args.reps)],
                   capture_output=True, text=True)
for line in r.stdout.splitlines():
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    if len(cells) == 6 and cells[1] == "yes" and cells[0].isdigit():
        cpp[int(cells[0])] = float(cells[5]) / 1e3
print(f"model {model_path}: V = {model.num_vertices}, {spa.get_threads()} threads, median of {args.reps}\n")
print("| batch | Python spa fwd/s | numpy fwd/s | Python / numpy | C++ ms/fwd | Python ms/fwd | overhead ms |")
print("|---|---|---|---|---|---|---|")
for B, (py_s, np_s) in rows.items():
    c = cpp.get(B)
    c_ms, over = (f"{c * 1e3:.2f}", f"{(py_s - c) * 1e3:.2f}") if c else ("n/a", "n/a")
    print(f"| {B} | {1 / py_s:.1f} | {1 / np_s:.1f} | {np_s / py_s:.2f}x | {c_ms} | {py_s * 1e3:.2f} | {over} |")

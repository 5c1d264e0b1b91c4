"""Shared fixtures of the Python module's tests: the built CLI, a synthetic body model, a small
synthetic subject and a tiny avatar trained by `spa train`, built once per spa-cli build under a
file lock (ctest runs the test files side by side) in $SPA_PYTEST_FIXTURES."""
import fcntl
import json
import os
import shutil
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "tests", "body"))  # smplx_reference.py, the numpy forward pass
CLI = os.environ.get("SPA_CLI", os.path.join(ROOT, "build", "spa-cli"))
FIXTURES = os.environ.get("SPA_PYTEST_FIXTURES", os.path.join(ROOT, "build", "tests", "python", "fixtures"))

# tiny, shortened further: the whole pipeline in seconds (the avatar is not meant to be good).
TRAIN_CONFIG = {"stage0_steps": 20, "geometry_steps": 30, "semantic_steps": 10, "ae_steps": 30,
                "appearance_steps": 20, "checkpoint_every": 10}


def run_cli(*args):
    """Runs spa-cli quietly; a failure shows its output."""
    r = subprocess.run([CLI, *map(str, args), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, f"spa-cli {' '.join(map(str, args))} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}"
    return r


def _build(root):
    run_cli("make-body-model", "--out", os.path.join(root, "model.npz"), "--vertices", "3000", "--seed", "0")
    run_cli("make-subject", "--model", os.path.join(root, "model.npz"), "--out", os.path.join(root, "subject"),
            "--preset", "clothed", "--seed", "1", "--train-takes", "1", "--test-takes", "1", "--frames", "3",
            "--test-frames", "2", "--faces", "6000")
    with open(os.path.join(root, "config.json"), "w") as f:
        json.dump(TRAIN_CONFIG, f)
    run_cli("train", "--model", os.path.join(root, "model.npz"), "--subject", os.path.join(root, "subject"),
            "--out", os.path.join(root, "avatar"), "--preset", "tiny", "--config", os.path.join(root, "config.json"),
            "--seed", "3")
    # A second avatar of the same subject and samples (another seed: other colours), a try-on donor.
    run_cli("train", "--model", os.path.join(root, "model.npz"), "--subject", os.path.join(root, "subject"),
            "--out", os.path.join(root, "donor"), "--preset", "tiny", "--config", os.path.join(root, "config.json"),
            "--seed", "4")
    open(os.path.join(root, "READY"), "w").close()


@pytest.fixture(scope="session")
def world():
    """{'model', 'subject', 'avatar', 'donor', 'config'}: paths of the shared fixture."""
    stamp = os.stat(CLI)
    root = os.path.join(FIXTURES, f"{stamp.st_size}_{int(stamp.st_mtime)}")
    os.makedirs(FIXTURES, exist_ok=True)
    with open(os.path.join(FIXTURES, "lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not os.path.exists(os.path.join(root, "READY")):
            for old in os.listdir(FIXTURES):  # fixtures of older builds
                if old != "lock":
                    shutil.rmtree(os.path.join(FIXTURES, old), ignore_errors=True)
            os.makedirs(root)
            _build(root)
    return {k: os.path.join(root, v) for k, v in
            {"model": "model.npz", "subject": "subject", "avatar": "avatar", "donor": "donor",
             "config": "config.json"}.items()}


@pytest.fixture(scope="session")
def model(world):
    import spa
    return spa.BodyModel(world["model"], use_pca=False)

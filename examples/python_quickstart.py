#!/usr/bin/env python3
"""spa from Python, notebook style, on synthetic data: make a body model and a subject (with the
CLI, which owns the synthetic generators), pose the model, train a tiny avatar while collecting
its loss, mesh and render a test frame, evaluate, and plot the loss with matplotlib if present.

    scripts/build.sh spa-cli spa_python
    PYTHONPATH=build/python /usr/bin/python3 examples/python_quickstart.py [OUT_DIR]
"""
import glob
import os
import subprocess
import sys

import numpy as np

import spa

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
cli = os.path.join(root, "build", "spa-cli")
out = sys.argv[1] if len(sys.argv) > 1 else "quickstart_out"
os.makedirs(out, exist_ok=True)
model_path, subject = os.path.join(out, "model.npz"), os.path.join(out, "subject")

# %% Synthetic data (skipped when already there).
if not os.path.exists(model_path):
    subprocess.run([cli, "make-body-model", "--out", model_path, "--vertices", "3000", "--quiet"], check=True)
if not os.path.exists(subject):
    subprocess.run([cli, "make-subject", "--model", model_path, "--out", subject, "--train-takes", "1",
                    "--test-takes", "1", "--frames", "3", "--test-frames", "2", "--faces", "8000", "--quiet"],
                   check=True)

# %% The body model, as with smplx (X-Humans-style 45-d hand poses: use_pca=False).
model = spa.BodyModel(model_path, use_pca=False)
rng = np.random.default_rng(0)
posed = model(body_pose=rng.normal(0, 0.2, (4, 63)), betas=rng.normal(0, 1, (1, 10)))
print("vertices", posed.vertices.shape, "joints", posed.joints.shape, "A", posed.A.shape)

# %% Train a tiny avatar, keeping the loss of every step (Ctrl-C stops at a checkpoint;
# resume=True continues).
losses = []
spa.set_log_level("quiet")
result = spa.train(model, subject, os.path.join(out, "avatar"), preset="tiny", seed=0,
                   progress=lambda s: losses.append((s["stage"], s["done"], s["loss"].get("total", np.nan))))
print(f"trained {result['steps_done']} steps in {result['seconds']:.0f} s")

# %% Pose, mesh and render a test frame; evaluate on the test split.
avatar = spa.Avatar.load(os.path.join(out, "avatar"), model=model)
frame = sorted(glob.glob(os.path.join(subject, "test", "*", "SMPLX", "*.pkl")))[0]
points, normals, labels, colours = avatar.pose(spa.load_params(frame))
V, F, C = avatar.mesh(spa.load_params(frame))
image = spa.render((V, F, C), width=256, height=384)
print(f"{points.shape[1]} points, mesh {len(V)} vertices / {len(F)} faces, image {image.shape}")
metrics = spa.evaluate(avatar, subject, frames="0:1", baselines=False)
print(metrics["markdown"])

# %% Plot the loss (matplotlib is optional).
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib not installed: no plot")
else:
    fig, (ax_loss, ax_img) = plt.subplots(1, 2, figsize=(10, 4))
    for stage in dict.fromkeys(s for s, _, _ in losses):
        steps = [(d, v) for s, d, v in losses if s == stage]
        ax_loss.semilogy(*zip(*steps), label=stage)
    ax_loss.set_xlabel("step")
    ax_loss.set_ylabel("total loss")
    ax_loss.legend()
    ax_img.imshow(image)
    ax_img.axis("off")
    fig.savefig(os.path.join(out, "quickstart.png"), dpi=100)
    print("wrote", os.path.join(out, "quickstart.png"))

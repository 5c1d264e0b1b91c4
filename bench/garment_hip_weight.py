#!/usr/bin/python3
"""How much of the left hip each of an avatar's points follows (issue #21 section 2).

Poses the avatar at its template pose and again with the left hip flexed a further ANGLE degrees
(nothing else changes), and projects each point's motion on the motion the left thigh's bone gives
it: 1 on the thigh, 0 on what does not follow the hip. Prints the median by region of the garment
points (the last G rows of avatar.npz, face id -1), template-space height y by side x.

  PYTHONPATH=build/python bench/garment_hip_weight.py runs/av_loose_cpu_corr runs/model.npz
"""
import argparse

import numpy as np
from scipy.spatial.transform import Rotation

import spa

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("avatar")
ap.add_argument("model", help="the SMPL-X model file the avatar was trained with")
ap.add_argument("--angle", type=float, default=60.0, help="extra left-hip flexion, degrees")
args = ap.parse_args()

avatar = spa.Avatar.load(args.avatar)
body = spa.BodyModel(args.model, use_pca=False)
tp = avatar.template_params()
flexed = {k: v.copy() for k, v in tp.items()}
hip = Rotation.from_rotvec([-np.radians(args.angle), 0, 0]) * Rotation.from_rotvec(tp["body_pose"][0, 0:3])
flexed["body_pose"][0, 0:3] = hip.as_rotvec()
p0, p1 = avatar.pose(tp)[0][0], avatar.pose(flexed)[0][0]
a0, a1 = body(**tp).A[0, 1], body(**flexed).A[0, 1]  # the left hip's bone
thigh = a1 @ np.linalg.inv(a0)
full = (np.c_[p0, np.ones(len(p0))] @ thigh.T)[:, :3] - p0
w = ((p1 - p0) * full).sum(1) / np.maximum((full * full).sum(1), 1e-12)

arrays = np.load(f"{args.avatar}/avatar.npz")
canon, garment = arrays["points"], arrays["face_ids"] < 0
x, y = canon[:, 0], canon[:, 1]
print(f"{garment.sum()} garment points of {len(canon)}; left thigh body points (x > 5 cm, y < -0.3 m): "
      f"{np.median(w[~garment & (x > 0.05) & (y < -0.3)]):.2f}")
sides = [(0.08, 1), (0.02, 0.08), (-0.02, 0.02), (-0.08, -0.02), (-1, -0.08)]
print("y (m)        " + " ".join(f"x {lo:+.2f}..{hi:+.2f}" for lo, hi in sides))
for lo, hi in [(-0.7, -0.6), (-0.6, -0.5), (-0.5, -0.4), (-0.4, -0.3), (-0.3, -0.1)]:
    cells = []
    for xl, xh in sides:
        m = garment & (y >= lo) & (y < hi) & (x >= xl) & (x < xh)
        cells.append(f"{np.median(w[m]):5.2f} ({m.sum():4d})" if m.sum() > 5 else "      -     ")
    print(f"{lo:+.1f}..{hi:+.1f}  " + " ".join(cells))

#!/usr/bin/python3
"""Do an avatar's garment points keep a thin garment's two walls apart? (issue #21)

For each garment point (face id -1 in avatar.npz) with an opposite-facing garment neighbour
(normals at more than 120 degrees) within 6 mm in template space, the pair's separation along the
point's normal, in template space and once posed (`spa animate --points` of the same avatar). A
pair whose posed separation is negative has crossed: the outer wall's point lies inside the inner
wall's, and the mesher cancels the two there. With the template frame's scan and fit, also how far
the garment points lie from the template scan (the trainer's template: that scan minus the fit's
translation) and the share whose normal faces the other way from the nearest scan sample's.

  bench/garment_wall_pairs.py AVATAR POSED.points.ply [TEMPLATE_SCAN.ply TEMPLATE_FIT.pkl]
"""
import pickle
import sys

import numpy as np
from scipy.spatial import cKDTree

from normal_error_by_height import read_ply, read_ply_elements, sample


def read_points(path):
    """Positions and unit normals [N,3] of a point cloud PLY (spa animate --points)."""
    v = read_ply_elements(path)["vertex"]
    p = np.stack([v["x"], v["y"], v["z"]], 1).astype(float)
    nrm = np.stack([v["nx"], v["ny"], v["nz"]], 1).astype(float)
    return p, nrm / np.linalg.norm(nrm, axis=1, keepdims=True)


def main():
    if len(sys.argv) not in (3, 5):
        sys.exit(__doc__)
    try:
        av = np.load(sys.argv[1] + "/avatar.npz")
        p0, n0, garment = av["points"].astype(float), av["normals"].astype(float), av["face_ids"] < 0
        p1, n1 = read_points(sys.argv[2])
    except (OSError, KeyError, ValueError) as e:
        sys.exit(f"garment_wall_pairs: cannot read {sys.argv[1]}/avatar.npz or {sys.argv[2]}: {e}")
    if len(p1) != len(p0):
        sys.exit(f"{sys.argv[2]}: {len(p1)} points, the avatar has {len(p0)}")
    g = np.flatnonzero(garment)
    tree = cKDTree(p0[g])
    sep0, sep1 = [], []
    for i in g:
        best = None
        for k in tree.query_ball_point(p0[i], 0.006):
            j = g[k]
            if n0[i] @ n0[j] < -0.5:
                d = np.linalg.norm(p0[j] - p0[i])
                if best is None or d < best[0]:
                    best = (d, j)
        if best is not None:
            j = best[1]
            sep0.append((p0[i] - p0[j]) @ n0[i])
            sep1.append((p1[i] - p1[j]) @ n1[i])
    sep0, sep1 = np.array(sep0) * 1e3, np.array(sep1) * 1e3
    print(f"garment points {garment.sum()}, with an opposite-facing neighbour within 6 mm {len(sep0)}")
    if len(sep0):
        print(f"separation along the normal (mm): template median {np.median(sep0):.2f}, posed median "
              f"{np.median(sep1):.2f}; crossed once posed {np.mean(sep1 < 0) * 100:.1f} %")
    if len(sys.argv) == 5:
        with open(sys.argv[4], "rb") as f:
            transl = np.asarray(pickle.load(f)["transl"], dtype=float).reshape(3)
        sv, sf = read_ply(sys.argv[3])
        sp, sn = sample(sv - transl, sf, 1000000, np.random.default_rng(0))
        d, j = cKDTree(sp).query(p0)
        away = (n0 * sn[j]).sum(1) < 0
        for name, m in (("body", ~garment), ("garment", garment)):
            print(f"{name}: {m.sum()} points, distance to the template scan (mm) median {np.median(d[m]) * 1e3:.2f}, "
                  f"p90 {np.percentile(d[m], 90) * 1e3:.2f}; normal facing away from the nearest sample's "
                  f"{away[m].mean() * 100:.1f} %")


if __name__ == "__main__":
    main()

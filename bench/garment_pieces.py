#!/usr/bin/python3
"""The pieces of an animated avatar's meshes, garment and body apart (issue #21 section 2).

For each mesh F.ply that `spa animate --points` wrote (with F.points.ply beside it), splits the
surface into connected pieces and names each piece apart from the largest a garment piece when
most of its vertices lie nearest to a garment point (face id -1 in avatar.npz), else a body piece.
`spa eval` counts all pieces together ("detached pieces all"); a skirt shredded between the legs
shows here as many garment pieces, legs that the scan leaves open under the skirt as body ones.

  PYTHONPATH=build/python bench/garment_pieces.py runs/anim runs/av_loose
"""
import argparse
import glob
import os

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from spa.io import read_ply

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("animation", help="a spa animate --points output folder")
ap.add_argument("avatar", help="the avatar folder it was animated from")
args = ap.parse_args()

garment = np.load(os.path.join(args.avatar, "avatar.npz"))["face_ids"] < 0
paths = sorted(glob.glob(os.path.join(args.animation, "*.points.ply")))
if not paths:
    raise SystemExit(f"{args.animation}: no *.points.ply (run spa animate with --points)")
totals = []
for points_path in paths:
    mesh_path = points_path[: -len(".points.ply")] + ".ply"
    mesh, points = read_ply(mesh_path), read_ply(points_path)
    if len(points["vertices"]) != len(garment):
        raise SystemExit(f"{points_path}: {len(points['vertices'])} points, the avatar has {len(garment)}")
    v, f = mesh["vertices"], mesh["faces"]
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]]])
    adjacency = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(len(v), len(v)))
    count, label = connected_components(adjacency, directed=False)
    sizes = np.bincount(label, minlength=count)
    _, nearest = cKDTree(points["vertices"]).query(v)
    on_garment = np.bincount(label, weights=garment[nearest], minlength=count) / np.maximum(sizes, 1)
    rest = np.argsort(-sizes)[1:]
    kinds = {"garment": [c for c in rest if on_garment[c] > 0.5], "body": [c for c in rest if on_garment[c] <= 0.5]}
    described = {k: ", ".join(f"{sizes[c]} v / {100 * np.ptp(v[label == c], 0).max():.1f} cm" for c in cs)
                 for k, cs in kinds.items()}
    print(f"{os.path.basename(mesh_path)}: {len(rest)} pieces apart from the largest; "
          f"garment {len(kinds['garment'])} ({described['garment']}); body {len(kinds['body'])} ({described['body']})")
    totals.append((len(rest), len(kinds["garment"]), len(kinds["body"])))
t = np.mean(totals, axis=0)
print(f"mean over {len(totals)} meshes: {t[0]:.2f} pieces, garment {t[1]:.2f}, body {t[2]:.2f}; "
      f"frames with a garment piece: {sum(1 for x in totals if x[1] > 0)}")

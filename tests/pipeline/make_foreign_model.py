"""Turns spa's synthetic SMPL-X model into one that differs the way real model files differ.

Built by numpy, not by spa's generator: a remeshed surface (2-4x more faces in places, from
centroid splits), re-skinned (the new vertices interpolate their face's weights, shape, expression
and pose directions; the regressor keeps the old vertices), the vertex and face order shuffled,
the v1.0 layout (10 shape + 10 expression components), float64 arrays, and the extra keys real
files carry (vt, ft, part2num as a pickled object array).

usage: make_foreign_model.py IN.npz OUT.npz MAP.npy [target_vertices]
MAP.npy: for every vertex of IN, its index in OUT (the tests pose both and compare).
"""
import sys

import numpy as np

src, out, map_out = sys.argv[1], sys.argv[2], sys.argv[3]
target = int(sys.argv[4]) if len(sys.argv) > 4 else 12500
m = dict(np.load(src, allow_pickle=False))
rng = np.random.default_rng(7)

v = m['v_template'].astype(np.float64)
f = m['f'].astype(np.int64)
V0, F0 = len(v), len(f)
assert target > V0, (target, V0)

# Faces that carry landmarks keep their barycentrics only if they are not split.
keep = np.zeros(F0, bool)
for k in ('lmk_faces_idx', 'dynamic_lmk_faces_idx'):
    if k in m:
        keep[np.asarray(m[k]).ravel().astype(np.int64)] = True
cand = np.flatnonzero(~keep)
split = np.sort(rng.choice(cand, size=min(target - V0, len(cand)), replace=False))
S = len(split)

def centroid_rows(a):
    """Per-vertex array a [V0, ...] -> the centroid rows of the split faces [S, ...]."""
    return a[f[split]].mean(axis=1)

per_vertex = {k: m[k].astype(np.float64) for k in ('v_template', 'shapedirs', 'posedirs', 'weights')}
new = {k: np.concatenate([a, centroid_rows(a)]) for k, a in per_vertex.items()}
mid = V0 + np.arange(S)
a, b, c = f[split, 0], f[split, 1], f[split, 2]
faces = np.concatenate([np.delete(f, split, axis=0),
                        np.stack([a, b, mid], 1), np.stack([b, c, mid], 1), np.stack([c, a, mid], 1)])
# Landmark faces keep their identity through the deletion: index map old face -> new face.
face_new_index = np.full(F0, -1, np.int64)
face_new_index[np.delete(np.arange(F0), split)] = np.arange(F0 - S)

# Shuffle vertices and faces.
V = V0 + S
vperm = rng.permutation(V)          # new position of old vertex i is inv[i]
inv = np.empty(V, np.int64)
inv[vperm] = np.arange(V)
fperm = rng.permutation(len(faces))
finv = np.empty(len(faces), np.int64)
finv[fperm] = np.arange(len(faces))

res = {}
for k, arr in new.items():
    res[k] = arr[vperm]
res['f'] = inv[faces][fperm]
J = np.concatenate([m['J_regressor'].astype(np.float64), np.zeros((m['J_regressor'].shape[0], S))], axis=1)
res['J_regressor'] = J[:, vperm]
for k in ('lmk_faces_idx', 'dynamic_lmk_faces_idx'):
    if k in m:
        res[k] = finv[face_new_index[np.asarray(m[k]).astype(np.int64)]].astype(m[k].dtype)
for k in ('lmk_bary_coords', 'dynamic_lmk_bary_coords', 'hands_componentsl', 'hands_componentsr',
          'hands_meanl', 'hands_meanr'):
    if k in m:
        res[k] = m[k].astype(np.float64)
res['kintree_table'] = m['kintree_table'].astype(np.int64)
res['kintree_table'][0, 0] = 4294967295  # root parent as the real files store it

# v1.0 layout: 10 shape + 10 expression directions.
sd = res['shapedirs']
n_shape = sd.shape[2] - 100 if sd.shape[2] > 20 else 10
res['shapedirs'] = np.concatenate([sd[:, :, :10], sd[:, :, n_shape:n_shape + 10]], axis=2)

# Extra keys of the real files.
res['vt'] = rng.random((V + 123, 2))
res['ft'] = rng.integers(0, V + 123, size=res['f'].shape)
res['part2num'] = np.array({'global': 0, 'head': 15, 'leftHand': 20}, dtype=object)
res['joint2num'] = np.array({'pelvis': 0}, dtype=object)

np.savez(out, **res)
np.save(map_out, inv[:V0].astype(np.int64))
print(V, len(res['f']))

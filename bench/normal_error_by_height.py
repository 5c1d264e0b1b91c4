#!/usr/bin/python3
"""Where a mesh's normal consistency (NC) to a scan is lost, by height and by distance from the
body: both meshes are sampled (area-weighted, 200k each), each scan sample takes the normal of the
nearest avatar sample, and the error 1 - n.n' is summed per band (signed: a flipped patch counts
2). Then the other direction, as `spa eval` counts it (|n.n'|, each avatar sample against the
nearest scan sample), split by whether the avatar sample lies over one of the scan's holes (its
nearest point on the scan's open boundary, edges used by one face after welding equal positions,
is within 1 mm as near as the nearest scan sample, and that is over 3 mm away). Used for
BENCHMARKS "Hands" (where bob's NC gap sits).

usage: bench/normal_error_by_height.py AVATAR_MESH.ply SCAN.ply POSED_BODY.ply
(binary little-endian PLY, triangles; e.g. `spa animate --frames 4:5` output, a subject's
meshes_ply/mesh-fNNNNN.ply and SMPLX/mesh-fNNNNN_smplx.ply)."""
import sys

import numpy as np
from scipy.spatial import cKDTree

TYPES = {'float': '<f4', 'float32': '<f4', 'double': '<f8', 'float64': '<f8', 'uchar': 'u1', 'uint8': 'u1',
         'char': 'i1', 'int8': 'i1', 'short': '<i2', 'int16': '<i2', 'ushort': '<u2', 'uint16': '<u2',
         'int': '<i4', 'int32': '<i4', 'uint': '<u4', 'uint32': '<u4'}


def read_ply_elements(path):
    """Every element of a binary little-endian PLY: name -> structured array (faces: [F,3] int64)."""
    with open(path, 'rb') as f:
        header = []
        while not header or header[-1] != 'end_header':
            header.append(f.readline().decode('ascii').strip())
        if 'format binary_little_endian 1.0' not in header:
            sys.exit(f'{path}: only binary little-endian PLY is read here')
        elements, cur = [], None
        for line in header:
            t = line.split()
            if t[0] == 'element':
                cur = [t[1], int(t[2]), []]
                elements.append(cur)
            elif t[0] == 'property':
                cur[2].append(t[1:])
        out = {}
        for name, n, props in elements:
            if props and props[0][0] == 'list':  # faces: a count, then 3 indices (triangles only)
                dt = np.dtype([('n', TYPES[props[0][1]]), ('i', TYPES[props[0][2]], (3,))] +
                              [(p[1], TYPES[p[0]]) for p in props[1:]])
                a = np.frombuffer(f.read(dt.itemsize * n), dtype=dt)
                if not (a['n'] == 3).all():
                    sys.exit(f'{path}: element {name}: only triangles are read here')
                out[name] = a['i'].astype(np.int64)
            else:
                dt = np.dtype([(p[1], TYPES[p[0]]) for p in props])
                out[name] = np.frombuffer(f.read(dt.itemsize * n), dtype=dt)
    return out


def read_ply(path):
    """A triangle mesh: vertices [V,3] float64, faces [F,3] int64."""
    out = read_ply_elements(path)
    if 'face' not in out:
        sys.exit(f'{path}: no face element (a point cloud, not a mesh)')
    v = out['vertex']
    return np.stack([v['x'], v['y'], v['z']], 1).astype(np.float64), out['face']


def sample(v, f, n, rng):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cross = np.cross(b - a, c - a)
    area = np.linalg.norm(cross, axis=1)
    normal = cross / np.maximum(area[:, None], 1e-20)
    k = rng.choice(len(f), n, p=area / area.sum())
    u, w = rng.random(n), rng.random(n)
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    return a[k] + u[:, None] * (b[k] - a[k]) + w[:, None] * (c[k] - a[k]), normal[k]


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    rng = np.random.default_rng(0)
    av, af = read_ply(sys.argv[1])
    sv, sf = read_ply(sys.argv[2])
    bv, _ = read_ply(sys.argv[3])
    pa, na = sample(av, af, 200000, rng)
    ps, ns = sample(sv, sf, 200000, rng)
    _, j = cKDTree(pa).query(ps)
    dot = (ns * na[j]).sum(1)
    err = 1 - dot
    print(f'signed NC scan -> avatar {dot.mean():.4f}; flipped: {100 * (dot < 0).mean():.2f} % of scan samples, '
          f'{100 * err[dot < 0].sum() / err.sum():.1f} % of the error')
    y = ps[:, 1]
    edges = np.quantile(y, np.linspace(0, 1, 9))
    for k in range(8):
        m = (y >= edges[k]) & (y <= edges[k + 1])
        print(f'height eighth {k} ({edges[k]:+.2f} to {edges[k + 1]:+.2f} m): NC {dot[m].mean():.4f}, '
              f'flipped {100 * (dot[m] < 0).mean():.2f} %, {100 * err[m].sum() / err.sum():.1f} % of the error')
    cos_s = np.abs(dot)
    cos_a, over = avatar_to_scan(pa, na, ps, ns, sv, sf)
    print(f'|NC| scan -> avatar {cos_s.mean():.4f}; both directions (spa eval\'s NC) {0.5 * (cos_s.mean() + cos_a.mean()):.4f}; '
          f'without the avatar samples over holes {0.5 * (cos_s.mean() + cos_a[~over].mean()):.4f}')
    body_distance, _ = cKDTree(bv).query(ps)
    for lo, hi in [(0, 5), (5, 10), (10, 20), (20, 50), (50, 1e9)]:
        m = (body_distance >= lo / 1e3) & (body_distance < hi / 1e3)
        if m.any():
            print(f'scan {lo:g}-{hi:g} mm from the body\'s vertices: {100 * m.mean():.1f} % of the samples, '
                  f'NC {dot[m].mean():.4f}, {100 * err[m].sum() / err.sum():.1f} % of the error')


def boundary_samples(v, f, step=0.001):
    """Points every `step` m along the open edges of (v, f), vertices welded by exact position."""
    _, weld = np.unique(v, axis=0, return_inverse=True)
    weld = weld.reshape(-1)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    we = np.sort(weld[e], axis=1)
    _, inv, count = np.unique(we, axis=0, return_inverse=True, return_counts=True)
    open_e = e[count[inv.reshape(-1)] == 1]
    pts = [np.zeros((0, 3))]
    for a, b in zip(v[open_e[:, 0]], v[open_e[:, 1]]):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        t = np.linspace(0, 1, k + 1)[:, None]
        pts.append(a + t * (b - a))
    return np.concatenate(pts), len(open_e)


def avatar_to_scan(pa, na, ps, ns, sv, sf):
    d, j = cKDTree(ps).query(pa)
    cos = np.abs((na * ns[j]).sum(1))
    err = 1 - cos
    rim, n_open = boundary_samples(sv, sf)
    over = np.zeros(len(pa), bool)
    if len(rim):
        dr, _ = cKDTree(rim).query(pa)
        over = (d > 0.003) & (dr < d + 0.001)
    print(f'|NC| avatar -> scan {cos.mean():.4f} (the scan has {n_open} open edges); avatar samples over the '
          f'scan\'s holes: {100 * over.mean():.2f} %, |NC| {cos[over].mean() if over.any() else float("nan"):.4f}, '
          f'{100 * err[over].sum() / err.sum():.1f} % of the error; elsewhere |NC| {cos[~over].mean():.4f}')
    return cos, over


if __name__ == '__main__':
    main()

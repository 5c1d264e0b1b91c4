"""Independent numpy reference of the SMPL-X forward pass (docs/METHOD.md section 12), float64.

Written from the document, not from the C++ code: a per-joint loop for the kinematic chain, the
joint regressor applied to the shaped vertices, hands from PCA / mean as described.

  smplx_reference.py forward MODEL.npz PARAMS.npz OUT.npz [correctives=1] [flat_hand_mean=0] [pca=0]
      writes vertices [B,V,3], joints [B,J',3], A [B,55,4,4], rest_joints [B,55,3]
  smplx_reference.py bench MODEL.npz REPS
      prints JSON: seconds per forward pass for batch 1 and 64, with and without correctives
"""
import json
import sys
import time

import numpy as np


def rodrigues(r):
    """[N,3] axis-angle -> [N,3,3]; angle = |r + 1e-8| as docs/METHOD.md section 12, step 5."""
    angle = np.linalg.norm(r + 1e-8, axis=1, keepdims=True)
    d = r / angle
    c = np.cos(angle)[:, :, None]
    s = np.sin(angle)[:, :, None]
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    o = np.zeros_like(x)
    K = np.stack([o, -z, y, z, o, -x, -y, x, o], 1).reshape(-1, 3, 3)
    return np.eye(3) + s * K + (1 - c) * (K @ K)


class Model:
    def __init__(self, path):
        m = np.load(path, allow_pickle=False)
        self.v_template = m["v_template"].astype(np.float64)
        V = self.v_template.shape[0]
        sd = m["shapedirs"].astype(np.float64)
        n = sd.shape[2]
        # v1.1: 300 shape + 100 expression; v1.0: 10 + 10.
        self.expr_start = 300 if n >= 400 else min(10, n)
        self.shapedirs = sd.reshape(V * 3, n)
        self.posedirs = m["posedirs"].astype(np.float64).reshape(V * 3, -1).T.copy()  # [486,V*3]
        self.J_regressor = m["J_regressor"].astype(np.float64)
        self.weights = m["weights"].astype(np.float64)
        parents = m["kintree_table"][0].astype(np.int64)
        parents[0] = -1
        self.parents = parents
        self.hcl, self.hcr = m["hands_componentsl"].astype(np.float64), m["hands_componentsr"].astype(np.float64)
        self.hml, self.hmr = m["hands_meanl"].astype(np.float64), m["hands_meanr"].astype(np.float64)
        self.faces = m["f"].astype(np.int64)
        self.lmk = None
        if "lmk_faces_idx" in m.files:
            self.lmk = (m["lmk_faces_idx"].astype(np.int64), m["lmk_bary_coords"].astype(np.float64))

    def forward(self, p, correctives=True, flat_hand_mean=False, pca=0):
        V = self.v_template.shape[0]
        betas, expr = p["betas"], p["expression"]
        B = betas.shape[0]
        lh, rh = p["left_hand_pose"], p["right_hand_pose"]
        if pca:
            lh, rh = lh @ self.hcl[:pca], rh @ self.hcr[:pca]
        if not flat_hand_mean:
            lh, rh = lh + self.hml, rh + self.hmr
        pose = np.concatenate([p["global_orient"], p["body_pose"], p["jaw_pose"], p["leye_pose"],
                               p["reye_pose"], lh, rh], 1).reshape(B, -1, 3)
        J = pose.shape[1]
        nb, ne = betas.shape[1], expr.shape[1]
        offs = betas @ self.shapedirs[:, :nb].T + expr @ self.shapedirs[:, self.expr_start:self.expr_start + ne].T
        v_shaped = self.v_template[None] + offs.reshape(B, V, 3)
        joints = np.einsum("jv,bvk->bjk", self.J_regressor, v_shaped)
        R = rodrigues(pose.reshape(-1, 3)).reshape(B, J, 3, 3)
        v_posed = v_shaped
        if correctives:
            feat = (R[:, 1:] - np.eye(3)).reshape(B, -1)
            v_posed = v_shaped + (feat @ self.posedirs).reshape(B, V, 3)
        G = np.zeros((B, J, 4, 4))
        for j in range(J):
            T = np.zeros((B, 4, 4))
            T[:, :3, :3] = R[:, j]
            T[:, 3, 3] = 1
            pj = self.parents[j]
            T[:, :3, 3] = joints[:, j] - (joints[:, pj] if j > 0 else 0)
            G[:, j] = T if j == 0 else G[:, pj] @ T
        A = G.copy()
        A[:, :, :3, 3] -= np.einsum("bjkl,bjl->bjk", G[:, :, :3, :3], joints)
        Tv = (self.weights @ A.reshape(B, J, 16)).reshape(B, V, 4, 4)
        verts = (Tv[:, :, :3, :3] * v_posed[:, :, None, :]).sum(-1) + Tv[:, :, :3, 3] + p["transl"][:, None]
        posed = [G[:, :, :3, 3] + p["transl"][:, None]]
        if self.lmk is not None:
            idx, bary = self.lmk
            tri = verts[:, self.faces[idx]]  # [B,L,3,3]
            posed.append(np.einsum("blkc,lk->blc", tri, bary))
        return verts, np.concatenate(posed, 1), A, joints


def random_params(B, nb, ne, rng):
    p = {"betas": rng.standard_normal((B, nb)), "expression": rng.standard_normal((B, ne))}
    for k, n in [("global_orient", 3), ("body_pose", 63), ("jaw_pose", 3), ("leye_pose", 3), ("reye_pose", 3),
                 ("left_hand_pose", 45), ("right_hand_pose", 45), ("transl", 3)]:
        p[k] = 0.3 * rng.standard_normal((B, n))
    return p


def main(argv):
    if argv[0] == "forward":
        model = Model(argv[1])
        p = {k: v.astype(np.float64) for k, v in np.load(argv[2]).items()}
        flags = [int(a) for a in argv[4:]] + [1, 0, 0][len(argv) - 4:]
        verts, joints, A, rest = model.forward(p, bool(flags[0]), bool(flags[1]), flags[2])
        np.savez(argv[3], vertices=verts, joints=joints, A=A, rest_joints=rest)
    elif argv[0] == "bench":
        model = Model(argv[1])
        reps = int(argv[2])
        rng = np.random.default_rng(0)
        out = {}
        for B in (1, 64):
            p = random_params(B, 10, 10, rng)
            for corr in (True, False):
                model.forward(p, corr)
                times = []
                for _ in range(reps):
                    t = time.perf_counter()
                    model.forward(p, corr)
                    times.append(time.perf_counter() - t)
                out["%d_%d" % (B, int(corr))] = float(np.median(times))
        print(json.dumps(out))
    else:
        raise SystemExit("usage: smplx_reference.py forward|bench ...")


if __name__ == "__main__":
    main(sys.argv[1:])

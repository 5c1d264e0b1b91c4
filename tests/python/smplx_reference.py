"""A float64 numpy SMPL-X forward pass written from /work/shared/docs/SMPLX.md (steps 1-8), the
reference spa.BodyModel.forward is checked against. Reads the model file with numpy itself."""
import numpy as np


class Reference:
    def __init__(self, path):
        d = np.load(path, allow_pickle=False)
        self.v_template = d["v_template"].astype(np.float64)
        self.faces = d["f"].astype(np.int64)
        sd = d["shapedirs"].astype(np.float64)
        self.num_shape = 300 if sd.shape[-1] == 400 else sd.shape[-1] // 2
        self.shapedirs, self.exprdirs = sd[..., :self.num_shape], sd[..., self.num_shape:]
        self.posedirs = d["posedirs"].astype(np.float64)          # (V, 3, 486)
        self.J_regressor = d["J_regressor"].astype(np.float64)    # (55, V)
        self.weights = d["weights"].astype(np.float64)            # (V, 55)
        parents = d["kintree_table"][0].astype(np.int64)
        parents[0] = -1
        self.parents = parents
        self.hands_mean = [d["hands_meanl"].astype(np.float64), d["hands_meanr"].astype(np.float64)]
        self.hands_components = [d["hands_componentsl"].astype(np.float64), d["hands_componentsr"].astype(np.float64)]
        self.lmk_faces_idx = d["lmk_faces_idx"].astype(np.int64) if "lmk_faces_idx" in d else None
        self.lmk_bary_coords = d["lmk_bary_coords"].astype(np.float64) if "lmk_bary_coords" in d else None


def rodrigues(r):
    """(..., 3) axis-angle -> (..., 3, 3), angle = |r + 1e-8| as smplx computes it."""
    angle = np.linalg.norm(r + 1e-8, axis=-1, keepdims=True)
    k = r / angle
    K = np.zeros(r.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    s, c = np.sin(angle)[..., None], np.cos(angle)[..., None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def forward(m, p, flat_hand_mean=False, num_pca_comps=0):
    """p: dict of (B, N) arrays with every key. Returns vertices (B,V,3), joints (B,55,3),
    A (B,55,4,4) and landmarks (B,L,3) (None without lmk_faces_idx)."""
    g = lambda k: np.asarray(p[k], dtype=np.float64)
    B = g("global_orient").shape[0]
    hands = []
    for side, key in enumerate(("left_hand_pose", "right_hand_pose")):
        h = g(key)
        if num_pca_comps:
            h = h @ m.hands_components[side][:num_pca_comps]
        if not flat_hand_mean:
            h = h + m.hands_mean[side]
        hands.append(h)
    full = np.concatenate([g("global_orient"), g("body_pose"), g("jaw_pose"), g("leye_pose"), g("reye_pose"), *hands],
                          axis=1).reshape(B, 55, 3)
    betas, expr = g("betas"), g("expression")
    v_shaped = (m.v_template + np.einsum("bl,vkl->bvk", betas, m.shapedirs[..., :betas.shape[1]])
                + np.einsum("bl,vkl->bvk", expr, m.exprdirs[..., :expr.shape[1]]))
    J = np.einsum("jv,bvk->bjk", m.J_regressor, v_shaped)
    R = rodrigues(full)
    feature = (R[:, 1:] - np.eye(3)).reshape(B, -1)
    v_posed = v_shaped + np.einsum("bp,vkp->bvk", feature, m.posedirs)
    G = np.zeros((B, 55, 4, 4))
    for j in range(55):
        local = np.zeros((B, 4, 4))
        local[:, :3, :3] = R[:, j]
        local[:, :3, 3] = J[:, j] - (J[:, m.parents[j]] if j else 0)
        local[:, 3, 3] = 1
        G[:, j] = local if j == 0 else G[:, m.parents[j]] @ local
    A = G.copy()
    A[:, :, :3, 3] -= np.einsum("bjkl,bjl->bjk", G[:, :, :3, :3], J)
    T = np.einsum("vj,bjkl->bvkl", m.weights, A)
    transl = g("transl")[:, None, :]
    verts = np.einsum("bvkl,bvl->bvk", T[:, :, :3, :3], v_posed) + T[:, :, :3, 3] + transl
    joints = G[:, :, :3, 3] + transl
    lmk = None
    if m.lmk_faces_idx is not None:
        tri = verts[:, m.faces[m.lmk_faces_idx]]  # (B, L, 3, 3)
        lmk = np.einsum("blik,li->blk", tri, m.lmk_bary_coords)
    return verts, joints, A, lmk

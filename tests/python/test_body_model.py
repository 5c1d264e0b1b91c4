"""spa.BodyModel: forward equals the numpy reference (tests/body/smplx_reference.py) and `spa pose` to 1e-5 on
random batched parameters; smplx's keywords, defaults and batch rules; the model's arrays."""
import os

import numpy as np
import pytest

import spa
import smplx_reference
from conftest import run_cli

KEYS = ["betas", "expression", "global_orient", "body_pose", "jaw_pose", "leye_pose", "reye_pose",
        "left_hand_pose", "right_hand_pose", "transl"]


def random_params(rng, B, nb=10, ne=10, hands=45):
    width = {"betas": nb, "expression": ne, "body_pose": 63, "left_hand_pose": hands, "right_hand_pose": hands}
    p = {k: rng.normal(0, 0.3, (B, width.get(k, 3))) for k in KEYS}
    p["betas"] = rng.normal(0, 1.0, (B, nb))
    p["expression"] = rng.normal(0, 1.0, (B, ne))
    return p


@pytest.fixture(scope="module")
def ref(world):
    return smplx_reference.Model(world["model"])


def test_forward_equals_the_numpy_reference_batched(model, ref):
    p = random_params(np.random.default_rng(0), B=4)
    out = model.forward(**{k: v.astype(np.float32) for k, v in p.items()})
    v, j, A, _ = ref.forward(p)
    assert out.vertices.dtype == np.float32 and out.vertices.flags["C_CONTIGUOUS"]
    assert out.vertices.shape == (4, model.num_vertices, 3)
    assert out.A.shape == (4, 55, 4, 4)
    np.testing.assert_allclose(out.vertices, v, atol=1e-5, rtol=0)
    assert out.joints.shape == j.shape  # 55 joints + landmarks
    np.testing.assert_allclose(out.joints, j, atol=1e-5, rtol=0)
    np.testing.assert_allclose(out.A, A, atol=1e-5, rtol=0)
    # Each row on its own gives the same as in the batch.
    one = model.forward(**{k: v[2:3].astype(np.float32) for k, v in p.items()})
    np.testing.assert_allclose(one.vertices[0], out.vertices[2], atol=1e-6, rtol=0)


def test_pca_hands_and_flat_hand_mean_follow_smplx(world, ref):
    pca = spa.BodyModel(world["model"])  # smplx's defaults: use_pca=True, num_pca_comps=6
    assert pca.use_pca and pca.num_pca_comps == 6 and not pca.flat_hand_mean and pca.num_betas == 10
    p = random_params(np.random.default_rng(1), B=2, hands=6)
    out = pca(**p, return_full_pose=True)  # float64 inputs are accepted
    v, j, A, _ = ref.forward(p, pca=6)
    np.testing.assert_allclose(out.vertices, v, atol=1e-5, rtol=0)
    assert out.full_pose.shape == (2, 165)
    lh = p["left_hand_pose"] @ ref.hcl[:6] + ref.hml
    np.testing.assert_allclose(out.full_pose[:, 75:120], lh, atol=1e-5, rtol=0)
    flat = spa.BodyModel(world["model"], use_pca=False, flat_hand_mean=True)
    p = random_params(np.random.default_rng(2), B=1)
    v, _, _, _ = ref.forward(p, flat_hand_mean=True)
    np.testing.assert_allclose(flat.forward(**p).vertices, v, atol=1e-5, rtol=0)
    v, _, _, _ = ref.forward(p, correctives=False, flat_hand_mean=True)
    np.testing.assert_allclose(flat.forward(**p, pose_correctives=False).vertices, v, atol=1e-5, rtol=0)


def test_forward_equals_spa_pose(model, world, tmp_path):
    p = random_params(np.random.default_rng(3), B=3)
    frames = tmp_path / "frames"
    frames.mkdir()
    for b in range(3):
        spa.save_params(frames / f"f{b}.pkl", {k: v[b:b + 1] for k, v in p.items()})
    run_cli("pose", "--model", world["model"], "--params", frames, "--out", tmp_path / "posed", "--batch", "3",
            "--joints", tmp_path / "joints")
    out = model.forward(**p)
    for b in range(3):
        mesh = spa.io.read_ply(tmp_path / "posed" / f"f{b}.ply")
        np.testing.assert_allclose(mesh["vertices"], out.vertices[b], atol=1e-5, rtol=0)
        np.testing.assert_array_equal(mesh["faces"], model.faces)
        joints = spa.io.read_ply(tmp_path / "joints" / f"f{b}.ply")["vertices"]
        np.testing.assert_allclose(joints, out.joints[b], atol=1e-5, rtol=0)


def test_batch_rules_and_defaults(model):
    zero = model.forward()
    assert zero.vertices.shape == (1, model.num_vertices, 3)  # batch_size = 1
    # Zero pose and shape (hands at their mean) equals posing with explicit zeros.
    np.testing.assert_allclose(zero.vertices, model.forward(betas=np.zeros((1, 10))).vertices, atol=0)
    # Rows of 1 broadcast against B; B comes from the inputs.
    pose = np.random.default_rng(4).normal(0, 0.3, (5, 63))
    out = model.forward(body_pose=pose, betas=np.ones((1, 10)), transl=[0.0, 1.0, 0.0])
    assert out.vertices.shape[0] == 5
    single = model.forward(body_pose=pose[3], betas=np.ones(10), transl=np.array([[0, 1, 0]]))
    np.testing.assert_allclose(single.vertices[0], out.vertices[3], atol=1e-6)
    # (B, 21, 3) body poses are the (B, 63) ones.
    np.testing.assert_allclose(model.forward(body_pose=pose.reshape(5, 21, 3)).vertices,
                               model.forward(body_pose=pose).vertices, atol=0)
    assert model.forward(return_verts=False).vertices is None
    assert model.forward(return_shaped=False).v_shaped is None
    # Fewer betas than the default are zero-padded, as spa's params files are.
    b3 = np.array([[0.5, -0.2, 0.1]])
    np.testing.assert_allclose(model.forward(betas=b3).vertices,
                               model.forward(betas=np.pad(b3, ((0, 0), (0, 7)))).vertices, atol=1e-6)
    batched = spa.BodyModel(model.model_path, use_pca=False, batch_size=3)
    assert batched.forward().vertices.shape[0] == 3


def test_model_arrays(model, world):
    d = np.load(world["model"])
    np.testing.assert_array_equal(model.faces, d["f"].astype(np.int64))
    assert model.faces.dtype == np.int64
    parents = d["kintree_table"][0].astype(np.int64)
    parents[0] = -1
    np.testing.assert_array_equal(model.parents, parents)
    parts = model.parts
    assert parts.shape == (model.num_vertices,) and parts.min() >= 0 and parts.max() <= 7
    # part(v) = argmax of the summed weights of the part's joints (docs/METHOD.md section 12).
    joints_of = [[12, 15, 22, 23, 24], [0, 3, 6, 9, 13, 14], [16, 18], [17, 19], [20] + list(range(25, 40)),
                 [21] + list(range(40, 55)), [1, 4, 7, 10], [2, 5, 8, 11]]
    summed = np.stack([d["weights"][:, js].sum(1) for js in joints_of], 1)
    assert (np.argmax(summed, 1) == parts).mean() > 0.999
    assert spa.BodyModel.part_names[4] == "left_hand" and spa.BodyModel.joint_names[20] == "left_wrist"
    np.testing.assert_allclose(model.v_template, d["v_template"], atol=1e-7)


def test_model_folder_as_smplx(world, tmp_path):
    os.symlink(world["model"], tmp_path / "SMPLX_FEMALE.npz")
    m = spa.BodyModel(tmp_path, gender="female", use_pca=False)
    assert m.model_path.endswith("SMPLX_FEMALE.npz")
    with pytest.raises(FileNotFoundError):
        spa.BodyModel(tmp_path, gender="male")

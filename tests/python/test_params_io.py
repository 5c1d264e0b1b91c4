"""spa.load_params / save_params (X-Humans keys, .pkl / .json / .npz) and spa.io against numpy,
Python's pickle and spa's own PLY files."""
import json
import pickle

import numpy as np
import pytest

import spa

KEYS = ["betas", "expression", "global_orient", "body_pose", "jaw_pose", "leye_pose", "reye_pose",
        "left_hand_pose", "right_hand_pose", "transl"]
WIDTH = {"betas": 10, "expression": 10, "body_pose": 63, "left_hand_pose": 45, "right_hand_pose": 45}


def params(B=2, seed=0):
    rng = np.random.default_rng(seed)
    return {k: rng.normal(0, 0.3, (B, WIDTH.get(k, 3))).astype(np.float32) for k in KEYS}


@pytest.mark.parametrize("ext", [".pkl", ".json", ".npz"])
def test_save_load_round_trip(tmp_path, ext):
    p = params()
    path = tmp_path / f"p{ext}"
    spa.save_params(path, p)
    back = spa.load_params(path)
    assert sorted(back) == sorted(KEYS)
    for k in KEYS:
        assert back[k].dtype == np.float32 and back[k].shape == p[k].shape, k
        np.testing.assert_allclose(back[k], p[k], atol=1e-6, err_msg=k)


def test_files_are_what_python_reads(tmp_path):
    p = params(B=1)
    spa.save_params(tmp_path / "p.pkl", p)
    with open(tmp_path / "p.pkl", "rb") as f:
        py = pickle.load(f)
    assert sorted(py) == sorted(KEYS)
    np.testing.assert_array_equal(py["body_pose"], p["body_pose"])
    spa.save_params(tmp_path / "p.npz", p)
    np.testing.assert_array_equal(np.load(tmp_path / "p.npz")["transl"], p["transl"])
    spa.save_params(tmp_path / "p.json", p)
    with open(tmp_path / "p.json") as f:
        np.testing.assert_allclose(json.load(f)["left_hand_pose"], p["left_hand_pose"], atol=1e-6)


def test_load_params_reads_python_written_xhumans_files(tmp_path, model):
    # An X-Humans-style pickle written by Python: (N,) float64 arrays, some keys missing.
    rng = np.random.default_rng(5)
    d = {"global_orient": rng.normal(size=3), "body_pose": rng.normal(size=63), "transl": rng.normal(size=3),
         "betas": rng.normal(size=(1, 4))}
    with open(tmp_path / "x.pkl", "wb") as f:
        pickle.dump(d, f, protocol=4)
    raw = spa.load_params(tmp_path / "x.pkl")
    assert sorted(raw) == sorted(d)
    np.testing.assert_allclose(raw["body_pose"], d["body_pose"][None], atol=1e-6)
    full = spa.load_params(tmp_path / "x.pkl", model=model)
    assert sorted(full) == sorted(KEYS)
    assert full["betas"].shape == (1, 10) and full["left_hand_pose"].shape == (1, 45)
    np.testing.assert_allclose(full["betas"][0, :4], d["betas"][0], atol=1e-6)
    assert not full["betas"][0, 4:].any() and not full["jaw_pose"].any()
    # What load_params returns poses directly.
    out = model.forward(**full)
    assert out.vertices.shape == (1, model.num_vertices, 3)


def test_read_npz_equals_numpy(tmp_path, world):
    arrays = {"a": np.arange(12, dtype=np.int32).reshape(3, 4), "f": np.asfortranarray(np.random.rand(3, 5)),
              "b": np.array([True, False]), "big": np.arange(5, dtype=">f8")}
    np.savez_compressed(tmp_path / "x.npz", **arrays)
    got = spa.io.read_npz(tmp_path / "x.npz")
    assert sorted(got) == sorted(arrays)
    for k, v in arrays.items():
        assert got[k].dtype == v.dtype and got[k].shape == v.shape, k
        np.testing.assert_array_equal(got[k], v)
    ref = np.load(world["model"])
    model = spa.io.read_npz(world["model"])
    np.testing.assert_array_equal(model["shapedirs"], ref["shapedirs"])
    spa.io.write_npz(tmp_path / "y.npz", {"w": ref["weights"], "k": ref["kintree_table"]})
    back = np.load(tmp_path / "y.npz")
    np.testing.assert_array_equal(back["w"], ref["weights"])
    assert back["k"].dtype == ref["kintree_table"].dtype


def test_read_pickle_equals_pickle_load(tmp_path):
    value = {"name": "x", "n": 3, "f": 2.5, "none": None, "flag": True, "list": [1, 2.0, "s"], "tuple": (1, b"b"),
             "arr": np.arange(6, dtype=np.float32).reshape(2, 3), 7: "int key"}
    with open(tmp_path / "v.pkl", "wb") as f:
        pickle.dump(value, f, protocol=2)
    got = spa.io.read_pickle(tmp_path / "v.pkl")
    arr = got.pop("arr")
    want = dict(value)
    np.testing.assert_array_equal(arr, want.pop("arr"))
    assert got == want


def test_ply_round_trip(tmp_path, model):
    out = model.forward(body_pose=np.full((1, 63), 0.1))
    rng = np.random.default_rng(6)
    colors = rng.integers(0, 256, (model.num_vertices, 3), dtype=np.uint8)
    mesh = {"vertices": out.vertices[0], "faces": model.faces, "colors": colors, "labels": model.parts}
    for binary in (True, False):
        spa.io.write_ply(tmp_path / "m.ply", mesh, binary=binary)
        back = spa.io.read_ply(tmp_path / "m.ply")
        np.testing.assert_allclose(back["vertices"], mesh["vertices"], atol=1e-6 if not binary else 0)
        np.testing.assert_array_equal(back["faces"], model.faces)
        np.testing.assert_array_equal(back["colors"], colors)
        np.testing.assert_array_equal(back["labels"], model.parts)
    # A tuple (V, F, colours) and bare points are accepted as well.
    spa.io.write_ply(tmp_path / "t.ply", (out.vertices[0], model.faces, colors))
    np.testing.assert_array_equal(spa.io.read_ply(tmp_path / "t.ply")["colors"], colors)
    spa.io.write_ply(tmp_path / "p.ply", out.vertices[0][:100])
    pts = spa.io.read_ply(tmp_path / "p.ply")
    assert pts["vertices"].shape == (100, 3) and pts["faces"].shape == (0, 3)

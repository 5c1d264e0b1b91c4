"""spa.Avatar (pose, mesh, compose), spa.evaluate and spa.render against the CLI's verbs on the
tiny avatar of conftest.py."""
import gc
import glob
import json
import os

import numpy as np
import pytest

import spa
from conftest import run_cli


@pytest.fixture(scope="module")
def avatar(world, model):
    return spa.Avatar.load(world["avatar"], model=model)


@pytest.fixture(scope="module")
def frame(world):
    """The first test frame's params file (a posed, translated frame the avatar has not seen)."""
    files = sorted(glob.glob(f"{world['subject']}/test/*/SMPLX/*.pkl"))
    assert files, f"no test params under {world['subject']}"
    return files[0]


def test_pose_shapes_and_template(avatar, model, frame):
    points, normals, labels, colors = avatar.pose(spa.load_params(frame))
    N = avatar.num_points
    assert points.shape == (1, N, 3) and normals.shape == (1, N, 3) and points.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(normals[0], axis=1), 1, atol=1e-4)
    assert labels.shape == (N,) and set(np.unique(labels)) <= set(range(8)) and len(np.unique(labels)) == 8
    assert colors.shape == (N, 3) and colors.min() >= 0 and colors.max() <= 1
    # A batch of two poses is each pose on its own; a params file is its dict.
    p, template = spa.load_params(frame, model=model), avatar.template_params()
    two = {k: np.concatenate([v, template[k]]) for k, v in p.items()}
    batch = avatar.pose(two)[0]
    np.testing.assert_allclose(batch[0], points[0], atol=1e-5)
    np.testing.assert_allclose(batch[1], avatar.pose()[0][0], atol=1e-5)
    np.testing.assert_allclose(avatar.pose(frame)[0], points, atol=0)
    # Posed points follow the body: most lie within a few cm of its posed vertices (means differ:
    # the points are area-uniform, the vertices dense on the head and hands).
    body = model.forward(**p).vertices[0]
    nearest = np.sqrt(((points[0][:, None, :] - body[None, :, :]) ** 2).sum(-1).min(1))
    assert np.median(nearest) < 0.05, np.median(nearest)  # a wrong pose or translation: > 0.1


def test_mesh_equals_spa_animate(avatar, world, frame, tmp_path):
    V, F, C = avatar.mesh(spa.load_params(frame))
    run_cli("animate", "--avatar", world["avatar"], "--motion", frame, "--out", tmp_path)
    written = glob.glob(str(tmp_path / "*.ply"))
    assert len(written) == 1, written
    cli = spa.io.read_ply(written[0])
    assert V.shape == cli["vertices"].shape and F.shape == cli["faces"].shape
    np.testing.assert_allclose(V, cli["vertices"], atol=1e-5)
    np.testing.assert_array_equal(F, cli["faces"])
    np.testing.assert_array_equal(C, cli["colors"])
    assert C.dtype == np.uint8


def test_evaluate_equals_spa_eval(avatar, world, tmp_path):
    opts = dict(frames="0:1", samples=2000, iou_grid=32, seed=4, baselines=False)
    got = spa.evaluate(avatar, world["subject"], split="test", **opts)
    run_cli("eval", "--avatar", world["avatar"], "--subject", world["subject"], "--out", tmp_path, "--split", "test",
            "--frames", "0:1", "--samples", 2000, "--iou-grid", 32, "--seed", 4, "--no-baselines")
    with open(tmp_path / "metrics.json") as f:
        want = json.load(f)
    assert len(got["rows"]) == len(want["rows"]) == 3  # all, hands, face
    for g, w in zip(got["rows"], want["rows"]):
        g, w = dict(g), dict(w)
        g.pop("seconds"), w.pop("seconds")  # inference time, not a result
        assert sorted(g) == sorted(w)
        for k in ("frame", "method", "region"):
            assert g[k] == w[k]
        for k in set(g) - {"frame", "method", "region"}:
            assert g[k] == pytest.approx(w[k], rel=1e-9, abs=1e-12), (k, g, w)
    assert got["train_seconds"] == want["train_seconds"]
    assert "cd_mm" in got["markdown"] or "CD" in got["markdown"]


def test_render_draws_the_mesh(avatar, frame):
    V, F, C = avatar.mesh(spa.load_params(frame))
    img = spa.render((V, F, C), width=64, height=96, yaw=30)
    assert img.shape == (96, 64, 3) and img.dtype == np.uint8
    covered = (img != 255).any(axis=2).mean()
    assert 0.05 < covered < 0.9  # the body, framed, on a white background
    pts = spa.render(avatar.pose()[0][0], width=32, height=32, color="normals")
    assert pts.shape == (32, 32, 3) and (pts != 255).any()


def test_compose_takes_the_donors_texture_as_spa_compose(avatar, world, tmp_path):
    donor = spa.Avatar.load(world["donor"])
    composed = avatar.compose(donor, ["head", 4], mode="texture")  # names or part ids
    run_cli("compose", "--base", world["avatar"], "--donor", world["donor"], "--parts", "head,left_hand",
            "--mode", "texture", "--out", tmp_path / "cli")
    assert composed.composed and composed.num_points == avatar.num_points
    points, _, labels, colors = composed.pose()
    cli = spa.Avatar.load(tmp_path / "cli").pose()
    np.testing.assert_allclose(points, cli[0], atol=1e-6)
    np.testing.assert_allclose(colors, cli[3], atol=1e-6)
    # Texture mode keeps the base's geometry; head and left-hand points take the donor's colours.
    base_points, _, base_labels, base_colors = avatar.pose()
    donor_colors = donor.pose()[3]
    assert np.abs(donor_colors - base_colors).max() > 0.01  # the two avatars differ
    d2 = ((points[0][:, None, :] - base_points[0][None, :, :]) ** 2).sum(-1)
    j = d2.argmin(1)  # the base point each composed point is
    assert np.sqrt(d2[np.arange(len(j)), j]).max() < 1e-5
    swapped = np.isin(base_labels[j], [0, 4])
    assert swapped.any() and not swapped.all()
    want = np.where(swapped[:, None], donor_colors[j], base_colors[j])
    np.testing.assert_allclose(colors, want, atol=1e-5)
    root = composed.root
    del composed
    gc.collect()
    assert not os.path.exists(root)  # the temporary folder went with the object
    kept = avatar.compose(world["donor"], "head", mode="points", out=tmp_path / "kept")
    assert kept.root == str(tmp_path / "kept") and spa.Avatar.load(tmp_path / "kept").composed

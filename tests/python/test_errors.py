"""Bad inputs raise the right Python exception with spa's message, never crash the interpreter:
ValueError for shapes, dtypes, NaN and bad options; FileNotFoundError for missing inputs;
spa.Error (a RuntimeError) for what spa itself rejects (corrupt files, mismatched models)."""
import errno

import numpy as np
import pytest

import spa


def test_forward_bad_shapes_dtypes_and_values(model):
    with pytest.raises(ValueError, match=r"body_pose: shape \(2, 60\), expected \(B, 63\)"):
        model.forward(body_pose=np.zeros((2, 60)))
    with pytest.raises(ValueError, match="left_hand_pose.*expected \\(B, 45\\)"):
        model.forward(left_hand_pose=np.zeros((1, 6)))  # PCA coefficients on a use_pca=False model
    with pytest.raises(ValueError, match="use_pca=False"):
        spa.BodyModel(model.model_path).forward(left_hand_pose=np.zeros((1, 45)))
    with pytest.raises(ValueError, match="body_pose: 2 rows, but another parameter has 3"):
        model.forward(body_pose=np.zeros((2, 63)), transl=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="betas.*components"):
        model.forward(betas=np.zeros((1, 1000)))
    with pytest.raises(ValueError, match="transl: element 1 is nan"):
        model.forward(transl=np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="inf"):
        model.forward(global_orient=np.array([[np.inf, 0, 0]]))
    with pytest.raises(ValueError, match="dtype <U1 is not a real number type"):
        model.forward(transl=np.array(["a", "b", "c"]))
    with pytest.raises(ValueError, match="dtype bool"):
        model.forward(transl=np.array([True, False, True]))
    with pytest.raises(ValueError, match="dtype complex128"):
        model.forward(transl=np.zeros(3, dtype=complex))
    with pytest.raises(ValueError, match="expected \\(N,\\), \\(B, N\\) or \\(B, N/3, 3\\)"):
        model.forward(transl=np.zeros((1, 1, 1, 3)))
    with pytest.raises(ValueError, match="pose2rot=False"):
        model.forward(pose2rot=False)
    with pytest.raises(TypeError):
        model.forward(bodypose=np.zeros((1, 63)))  # a misspelt keyword is not ignored
    with pytest.raises(ValueError, match="num_pca_comps = 99"):
        spa.BodyModel(model.model_path, num_pca_comps=99)


def test_missing_files_raise_file_not_found(tmp_path, model, world):
    missing = tmp_path / "none.npz"
    calls = [lambda: spa.BodyModel(missing), lambda: spa.load_params(missing), lambda: spa.io.read_npz(missing),
             lambda: spa.io.read_pickle(missing), lambda: spa.io.read_ply(missing),
             lambda: spa.Avatar.load(missing), lambda: spa.train(model, missing, tmp_path / "out", preset="tiny"),
             lambda: spa.train(missing, world["subject"], tmp_path / "out", preset="tiny")]
    for call in calls:
        with pytest.raises(FileNotFoundError) as e:
            call()
        assert e.value.errno == errno.ENOENT and e.value.filename == str(missing)


def test_corrupt_and_mismatched_inputs_raise_spa_error(tmp_path, world):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 this is not a zip archive")
    with pytest.raises(spa.Error, match="bad.npz"):
        spa.io.read_npz(bad)
    with pytest.raises(spa.Error):
        spa.BodyModel(bad)
    assert issubclass(spa.Error, RuntimeError)
    evil = tmp_path / "evil.pkl"
    import os
    import pickle
    with open(evil, "wb") as f:
        pickle.dump(os.system, f)  # a global outside the data constructors: never executed
    with pytest.raises(spa.Error, match="posix.system|os.system"):
        spa.io.read_pickle(evil)
    nan = tmp_path / "nan.npz"
    np.savez(nan, transl=np.array([[0, np.nan, 0]]))
    with pytest.raises(spa.Error, match="transl"):
        spa.load_params(nan)
    nan_json = tmp_path / "nan.json"  # Python's json.dump writes NaN, which is not JSON
    nan_json.write_text('{"transl": [0, NaN, 0]}')
    with pytest.raises(spa.Error, match="nan.json' is not valid JSON"):
        spa.load_params(nan_json)
    # An avatar posed with another body model (other vertices) is refused before any work.
    from conftest import run_cli
    run_cli("make-body-model", "--out", tmp_path / "other.npz", "--vertices", "2000", "--seed", "5")
    with pytest.raises(spa.Error, match="trained on a body model with V="):
        spa.Avatar.load(world["avatar"], model=spa.BodyModel(tmp_path / "other.npz", use_pca=False))


def test_bad_options_raise_value_error(world, model, tmp_path):
    avatar = spa.Avatar.load(world["avatar"], model=model)
    with pytest.raises(ValueError, match="unknown mesher 'poisson'"):
        avatar.mesh(mesher="poisson")
    with pytest.raises(ValueError, match="2 rows, expected 1"):
        avatar.mesh({"transl": np.zeros((2, 3))})
    with pytest.raises(ValueError, match="unknown parameter 'pose'"):
        avatar.pose({"pose": np.zeros(3)})
    with pytest.raises(ValueError, match="unknown body part 'tail'"):
        avatar.compose(world["avatar"], "tail")
    with pytest.raises(ValueError, match="composition mode"):
        avatar.compose(world["avatar"], "head", mode="blend")
    with pytest.raises(ValueError, match="split 'val'"):
        spa.evaluate(avatar, world["subject"], split="val")
    with pytest.raises(ValueError, match="unknown preset 'huge'"):
        spa.train(model, world["subject"], tmp_path / "o", preset="huge")
    with pytest.raises(ValueError, match="not_a_key"):
        spa.train(model, world["subject"], tmp_path / "o", preset="tiny", config={"not_a_key": 1})
    with pytest.raises(ValueError, match="color 'plaid'"):
        spa.render(np.zeros((4, 3)), color="plaid")
    with pytest.raises(ValueError, match="index 9 out of range"):
        spa.render((np.zeros((3, 3)), np.array([[0, 1, 9]])))
    with pytest.raises(ValueError, match=r"shape \(4, 2\), expected \(N, 3\)"):
        spa.io.write_ply(tmp_path / "x.ply", np.zeros((4, 2)))
    with pytest.raises(ValueError, match="extension '.txt'"):
        spa.save_params(tmp_path / "p.txt", {})
    with pytest.raises(ValueError, match="body_pose"):
        spa.save_params(tmp_path / "p.pkl", {"body_pose": np.zeros(60)})
    with pytest.raises(TypeError, match="callable"):
        spa.train(model, world["subject"], tmp_path / "o", preset="tiny", progress=3)

"""Hostile arguments never crash or hang the interpreter: every public function and method of
`spa` (found by introspection, so a new one fails test_every_public_function_is_covered until it
has cases here) is called with wrong shapes and dtypes, NaN / inf, empty, non-contiguous and
read-only arrays, wrong types, paths that are directories, FIFOs, /dev/zero or the files of
fuzz/regressions/, and sizes past what the machine holds. Each call must return (where the
argument is valid: a non-contiguous array, say) or raise ValueError / TypeError / OSError /
RuntimeError / MemoryError (spa.Error is a RuntimeError) whose message names the argument (its
parameter name or its path).

The calls run in a worker process (this file run as a script), one after another; a call that
kills it (a signal) or stalls past its timeout is reported as such, and the worker is restarted
after it for the calls left, so that one crash does not hide the others."""
import inspect
import json
import os
import re
import selectors
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
REGRESSIONS = os.path.join(ROOT, "fuzz", "regressions")
ACCEPTED = (ValueError, TypeError, OSError, RuntimeError, MemoryError)  # spa.Error is a RuntimeError
TIMEOUT = float(os.environ.get("SPA_HOSTILE_TIMEOUT", 20))  # seconds one call may take (valid ones: well under 1 s)
HUGE = 10 ** 7  # rows of the "valid but huge" batches


# ---------------------------------------------------------------------------------------------
# The cases. Each attacks one parameter of one function ("spa.io.read_npz", "spa.BodyModel.forward")
# and is a callable of the context `c` (spa, the tiny model and avatar, the hostile paths).

class Case:
    def __init__(self, target, param, label, fn, names=(), ok=False, timeout=TIMEOUT, memory=False, any_message=False):
        self.target, self.param, self.fn = target, param, fn
        self.id = f"{target}:{param}:{label}"
        self.names = tuple(names) if names else ((param,) if param else ())
        self.ok = ok  # the argument is valid: returning is right too
        self.timeout = timeout
        self.memory = memory  # a valid but huge input: returns, or MemoryError stating the size
        self.any_message = any_message  # the user's own exception, re-raised as it is


def _bad_arrays():
    """(label, value builder, valid?) of array arguments that expect float (N, 3) rows."""
    class RaisingArray:
        def __array__(self, *a, **k):
            raise RuntimeError("__array__ refuses")

    class Weird:
        pass

    def readonly():
        a = np.zeros((1, 3))
        a.setflags(write=False)
        return a

    return [
        ("str", lambda: "abc", False), ("bytes", lambda: b"abc", False), ("dict", lambda: {"a": 1}, False),
        ("ragged", lambda: [[1, 2], [3]], False), ("object", lambda: np.array([Weird(), 1, 2], dtype=object), False),
        ("obj", lambda: Weird(), False), ("raising_array", lambda: RaisingArray(), False),
        ("complex", lambda: np.zeros(3, complex), False), ("bool", lambda: np.ones(3, bool), False),
        ("str_array", lambda: np.array(["1", "2", "3"]), False),
        ("datetime", lambda: np.array(["2020-01-01"] * 3, dtype="datetime64[D]"), False),
        ("structured", lambda: np.zeros(3, dtype=[("a", "f4")]), False),
        ("nan", lambda: np.array([0, np.nan, 0]), False), ("inf", lambda: np.array([[np.inf, 0, 0]]), False),
        ("neg_inf", lambda: np.array([[0, 0, -np.inf]], np.float32), False),
        ("float32_overflow", lambda: np.array([0, 1e300, 0]), False),
        ("empty", lambda: np.zeros(0), False), ("empty_rows", lambda: np.zeros((0, 3)), False),
        ("empty_cols", lambda: np.zeros((3, 0)), False), ("empty_3d", lambda: np.zeros((1, 0, 3)), False),
        ("scalar", lambda: np.float64(1.0), False), ("0d", lambda: np.array(1.0), False),
        ("ndim5", lambda: np.zeros((1, 1, 1, 1, 3)), False), ("ndim32", lambda: np.zeros((1,) * 32), False),
        ("wrong_width", lambda: np.zeros((2, 7)), False), ("wrong_last", lambda: np.zeros((1, 1, 2)), False),
        ("noncontiguous", lambda: np.zeros((1, 6))[:, ::2], True), ("readonly", readonly, True),
        ("fortran", lambda: np.asfortranarray(np.zeros((2, 3))), True), ("float16", lambda: np.zeros(3, np.float16), True),
        ("int8", lambda: np.zeros(3, np.int8), True), ("big_endian", lambda: np.zeros((1, 3), ">f8"), True),
        ("broadcast", lambda: np.broadcast_to(np.zeros(3), (2, 3)), True),
        ("uint64_max", lambda: np.array([2 ** 64 - 1, 0, 0], np.uint64), True),
        ("list", lambda: [0.0, 0.0, 0.0], True), ("tiny", lambda: np.array([1e-45, 0, 0]), True),
    ]


# Layouts of a few coefficients that are valid for betas / expression (any width up to the model's).
VALID_BETAS = ("wrong_width", "empty", "empty_cols", "empty_3d")
BAD_INTS = [("neg", -1), ("zero", 0), ("int32_max", 2 ** 31 - 1), ("int64_max", 2 ** 63 - 1), ("big", 2 ** 70),
            ("neg_big", -2 ** 70), ("float", 1.5), ("nan", float("nan")), ("str", "3"), ("none", None),
            ("np_big", np.int64(2 ** 40)), ("list", [1])]
BAD_FLOATS = [("nan", float("nan")), ("inf", float("inf")), ("neg_inf", -float("inf")), ("past_float32", 1e39),
              ("str", "1"), ("none", None), ("complex", 1j)]
BAD_STRS = [("none", None), ("int", 3), ("empty", ""), ("nul", "a\0b"), ("long", "x" * 100000), ("unicode", "ä\u202e"),
            ("bytes", b"abc"), ("list", ["a"])]
# (pybind11 takes None and numbers as bools, as Python's truth test does: not hostile.)
BAD_BOOLS = [("str", "yes"), ("array", np.array([1, 2])), ("list", [1]), ("object", object())]


def _paths(kind, ext):
    """(label, path builder of the context, names beyond the parameter) of hostile path arguments.
    kind: 'in' (an input file), 'dir' (an input folder), 'out' (an output file), 'outdir'."""
    common = [("none", lambda c: None), ("int", lambda c: 3), ("float", lambda c: 1.5), ("list", lambda c: ["a"]),
              ("nul", lambda c: "a\0b"), ("empty", lambda c: ""), ("long", lambda c: "x" * 5000 + ext)]
    if kind in ("in", "dir"):
        found = [("missing", lambda c: c.h[f"missing{ext}"]), ("fifo", lambda c: c.h[f"fifo{ext}"]),
                 ("dev_zero", lambda c: "/dev/zero"), ("link_dev_zero", lambda c: c.h[f"zero{ext}"]),
                 ("dev_null", lambda c: "/dev/null"), ("bytes_path", lambda c: os.fsencode(c.h[f"missing{ext}"]))]
        if kind == "in":
            found += [("directory", lambda c: c.h[f"dir{ext}"]), ("empty_file", lambda c: c.h[f"empty{ext}"]),
                      ("garbage", lambda c: c.h[f"garbage{ext}"]), ("deep_json", lambda c: c.h["deep.json"]),
                      ("deep_object_json", lambda c: c.h["deep_object.json"])]
            for name in sorted(os.listdir(REGRESSIONS_FLAT)) if os.path.isdir(REGRESSIONS_FLAT) else []:
                found.append((f"regression_{name}", lambda c, name=name: os.path.join(REGRESSIONS_FLAT, name)))
                found.append((f"regression_{name}_as{ext or '_noext'}",
                              lambda c, name=name: c.h[f"regression_{name}{ext}"]))
        else:
            found += [("file", lambda c: c.h[f"empty{ext}"]), ("empty_dir", lambda c: c.h["dir"])]
        return common + found
    out = [("fifo", lambda c: c.h[f"fifo_out{ext}"]),  # its own FIFO: a write that replaced it leaves the inputs' alone ("link_dev_null", lambda c: c.h["null_link"]),
           ("bytes_path", lambda c: os.fsencode(c.fresh(ext)))]
    if kind == "out":
        out += [("directory", lambda c: c.h[f"dir{ext}"]), ("under_a_file", lambda c: os.path.join(c.h["empty"], "x" + ext))]
    else:
        out += [("file", lambda c: c.h[f"empty{ext}"]), ("under_a_file", lambda c: os.path.join(c.h["empty"], "x"))]
    return common + out


# The regression files, flattened into one folder by the fixture (the worker sees the same names).
REGRESSIONS_FLAT = os.environ.get("SPA_HOSTILE_REGRESSIONS", "")


def _path_cases(target, param, kind, ext, call):
    cases = []
    for label, value in _paths(kind, ext):
        def fn(c, value=value):
            c.last_path = value(c)  # the message may name the path instead of the parameter
            return call(c, c.last_path)
        # A new output file or folder given as bytes is valid.
        ok = label == "bytes_path" and kind in ("out", "outdir")
        cases.append(Case(target, param, label + ext, fn, ok=ok))
    return cases


def _forward_kwargs():
    return ["betas", "global_orient", "body_pose", "left_hand_pose", "right_hand_pose", "transl", "expression",
            "jaw_pose", "leye_pose", "reye_pose"]


def build_cases():
    cases = []
    add = cases.append

    # --- spa (module functions) -------------------------------------------------------------
    for label, v in BAD_STRS + [("unknown", "loud")]:
        add(Case("spa.set_log_level", "level", label, lambda c, v=v: c.spa.set_log_level(v)))
    for label, v in BAD_INTS:
        ok = label in ("zero",)
        add(Case("spa.set_threads", "n", label, lambda c, v=v: c.spa.set_threads(v), ok=ok))
    add(Case("spa.get_threads", "", "extra_argument", lambda c: c.spa.get_threads(3), names=("get_threads",)))

    # load_params(path, model)
    for ext in (".pkl", ".json", ".npz"):
        cases += _path_cases("spa.load_params", "path", "in", ext, lambda c, p: c.spa.load_params(p))
    for label, v in [("int", 3), ("str", "model"), ("array", np.zeros(3))]:
        add(Case("spa.load_params", "model", label, lambda c, v=v: c.spa.load_params(c.params_file, model=v)))

    # save_params(path, params)
    for ext in (".pkl", ".json", ".npz"):
        cases += _path_cases("spa.save_params", "path", "out", ext, lambda c, p: c.spa.save_params(p, {}))
    add(Case("spa.save_params", "path", "no_extension", lambda c: c.spa.save_params(c.fresh(""), {})))
    for label, v in [("none", None), ("str", "x"), ("list", [1]), ("int_key", {1: np.zeros(3)}),
                     ("unknown_key", {"pose": np.zeros(3)}), ("array", np.zeros(3))]:
        add(Case("spa.save_params", "params", label, lambda c, v=v: c.spa.save_params(c.fresh(".pkl"), v)))
    for key in ("betas", "transl", "body_pose"):
        for label, make, ok in _bad_arrays():
            if key != "transl" and ok:
                continue
            add(Case("spa.save_params", "params", f"{key}_{label}",
                     lambda c, key=key, make=make: c.spa.save_params(c.fresh(".npz"), {key: make()}),
                     names=(key,), ok=ok or (key == "betas" and label in VALID_BETAS)))

    # evaluate(avatar, subject, split, frames, mesher, samples, iou_grid, seed, baselines)
    ev = "spa.evaluate"
    for label, v in [("none", None), ("int", 3), ("path", "avatar"), ("model", "MODEL")]:
        add(Case(ev, "avatar", label, lambda c, v=v: c.spa.evaluate(c.model if v == "MODEL" else v, c.world["subject"])))
    cases += _path_cases(ev, "subject", "dir", "", lambda c, p: c.spa.evaluate(c.avatar, p))
    for label, v in BAD_STRS + [("val", "val")]:
        add(Case(ev, "split", label, lambda c, v=v: c.spa.evaluate(c.avatar, c.world["subject"], split=v)))
    for label, v in BAD_STRS[:2] + [("letters", "a:b"), ("huge", "0:99999999999999999999999"), ("three", "0:1:2"),
                                    ("nul", "0\0:1")]:
        add(Case(ev, "frames", label, lambda c, v=v: c.spa.evaluate(c.avatar, c.world["subject"], frames=v)))
    for label, v in BAD_STRS + [("unknown", "poisson")]:
        add(Case(ev, "mesher", label, lambda c, v=v: c.spa.evaluate(c.avatar, c.world["subject"], mesher=v)))
    for param in ("samples", "iou_grid", "seed"):
        for label, v in BAD_INTS:
            if param == "seed" and label in ("zero", "int32_max", "int64_max", "np_big"):
                continue  # valid seeds: nothing hostile about them
            add(Case(ev, param, label,
                     lambda c, v=v, param=param: c.spa.evaluate(c.avatar, c.world["subject"], frames="5:1", **{param: v})))
    for label, v in BAD_BOOLS:
        add(Case(ev, "baselines", label, lambda c, v=v: c.spa.evaluate(c.avatar, c.world["subject"], baselines=v)))

    # render(mesh, width, height, color, yaw, pitch, fov, supersample, background)
    r = "spa.render"
    for label, make, ok in _bad_arrays():
        add(Case(r, "mesh", f"points_{label}", lambda c, make=make: c.spa.render(make(), width=16, height=16), ok=ok))
    for label, m in _bad_meshes():
        add(Case(r, "mesh", label, lambda c, m=m: c.spa.render(m(c), width=16, height=16), ok=label.startswith("ok")))
    for param in ("width", "height", "supersample"):
        for label, v in BAD_INTS:
            add(Case(r, param, label, lambda c, v=v, param=param: c.spa.render(c.points, **{param: v})))
    for label, v in BAD_STRS + [("unknown", "plaid")]:
        add(Case(r, "color", label, lambda c, v=v: c.spa.render(c.points, width=16, height=16, color=v)))
    for param in ("yaw", "pitch", "fov"):
        for label, v in BAD_FLOATS + ([("negative", -1.0), ("180", 180.0)] if param == "fov" else []):
            add(Case(r, param, label, lambda c, v=v, param=param: c.spa.render(c.points, width=16, height=16, **{param: v})))
    for label, v in [("none", None), ("short", [1, 2]), ("long", [1, 2, 3, 4]), ("neg", [-1, 0, 0]), ("big", [256, 0, 0]),
                     ("huge", [2 ** 70, 0, 0]), ("str", "abc"), ("floats", [0.5, 0, 0]), ("nan", [float("nan"), 0, 0])]:
        add(Case(r, "background", label, lambda c, v=v: c.spa.render(c.points, width=16, height=16, background=v)))

    # train(model, subject, out, preset, config, progress, seed, resume, stop_after)
    t = "spa.train"

    def train(c, **kw):
        args = dict(model=c.model, subject=c.world["subject"], out=c.fresh(""), preset="tiny", config=c.train_config,
                    stop_after=0)
        args.update(kw)
        return c.spa.train(args.pop("model"), args.pop("subject"), args.pop("out"), **args)

    cases += _path_cases(t, "model", "in", ".npz", lambda c, p: train(c, model=p))
    cases += _path_cases(t, "subject", "dir", "", lambda c, p: train(c, subject=p))
    cases += _path_cases(t, "out", "outdir", "", lambda c, p: train(c, out=p))
    for label, v in BAD_STRS + [("unknown", "huge")]:
        add(Case(t, "preset", label, lambda c, v=v: train(c, preset=v), ok=label in ("none", "empty")))  # the default
    cases += [cs for cs in _path_cases(t, "config", "in", ".json", lambda c, p: train(c, config=p))
              if not cs.id.split(":")[-1].startswith("none")]
    for label, v in [("unknown_key", {"not_a_key": 1}), ("negative_steps", {"stage0_steps": -1}),
                     ("huge_steps", {"stage0_steps": 10 ** 30}), ("str_steps", {"stage0_steps": "x"}),
                     ("nan_value", {"stage0_steps": float("nan")}), ("inf_value", {"lr": float("inf")}),
                     ("object", {"stage0_steps": object()}), ("int_key", {1: 2}), ("list", [1, 2]),
                     ("nested", {"stage0_steps": {"a": [1]}}), ("none_value", {"stage0_steps": None})]:
        add(Case(t, "config", label, lambda c, v=v: train(c, config=v)))
    for label, v in [("int", 3), ("str", "f")]:
        add(Case(t, "progress", label, lambda c, v=v: train(c, progress=v)))

    def raising(info):
        raise ValueError("the callback's own error")
    add(Case(t, "progress", "raises", lambda c: train(c, progress=raising, stop_after=None,
                                                      config=dict(c.train_config, stage0_steps=2)),
             any_message=True, timeout=60))
    for label, v in BAD_INTS:
        if label in ("zero", "int32_max", "int64_max", "none", "np_big"):
            continue  # valid seeds
        add(Case(t, "seed", label, lambda c, v=v: train(c, seed=v)))
    for label, v in BAD_BOOLS:
        add(Case(t, "resume", label, lambda c, v=v: train(c, resume=v)))
    add(Case(t, "resume", "checkpoint_fifo", lambda c: train(c, out=c.h["out_fifo_checkpoint"], resume=True),
             names=("checkpoint",)))
    for label, v in BAD_INTS:
        if label in ("zero", "none", "int32_max", "int64_max", "np_big"):
            continue  # valid: stop after that many steps
        add(Case(t, "stop_after", label, lambda c, v=v: train(c, stop_after=v)))
    for label, v in BAD_BOOLS:
        add(Case(t, "force", label, lambda c, v=v: train(c, force=v)))

    # --- spa.io -----------------------------------------------------------------------------
    for fn, ext in (("read_npz", ".npz"), ("read_pickle", ".pkl"), ("read_ply", ".ply")):
        cases += _path_cases(f"spa.io.{fn}", "path", "in", ext, lambda c, p, fn=fn: getattr(c.spa.io, fn)(p))
    cases += _path_cases("spa.io.write_npz", "path", "out", ".npz", lambda c, p: c.spa.io.write_npz(p, {"a": np.zeros(3)}))
    for label, v in [("none", None), ("list", [1]), ("object_array", {"a": np.array([object()])}),
                     ("str_array", {"a": np.array(["x"])}), ("datetime", {"a": np.array(["2020"], "datetime64[Y]")}),
                     ("structured", {"a": np.zeros(2, [("x", "f4")])}), ("ragged", {"a": [[1], [1, 2]]}),
                     ("raising", {"a": _bad_arrays()[6][1]()}), ("empty_name", {"": np.zeros(2)}),
                     ("slash_name", {"../../x": np.zeros(2)}), ("nul_name", {"a\0b": np.zeros(2)}),
                     ("int_name", {3: np.zeros(2)}), ("ndim32", {"a": np.zeros((1,) * 32)})]:
        add(Case("spa.io.write_npz", "arrays", label, lambda c, v=v: c.spa.io.write_npz(c.fresh(".npz"), v),
                 ok=label in ("int_name", "ndim32")))  # numpy's own limit is 32 dimensions
    for label, v in [("noncontiguous", {"a": np.zeros((4, 6))[::2, ::3]}), ("readonly", {"a": _readonly(np.ones(3))}),
                     ("empty", {"a": np.zeros((0, 3))}), ("nan", {"a": np.array([np.nan])})]:
        add(Case("spa.io.write_npz", "arrays", label, lambda c, v=v: c.check_npz_roundtrip(v), ok=True))
    for label, v in BAD_BOOLS:
        add(Case("spa.io.write_npz", "compress", label, lambda c, v=v: c.spa.io.write_npz(c.fresh(".npz"), {}, compress=v)))
    cases += _path_cases("spa.io.write_ply", "path", "out", ".ply", lambda c, p: c.spa.io.write_ply(p, c.points))
    for label, make, ok in _bad_arrays():
        add(Case("spa.io.write_ply", "mesh", f"points_{label}", lambda c, make=make: c.spa.io.write_ply(c.fresh(".ply"), make()),
                 ok=ok or label == "empty_rows"))
    for label, m in _bad_meshes():
        add(Case("spa.io.write_ply", "mesh", label, lambda c, m=m: c.spa.io.write_ply(c.fresh(".ply"), m(c)),
                 ok=label.startswith("ok")))
    for label, v in BAD_BOOLS:
        add(Case("spa.io.write_ply", "binary", label, lambda c, v=v: c.spa.io.write_ply(c.fresh(".ply"), c.points, binary=v)))

    # --- spa.BodyModel ----------------------------------------------------------------------
    bm = "spa.BodyModel.__init__"
    cases += _path_cases(bm, "model_path", "in", ".npz", lambda c, p: c.spa.BodyModel(p, use_pca=False))
    for label, key in [("folder_fifo", "model_dir_fifo"), ("folder_dev_zero", "model_dir_zero"),
                       ("folder_directory", "model_dir_dir"), ("folder_empty", "dir")]:
        add(Case(bm, "model_path", label, lambda c, key=key: c.spa.BodyModel(c.h[key], use_pca=False)))
    for param in ("num_betas", "num_expression_coeffs", "num_pca_comps", "batch_size"):
        for label, v in BAD_INTS:
            ok = label in ("zero", "int32_max", "int64_max", "np_big") and param in ("num_betas", "num_expression_coeffs")
            add(Case(bm, param, label, lambda c, v=v, param=param: c.spa.BodyModel(c.world["model"], **{param: v}), ok=ok))
    for param in ("use_pca", "flat_hand_mean"):
        for label, v in BAD_BOOLS:
            add(Case(bm, param, label, lambda c, v=v, param=param: c.spa.BodyModel(c.world["model"], **{param: v})))
    for param in ("gender", "ext"):
        for label, v in BAD_STRS + [("traversal", "../../../../../../etc/passwd")]:
            add(Case(bm, param, label, lambda c, v=v, param=param: c.spa.BodyModel(c.h["dir"], **{param: v}),
                     names=(param, "model_path")))
    for method in ("forward", "__call__"):
        target = f"spa.BodyModel.{method}"
        for key in _forward_kwargs():
            three = key in ("transl", "global_orient", "jaw_pose", "leye_pose", "reye_pose")
            for label, make, ok in _bad_arrays():
                if ok and not three:
                    continue  # the valid layouts are those of the 3-wide keys
                def fn(c, key=key, make=make, method=method, ok=ok):
                    out = getattr(c.model, method)(**{key: make()})
                    if ok:  # the same pose as the plain float64 array gives
                        plain = np.array(make(), dtype=np.float64).reshape(getattr(out, key).shape)
                        np.testing.assert_array_equal(out.vertices, c.model.forward(**{key: plain}).vertices)
                    return out
                add(Case(target, key, label, fn, ok=ok or (key in ("betas", "expression") and label in VALID_BETAS)))
        for param in ("return_verts", "return_full_pose", "pose2rot", "return_shaped", "pose_correctives"):
            for label, v in BAD_BOOLS:
                add(Case(target, param, label, lambda c, v=v, param=param, method=method: getattr(c.model, method)(**{param: v})))
        add(Case(target, "", "unknown_keyword", lambda c, method=method: getattr(c.model, method)(bodypose=np.zeros(63)),
                 names=("bodypose",)))
        add(Case(target, "", "positional_junk", lambda c, method=method: getattr(c.model, method)(*([None] * 16)),
                 names=("forward", "__call__")))
    add(Case("spa.BodyModel.__repr__", "", "extra_argument", lambda c: c.model.__repr__(3), names=("__repr__",)))

    # --- spa.Avatar -------------------------------------------------------------------------
    al = "spa.Avatar.load"
    cases += _path_cases(al, "dir", "dir", "", lambda c, p: c.spa.Avatar.load(p, model=c.model))
    for label, key in [("member_fifo", "avatar_fifo_json"), ("member_dev_zero", "avatar_zero_npz"),
                       ("member_directory", "avatar_dir_npz"), ("member_garbage", "avatar_garbage_npz")]:
        add(Case(al, "dir", label, lambda c, key=key: c.spa.Avatar.load(c.h[key], model=c.model), names=("dir", "avatar")))
    cases += [cs for cs in _path_cases(al, "model", "in", ".npz", lambda c, p: c.spa.Avatar.load(c.world["avatar"], model=p))
              if not cs.id.split(":")[-1].startswith("none")]
    add(Case(al, "model", "array", lambda c: c.spa.Avatar.load(c.world["avatar"], model=np.zeros(3))))

    ap = "spa.Avatar.pose"
    cases += [cs for cs in _path_cases(ap, "params", "in", ".pkl", lambda c, p: c.avatar.pose(p)) if not cs.id.split(":")[-1].startswith("none")]
    for key in ("transl", "body_pose", "left_hand_pose"):
        for label, make, ok in _bad_arrays():
            if ok and key != "transl":
                continue
            add(Case(ap, "params", f"{key}_{label}", lambda c, key=key, make=make: c.avatar.pose({key: make()}),
                     names=(key,), ok=ok))
    for label, v in [("list", [1]), ("unknown_key", {"pose": np.zeros(3)}), ("int_key", {1: 2})]:
        add(Case(ap, "params", label, lambda c, v=v: c.avatar.pose(v)))

    am = "spa.Avatar.mesh"
    for label, v in [("two_rows", {"transl": np.zeros((2, 3))}), ("nan", {"transl": [0, np.nan, 0]}), ("list", [1]),
                     ("fifo", "FIFO"), ("dev_zero", "/dev/zero")]:
        add(Case(am, "params", label, lambda c, v=v: c.avatar.mesh(c.h["fifo.pkl"] if v == "FIFO" else v)))
    for label, v in BAD_STRS + [("unknown", "poisson")]:
        add(Case(am, "mesher", label, lambda c, v=v: c.avatar.mesh(mesher=v)))
    for param in ("resolution", "depth", "color_neighbours"):
        for label, v in BAD_INTS:
            if label == "zero" and param == "resolution":
                continue  # 0 = auto
            add(Case(am, param, label, lambda c, v=v, param=param: c.avatar.mesh(**{param: v}), timeout=60))

    ac = "spa.Avatar.compose"
    cases += _path_cases(ac, "donor", "dir", "", lambda c, p: c.avatar.compose(p, "head"))
    add(Case(ac, "donor", "model", lambda c: c.avatar.compose(c.model, "head")))
    for label, v in [("none", None), ("int", 3), ("empty", ""), ("commas", ",,,"), ("unknown", "tail"), ("nul", "head\0"),
                     ("list_none", [None]), ("list_big", [2 ** 70]), ("list_neg", [-1]), ("list_99", [99]),
                     ("list_float", [1.5]), ("long", "x" * 100000), ("dict", {"head": 1}),
                     ("nested", [["head"]]), ("array", np.array([1.5])), ("set", {"head"})]:
        add(Case(ac, "parts", label, lambda c, v=v: c.avatar.compose(c.world["donor"], v), ok=label == "set"))
    for label, v in BAD_STRS + [("unknown", "blend")]:
        add(Case(ac, "mode", label, lambda c, v=v: c.avatar.compose(c.world["donor"], "head", mode=v)))
    cases += [cs for cs in _path_cases(ac, "out", "outdir", "", lambda c, p: c.avatar.compose(c.world["donor"], "head", out=p))
              if not cs.id.split(":")[-1].startswith("none")]
    for label, v in BAD_BOOLS:
        add(Case(ac, "force", label, lambda c, v=v: c.avatar.compose(c.world["donor"], "head", out=c.fresh(""), force=v)))
    add(Case("spa.Avatar.template_params", "", "extra_argument", lambda c: c.avatar.template_params(3),
             names=("template_params",)))
    add(Case("spa.Avatar.__repr__", "", "extra_argument", lambda c: c.avatar.__repr__(3), names=("__repr__",)))
    for cls in ("Avatar", "BodyModelOutput"):
        add(Case(f"spa.{cls}.__init__", "", "construct", lambda c, cls=cls: getattr(c.spa, cls)(), names=(cls,)))

    # --- valid but huge -----------------------------------------------------------------------
    big3 = lambda: np.broadcast_to(np.zeros(3, np.float32), (HUGE, 3))  # noqa: E731 (10^7 rows, 12 bytes of memory)
    add(Case("spa.BodyModel.forward", "transl", "huge_batch", lambda c: c.model.forward(transl=big3()), memory=True,
             timeout=60))
    add(Case("spa.BodyModel.__call__", "betas", "huge_batch", lambda c: c.model(betas=np.broadcast_to(np.zeros(10), (HUGE, 10))),
             memory=True, timeout=60))
    add(Case("spa.BodyModel.forward", "batch_size", "huge_batch",
             lambda c: c.spa.BodyModel(c.world["model"], use_pca=False, batch_size=HUGE).forward(), memory=True,
             names=("batch_size",), timeout=60))
    add(Case("spa.BodyModel.forward", "batch_size", "int64_max_batch",
             lambda c: c.spa.BodyModel(c.world["model"], use_pca=False, batch_size=2 ** 63 - 1).forward(), memory=True,
             names=("batch_size",), timeout=60))
    add(Case("spa.Avatar.pose", "params", "huge_batch", lambda c: c.avatar.pose({"transl": big3()}), memory=True,
             names=("transl", "params"), timeout=60))
    add(Case("spa.render", "mesh", "huge_points", lambda c: c.spa.render(c.random_points(HUGE), width=32, height=32,
                                                                          supersample=1), memory=True, timeout=120))
    add(Case("spa.io.write_ply", "mesh", "huge_points", lambda c: c.spa.io.write_ply(c.fresh(".ply"), c.random_points(HUGE)),
             memory=True, timeout=120))
    # 16384^2 pixels x 64 rays: hours of work, refused up front.
    add(Case("spa.render", "width", "largest_image", lambda c: c.spa.render(c.points, width=16384, height=16384, supersample=8),
             names=("width", "height", "supersample"), timeout=60))
    return cases


def _readonly(a):
    a.setflags(write=False)
    return a


def _bad_meshes():
    """(label, builder of the context) of hostile mesh arguments; labels starting with 'ok' are valid."""
    tri = lambda: np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)  # noqa: E731
    return [
        ("dict_no_vertices", lambda c: {"faces": np.zeros((1, 3), int)}),
        ("dict_unknown_key", lambda c: {"vertices": tri(), "uvs": 1}),
        ("dict_int_key", lambda c: {1: tri()}),
        ("faces_float", lambda c: (tri(), np.array([[0, 1, 2.5]]))),
        ("faces_negative", lambda c: (tri(), np.array([[0, 1, -1]]))),
        ("faces_out_of_range", lambda c: (tri(), np.array([[0, 1, 3]]))),
        ("faces_int64_max", lambda c: (tri(), np.array([[0, 1, 2 ** 63 - 1]]))),
        ("faces_uint64_max", lambda c: (tri(), np.array([[0, 1, 2 ** 64 - 1]], np.uint64))),
        ("faces_wide", lambda c: (tri(), np.zeros((1, 4), int))),
        ("faces_str", lambda c: (tri(), "faces")),
        ("faces_nan", lambda c: (tri(), np.array([[0, 1, np.nan]]))),
        ("colors_shape", lambda c: (tri(), np.array([[0, 1, 2]]), np.zeros((2, 3)))),
        ("colors_nan", lambda c: (tri(), np.array([[0, 1, 2]]), np.full((3, 3), np.nan))),
        ("colors_str", lambda c: (tri(), np.array([[0, 1, 2]]), "red")),
        ("normals_nan", lambda c: {"vertices": tri(), "normals": np.full((3, 3), np.nan)}),
        ("normals_shape", lambda c: {"vertices": tri(), "normals": np.zeros((2, 3))}),
        ("labels_shape", lambda c: {"vertices": tri(), "labels": np.zeros((2, 2), int)}),
        ("labels_float", lambda c: {"vertices": tri(), "labels": np.zeros(3)}),
        ("labels_past_int32", lambda c: {"vertices": tri(), "labels": np.array([0, 1, 2 ** 40])}),
        ("tuple_empty", lambda c: ()),
        ("tuple_four", lambda c: (tri(), None, None, None)),
        ("vertices_past_float32", lambda c: (tri() * np.float64(1e39), np.array([[0, 1, 2]]))),
        ("ok_vertices_near_float_max", lambda c: (tri() * np.float32(3e38), np.array([[0, 1, 2]]))),
        ("ok_vertices_tiny", lambda c: (tri() * np.float32(1e-38), np.array([[0, 1, 2]]))),
        ("ok_one_point", lambda c: np.zeros((1, 3))),
        ("ok_same_points", lambda c: np.zeros((100, 3))),
        ("ok_points_near_float_max", lambda c: np.array([[-3e38, -3e38, -3e38], [3e38, 3e38, 3e38]], np.float32)),
        ("ok_degenerate_faces", lambda c: (np.zeros((3, 3)), np.array([[0, 1, 2], [0, 0, 0]]))),
        ("ok_no_faces", lambda c: (tri(), np.zeros((0, 3), int))),
        ("ok_no_points", lambda c: np.zeros((0, 3))),  # an empty cloud: a valid PLY, nothing to render
        ("ok_labels_negative", lambda c: {"vertices": tri(), "labels": np.array([-5, -2 ** 31, 7])}),
        ("ok_colors_out_of_range", lambda c: (tri(), np.array([[0, 1, 2]]), np.full((3, 3), 1e6))),
    ]


# ---------------------------------------------------------------------------------------------
# The worker: runs the cases named on stdin, one line per case (START, then a RESULT).

class Context:
    def __init__(self, setup):
        import spa
        spa.set_log_level("quiet")
        self.spa, self.world, self.h = spa, setup["world"], setup["hostile"]
        self.model = spa.BodyModel(self.world["model"], use_pca=False)
        self.avatar = spa.Avatar.load(self.world["avatar"], model=self.model)
        self.params_file = setup["params_file"]
        self.train_config = setup["train_config"]
        self.points = np.random.default_rng(0).normal(size=(50, 3)).astype(np.float32)
        self._scratch, self._n = setup["scratch"], 0

    def fresh(self, ext):
        """A path that does not exist yet, in a folder that does."""
        self._n += 1
        return os.path.join(self._scratch, f"{os.getpid()}_{self._n}{ext}")

    def random_points(self, n):
        return np.random.default_rng(1).random((n, 3), dtype=np.float32)

    def check_npz_roundtrip(self, arrays):
        path = self.fresh(".npz")
        self.spa.io.write_npz(path, arrays)
        back = self.spa.io.read_npz(path)
        for k, v in arrays.items():
            np.testing.assert_array_equal(back[k], np.asarray(v))


def _message(e):
    text = str(e)
    if isinstance(e, OSError) and e.filename is not None and str(e.filename) not in text:
        text += f" [{e.filename}]"
    return text


def worker(job):
    with open(job) as f:
        setup = json.load(f)
    by_id = {c.id: c for c in build_cases()}
    ctx = Context(setup)
    import spa
    accepted = ACCEPTED + (spa.Error,)
    for cid in setup["ids"]:
        case = by_id[cid]
        print("START " + case.id, flush=True)
        started = time.monotonic()
        res = {"id": case.id}
        ctx.last_path = None
        try:
            case.fn(ctx)
            res["outcome"] = "returned"
        except accepted as e:
            res.update(outcome="raised", type=type(e).__name__, message=_message(e)[:2000])
        except BaseException as e:  # noqa: B902 (AssertionError, KeyboardInterrupt, SystemExit...: all wrong)
            res.update(outcome="wrong_exception", type=type(e).__name__, message=_message(e)[:2000])
        res["seconds"] = round(time.monotonic() - started, 3)
        if ctx.last_path is not None and isinstance(ctx.last_path, (str, bytes)):
            res["path"] = os.fsdecode(ctx.last_path)
        print("RESULT " + json.dumps(res), flush=True)


# ---------------------------------------------------------------------------------------------
# The parent: the hostile files, the worker runs, the verdicts.

@pytest.fixture(scope="module")
def hostile(tmp_path_factory, world):
    root = tmp_path_factory.mktemp("hostile")
    h = {}
    exts = [".npz", ".pkl", ".ply", ".json", ""]
    for ext in exts:
        os.mkdir(root / f"dir{ext}")
        os.mkfifo(root / f"fifo{ext}")
        os.mkfifo(root / f"fifo_out{ext}")
        os.symlink("/dev/zero", root / f"zero{ext}")
        (root / f"empty{ext}").write_bytes(b"")
        (root / f"garbage{ext}").write_bytes(b"\x93NUMPY\xff\xff" + os.urandom(64))
        for name, key in (("dir", "dir"), ("fifo", "fifo"), ("fifo_out", "fifo_out"), ("zero", "zero"), ("empty", "empty"),
                          ("missing", "missing"), ("garbage", "garbage")):
            h[f"{key}{ext}"] = str(root / f"{name}{ext}")
    os.symlink("/dev/null", root / "null_link")
    h["null_link"] = str(root / "null_link")
    (root / "deep.json").write_text("[" * 200000 + "]" * 200000)
    (root / "deep_object.json").write_text('{"a":' * 100000 + "1" + "}" * 100000)
    h["deep.json"], h["deep_object.json"] = str(root / "deep.json"), str(root / "deep_object.json")
    flat = root / "regressions"
    flat.mkdir()
    for sub in sorted(os.listdir(REGRESSIONS)):
        if os.path.isdir(os.path.join(REGRESSIONS, sub)):
            for name in sorted(os.listdir(os.path.join(REGRESSIONS, sub))):
                shutil.copy(os.path.join(REGRESSIONS, sub, name), flat / name)
    for name in sorted(os.listdir(flat)):
        for ext in exts:
            shutil.copy(flat / name, root / f"regression_{name}{ext}")
            h[f"regression_{name}{ext}"] = str(root / f"regression_{name}{ext}")
    # A model folder whose SMPLX_NEUTRAL.npz is a FIFO, /dev/zero, a folder.
    for key, make in (("model_dir_fifo", os.mkfifo), ("model_dir_zero", lambda p: os.symlink("/dev/zero", p)),
                      ("model_dir_dir", os.mkdir)):
        (root / key).mkdir()
        make(root / key / "SMPLX_NEUTRAL.npz")
        h[key] = str(root / key)
    # Avatar folders with one member replaced.
    for key, member, make in (("avatar_fifo_json", "avatar.json", os.mkfifo),
                              ("avatar_zero_npz", "avatar.npz", lambda p: os.symlink("/dev/zero", p)),
                              ("avatar_dir_npz", "avatar.npz", os.mkdir),
                              ("avatar_garbage_npz", "avatar.npz", lambda p: open(p, "wb").write(b"PK\x03\x04" * 100))):
        shutil.copytree(world["avatar"], root / key)
        os.remove(root / key / member)
        make(root / key / member)
        h[key] = str(root / key)
    # A training output whose checkpoint.pt is a FIFO (what resume=True reads).
    (root / "out_fifo_checkpoint").mkdir()
    os.mkfifo(root / "out_fifo_checkpoint" / "checkpoint.pt")
    h["out_fifo_checkpoint"] = str(root / "out_fifo_checkpoint")
    (root / "scratch").mkdir()
    return {"root": str(root), "hostile": h, "regressions": str(flat), "scratch": str(root / "scratch")}


def _run_worker(setup, ids, env):
    """Runs `ids` in one worker; returns ({id: result}, the id that killed or stalled it or None, why)."""
    job = os.path.join(setup["scratch"], f"job_{len(ids)}_{time.monotonic_ns()}.json")
    with open(job, "w") as f:
        json.dump(dict(setup, ids=ids), f)
    proc = subprocess.Popen([sys.executable, os.path.abspath(__file__), job], stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=setup["scratch"],
                            start_new_session=True)
    by_id = {c.id: c for c in build_cases()}
    results, current, buf, err = {}, None, b"", b""
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    sel.register(proc.stderr, selectors.EVENT_READ)
    deadline = time.monotonic() + 120  # the worker's start: import spa, load the model and the avatar
    why = None
    open_streams = 2
    while open_streams:
        left = deadline - time.monotonic()
        if left <= 0:
            why = f"stalled for more than {by_id[current].timeout if current else 120} s"
            os.killpg(proc.pid, signal.SIGKILL)
            break
        for key, _ in sel.select(timeout=left):
            chunk = os.read(key.fileobj.fileno(), 1 << 16)
            if not chunk:
                sel.unregister(key.fileobj)
                open_streams -= 1
                continue
            if key.fileobj is proc.stderr:
                err = (err + chunk)[-20000:]
                continue
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                text = line.decode(errors="replace")
                if text.startswith("START "):
                    current = text[6:]
                    deadline = time.monotonic() + by_id[current].timeout
                elif text.startswith("RESULT "):
                    r = json.loads(text[7:])
                    results[r["id"]] = r
                    current = None
                    deadline = time.monotonic() + 30
    rc = proc.wait()
    if why is None and rc != 0:
        why = f"killed by signal {signal.Signals(-rc).name}" if rc < 0 else f"exited with status {rc}"
    if why and current is None:
        pytest.fail(f"the worker died outside a case ({why}):\n{err.decode(errors='replace')[-4000:]}")
    return results, (current if why else None), why, err.decode(errors="replace")


@pytest.fixture(scope="module")
def results(hostile, world):
    import glob
    from conftest import TRAIN_CONFIG
    params = sorted(glob.glob(os.path.join(world["subject"], "test", "*", "SMPLX", "*.pkl")))
    # Absolute paths: the worker runs in the scratch folder.
    setup = {"world": {k: os.path.abspath(v) for k, v in world.items()}, "hostile": hostile["hostile"],
             "scratch": hostile["scratch"], "params_file": os.path.abspath(params[0]), "train_config": TRAIN_CONFIG}
    env = dict(os.environ, SPA_HOSTILE_REGRESSIONS=hostile["regressions"], OMP_WAIT_POLICY="passive")
    env["PYTHONPATH"] = os.pathsep.join([HERE] + [os.path.abspath(p) for p in env.get("PYTHONPATH", "").split(os.pathsep)
                                                  if p])
    global REGRESSIONS_FLAT
    REGRESSIONS_FLAT = hostile["regressions"]  # the parent lists the same cases as the worker
    todo = [c.id for c in build_cases()]
    assert len(todo) == len(set(todo)), "duplicate case ids"
    out, started = {}, time.monotonic()
    while todo:
        got, culprit, why, err = _run_worker(setup, todo, env)
        out.update(got)
        if culprit:
            out[culprit] = {"id": culprit, "outcome": "crashed", "message": f"{why}; stderr: {err[-1500:]}"}
        todo = [i for i in todo if i not in out]
    print(f"\n{len(out)} hostile calls in {time.monotonic() - started:.1f} s")
    return out


def _verdict(case, r):
    """None when the result is right, else what is wrong."""
    if r["outcome"] == "crashed":
        return f"crashed or hung: {r['message']}"
    if r["outcome"] == "wrong_exception":
        return f"raised {r['type']} (not one of ValueError, TypeError, OSError, RuntimeError, MemoryError): {r['message']}"
    if r["outcome"] == "returned":
        return None if case.ok or case.memory else "returned normally (a hostile argument was accepted)"
    msg = r["message"]
    path = r.get("path")
    if case.memory:
        if r["type"] != "MemoryError":
            return f"raised {r['type']} for a valid but huge input (expected MemoryError): {msg}"
        if not re.search(r"\d+(\.\d+)? ?(bytes|[KMGTPE]i?B)", msg):
            return f"MemoryError without the size it needed: {msg}"
    if case.any_message:
        return None
    if not case.names:
        return None
    if any(n in msg for n in case.names) or (path and len(path) > 1 and "\0" not in path and path in msg):
        return None
    return f"the message does not name the argument ({' or '.join(case.names)}): {r['type']}: {msg}"


def _targets():
    return sorted({c.target for c in build_cases()})


def test_every_public_function_is_covered():
    import spa
    api = public_api(spa)
    cases = build_cases()
    covered = {(c.target, c.param) for c in cases}
    targets = {c.target for c in cases}
    missing = [f"{t}({p})" if p else t for t, ps in sorted(api.items()) for p in (ps or [""])
               if (t, p) not in covered and not (p == "" and t in targets)]
    assert not missing, f"public functions / parameters without hostile cases: {missing}"
    stale = sorted(targets - set(api))
    assert not stale, f"cases for functions that are gone: {stale}"


@pytest.mark.parametrize("target", _targets())
def test_hostile_arguments(results, target):
    by_id = {c.id: c for c in build_cases()}
    bad = []
    for cid, case in by_id.items():
        if case.target != target or case.memory:
            continue
        v = _verdict(case, results[cid])
        if v:
            bad.append(f"{cid}: {v}")
    assert not bad, f"{len(bad)} bad outcomes:\n" + "\n".join(bad)


def test_huge_inputs_run_or_raise_memory_error_with_the_size(results):
    bad = []
    for case in build_cases():
        if case.memory:
            v = _verdict(case, results[case.id])
            if v:
                bad.append(f"{case.id}: {v}")
    assert not bad, "\n".join(bad)


# ---------------------------------------------------------------------------------------------
# Introspection of the public API: {qualified name: [parameter names]}.

def _signature_params(fn):
    doc = (getattr(fn, "__doc__", None) or "").strip()
    first = doc.split("\n", 1)[0]
    if "(" not in first or "Initialize self" in first:
        return []
    start, depth, end = first.index("("), 0, None
    for i in range(start, len(first)):
        depth += first[i] in "([{"
        depth -= first[i] in ")]}"
        if depth == 0:
            end = i
            break
    inner, parts, depth, cur = first[start + 1:end], [], 0, ""
    for ch in inner:
        depth += ch in "([{"
        depth -= ch in ")]}"
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    names = [p.split(":")[0].split("=")[0].strip() for p in parts if p.strip()]
    return [n for n in names if n and n not in ("self", "/", "*", "*args", "**kwargs")]


def public_api(spa):
    api = {}
    for modname, mod in (("spa", spa), ("spa.io", spa.io)):
        for name in sorted(vars(mod)):
            obj = getattr(mod, name)
            if name.startswith("_") or inspect.ismodule(obj):
                continue
            if isinstance(obj, type):
                if issubclass(obj, BaseException):
                    continue
                api[f"{modname}.{name}.__init__"] = _signature_params(obj.__init__)
                for attr, raw in vars(obj).items():
                    if isinstance(raw, property) or not callable(getattr(obj, attr)):
                        continue
                    if attr.startswith("_") and not (attr.startswith("__") and attr.endswith("__")):
                        continue
                    if attr in ("__init__", "__new__", "__doc__", "__module__", "__dict__", "__weakref__"):
                        continue
                    api[f"{modname}.{name}.{attr}"] = _signature_params(getattr(obj, attr))
            elif callable(obj):
                api[f"{modname}.{name}"] = _signature_params(obj)
    return api


if __name__ == "__main__":
    worker(sys.argv[1])

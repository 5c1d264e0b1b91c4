"""spa.train: the same avatar as `spa train` with the same seed and config, also when stopped by
progress returning False and by Ctrl-C (SIGINT) and resumed; progress reports every step."""
import os
import signal

import numpy as np
import pytest

import spa
from conftest import TRAIN_CONFIG


def test_train_stopped_interrupted_resumed_equals_spa_train(world, model, tmp_path):
    out = tmp_path / "avatar"
    seen = []

    def stop_at_15(info):
        seen.append(info)
        return info["done"] < 15  # False stops

    r = spa.train(model, world["subject"], out, preset="tiny", config=TRAIN_CONFIG, progress=stop_at_15, seed=3)
    assert not r["completed"] and r["steps_done"] == 15 and os.path.exists(out / "checkpoint.pt")
    assert [i["done"] for i in seen] == list(range(1, 16))
    assert seen[0]["stage"] == "stage0" and seen[0]["stage_steps"] == TRAIN_CONFIG["stage0_steps"]
    assert seen[0]["total"] == r["steps_total"] and "total" in seen[0]["loss"]
    # A checkpoint is not overwritten without resume (spa.Error, the run's own message).
    with pytest.raises(spa.Error, match="resume"):
        spa.train(model, world["subject"], out, preset="tiny", config=TRAIN_CONFIG, seed=3)

    def ctrl_c_at_35(info):
        seen.append(info)
        if info["done"] == 35:
            os.kill(os.getpid(), signal.SIGINT)  # as Ctrl-C: Python raises KeyboardInterrupt in the main thread

    with pytest.raises(KeyboardInterrupt):
        spa.train(model, world["subject"], out, preset="tiny", config=TRAIN_CONFIG, progress=ctrl_c_at_35, seed=3,
                  resume=True)
    assert os.path.exists(out / "checkpoint.pt")
    assert seen[15]["done"] == 16 and seen[-1]["done"] in (35, 36)  # stopped right after the signal
    stopped_at = seen[-1]["done"]
    done = spa.train(world["model"], world["subject"], out, preset="tiny", config=TRAIN_CONFIG, seed=3, resume=True)
    assert done["completed"] and done["steps_done"] == done["steps_total"] > stopped_at
    assert not os.path.exists(out / "checkpoint.pt")

    ours, cli = spa.io.read_npz(out / "avatar.npz"), spa.io.read_npz(os.path.join(world["avatar"], "avatar.npz"))
    assert sorted(ours) == sorted(cli)
    np.testing.assert_array_equal(ours["labels"], cli["labels"])
    for key in ("points", "normals", "features"):
        np.testing.assert_allclose(ours[key], cli[key], atol=1e-4, err_msg=key)
    a, b = spa.Avatar.load(out), spa.Avatar.load(world["avatar"])
    np.testing.assert_allclose(a.pose()[0], b.pose()[0], atol=1e-4)
    np.testing.assert_allclose(a.pose()[3], b.pose()[3], atol=1e-4)

"""Checkpoint/resume: a run killed with SIGKILL after iteration k resumes to the same result."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from synergrid.tuning import TuningError, pso, resume
from synergrid.tuning.checkpoint import read_state, state_path, write_state

BOUNDS = [[-2.0, 2.0], [-1.0, 3.0], [0.0, 5.0]]
SETTINGS = dict(particles=8, tmax=60, stall=100, seed=5)


def cost(X):
    return 100.0 * (X[:, 1] - X[:, 0] ** 2) ** 2 + (1.0 - X[:, 0]) ** 2 + (X[:, 2] - 2.0) ** 2


RUNNER = textwrap.dedent("""
    import sys, time
    import numpy as np
    from synergrid.tuning import pso

    def slow(X):
        time.sleep(0.05)
        return (100.0 * (X[:, 1] - X[:, 0] ** 2) ** 2 + (1.0 - X[:, 0]) ** 2
                + (X[:, 2] - 2.0) ** 2)

    pso(slow, {bounds!r}, checkpoint=sys.argv[1], progress=False, **{settings!r})
    """)


def test_killed_run_resumes_to_the_uninterrupted_result(tmp_path):
    k = 8
    directory = tmp_path / "ckpt"
    script = tmp_path / "run.py"
    script.write_text(RUNNER.format(bounds=BOUNDS, settings=SETTINGS))
    proc = subprocess.Popen([sys.executable, str(script), str(directory)])
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if state_path(directory).exists() and read_state(directory)["state"]["t"] >= k:
                break
            assert proc.poll() is None, "the tuning run ended before it could be killed"
            time.sleep(0.01)
        else:
            pytest.fail("no checkpoint of iteration k within 60 s")
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    killed_at = read_state(directory)["state"]["t"]
    assert k <= killed_at < SETTINGS["tmax"]
    resumed = resume(directory, cost, progress=False)
    whole = pso(cost, BOUNDS, **SETTINGS)
    assert resumed.nit == whole.nit == SETTINGS["tmax"]
    assert np.array_equal(resumed.x, whole.x)
    assert np.array_equal(resumed.history, whole.history)
    assert resumed.nfev == whole.nfev and resumed.stop == whole.stop
    # the finished checkpoint resumes to the same result without evaluating anything
    again = resume(directory, lambda X: pytest.fail("evaluated a finished run"))
    assert np.array_equal(again.x, whole.x)


def test_checkpoint_every_iteration_holds_the_full_state(tmp_path):
    seen = []
    pso(cost, BOUNDS, checkpoint=tmp_path, callback=lambda s: seen.append(read_state(tmp_path)),
        **{**SETTINGS, "tmax": 5})
    assert [s["state"]["t"] for s in seen] == [1, 2, 3, 4, 5]
    state = seen[-1]
    assert set(state["state"]) >= {"x", "v", "vk", "x_best", "F_best", "g", "G", "m", "t",
                                   "history", "nfev"}
    assert state["rng"]["bit_generator"] == "PCG64"
    assert state["settings"]["bounds"] == BOUNDS
    assert not [p for p in tmp_path.iterdir() if p.name != "pso_state.json"]  # no temp files


def test_bad_checkpoints_are_reported(tmp_path):
    with pytest.raises(TuningError, match="no checkpoint here"):
        resume(tmp_path, cost)
    state_path(tmp_path).write_text("{not json")
    with pytest.raises(TuningError, match="not a readable checkpoint"):
        resume(tmp_path, cost)
    write_state(tmp_path, {"settings": {}})
    with pytest.raises(TuningError, match="incomplete checkpoint"):
        resume(tmp_path, cost)

"""TOML written with tomli-w reads back exactly: tuned gains and their run description."""

from __future__ import annotations

import json

import numpy as np
import pytest

from synergrid import _toml
from synergrid.tuning.errors import TuningError
from synergrid.tuning.objective import _read_mapping, save_gains


def test_gains_round_trip_exactly_with_numpy_values_and_bracketed_names(tmp_path):
    gains = {"pss_con.K[2]": np.float64(1 / 3), "syn1.alpha": 1e-17, 'odd "key"': -2.5e300}
    meta = {"J": np.float64(0.1), "iterations": np.int64(50), "seeds": np.arange(3),
            "executor": "processes", "converged": np.bool_(True), "note": None}
    path = tmp_path / "gains.toml"
    save_gains(path, gains, meta)
    back = _read_mapping(path)
    assert back["params"] == {k: float(v) for k, v in gains.items()}
    assert back["tuning"] == {"J": 0.1, "iterations": 50, "seeds": [0, 1, 2],
                              "executor": "processes", "converged": True, "note": "None"}
    js = tmp_path / "gains.json"
    save_gains(js, gains)
    assert json.loads(js.read_text())["params"] == back["params"]


def test_the_reader_refuses_bad_toml_with_the_path(tmp_path):
    path = tmp_path / "gains.toml"
    path.write_text("[params]\nx = = 1\n")
    with pytest.raises(TuningError, match="gains.toml"):
        _read_mapping(path)
    with pytest.raises(_toml.TOMLDecodeError):
        _toml.loads("x = = 1")

"""What every written file obeys: atomic writes, and JSON numbers at digits every machine agrees on."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from ibismc_sym.core.outputs import NOISE_FLOOR, json_ready, json_text, write_atomic


def test_json_is_safe_rounded_and_round_off_is_zero():
    out = json_ready({"a": float("nan"), "b": np.float64(1.23456789012345), "c": [np.int64(3), np.bool_(True)]})
    assert out == {"a": None, "b": 1.23456789, "c": [3, True]}
    # a rest state solved by Newton: velocities of 1e-32 beside positions of 1e-2 are round-off
    q = json_ready([0.01174546297, 2.734820521e-32, -0.02446727294, -3.033243684e-32])
    assert q == [0.01174546297, 0.0, -0.02446727294, 0.0]
    # relative to what stands beside it, not absolute: a small quantity alone keeps its digits
    assert json_ready({"b_abs_min": 3.2e-20}) == {"b_abs_min": 3.2e-20}
    assert json_ready({"re": -8.6, "im": 5e-17})["im"] == 0.0
    assert json_ready({"big": 1.0, "small": 2 * NOISE_FLOOR})["small"] == 2 * NOISE_FLOOR
    # digits=None keeps every digit (the model file's own numbers)
    assert json_ready({"gain": 0.1234567890123456}, digits=None) == {"gain": 0.1234567890123456}
    assert json.loads(json_text({"x": [1.0, float("inf")]})) == {"x": [1.0, None]}


def test_a_write_is_whole_or_absent_and_unchanged_content_keeps_its_time(tmp_path, monkeypatch):
    path = tmp_path / "a.txt"
    assert write_atomic(path, "one\n") and path.read_text() == "one\n"
    stamp = path.stat().st_mtime_ns
    assert not write_atomic(path, b"one\n") and path.stat().st_mtime_ns == stamp

    def broken(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError):
        write_atomic(path, "two\n")
    assert path.read_text() == "one\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]  # no temporary file left

"""`ibismc-synth tune` and `ibismc-synth robustness` end to end on a small model."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ibismc_sym.cli import main

MODELS = Path(__file__).resolve().parent / "models"


@pytest.mark.slow
def test_tune_writes_its_files_and_keeps_the_budget(tmp_path, capsys):
    import time
    start = time.perf_counter()
    assert main(["tune", str(MODELS / "sim_linear.yaml"), "-o", str(tmp_path), "--budget", "8", "-q"]) == 0
    took = time.perf_counter() - start
    folder = tmp_path / "sim_linear"
    for f in ("tuned.yaml", "tune.md", "tune.json", "tune_convergence.png"):
        assert (folder / f).is_file(), f
    data = json.loads((folder / "tune.json").read_text())
    assert data["wall_s"] <= 8 * 1.1
    assert took < 8 * 1.1 + 30  # the search's budget, plus synthesis and writing
    assert data["after"]["J"] <= data["before"]["J"]
    assert "band over the last 1 s or 10 %, whichever is longer, of the run" in (folder / "tune.md").read_text()
    assert capsys.readouterr().err == ""  # -q: errors only


@pytest.mark.slow
def test_tune_low_noise_records_the_constraint_and_meets_it(tmp_path):
    assert main(["tune", str(MODELS / "sim_linear.yaml"), "-o", str(tmp_path), "--budget", "8", "--low-noise",
                 "-q"]) == 0
    folder = tmp_path / "sim_linear"
    data = json.loads((folder / "tune.json").read_text())
    assert data["low_noise"] is True and data["command"].endswith("--low-noise")
    assert 0 < data["after"]["noise_ratio"] <= 1.0 or data["after"]["noise_ratio"] <= data["before"]["noise_ratio"]
    assert "noise gain / LQR's" in (folder / "tune.md").read_text()


@pytest.mark.slow
def test_tune_low_noise_without_an_lqr_is_a_clear_error(tmp_path, capsys, monkeypatch):
    from ibismc_sym.analysis.tuning import noise as tuning_noise
    from ibismc_sym.synthesis import lqr

    def no_lqr(*a, **k):
        raise lqr.LQRError("not stabilizable")
    monkeypatch.setattr(tuning_noise, "lqr_design", no_lqr)  # where lqr_noise_gain looks it up
    assert main(["tune", str(MODELS / "sim_linear.yaml"), "-o", str(tmp_path), "--budget", "5", "--low-noise"]) == 1
    err = capsys.readouterr().err
    assert "LQR baseline" in err and "Traceback" not in err
    assert not (tmp_path / "sim_linear").exists()


def test_tune_refuses_a_bad_budget(tmp_path, capsys):
    assert main(["tune", str(MODELS / "sim_linear.yaml"), "-o", str(tmp_path), "--budget", "-1"]) == 2
    assert "--budget" in capsys.readouterr().err
    assert not (tmp_path / "sim_linear").exists()


@pytest.mark.slow
def test_robustness_report(tmp_path):
    assert main(["robustness", str(MODELS / "sim_linear.yaml"), "-o", str(tmp_path), "--quick", "-q"]) == 0
    folder = tmp_path / "sim_linear"
    data = json.loads((folder / "robustness.json").read_text())
    roa = data["tests"]["region_of_attraction"]
    assert sum(roa["ibismc"].values()) == sum(roa["lqr"].values()) == 99  # the 9 x 11 quick grid
    assert 0.0 <= roa["ibismc_settled_share"] <= 1.0
    assert (folder / "robustness_roa.png").stat().st_size > 1000
    text = (folder / "robustness.md").read_text()
    assert "| region of attraction" in text and "LQR" in text
    # a row per estimator, the exact state's the same runs as the region of attraction above
    rows = {r["kind"]: r for r in data["tests"]["estimators"]["rows"]}
    assert list(rows) == ["exact state", "filtered_difference", "levant", "kalman", "luenberger"]
    assert rows["exact state"]["ibismc"]["roa_settled_share"] == roa["ibismc_settled_share"]
    assert rows["exact state"]["lqr"]["roa_settled_share"] == roa["lqr_settled_share"]
    assert not rows["levant"]["designed"] and "input.limit" in rows["levant"]["note"]  # no bound to derive L from
    assert rows["luenberger"]["designed"] and rows["filtered_difference"]["designed"]
    assert "| filtered_difference |" in text and "not designed" in text


def test_slowest_settling_rate_needs_every_faster_rate_to_settle():
    from ibismc_sym.analysis.robustness import slowest_settling_rate
    rates = [1000, 500, 250, 100, 50]
    assert slowest_settling_rate(rates, [True] * 5) == 50
    # a slower rate that settles after a faster one that does not is no guarantee
    assert slowest_settling_rate(rates, [True, True, False, True, True]) == 500
    assert slowest_settling_rate(rates[::-1], [True, True, False, True, True][::-1]) == 500  # any order
    assert slowest_settling_rate(rates, [False, True, True, True, True]) is None


@pytest.mark.slow
def test_tune_with_an_evaluation_budget_gives_the_same_gains_twice(tmp_path):
    """--evaluations: no wall time in the budget, so the same file and seed give the same gains."""
    gains = []
    for k in range(2):
        out = tmp_path / str(k)
        assert main(["tune", str(MODELS / "sim_linear.yaml"), "-o", str(out), "--evaluations", "40", "--seed", "2",
                     "-q"]) == 0
        data = json.loads((out / "sim_linear" / "tune.json").read_text())
        assert data["evaluations"] <= 40 + 1  # and the written gains judged again
        assert data["command"].endswith("--evaluations 40 --seed 2") and data["budget_s"] is None
        gains.append(data["gains_after"])
    assert gains[0] == gains[1]


def test_tune_refuses_a_bad_evaluation_budget(tmp_path, capsys):
    assert main(["tune", str(MODELS / "sim_linear.yaml"), "-o", str(tmp_path), "--evaluations", "0"]) == 2
    assert "--evaluations" in capsys.readouterr().err

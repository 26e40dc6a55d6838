"""`bench/comparison_tables.py --region-rates`: the region of attraction of an example with the
controllers sampled at other rates, in its own table of docs/comparisons.md, the other tables untouched."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_region_rates_measures_each_rate_and_writes_its_own_table(tmp_path):
    md = tmp_path / "comparisons.md"
    md.write_text("# C\n\n<!-- comparison tables: begin -->\nkept\n<!-- comparison tables: end -->\n\n"
                  "## In MuJoCo's own integration\n\nlast\n")
    out = tmp_path / "rates.json"
    subprocess.run([sys.executable, str(ROOT / "bench" / "comparison_tables.py"), "ball_and_beam", "--region-rates",
                    "1000", "100", "--md", str(md), "--rates-json", str(out)], check=True, capture_output=True,
                   cwd=tmp_path, timeout=600)
    row = json.loads(out.read_text())["examples"][0]["controllers"]
    # 1 kHz is the comparison tables' own rate: their measured region, from the committed results
    results = json.loads((ROOT / "bench" / "comparison_results.json").read_text())["examples"]
    shipped = {r["example"]: r for r in results}
    for kind in ("ibismc", "ibismc_roa", "lqr"):
        assert row[kind]["1000"] == pytest.approx(shipped["ball_and_beam"]["controllers"][kind]["roa_settled_share"])
    # LQR with the file's weights needs 256 Hz on the ball-and-beam (results.md's sample-rate table)
    assert row["lqr"]["100"] < 0.05 < row["ibismc"]["100"]
    text = md.read_text()
    assert "kept" in text and text.index("<!-- region by rate: begin -->") < text.index("## In MuJoCo's own")
    assert "| ball_and_beam |" in text and "yes (+0.0 points) | yes (+84.8 points)" in text  # a tie is reached
    again = text
    subprocess.run([sys.executable, str(ROOT / "bench" / "comparison_tables.py"), "ball_and_beam", "--region-rates",
                    "1000", "100", "--md", str(md), "--rates-json", str(out)], check=True, capture_output=True,
                   cwd=tmp_path, timeout=600)
    assert md.read_text() == again  # the table replaced between its markers, not added twice
    assert np.isclose(json.loads(out.read_text())["rates_hz"], [1000, 100]).all()


def test_the_verdict_is_the_best_ibismc_against_lqr_at_each_rate(monkeypatch):
    """A miss reads "no" with its gap, a tie "yes"; the roa-tuned column counts where it is better."""
    monkeypatch.syspath_prepend(str(ROOT / "bench"))  # bench/'s modules, for this test only
    from region_rates import rates_table

    ex = {"example": "plant", "command": "c", "controllers": {
        "ibismc": {"1000": 0.80, "100": 0.50}, "ibismc_roa": {"1000": 0.70, "100": 0.60},
        "lqr": {"1000": 0.80, "100": 0.70}}}
    row = rates_table([ex], [1000, 100]).splitlines()[2]
    assert "| yes (+0.0 points) | no (-10.0 points) |" in row
    assert "| 80.0 % | 50.0 % | 70.0 % | 60.0 % | 80.0 % | 70.0 % |" in row

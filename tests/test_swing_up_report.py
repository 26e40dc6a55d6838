"""report.md of a model with design.swing_up shows the swing-up: the run from hanging's figures,
the hand-over region and why it is trusted, and swing_up.png; without a study, no such section."""

from __future__ import annotations

import pytest
from swing_up_support import REGION

from ibismc_sym.analysis.closed_loop_runs import closed_loop_runs
from ibismc_sym.analysis.handover import build_supervisor
from ibismc_sym.analysis.swing_up_study import SwingUpStudy
from ibismc_sym.core.cbuild import compiler_available
from ibismc_sym.reports.simulation_report import simulation_markdown, write_simulation_report
from ibismc_sym.simulation.swing_up_run import swing_up_metrics, swing_up_run
from ibismc_sym.synthesis.swing_up import swing_up_law


@pytest.mark.slow
@pytest.mark.skipif(not compiler_available(), reason="no C compiler")
def test_report_shows_the_swing_up(examples, tmp_path):
    s = examples("cart_pendulum_swing_up")
    law = swing_up_law(s.model)
    run = swing_up_run(s, build_supervisor(s, REGION, "ibismc", "c", law), duration=14.0)
    metrics = swing_up_metrics(s, run, law.target)
    data = {"pendulum": law.pendulum, "driven": law.driven, "law": law.settings(), "proposed": list(law.proposed),
            "region": {"enter": list(REGION.enter), "leave": list(REGION.leave),
                       "state_names": list(s.model.state_names),
                       "trusted_because": "the grid's 81 starts settled",
                       "attempts": [{"enter": [0.45, 0.9, 0.3, 1.5], "settled": 79},
                                    {"enter": list(REGION.enter), "settled": 81}]},
            "from_hanging": {"duration_s": 14.0, "runs": {"ibismc": metrics}}}
    runs = closed_loop_runs(s, tmp_path, backend="c", compare=(), progress=False)
    write_simulation_report(s, runs, tmp_path, swing_up=SwingUpStudy({}, data, {"ibismc": run}))
    text = (tmp_path / "report.md").read_text()
    section = text[text.index("## From hanging to upright"):text.index("## Metric definitions")]
    assert metrics["hand_overs"] == 1 and metrics["upright_s"] is not None
    row = next(line for line in section.splitlines() if line.startswith("| IBISMC"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == f"{metrics['upright_s']:.4g} s" and cells[3] == f"{metrics['peak_u']:.4g} N"
    assert cells[4] == f"{metrics['travel']:.4g}" and cells[5].endswith(" J")
    # 4 digits; under 1e-3 J in e-notation
    assert float(cells[5].split()[0]) == pytest.approx(metrics["energy_error"], rel=1e-3)
    assert cells[6] == "1 / 0"
    assert "|theta| <= 0.21 rad" in section and "|dtheta| <= 6.793 rad/s" in section  # enter and leave boxes
    assert "the grid's 81 starts settled" in section and "79 starts settled" in section
    assert (tmp_path / "swing_up.png").stat().st_size > 10_000 and "![swing_up.png](swing_up.png)" in text
    # without the study: no section, no plot named
    bare = simulation_markdown(s, runs, [])
    assert "From hanging to upright" not in bare and "swing_up.png" not in bare

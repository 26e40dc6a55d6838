"""What a model with `design.swing_up` adds to OUTDIR/<name>: the supervisor's code and swing_up.json.

    write_swing_up(synthesis, folder, simulate=True)

The hand-over region is measured for the IBISMC (ibismc_sym.analysis.handover), the supervisor's
generated files written beside the law's (``<name>_supervisor.h``, ``.c``, ``.py``), and
swing_up.json says the law's numbers and how each was proposed, the region and how it was
measured, and, with `simulate`, what a run from hanging at rest measured with the IBISMC and with
the LQR catching (docs/swing-up.md).  A model without the section gets none of these.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ibismc_sym.analysis.handover import (
    ATTEMPTS,
    CHECK_DURATION,
    GRID,
    LEAVE_RATIO,
    PEAK_MARGIN,
    build_supervisor,
    handover_region,
)
from ibismc_sym.codegen.supervisor import render_supervisor
from ibismc_sym.core.outputs import write_atomic, write_json
from ibismc_sym.simulation.swing_up_run import swing_up_metrics, swing_up_run
from ibismc_sym.synthesis.swing_up import swing_up_law

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["write_swing_up", "RUN_DURATION"]

RUN_DURATION = 25.0  # s from hanging at rest


def write_swing_up(synthesis: Synthesis, folder: Path, simulate: bool = True, backend: str = "auto") -> list[Path]:
    """Write the supervisor's files and swing_up.json (nothing where the model has no `design.swing_up`).

    Parameters
    ----------
    synthesis : Synthesis
    folder : pathlib.Path
        OUTDIR/<name>.
    simulate : bool, optional
        Run from hanging with each balance controller.
    backend : str, optional
        The balance controllers' backend in those runs.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    m = synthesis.model
    if m.swing_up is None:
        return []
    law = swing_up_law(m)
    region, evidence = handover_region(synthesis, "ibismc")
    written = []
    for fname, text in render_supervisor(synthesis, law, region.enter, region.leave).items():
        write_atomic(folder / fname, text)
        written.append(folder / fname)
    data: dict[str, Any] = {
        "pendulum": law.pendulum, "driven": law.driven, "law": law.settings(), "proposed": list(law.proposed),
        "hanging_energy": law.hanging_energy,
        "region": {"enter": list(region.enter), "leave": list(region.leave), "state_names": list(m.state_names),
                   "trusted_because": (f"the {evidence.balance} controller settled from every one of the "
                                       f"{evidence.starts} points of a {GRID}-per-axis grid over the enter box, "
                                       f"{CHECK_DURATION:g} s each under the input limit; the leave box is the "
                                       f"larger of {LEAVE_RATIO:g} x enter and {PEAK_MARGIN:g} x the largest "
                                       "deviation those runs reached; between the grid's points it is not proven"),
                   "attempts": [{"enter": list(box), "settled": n} for box, n in evidence.attempts],
                   "max_attempts": ATTEMPTS},
    }
    if simulate:
        runs = {}
        for kind in ("ibismc", "lqr"):
            kind_region = region if kind == "ibismc" else handover_region(synthesis, kind)[0]
            chosen = backend if backend in ("python", "c", "auto") else "auto"  # the baselines have no CasADi
            run = swing_up_run(synthesis, build_supervisor(synthesis, kind_region, kind, chosen, law),
                               duration=RUN_DURATION)
            runs[kind] = {**swing_up_metrics(synthesis, run, law.target), "enter": list(kind_region.enter),
                          "leave": list(kind_region.leave)}
        data["from_hanging"] = {"duration_s": RUN_DURATION, "runs": runs}
    write_json(folder / "swing_up.json", data)
    written.append(folder / "swing_up.json")
    return written

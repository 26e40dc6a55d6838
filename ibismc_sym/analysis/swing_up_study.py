"""What a model with `design.swing_up` is measured on: the law, the hand-over region and the runs
from hanging at rest.

    study = swing_up_study(synthesis, simulate=True)

The hand-over region is measured for the IBISMC (ibismc_sym.analysis.handover), the supervisor's
generated files are rendered beside the law's (``<name>_supervisor.h``, ``.c``, ``.py``, and the
CasADi step ``<name>_supervisor.casadi``), and the
study's data say the law's numbers and how each was proposed, the region and how it was measured,
and, with `simulate`, what a run from hanging at rest measured with the IBISMC and with the LQR
catching (docs/swing-up.md).  `ibismc_sym.reports.swing_up_report` writes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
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
from ibismc_sym.codegen.casadi_supervisor import serialize_supervisor
from ibismc_sym.codegen.supervisor import render_supervisor
from ibismc_sym.controllers.supervisor import SupervisorLike
from ibismc_sym.controllers.supervisor_casadi import CasadiSupervisor
from ibismc_sym.simulation.swing_up_run import swing_up_metrics, swing_up_run
from ibismc_sym.synthesis.swing_up import swing_up_law

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["SwingUpStudy", "swing_up_study", "RUN_DURATION"]

RUN_DURATION = 25.0  # s from hanging at rest


@dataclass(frozen=True)
class SwingUpStudy:
    """The supervisor's generated files and swing_up.json's data.

    Parameters
    ----------
    files : dict of str to str or bytes
        File name -> content of the supervisor's generated code (``<name>_supervisor.casadi``,
        the CasADi step, in bytes).
    data : dict
        swing_up.json.
    runs : dict, optional
        The runs from hanging by balance controller's kind (SwingUpRun), for the report's plot.
    """

    files: dict[str, str | bytes]
    data: dict[str, Any]
    runs: dict[str, Any] = field(default_factory=dict)


def swing_up_study(synthesis: Synthesis, simulate: bool = True, backend: str = "auto") -> SwingUpStudy | None:
    """The swing-up's law, region and (with `simulate`) runs from hanging; None without `design.swing_up`.

    Parameters
    ----------
    synthesis : Synthesis
    simulate : bool, optional
        Run from hanging with each balance controller.
    backend : str, optional
        The balance controllers' backend in those runs; "casadi": the IBISMC's run is the CasADi
        supervisor's (ibismc_sym.controllers.supervisor_casadi), the LQR's the default one's.

    Returns
    -------
    SwingUpStudy or None
    """
    m = synthesis.model
    if m.swing_up is None:
        return None
    law = swing_up_law(m)
    region, evidence = handover_region(synthesis, "ibismc")
    files: dict[str, str | bytes] = dict(render_supervisor(synthesis, law, region.enter, region.leave))
    files[f"{m.name}_supervisor.casadi"] = serialize_supervisor(synthesis, law)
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
        runs, records = {}, {}
        for kind in ("ibismc", "lqr"):
            kind_region = region if kind == "ibismc" else handover_region(synthesis, kind)[0]
            chosen = backend if backend in ("python", "c", "auto") else "auto"  # the baselines have no CasADi
            supervisor: SupervisorLike = (CasadiSupervisor(synthesis, law, kind_region)
                                          if backend == "casadi" and kind == "ibismc" else
                                          build_supervisor(synthesis, kind_region, kind, chosen, law))
            run = swing_up_run(synthesis, supervisor, duration=RUN_DURATION)
            records[kind] = run
            runs[kind] = {**swing_up_metrics(synthesis, run, law.target), "enter": list(kind_region.enter),
                          "leave": list(kind_region.leave),
                          "backend": "casadi" if isinstance(supervisor, CasadiSupervisor) else chosen}
        data["from_hanging"] = {"duration_s": RUN_DURATION, "runs": runs}
        return SwingUpStudy(files, data, records)
    return SwingUpStudy(files, data)

"""The closed-loop runs of the simulation report: the IBISMC beside the baselines, and their metrics.

    runs = closed_loop_runs(synthesis, folder, backend="auto", compare=("sosmc", "lqr"))
    runs.metrics          # the content of metrics.json
    runs.runs["ibismc"]   # each controller's SimResult

runs the IBISMC (its generated code), each baseline (the SOSMC and the LQR from their generated
code, an NMPC variant at its own rate with every solve recorded), the paper's published gains
where the model is the paper's benchmark, the robustness check of the switching gain and the
steady states under the scenarios' constant disturbances.  `ibismc_sym.reports.simulation_report`
writes metrics.json, report.md and the plots from the result.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from ibismc_sym import controllers
from ibismc_sym.analysis.linearization import LinearizationError, disturbance_steady_states
from ibismc_sym.analysis.linearization.summary import linearization_dict, sampled_dict
from ibismc_sym.analysis.robustness import robustness_check
from ibismc_sym.controllers.base import resolve_backend
from ibismc_sym.controllers.ibismc import make_controller
from ibismc_sym.core import paper
from ibismc_sym.core.outputs import json_ready
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.simulation import closed_loop, metrics
from ibismc_sym.simulation.plant import Plant
from ibismc_sym.synthesis import conditions

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["ClosedLoopRuns", "closed_loop_runs", "is_paper_benchmark", "is_angle", "unit"]


@dataclass
class ClosedLoopRuns:
    """What `closed_loop_runs` ran and measured: everything the simulation report shows.

    Parameters
    ----------
    runs : dict of str to SimResult
        Each controller's run by name, the IBISMC's first, then the baselines in the order asked.
    metrics : dict
        The content of metrics.json (JSON-ready: rounded, round-off snapped to 0).
    published : SimResult or None
        The IBISMC with the paper's published gains, where the model is its benchmark.
    benchmark : bool
        Whether the model is the paper's benchmark (`is_paper_benchmark`): Table 1 applies.
    p1_is_angle, p2_is_angle : bool
        Whether the unactuated and the actuated coordinate are angles (shown in degrees).
    tracking : bool
        Whether the reference moves (else it is constant, `reference`).
    reference : float
        The reference of p1 at t = 0.
    nmpc : tuple of str
        The baselines that sample at their own rate (the NMPC variants), whose solves are recorded.
    """

    runs: dict[str, closed_loop.SimResult]
    metrics: dict[str, Any]
    published: closed_loop.SimResult | None = None
    benchmark: bool = False
    p1_is_angle: bool = False
    p2_is_angle: bool = False
    tracking: bool = False
    reference: float = 0.0
    nmpc: tuple[str, ...] = ()


def is_paper_benchmark(synthesis: Synthesis) -> bool:
    """Whether the model is the paper's benchmark (its parameters, Case II): Table 1 applies.

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    bool
    """
    m = synthesis.model
    if set(m.parameters) != set(paper.PARAMETERS):
        return False
    return all(abs(m.parameters[k] - v) < 1e-12 for k, v in paper.PARAMETERS.items()) and m.case == "II"


def is_angle(synthesis: Synthesis, name: str) -> bool:
    """Whether a coordinate enters the dynamics through sin/cos/tan: an angle, shown in degrees
    (the model's one rule, `ibismc_sym.model.angles`).

    Parameters
    ----------
    synthesis : Synthesis
    name : str
        The coordinate's name.

    Returns
    -------
    bool
    """
    return synthesis.model.is_angle(name)


def unit(angle: bool, linear: str) -> str:
    """The unit a coordinate is shown in: degrees for an angle, else its unit as the file says it.

    Parameters
    ----------
    angle : bool
    linear : str
        The coordinate's SI unit where the model file says it ("" where it does not).

    Returns
    -------
    str
    """
    return "deg" if angle else linear


def closed_loop_runs(synthesis: Synthesis, folder: Path, backend: str = "python",
                     compare: Sequence[str] = ("sosmc", "lqr"), gains_override: Mapping[str, float] | None = None,
                     progress: bool = True) -> ClosedLoopRuns:
    """Run the IBISMC and the baselines on the model's scenario, and measure them.

    Parameters
    ----------
    synthesis : Synthesis
    folder : path
        OUTDIR/<name>, where the generated code is (created when missing).
    backend : str, optional
        The generated code the IBISMC runs (ibismc_sym.controllers.ibismc.BACKENDS or "auto").
    compare : sequence of str, optional
        Baselines beside it ("sosmc", "lqr", an NMPC variant).
    gains_override : mapping, optional
        Gains (and other parameters) that replace the model file's.
    progress : bool, optional
        tqdm bars for long runs.

    Returns
    -------
    ClosedLoopRuns
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    m = synthesis.model
    gains = {n: float(m.gains.get(n, 0.0)) for n in GAIN_NAMES}
    gains.update({k: float(v) for k, v in (gains_override or {}).items() if k in gains})
    params = dict(gains_override or {})
    plant = Plant(synthesis)
    used_backend = resolve_backend(backend)
    ibismc = make_controller(synthesis, used_backend, folder, params=params or None)
    runs: dict[str, closed_loop.SimResult] = {}
    runs["ibismc"] = closed_loop.simulate(synthesis, ibismc, plant=plant, progress=progress, label="IBISMC")
    extra: dict[str, Any] = {}
    baseline_backend = "c" if used_backend == "c" else "python"
    for name in compare:
        kind = controllers.kind(name)
        ctrl = controllers.make_controller(synthesis, baseline_backend, kind=name)
        period = ctrl.period if kind.own_period else None  # type: ignore[attr-defined]  # such a kind has one
        runs[name] = closed_loop.simulate(synthesis, ctrl, plant=plant, period=period, progress=progress,
                                          label=name.upper())
        if kind.details is not None:
            extra[name] = kind.details(synthesis, ctrl, runs[name].t, runs[name].q)
    benchmark = is_paper_benchmark(synthesis)
    published = None
    if benchmark:
        pub_ctrl = make_controller(synthesis, used_backend, folder, params=dict(paper.PUBLISHED_GAINS))
        published = closed_loop.simulate(synthesis, pub_ctrl, plant=plant, progress=progress, label="published gains")

    p1_angle = is_angle(synthesis, m.unactuated.name)
    p2_angle = is_angle(synthesis, m.actuated.name)
    ref_fn = conditions.reference_function(synthesis)
    r0 = ref_fn(0.0)[0]
    tracking = not getattr(ref_fn, "constant", True)

    def mets(res):
        return metrics.run_metrics(res, p1_ref=r0, p2_ref=0.0, p2_is_angle=p2_angle, p1_is_angle=p1_angle,
                                   tracking=tracking)

    measured = {name: mets(res) for name, res in runs.items()}
    robust = robustness_check(synthesis, runs["ibismc"], gains)
    out: dict[str, Any] = {
        "model": m.name,
        "controllers": measured,
        "ibismc": {"backend": used_backend, "gains": gains, "robustness": robust},
        "baselines": extra,
        "settings": {**runs["ibismc"].settings, "reference": {m.reference_coordinate: str(m.reference)},
                     "disturbance": {k: str(v) for k, v in m.simulation.disturbance.items()},
                     "units": {"p1": unit(p1_angle, m.units.get(m.unactuated.name, "")),
                               "p2": unit(p2_angle, m.units.get(m.actuated.name, "")),
                               "u": m.units.get(m.physical_input, "")},
                     "names": {"p1": m.unactuated.name, "p2": m.actuated.name, "u": m.physical_input},
                     "step_metrics": metrics.step_conventions()},
        "notes": [],
    }
    if published is not None:
        out["published_gains"] = {"gains": dict(paper.PUBLISHED_GAINS), **mets(published)}
    out["linearization"] = linearization_dict(synthesis)
    out["sampled"] = sampled_dict(synthesis)
    out["disturbance_steady_state"] = _steady_states(synthesis)
    return ClosedLoopRuns(runs=runs, metrics=json_ready(out), published=published, benchmark=benchmark,
                          p1_is_angle=p1_angle, p2_is_angle=p2_angle, tracking=tracking, reference=r0,
                          nmpc=tuple(n for n in compare if controllers.kind(n).own_period))


def _steady_states(synthesis: Synthesis) -> list[dict]:
    """The rest state under each constant disturbance of the model's scenarios, IBISMC and LQR
    (ibismc_sym.analysis.linearization); none where the scenarios name no disturbance."""
    cases = [(d.channel, d.value) for d in synthesis.model.scenarios.disturbances]
    out = []
    for channel, value in cases:
        try:
            out += [ss.to_json() for ss in disturbance_steady_states(synthesis, value, [channel])]
        except (LinearizationError, ValueError, ArithmeticError) as err:
            out.append({"channel": channel, "d": value, "error": str(err)})
    return out

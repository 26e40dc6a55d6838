"""The simulation report: metrics.json, report.md and the PNG plots, from the closed-loop runs.

    runs = closed_loop_runs(synthesis, folder, ...)          # ibismc_sym.analysis.closed_loop_runs
    metrics = write_simulation_report(synthesis, runs, folder)   # the content of metrics.json

Nothing here runs a controller: the runs and their metrics are the analysis layer's
(`ibismc_sym.analysis.closed_loop_runs`); `ibismc_sym.pipeline.simulate_and_report` does both.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from ibismc_sym import controllers
from ibismc_sym.analysis.closed_loop_runs import ClosedLoopRuns, is_paper_benchmark
from ibismc_sym.core import paper
from ibismc_sym.core.escaping import markdown_text
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.core.templating import render
from ibismc_sym.reports import plots
from ibismc_sym.reports.gains_report import gains_dict, pole_text
from ibismc_sym.reports.synthesis_report import roles_sentences
from ibismc_sym.simulation import metrics

if TYPE_CHECKING:
    from ibismc_sym.analysis.swing_up_study import SwingUpStudy
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["PAPER_PARAMETERS", "PUBLISHED_GAINS", "PAPER_TABLE1", "TABLE1_NAMES",
           "is_paper_benchmark", "write_simulation_report", "simulation_markdown",
           "METRIC_ROWS", "U_ROWS", "TABLE1_METRICS", "CONTROLLER_TITLES"]

# The paper's benchmark and its Table 1, as published (ibismc_sym.core.paper).
PAPER_PARAMETERS = paper.PARAMETERS
PUBLISHED_GAINS = dict(paper.PUBLISHED_GAINS)
PAPER_TABLE1 = paper.TABLE1
TABLE1_NAMES = paper.TABLE1_NAMES


def write_simulation_report(synthesis: Synthesis, runs: ClosedLoopRuns, folder: Path,
                            swing_up: SwingUpStudy | None = None) -> dict:
    """metrics.json, the PNG plots and report.md in `folder`, from the runs.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesis the runs are of (the model's names and description).
    runs : ClosedLoopRuns
        What `ibismc_sym.analysis.closed_loop_runs.closed_loop_runs` ran and measured.
    folder : path
        OUTDIR/<name> (created when missing).
    swing_up : SwingUpStudy, optional
        A model with `design.swing_up`: its study (ibismc_sym.analysis.swing_up_study), which
        report.md shows with swing_up.png.

    Returns
    -------
    dict
        The content of metrics.json.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = runs.metrics
    write_atomic(folder / "metrics.json", json.dumps(out, indent=2) + "\n")
    st = out["settings"]
    scales = {"p1": plots.angle_scale(runs.p1_is_angle), "p2": plots.angle_scale(runs.p2_is_angle)}
    ibismc = runs.runs["ibismc"]
    reference = (ibismc.t, ibismc.ref[:, 0]) if runs.tracking else runs.reference  # type: ignore[index]  # recorded
    pngs = plots.plot_outputs(dict(runs.runs), folder, st["names"], st["units"], scales, reference=reference)
    pngs.append(plots.plot_errors(ibismc, folder))
    if runs.published is not None:
        pngs.append(plots.plot_outputs_single(runs.published, ibismc, folder, st["names"], st["units"], scales))
    if swing_up is not None and swing_up.runs:
        key = {0: "p1", 2: "p2"}
        angle = {0: runs.p1_is_angle, 2: runs.p2_is_angle}
        names = synthesis.model.state_names
        coords = [(i, st["names"][key[i]], "°" if angle[i] else st["units"][key[i]], plots.angle_scale(angle[i]))
                  for i in (names.index(swing_up.data["pendulum"]), names.index(swing_up.data["driven"]))]
        pngs.append(plots.plot_swing_up(swing_up.runs, folder, coords, (st["names"]["u"], st["units"]["u"])))
    write_atomic(folder / "report.md", simulation_markdown(synthesis, runs, [p.name for p in pngs],
                                                           swing_up.data if swing_up is not None else None))
    return out


def _outcome_text(c: dict, names: dict[str, str]) -> str:
    """The run's message, with "not settled" and the residual error where it completed unsettled."""
    return metrics.unsettled_text(c, _f, names) or c["message"]


def _f(v, digits: int = 4) -> str:
    if v is None:
        return "—"
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float) and not math.isfinite(v):
        return "—"
    return f"{v:.{digits}g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"


# (metrics.json key, the row's label; UNIT is the coordinate's unit), in stepinfo's terms
METRIC_ROWS = (("rise_time", "RiseTime, {:g}-{:g} % (s)".format(*(100 * v for v in metrics.RISE_LIMITS))),
               ("settling_time", f"SettlingTime, {100 * metrics.SETTLING_BAND:g} % band (s)"),
               ("overshoot_percent", "Overshoot (% of the initial deviation)"),
               ("undershoot_percent", "Undershoot (% of the initial deviation)"),
               ("peak", "Peak, largest \\|y - y(0)\\| (UNIT)"), ("peak_time", "PeakTime (s)"),
               ("max_value", "largest value (UNIT)"), ("min_value", "smallest value (UNIT)"),
               ("iae", "IAE (UNIT s)"), ("itae", "ITAE (UNIT s²)"), ("final_abs_error", "final \\|e\\| (UNIT)"))
U_ROWS = (("max_abs", "max \\|u\\|"), ("total_variation", "total variation"), ("rms", "RMS"))
# Table 1's rows (ibismc_sym.core.paper) -> our metric of the same meaning: the paper's "peak
# overshoot" and "peak undershoot" are the signal's largest and smallest values, its "peak time"
# the time of the largest
TABLE1_METRICS = {"rise_time": "rise_time", "settling_time": "settling_time", "peak_time": "max_value_time",
                  "overshoot": "max_value", "undershoot": "min_value"}
CONTROLLER_TITLES = {n: k.title for n, k in controllers.KINDS.items()}  # each kind's, for the tables


def simulation_markdown(synthesis: Synthesis, runs: ClosedLoopRuns, pngs: list[str],
                        swing_up: dict | None = None) -> str:
    """report.md, rendered from templates/reports/simulation.md.j2.

    Parameters
    ----------
    synthesis : Synthesis
    runs : ClosedLoopRuns
    pngs : list of str
        The plots' file names, in the order the report shows them.
    swing_up : dict, optional
        swing_up.json's data (a model with `design.swing_up`): the section "From hanging to upright".

    Returns
    -------
    str
    """
    m = synthesis.model
    out, published, benchmark = runs.metrics, runs.published, runs.benchmark
    st = out["settings"]
    ctrls = out["controllers"]
    order = list(ctrls)
    titles = {n: CONTROLLER_TITLES.get(n, n) for n in order}
    rows = [{"title": titles[n], "settled": ctrls[n]["settled"], "status": ctrls[n]["status"],
             "text": _outcome_text(ctrls[n], st["names"]), "end_time": ctrls[n]["end_time"]} for n in order]
    if published is not None:
        p = out["published_gains"]
        rows.append({"title": "IBISMC, published gains", "settled": p["settled"], "status": p["status"],
                     "text": p["message"], "end_time": p["end_time"]})
    tracked = [n for n in order if ctrls[n].get("tracking")]
    table1, aims = [], []
    if benchmark and "ibismc" in ctrls:
        def here(n: str, k: str, row: str) -> str:
            return _f(ctrls[n][k][TABLE1_METRICS[row]]) if n in ctrls else "—"
        table1 = [{"name": TABLE1_NAMES[row], "paper": vals,
                   "here": (here("sosmc", "p1", row), here("ibismc", "p1", row), here("sosmc", "p2", row),
                            here("ibismc", "p2", row))} for row, vals in PAPER_TABLE1.items()]
        ib = ctrls["ibismc"]
        tv_i, tv_s = ib["u"]["total_variation"], ctrls.get("sosmc", {}).get("u", {}).get("total_variation")
        def than(v, bound) -> str:
            return "faster than the paper's" if _le(v, bound) else "not faster than the paper's"
        aims = [f"cart settling {_f(ib['p1']['settling_time'])} s "
                f"({than(ib['p1']['settling_time'], paper.IBISMC_SETTLING_S['cart'])})",
                f"pendulum settling {_f(ib['p2']['settling_time'])} s "
                f"({than(ib['p2']['settling_time'], paper.IBISMC_SETTLING_S['pendulum'])})"]
        if tv_s is not None:
            aims.append(f"total variation of u {_f(tv_i)} N, SOSMC* {_f(tv_s)} N "
                        f"({'below' if tv_i is not None and tv_i < tv_s else 'not below'} the SOSMC*'s)")
        aims.append(f"peak |u| {_f(ib['u']['max_abs'])} N")
    bl = out.get("baselines", {})
    lqr = bl.get("lqr")
    names = m.state_names
    return render(
        "reports/simulation.md.j2", filters={"f": _f, "md": markdown_text},
        model=m, settings=st, names=st["names"], units=st["units"], ctrls=ctrls, order=order, titles=titles,
        initial_text=", ".join(f"{n} = {v:g}" + (f" {m.units[n]}" if m.units.get(n) else "")
                               for n, v in zip(names, st["initial"].values())),
        reference_text=", ".join(f"{k} = {v}" for k, v in st["reference"].items()),
        disturbance_text=", ".join(f"{v} added to {k}''" for k, v in st["disturbance"].items()),
        backend=out["ibismc"]["backend"],
        gains_text=", ".join(f"{k} = {v:.6g}" for k, v in out["ibismc"]["gains"].items()),
        notes=out.get("notes", []), outcome_rows=rows, tracked=tracked,
        tracking_after=ctrls[tracked[0]]["tracking"]["after_s"] if tracked else 0.0,
        tracking_fraction=metrics.TRACKING_TRANSIENT_FRACTION,
        metric_rows=METRIC_ROWS, u_rows=U_ROWS, table1=table1, aims=aims,
        paper_settling={k: f"{v:g}" for k, v in paper.IBISMC_SETTLING_S.items()}, band=metrics.SETTLING_BAND,
        dwell_text=f"max({metrics.SETTLE_DWELL_S:g} s, {100 * metrics.SETTLE_DWELL_FRACTION:g} %)",
        published=out.get("published_gains") if published is not None else None,
        rb=out["ibismc"]["robustness"], sosmc=bl.get("sosmc"), lqr=lqr,
        nmpc=[bl[k] for k in runs.nmpc], lin=out["linearization"], sampled=out.get("sampled", {}),
        steady=out["disturbance_steady_state"],
        lqr_Q=str(tuple(lqr["Q"])) if lqr else "",
        lqr_poles=", ".join(f"{_f(re)}{'+' if im >= 0 else '-'}{_f(abs(im))}j"
                            for re, im in lqr["closed_loop_poles"]) if lqr else "",
        roles_text=" ".join(roles_sentences(m, derivation=False)) or "as the file names them",
        channels={"unactuated": m.unactuated.name, "actuated": m.actuated.name, "matched": "matched (U)"},
        gains_info=gains_dict(synthesis), pole=lambda d: pole_text(complex(d["re"], d["im"])),
        pngs=pngs, swing_up=_swing_up_rows(synthesis, swing_up))


def _swing_up_rows(synthesis: Synthesis, data: dict | None) -> dict | None:
    """The report's swing-up section: one row per balance controller's run from hanging, the region."""
    if data is None:
        return None
    m = synthesis.model
    unit = {n: m.units.get(n, "") for n in m.state_names}
    region = data["region"]
    boxes = {k: ", ".join(f"|{n}| <= {_f(v)}" + (f" {unit[n]}" if unit[n] else "")
                          for n, v in zip(region["state_names"], region[k])) for k in ("enter", "leave")}
    runs = data.get("from_hanging", {}).get("runs", {})
    rows = [{"title": CONTROLLER_TITLES.get(k, k), **r} for k, r in runs.items()]
    return {"rows": rows, "boxes": boxes, "region": data["region"], "law": data["law"],
            "proposed": data["proposed"], "duration": data.get("from_hanging", {}).get("duration_s"),
            "pendulum": data["pendulum"], "driven": data["driven"], "u_unit": m.units.get(m.physical_input, ""),
            "driven_unit": unit.get(data["driven"], "")}


def _le(v, bound) -> bool:
    return v is not None and v <= bound

"""What `ibismc-synth tune` writes: tuned.yaml, tune.md, tune.json and the convergence plot.

tuned.yaml is the model file with only the gains changed: it is edited with
ruamel.yaml's round-trip mode, so its comments, order and layout stay.
"""

from __future__ import annotations

import argparse
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap

from ibismc_sym.analysis.tuning import E1_BAND_FRACTION, NOISE_RMS_FRACTION, WRITTEN_DIGITS, Objective, TuneResult
from ibismc_sym.core.escaping import markdown_text
from ibismc_sym.core.outputs import write_atomic, write_json
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.core.templating import render
from ibismc_sym.reports.plots import plot_convergence
from ibismc_sym.simulation.metrics import SETTLE_DWELL_FRACTION, SETTLE_DWELL_S
from ibismc_sym.synthesis.lqr import significant

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["write_tuned_yaml", "write_tune_outputs", "plot_convergence", "rounded"]


def rounded(value: float, digits: int = WRITTEN_DIGITS) -> float:
    """A gain rounded to `digits` significant digits (a readable model file).

    Parameters
    ----------
    value : float
    digits : int, optional

    Returns
    -------
    float
    """
    return significant(value, digits)


def write_tuned_yaml(model_path: str, gains: dict[str, float], path: Path) -> dict[str, float]:
    """The model file with its design.gains replaced, comments kept.

    Parameters
    ----------
    model_path : str
        The model file.
    gains : dict
        The new gains (all of GAIN_NAMES).
    path : pathlib.Path
        Where tuned.yaml goes.

    Returns
    -------
    dict
        The gains as written (rounded).
    """
    yaml = YAML(typ="rt")
    yaml.preserve_quotes = True
    yaml.width = 4096  # keep a flow mapping of gains on its line
    with open(model_path, encoding="utf-8") as f:
        data = yaml.load(f)
    written = {n: rounded(gains[n]) for n in GAIN_NAMES}
    design = data.get("design")
    if not isinstance(design, dict):  # a file without `design`: the section, where the loader's order puts it
        design = CommentedMap()
        keys = list(data)
        after = max((keys.index(k) for k in ("input", "domain") if k in data), default=len(keys) - 1)
        data.insert(after + 1, "design", design)
    target = design.get("gains")
    if not isinstance(target, dict):  # absent or `auto`: the gains the search started from were proposed
        target = CommentedMap()
        target.fa.set_flow_style()
        design["gains"] = target
    for n in GAIN_NAMES:
        target[n] = written[n]
    text = io.StringIO()
    yaml.dump(data, text)
    write_atomic(path, text.getvalue())
    return written


def write_tune_outputs(synthesis: Synthesis, result: TuneResult, folder: Path, args: argparse.Namespace) -> list[Path]:
    """tuned.yaml, tune.md, tune.json and tune_convergence.png in `folder`.

    Parameters
    ----------
    synthesis : Synthesis
    result : TuneResult
    folder : pathlib.Path
    args : argparse.Namespace
        The command's arguments (budget, seed), recorded in the outputs.

    Returns
    -------
    list of pathlib.Path
    """
    m = synthesis.model
    written = write_tuned_yaml(m.path, result.gains, folder / "tuned.yaml")
    png = plot_convergence(result.history, folder / "tune_convergence.png")
    cap = getattr(args, "low_noise", None)
    cap = None if cap is None or cap is False else float(cap)  # --low-noise [RATIO]: the allowed share of LQR's
    low_noise = cap is not None
    objective = getattr(args, "objective", "scenarios")
    # the budget as the search had it: seconds (inf: none) and, with --evaluations, gain sets
    budget, evaluations = float(args.budget), getattr(args, "evaluations", None)
    limit = ((f" --evaluations {evaluations}" if evaluations is not None else "")
             + (f" --budget {budget:g}" if math.isfinite(budget) else ""))
    command = (f"ibismc-synth tune {Path(m.path).name}{limit} --seed {args.seed}"
               + ("" if cap is None else " --low-noise" + ("" if cap == 1.0 else f" {cap:g}"))
               + (f" --objective {objective}" if objective != "scenarios" else "")
               + (f" --grid {args.grid}" if getattr(args, "grid", None) else "")
               + (f" --roa-rates {args.roa_rates}" if getattr(args, "roa_rates", None) else "")
               + (" --map-box" if getattr(args, "map_box", False) else "")
               + (f" --grow-box {args.grow_box}" if getattr(args, "grow_box", None) else ""))
    data = {"model": m.name, "command": command, "budget_s": budget if math.isfinite(budget) else None,
            "evaluations_budget": evaluations, "seed": args.seed, "low_noise": low_noise, "noise_cap": cap,
            "objective": objective, "region": result.region,
            "wall_s": result.wall_s, "evaluations": result.evaluations, "scenarios": result.n_scenarios,
            "gains_before": {n: float(m.gains[n]) for n in GAIN_NAMES}, "gains_after": written,
            "start": "proposed" if m.gains_source == "proposed" else "file",
            "before": result.before, "after": result.after, "improved": result.improved,
            "message": result.message, "warnings": list(result.warnings),
            "evaluation_s": result.evaluation_s, "suggested_budget_s": result.suggested_budget_s}
    write_json(folder / "tune.json", data)
    rows = [("scenarios settled [%]", "settled", 100.0), ("worst settling time [s]", "worst_settle", 1.0),
            ("median settling time [s]", "median_settle", 1.0), ("ITAE (normalized, mean)", "itae", 1.0),
            ("min \\|b\\| / b_min", "margin", 1.0), ("median TV(u)", "tv", 1.0), ("median peak \\|u\\|", "peak", 1.0),
            ("slowest integral time constant [s]", "tau_slow", 1.0),
            ("noise gain / LQR's" if cap in (None, 1.0) else f"noise gain / ({cap:g} x LQR's)", "noise_ratio", 1.0),
            ("region grid's starts held [%]", "region", 100.0),
            ("objective", "J", 1.0)]
    rows = [r for r in rows if r[1] in result.before and r[1] in result.after]
    names = m.state_names
    text = render("reports/tune.md.j2", name=m.name, description=markdown_text(m.description or ""),
                  command=command, data=data, rows=rows, gains=GAIN_NAMES, png=png.name, p1=names[0], p2=names[2],
                  noise_percent=100 * NOISE_RMS_FRACTION, e1_percent=100 * E1_BAND_FRACTION,
                  tau_cap_fraction=Objective().tau_cap_fraction,
                  dwell_rule=f"{SETTLE_DWELL_S:g} s or {100 * SETTLE_DWELL_FRACTION:g} %, whichever is longer,")
    write_atomic(folder / "tune.md", text)
    return [folder / "tuned.yaml", folder / "tune.md", folder / "tune.json", png]

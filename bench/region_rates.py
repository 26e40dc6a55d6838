"""The region of attraction of every bundled example with the controllers sampled at other rates:
docs/comparisons.md's "Region of attraction at other controller rates" (`comparison_tables.py
--region-rates 1000 100`).

Per example, the comparison tables' grid (the robustness map's 9 x 11, the nominal plant, the
file's input limit, the one settling rule), with each controller sampled at each rate: u held over
the period while the plant is integrated as for a scenario's rate (the batch engine's RK4,
`ibismc_sym.simulation.batch`).  The IBISMC with the file's gains and, where
examples/<name>_roa.yaml exists, with its roa-tuned ones; LQR with the file's `design.lqr` weights.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ibismc_sym.analysis.robustness import roa_starts
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.model.loading import load_model
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.scenario_runs import settle_bands
from ibismc_sym.simulation.sweep_cache import run_sweep
from ibismc_sym.synthesis.stages import synthesize

__all__ = ["BEGIN", "END", "region_at_rates", "rates_table", "write_rates_markdown"]

BEGIN, END = "<!-- region by rate: begin -->", "<!-- region by rate: end -->"
MUJOCO = "## In MuJoCo's own integration"  # the rates' section goes before it
TITLES = {"ibismc": "IBISMC (file's gains)", "ibismc_roa": "IBISMC (roa-tuned)", "lqr": "LQR (file's weights)"}


def region_at_rates(root: Path, name: str, rates: Sequence[float]) -> dict:
    """One example's settled share of the grid for each controller at each rate.

    Parameters
    ----------
    root : pathlib.Path
        The repository (examples/ under it).
    name : str
        The example's stem.
    rates : sequence of float
        Controller rates, Hz.

    Returns
    -------
    dict
        ``example``, ``model_rate_hz``, ``command`` and ``controllers``: title to ``{rate: share}``
        (rate as text, Hz).
    """
    s = synthesize(load_model(str(root / "examples" / f"{name}.yaml")))
    bands = settle_bands(s, s.model.scenarios)
    _, _, starts = roa_starts(s, quick=True)
    engines = {"ibismc": BatchEngine(s)}
    tuned = root / "examples" / f"{name}_roa.yaml"
    if tuned.exists():
        engines["ibismc_roa"] = BatchEngine(synthesize(load_model(str(tuned))))
    engines["lqr"] = BatchEngine(s, controller="lqr")
    rows: dict = {}
    for kind, engine in engines.items():
        rows[kind] = {}
        for rate in rates:
            runs = engine.own(engine.runs(q0=starts, period=1.0 / float(rate)))
            res = run_sweep(engine, runs, bands, label=f"{name}, {kind} at {rate:g} Hz")
            rows[kind][f"{rate:g}"] = float(np.mean(res.settled))
    return {"example": name, "model_rate_hz": 1.0 / float(s.model.simulation.controller_period),
            "starts": len(starts), "controllers": rows,
            "command": f"bench/comparison_tables.py {name} --region-rates {' '.join(f'{r:g}' for r in rates)}"}


def rates_table(results: Sequence[dict], rates: Sequence[float]) -> str:
    """The Markdown table: one row per example, a column per controller and rate.

    Parameters
    ----------
    results : sequence of dict
        `region_at_rates`'s.
    rates : sequence of float

    Returns
    -------
    str
    """
    keys = [f"{r:g}" for r in rates]
    head = ["example"] + [f"{TITLES[k]} at {r} Hz" for k in TITLES for r in keys] + ["best IBISMC >= LQR at " + r
                                                                                   + " Hz" for r in keys] + ["command"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for ex in results:
        c = ex["controllers"]
        cells = [ex["example"]]
        cells += [f"{100 * c[k][r]:.1f} %" if k in c else "—" for k in TITLES for r in keys]
        for r in keys:
            best = max(c[k][r] for k in ("ibismc", "ibismc_roa") if k in c)
            gap = 100 * (best - c["lqr"][r])
            cells.append(f"{'yes' if gap >= -1e-9 else 'no'} ({gap:+.1f} points)")
        cells.append(f"`{ex['command']}`")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_rates_markdown(path: Path, results: Sequence[dict], rates: Sequence[float]) -> None:
    """The table between its markers in `path`, else a new section before the MuJoCo one (or at the end).

    Parameters
    ----------
    path : pathlib.Path
    results : sequence of dict
    rates : sequence of float
    """
    body = BEGIN + "\n\n" + rates_table(results, rates) + "\n" + END
    text = path.read_text(encoding="utf-8")
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + body + text[text.index(END) + len(END):]
    else:
        section = ("## Region of attraction at other controller rates\n\n"
                   "The region row's grid, nominal plant, input limit and settling rule, with each controller\n"
                   "sampled at each rate (u held over the period; the plant integrated as for a scenario's\n"
                   "rate). Written by `bench/comparison_tables.py --region-rates 1000 100`\n"
                   "(`bench/comparison_rates.json`); each row's command measures that example alone.\n\n"
                   + body + "\n\n")
        text = (text.replace(MUJOCO, section + MUJOCO, 1) if MUJOCO in text
                else text.rstrip("\n") + "\n\n" + section.rstrip("\n") + "\n")
    write_atomic(path, text)

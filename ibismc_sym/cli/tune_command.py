"""`ibismc-synth tune`: the options and the run of the gain search."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from ibismc_sym.analysis.robustness import roa_limits
from ibismc_sym.analysis.tuning import GRID, OBJECTIVES, tune
from ibismc_sym.core.errors import UsageError
from ibismc_sym.pipeline import staged_output
from ibismc_sym.reports.console import Progress, tune_progress
from ibismc_sym.reports.tune_report import write_tune_outputs
from ibismc_sym.synthesis.stages import synthesize_file

__all__ = ["tune_options", "run_tune", "parse_grid", "parse_rates", "MAX_GRID_STARTS", "DEFAULT_BUDGET_S",
           "search_budget"]

MAX_GRID_STARTS = 10_000  # a grid beyond this is a typing mistake, not a tune that ends
DEFAULT_BUDGET_S = 240.0  # the wall-time budget when neither --budget nor --evaluations is given


def tune_options(p: argparse.ArgumentParser) -> None:
    """Add the options of `ibismc-synth tune` to its parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser (`ibismc_sym.cli.COMMANDS`).
    """
    p.add_argument("--budget", type=float, default=None, metavar="SECONDS",
                   help=f"wall-time budget of the search (default {DEFAULT_BUDGET_S:g} s without --evaluations), "
                        "kept within 10%%")
    p.add_argument("--evaluations", type=int, default=None, metavar="N",
                   help="stop after N gain sets instead of a wall time: the same file, seed and N give the same "
                        "gains however fast or loaded the machine (with --budget too, whichever comes first)")
    p.add_argument("--seed", type=int, default=0, help="seed of the search (default 0)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed scheduler (tcp://host:port)")
    p.add_argument("--low-noise", nargs="?", type=float, const=1.0, default=None, metavar="RATIO",
                   help="rank first that the law amplifies sensor noise no more than RATIO (default 1) times the "
                        "LQR baseline (its gains on the estimated velocities), then robustness as usual; a RATIO "
                        "below 1 leaves a margin for what that linear measure leaves out")
    p.add_argument("--objective", default="scenarios", metavar="|".join(OBJECTIVES),
                   help="what to rank by: scenarios (default: settled share, settling, ITAE, margin, effort on "
                        "the scenarios), roa (the share of a grid of starts over the scenario box held, on the "
                        "nominal plant and each parameter draw) or mixed (that share first, then the scenarios)")
    p.add_argument("--grid", metavar="N1xN2",
                   help=f"the roa grid's points in p1 and p2 (default {GRID[0]}x{GRID[1]}; the robustness map's "
                        "is 9x11)")
    p.add_argument("--roa-rates", metavar="HZ[,HZ...]",
                   help="the controller rates every start of the roa grid must settle at, e.g. 1000,100 "
                        "(default: the model's own)")
    p.add_argument("--map-box", action="store_true",
                   help="the roa grid over the robustness map's box (98 %% of the domain, p1 over five times the "
                        "model's start) instead of the scenario box, which keeps within 90 %% of the domain")
    p.add_argument("--grow-box", type=str, metavar="SHARE",
                   help="after the search, grow the box by 10%% steps while the tuned gains hold SHARE (0 to 1) "
                        "of its grid, and report the largest box held (with --objective roa or mixed)")


def parse_grid(text: str) -> tuple[int, int]:
    """``N1xN2`` as (n1, n2), each at least 2.

    Parameters
    ----------
    text : str

    Returns
    -------
    tuple of int

    Raises
    ------
    UsageError
        Not of that form, a side below 2, or more than `MAX_GRID_STARTS` starts.
    """
    match = re.fullmatch(r"\s*(\d+)\s*[xX*]\s*(\d+)\s*", text)
    if not match:
        raise UsageError(f"--grid {text!r}: give the points in p1 and p2 as N1xN2, e.g. --grid 9x11")
    n1, n2 = int(match[1]), int(match[2])
    if n1 < 2 or n2 < 2:
        raise UsageError(f"--grid {text}: each side needs at least 2 points (the box's ends)")
    if n1 * n2 > MAX_GRID_STARTS:
        raise UsageError(f"--grid {text}: {n1 * n2} starts per gain set; at most {MAX_GRID_STARTS}")
    return n1, n2


def parse_rates(text: str) -> tuple[float, ...]:
    """``--roa-rates 1000,100``: the region grid's controller rates, Hz.

    Parameters
    ----------
    text : str

    Returns
    -------
    tuple of float

    Raises
    ------
    UsageError
        Not a comma-separated list of positive, finite rates.
    """
    try:
        rates = tuple(float(v) for v in text.split(","))
    except ValueError:
        rates = ()
    if not rates or not all(math.isfinite(r) and r > 0 for r in rates):
        raise UsageError(f"--roa-rates {text!r}: give controller rates in Hz, comma-separated, "
                         "e.g. --roa-rates 1000,100")
    return rates


def _grow_share(text: str) -> float:
    try:
        share = float(text)
    except ValueError:
        share = math.nan
    if not 0.0 < share <= 1.0:
        raise UsageError(f"--grow-box {text}: give the share the box must hold, a number in (0, 1], e.g. 0.9")
    return share


def search_budget(budget: float | None, evaluations: int | None) -> tuple[float, int | None]:
    """The search's wall-time budget and its number of gain sets, from ``--budget`` and ``--evaluations``.

    A wall time makes the result depend on the machine's speed and load (a loaded machine fits fewer
    steps); a number of evaluations does not, so with ``--evaluations`` alone the wall time is
    unlimited.

    Parameters
    ----------
    budget : float or None
        ``--budget``, s (None: `DEFAULT_BUDGET_S` without ``evaluations``, else unlimited).
    evaluations : int or None
        ``--evaluations``.

    Returns
    -------
    tuple
        (seconds, possibly inf; gain sets or None).

    Raises
    ------
    UsageError
        A budget that is not a positive number of seconds, or evaluations below 1.
    """
    if budget is not None and not budget > 0:
        raise UsageError("--budget must be a positive number of seconds")
    if evaluations is not None and evaluations < 1:
        raise UsageError("--evaluations must be a positive number of gain sets")
    if budget is None:
        budget = math.inf if evaluations is not None else DEFAULT_BUDGET_S
    return float(budget), evaluations


def run_tune(args: argparse.Namespace) -> int:
    """`ibismc-synth tune MODEL.yaml`: the robust gain search.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
    """
    budget, evaluations = search_budget(args.budget, getattr(args, "evaluations", None))
    args.budget, args.evaluations = budget, evaluations  # as the outputs record the command
    objective = getattr(args, "objective", "scenarios")
    cap = getattr(args, "low_noise", None)
    if cap is not None and not (math.isfinite(cap) and cap > 0):
        raise UsageError(f"--low-noise {cap:g}: the ratio to the LQR baseline's noise gain must be a positive number")
    if objective not in OBJECTIVES:
        raise UsageError(f"--objective {objective}: choose one of {', '.join(OBJECTIVES)}")
    grid_text, grow_text = getattr(args, "grid", None), getattr(args, "grow_box", None)
    rates_text = getattr(args, "roa_rates", None)
    map_box = getattr(args, "map_box", False)
    if objective == "scenarios" and (grid_text or grow_text or rates_text or map_box):
        flag = ("--grid" if grid_text else "--grow-box" if grow_text else "--roa-rates" if rates_text
                else "--map-box")
        raise UsageError(f"{flag} is for the region grid: give --objective roa or mixed")
    rates = parse_rates(rates_text) if rates_text else ()
    grid = parse_grid(grid_text) if grid_text else None
    grow = _grow_share(grow_text) if grow_text else None
    report = Progress(args.quiet)
    synthesis = synthesize_file(args.model, progress=report)
    what = "" if objective == "scenarios" else f", objective {objective} on a {'x'.join(map(str, grid or GRID))} grid"
    limit = " and ".join(([f"{evaluations} gain sets"] if evaluations is not None else [])
                         + ([f"{budget:g} s"] if math.isfinite(budget) else []))
    quiet = "" if cap is None else f", low noise (at most {cap:g} x LQR)"
    report(f"tuning (budget {limit}, seed {args.seed}{quiet}{what})")
    bar = tune_progress(budget, args.quiet, evaluations)
    try:
        result = tune(synthesis, budget_s=budget, seed=args.seed, scheduler=args.scheduler, max_evaluations=evaluations,
                      progress=bar.update if bar else None, low_noise=cap or False, objective=objective,
                      grid=grid, grow=grow, box=roa_limits(synthesis) if map_box else None, rates=rates)
    finally:
        if bar:
            bar.close()
    with staged_output(args.outdir, synthesis.model.name, keep_existing=True) as folder:
        write_tune_outputs(synthesis, result, folder, args)
    a, b = result.before, result.after
    report.info(f"  before: {100 * a['settled']:.0f} % settled, worst settling {a['worst_settle']:.2f} s; "
                f"after: {100 * b['settled']:.0f} % settled, worst settling {b['worst_settle']:.2f} s, "
                f"TV(u) {b['tv']:.3g} ({result.evaluations} gain sets on {result.n_scenarios} "
                f"{'grid runs' if objective == 'roa' else 'scenarios'}, {result.wall_s:.0f} s)")
    r = result.region
    if r:
        lqr = "no LQR" if r["lqr_share"] is None else f"LQR {100 * r['lqr_share']:.1f} %"
        report.info(f"  region of attraction ({r['grid']['starts']} starts): {100 * r['share_before']:.1f} % before, "
                    f"{100 * r['share_after']:.1f} % after; {lqr}")
        grown = r.get("grow")
        if grown:
            held = grown["largest_held"]
            report.info(f"  largest box holding {100 * grown['threshold']:g} %: "
                        + ("none" if held is None else f"x{held['scale']:g} ({100 * held['share']:.1f} %)")
                        + f"; {grown['stopped']}")
    report.info(f"  {result.message}")
    for text in result.warnings:
        report.info(f"warning: {text}")  # -q: errors only
    report.info(f"wrote {Path(args.outdir) / synthesis.model.name / 'tuned.yaml'}")
    return 0

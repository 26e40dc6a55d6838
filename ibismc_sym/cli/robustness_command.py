"""`ibismc-synth robustness`: its options and its run.

A module of its own so that the robustness sweeps, their cache and their report are imported by
this command, not by every run of `ibismc-synth` (ibismc_sym.cli's `COMMANDS` names it and imports
it when the command runs).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ibismc_sym.analysis.robustness_tests import robustness_tests
from ibismc_sym.controllers.nmpc import NMPC_VARIANTS
from ibismc_sym.pipeline import staged_output
from ibismc_sym.reports.console import Progress
from ibismc_sym.reports.robustness_report import robustness_summary, write_robustness_report
from ibismc_sym.simulation.sweep_cache import CACHE_ENV, sweep_cache
from ibismc_sym.synthesis.stages import synthesize_file

__all__ = ["robustness_options", "nmpc_list", "run_robustness"]


def robustness_options(p: argparse.ArgumentParser) -> None:
    """Add the options of `ibismc-synth robustness` to its parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed scheduler (tcp://host:port)")
    p.add_argument("--quick", action="store_true", help="smaller grids (for a first look)")
    p.add_argument("--compare", type=nmpc_list, default=(), metavar="LIST",
                   help="NMPC variants beside the IBISMC and the LQR, from nmpc,nmpc-rti (default none: an NMPC "
                        "solves an NLP every sample; it runs on a subgrid and ten parameter draws)")
    p.add_argument("--no-cache", action="store_true",
                   help=f"run every sweep afresh, without reading or storing finished runs (the cache: "
                        f"${CACHE_ENV}, default ~/.cache/ibismc-sym/sweeps; an interrupted run resumes from it)")


def nmpc_list(text: str) -> tuple[str, ...]:
    """The NMPC variants of ``--compare``, comma separated.

    Parameters
    ----------
    text : str

    Returns
    -------
    tuple of str

    Raises
    ------
    argparse.ArgumentTypeError
        For a name that is not a variant.
    """
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    unknown = [n for n in names if n not in NMPC_VARIANTS]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown NMPC variant {unknown[0]!r} "
                                         f"(choose from {', '.join(NMPC_VARIANTS)})")
    return names


def run_robustness(args: argparse.Namespace) -> int:
    """`ibismc-synth robustness MODEL.yaml`: the robustness report.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
    """

    report = Progress(args.quiet)
    synthesis = synthesize_file(args.model, progress=report)
    report("simulating the robustness scenarios")
    with staged_output(args.outdir, synthesis.model.name, keep_existing=True) as folder, \
            sweep_cache(enabled=not args.no_cache, report=report.info) as cache:
        result = robustness_tests(synthesis, scheduler=args.scheduler, quick=args.quick, progress=not args.quiet,
                                  nmpc=args.compare)
        write_robustness_report(synthesis, result, folder)
    if cache is not None:
        report.info(f"  reused {cache.stats.reused} of {cache.stats.total} runs from the cache ({cache.folder})")
    for line in robustness_summary(result):
        report.info(f"  {line}")
    report.info(f"wrote {Path(args.outdir) / synthesis.model.name / 'robustness.md'}")
    return 0

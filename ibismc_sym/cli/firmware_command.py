"""`ibismc-synth firmware`: its options (each deployment target's) and its run.

A module of its own so that the targets' builders are imported by this command, not by every run
of `ibismc-synth` (ibismc_sym.cli's `COMMANDS` names it and imports it when the command runs).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ibismc_sym import targets
from ibismc_sym.analysis.swing_up_study import swing_up_study
from ibismc_sym.codegen import write_code
from ibismc_sym.pipeline import staged_output
from ibismc_sym.reports.console import Progress
from ibismc_sym.reports.swing_up_report import write_swing_up
from ibismc_sym.reports.synthesis_report import write_synthesis
from ibismc_sym.synthesis.stages import synthesize_file

__all__ = ["firmware_options", "run_firmware"]


def firmware_options(p: argparse.ArgumentParser) -> None:
    """Add the options of `ibismc-synth firmware` (each target's own) to its parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    for t in targets.TARGETS.values():
        for option in t.options:
            p.add_argument(f"--{option.name}", action="store_true", help=option.help)


def run_firmware(args: argparse.Namespace) -> int:
    """`ibismc-synth firmware MODEL.yaml [-o OUTDIR]`: every deployment target (ibismc_sym.targets) in turn.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
    """
    report = Progress(args.quiet)
    for t in targets.TARGETS.values():  # before the synthesis: a missing tool is told at once
        t.check_tools()
    synthesis = synthesize_file(args.model, progress=report)
    options = vars(args)
    for t in targets.TARGETS.values():
        t.check(synthesis, options)
    with staged_output(args.outdir, synthesis.model.name, model_path=args.model) as folder:
        write_synthesis(synthesis, folder.parent)
        write_code(synthesis, folder)
        if synthesis.model.swing_up is not None:  # the targets run the supervisor: its code beside the law's
            report("swing-up: measuring the hand-over region")
            write_swing_up(swing_up_study(synthesis, simulate=False), folder)
        for t in targets.TARGETS.values():
            report(t.progress)
            outcome = t.build(synthesis, folder, options)
            for text in outcome.warnings:
                report.info(f"warning: {text}")  # -q: errors only
            for line in outcome.summary:
                report.info(line)
    report.info(f"wrote {Path(args.outdir) / synthesis.model.name}")
    return 0

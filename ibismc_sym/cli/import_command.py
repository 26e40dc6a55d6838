"""`ibismc-synth import`: its options and its run (an MJCF file -> a model file).

A module of its own so that the MJCF importer is imported by this command, not by every run of
`ibismc-synth` (ibismc_sym.cli's `COMMANDS` names it and imports it when the command runs).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.model.importers.mjcf import import_mjcf
from ibismc_sym.reports.console import Progress

__all__ = ["import_options", "run_import"]


def import_options(p: argparse.ArgumentParser) -> None:
    """Add the options of `ibismc-synth import` to its parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    p.add_argument("-o", "--output", metavar="FILE",
                   help="the model file to write (default: <model name>.yaml in the current folder; - for stdout)")
    p.add_argument("--unactuated", metavar="JOINT", help="the MJCF joint that is p1 (default: see --actuated)")
    p.add_argument("--actuated", metavar="JOINT",
                   help="the MJCF joint that is p2 (default: the actuator's joint, unless only the other way round "
                        "is in the method's class, as for a cart-pole)")
    p.add_argument("--actuator", metavar="NAME",
                   help="the MJCF actuator that is the input (needed if there are several)")
    p.add_argument("--name", help="the model's name (default: the MJCF's model name)")


def run_import(args: argparse.Namespace) -> int:
    """`ibismc-synth import MODEL.xml`: a MuJoCo MJCF model -> a `mechanics`-form model file.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
    """
    report = Progress(args.quiet)
    report(f"reading {args.model} with MuJoCo")
    text = import_mjcf(args.model, unactuated=args.unactuated, actuated=args.actuated, actuator=args.actuator,
                       name=args.name)
    if args.output == "-":
        sys.stdout.write(text)
        return 0
    name = text.split("\n", 1)[0].split(":", 1)[1].strip()
    path = Path(args.output or f"{name}.yaml")
    write_atomic(path, text)
    report.info(f"wrote {path}; next: ibismc-synth tune {path}")
    return 0

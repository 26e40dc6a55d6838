"""`ibismc-synth identify`: the options and the run of the command that fits a model file to logged runs."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ibismc_sym.analysis.identification import KINDS as EXCITATIONS
from ibismc_sym.analysis.identification import excitation, excitation_csv, identify, make_plant
from ibismc_sym.analysis.identification.model_text import interval_text
from ibismc_sym.core.errors import UsageError
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.model.loading import load_model
from ibismc_sym.pipeline import staged_output
from ibismc_sym.reports.console import Progress
from ibismc_sym.reports.identify_report import write_identification

__all__ = ["identify_options", "run_identify"]


def identify_options(p: argparse.ArgumentParser) -> None:
    """Add the options of `ibismc-synth identify` to its parser.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser (`ibismc_sym.cli.COMMANDS`).
    """
    p.add_argument("runs", nargs="*", metavar="RUN.csv", help="logged runs, fitted jointly")
    p.add_argument("--free", type=_names, default=(), metavar="LIST",
                   help="the parameters to fit, comma separated (e.g. Dr,Dp,km); the others keep their values")
    p.add_argument("--validate", action="append", default=[], metavar="RUN.csv",
                   help="a run held out for validation (repeat for several; default: the last run, or the last "
                        "30 %% of a single one)")
    p.add_argument("--bounds", type=_bounds, default={}, metavar="LIST",
                   help="bounds, e.g. Dr=1e-4:1e-2,km=:0.1 (default: the datasheet value /100 to *100)")
    p.add_argument("--stride", type=int, metavar="N", help="samples per shooting interval (default: 10 ms worth)")
    p.add_argument("--substeps", type=int, metavar="N", help="RK4 steps per sample (default: steps of 2 ms at most)")
    p.add_argument("--holdout", type=float, default=0.3, metavar="SHARE",
                   help="the share of a single run held out when no --validate is given (default 0.3; 0: none)")
    p.add_argument("--max-iter", type=int, default=200, metavar="N", help="IPOPT's iterations per solve (200)")
    p.add_argument("--excite", choices=EXCITATIONS, help="write an excitation signal CSV instead of fitting")
    p.add_argument("--duration", type=float, default=20.0, metavar="S", help="--excite: seconds (default 20)")
    p.add_argument("--rate", type=float, metavar="HZ", help="--excite: samples per second (default: the controller's)")
    p.add_argument("--amplitude", type=float, metavar="A",
                   help="--excite: peak input (default: 30 %% of input.limit, else 1)")
    p.add_argument("--f0", type=float, default=0.1, metavar="HZ", help="--excite chirp: start frequency (0.1 Hz)")
    p.add_argument("--f1", type=float, default=10.0, metavar="HZ", help="--excite: highest frequency (10 Hz)")
    p.add_argument("--seed", type=int, default=0, help="--excite prbs: seed (default 0)")
    p.add_argument("--start", type=_bounds_free_values, default={}, metavar="LIST",
                   help="--excite: the state the response is predicted from, e.g. alpha=3.14159 (default: rest at 0)")


def _names(text: str) -> tuple[str, ...]:
    return tuple(n.strip() for n in text.split(",") if n.strip())


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{what}: {text!r} is not a finite number")
    return value


def _bounds(text: str) -> dict[str, tuple[float | None, float | None]]:
    out: dict[str, tuple[float | None, float | None]] = {}
    for item in _names(text):
        name, _, rng = item.partition("=")
        lo, colon, hi = rng.partition(":")
        if not name or not colon:
            raise argparse.ArgumentTypeError(f"{item!r}: write NAME=LOW:HIGH (either side may be empty)")
        out[name.strip()] = (_number(lo, name) if lo.strip() else None, _number(hi, name) if hi.strip() else None)
    return out


def _bounds_free_values(text: str) -> dict[str, float]:
    out = {}
    for item in _names(text):
        name, eq, value = item.partition("=")
        if not eq:
            raise argparse.ArgumentTypeError(f"{item!r}: write NAME=VALUE")
        out[name.strip()] = _number(value, name)
    return out


def _run_excite(args: argparse.Namespace, report: Progress) -> int:
    """--excite: the signal as CSV, and the response the model file predicts to it."""
    model = load_model(args.model)
    rate = args.rate or 1.0 / model.simulation.controller_period
    amplitude = args.amplitude or (0.3 * model.input_limit if model.input_limit else 1.0)
    t, u = excitation(args.excite, args.duration, rate, amplitude, f0=args.f0, f1=args.f1, seed=args.seed)
    unknown = [n for n in args.start if n not in model.state_names]
    if unknown:
        raise UsageError(f"--start: {unknown[0]!r} is not a coordinate or velocity of {args.model}")
    x0 = [args.start.get(n, 0.0) for n in model.state_names]
    states = make_plant(model, ()).simulate(x0, t, u)
    peaks = {n: float(np.nanmax(np.abs(states[:, i] - x0[i]))) for i, n in ((0, model.unactuated.name),
                                                                            (2, model.actuated.name))}
    diverged = bool(np.isnan(states).any()) or any(v > 20 for v in peaks.values())
    told = ("the model's response diverges from this start: replay it in closed loop, or from where the plant "
            "rests (--start)" if diverged else
            "predicted excursion with the model file's values: " + ", ".join(f"|{n} - start| <= {v:.3g}"
                                                                            for n, v in peaks.items()))
    comment = (f"{args.excite} excitation of {model.physical_input} for {model.name}: amplitude {amplitude:g}, "
               f"{args.duration:g} s at {rate:g} Hz, " + (f"{args.f0:g} to " if args.excite == "chirp" else "up to ")
               + f"{args.f1:g} Hz\n{told}\nreplay it on the rig, log t, {model.physical_input} and the measured "
               f"signals, then: ibismc-synth identify {Path(args.model).name} RUN.csv --free ...")
    with staged_output(args.outdir, model.name, keep_existing=True) as folder:
        path = folder / f"excitation_{args.excite}.csv"
        write_atomic(path, excitation_csv(t, u, model.physical_input, comment))
    report.info(f"  {told}")
    report.info(f"wrote {Path(args.outdir) / model.name / path.name}")
    return 0


def run_identify(args: argparse.Namespace) -> int:
    """`ibismc-synth identify MODEL.yaml RUN.csv ... --free LIST`: fitted parameters, or --excite's signal.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
    """
    report = Progress(args.quiet)
    if args.excite:
        return _run_excite(args, report)
    if not args.runs:
        raise UsageError("give the logged runs (RUN.csv ...) to fit, or --excite to write a signal for the rig")
    if not args.free:
        raise UsageError("--free: name the parameters to fit, e.g. --free Dr,Dp,km")
    result = identify(args.model, args.runs, args.free, validate=args.validate, bounds=args.bounds,
                      stride=args.stride, substeps=args.substeps, holdout=args.holdout, max_iter=args.max_iter,
                      progress=report)
    command = " ".join(["ibismc-synth identify", Path(args.model).name, *(Path(r).name for r in args.runs),
                        "--free", ",".join(args.free), *(f"--validate {Path(v).name}" for v in args.validate)])
    with staged_output(args.outdir, result.model.name, keep_existing=True) as folder:
        write_identification(result, folder, command)
    for p in result.parameters:
        shown = interval_text(p.low, p.high) if p.low is not None and p.high is not None else "not determined alone"
        report.info(f"  {p.name} = {p.value:.6g} (95 % {shown}; datasheet {p.datasheet:.6g})")
    for c in result.combinations:
        report.info(f"  {c.combination.text} = {c.value:.6g} (95 % {interval_text(c.low, c.high)}): "
                    f"{', '.join(c.combination.parameters)} act together on {c.combination.where}")
    for f in (*result.validation, *result.estimation):
        fits = ", ".join(f"{n} {v:.1f} %" for n, v in f.fit.items())
        report.info(f"  fit ({'held out' if f.held_out else 'fitted'}) {f.segment.name}: {fits}")
    report.info(f"wrote {Path(args.outdir) / result.model.name / 'identified.yaml'}; next: ibismc-synth tune "
                f"{Path(args.outdir) / result.model.name / 'identified.yaml'}")
    return 0

"""`ibismc-synth`: the command line.

    ibismc-synth MODEL.yaml                    synthesize, write the code, simulate and report
    ibismc-synth simulate|tune|robustness|firmware MODEL.yaml
    ibismc-synth import MODEL.xml [-o FILE]   a MuJoCo MJCF planar two-joint chain -> a model file

The exit statuses and their meanings are ibismc_sym.core.errors.EXIT_MEANINGS.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Sequence

import numpy as np
from tqdm import tqdm

from ibismc_sym import controllers, targets
from ibismc_sym.analysis.linearization.summary import linearization_dict
from ibismc_sym.analysis.robustness_tests import robustness_tests
from ibismc_sym.analysis.tuning import tune
from ibismc_sym.codegen import write_code
from ibismc_sym.controllers.base import BACKENDS as CONTROLLER_BACKENDS
from ibismc_sym.controllers.nmpc import NMPC_VARIANTS
from ibismc_sym.core.errors import ExitStatus, IbismcError, ModelError, UsageError, exit_statuses_text
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.core.version import __version__
from ibismc_sym.model.importers.mjcf import import_mjcf
from ibismc_sym.pipeline import Terminated, run_pipeline, staged_output
from ibismc_sym.reports.robustness_report import robustness_summary, write_robustness_report
from ibismc_sym.reports.synthesis_report import write_synthesis
from ibismc_sym.reports.tune_report import write_tune_outputs
from ibismc_sym.simulation.metrics import unsettled_text
from ibismc_sym.synthesis.stages import synthesize_file

__all__ = ["main", "run", "run_firmware", "run_import", "run_tune", "run_robustness", "SUBCOMMANDS"]

BACKENDS = ("auto", *CONTROLLER_BACKENDS)


def _compare_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    known = controllers.BASELINE_NAMES
    unknown = [n for n in names if n not in known]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown baseline {unknown[0]!r} (choose from {', '.join(known)})")
    return names


EPILOG = f"Exit status: {exit_statuses_text()}; on any failure nothing is written."


def _parser(name: str | None, description: str, simulation: bool = False, epilog: str = "") -> argparse.ArgumentParser:
    """A command's parser with what every command takes: the model file, -o, -q, --version; with
    `simulation` also the simulation's --backend and --compare."""
    p = argparse.ArgumentParser(prog="ibismc-synth" + (f" {name}" if name else ""), description=description,
                                epilog=EPILOG + epilog)
    p.add_argument("model", help="model file (YAML), e.g. examples/cart_pendulum.yaml")
    p.add_argument("-o", "--outdir", default="generated",
                   help="output folder; results go to OUTDIR/<name>/ (default: ./generated)")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument("--version", action="version", version=f"ibismc-synth {__version__}")
    if simulation:
        p.add_argument("--backend", choices=BACKENDS, default="auto",
                       help="generated controller code the simulation runs (default: auto, the C where a "
                            "compiler works, else python); a named backend that cannot be built is an error")
        p.add_argument("--compare", type=_compare_list, default=controllers.DEFAULT_COMPARE, metavar="LIST",
                       help="baselines beside the IBISMC, comma separated, from "
                            f"{','.join(controllers.BASELINE_NAMES)} (default: "
                            f"{','.join(controllers.DEFAULT_COMPARE)}; '' for none; nmpc: IPOPT at 50 Hz, horizon 40, "
                            "each solve recorded; nmpc-rti: one SQP step a sample)")
    return p


def _main_parser() -> argparse.ArgumentParser:
    p = _parser(None, "Derive, certify and write the integral backstepping integral sliding mode "
                      "controller (IBISMC) of a 2-DOF underactuated model: synthesis.json, derivation.md, "
                      "C99, Python and CasADi code, then simulate it and write the report. "
                      "'ibismc-synth simulate MODEL.yaml' runs the simulation alone.", simulation=True)
    p.add_argument("--no-simulate", action="store_true", help="skip the closed-loop simulation and report")
    return p


def _simulate_parser() -> argparse.ArgumentParser:
    return _parser("simulate", "Simulate the closed loop of a model's IBISMC (synthesizing it first) beside "
                               "the baselines; write metrics.json, report.md and plots.", simulation=True)


class _Reporter:
    """Progress on stderr, one line per stage, with the time the previous stage took."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.start = time.perf_counter()

    def __call__(self, stage: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.start:6.2f} s] {stage} ...", file=sys.stderr, flush=True)

    def info(self, text: str) -> None:
        if not self.quiet:
            print(text, file=sys.stderr, flush=True)


def _settling_summary(m: dict) -> str:
    def num(v) -> str:
        return "-" if v is None else f"{v:.3g}"
    return (f", settling {num(m['p1']['settling_time'])} s (p1) / {num(m['p2']['settling_time'])} s (p2), "
            f"peak |u| {num(m['u']['max_abs'])}")


def _outcome(m: dict) -> str:
    """One line per controller: ok only when the run settled (or tracked), else what happened."""
    if m.get("tracking"):
        tr = m["tracking"]
        return (f"completed, tracking: RMS error {tr['rms_error']:.3g}, largest {tr['max_error']:.3g} "
                f"after {tr['after_s']:g} s")
    if m["stable"]:
        return "ok" + _settling_summary(m)
    return unsettled_text(m) or m["status"]


def run(args: argparse.Namespace, simulate_only: bool = False) -> int:
    """Run the pipeline for parsed arguments; the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of `main`.
    simulate_only : bool, optional
        The `simulate` subcommand (always simulates).

    Returns
    -------
    int
    """

    report = _Reporter(args.quiet)
    result = run_pipeline(args.model, args.outdir, backend=args.backend, compare=args.compare,
                          simulate=simulate_only or not args.no_simulate, progress=report,
                          show_bars=not args.quiet)
    synthesis = result.synthesis
    for r in synthesis.assumptions:
        report.info(f"  {r.id} {r.status}: {r.detail}")
    proved = sum(c.holds for c in synthesis.certificate)
    report.info(f"  certificate: {proved}/{len(synthesis.certificate)} identities hold")
    for name, lin in linearization_dict(synthesis).items():
        if "error" in lin:
            report.info(f"  linearization ({name}): {lin['error']}")
            continue
        tau = lin["slowest_time_constant_s"]
        report.info(f"  linearization ({name}): slowest time constant "
                    f"{'unbounded' if tau is None else f'{tau:.3g} s'}, smallest damping ratio "
                    f"{lin['smallest_damping_ratio']:.3g}")
        if lin.get("warning"):
            report.info(f"warning: {lin['warning']}")
    if result.metrics is not None:
        for name, m in result.metrics["controllers"].items():
            report.info(f"  {name}: {_outcome(m)}")
        rb = result.metrics["ibismc"]["robustness"]
        if rb.get("advice"):
            report.info(f"warning: IBISMC: the robustness condition kappa4 kappa5 >= sup |Delta db| does not hold "
                        f"along the run ({rb['kappa4_kappa5']:.3g} < {rb['sup_abs_delta_db_along_run']:.3g}); "
                        f"{rb['advice']}")
    report.info(f"wrote {result.folder}")
    return 0


def _synthesize(args: argparse.Namespace, report: "_Reporter"):
    """The model file of `args`, read and synthesized under one symbolic budget, with progress."""
    return synthesize_file(args.model, progress=report)


def _firmware_parser() -> argparse.ArgumentParser:
    p = _parser(
        "firmware", "Synthesize, then build every deployment target: lib<name>.a and a bare-metal Cortex-M4F "
                    "image running the closed loop on QEMU's mps2-an386 (processor in the loop), with firmware.md "
                    "(flash, RAM, stack and instructions per step), and <name>.fmu. Where the model declares its "
                    "sensors the library holds the estimator too, and a second image runs the loop with "
                    "<name>_step_measured (estimator and law), reported beside the law alone.",
        epilog=" A missing cross compiler or emulator names its Debian package.")
    for t in targets.TARGETS.values():
        for option in t.options:
            p.add_argument(f"--{option.name}", action="store_true", help=option.help)
    return p


def run_firmware(args: argparse.Namespace) -> int:
    """`ibismc-synth firmware MODEL.yaml [-o OUTDIR]`: every deployment target (ibismc_sym.targets) in turn.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
    """
    report = _Reporter(args.quiet)
    for t in targets.TARGETS.values():  # before the synthesis: a missing tool is told at once
        t.check_tools()
    synthesis = _synthesize(args, report)
    options = vars(args)
    for t in targets.TARGETS.values():
        t.check(synthesis, options)
    with staged_output(args.outdir, synthesis.model.name) as folder:
        write_synthesis(synthesis, folder.parent)
        write_code(synthesis, folder)
        for t in targets.TARGETS.values():
            report(t.progress)
            outcome = t.build(synthesis, folder, options)
            for text in outcome.warnings:
                print(f"warning: {text}", file=sys.stderr)
            for line in outcome.summary:
                report.info(line)
    report.info(f"wrote {Path(args.outdir) / synthesis.model.name}")
    return 0


def _tune_parser() -> argparse.ArgumentParser:
    p = _parser(
        "tune", "Search the gains of a model's IBISMC on its scenarios (starts, parameter error, rates, "
                    "disturbances, noise: the model file's `scenarios` section or its defaults), ranked by the "
                    "share that settle, worst and median settling time, ITAE, the margin from the singular law "
                    "and effort. Writes OUTDIR/<name>/tuned.yaml (the model file with only the gains changed) "
                    "and tune.md with a before/after table and a convergence plot.")
    p.add_argument("--budget", type=float, default=240.0, metavar="SECONDS",
                   help="wall-time budget of the search (default 240 s), kept within 10%%")
    p.add_argument("--seed", type=int, default=0, help="seed of the search (default 0)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed scheduler (tcp://host:port)")
    p.add_argument("--low-noise", action="store_true",
                   help="rank first that the law amplifies sensor noise no more than the LQR baseline "
                        "(its gains on the estimated velocities), then robustness as usual")
    return p


def run_tune(args: argparse.Namespace) -> int:
    """`ibismc-synth tune MODEL.yaml`: the robust gain search.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
    """

    if not args.budget > 0:
        raise UsageError("--budget must be a positive number of seconds")
    report = _Reporter(args.quiet)
    synthesis = _synthesize(args, report)
    report(f"tuning (budget {args.budget:g} s, seed {args.seed}{', low noise' if args.low_noise else ''})")
    bar = _tune_bar(args.budget, args.quiet)
    try:
        result = tune(synthesis, budget_s=args.budget, seed=args.seed, scheduler=args.scheduler,
                      progress=bar.update if bar else None, low_noise=args.low_noise)
    finally:
        if bar:
            bar.close()
    with staged_output(args.outdir, synthesis.model.name, keep_existing=True) as folder:
        write_tune_outputs(synthesis, result, folder, args)
    a, b = result.before, result.after
    report.info(f"  before: {100 * a['settled']:.0f} % settled, worst settling {a['worst_settle']:.2f} s; "
                f"after: {100 * b['settled']:.0f} % settled, worst settling {b['worst_settle']:.2f} s, "
                f"TV(u) {b['tv']:.3g} ({result.evaluations} gain sets on {result.n_scenarios} scenarios, "
                f"{result.wall_s:.0f} s)")
    report.info(f"  {result.message}")
    for text in result.warnings:
        print(f"warning: {text}", file=sys.stderr)
    report.info(f"wrote {Path(args.outdir) / synthesis.model.name / 'tuned.yaml'}")
    return 0


class _TuneBar:
    """Progress of the search: a tqdm bar over the budget on a terminal, else a line every 30 s;
    the best so far in plain units."""

    def __init__(self, budget: float):
        self.bar = None
        self.last = -math.inf
        if sys.stderr.isatty():
            self.bar = tqdm(total=round(budget), unit="s", desc="tuning", leave=False, file=sys.stderr)

    def update(self, best: dict) -> None:
        text = (f"best so far: objective {best['J']:.5g}, settled {100 * best['settled']:.0f}%, worst settling "
                f"{best['worst_settle']:.2f} s, TV(u) {best['tv']:.3g}, {best['evaluations']} gain sets")
        if self.bar is not None:
            self.bar.n = min(self.bar.total, round(best["elapsed_s"]))
            self.bar.set_postfix_str(text, refresh=True)
        elif best["elapsed_s"] - self.last >= 30.0:
            self.last = best["elapsed_s"]
            print(f"  [{best['elapsed_s']:5.0f} s] {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _tune_bar(budget: float, quiet: bool) -> _TuneBar | None:
    return None if quiet else _TuneBar(budget)


def _robustness_parser() -> argparse.ArgumentParser:
    p = _parser(
        "robustness", "Judge a model's IBISMC beside LQR: a region-of-attraction map over the (p1_0, p2_0) box, a "
                    "Monte Carlo of parameter errors, a sweep of controller rates and measurement noise with a "
                    "velocity estimator. Writes robustness.md, robustness.json and the plots into OUTDIR/<name>/.")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed scheduler (tcp://host:port)")
    p.add_argument("--quick", action="store_true", help="smaller grids (for a first look)")
    p.add_argument("--compare", type=_nmpc_list, default=(), metavar="LIST",
                   help="NMPC variants beside the IBISMC and the LQR, from nmpc,nmpc-rti (default none: an NMPC "
                        "solves an NLP every sample; it runs on a subgrid and ten parameter draws)")
    return p


def _nmpc_list(text: str) -> tuple[str, ...]:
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

    report = _Reporter(args.quiet)
    synthesis = _synthesize(args, report)
    report("simulating the robustness scenarios")
    with staged_output(args.outdir, synthesis.model.name, keep_existing=True) as folder:
        result = robustness_tests(synthesis, scheduler=args.scheduler, quick=args.quick, progress=not args.quiet,
                                  nmpc=args.compare)
        write_robustness_report(synthesis, result, folder)
    for line in robustness_summary(result):
        report.info(f"  {line}")
    report.info(f"wrote {Path(args.outdir) / synthesis.model.name / 'robustness.md'}")
    return 0


def _import_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="ibismc-synth import", epilog=EPILOG.replace("; on any failure nothing is written", "") +
        " Without MuJoCo (pip install 'ibismc-sym[mujoco]') the command exits 5.",
        description="Read a MuJoCo MJCF model of a planar chain of two joints (slide or hinge) with one actuator "
                    "and write a commented model file in the `mechanics` form: the energies from MuJoCo's compiled "
                    "masses, centres of mass, inertias, joint axes, damping, armature and stiffness, the "
                    "actuator's gear as the input's generalized force and its control range as input.limit, "
                    "the joints' ranges as the domain, and a scenarios section.")
    p.add_argument("model", help="MJCF file (XML), e.g. examples/mujoco/cart_pole.xml")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="the model file to write (default: <model name>.yaml in the current folder; - for stdout)")
    p.add_argument("--unactuated", metavar="JOINT", help="the MJCF joint that is p1 (default: see --actuated)")
    p.add_argument("--actuated", metavar="JOINT",
                   help="the MJCF joint that is p2 (default: the actuator's joint, unless only the other way round "
                        "is in the method's class, as for a cart-pole)")
    p.add_argument("--actuator", metavar="NAME",
                   help="the MJCF actuator that is the input (needed if there are several)")
    p.add_argument("--name", help="the model's name (default: the MJCF's model name)")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument("--version", action="version", version=f"ibismc-synth {__version__}")
    return p


def run_import(args: argparse.Namespace) -> int:
    """`ibismc-synth import MODEL.xml`: a MuJoCo MJCF model -> a `mechanics`-form model file.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    int
    """
    report = _Reporter(args.quiet)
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


SUBCOMMANDS = {
    "import": (_import_parser, run_import),
    "simulate": (_simulate_parser, lambda args: run(args, simulate_only=True)),
    "firmware": (_firmware_parser, run_firmware),
    "tune": (_tune_parser, run_tune),
    "robustness": (_robustness_parser, run_robustness),
}


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: sys.argv[1:]).

    Returns
    -------
    int
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in SUBCOMMANDS:
        make_parser, command = SUBCOMMANDS[argv[0]]
        args = make_parser().parse_args(argv[1:])
    else:
        args = _main_parser().parse_args(argv)
        command = run
    try:
        with warnings.catch_warnings():
            if args.quiet:
                warnings.simplefilter("ignore")
            with np.errstate(all="ignore") if args.quiet else contextlib.nullcontext():
                return command(args)
    except ModelError as err:
        for problem in err.problems:
            print(problem, file=sys.stderr)
        return err.exit_status
    except IbismcError as err:
        for line in str(err).splitlines():
            print(f"{args.model}: {line}", file=sys.stderr)
        return err.exit_status
    except Terminated:
        print("terminated: nothing was written", file=sys.stderr)
        return ExitStatus.TERMINATED
    except KeyboardInterrupt:
        print("interrupted: nothing was written", file=sys.stderr)
        return ExitStatus.INTERRUPTED
    except OSError as err:
        where = f" ({err.filename})" if getattr(err, "filename", None) else ""
        print(f"ibismc-synth: cannot write the results{where}: {err.strerror or err}", file=sys.stderr)
        return ExitStatus.FILESYSTEM
    except Exception as err:  # noqa: BLE001 -- an internal error is reported, not dumped
        print(f"ibismc-synth: internal error: {type(err).__name__}: {err}\n"
              "please report this with the model file", file=sys.stderr)
        return ExitStatus.INTERNAL


if __name__ == "__main__":
    sys.exit(main())

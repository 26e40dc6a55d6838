"""`ibismc-synth`: the command line.

    ibismc-synth MODEL.yaml                    synthesize, write the code, simulate and report
    ibismc-synth COMMAND ARGUMENTS             a command of COMMANDS (simulate, tune, robustness, firmware,
                                               import, identify); `ibismc-synth --help` lists them

A command is one entry of `COMMANDS`: its name, the one line `ibismc-synth --help` lists, its
description, what it writes, its own options and the function that runs it; every command's help
is built from its entry the same way. The exit statuses and their meanings are
ibismc_sym.core.errors.EXIT_MEANINGS, shown as a table by every --help.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
import textwrap
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, NoReturn, Sequence

import numpy as np

from ibismc_sym import controllers
from ibismc_sym.analysis.linearization.summary import linearization_dict, sampled_dict
from ibismc_sym.controllers.base import BACKENDS as CONTROLLER_BACKENDS
from ibismc_sym.core.errors import ExitStatus, IbismcError, ModelError, exit_statuses_table
from ibismc_sym.core.version import __version__
from ibismc_sym.model.names import closest
from ibismc_sym.pipeline import Terminated, run_pipeline
from ibismc_sym.reports.console import Progress, TuneProgress, outcome_line, tune_progress
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["main", "run", "run_firmware", "run_import", "run_tune", "run_robustness", "run_identify", "Command",
           "COMMANDS", "SUBCOMMANDS", "MODEL_SUFFIXES"]

BACKENDS = ("auto", *CONTROLLER_BACKENDS)
TUNE_DESCRIPTION = (
    "Search the gains of the model's IBISMC on its scenarios (starts, parameter error, rates, disturbances, "
    "noise: the model file's `scenarios` section or its defaults), ranked by the share that settle, worst "
    "and median settling time, ITAE, the margin from the singular law and effort; with --objective roa, by the "
    "share of a grid of starts over the scenario box that settle on the nominal plant and on each parameter "
    "draw (the region of attraction, under the input limit), beside LQR's share of the same grid.")
IDENTIFY_DESCRIPTION = (
    "Fit a model file's parameters to logged runs (CSV: time, the physical input, the measured signals named as in "
    "the model file): the model's own dynamics by multiple shooting and IPOPT, 95 % confidence intervals, the "
    "parameters or combinations the runs cannot separate, the fit on held-out runs (NRMSE %, measured against "
    "simulated). With --excite, it writes a chirp or PRBS to replay on the rig instead.")
IDENTIFY_WRITES = ("identified.yaml (the model file with the fitted values and scenarios.uncertainty from the "
                   "intervals), identify.md, identify.json and plots into OUTDIR/<name>/; with --excite, "
                   "excitation_KIND.csv there.")
MODEL_SUFFIXES = (".yaml", ".yml")  # what a model file is named: anything else is a command or a mistake
_Reporter, _TuneBar, _tune_bar = Progress, TuneProgress, tune_progress  # their names before they moved


def _compare_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    known = controllers.BASELINE_NAMES
    unknown = [n for n in names if n not in known]
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown baseline {unknown[0]!r} (choose from {', '.join(known)})")
    return names


@dataclass(frozen=True)
class Command:
    """One command of `ibismc-synth`, from which its help and its parser are built.

    Parameters
    ----------
    name : str
        What the user types: ``ibismc-synth NAME MODEL.yaml``.
    summary : str
        The one line `ibismc-synth --help` lists, and the first line of its own help.
    description : str
        What it does, in a paragraph.
    writes : str
        What it writes, and where.
    run : callable
        Runs the parsed arguments, returns the exit status.
    options : callable, optional
        Adds the command's own options to its parser.
    takes : str, optional
        The positional argument's metavar and help, "METAVAR: help".
    outdir : bool, optional
        It takes ``-o OUTDIR`` (results go to OUTDIR/<name>/).
    """

    name: str
    summary: str
    description: str
    writes: str
    run: Callable[[argparse.Namespace], int]
    options: Callable[[argparse.ArgumentParser], None] = lambda parser: None
    takes: str = "MODEL.yaml: the model file (YAML), e.g. examples/cart_pendulum.yaml"
    outdir: bool = True


class _Parser(argparse.ArgumentParser):
    """argparse with "did you mean" for a mistyped option."""

    def error(self, message: str) -> NoReturn:
        if message.startswith("unrecognized arguments:"):
            known = [o for a in self._actions for o in a.option_strings]
            message += "".join(closest(w.split("=")[0], known) for w in message.split(":", 1)[1].split()
                               if w.startswith("--"))
        super().error(message)


def _paragraphs(*texts: str) -> str:
    return "\n\n".join(textwrap.fill(" ".join(t.split()), 80) for t in texts if t)


def _parser(c: Command, prog: str) -> argparse.ArgumentParser:
    """A command's parser: the same order and the same words for every command."""
    metavar, what = c.takes.split(": ", 1)
    p = _Parser(prog=prog, formatter_class=argparse.RawDescriptionHelpFormatter,
                description=_paragraphs(f"{prog}: {c.summary}.", c.description, f"Writes {c.writes}"),
                epilog="exit statuses:\n" + exit_statuses_table() + "\non any failure nothing is written.")
    p.add_argument("model", metavar=metavar, help=what)
    if c.outdir:
        p.add_argument("-o", "--outdir", default="generated",
                       help="output folder; results go to OUTDIR/<name>/ (default: ./generated)")
    c.options(p)
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument("--version", action="version", version=f"ibismc-synth {__version__}")
    return p


def _simulation_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=BACKENDS, default="auto",
                   help="generated controller code the simulation runs (default: auto, the C where a "
                        "compiler works, else python); a named backend that cannot be built is an error")
    p.add_argument("--compare", type=_compare_list, default=controllers.DEFAULT_COMPARE, metavar="LIST",
                   help="baselines beside the IBISMC, comma separated, from "
                        f"{','.join(controllers.BASELINE_NAMES)} (default: "
                        f"{','.join(controllers.DEFAULT_COMPARE)}; '' for none; nmpc: IPOPT at 50 Hz, horizon 40, "
                        "each solve recorded; nmpc-rti: one SQP step a sample)")


def _main_options(p: argparse.ArgumentParser) -> None:
    _simulation_options(p)
    p.add_argument("--no-simulate", action="store_true", help="skip the closed-loop simulation and report")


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

    report = Progress(args.quiet)
    result = run_pipeline(args.model, args.outdir, backend=args.backend, compare=args.compare,
                          simulate=simulate_only or not args.no_simulate, progress=report,
                          show_bars=not args.quiet)
    synthesis = result.synthesis
    for r in synthesis.assumptions:
        report.info(f"  {r.id} {r.status}: {r.detail}")
    if synthesis.gain_proposal is not None:  # where the structure could not take the LQR's poles as they are
        for note in synthesis.gain_proposal.notes:
            report.info(f"  gains proposed: {note}")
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
    sampled = sampled_dict(synthesis)
    if "error" not in sampled and sampled["ibismc"]["largest_stable_period_s"] is not None:
        longest = sampled["ibismc"]["largest_stable_period_s"]
        report.info(f"  sampled loop at rest: stable at every period below {longest:.4g} s "
                    f"(the model's is {sampled['model_period_s']:g} s)")
    if sampled.get("warning"):
        report.info(f"warning: {sampled['warning']}")
    if result.metrics is not None:
        for name, m in result.metrics["controllers"].items():
            report.info(f"  {name}: {outcome_line(m, result.metrics['settings'].get('names'))}")
        _found_domain_note(synthesis, result.metrics["controllers"], report)
        rb = result.metrics["ibismc"]["robustness"]
        if rb.get("advice"):
            report.info(f"warning: IBISMC: the robustness condition kappa4 kappa5 >= sup |Delta db| does not hold "
                        f"along the run ({rb['kappa4_kappa5']:.3g} < {rb['sup_abs_delta_db_along_run']:.3g}); "
                        f"{rb['advice']}")
    report.info(f"wrote {result.folder}")
    return 0


def _found_domain_note(synthesis: Synthesis, controllers: dict[str, Any], report: Progress) -> None:
    """Where a run left an interval the file does not give (the tool found it where the assumptions
    hold), say so: a free-turning wheel's angle, say, needs its range from the file."""
    found = [n for n in synthesis.domain.limits if n not in synthesis.model.domain]
    for coordinate in found:
        if any(m.get("status") == "left_domain" and str(m.get("message", "")).startswith(f"{coordinate} = ")
               for m in controllers.values()):
            report.info(f"note: the file gives no domain for {coordinate}; the tool's is {synthesis.domain.note}. "
                        f"Give `domain: {{{coordinate}: [low, high]}}` where the rig and the assumptions allow "
                        "(docs/model-file.md)")


def _deferred(reference: str) -> Callable[..., Any]:
    """The function ``module:name`` of a command's own module, imported when it is first called: each
    command's imports (identification, tuning, the robustness sweeps, MuJoCo, the targets) are paid
    by that command, not by every run of `ibismc-synth`."""
    module, name = reference.split(":")

    def call(*args: Any) -> Any:
        return getattr(importlib.import_module(f"ibismc_sym.cli.{module}"), name)(*args)
    call.__name__ = call.__qualname__ = name
    return call


# What the command modules define, by the names the package gave them before they had modules of their own.
_MOVED = {"run_tune": "tune_command", "run_identify": "identify_command", "run_firmware": "firmware_command",
          "run_robustness": "robustness_command", "run_import": "import_command", "_nmpc_list": "robustness_command"}


def __getattr__(name: str) -> Any:
    """A command module's function by its former name here (`_MOVED`), imported on first use."""
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"ibismc_sym.cli.{_MOVED[name]}")
    return getattr(module, name.lstrip("_"))


# The first form, `ibismc-synth MODEL.yaml`: the whole pipeline.
MAIN = Command(
    "", "synthesize, write the code, simulate and report",
    "Derive, certify and write the integral backstepping integral sliding mode controller (IBISMC) of a 2-DOF "
    "underactuated model (regular form, assumptions, design, certificate), generate its C99, Python and CasADi "
    "code, then simulate the closed loop beside the baselines.",
    "synthesis.json, derivation.md, the code, metrics.json, report.md and the plots into OUTDIR/<name>/.",
    run, _main_options)

# Every command: one entry each. `ibismc-synth --help` lists them in this order.
COMMANDS: dict[str, Command] = {c.name: c for c in (
    Command("simulate", "simulate the closed loop beside the baselines and report",
            "Synthesize the model's IBISMC as the first form does, then always simulate it beside the baselines.",
            "everything the first form writes, the simulation's metrics.json, report.md and plots included, into "
            "OUTDIR/<name>/.", lambda args: run(args, simulate_only=True), _simulation_options),
    Command("tune", "search the gains on the model's scenarios",
            TUNE_DESCRIPTION,
            "tuned.yaml (the model file with only the gains changed), tune.md with a before/after table and a "
            "convergence plot, and tune.json into OUTDIR/<name>/.", _deferred("tune_command:run_tune"),
            _deferred("tune_command:tune_options")),
    Command("robustness", "judge the controller beside LQR: region of attraction, parameter errors, rates, noise",
            "Judge the model's IBISMC beside LQR: a region-of-attraction map over the (p1_0, p2_0) box, a Monte "
            "Carlo of parameter errors, a sweep of controller rates and measurement noise with a velocity estimator.",
            "robustness.md, robustness.json and the plots into OUTDIR/<name>/.",
            _deferred("robustness_command:run_robustness"), _deferred("robustness_command:robustness_options")),
    Command("firmware", "build every deployment target: the Cortex-M4F image on QEMU, the FMU",
            "Synthesize, then build lib<name>.a and a bare-metal Cortex-M4F image running the closed loop on QEMU's "
            "mps2-an386 (processor in the loop), and <name>.fmu. Where the model declares its sensors the library "
            "holds the estimator too, and a second image runs the loop with <name>_step_measured (estimator and "
            "law), reported beside the law alone. A missing cross compiler or emulator names its Debian package.",
            "firmware.md (flash, RAM, stack and instructions per step), the images and <name>.fmu into "
            "OUTDIR/<name>/.", _deferred("firmware_command:run_firmware"),
            _deferred("firmware_command:firmware_options")),
    Command("import", "read a MuJoCo MJCF two-joint chain into a model file",
            "Read a MuJoCo MJCF model of a chain of two joints (slides or hinges, the hinges' axes in any "
            "direction) with one actuator: the energies from MuJoCo's compiled masses, centres of mass, full "
            "inertias, joint axes, damping, armature and stiffness, the actuator's gear as the input's generalized "
            "force and its control range as input.limit, the coordinates from the equilibrium nearest qpos = 0, "
            "the joints' ranges as the domain, and a scenarios section; checked against MuJoCo's accelerations "
            "before it is written (docs/mjcf.md). Without MuJoCo (pip install 'ibismc-sym[mujoco]') the command "
            "exits 5.",
            "a commented model file in the `mechanics` form: FILE, or <model name>.yaml in the current folder.",
            _deferred("import_command:run_import"), _deferred("import_command:import_options"),
            takes="MODEL.xml: the MJCF file (XML), e.g. examples/mujoco/cart_pole.xml", outdir=False),
    Command("identify", "fit the model file's parameters to logged runs", IDENTIFY_DESCRIPTION, IDENTIFY_WRITES,
            _deferred("identify_command:run_identify"), _deferred("identify_command:identify_options")),
)}
SUBCOMMANDS = COMMANDS  # the name before 0.2


def _main_parser() -> argparse.ArgumentParser:
    p = _parser(MAIN, "ibismc-synth")
    p.usage = "ibismc-synth MODEL.yaml [options]\n       ibismc-synth COMMAND ... (ibismc-synth COMMAND --help)"
    width = max(len(n) for n in COMMANDS) + 2
    listing = "\n".join(f"  {'MODEL.yaml':<{width}}{MAIN.summary}" if not n else f"  {n:<{width}}{c.summary}"
                        for n, c in {"": MAIN, **COMMANDS}.items())
    p.description = f"{p.description}\n\ncommands:\n{listing}"
    return p


def _not_a_command(word: str) -> str | None:
    """What is wrong with a first argument that is neither a command nor named like a model file."""
    if word.startswith("-") or Path(word).suffix.lower() in MODEL_SUFFIXES:
        return None
    hint = closest(word, COMMANDS)
    if hint:
        return f"unknown command {word!r}{hint}"
    return (f"{word!r} is neither a command ({', '.join(COMMANDS)}) nor a model file (YAML, named "
            f"*{' or *'.join(MODEL_SUFFIXES)})")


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
    if argv and argv[0] in COMMANDS:
        c = COMMANDS[argv[0]]
        args = _parser(c, f"ibismc-synth {c.name}").parse_args(argv[1:])
    else:
        parser = _main_parser()
        wrong = _not_a_command(argv[0]) if argv else None
        if wrong:
            parser.error(wrong)
        c = MAIN
        args = parser.parse_args(argv)
    command = c.run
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
        for line in str(err).splitlines():  # a message that names the file already is not named twice
            print(line if line.startswith(f"{args.model}:") else f"{args.model}: {line}", file=sys.stderr)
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


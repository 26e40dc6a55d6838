"""The whole job on one model file: synthesis, code, simulation and reports, written atomically.

    result = run_pipeline("examples/cart_pendulum.yaml", "generated")

builds everything in a staging folder beside OUTDIR/<name> and moves it into
place only when every stage succeeded: on any failure, SIGINT or SIGTERM
nothing new is left, and a previous good result stays whole.  Files whose
content did not change keep their timestamps, so a firmware build does not
rebuild them.

The jobs that compute and then write are composed here, above both layers:
`simulate_and_report` (the closed-loop runs of ibismc_sym.analysis, the simulation report
of ibismc_sym.reports) and `firmware` (the processor-in-the-loop run of
ibismc_sym.targets.firmware, then firmware.md).
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Mapping, Sequence

from ibismc_sym import controllers
from ibismc_sym.analysis.closed_loop_runs import closed_loop_runs
from ibismc_sym.analysis.swing_up_study import SwingUpStudy, swing_up_study
from ibismc_sym.codegen import write_code
from ibismc_sym.reports.simulation_report import write_simulation_report
from ibismc_sym.reports.swing_up_report import write_swing_up
from ibismc_sym.reports.synthesis_report import write_synthesis
from ibismc_sym.synthesis.stages import Synthesis, synthesize_file
from ibismc_sym.targets.firmware import firmware

__all__ = ["PipelineResult", "run_pipeline", "simulate_and_report", "firmware", "staged_output", "Progress",
           "Terminated"]

Progress = Callable[[str], None]


@dataclass
class PipelineResult:
    """What a run produced.

    Parameters
    ----------
    synthesis : Synthesis
    folder : pathlib.Path
        OUTDIR/<name>, in place.
    metrics : dict or None
        The simulation's metrics.json, when the simulation ran.
    files : list of pathlib.Path
        Everything written, relative to `folder`.
    """

    synthesis: Synthesis
    folder: Path
    metrics: dict | None = None
    files: list[Path] = field(default_factory=list)


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that the staging folder is removed."""


@contextmanager
def _signals_as_exceptions() -> Iterator[list]:
    """SIGTERM as Terminated, SIGINT as KeyboardInterrupt, each also recorded in the list yielded.

    A library's bare ``except:`` (sympy has some) can swallow the exception a signal raises;
    the record lets the caller raise it again before anything is committed.
    """
    received: list = []

    def on_term(signum, frame):  # noqa: ARG001 -- the signal handler's signature
        received.append(Terminated)
        raise Terminated()

    def on_int(signum, frame):  # noqa: ARG001
        received.append(KeyboardInterrupt)
        raise KeyboardInterrupt()
    try:
        previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, on_term),
                    signal.SIGINT: signal.signal(signal.SIGINT, on_int)}
    except ValueError:  # not the main thread: leave the signals alone
        yield received
        return
    try:
        yield received
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _keep_timestamps(new: Path, old: Path) -> None:
    for path in new.rglob("*"):
        before = old / path.relative_to(new)
        if path.is_file() and before.is_file() and before.read_bytes() == path.read_bytes():
            st = before.stat()
            os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))


def _replace(staged: Path, target: Path) -> None:
    """Move `staged` to `target`; an existing target is moved aside first and removed after."""
    if not target.exists():
        os.replace(staged, target)
        return
    aside = target.with_name(f".{target.name}.old-{uuid.uuid4().hex[:8]}")
    os.replace(target, aside)
    try:
        os.replace(staged, target)
    except BaseException:
        os.replace(aside, target)
        raise
    shutil.rmtree(aside, ignore_errors=True)


@contextmanager
def staged_output(outdir: str | os.PathLike, name: str, keep_existing: bool = False,
                  model_path: str | os.PathLike | None = None) -> Iterator[Path]:
    """A fresh folder to write OUTDIR/<name> into; moved into place when the block succeeds.

    Parameters
    ----------
    outdir : path
        OUTDIR (created if absent).
    name : str
        The model's name.
    keep_existing : bool, optional
        Start from a copy of the existing OUTDIR/<name> (a command that adds files to a result).
    model_path : path, optional
        The model file the run reads. Where it lies inside OUTDIR/<name> (a tuned.yaml or an
        identified.yaml run again), it is carried into the new folder: replacing the folder never
        deletes the run's own input.

    Yields
    ------
    pathlib.Path
        The staging folder for <name>'s files.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    root = Path(tempfile.mkdtemp(prefix=f".{name}.staging-", dir=outdir))
    staged = root / name
    target = outdir / name
    if keep_existing and target.is_dir():
        shutil.copytree(target, staged, symlinks=True)
    else:
        staged.mkdir()
    try:
        with _signals_as_exceptions() as received:
            yield staged
            if received:  # interrupted, and the exception was swallowed on the way
                raise received[0]()
            _carry_model(model_path, target, staged)
            if target.is_dir():
                _keep_timestamps(staged, target)
            _replace(staged, target)
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _carry_model(model_path: str | os.PathLike | None, target: Path, staged: Path) -> None:
    """Copy the run's model file into the staged folder where it lies inside the folder replaced."""
    if model_path is None or not target.is_dir():
        return
    model = Path(model_path).resolve()
    if not model.is_file() or not model.is_relative_to(target.resolve()):
        return
    kept = staged / model.relative_to(target.resolve())
    if not kept.exists():
        kept.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(model, kept)


def simulate_and_report(synthesis: Synthesis, folder: str | os.PathLike, backend: str = "python",
                        compare: Sequence[str] = controllers.DEFAULT_COMPARE,
                        gains_override: Mapping[str, float] | None = None, progress: bool = True,
                        swing_up: SwingUpStudy | None = None) -> dict:
    """Run IBISMC (and the baselines), write metrics.json, report.md and PNG plots into folder.

    Parameters
    ----------
    synthesis : Synthesis
    folder : path
        OUTDIR/<name> (created when missing).
    backend : str, optional
        The generated code the IBISMC runs (ibismc_sym.controllers.ibismc.BACKENDS or "auto").
    compare : sequence of str, optional
        Baselines beside it ("sosmc", "lqr", an NMPC variant).
    gains_override : mapping, optional
        Gains (and other parameters) that replace the model file's.
    progress : bool, optional
        tqdm bars for long runs.
    swing_up : SwingUpStudy, optional
        The swing-up's study (a model with `design.swing_up`): report.md shows it.

    Returns
    -------
    dict
        The content of metrics.json.
    """
    runs = closed_loop_runs(synthesis, Path(folder), backend=backend, compare=compare,
                            gains_override=gains_override, progress=progress)
    return write_simulation_report(synthesis, runs, Path(folder), swing_up=swing_up)


def run_pipeline(model_path: str | os.PathLike, outdir: str | os.PathLike = "generated", *,
                 backend: str = "auto", compare: Sequence[str] = controllers.DEFAULT_COMPARE, simulate: bool = True,
                 progress: Progress | None = None, show_bars: bool = False) -> PipelineResult:
    """Load, synthesize, write the code, simulate and report one model; write atomically.

    Parameters
    ----------
    model_path : path
        The model file.
    outdir : path, optional
        Results go to OUTDIR/<name>/.
    backend : {"auto", "python", "c", "casadi"}, optional
        The generated code the simulation runs ("auto": C where a compiler works).
    compare : sequence of str, optional
        Baselines beside the IBISMC ("sosmc", "lqr").
    simulate : bool, optional
        Run the closed-loop simulation and write its report.
    progress : callable, optional
        Called with the name of each stage as it starts.
    show_bars : bool, optional
        tqdm bars for long simulations (on a terminal).

    Returns
    -------
    PipelineResult

    Raises
    ------
    IbismcError
        A located problem of the model, the method or the code (see ibismc_sym.core.errors).
    """
    def stage(text: str) -> None:
        if progress is not None:
            progress(text)

    # reading the model and the symbolic stages share one budget (ibismc_sym.core.budget)
    synthesis = synthesize_file(str(model_path), progress=progress)
    model = synthesis.model
    metrics = None
    with staged_output(outdir, model.name, model_path=model.path) as folder:
        stage("writing synthesis")
        write_synthesis(synthesis, folder.parent)
        stage("generating code")
        write_code(synthesis, folder)
        study = None
        if model.swing_up is not None:
            stage("swing-up: measuring the hand-over region" + (", running from hanging" if simulate else ""))
            study = swing_up_study(synthesis, simulate=simulate, backend=backend)
            write_swing_up(study, folder)
        if simulate:
            stage(f"simulating ({backend} backend)")
            metrics = simulate_and_report(synthesis, folder, backend=backend, compare=compare, progress=show_bars,
                                          swing_up=study)
        files = sorted(p.relative_to(folder) for p in folder.rglob("*") if p.is_file())
    return PipelineResult(synthesis, Path(outdir) / model.name, metrics, files)

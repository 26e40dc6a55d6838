"""What a deployment target is: where the generated controller goes after the host.

A target (the firmware image on an emulated Cortex-M4F, the FMI 2.0 unit, and what comes next: a
ROS 2 controller plugin, a Simulink S-function) is declared once, as a `Target`, by the module
that builds it; the registry (`ibismc_sym.targets`) finds them and `ibismc-synth firmware` runs
each in turn on the generated code, with the options each declares.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["TargetOption", "TargetOutcome", "Target"]


@dataclass(frozen=True)
class TargetOption:
    """A switch of the command that builds the targets (``--measured``).

    Parameters
    ----------
    name : str
        Its name: the option ``--<name>`` and the key of the options mapping a build receives.
    help : str
        Its line in ``--help``.
    """

    name: str
    help: str


@dataclass(frozen=True)
class TargetOutcome:
    """What a target's build wrote and what it has to say.

    Parameters
    ----------
    files : tuple of Path
        The files it wrote into OUTDIR/<name>.
    summary : tuple of str
        Lines for the command's progress (its figures).
    warnings : tuple of str
        What the build warns of (printed even with -q).
    """

    files: tuple[Path, ...]
    summary: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class Target:
    """One deployment target, declared once by the module that builds it.

    Parameters
    ----------
    name : str
        Its name.
    rank : int
        Its place in the build's order, lowest first.
    progress : str
        What the command says while it builds.
    check_tools : callable
        () -> None, raising the tool's error (with its Debian package) where a tool is missing:
        run before the synthesis, so a missing tool is told at once.
    check : callable
        (synthesis, options) -> None, raising a UsageError where the options do not fit the model.
    build : callable
        (synthesis, folder, options) -> TargetOutcome, on OUTDIR/<name> with the generated code in it.
    options : tuple of TargetOption, optional
    """

    name: str
    rank: int
    progress: str
    check_tools: Callable[[], Any]
    check: Callable[[Synthesis, Mapping[str, Any]], None]
    build: Callable[[Synthesis, Path, Mapping[str, Any]], TargetOutcome]
    options: tuple[TargetOption, ...] = ()

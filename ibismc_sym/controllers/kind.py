"""What a controller kind is: its name, how it is shown, how it is built, and where it runs.

Every kind a loop can run (the IBISMC, each baseline, each NMPC variant) is declared once, as a
`ControllerKind`, in the module that builds it; the registry (`ibismc_sym.controllers`) finds
them, and the command line's choices, the simulation report's rows and plots, the batch engine
and the robustness report read it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from ibismc_sym.controllers.base import Controller
from ibismc_sym.core.interface import Field

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["GeneratedCode", "ControllerKind", "Make"]

# (synthesis, backend, workdir, params, single) -> a controller (ibismc_sym.controllers.make_controller)
Make = Callable[..., Controller]


@dataclass(frozen=True)
class GeneratedCode:
    """A controller's generated code as the batch engine compiles it.

    Parameters
    ----------
    prefix : str
        The C prefix of its symbols.
    param_fields : tuple of Field
        Its parameter struct, in order.
    param_defaults : tuple of float
        The flat defaults, in struct order.
    c_files : mapping of str to bytes
        ``<prefix>.c`` and ``<prefix>.h``.
    python : str
        Its numpy module's text.
    """

    prefix: str
    param_fields: tuple[Field, ...]
    param_defaults: tuple[float, ...]
    c_files: Mapping[str, bytes]
    python: str


@dataclass(frozen=True)
class ControllerKind:
    """One controller kind, declared once in the module that builds it.

    Parameters
    ----------
    name : str
        Its name on the command line (``--compare lqr``) and in every output.
    rank : int
        Its place among the kinds (report rows, plots), lowest first.
    title : str
        Its name in a report's table.
    label : str
        Its name in a plot's legend.
    style : mapping of str to object
        Its matplotlib line style.
    make : callable
        (synthesis, backend, workdir, params, single) -> the controller.
    engine_code : callable, optional
        synthesis -> its `GeneratedCode`, where the batch engine runs it (None: it runs only in
        the closed loop, or on an engine of its own).
    details : callable, optional
        (synthesis, controller, t, q) -> what metrics.json records of it beside the run (its
        gains, its conditions, its solves), after a run.
    own_period : bool, optional
        It samples at its own period (the controller's ``period``), not the model's.
    baseline : bool, optional
        It stands beside the IBISMC in the comparisons (``--compare``).
    compared_by_default : bool, optional
        It is among the baselines a run compares when the command names none.
    """

    name: str
    rank: int
    title: str
    label: str
    style: Mapping[str, Any]
    make: Make
    engine_code: Callable[[Synthesis], GeneratedCode] | None = None
    details: Callable[[Synthesis, Any, np.ndarray, np.ndarray], dict] | None = None
    own_period: bool = False
    baseline: bool = True
    compared_by_default: bool = False

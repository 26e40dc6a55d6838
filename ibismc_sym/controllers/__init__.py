"""The controllers: every kind a loop can run, each declared once in the module that builds it.

    from ibismc_sym import controllers
    controllers.NAMES                                   # ("ibismc", "sosmc", "lqr", "nmpc", "nmpc-rti")
    ctrl = controllers.make_controller(synthesis, "c", kind="lqr")

A module of this package that declares a `KIND` (or a tuple `KINDS`) of
`ibismc_sym.controllers.kind.ControllerKind` adds its kinds here; nothing else lists them. The
IBISMC (`ibismc`), the baselines LQR and SOSMC (`lqr`, `sosmc`, built on `baselines`), the NMPC
(`nmpc`), all behind the one `Controller` protocol (`base`).
"""

from __future__ import annotations

import os
import warnings
from typing import TYPE_CHECKING, Mapping

from ibismc_sym.controllers.base import Controller
from ibismc_sym.controllers.kind import ControllerKind
from ibismc_sym.core.registry import discover, lookup

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["KINDS", "NAMES", "BASELINE_NAMES", "DEFAULT_COMPARE", "kind", "make_controller", "make_baseline"]


KINDS: Mapping[str, ControllerKind] = discover(__name__, __path__, ControllerKind)
NAMES: tuple[str, ...] = tuple(KINDS)
# The kinds that stand beside the IBISMC (`--compare`), by rank.
BASELINE_NAMES: tuple[str, ...] = tuple(n for n, k in KINDS.items() if k.baseline)
# The baselines a run compares when the command names none.
DEFAULT_COMPARE: tuple[str, ...] = tuple(n for n, k in KINDS.items() if k.compared_by_default)


def kind(name: str) -> ControllerKind:
    """The kind of a name.

    Parameters
    ----------
    name : str
        One of `NAMES`.

    Returns
    -------
    ControllerKind

    Raises
    ------
    ValueError
        For a name no module declares.
    """
    return lookup(KINDS, name, "controller")


def make_controller(synthesis: Synthesis, backend: str = "python", workdir: str | os.PathLike | None = None,
                    params: Mapping[str, float] | None = None, single: bool = False, *,
                    kind: str = "ibismc") -> Controller:
    """A controller of any kind for the synthesis, running its generated code (or its solver).

    Parameters
    ----------
    synthesis : Synthesis
        A certified synthesis.
    backend : {"python", "c", "casadi", "auto"}, optional
        Which generated code runs the step (a baseline: "python", "c" or "auto"; the NMPC has one).
    workdir : path, optional
        Where the IBISMC's code is written first (OUTDIR/<name>); None keeps it in memory.
    params : mapping, optional
        Parameter values by flat name (model parameters, gains, u_limit, ...); others are ignored.
    single : bool, optional
        The single-precision C build (the IBISMC's "c" backend only).
    kind : str, optional
        One of `NAMES` (default the IBISMC).

    Returns
    -------
    Controller

    Raises
    ------
    ValueError
        An unknown kind or backend.
    BackendError
        The requested backend cannot be built (no fallback).
    """
    return globals()["kind"](kind).make(synthesis, backend, workdir, params, single)


def make_baseline(name: str, synthesis: Synthesis, params: Mapping[str, float] | None = None,
                  backend: str = "auto") -> Controller:
    """Deprecated: ``make_controller(synthesis, backend, params=params, kind=name)``.

    Parameters
    ----------
    name : str
    synthesis : Synthesis
    params : mapping, optional
    backend : str, optional

    Returns
    -------
    Controller
    """
    warnings.warn("make_baseline(name, synthesis, params, backend) is deprecated; use "
                  "make_controller(synthesis, backend, params=params, kind=name)", DeprecationWarning, stacklevel=2)
    return make_controller(synthesis, backend, params=params, kind=name)

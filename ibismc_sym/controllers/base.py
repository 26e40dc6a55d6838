"""What every controller is to the simulators: the `Controller` protocol and the backends.

A controller of any kind (the IBISMC's generated code, a baseline's, the NMPC) is stepped by
the closed loop through this protocol; the backends name which generated code runs the step.
"""

from __future__ import annotations

from typing import Protocol, Sequence, runtime_checkable

from ibismc_sym.core.cbuild import compiler_available
from ibismc_sym.core.errors import ExitStatus, IbismcError

__all__ = ["Controller", "BACKENDS", "BackendError", "resolve_backend"]

BACKENDS = ("python", "c", "casadi")


class BackendError(IbismcError):
    """A requested controller backend cannot be built or loaded."""

    exit_status = ExitStatus.TOOL


@runtime_checkable
class Controller(Protocol):
    """What a controller provides to the simulation (generated code, or a baseline)."""

    u: float  # physical input, saturated
    U: float  # transformed input
    sigma: float
    e: Sequence[float]  # e1..e4
    x: Sequence[float]  # regular-form state

    @property
    def status(self) -> int:
        """The interface.Status bits of the last step (a Status, an IntFlag, from the IBISMC's backends)."""
        ...

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int: ...

    # dt is required: the time since the last step advances the integrators (0 leaves them)
    def step(self, q: Sequence[float], ref: Sequence[float] | None, dt: float) -> float: ...


def resolve_backend(backend: str) -> str:
    """The backend "auto" stands for here: "c" where a C compiler answers, else "python".

    Parameters
    ----------
    backend : str
        "auto" or one of `BACKENDS`.

    Returns
    -------
    str
    """
    if backend == "auto":
        return "c" if compiler_available() else "python"
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of auto, {', '.join(BACKENDS)}")
    return backend

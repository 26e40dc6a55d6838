"""One time budget for a run's symbolic work: a model that takes too long ends in a clear error.

sympy can take unbounded time on a hostile model (deeply nested functions, a square
root whose sign sympy cannot decide, huge exact numbers).  A run's symbolic stages
(reading the model, the regular form, the assumptions, the design, the certificate)
share one budget: `symbolic_budget` opens it for the run, and each stage runs under
`time_budget`, which is given what the stages before it left.  When it runs out,
SIGALRM interrupts the stage and `BudgetExceeded` (exit status 7, "too large or too
slow") names the stage and what to simplify.  A stage outside any run opens a run of
its own.  The timer is only armed in the main thread (signals are delivered there);
elsewhere the stage runs unbounded.

A total rather than one budget per stage: five stages of 120 s each let a rejected
file run for ten minutes; now every run ends within the total, whatever the file.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Iterator

from ibismc_sym.core.errors import ExitStatus, IbismcError

__all__ = ["BudgetExceeded", "SymbolicRun", "symbolic_budget", "time_budget", "note_size", "DEFAULT_SYMBOLIC_BUDGET_S",
           "DEFAULT_STAGE_BUDGET_S", "BUDGET_VARIABLE", "OLD_BUDGET_VARIABLE", "symbolic_budget_s",
           "stage_budget_s"]

# The slowest plant of the suite (bench/plant_suite.py, docs/performance.md), an acrobot whose G is a
# series, takes 14-17 s of CPU for its symbolic work and the command; on a shared 2-core machine at a
# load of 10-14 its wall time reached 45-60 s, past the former 45 s.  120 s is twice that: every
# plant of the suite finishes on a loaded machine, and one that cannot still ends within about two
# minutes with exit status 7.
DEFAULT_SYMBOLIC_BUDGET_S = 120.0
DEFAULT_STAGE_BUDGET_S = DEFAULT_SYMBOLIC_BUDGET_S  # the former name, for callers that import it
BUDGET_VARIABLE = "IBISMC_SYMBOLIC_BUDGET_S"
OLD_BUDGET_VARIABLE = "IBISMC_STAGE_BUDGET_S"  # its former name, still read where the new one is unset
REPEAT_S = 0.25


class BudgetExceeded(IbismcError):
    """The symbolic stages took longer than their budget, or a model is too large to handle."""

    exit_status = ExitStatus.TOO_LARGE


def symbolic_budget_s() -> float:
    """The total budget of a run's symbolic stages, in seconds.

    $IBISMC_SYMBOLIC_BUDGET_S, else $IBISMC_STAGE_BUDGET_S (its former name), else
    `DEFAULT_SYMBOLIC_BUDGET_S`; a value that is not a positive number counts as unset.

    Returns
    -------
    float
    """
    for variable in (BUDGET_VARIABLE, OLD_BUDGET_VARIABLE):
        try:
            value = float(os.environ.get(variable, ""))
        except ValueError:
            continue
        if value > 0:
            return value
    return DEFAULT_SYMBOLIC_BUDGET_S


stage_budget_s = symbolic_budget_s  # the former name: what was one stage's budget is now the run's


@dataclass
class SymbolicRun:
    """The budget of one run: its total and what its stages have spent.

    Parameters
    ----------
    total_s : float
        The budget of every stage together.
    spent_s : float
        Wall time spent in the run's stages so far.
    armed : bool
        A stage of the run is under the timer; a stage inside it does not arm it again.
    largest : tuple of (str, int)
        The largest expression a stage has built so far (`note_size`): what, and its operations.
    """

    total_s: float
    spent_s: float = 0.0
    armed: bool = False
    largest: tuple[str, int] = ("", 0)

    @property
    def left_s(self) -> float:
        """What the stages still to run may take."""
        return self.total_s - self.spent_s


_RUN: ContextVar[SymbolicRun | None] = ContextVar("ibismc_symbolic_run", default=None)


@contextmanager
def symbolic_budget(seconds: float | None = None) -> Iterator[SymbolicRun]:
    """One budget for the symbolic stages of the block; inside another run, that run's budget.

    Parameters
    ----------
    seconds : float, optional
        The total (default `symbolic_budget_s()`); ignored inside a run, which keeps its own.

    Yields
    ------
    SymbolicRun
        The run whose budget the block's stages share.
    """
    current = _RUN.get()
    if current is not None:
        yield current
        return
    run = SymbolicRun(symbolic_budget_s() if seconds is None else float(seconds))
    token = _RUN.set(run)
    try:
        yield run
    finally:
        _RUN.reset(token)


def note_size(what: str, operations: int) -> None:
    """Record the size of an expression a stage built: the message of a budget run out names the largest.

    Parameters
    ----------
    what : str
        The expression, as the user reads it (e.g. "H1 (regular form)").
    operations : int
        Its size (``sympy.count_ops``).
    """
    run = _RUN.get()
    if run is not None and operations > run.largest[1]:
        run.largest = (what, int(operations))


class _Expired(BaseException):
    """Raised by the alarm handler; a BaseException so that no `except Exception` in sympy eats it."""


def _exceeded(stage: str, run: SymbolicRun, left: float, hint: str) -> BudgetExceeded:
    grown = (f"; the largest expression built so far: {run.largest[0]}, {run.largest[1]} operations"
             if run.largest[1] else "")
    return BudgetExceeded(
        f"{stage}: did not finish within the {max(left, 0.0):.3g} s left of the symbolic budget "
        f"({run.total_s:g} s for the whole run, ${BUDGET_VARIABLE}; too large or too slow){grown}"
        + (f"; {hint}" if hint else ""))


@contextmanager
def time_budget(stage: str, hint: str = "") -> Iterator[None]:
    """Run one symbolic stage on what the run's budget has left.

    Outside a run (`symbolic_budget`) the stage opens a run of its own.

    Parameters
    ----------
    stage : str
        What runs, for the message (e.g. "regular form").
    hint : str, optional
        What the user can simplify, appended to the message.

    Yields
    ------
    None
        The block runs under the run's timer.

    Raises
    ------
    BudgetExceeded
        When the run's budget runs out in the block, or had run out before it.
    """
    with symbolic_budget() as run:
        if run.armed:  # a stage inside a stage: the outer one's timer covers it
            yield
            return
        left = run.left_s
        start = time.monotonic()
        try:
            if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
                yield
                return
            if left <= 0:
                raise _exceeded(stage, run, left, hint)
            with _alarm(left):
                run.armed = True
                try:
                    yield
                finally:
                    run.armed = False
        except _Expired:
            raise _exceeded(stage, run, left, hint) from None
        finally:
            run.spent_s += time.monotonic() - start


@contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    """SIGALRM after `seconds`, raising _Expired in the block (again every REPEAT_S until it ends)."""
    expired = [False]

    def expire(signum: int, frame: object) -> None:  # noqa: ARG001 -- the signal handler's signature
        expired[0] = True
        raise _Expired()
    previous_handler = signal.signal(signal.SIGALRM, expire)
    # The alarm repeats every REPEAT_S after the budget: code that catches every exception (a bare
    # `except:` deep in sympy) swallows one raise, not all of them.
    previous_timer = signal.setitimer(signal.ITIMER_REAL, seconds, REPEAT_S)[0]
    try:
        yield
        if expired[0]:  # the block swallowed the alarm and finished late: still over budget
            raise _Expired()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)  # no further alarm while the error is raised
        signal.signal(signal.SIGALRM, previous_handler)
        if previous_timer:
            signal.setitimer(signal.ITIMER_REAL, previous_timer)

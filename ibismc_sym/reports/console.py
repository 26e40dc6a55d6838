"""What the command line prints for people on stderr: a line per stage with the time it took, a
line per controller's outcome, and the progress of the gain search.

Nothing here computes: it shows what the pipeline and the analyses report as they go.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, Mapping

from tqdm import tqdm

from ibismc_sym.simulation.metrics import unsettled_text

__all__ = ["Progress", "outcome_line", "TuneProgress", "tune_progress"]


class Progress:
    """Progress on stderr, one line per stage, with the time since the command began.

    Parameters
    ----------
    quiet : bool
        Print nothing.
    """

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.start = time.perf_counter()

    def __call__(self, stage: str) -> None:
        """One stage's line, "[  1.23 s] stage ...".

        Parameters
        ----------
        stage : str
        """
        if not self.quiet:
            print(f"[{time.perf_counter() - self.start:6.2f} s] {stage} ...", file=sys.stderr, flush=True)

    def info(self, text: str) -> None:
        """A line as it is.

        Parameters
        ----------
        text : str
        """
        if not self.quiet:
            print(text, file=sys.stderr, flush=True)


def _settling_summary(m: dict[str, Any], names: Mapping[str, str]) -> str:
    def num(v) -> str:
        return "-" if v is None else f"{v:.3g}"
    return (f", settling {num(m['p1']['settling_time'])} s ({names.get('p1', 'p1')}) / "
            f"{num(m['p2']['settling_time'])} s ({names.get('p2', 'p2')}), peak |{names.get('u', 'u')}| "
            f"{num(m['u']['max_abs'])}")


def outcome_line(m: dict[str, Any], names: Mapping[str, str] | None = None) -> str:
    """One controller's run in a line: ok only when it settled (or tracked), else what happened.

    Parameters
    ----------
    m : dict
        The controller's metrics (ibismc_sym.simulation.metrics.run_metrics).
    names : mapping, optional
        p1, p2 and u -> the model's names for them (metrics.json's settings.names).

    Returns
    -------
    str
    """
    if m.get("tracking"):
        tr = m["tracking"]
        return (f"completed, tracking: RMS error {tr['rms_error']:.3g}, largest {tr['max_error']:.3g} "
                f"after {tr['after_s']:g} s")
    if m["settled"]:
        return "ok" + _settling_summary(m, names or {})
    text = unsettled_text(m, names=names)
    if text:
        return text
    return f"{m['status']}: {m['message']}" if m.get("message") else m["status"]


class TuneProgress:
    """Progress of the search: a tqdm bar over the budget on a terminal, else a line every 30 s;
    the best so far in plain units.

    Parameters
    ----------
    budget : float
        The search's budget, s (inf: none).
    evaluations : int, optional
        Its budget in gain sets: the bar counts them instead of seconds.
    """

    def __init__(self, budget: float, evaluations: int | None = None):
        self.bar = None
        self.last = -math.inf
        self.by_count = evaluations is not None
        if sys.stderr.isatty():
            total = evaluations if evaluations is not None else (round(budget) if math.isfinite(budget) else None)
            self.bar = tqdm(total=total, unit="sets" if self.by_count else "s", desc="tuning", leave=False,
                            file=sys.stderr)

    def update(self, best: dict) -> None:
        """Show the best so far.

        Parameters
        ----------
        best : dict
            J, settled, worst_settle, tv, evaluations and elapsed_s of the best gain set so far, and
            region (the region grid's share held) with the ``roa`` and ``mixed`` objectives.
        """
        held = f"grid held {100 * best['region']:.1f}%, " if "region" in best else ""
        text = (f"best so far: objective {best['J']:.5g}, {held}settled {100 * best['settled']:.0f}%, worst settling "
                f"{best['worst_settle']:.2f} s, TV(u) {best['tv']:.3g}, {best['evaluations']} gain sets")
        if self.bar is not None:
            done = best["evaluations"] if self.by_count else round(best["elapsed_s"])
            self.bar.n = done if self.bar.total is None else min(self.bar.total, done)
            self.bar.set_postfix_str(text, refresh=True)
        elif best["elapsed_s"] - self.last >= 30.0:
            self.last = best["elapsed_s"]
            print(f"  [{best['elapsed_s']:5.0f} s] {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Remove the bar."""
        if self.bar is not None:
            self.bar.close()


def tune_progress(budget: float, quiet: bool, evaluations: int | None = None) -> TuneProgress | None:
    """The search's progress, or None when quiet.

    Parameters
    ----------
    budget : float
        The search's budget, s.
    quiet : bool
    evaluations : int, optional
        Its budget in gain sets.

    Returns
    -------
    TuneProgress or None
    """
    return None if quiet else TuneProgress(budget, evaluations)

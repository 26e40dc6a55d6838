"""A closed-loop run shown in a notebook (Jupyter's rich display): how it ended, its step metrics
and the status bits the controller reported."""

from __future__ import annotations

from typing import Any

import numpy as np

from ibismc_sym.core.escaping import markdown_text
from ibismc_sym.core.interface import STATUS_MEMBERS
from ibismc_sym.simulation import metrics

SimResult = Any  # ibismc_sym.simulation.closed_loop.SimResult, which shows itself through this module

__all__ = ["result_markdown"]


def _f(v: object) -> str:
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.4g}"


def result_markdown(result: SimResult) -> str:
    """The run as Markdown: what Jupyter shows for a SimResult.

    Parameters
    ----------
    result : SimResult

    Returns
    -------
    str
        Its end, whether it settled, the step metrics of p1 and p2 in the state's own units
        (stepinfo's conventions, ibismc_sym.simulation.metrics) and the status bits seen.
    """
    names = result.settings.get("state_names") or ["p1", "p1'", "p2", "p2'"]
    r0 = float(result.ref[0, 0]) if result.ref is not None and len(result.ref) else 0.0
    m = metrics.run_metrics(result, p1_ref=r0, p2_is_angle=False)
    seen = result.status_seen
    bits = ", ".join(b.name for b in STATUS_MEMBERS if b and b in seen) or "none"  # type: ignore[misc]  # named
    rows = (("SettlingTime, 2 % band (s)", "settling_time"), ("RiseTime, 10-90 % (s)", "rise_time"),
            ("Overshoot (%)", "overshoot_percent"), ("Undershoot (%)", "undershoot_percent"),
            ("Peak, max \\|y - y(0)\\|", "peak"), ("final \\|e\\|", "final_abs_error"))
    lines = [f"**Closed-loop run**: {result.status}, {markdown_text(result.message)} (ended at "
             f"{result.end_time:g} s); settled: {'yes' if m['settled'] else 'no'}", "",
             f"| | {names[0]} | {names[2]} |", "|---|---|---|",
             *(f"| {label} | {_f(m['p1'][key])} | {_f(m['p2'][key])} |" for label, key in rows),
             f"| max \\|u\\|, total variation | {_f(m['u']['max_abs'])} | {_f(m['u']['total_variation'])} |", "",
             f"Status bits seen: {bits}. Arrays: `states` (4, {len(result.t)}), `inputs`, `time` "
             "(python-control's layout, states x time)."]
    return "\n".join(lines) + "\n"

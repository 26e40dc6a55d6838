"""Step metrics as MATLAB's `stepinfo` and python-control's `step_info` define them, for
regulation from y0 != r to the reference r, and the one settling rule.

A regulation run is a step from yinit = y0 = y(0) to yfinal = r (stepinfo(y, t, yfinal, yinit)):
every percentage is of the initial deviation |r - y0|, the size of that step. With e(t) = y(t) - r
and the progress s(t) = (y(t) - y0) / (r - y0) (0 at the start, 1 at the reference):

- RiseTime: from the first s >= 0.1 to the first s >= 0.9 (10 % to 90 % of the way; each
  crossing interpolated linearly). None if s never reaches 0.9, or if y0 = r.
- SettlingTime: the first T with |e(t)| <= 2 % |r - y0| for all t >= T (`SETTLING_BAND`; the
  crossing interpolated). None if the signal is outside the band at the end of the run. A signal
  that starts on its reference (y0 = r, e.g. a pendulum angle pushed away by the cart's motion)
  has no step to measure against: its band is 2 % of its largest |e| instead (the
  disturbance-rejection reading of the same definition).
- Overshoot: 100 max(s - 1) in percent, how far y goes past r; Undershoot: 100 max(-s), how far
  it first goes the other way, beyond y0; 0 when it never does; None if y0 = r.
- Peak: the largest |y - y0| (step_info's Peak of the step response, which starts at 0); PeakTime,
  the time of it (the first such sample).
- max_value, min_value: the largest and the smallest value of y, and max_value_time the time of
  the largest (the paper's Table 1 prints these as its "peak overshoot", "peak undershoot" and
  "peak time"), in signal units (metres, and degrees for angles).
- IAE = integral |e| dt, ITAE = integral t |e| dt (trapezoidal), in signal units.
- final_abs_error: |e| at the end of the run.
- for u: max_abs = max |u|, total_variation = sum |u_k+1 - u_k| over the controller samples (the
  chattering measure), rms = sqrt(mean u^2).

A run is *settled* (`settle_dwell`, `held_to_the_end`) when it completed and every judged signal
stayed inside its band over the whole of the last max(1 s, 10 % of the run); *stable* is kept for
what the linearization says of the eigenvalues.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Protocol

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["SETTLING_BAND", "RISE_LIMITS", "SETTLE_DWELL_S", "SETTLE_DWELL_FRACTION", "settle_dwell",
           "held_to_the_end", "settling_time", "rise_time", "peak_time", "step_percentages", "signal_metrics",
           "input_metrics", "tracking_metrics", "run_metrics", "unsettled_text", "step_conventions",
           "TRACKING_TRANSIENT_FRACTION"]


class SimResult(Protocol):
    """What the metrics read of a run: ibismc_sym.simulation.closed_loop.SimResult's samples (a
    protocol, so that a SimResult can show its own metrics without an import cycle)."""

    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    ref: np.ndarray | None
    status: str
    end_time: float
    message: str


SETTLING_BAND = 0.02  # stepinfo's SettlingTimeThreshold, step_info's too
RISE_LIMITS = (0.1, 0.9)  # stepinfo's RiseTimeLimits: 10 % to 90 % of the way
# A run is settled when every judged signal is inside its band over the whole of its last
# `settle_dwell(duration)`: at least SETTLE_DWELL_S, or SETTLE_DWELL_FRACTION of the run.  Entering
# a band just before the end is not settling.
SETTLE_DWELL_S = 1.0
SETTLE_DWELL_FRACTION = 0.1


def settle_dwell(duration: ArrayLike) -> np.ndarray:
    """How long a signal must stay inside its band at the end of a run to count as settled.

    Parameters
    ----------
    duration : array_like
        The run's length, s.

    Returns
    -------
    numpy.ndarray
        max(`SETTLE_DWELL_S`, `SETTLE_DWELL_FRACTION` * duration), s.
    """
    return np.maximum(SETTLE_DWELL_S, SETTLE_DWELL_FRACTION * np.asarray(duration, dtype=float))


def held_to_the_end(settling_time: ArrayLike, end_time: ArrayLike) -> np.ndarray:
    """Whether a signal that entered its band at `settling_time` stayed in it for the dwell at the end.

    Parameters
    ----------
    settling_time : array_like
        When it entered its band for the last time (NaN or None: it ends outside).
    end_time : array_like
        The end of the run.

    Returns
    -------
    numpy.ndarray of bool
    """
    t = np.asarray(np.where(np.equal(settling_time, None), np.nan, settling_time), dtype=float)  # type: ignore[call-overload,type-var]  # noqa: E501  # None: not settled
    end = np.asarray(end_time, dtype=float)
    with np.errstate(invalid="ignore"):
        return t <= end - settle_dwell(end)


def _crossing(t: np.ndarray, f: np.ndarray, i: int) -> float:
    """Linear interpolation of the zero of f between samples i and i + 1."""
    if i + 1 >= len(t):
        return float(t[i])
    f0, f1 = f[i], f[i + 1]
    if f0 == f1:
        return float(t[i + 1])
    return float(t[i] + (t[i + 1] - t[i]) * f0 / (f0 - f1))


def settling_time(t: ArrayLike, y: ArrayLike, r: float = 0.0, band: float = SETTLING_BAND,
                  y0: float | None = None) -> float | None:
    """The first time T with |y(t) - r| <= band |y0 - r| for all t >= T.

    Parameters
    ----------
    t, y : array_like
        Sample times and the signal at those times.
    r : float, optional
        The reference.
    band : float, optional
        Half-width of the band as a fraction of the initial error (2%).
    y0 : float, optional
        The initial value; default ``y[0]``.  Where y0 = r the band is `band` times the
        largest |y - r| instead (infinite if y has a non-finite sample).

    Returns
    -------
    float or None
        T, interpolated linearly between the last sample outside the band and the next;
        ``t[0]`` if y never leaves the band; None if the last sample is outside it (NaN
        counts as outside).
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    e0 = abs((y[0] if y0 is None else y0) - r)
    if e0 == 0:
        e0 = float(np.max(np.abs(y - r))) if np.all(np.isfinite(y)) else math.inf
        if e0 == 0:
            return float(t[0])
    f = np.abs(y - r) - band * e0  # > 0 outside the band
    outside = np.flatnonzero(~(f <= 0))  # nan counts as outside
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    if last == len(t) - 1:
        return None
    return _crossing(t, f, last)


def rise_time(t: ArrayLike, y: ArrayLike, r: float = 0.0, y0: float | None = None, hi: float = 0.9,
              lo: float = 0.1) -> float | None:
    """Time from the first e/e0 <= hi to the first e/e0 <= lo, with e = y - r, e0 = y0 - r.

    Parameters
    ----------
    t, y : array_like
        Sample times and the signal at those times.
    r : float, optional
        The reference.
    y0 : float, optional
        The initial value; default ``y[0]``.
    hi, lo : float, optional
        The fractions of the initial error that start and end the rise (90% and 10%, i.e.
        10% to 90% of the way to the reference).

    Returns
    -------
    float or None
        The rise time, each crossing interpolated linearly; None if e/e0 never reaches `lo`
        or if e0 = 0 (no initial error to rise from).
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    e0 = (y[0] if y0 is None else y0) - r
    if e0 == 0:
        return None  # no initial error to rise from
    p = (y - r) / e0  # 1 at the start, 0 at the reference

    def first_below(level: float) -> float | None:
        idx = np.flatnonzero(p <= level)
        if idx.size == 0:
            return None
        i = int(idx[0])
        if i == 0:
            return float(t[0])
        return _crossing(t, p - level, i - 1)

    t_hi, t_lo = first_below(hi), first_below(lo)
    if t_hi is None or t_lo is None:
        return None
    return t_lo - t_hi


def peak_time(t: ArrayLike, y: ArrayLike, r: float = 0.0) -> float:
    """The time of the largest |y - r| (the first such sample; NaN samples ignored): with r = y0,
    step_info's PeakTime.

    Parameters
    ----------
    t, y : array_like
        Sample times and the signal at those times.
    r : float, optional
        The value the distance is measured from.

    Returns
    -------
    float
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    a = np.abs(y - r)
    return float(t[int(np.nanargmax(a))])


def _integrals(t, y, r):
    t, y = np.asarray(t, float), np.asarray(y, float)
    a = np.abs(y - r)
    return float(np.trapezoid(a, t)), float(np.trapezoid(t * a, t))


def step_percentages(y: ArrayLike, y0: float, r: float) -> tuple[float | None, float | None]:
    """Overshoot and Undershoot in percent of the step from y0 to r (stepinfo's, step_info's).

    Parameters
    ----------
    y : array_like
        The signal (finite samples).
    y0, r : float
        Its start and its reference: the step is r - y0.

    Returns
    -------
    tuple of (float or None)
        Overshoot = 100 max((y - r) / (r - y0)), how far y goes past r, and Undershoot =
        100 max((y0 - y) / (r - y0)), how far it goes the other way beyond its start, each at least
        0; (None, None) when y0 = r (no step).
    """
    step = r - y0
    if step == 0:
        return None, None
    s = (np.asarray(y, float) - y0) / step  # 0 at the start, 1 at the reference
    return float(100.0 * max(0.0, float(np.max(s)) - 1.0)), float(100.0 * max(0.0, -float(np.min(s))))


def signal_metrics(t: ArrayLike, y: ArrayLike, r: float = 0.0, scale: float = 1.0) -> dict[str, Any]:
    """Step metrics of one output, as stepinfo defines them; `scale` converts to display units
    (180/pi for angles in degrees).

    Non-finite samples (a diverged run's tail) are dropped first.

    Parameters
    ----------
    t, y : array_like
        Sample times and the output at those times.
    r : float, optional
        The constant reference, in the units of y.
    scale : float, optional
        Factor from the units of y to display units.

    Returns
    -------
    dict
        rise_time, settling_time (s, float or None), overshoot_percent and undershoot_percent (% of
        |r - y0|, or None where y0 = r), peak (the largest |y - y0|) and peak_time, max_value,
        max_value_time and min_value, iae, itae and final_abs_error, in display units (see the
        module docstring).
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    finite = np.isfinite(y)
    t, y = t[finite], y[finite]
    ys, rs = y * scale, r * scale
    iae, itae = _integrals(t, ys, rs)
    over, under = step_percentages(ys, float(ys[0]), rs)
    top = int(np.argmax(ys))
    return {
        "rise_time": rise_time(t, ys, rs),  # 90 % to 10 % of the initial error: RISE_LIMITS of the way
        "settling_time": settling_time(t, ys, rs),
        "overshoot_percent": over,
        "undershoot_percent": under,
        "peak": float(np.max(np.abs(ys - ys[0]))),
        "peak_time": peak_time(t, ys, float(ys[0])),
        "max_value": float(ys[top]),
        "max_value_time": float(t[top]),
        "min_value": float(np.min(ys)),
        "iae": iae,
        "itae": itae,
        "final_abs_error": float(abs(ys[-1] - rs)),
    }


def step_conventions() -> dict[str, Any]:
    """What the step metrics are relative to, as metrics.json records it beside them.

    Returns
    -------
    dict
        The settling band, the rise limits, what the percentages are of, and the dwell of the
        settling rule.
    """
    return {"convention": "MATLAB stepinfo(y, t, yfinal = r, yinit = y(0)), python-control step_info",
            "settling_band": SETTLING_BAND, "rise_limits": list(RISE_LIMITS),
            "percent_of": "the initial deviation |r - y(0)|",
            "settled": f"completed, and inside the band over the last max({SETTLE_DWELL_S:g} s, "
                       f"{100 * SETTLE_DWELL_FRACTION:g} % of the run)"}


def input_metrics(u: ArrayLike) -> dict[str, float]:
    """Size and chattering of the control input over the controller samples.

    Parameters
    ----------
    u : array_like
        The input at the controller samples; non-finite values are dropped.

    Returns
    -------
    dict of str to float
        max_abs = max |u|, total_variation = sum |u_k+1 - u_k| and rms = sqrt(mean u^2);
        NaN for each if no sample is finite.
    """
    u = np.asarray(u, float)
    u = u[np.isfinite(u)]
    if u.size == 0:
        return {"max_abs": math.nan, "total_variation": math.nan, "rms": math.nan}
    return {"max_abs": float(np.max(np.abs(u))),
            "total_variation": float(np.sum(np.abs(np.diff(u)))),
            "rms": float(np.sqrt(np.mean(u * u)))}


TRACKING_TRANSIENT_FRACTION = 0.3  # tracking errors are measured after this share of the run


def tracking_metrics(t: ArrayLike, y: ArrayLike, r: ArrayLike, scale: float = 1.0) -> dict[str, float]:
    """RMS and largest |y - r| after the transient, for a time-varying reference r(t).

    Parameters
    ----------
    t, y, r : array_like
        Sample times, the output and the reference at those times.
    scale : float, optional
        Conversion to display units.

    Returns
    -------
    dict
        rms_error, max_error (display units) and after_s, the start of the measured window
        (`TRACKING_TRANSIENT_FRACTION` of the run).
    """
    t, y, r = (np.asarray(a, float) for a in (t, y, r))
    after = float(t[0] + TRACKING_TRANSIENT_FRACTION * (t[-1] - t[0]))
    keep = (t >= after) & np.isfinite(y)
    e = (y[keep] - r[keep]) * scale
    if e.size == 0:
        return {"rms_error": math.nan, "max_error": math.nan, "after_s": after}
    return {"rms_error": float(np.sqrt(np.mean(e * e))), "max_error": float(np.max(np.abs(e))), "after_s": after}


def run_metrics(result: SimResult, p1_ref: float = 0.0, p2_ref: float = 0.0, p2_is_angle: bool = True,
                p1_is_angle: bool = False, tracking: bool = False) -> dict[str, Any]:
    """Metrics of a SimResult: settled, status, p1, p2, u (and tracking, final_error).

    Parameters
    ----------
    result : SimResult
        The closed-loop run.
    p1_ref, p2_ref : float, optional
        The constant references (regulation).
    p2_is_angle, p1_is_angle : bool, optional
        Report the coordinate in degrees.
    tracking : bool, optional
        The reference of p1 varies in time (``result.ref[:, 0]``): step metrics do not
        apply; the tracking errors are measured instead.

    Returns
    -------
    dict
        settled: the run completed (no divergence, domain kept, no controller fault) and both
        outputs stayed within the 2 % band over the last `settle_dwell` of the run (for tracking:
        the run completed);
        status, end_time and message of the run; p1 and p2 from `signal_metrics`; u from
        `input_metrics`; tracking from `tracking_metrics` (only if `tracking`); final_error, the
        final |e| of p1 and p2 (final_error_unit: "deg" for an angle, else "", the model's unit).
    """
    deg = 180.0 / math.pi
    s1, s2 = (deg if p1_is_angle else 1.0), (deg if p2_is_angle else 1.0)
    p1 = signal_metrics(result.t, result.q[:, 0], p1_ref, s1)
    p2 = signal_metrics(result.t, result.q[:, 2], p2_ref, s2)
    out: dict[str, Any] = {"settled": False, "status": result.status, "end_time": float(result.end_time),
                           "message": result.message, "p1": p1, "p2": p2, "u": input_metrics(result.u)}
    if tracking:
        out["tracking"] = tracking_metrics(result.t, result.q[:, 0], result.ref[:, 0], s1)  # type: ignore[index]  # recorded
        out["settled"] = bool(result.status == "ok")
    else:
        out["settled"] = bool(result.status == "ok"
                             and held_to_the_end(p1["settling_time"], result.end_time)
                             and held_to_the_end(p2["settling_time"], result.end_time))
    out["final_error"] = {"p1": p1["final_abs_error"], "p2": p2["final_abs_error"]}
    out["final_error_unit"] = {"p1": "deg" if p1_is_angle else "", "p2": "deg" if p2_is_angle else ""}
    return out


def unsettled_text(m: dict[str, Any], number: Callable[[Any], str] = lambda v: f"{v:.3g}",
                   names: Mapping[str, str] | None = None) -> str | None:
    """"completed, not settled" with the error at the end, for a run that completed unsettled.

    Parameters
    ----------
    m : dict
        A controller's metrics (`run_metrics`).
    number : callable, optional
        How a number is shown.
    names : mapping, optional
        p1 and p2 -> the model's names for them (metrics.json's settings.names).

    Returns
    -------
    str or None
        None when the run settled or did not complete.
    """
    if m["status"] != "ok" or m["settled"]:
        return None
    units = m.get("final_error_unit", {})
    errors = ", ".join(f"{(names or {}).get(k, k)} {number(v)}{' ' + units[k] if units.get(k) else ''}"
                       for k, v in m.get("final_error", {}).items())
    return "completed, not settled" + (f" (error at the end: {errors})" if errors else "")

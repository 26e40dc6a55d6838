"""Excitation signals to replay on a rig: a chirp or a PRBS on the physical input, as a CSV.

A log identifies only what it excites.  A parameter acts on the measured signals through the
dynamics at some frequencies: a mass and an inertia above the plant's natural frequencies, a
damping around them, a gain at every frequency.  A signal that sweeps the band that holds them
(from well below the slowest mode to past the fastest) gives each its say:

- ``chirp``: a logarithmic sweep from f0 to f1 (scipy.signal.chirp) of constant amplitude that
  starts as a cosine, its ends faded over two periods of f0, within 5 % to 20 % of the run (a
  Tukey window), so it starts and ends at 0; then its impulse and its first moment are taken out
  by two half-sine terms over the whole run (`_without_drift`), so that a free mass (a cart with
  little friction, a rotary arm) ends at rest where it started instead of drifting along its track;
- ``prbs``: a maximum-length pseudo-random binary sequence (scipy.signal.max_len_seq) switching
  between +-amplitude, each bit held 0.4/f1 (its power is flat to about f1), seeded.

The CSV has the time and the input column named as the model file names its physical input:
the format `ibismc-synth identify` reads back once the rig has logged its response.
"""

from __future__ import annotations

import math

import numpy as np

from ibismc_sym.core.errors import UsageError

__all__ = ["KINDS", "excitation", "excitation_csv"]

KINDS = ("chirp", "prbs")
TAPER = (0.05, 0.2)  # the chirp's faded share at each end: at least, at most
TAPER_PERIODS = 2.0  # periods of f0 faded, within those shares


def excitation(kind: str, duration: float, rate: float, amplitude: float, f0: float = 0.1, f1: float = 10.0,
               seed: int = 0, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """An excitation signal sampled at `rate`.

    Parameters
    ----------
    kind : {"chirp", "prbs"}
    duration : float
        Seconds.
    rate : float
        Samples per second.
    amplitude : float
        Its peak, in the input's unit.
    f0, f1 : float, optional
        The band, Hz (the PRBS uses f1 only).
    seed : int, optional
        The PRBS's start state.
    offset : float, optional
        Added to every sample (a bias the rig needs, such as a motor's dead zone).

    Returns
    -------
    tuple of numpy.ndarray
        (t, u).

    Raises
    ------
    UsageError
        On a value out of range.
    """
    if kind not in KINDS:
        raise UsageError(f"--excite: {kind!r} is not a kind of excitation (choose from {', '.join(KINDS)})")
    if not (duration > 0 and rate > 0 and amplitude > 0 and 0 < f0 < f1 and math.isfinite(duration * rate)):
        raise UsageError("--excite: the duration, rate and amplitude must be positive, and 0 < f0 < f1")
    if f1 > rate / 2:
        raise UsageError(f"--f1 {f1:g} Hz is above the Nyquist frequency {rate / 2:g} Hz of --rate {rate:g}")
    n = int(round(duration * rate)) + 1
    if n > 50_000_000:
        raise UsageError("--excite: more than 50 million samples: shorten the run or lower the rate")
    from scipy import signal  # 1-1.5 s to import: only --excite pays it (tests/test_layers.py)

    t = np.arange(n) / rate
    if kind == "chirp":
        u = signal.chirp(t, f0=f0, t1=duration, f1=f1, method="logarithmic", phi=0)
        share = min(TAPER[1], max(TAPER[0], TAPER_PERIODS / (f0 * duration)))
        u = _without_drift(t, u * signal.windows.tukey(n, 2 * share))
        u *= amplitude / np.max(np.abs(u))
    else:
        hold = max(1, int(round(0.4 / f1 * rate)))
        bits = max(3, min(24, math.ceil(math.log2(n / hold + 1))))
        state = np.random.default_rng(seed).integers(0, 2, bits)
        if not state.any():
            state[0] = 1
        seq = signal.max_len_seq(bits, state=state, length=math.ceil(n / hold))[0]
        u = amplitude * (2.0 * np.repeat(seq, hold)[:n] - 1.0)
        u[0] = 0.0
        u[-1] = 0.0
    return t, u + offset


def _without_drift(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """u less a sin(pi t/T) and a sin(2 pi t/T) term that make its integral and first moment 0.

    A unit mass at rest driven by the result ends at rest where it started: its final velocity is
    the integral of u, its final position T times that less the first moment.
    """
    T = float(t[-1] - t[0])
    s = t - t[0]
    basis = np.array([np.sin(np.pi * s / T), np.sin(2 * np.pi * s / T)])
    moments = np.array([[np.trapezoid(b, s), np.trapezoid(s * b, s)] for b in basis]).T
    target = np.array([np.trapezoid(u, s), np.trapezoid(s * u, s)])
    return u - np.linalg.solve(moments, target) @ basis


def excitation_csv(t: np.ndarray, u: np.ndarray, input_name: str, comment: str = "") -> str:
    """The signal as CSV text: a header ``t [s],<input>`` and one row per sample.

    Parameters
    ----------
    t, u : numpy.ndarray
    input_name : str
        The model's physical input.
    comment : str, optional
        Lines written first, each as a ``#`` comment.

    Returns
    -------
    str
    """
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    rows = "\n".join(f"{a:.6f},{b:.6g}" for a, b in zip(t, u))
    return f"{head}t [s],{input_name}\n{rows}\n"

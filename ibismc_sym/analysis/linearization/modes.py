"""The `Linearization` result: the closed loop's Jacobian at its equilibrium and what its
eigenvalues say (stability, time constants, damping, the states that dominate each mode), and the
warning when the slowest mode outlasts a run."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["MARGINAL_FRACTION", "Linearization", "slowest_mode_warning"]

# |Re lambda| below this fraction of max |A| (or 1) counts as 0: a marginal mode, no time constant.
MARGINAL_FRACTION = 1e-12


def _damping(lam: complex) -> float:
    """-Re/|lambda|; a mode at 0 is undamped (0)."""
    mag = abs(lam)
    return 0.0 if mag == 0.0 else float(-lam.real / mag)


def _participation(A: np.ndarray, eigenvalues: np.ndarray) -> np.ndarray:
    """Participation factors |v_ki w_ik| (k state, i mode), each mode's column summing to 1.

    They do not change when a state is rescaled, so the states' units do not bias them.
    """
    lam, V = np.linalg.eig(A)
    order = [int(np.argmin(np.abs(lam - mu))) for mu in eigenvalues]
    V = V[:, order]
    try:
        W = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return np.full((A.shape[0], len(eigenvalues)), np.nan)
    p = np.abs(V * W.T)
    return p / np.maximum(p.sum(axis=0, keepdims=True), np.finfo(float).tiny)


@dataclass(frozen=True, eq=False)
class Linearization:
    """The closed loop's Jacobian at its equilibrium and what its eigenvalues say.

    Parameters
    ----------
    controller : str
        "IBISMC" or "LQR".
    states : tuple of str
        Names of the state components, in the order of A's rows.
    equilibrium : numpy.ndarray
        The state at which A is taken.
    u_equilibrium : float
        The physical input there.
    A : numpy.ndarray
        df/dw, shape (n, n).
    eigenvalues : numpy.ndarray
        Eigenvalues of A (complex), sorted by real part, then imaginary part.
    check_method : str
        How A was computed a second time ("" where it was not: the check runs in the test suite).
    check_error : float
        max |A - A_check| / max |A| (NaN where A was not computed a second time).
    notes : tuple of str
        How the switching term enters A, a time-varying reference, saturation at the equilibrium.
    """

    controller: str
    states: tuple[str, ...]
    equilibrium: np.ndarray
    u_equilibrium: float
    A: np.ndarray
    eigenvalues: np.ndarray
    check_method: str = ""
    check_error: float = math.nan
    notes: tuple[str, ...] = ()

    @property
    def _marginal(self) -> float:
        return MARGINAL_FRACTION * max(1.0, float(np.max(np.abs(self.A))) if self.A.size else 1.0)

    @property
    def stable(self) -> bool:
        """Every eigenvalue has Re < 0 (beyond round-off)."""
        return bool(np.all(self.eigenvalues.real < -self._marginal))

    @property
    def time_constants(self) -> np.ndarray:
        """-1/Re lambda per mode; inf where Re lambda >= 0."""
        re = self.eigenvalues.real
        with np.errstate(divide="ignore"):
            return np.where(re < -self._marginal, -1.0 / np.where(re < 0, re, -1.0), np.inf)

    @property
    def slowest_time_constant(self) -> float:
        """-1/max Re lambda in seconds; inf when a mode has Re lambda >= 0."""
        return float(np.max(self.time_constants)) if self.eigenvalues.size else 0.0

    @property
    def damping_ratios(self) -> np.ndarray:
        """-Re lambda / |lambda| per mode (0 for a mode at 0)."""
        return np.array([_damping(complex(lam)) for lam in self.eigenvalues])

    @property
    def smallest_damping_ratio(self) -> float:
        """min over modes of -Re lambda / |lambda| (1 for a real stable mode, negative if unstable)."""
        return float(np.min(self.damping_ratios)) if self.eigenvalues.size else 1.0

    @property
    def dominant_states(self) -> tuple[str, ...]:
        """For each mode, the state with the largest participation factor."""
        p = _participation(self.A, self.eigenvalues)
        return tuple("?" if np.isnan(p[:, i]).any() else self.states[int(np.argmax(p[:, i]))]
                     for i in range(len(self.eigenvalues)))

    def slowest_mode(self) -> tuple[complex, str]:
        """The mode with the largest real part.

        Returns
        -------
        tuple of (complex, str)
            Its eigenvalue and the state with the largest participation in it.
        """
        i = int(np.argmax(self.eigenvalues.real))
        return complex(self.eigenvalues[i]), self.dominant_states[i]

    def to_json(self) -> dict[str, Any]:
        """The linearization as JSON.

        Returns
        -------
        dict
            A JSON-ready dict (no inf or nan: an unbounded time constant is null).
        """
        def finite(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None
        modes = [{"re": float(lam.real), "im": float(lam.imag), "time_constant_s": finite(tc),
                  "damping_ratio": float(zeta), "dominant_state": dom}
                 for lam, tc, zeta, dom in zip(self.eigenvalues, self.time_constants, self.damping_ratios,
                                               self.dominant_states)]
        return {
            "controller": self.controller,
            "states": list(self.states),
            "equilibrium": {n: float(v) for n, v in zip(self.states, self.equilibrium)},
            "u_equilibrium": float(self.u_equilibrium),
            "A": [[float(v) for v in row] for row in self.A],
            "eigenvalues": modes,
            "stable": self.stable,
            "slowest_time_constant_s": finite(self.slowest_time_constant),
            "smallest_damping_ratio": float(self.smallest_damping_ratio),
            **({"check": {"method": self.check_method, "max_relative_difference": float(self.check_error)}}
               if self.check_method else {}),
            "notes": list(self.notes),
        }


def _eig_sorted(A: np.ndarray) -> np.ndarray:
    lam = np.linalg.eigvals(A)
    return lam[np.lexsort((lam.imag, lam.real))]


def slowest_mode_warning(lin: Linearization, duration: float) -> str | None:
    """A warning when the slowest closed-loop mode outlasts the simulation.

    Parameters
    ----------
    lin : Linearization
        The closed loop's linearization.
    duration : float
        The simulation's duration in seconds.

    Returns
    -------
    str or None
        The warning text, or None when every mode's time constant is at most `duration`.
    """
    tau = lin.slowest_time_constant
    if tau <= duration:
        return None
    lam, state = lin.slowest_mode()
    text = f"{lam.real:.3g}" + (f" {'+' if lam.imag >= 0 else '-'} {abs(lam.imag):.3g}i" if lam.imag else "")
    if not math.isfinite(tau):
        return (f"{lin.controller}: the linearized closed loop has a mode with Re lambda >= 0 (lambda = {text} 1/s, "
                f"mostly {state}): the equilibrium is not asymptotically stable and that mode never settles")
    return (f"{lin.controller}: the slowest closed-loop mode (lambda = {text} 1/s, mostly {state}) has a time "
            f"constant of {_duration_text(tau)}, longer than the simulation's {duration:g} s: the run ends before it "
            f"settles; {_slow_mode_advice(lin.controller, state)}")


def _duration_text(seconds: float) -> str:
    """Seconds, with hours or days beside them where they are many."""
    if seconds >= 2 * 86400:
        return f"{seconds:.3g} s ({seconds / 86400:.3g} days)"
    if seconds >= 2 * 3600:
        return f"{seconds:.3g} s ({seconds / 3600:.3g} h)"
    return f"{seconds:.3g} s"


def _slow_mode_advice(controller: str, state: str) -> str:
    """What to do about a slow mode, by what it mostly moves."""
    integrators = {"chi1": "eta1", "chi2": "eta2", "chi3": "eta3", "z": "eta4"}
    if controller == "IBISMC" and state in integrators:
        return (f"it is an integral mode: raise {integrators[state]} (the gain of {state}), or leave design.gains out "
                "(or write `gains: auto`) to have gains proposed whose integral modes are an LQR's, or run "
                "`ibismc-synth tune`, which ranks a gain set with an integral mode slower than a quarter of the run "
                "below every faster one")
    if controller == "IBISMC":
        return ("raise the kappa of that loop, leave design.gains out (or write `gains: auto`) to have gains "
                "proposed, or run `ibismc-synth tune`")
    return "weigh that coordinate more in design.lqr.Q"

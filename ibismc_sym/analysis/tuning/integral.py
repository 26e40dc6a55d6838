"""The slowest time constant of the closed loop's integral modes at the equilibrium, per gain set,
from the design's linear error dynamics (Case II): the search's measure of integral action that acts."""

from __future__ import annotations

import numpy as np
import sympy

from ibismc_sym.core.symbols import X
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["integral_time_constants"]


def integral_time_constants(synthesis: Synthesis, gains: np.ndarray) -> np.ndarray | None:
    """The slowest time constant of the closed loop's integral modes, per gain set (Case II).

    At the equilibrium the design's error dynamics are linear and block triangular
    (docs/method.md, section 9): -kappa4, -eta4 and the eigenvalues of
    [[-K + S, -N], [I, 0]] with K = diag(kappa1..3), N = diag(eta1..3) and S the skew
    coupling of e1, e2, e3 through 1 and H11(0).  Checked against the linearization of the
    generated code (tests/test_tuning.py).

    Parameters
    ----------
    synthesis : Synthesis
    gains : numpy.ndarray
        (G, 9) in GAIN_NAMES order.

    Returns
    -------
    numpy.ndarray or None
        (G,) -1 / max Re lambda (inf where a mode is not stable); None in Case I.
    """

    d = synthesis.design
    if d.case != "II":
        return None
    h = float(sympy.sympify(d.H11).subs({**synthesis.model.parameter_values(), **{x: 0 for x in X}}))
    G = gains.shape[0]
    k1, k2, k3, k4, _, e1, e2, e3, e4 = gains.T
    A = np.zeros((G, 6, 6))
    A[:, 0, 0], A[:, 1, 1], A[:, 2, 2] = -k1, -k2, -k3
    A[:, 0, 1], A[:, 1, 0], A[:, 1, 2], A[:, 2, 1] = 1.0, -1.0, h, -h
    A[:, 0, 3], A[:, 1, 4], A[:, 2, 5] = -e1, -e2, -e3
    A[:, 3, 0] = A[:, 4, 1] = A[:, 5, 2] = 1.0
    lam = np.linalg.eigvals(A).real.max(axis=1)
    lam = np.maximum(lam, np.maximum(-k4, -e4))
    with np.errstate(divide="ignore"):
        return np.where(lam < 0, -1.0 / lam, np.inf)

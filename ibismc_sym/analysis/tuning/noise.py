"""The law's gain from sensor noise to u at the equilibrium, per gain set, and the LQR baseline's
by the same measure (the ``low_noise`` constraint of the search).

Sensor noise reaches u through the law's gains on the estimated velocities: at rest,
sqrt((du/dp1' s1)^2 + (du/dp2' s2)^2) with s1, s2 the noise's standard deviations on p1 and p2,
from the CasADi Jacobian ``du_dq`` of the generated law, for a whole population at once.
"""

from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np

from ibismc_sym.codegen.casadi_export import functions
from ibismc_sym.codegen.law import law_expressions
from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.core.interface import flat_param_names
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.synthesis.lqr import LQRError, lqr_design
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["TuningError", "velocity_gains", "noise_gains", "lqr_noise_gain"]


class TuningError(IbismcError):
    """The search cannot run as asked (e.g. --low-noise without an LQR baseline)."""

    exit_status = ExitStatus.INTERNAL


def velocity_gains(synthesis: Synthesis, gains: np.ndarray, du_dq: ca.Function | None = None) -> np.ndarray:
    """The law's gains du/dp1' and du/dp2' at the equilibrium, per gain set.

    The CasADi Jacobian ``du_dq`` of the generated law at rest (q, chi, z and the reference 0),
    evaluated for all gain sets at once.

    Parameters
    ----------
    synthesis : Synthesis
    gains : numpy.ndarray
        (G, 9) in GAIN_NAMES order.
    du_dq : casadi.Function, optional
        The law's ``du_dq`` (`ibismc_sym.codegen.casadi_export.functions`), built if not given.

    Returns
    -------
    numpy.ndarray
        (G, 2)
    """
    le = law_expressions(synthesis)
    du_dq = functions(le)["du_dq"] if du_dq is None else du_dq
    names = flat_param_names(le.param_names)
    P = np.tile(np.array(le.flat_param_defaults, dtype=float), (gains.shape[0], 1))
    P[:, [names.index(n) for n in GAIN_NAMES]] = gains
    G = gains.shape[0]
    J = np.array(du_dq.map(G)(np.zeros((4, G)), np.zeros((3, G)), np.zeros((1, G)), np.zeros((5, G)),
                              P.T)).reshape(G, 4)
    return J[:, [1, 3]]


def noise_gains(synthesis: Synthesis, gains: np.ndarray, std: Sequence[float] | np.ndarray,
                du_dq: ca.Function | None = None) -> np.ndarray:
    """The law's gain from position noise to u through the estimated velocities, per gain set.

    At the equilibrium, sqrt((du/dp1' s1)^2 + (du/dp2' s2)^2) with s1, s2 the noise's standard
    deviations on p1 and p2: a filtered difference of noisy positions feeds each velocity
    noise proportional to its position's, and u takes it through the law's velocity gains
    (`velocity_gains`; the positions' own gains pass the noise unamplified and are left out).

    Parameters
    ----------
    synthesis : Synthesis
    gains : numpy.ndarray
        (G, 9) in GAIN_NAMES order.
    std : sequence of float
        (2,) noise standard deviations on (p1, p2).
    du_dq : casadi.Function, optional
        The law's ``du_dq``, built if not given.

    Returns
    -------
    numpy.ndarray
        (G,)
    """
    k = velocity_gains(synthesis, gains, du_dq)
    return np.hypot(k[:, 0] * std[0], k[:, 1] * std[1])


def lqr_noise_gain(synthesis: Synthesis, std: Sequence[float] | np.ndarray) -> float:
    """`noise_gains` of the LQR baseline: the same measure of its gain K.

    Parameters
    ----------
    synthesis : Synthesis
    std : sequence of float
        (2,) noise standard deviations on (p1, p2).

    Returns
    -------
    float

    Raises
    ------
    TuningError
        The linearization has no LQR (ibismc_sym.synthesis.lqr).
    """
    try:
        K = lqr_design(synthesis).K
    except LQRError as exc:
        raise TuningError(f"--low-noise compares the law with the LQR baseline, and there is none for "
                          f"this linearization: {exc}") from None
    return float(np.hypot(K[1] * std[0], K[3] * std[1]))

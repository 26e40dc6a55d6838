"""A Luenberger observer of the plant linearized at rest (`ibismc_sym.estimators.observer`): M places
the error dynamics (I - M C) Ad at e^(p h) for the stated continuous-time poles p, else four times
the LQR baseline's closed-loop poles.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ibismc_sym.estimators.kind import DesignInputs, EstimatorError, EstimatorKind, Setting
from ibismc_sym.estimators.observer import matrices, observer_design, observer_params, observer_state

__all__ = ["KIND"]


def _gain(settings: Mapping[str, Any], inputs: DesignInputs) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    _, _, Ad, Bd, C = matrices(inputs)
    poles: tuple[complex, ...] = tuple(settings["poles"])
    if not poles:
        poles = tuple(4.0 * complex(p) for p in inputs.lqr_poles())
    z = np.exp(np.asarray(poles, dtype=complex) * inputs.period)
    # scipy.signal's import costs 1-1.5 s (more than sympy's): only a model with a Luenberger observer pays it
    import scipy.signal
    try:
        placed = scipy.signal.place_poles(Ad.T, (C @ Ad).T, z)
    except (ValueError, np.linalg.LinAlgError) as err:
        raise EstimatorError(f"sensors.estimator.poles: the observer's poles cannot be placed ({err}): state "
                             "distinct poles, as many real or complex-conjugate pairs as the state has") from None
    M = placed.gain_matrix.T
    note = "Luenberger observer: continuous poles " + ", ".join(f"{complex(p):.4g}" for p in poles)
    return Ad, Bd, M, note


KIND = EstimatorKind(
    name="luenberger", rank=40, title="Luenberger observer", template="observer",
    settings=(Setting("poles", "poles", "the observer's four continuous-time poles (absent: four times the "
                      "LQR's)"),),
    differentiates=False, param_fields=observer_params, state_fields=observer_state, design=observer_design(_gain),
    arrays=("u_hist", "M"))

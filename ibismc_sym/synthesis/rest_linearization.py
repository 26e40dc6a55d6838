"""The IBISMC's closed loop linearized at rest, as a function of the gains, from the design alone.

The state is w = (x1..x4, chi1..chi3, z) of the regular form and

    x1' = x2,  x2' = H1(x),  x3' = x4,  x4' = H2(x) + G2(x) U(w),
    chi' = (e1, e2, e3),  z' = eta4 e4,

with U the designed law (ibismc_sym.synthesis.design), the reference at 0 and the parameters'
values.  The Jacobian at w = 0 is taken by complex-step differentiation of the design's
expressions (lambdified once; the imaginary part of f(w + i h e_j) / h is df/dw_j to the last
bit), so that the proposal's solver can ask for it hundreds of times in milliseconds; where an
expression holds a function that is not analytic (Abs, Max, a piecewise one), by central
differences instead.  The
switching term enters by its slope at sigma = 0 as the analysis's linearization takes it
(ibismc_sym.analysis.linearization): 0 for sign(sigma), 1/phi inside the boundary layer of sat and
tanh.  Its eigenvalues are those of `closed_loop_linearization` (a change of coordinates from q to
x does not move them); the test suite compares the two.

It lives in the synthesis because the proposed gains need it before any code exists; the
analysis's linearization, of the generated code, checks the result.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import sympy

from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, X, Z
from ibismc_sym.model.types import Model
from ibismc_sym.synthesis.design import Design
from ibismc_sym.synthesis.regular_form import RegularForm

__all__ = ["RestLinearization", "STATES"]

STATES = (*X, *CHI, Z)
_STEP = 1e-30  # complex step: no subtraction, so no cancellation however small
_CENTRAL_STEP = 1e-6  # central differences: truncation and rounding errors near 1e-12 relative
_NOT_ANALYTIC = (sympy.Abs, sympy.sign, sympy.Max, sympy.Min, sympy.Piecewise, sympy.Heaviside, sympy.floor,
                 sympy.ceiling)


class RestLinearization:
    """J(gains), the closed loop's Jacobian at rest in (x1..x4, chi1..chi3, z).

    Parameters
    ----------
    model : Model
        Its parameter values, switching function and boundary layer.
    rf : RegularForm
    design : Design
        The law, with the gains as symbols.
    """

    def __init__(self, model: Model, rf: RegularForm, design: Design):
        k4, k5 = KAPPA[3], KAPPA[4]
        slope = 0 if model.switching == "sign" else 1 / sympy.nsimplify(model.boundary_layer)
        # U with the switching function replaced by its slope at sigma = 0
        U = design.U0 - (design.a + k4 * (design.sigma + k5 * slope * design.sigma)) / design.b
        at_rest = {**model.parameter_values(), **{r: 0 for r in R}}
        exprs = [sympy.sympify(e).xreplace(at_rest) for e in (*design.e, U, rf.H1, rf.H2, rf.G2)]
        self._f = sympy.lambdify([list(STATES), [*KAPPA, *ETA]], exprs, modules="numpy", cse=True)
        self.complex_step = not any(e.has(*_NOT_ANALYTIC) for e in exprs)
        self.evaluations = 0

    def jacobian(self, gains: Sequence[float]) -> np.ndarray:
        """The Jacobian at rest for one gain set.

        Parameters
        ----------
        gains : sequence of float
            kappa1..kappa5, eta1..eta4 (GAIN_NAMES order).

        Returns
        -------
        numpy.ndarray
            (8, 8), in (x1..x4, chi1..chi3, z); NaN where the law is not finite at rest.
        """
        self.evaluations += 1
        gains = [float(g) for g in gains]
        with np.errstate(all="ignore"):
            if self.complex_step:
                values = [np.asarray(v, dtype=complex) * np.ones(8)
                          for v in self._f(list(np.eye(8) * (1j * _STEP)), gains)]
                slopes = [v.imag / _STEP for v in values]
            else:
                h = np.hstack([np.eye(8), -np.eye(8)]) * _CENTRAL_STEP
                values = [np.asarray(v, dtype=float) * np.ones(16) for v in self._f(list(h), gains)]
                slopes = [(v[:8] - v[8:]) / (2 * _CENTRAL_STEP) for v in values]
            G2_rest = float(np.real(self._f([0.0] * 8, gains)[7]))
        de1, de2, de3, de4, dU, dH1, dH2, _ = slopes
        A = np.zeros((8, 8))
        A[0, 1] = A[2, 3] = 1.0
        A[1] = dH1
        A[3] = dH2 + G2_rest * dU  # U = 0 at rest: G2's own derivative drops out
        A[4], A[5], A[6] = de1, de2, de3
        A[7] = gains[8] * de4
        return A

    def poles(self, gains: Sequence[float]) -> np.ndarray:
        """The eigenvalues of `jacobian`, sorted by modulus, then imaginary part.

        Parameters
        ----------
        gains : sequence of float

        Returns
        -------
        numpy.ndarray
            (8,) complex; NaN where the Jacobian is not finite.
        """
        A = self.jacobian(gains)
        if not np.all(np.isfinite(A)):
            return np.full(8, np.nan, dtype=complex)
        p = np.linalg.eigvals(A)
        return p[np.lexsort((p.imag, np.abs(p)))]

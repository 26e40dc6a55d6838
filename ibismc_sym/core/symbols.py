"""The symbols every stage shares, defined once.

The regular-form state x1..x4, the integrators chi1..chi3 and z, the reference
chain r0..r5, the gains kappa1..kappa5 and eta1..eta4, the transformed input U,
the sliding variable sigma, time t and the argument w of H12^-1.  Stages,
code generators and simulators import them from here and nowhere else.
"""

from __future__ import annotations

import sympy

__all__ = ["X", "CHI", "Z", "R", "KAPPA", "ETA", "U_SYM", "SIGMA", "T", "W", "GAIN_NAMES"]

X = sympy.symbols("x1:5", real=True)  # regular-form state (paper eq. 4)
CHI = sympy.symbols("chi1:4", real=True)  # integrators of e1, e2, e3
Z = sympy.Symbol("z", real=True)  # integral-sliding state
R = sympy.symbols("r0:6", real=True)  # reference and its derivatives; r5 only closes the chain
KAPPA = sympy.symbols("kappa1:6", real=True)
ETA = sympy.symbols("eta1:5", real=True)
# Internal symbols no model name can equal: a model may name a parameter U or w.
U_SYM = sympy.Dummy("U", real=True)  # transformed input
SIGMA = sympy.Symbol("sigma", real=True)
T = sympy.Symbol("t", real=True)
W = sympy.Dummy("w", real=True)  # argument of H12^-1

GAIN_NAMES = tuple(str(s) for s in (*KAPPA, *ETA))

"""ibismc-sym: integral backstepping integral sliding mode control, derived with sympy."""

__version__ = "0.1.0"

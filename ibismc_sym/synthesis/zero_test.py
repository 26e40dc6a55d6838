"""Exact zero tests by evaluation at random points modulo a prime (Schwartz-Zippel).

An expression built from the model (sums, products, integer powers, rational constants,
trigonometric and other functions of the state, the parameters and the gains) is a rational
function once each sin(a), cos(a), tan(a) is written in t_a = tan(a/2):

    sin a = 2 t/(1 + t^2),  cos a = (1 - t^2)/(1 + t^2),  tan a = 2 t/(1 - t^2)

(so sin^2 + cos^2 = 1 holds exactly), and every other function value, every symbol, and pi are
independent variables (so is any other node: a square root, a piecewise function: an identity in
independent variables holds whatever their values).  Its value at a point with coordinates drawn
uniformly from the integers modulo the prime P = 2^61 - 1 is computed exactly in that field, node by
node over the expression's tree (shared subtrees once).  Along the tree a degree bound D of a
numerator is carried (a sum of fractions over the product of their denominators, and so on).  If the
expression is not identically zero, that numerator is a nonzero polynomial of degree at most D,
which vanishes at a uniformly random point with probability at most D/P (Schwartz-Zippel lemma); at
k independent points, at most (D/P)^k.  A point where a denominator vanishes is drawn again.

The test is one-sided as the certificate needs it: "zero" is a proof with the stated probability of
error; "not zero" means that the expression is not zero as a rational function of independent
atoms, which may still be zero through relations the atoms have (sin(2a) and sin(a), a function
and its inverse): the caller then tries another method.  The points are drawn from a generator
seeded by `SEED`: the same expression gets the same verdict on every machine.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Iterable

import sympy

__all__ = ["PRIME", "POINTS", "SEED", "MAX_DEGREE_FRACTION", "ZeroTest", "Unsupported", "zero_test"]

PRIME = 2**61 - 1  # a Mersenne prime: Python's integers do the field's arithmetic exactly
POINTS = 2  # independent points: the error probability is (D/P)^POINTS
SEED = 20260528
# a degree bound above this fraction of P makes the lemma's bound useless: the test declines
MAX_DEGREE_FRACTION = 1e-6


class Unsupported(Exception):
    """A node the evaluation cannot represent (a relation, a non-integer power of a variable, ...)."""


class _Pole(Exception):
    """A denominator vanished at the drawn point: draw another."""


@dataclass(frozen=True)
class ZeroTest:
    """The verdict of `zero_test`.

    Parameters
    ----------
    zero : bool
        The expression vanished at every point (a proof, but for `probability`).
    degree : int
        The bound of its numerator's degree in the variables.
    points : int
        How many points it was evaluated at.
    probability : float
        For ``zero``: the bound (degree/P)^points of the probability that a nonzero expression
        vanished at every point; 0 where the expression is zero as built.
    """

    zero: bool
    degree: int
    points: int
    probability: float

    @property
    def method(self) -> str:
        """The method, as synthesis.json and derivation.md state it."""
        return (f"exact (Schwartz-Zippel: {self.points} random points modulo 2^61 - 1, numerator degree <= "
                f"{self.degree}, error probability <= {self.probability:.1e})")


def _inverse(v: int) -> int:
    if v % PRIME == 0:
        raise _Pole()
    return pow(v, PRIME - 2, PRIME)


def _rational(value: sympy.Rational) -> int:
    return value.p % PRIME * _inverse(value.q) % PRIME


class _Evaluator:
    """The expression's value mod P at one point, and its degree bound, node by node."""

    def __init__(self, rng: random.Random):
        self.rng = rng
        self.atoms: dict[object, int] = {}
        self.values: dict[sympy.Basic, int] = {}
        self.degrees: dict[sympy.Basic, tuple[int, int]] = {}

    def _atom(self, node: object) -> int:
        if node not in self.atoms:
            self.atoms[node] = self.rng.randrange(PRIME)
        return self.atoms[node]

    def __call__(self, expr: sympy.Basic) -> tuple[int, tuple[int, int]]:
        stack: list[tuple[sympy.Basic, bool]] = [(expr, False)]
        while stack:
            node, ready = stack.pop()
            if node in self.values:
                continue
            leaf = self._leaf(node)
            if leaf is not None:
                self.values[node], self.degrees[node] = leaf
                continue
            children = self._children(node)
            if not ready:
                stack.append((node, True))
                stack.extend((c, False) for c in children if c not in self.values)
                continue
            self.values[node], self.degrees[node] = self._combine(node, children)
        return self.values[expr], self.degrees[expr]

    def _leaf(self, node: sympy.Basic) -> tuple[int, tuple[int, int]] | None:
        if node.is_Rational:
            return _rational(node), (0, 0)
        if node.is_Float:
            return _rational(sympy.Rational(node)), (0, 0)
        if node.is_Symbol or node.is_NumberSymbol:
            return self._atom(node), (1, 0)
        if isinstance(node, (sympy.sin, sympy.cos, sympy.tan)):
            t = self._atom(("tan(a/2)", node.args[0]))
            t2 = t * t % PRIME
            if isinstance(node, sympy.sin):
                return 2 * t * _inverse(1 + t2) % PRIME, (1, 2)
            if isinstance(node, sympy.cos):
                return (1 - t2) * _inverse(1 + t2) % PRIME, (2, 2)
            return 2 * t * _inverse(1 - t2) % PRIME, (1, 2)
        if isinstance(node, (sympy.Add, sympy.Mul)) or node.is_Pow and node.exp.is_Integer:
            return None
        if not isinstance(node, sympy.Expr):
            raise Unsupported(f"{type(node).__name__}")
        # anything else (exp, atanh, sign, Max, G(x), sqrt(x), ...) is an independent variable: an
        # identity in independent variables holds whatever values they take
        return self._atom(node), (1, 0)

    @staticmethod
    def _children(node: sympy.Basic) -> tuple[sympy.Basic, ...]:
        return (node.base,) if node.is_Pow else node.args

    def _combine(self, node: sympy.Basic, children: Iterable[sympy.Basic]) -> tuple[int, tuple[int, int]]:
        vals = [self.values[c] for c in children]
        degs = [self.degrees[c] for c in children]
        if node.is_Add:
            total = sum(d for _, d in degs)
            return sum(vals) % PRIME, (max(n + total - d for n, d in degs), total)
        if node.is_Mul:
            v = 1
            for x in vals:
                v = v * x % PRIME
            return v, (sum(n for n, _ in degs), sum(d for _, d in degs))
        k = int(node.exp)
        (n, d), = degs
        if k >= 0:
            return pow(vals[0], k, PRIME), (k * n, k * d)
        return pow(_inverse(vals[0]), -k, PRIME), (-k * d, -k * n)


def zero_test(expr: sympy.Expr, points: int = POINTS, seed: int = SEED) -> ZeroTest | None:
    """Whether `expr` is identically zero as a rational function of its atoms (module docstring).

    Parameters
    ----------
    expr : sympy.Expr
    points : int, optional
        Independent points to evaluate at.
    seed : int, optional
        Seeds the points.

    Returns
    -------
    ZeroTest or None
        None where the expression holds a node the evaluation cannot represent, its degree bound
        is too large for the lemma to say anything, or every drawn point met a pole.
    """
    expr = sympy.sympify(expr)
    if expr == 0:
        return ZeroTest(True, 0, 0, 0.0)
    rng = random.Random(seed)
    degree = 0
    done = 0
    for _ in range(4 * points):
        evaluator = _Evaluator(rng)
        try:
            value, (degree, _) = evaluator(expr)
        except _Pole:
            continue
        except (Unsupported, RecursionError, TypeError, ValueError):
            return None
        if degree > MAX_DEGREE_FRACTION * PRIME:
            return None
        if value != 0:
            return ZeroTest(False, degree, done + 1, 1.0)
        done += 1
        if done == points:
            return ZeroTest(True, degree, points, float((degree / PRIME) ** points))
    return None

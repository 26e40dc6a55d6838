"""The common subexpression elimination of the generated code, and the order of its temporaries.

`cse_stage` runs `sympy.cse` over the joint list of a stage's outputs, with a preprocessing
that writes sums with fewer multiplications, then again until the count of operations stops
falling; what sympy leaves behind (copies, negations, equal temporaries, x**-k where 1/x is
computed) is rewritten, and the temporaries are ordered so that the libm calls come first.
`tan_to_sin_cos` is the rewriting that saves a libm call before the CSE runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import AbstractSet, Mapping, Sequence

import sympy
from sympy.simplify import cse_opts

from ibismc_sym.codegen.law_symbols import INLINE_FUNCTIONS, CodegenError

__all__ = ["CSE_OPTIMIZATIONS", "Stage", "computed_angles", "tan_to_sin_cos", "cse_stage"]


def _collect_factors(expr):
    """Preprocessing for sympy.cse: sums written with fewer multiplications.

    c**n (a/c**k + b) is distributed so that the powers of c cancel; then a x + a y + z
    becomes a (x + y) + z, greedily by the factor that most terms of a sum share.
    """
    def factors(term):
        return {f.as_base_exp()[0] for f in sympy.Mul.make_args(term)
                if not f.is_Number and f.as_base_exp()[1].is_Integer and f.as_base_exp()[1] > 0}

    def collect(terms):
        counts: dict[sympy.Expr, int] = {}
        for t in terms:
            for f in factors(t):
                counts[f] = counts.get(f, 0) + 1
        best = max(counts, key=lambda f: (counts[f], sympy.default_sort_key(f)), default=None)
        if best is None or counts[best] < 2:
            return sympy.Add(*terms)
        inner = [t / best for t in terms if best in factors(t)]
        rest = [t for t in terms if best not in factors(t)]
        return sympy.Add(sympy.Mul(best, collect(inner), evaluate=False), collect(rest))

    def cancel(m):
        for add in (a for a in m.args if a.is_Add):
            for f in m.args:
                base, e = f.as_base_exp()
                if f is not add and not f.is_Number and e.is_Integer and e > 0 and any(
                        sympy.S(t.as_powers_dict().get(base, 0)).is_negative for t in add.args):
                    rest = [a for a in m.args if a is not add and a is not f]
                    return sympy.Mul(*rest, sympy.Add(*(f * t for t in add.args)))
        return m
    expr = sympy.sympify(expr).replace(lambda n: n.is_Mul, cancel)
    return expr.replace(lambda n: n.is_Add, lambda n: collect(list(n.args)))



# sympy.cse's "basic" optimizations with _collect_factors for factor_terms, which pulls
# rational factors out of sums (x4 + c (3 k3 e3 + 3 g e2 + ...)/3): a multiplication per term.
CSE_OPTIMIZATIONS = [(cse_opts.sub_pre, cse_opts.sub_post), (_collect_factors, None)]


@dataclass(frozen=True)
class Stage:
    """One CSE'd block: temporaries (symbol, expr) in order, then the outputs.

    Parameters
    ----------
    outputs : tuple of str
        The outputs' names.
    exprs : tuple of sympy.Expr
        The outputs before CSE.
    temps : tuple of (sympy.Symbol, sympy.Expr)
        The temporaries, in order.
    reduced : tuple of sympy.Expr
        The outputs in the temporaries.
    """

    outputs: tuple[str, ...]
    exprs: tuple[sympy.Expr, ...]  # before CSE
    temps: tuple[tuple[sympy.Symbol, sympy.Expr], ...]
    reduced: tuple[sympy.Expr, ...]  # outputs in the temporaries

    @property
    def ops_before(self) -> int:
        """``sympy.count_ops`` of the outputs before CSE."""
        return int(sum(sympy.count_ops(e) for e in self.exprs))

    @property
    def ops_after(self) -> int:
        """``sympy.count_ops`` of the temporaries and the reduced outputs after CSE."""
        return int(sum(sympy.count_ops(v) for _, v in self.temps) + sum(sympy.count_ops(r) for r in self.reduced))


def computed_angles(context: Sequence[sympy.Expr]) -> frozenset[sympy.Expr]:
    """The arguments a of every sin(a) and cos(a) in the expressions.

    Parameters
    ----------
    context : sequence of sympy.Expr
        Every expression the generated code computes.

    Returns
    -------
    frozenset of sympy.Expr
    """
    have: set[sympy.Expr] = set()
    for e in context:
        have |= {f.args[0] for f in sympy.sympify(e).atoms(sympy.sin, sympy.cos)}
    return frozenset(have)


def tan_to_sin_cos(expr: sympy.Expr, context: Sequence[sympy.Expr] | AbstractSet[sympy.Expr]) -> sympy.Expr:
    """tan(a) -> sin(a)/cos(a) where sin(a) or cos(a) is computed anyway: one libm call less.

    Parameters
    ----------
    expr : sympy.Expr
        The expression to rewrite.
    context : sequence of sympy.Expr, or set
        Every expression the generated code computes (where sin(a), cos(a) are looked for), or
        the angles `computed_angles` found in them (a set: scanned once for many expressions).

    Returns
    -------
    sympy.Expr
    """
    have = context if isinstance(context, AbstractSet) else computed_angles(context)

    def tan2(t):  # (c, a) if t is c*tan(a)**2 with a number c and sin(a) or cos(a) computed anyway
        c, rest = t.as_coeff_Mul()
        if rest.is_Pow and rest.exp == 2 and isinstance(rest.base, sympy.tan) and rest.base.args[0] in have:
            return c, rest.base.args[0]
        return None

    def sec2(n):  # c + c*tan(a)**2 + rest -> c*cos(a)**-2 + rest
        for t in n.args:
            ca = tan2(t)
            if ca is not None and ca[0] in n.args:
                rest = [a for a in n.args if a is not t]
                rest.remove(ca[0])
                return sympy.Add(ca[0] * sympy.cos(ca[1]) ** -2, *rest)
        return n
    expr = expr.replace(lambda n: n.is_Add and any(tan2(t) is not None for t in n.args), sec2)
    return expr.replace(lambda n: isinstance(n, sympy.tan) and n.args[0] in have,
                        lambda n: sympy.sin(n.args[0]) / sympy.cos(n.args[0]))


def cse_stage(outputs: Sequence[str], exprs: Sequence[sympy.Expr], prefix: str,
              named: Mapping[sympy.Symbol, int] | None = None,
              defs: Mapping[sympy.Symbol, sympy.Expr] | None = None) -> Stage:
    """CSE over the joint list.

    `named` maps a symbol to the index of the output it stands for: the law's
    sign(sigma) is written with the symbol SIGMA, and the output sigma's value
    is scheduled as a temporary right where its dependencies are ready, so
    sigma is computed once and the switching term sees exactly that value.

    Parameters
    ----------
    outputs : sequence of str
        The outputs' names.
    exprs : sequence of sympy.Expr
        The outputs' expressions, in the order of `outputs`.
    prefix : str
        The temporaries' names are this and a number.
    named : mapping of sympy.Symbol to int, optional
        A symbol the expressions use for an output -> that output's index.
    defs : mapping of sympy.Symbol to sympy.Expr, optional
        Symbols the expressions use for a value that is not an output (x1 in q, e1, ...)
        -> that value; each becomes a temporary of that name.

    Returns
    -------
    Stage
    """
    named = dict(named or {})
    defs = dict(defs or {})
    symbols = sympy.numbered_symbols(prefix, real=True)
    temps, reduced = sympy.cse([*exprs, *defs.values()], symbols=symbols, optimizations=CSE_OPTIMIZATIONS,
                               order="canonical")
    temps, reduced = list(temps), list(reduced)
    for sym, value in zip(defs, reduced[len(exprs):]):
        temps.append((sym, value))
    reduced = reduced[:len(exprs)]
    for sym, index in named.items():
        temps.append((sym, reduced[index]))
        reduced[index] = sym
    temps, reduced = _reuse(temps, reduced, keep={*named, *defs})
    # More passes: the named values (e4, sigma, b, U, ...) are outputs only after the first,
    # and what they share with the rest is found now; stop when nothing improves.
    def ops(temps, reduced):
        return sum(sympy.count_ops(v) for _, v in temps) + sum(sympy.count_ops(r) for r in reduced)
    best = ops(temps, reduced)
    for _ in range(3):
        syms = [sym for sym, _ in temps]
        more, values = sympy.cse([*(v for _, v in temps), *reduced], symbols=symbols,
                                 optimizations=CSE_OPTIMIZATIONS, order="canonical")
        new = _reuse([*more, *zip(syms, values[:len(syms)])], values[len(syms):], keep={*named, *defs})
        count = ops(*new)
        if count >= best:
            break
        (temps, reduced), best = new, count
    return Stage(tuple(outputs), tuple(exprs), _schedule(temps), tuple(reduced))


def _reuse(temps, reduced, keep):
    """What sympy.cse leaves behind, until nothing changes.

    Rewrites every temporary and output with the temporaries whose value it contains; merges
    equal temporaries (into the one in `keep`, else the first); writes out copies (t1 = t0)
    and negations (t1 = -t0, so that -(a - b) and b - a meet); writes x**-k as r**k where
    r = 1/x is computed, a product instead of a division.
    """
    temps, reduced = list(temps), list(reduced)
    for _ in range(100):
        value_of = {}
        for sym, value in temps:
            if value.args and (value not in value_of or sym in keep):
                value_of[value] = sym
        rename = {sym: value_of[value] for sym, value in temps
                  if value in value_of and value_of[value] != sym and sym not in keep}
        rename.update({sym: value for sym, value in temps
                       if sym not in keep and sym not in rename and (value.is_Symbol or (-value).is_Symbol)})
        while any(v.free_symbols & rename.keys() for v in rename.values()):  # t2 = t1, t1 = -t0
            rename = {sym: v.xreplace(rename) for sym, v in rename.items()}
        value_of = {value: sym for value, sym in value_of.items() if sym not in rename}

        recip = {v.base: sym for sym, v in temps if v.is_Pow and v.exp == -1 and v.base.is_Symbol}
        recip.update({sym: recip[v.base] ** v.exp for sym, v in temps
                      if v.is_Pow and v.base in recip and v.exp.is_Integer and v.exp > 0})

        def inverse(e):  # x**-k -> r**k, (x**n)**-k -> r**(n k)
            return e.replace(lambda n: n.is_Pow and n.base in recip and n.exp.is_Integer and n.exp < 0
                             and not (n.exp == -1 and recip[n.base].is_Symbol),
                             lambda n: recip[n.base] ** -n.exp)

        def rewrite(e):
            e = inverse(e.xreplace(rename))
            return e.func(*[a.xreplace(value_of) for a in e.args]) if e.args else e.xreplace(value_of)
        new = [(sym, rewrite(value)) for sym, value in temps if sym not in rename]
        new_reduced = [inverse(r.xreplace(rename)).xreplace(value_of) for r in reduced]
        if new == temps and new_reduced == reduced:
            break
        temps, reduced = new, new_reduced
    return temps, reduced


def _schedule(temps: list[tuple[sympy.Symbol, sympy.Expr]]) -> tuple[tuple[sympy.Symbol, sympy.Expr], ...]:
    """Order the temporaries so that each comes after those it uses (stable: CSE order kept).

    The libm calls and what they need come first: every floating-point register is
    caller-saved, so each value live across a call is spilled and reloaded.
    """
    defined = {sym for sym, _ in temps}
    value = dict(temps)
    first = {sym for sym, expr in temps if any(not isinstance(f, INLINE_FUNCTIONS)
                                               for f in expr.atoms(sympy.Function))}
    stack = list(first)
    while stack:
        for dep in value[stack.pop()].free_symbols & defined - first:
            first.add(dep)
            stack.append(dep)
    done: set[sympy.Symbol] = set()
    pending = list(temps)
    order = []
    while pending:
        ready = [i for i, (sym, expr) in enumerate(pending) if not (expr.free_symbols & defined) - done]
        if not ready:
            raise CodegenError("cyclic temporaries in the CSE")
        i = next((i for i in ready if pending[i][0] in first), ready[0])
        order.append(pending[i])
        done.add(pending[i][0])
        del pending[i]
    return tuple(order)

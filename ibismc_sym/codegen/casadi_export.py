"""CasADi export: SX Functions law, errors and du_dq built from the sympy trees, serialized.

The sympy expressions (the same CSE'd stages the C and Python are printed
from) are walked node by node into casadi.SX operations; no strings, no eval.

    law(q[4], chi[3], z, ref[5], params[n]) -> (u, U, sigma, e[4], x[4], b, u_raw)
    errors(q, chi, z, ref, params)          -> (e[4], sigma)
    du_dq(q, chi, z, ref, params)           -> (J[1x4])   Jacobian of u_raw with respect to q

params is the flat vector in LawExpressions.flat_param_names order (model parameters,
kappa1..5, eta1..4, u_limit, b_min, state_limit, lqr_k1..4).  u is u_raw clamped to +-u_limit
where u_limit > 0; the status logic of the C step (non-finite input, singular, the lqr fallback of
design.singular) is not in the graph; the floor of design.singular is (it is in the law).

The file holds the list [law, errors, du_dq]: `load(path)` returns them by name.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

import casadi as ca
import sympy

from ibismc_sym.codegen.law import LawExpressions
from ibismc_sym.codegen.law_symbols import B_MIN, LAW_OUTPUTS, FloorB
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, Z
from ibismc_sym.synthesis.antiderivative import SeriesData, SeriesG

__all__ = ["FUNCTION_NAMES", "SympyToCasadi", "functions", "serialize", "pack_functions", "load", "loads"]

FUNCTION_NAMES = ("law", "errors", "du_dq")


def _unary(ca):
    return {
        sympy.sin: ca.sin, sympy.cos: ca.cos, sympy.tan: ca.tan,
        sympy.asin: ca.asin, sympy.acos: ca.acos, sympy.atan: ca.atan,
        sympy.sinh: ca.sinh, sympy.cosh: ca.cosh, sympy.tanh: ca.tanh,
        sympy.asinh: ca.asinh, sympy.acosh: ca.acosh, sympy.atanh: ca.atanh,
        sympy.exp: ca.exp, sympy.log: ca.log, sympy.Abs: ca.fabs, sympy.sign: ca.sign,
    }


class SympyToCasadi:
    """Walks sympy trees into casadi SX; shared subtrees are converted once.

    Calling the object converts one expression; the memo is kept across calls, so the CSE
    temporaries, once added to `env`, are converted once for every expression that uses them.

    Parameters
    ----------
    env : mapping of sympy.Symbol to casadi.SX
        The value of every symbol the expressions may contain.

    Raises
    ------
    ValueError
        On call: a symbol not in `env`, a non-real constant, or a function with no CasADi
        counterpart.
    """

    def __init__(self, env: Mapping[sympy.Symbol, object]):
        self.ca = ca
        self.env = dict(env)
        self.memo: dict[sympy.Basic, object] = {}
        self.unary = _unary(ca)

    def __call__(self, expr: sympy.Expr):
        # iterative post-order traversal: no recursion limit on deep trees
        ca = self.ca
        stack = [(sympy.sympify(expr), False)]
        while stack:
            node, ready = stack.pop()
            if node in self.memo:
                continue
            if node.is_Symbol:
                try:
                    self.memo[node] = self.env[node]
                except KeyError:
                    raise ValueError(f"no CasADi value for the symbol {node}") from None
                continue
            if isinstance(node, SeriesData):  # read by its SeriesG, never a value of its own
                self.memo[node] = None
                continue
            if node.is_Number or node.is_NumberSymbol:
                if not node.is_real:
                    raise ValueError(f"non-real constant {node}")
                self.memo[node] = ca.SX(float(node))
                continue
            if not ready:
                stack.append((node, True))
                stack.extend((a, False) for a in node.args if a not in self.memo)
                continue
            args = [self.memo[a] for a in node.args]
            self.memo[node] = self._apply(node, args)
        return self.memo[sympy.sympify(expr)]

    def _apply(self, node, args):
        ca = self.ca
        if node.is_Add:
            out = args[0]
            for a in args[1:]:
                out = out + a
            return out
        if node.is_Mul:
            out = args[0]
            for a in args[1:]:
                out = out * a
            return out
        if node.is_Pow:
            base, exp = node.args
            if exp.is_Integer:
                n = int(exp)
                if n == -1:
                    return 1 / args[0]
                return ca.constpow(args[0], n)
            if exp == sympy.S.Half:
                return ca.sqrt(args[0])
            return ca.power(args[0], args[1])
        func = type(node)
        if func in self.unary:
            return self.unary[func](args[0])
        if func is sympy.atan2:
            return ca.atan2(args[0], args[1])
        if func is SeriesG:  # Clenshaw's recurrence, in the order of the C and the Python
            s = node.series
            t = (args[0] - s.mid) * s.scale
            t2 = 2.0 * t
            c = s.coefficients
            c0, c1 = ca.SX(c[-2]), ca.SX(c[-1])
            for k in range(3, len(c) + 1):
                c0, c1 = c[-k] - c1, c0 + c1 * t2
            return c0 + c1 * t
        if func is FloorB:  # as the C macro: b, or b_min with the sign of b (+b_min for b = 0)
            b, m = args
            return ca.if_else(ca.fabs(b) >= m, b, ca.if_else(b < 0, -m, m))
        if func is sympy.Max or func is sympy.Min:
            op = ca.fmax if func is sympy.Max else ca.fmin
            out = args[0]
            for a in args[1:]:
                out = op(out, a)
            return out
        raise ValueError(f"no CasADi operation for {func.__name__}")


def functions(le: LawExpressions) -> dict[str, Any]:
    """The CasADi Functions law, errors and du_dq of the controller.

    Parameters
    ----------
    le : LawExpressions
        The controller's CSE'd stages, printed from the same trees as the C and Python.

    Returns
    -------
    dict of str to casadi.Function
        ``"law"``, ``"errors"`` and ``"du_dq"``, with the inputs and outputs of the module
        docstring.

    Raises
    ------
    ValueError
        An expression contains what `SympyToCasadi` cannot convert.
    """
    q = ca.SX.sym("q", 4)
    chi = ca.SX.sym("chi", 3)
    z = ca.SX.sym("z")
    ref = ca.SX.sym("ref", 5)
    params = ca.SX.sym("params", len(le.flat_param_names))
    env = {s: q[i] for i, s in enumerate(le.q_symbols)}
    env.update({s: chi[i] for i, s in enumerate(CHI)})
    env[Z] = z
    env.update({s: ref[i] for i, s in enumerate(R[:5])})
    names = le.flat_param_names
    env.update({s: params[names.index(n)] for s, n in zip(le.param_symbols, le.param_names)})
    env.update({s: params[names.index(f"kappa{i + 1}")] for i, s in enumerate(KAPPA)})
    env.update({s: params[names.index(f"eta{i + 1}")] for i, s in enumerate(ETA)})
    env[B_MIN] = params[names.index("b_min")]
    walk = SympyToCasadi(env)
    for sym, e in le.x_stage.temps:
        walk.env[sym] = walk(e)
    for sym, e in le.law_stage.temps:
        walk.env[sym] = walk(e)
    x = [walk(e) for e in le.x_stage.reduced]  # q entries, or x1, x2 defined among the temporaries
    y = dict(zip(LAW_OUTPUTS, (walk(e) for e in le.law_stage.reduced)))
    u_limit = params[names.index("u_limit")]
    u_raw = y["u"]
    u = ca.if_else(u_limit > 0, ca.fmin(ca.fmax(u_raw, -u_limit), u_limit), u_raw)
    e = ca.vertcat(y["e1"], y["e2"], y["e3"], y["e4"])
    inputs = [q, chi, z, ref, params]
    in_names = ["q", "chi", "z", "ref", "params"]
    law = ca.Function("law", inputs, [u, y["U"], y["sigma"], e, ca.vertcat(*x), y["b"], u_raw],
                      in_names, ["u", "U", "sigma", "e", "x", "b", "u_raw"])
    errors = ca.Function("errors", inputs, [e, y["sigma"]], in_names, ["e", "sigma"])
    du_dq = ca.Function("du_dq", inputs, [ca.jacobian(u_raw, q)], in_names, ["du_dq"])
    return {"law": law, "errors": errors, "du_dq": du_dq}


def serialize(le: LawExpressions) -> bytes:
    """The bytes of <name>.casadi: the Function list [law, errors, du_dq].

    Parameters
    ----------
    le : LawExpressions
        The controller's expressions (see `functions`).

    Returns
    -------
    bytes
        The output of casadi.FileSerializer, written through a temporary file that is removed.
    """
    fs = functions(le)
    return pack_functions([fs[n] for n in FUNCTION_NAMES])


def pack_functions(fs: list) -> bytes:
    """The bytes casadi.FileSerializer writes for a list of Functions.

    Parameters
    ----------
    fs : list of casadi.Function

    Returns
    -------
    bytes
        Written through a temporary file that is removed (CasADi serializes to a path only).
    """
    fd, tmp = tempfile.mkstemp(suffix=".casadi")
    os.close(fd)
    try:
        s = ca.FileSerializer(tmp)
        s.pack(list(fs))
        del s  # flushes and closes the file
        return Path(tmp).read_bytes()
    finally:
        os.unlink(tmp)


def load(path: str | os.PathLike) -> dict[str, object]:
    """The Functions of a <name>.casadi file, by name.

    Parameters
    ----------
    path : str or os.PathLike
        A file written from `serialize`.

    Returns
    -------
    dict of str to casadi.Function
        Keyed by each Function's name (`FUNCTION_NAMES` for a file of this module).
    """
    d = ca.FileDeserializer(str(path))
    fs = d.unpack()
    return {f.name(): f for f in fs}


def loads(data: bytes) -> dict[str, Any]:
    """The Functions of the content of a <name>.casadi file, by name (read through a temporary file).

    Parameters
    ----------
    data : bytes
        What `serialize` returned.

    Returns
    -------
    dict of str to casadi.Function
    """
    fd, tmp = tempfile.mkstemp(suffix=".casadi")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        return load(tmp)
    finally:
        os.unlink(tmp)

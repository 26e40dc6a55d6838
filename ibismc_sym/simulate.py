"""Closed-loop simulation the way firmware runs it.

The plant is the model's own equations (paper eq. 2) in physical coordinates,
integrated by fixed-step RK4 with `substeps` steps per controller period (a
compiled C kernel where a C compiler is found, else generated Python on
`math` scalars).  The controller is sampled every `controller_period`; its
physical output u is held constant over the period (zero-order hold) and
limited to |u| <= input_limit.  Within a period the plant recomputes the
transformed input U from the held u and the evolving state (U = u + m l
theta'^2 sin theta for the cart), as the real actuator would.

The disturbance of `simulation.disturbance` is added to the named
coordinate's acceleration, evaluated on the true state.

A run ends early, with its status and time, when the state is not finite
("diverged"), leaves the validity domain ("left_domain") or the controller
reports a fault ("controller_fault").
"""

from __future__ import annotations

import ctypes
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np
import sympy

from .design import CHI, ETA, KAPPA, R, T, Z
from .model import GAIN_NAMES
from .regular_form import X

# Controller status bits, as in the generated code (C header and Python module).
# Saturation is informational; any other bit is a fault that ends the run.
STATUS_OK = 0
STATUS_NONFINITE = 1  # non-finite input, or a non-finite result
STATUS_OUT_OF_DOMAIN = 2
STATUS_SINGULAR = 4
STATUS_SATURATED = 8
STATUS_STATE_LIMIT = 16
STATUS_BAD_PARAMS = 32

RUN_OK = "ok"
RUN_DIVERGED = "diverged"
RUN_LEFT_DOMAIN = "left_domain"
RUN_FAULT = "controller_fault"

DEFAULT_SUBSTEPS = 4
DIVERGENCE_BOUND = 1e6  # |state| beyond this counts as diverged
B_MIN_FRACTION = 1e-3  # |b| below this fraction of |b| at rest: singular (as the generated code)


@runtime_checkable
class Controller(Protocol):
    """What a controller backend provides (generated Python, C via ctypes, CasADi, sympy)."""

    u: float  # physical input, saturated
    U: float  # transformed input consistent with u
    sigma: float
    e: Sequence[float]  # e1..e4
    x: Sequence[float]  # regular-form state
    status: int

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> None: ...

    def step(self, q: Sequence[float], ref: Sequence[float] | None = None, dt: float = 0.0) -> float: ...


STATUS_NAMES = {STATUS_NONFINITE: "non-finite input or result", STATUS_OUT_OF_DOMAIN: "state out of the domain",
                STATUS_SINGULAR: "singular law (|b| below b_min, or a non-finite value)",
                STATUS_SATURATED: "saturated", STATUS_STATE_LIMIT: "integrator state limit",
                STATUS_BAD_PARAMS: "bad parameters"}


def describe_status(status: int) -> str:
    """The names of the bits set in a controller status."""
    names = [text for bit, text in STATUS_NAMES.items() if int(status) & bit]
    return ", ".join(names) if names else "ok"


# ---------------------------------------------------------------------------------------
# Helpers on the synthesis
# ---------------------------------------------------------------------------------------

def _parameter_values(synthesis, params: Mapping[str, float] | None) -> dict[str, float]:
    values = dict(synthesis.model.parameters)
    for k, v in (params or {}).items():
        if k in values:
            values[k] = float(v)
    return values


def _gain_values(synthesis, params: Mapping[str, float] | None) -> dict[str, float]:
    gains = {n: float(synthesis.model.gains.get(n, 0.0)) for n in GAIN_NAMES}
    for k, v in (params or {}).items():
        if k in gains:
            gains[k] = float(v)
    return gains


def input_maps(synthesis) -> tuple[sympy.Expr, sympy.Expr, sympy.Symbol, sympy.Symbol]:
    """(u as a function of U and q, U as a function of u and q, U symbol, u symbol)."""
    m = synthesis.model
    U = m.symbol(m.transformed_input)
    u = m.symbol(m.physical_input)
    u_of_U = sympy.sympify(m.physical_input_expr)
    sols = sympy.solve(sympy.Eq(u, u_of_U), U, dict=True)
    if len(sols) != 1:
        raise ValueError(f"the input map u = {u_of_U} is not uniquely invertible for {U}")
    return u_of_U, sols[0][U], U, u


def reference_function(synthesis) -> Callable[[float], tuple[float, ...]]:
    """t -> (r0..r4) with the model's parameter values; a constant tuple where it is constant."""
    chain = [sympy.sympify(r).subs(synthesis.model.parameter_values()) for r in synthesis.design.reference_chain]
    if all(not r.free_symbols for r in chain):
        const = tuple(float(r) for r in chain)
        fn = lambda t: const  # noqa: E731
        fn.constant = True  # type: ignore[attr-defined]
        return fn
    f = sympy.lambdify(T, chain, modules="math")
    fn2 = lambda t: tuple(float(v) for v in f(t))  # noqa: E731
    fn2.constant = False  # type: ignore[attr-defined]
    return fn2


def plant_accelerations(synthesis, with_disturbance: bool = True) -> tuple[sympy.Expr, sympy.Expr]:
    """(p1'', p2'') in the physical state, the held physical input u, t and the parameters."""
    m = synthesis.model
    _, U_of_u, Usym, _ = input_maps(synthesis)
    a1 = m.M11 + m.M12 * Usym
    a2 = m.M21 + m.M22 * Usym
    if with_disturbance:
        to_q = dict(zip(X, synthesis.regular_form.q_to_x))
        sim_t = m.symbol("t")
        for name, expr in m.simulation.disturbance.items():
            d = sympy.sympify(expr).xreplace(to_q).xreplace({sim_t: T})
            if name == m.unactuated.name:
                a1 = a1 + d
            else:
                a2 = a2 + d
    return a1.xreplace({Usym: U_of_u}), a2.xreplace({Usym: U_of_u})


def _plant_symbols(synthesis):
    m = synthesis.model
    return list(m.state_symbols), m.symbol(m.physical_input), list(m.parameter_symbols)


# ---------------------------------------------------------------------------------------
# The plant: RK4 over one controller period
# ---------------------------------------------------------------------------------------

class Plant:
    """q' = f(q, u, t) of the model with the ZOH input u; `period(q, u, t, h)` integrates one period.

    `kernel` is "c" (compiled with the system C compiler) or "python" (generated code on math
    scalars).  `rhs(q, u, t)` is the right-hand side, for checks against solve_ivp.
    """

    def __init__(self, synthesis, substeps: int = DEFAULT_SUBSTEPS, params: Mapping[str, float] | None = None,
                 kernel: str = "auto", with_disturbance: bool = True):
        self.substeps = int(substeps)
        qs, usym, ps = _plant_symbols(synthesis)
        a1, a2 = plant_accelerations(synthesis, with_disturbance)
        pvals = _parameter_values(synthesis, params)
        self.param_vector = [pvals[str(p)] for p in ps]
        # canonical names so generated code never clashes with model names
        Q = sympy.symbols("q0:4", real=True)
        P = sympy.symbols(f"p0:{max(len(ps), 1)}", real=True)
        usub, tsub = sympy.Symbol("u", real=True), sympy.Symbol("t", real=True)
        rename = {**dict(zip(qs, Q)), usym: usub, T: tsub, **dict(zip(ps, P))}
        self._exprs = [sympy.sympify(a1).xreplace(rename), sympy.sympify(a2).xreplace(rename)]
        self._Q, self._P = Q, P[:len(ps)]
        self.kernel = None
        if kernel in ("auto", "c"):
            try:
                self._build_c()
                self.kernel = "c"
            except (OSError, subprocess.SubprocessError, RuntimeError) as err:
                if kernel == "c":
                    raise RuntimeError(f"cannot compile the plant kernel: {err}") from err
        if self.kernel is None:
            self._build_python()
            self.kernel = "python"
        acc = sympy.lambdify([*Q, usub, tsub, *self._P], self._exprs, modules="math")
        pv = self.param_vector

        def rhs(q, u, t):
            a = acc(*q, u, t, *pv)
            return np.array([q[1], a[0], q[3], a[1]], dtype=float)
        self.rhs = rhs

    # -- C kernel ---------------------------------------------------------------------
    def _c_source(self) -> str:
        reps, (e1, e2) = sympy.cse(self._exprs, symbols=sympy.numbered_symbols("w"))
        lines = ["#include <math.h>",
                 "static void rhs(const double *q, double u, double t, const double *p, double *dq) {"]
        lines += [f"    const double q{i} = q[{i}];" for i in range(4)]
        lines += [f"    const double p{i} = p[{i}];" for i in range(len(self._P))]
        lines += ["    (void)t; (void)u;"]
        for s, e in reps:
            lines.append(f"    const double {s} = {sympy.ccode(e, standard='c99')};")
        lines += ["    dq[0] = q1;", f"    dq[1] = {sympy.ccode(e1, standard='c99')};",
                  "    dq[2] = q3;", f"    dq[3] = {sympy.ccode(e2, standard='c99')};", "}",
                  "void plant_period(double *q, double u, double t, double h, int n, const double *p) {",
                  "    double k1[4], k2[4], k3[4], k4[4], y[4];",
                  "    const double dt = h / n;",
                  "    for (int s = 0; s < n; ++s) {",
                  "        const double ts = t + s * dt;",
                  "        rhs(q, u, ts, p, k1);",
                  "        for (int i = 0; i < 4; ++i) y[i] = q[i] + 0.5 * dt * k1[i];",
                  "        rhs(y, u, ts + 0.5 * dt, p, k2);",
                  "        for (int i = 0; i < 4; ++i) y[i] = q[i] + 0.5 * dt * k2[i];",
                  "        rhs(y, u, ts + 0.5 * dt, p, k3);",
                  "        for (int i = 0; i < 4; ++i) y[i] = q[i] + dt * k3[i];",
                  "        rhs(y, u, ts + dt, p, k4);",
                  "        for (int i = 0; i < 4; ++i) q[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);",
                  "    }", "}"]
        return "\n".join(lines) + "\n"

    def fused_loop(self, folder: Path, name: str):
        """The whole closed loop in C: this plant with the generated <name>.c (None if it cannot be built)."""
        key = (str(folder), name)
        cache = self.__dict__.setdefault("_fused", {})
        if key not in cache:
            try:
                cache[key] = _FusedLoop(self, Path(folder), name)
            except (OSError, subprocess.SubprocessError, RuntimeError):
                cache[key] = None
        return cache[key]

    def _build_c(self) -> None:
        from .codegen.cloader import build_shared
        src = self._c_source()
        lib = build_shared({"plant.c": src}, ["plant.c"], "plant")
        dll = ctypes.CDLL(str(lib))
        fn = dll.plant_period
        fn.restype = None
        fn.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_double, ctypes.c_double, ctypes.c_double,
                       ctypes.c_int, ctypes.POINTER(ctypes.c_double)]
        self._dll = dll
        qbuf = (ctypes.c_double * 4)()
        pbuf = (ctypes.c_double * max(1, len(self.param_vector)))(*self.param_vector)
        n = self.substeps

        def period(q, u, t, h):
            qbuf[0], qbuf[1], qbuf[2], qbuf[3] = q
            fn(qbuf, u, t, h, n, pbuf)
            return (qbuf[0], qbuf[1], qbuf[2], qbuf[3])
        self.period = period
        self.c_source = src

    # -- Python kernel ----------------------------------------------------------------
    def _build_python(self) -> None:
        from sympy.printing.pycode import PythonCodePrinter
        printer = PythonCodePrinter({"fully_qualified_modules": True})
        reps, (e1, e2) = sympy.cse(self._exprs, symbols=sympy.numbered_symbols("w"))
        args = ", ".join([*(str(q) for q in self._Q), "u", "t"])
        body = [f"def _rhs({args}):"]
        for s, e in reps:
            body.append(f"    {s} = {printer.doprint(e)}")
        body.append(f"    return ({printer.doprint(e1)}), ({printer.doprint(e2)})")
        ns: dict[str, Any] = {"math": math}
        ns.update({str(p): v for p, v in zip(self._P, self.param_vector)})
        exec(compile("\n".join(body), "<ibismc_sym plant>", "exec"), ns)  # generated from sympy, no user text
        rhs = ns["_rhs"]
        n = self.substeps

        def period(q, u, t, h):
            q0, q1, q2, q3 = q
            dt = h / n
            for s in range(n):
                ts = t + s * dt
                a1, b1 = rhs(q0, q1, q2, q3, u, ts)
                hd = 0.5 * dt
                a2, b2 = rhs(q0 + hd * q1, q1 + hd * a1, q2 + hd * q3, q3 + hd * b1, u, ts + hd)
                v2, w2 = q1 + hd * a1, q3 + hd * b1
                a3, b3 = rhs(q0 + hd * v2, q1 + hd * a2, q2 + hd * w2, q3 + hd * b2, u, ts + hd)
                v3, w3 = q1 + hd * a2, q3 + hd * b2
                a4, b4 = rhs(q0 + dt * v3, q1 + dt * a3, q2 + dt * w3, q3 + dt * b3, u, ts + dt)
                v4, w4 = q1 + dt * a3, q3 + dt * b3
                q0 += dt / 6.0 * (q1 + 2.0 * v2 + 2.0 * v3 + v4)
                q2 += dt / 6.0 * (q3 + 2.0 * w2 + 2.0 * w3 + w4)
                q1 += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
                q3 += dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            return (q0, q1, q2, q3)
        self.period = period


_LOOP_C = """
#include <math.h>
#include "{name}.h"
void plant_period(double *q, double u, double t, double h, int n, const double *p);

/* The sampled closed loop of ibismc_sym.simulate.simulate, in C.  Returns 0 ok, 1 diverged,
   2 left the domain (*which = index of q), 3 controller fault; *n_out = samples written. */
int closed_loop(const {name}_params *p, const double *q0, const double *ref, double h, int n, int substeps,
                const double *pp, const int *has_lim, const double *lo, const double *hi, double bound,
                int sat_code, double *T, double *Q, double *U_out, double *UT, double *SIG, double *E,
                double *X, int *ST, int *n_out, int *which) {{
    {name}_state s;
    {name}_output o;
    double q[4] = {{q0[0], q0[1], q0[2], q0[3]}};
    int code = 0, k, i, w = 0;
    {name}_init(&s, p, q, ref);
    for (k = 0; k <= n; ++k) {{
        double t = k * h;
        int last = (k == n);
        {name}_step(&s, p, q, ref, last ? 0.0 : h, &o);
        T[w] = t; for (i = 0; i < 4; ++i) {{ Q[4 * w + i] = q[i]; E[4 * w + i] = o.e[i]; X[4 * w + i] = o.x[i]; }}
        U_out[w] = o.u; UT[w] = o.U; SIG[w] = o.sigma; ST[w] = o.status; ++w;
        if (o.status && (o.status & ~sat_code)) {{ code = 3; break; }}
        if (last) break;
        plant_period(q, o.u, t, h, substeps, pp);
        {{
            int bad = 0;
            for (i = 0; i < 4; ++i) if (!isfinite(q[i]) || !(fabs(q[i]) < bound)) bad = 1;
            if (bad) {{
                T[w] = t + h;
                for (i = 0; i < 4; ++i) {{ Q[4 * w + i] = isfinite(q[i]) ? q[i] : NAN; E[4 * w + i] = NAN; X[4 * w + i] = NAN; }}
                U_out[w] = NAN; UT[w] = NAN; SIG[w] = NAN; ST[w] = -1; ++w;
                code = 1; break;
            }}
        }}
        for (i = 0; i < 4; ++i) if (has_lim[i] && !(lo[i] <= q[i] && q[i] <= hi[i])) {{ *which = i; code = 2; break; }}
        if (code == 2) {{
            {name}_step(&s, p, q, ref, 0.0, &o);
            T[w] = t + h; for (i = 0; i < 4; ++i) {{ Q[4 * w + i] = q[i]; E[4 * w + i] = o.e[i]; X[4 * w + i] = o.x[i]; }}
            U_out[w] = o.u; UT[w] = o.U; SIG[w] = o.sigma; ST[w] = o.status; ++w;
            break;
        }}
    }}
    *n_out = w;
    return code;
}}
"""


class _FusedLoop:
    """The generated controller's C and the plant kernel linked into one library: no Python per step."""

    def __init__(self, plant: "Plant", folder: Path, name: str):
        if plant.kernel != "c":
            raise RuntimeError("the fused loop needs the C plant kernel")
        from .codegen.cloader import build_shared
        sources = {f"{name}.c": (folder / f"{name}.c").read_bytes(), f"{name}.h": (folder / f"{name}.h").read_bytes(),
                   "loop.c": _LOOP_C.format(name=name), "plant.c": plant.c_source}
        lib = build_shared(sources, [f"{name}.c", "loop.c", "plant.c"], f"loop_{name}")
        self._dll = ctypes.CDLL(str(lib))
        self.fn = self._dll.closed_loop
        self.fn.restype = ctypes.c_int
        self.plant = plant


def _try_fused(synthesis, controller, plant: "Plant", ref_fn, n_steps: int, h: float, q0, limits_idx,
               sat_code: int):
    """Run the loop in C when the controller is the double-precision C backend; None otherwise."""
    folder = getattr(controller, "_ibismc_folder", None)
    params = getattr(controller, "_params", None)
    if folder is None or params is None or getattr(controller, "single", True) or plant.kernel != "c" \
            or not getattr(ref_fn, "constant", False):
        return None
    fused = plant.fused_loop(folder, synthesis.model.name)
    if fused is None:
        return None
    n = n_steps + 2
    T = np.zeros(n)
    Q = np.zeros((n, 4))
    Uo, UT, SIG = np.zeros(n), np.zeros(n), np.zeros(n)
    E, X_ = np.zeros((n, 4)), np.zeros((n, 4))
    ST = np.zeros(n, dtype=np.intc)
    has = np.zeros(4, dtype=np.intc)
    lo, hi = np.zeros(4), np.zeros(4)
    for i, (l_, h_) in limits_idx.items():
        has[i], lo[i], hi[i] = 1, l_, h_
    n_out, which = ctypes.c_int(0), ctypes.c_int(-1)
    dp = ctypes.POINTER(ctypes.c_double)
    ip = ctypes.POINTER(ctypes.c_int)
    ptr = lambda a, t=dp: a.ctypes.data_as(t)  # noqa: E731
    q0a = np.array(q0, dtype=float)
    ref = np.array(ref_fn(0.0), dtype=float)
    pp = np.array(plant.param_vector or [0.0], dtype=float)
    code = fused.fn(ctypes.byref(params), ptr(q0a), ptr(ref), ctypes.c_double(h), ctypes.c_int(n_steps),
                    ctypes.c_int(plant.substeps), ptr(pp), ptr(has, ip), ptr(lo), ptr(hi),
                    ctypes.c_double(DIVERGENCE_BOUND), ctypes.c_int(sat_code), ptr(T), ptr(Q), ptr(Uo), ptr(UT),
                    ptr(SIG), ptr(E), ptr(X_), ptr(ST, ip), ctypes.byref(n_out), ctypes.byref(which))
    w = n_out.value
    return code, which.value, T[:w], Q[:w], Uo[:w], UT[:w], SIG[:w], E[:w], X_[:w], ST[:w].astype(int)


# ---------------------------------------------------------------------------------------
# The reference controller: the design lambdified (also the benchmark's baseline)
# ---------------------------------------------------------------------------------------

def _ref_tuple(ref, default) -> tuple[float, float, float, float, float]:
    if ref is None:
        return default
    if np.isscalar(ref):
        return (float(ref), 0.0, 0.0, 0.0, 0.0)
    r = [float(v) for v in ref][:5]
    return tuple(r + [0.0] * (5 - len(r)))  # type: ignore[return-value]


class SympyController:
    """The IBISMC law straight from the synthesis, via sympy.lambdify; the Controller interface.

    `modules="math"` with common subexpressions (the default) is the fast scalar path;
    `modules="numpy", cse=False` is the plain lambdify a first user would write.
    """

    saturated_code = STATUS_SATURATED

    def __init__(self, synthesis, params: Mapping[str, float] | None = None, modules: str = "math",
                 cse: bool = True):
        self.synthesis = synthesis
        m, d = synthesis.model, synthesis.design
        self.param_values = _parameter_values(synthesis, params)
        self.gains = _gain_values(synthesis, params)
        limit = (params or {}).get("u_limit", m.input_limit)
        self.u_limit = math.inf if limit is None else float(limit)
        ps = list(m.parameter_symbols)
        law_args = [*X, *CHI, Z, *R[:5], *ps, *KAPPA, *ETA]
        self._law = sympy.lambdify(law_args, [*d.e, d.U, d.b], modules=modules, cse=cse)
        qs = list(m.state_symbols)
        self._q_to_x = sympy.lambdify([*qs, *ps], list(synthesis.regular_form.q_to_x), modules=modules, cse=cse)
        u_of_U, U_of_u, Usym, usym = input_maps(synthesis)
        self._u_of_U = sympy.lambdify([Usym, *qs, *ps], u_of_U, modules=modules)
        self._U_of_u = sympy.lambdify([usym, *qs, *ps], U_of_u, modules=modules)
        self._p = [self.param_values[str(p)] for p in ps]
        self._g = [self.gains[n] for n in GAIN_NAMES]
        self._eta4 = self.gains["eta4"]
        at_rest = self._law(*([0.0] * 13), *self._p, *self._g)
        self.b_min = B_MIN_FRACTION * abs(float(at_rest[5]))
        r0 = reference_function(synthesis)(0.0)
        self._default_ref = tuple(float(v) for v in r0)
        self.chi = [0.0, 0.0, 0.0]
        self.z = 0.0
        self.u = self.U = self.sigma = 0.0
        self.e = (0.0, 0.0, 0.0, 0.0)
        self.x = (0.0, 0.0, 0.0, 0.0)
        self.status = STATUS_OK

    def _evaluate(self, q, ref):
        x = tuple(float(v) for v in self._q_to_x(*q, *self._p))
        out = self._law(*x, *self.chi, self.z, *ref, *self._p, *self._g)
        e = tuple(float(v) for v in out[:4])
        return x, e, float(out[4]), float(out[5])

    def reset(self, q, ref=None) -> None:
        ref = _ref_tuple(ref, self._default_ref)
        self.chi = [0.0, 0.0, 0.0]
        self.z = 0.0
        x, e, _, _ = self._evaluate(q, ref)
        self.z = -e[3]
        self.x, self.e = x, e
        self.sigma = e[3] + self.z
        self.u = self.U = 0.0
        self.status = STATUS_OK

    def step(self, q, ref=None, dt: float = 0.0) -> float:
        ref = _ref_tuple(ref, self._default_ref)
        x, e, U, b = self._evaluate(q, ref)
        status = STATUS_OK
        if not all(math.isfinite(v) for v in (*x, *e, U, b)):
            status |= STATUS_NONFINITE
            U, u = 0.0, 0.0
        elif not abs(b) >= self.b_min:
            status |= STATUS_SINGULAR
            U, u = 0.0, 0.0
        else:
            u = float(self._u_of_U(U, *q, *self._p))
            if abs(u) > self.u_limit:
                u = math.copysign(self.u_limit, u)
                U = float(self._U_of_u(u, *q, *self._p))
                status |= STATUS_SATURATED
        self.x, self.e, self.U, self.u = x, e, U, u
        self.sigma = e[3] + self.z
        self.status = status
        if dt and status == STATUS_OK:  # no windup while saturated
            self.chi[0] += dt * e[0]
            self.chi[1] += dt * e[1]
            self.chi[2] += dt * e[2]
            self.z += dt * self._eta4 * e[3]
        return u


# ---------------------------------------------------------------------------------------
# Backends
# ---------------------------------------------------------------------------------------

BACKENDS = ("python", "c", "casadi", "sympy")


def make_controller(synthesis, backend: str = "python", workdir: str | os.PathLike | None = None,
                    params: Mapping[str, float] | None = None) -> Controller:
    """A Controller for the synthesis from the named backend.

    "python": the generated module (codegen.write_code), "c": the compiled C through
    codegen.cloader, "casadi": the CasADi export, "sympy": SympyController.
    Generated code goes to `workdir` (a temporary folder when None).
    """
    if backend == "sympy":
        return SympyController(synthesis, params)
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    try:
        from . import codegen  # type: ignore[attr-defined]
    except ImportError as err:
        raise RuntimeError(f"backend {backend!r} needs ibismc_sym.codegen, which is not available "
                           f"({err}); use backend 'sympy'") from err
    folder = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="ibismc_sym_"))
    return _codegen_controller(codegen, synthesis, backend, folder, params)


def _codegen_controller(codegen, synthesis, backend: str, folder: Path, params):
    folder.mkdir(parents=True, exist_ok=True)
    name = synthesis.model.name
    codegen.write_code(synthesis, folder)  # rewrites only what changed: never runs stale code
    if backend in ("python", "casadi"):
        casadi_file = folder / f"{name}.casadi" if backend == "casadi" else None
        return GeneratedPythonController(folder / f"{name}.py", params, casadi_file)
    try:
        from .codegen import cloader  # type: ignore[attr-defined]
    except ImportError as err:
        raise RuntimeError("backend 'c' needs ibismc_sym.codegen.cloader (load_c_controller), "
                           f"which is not available ({err})") from err
    ctrl = cloader.load_c_controller(folder, name=name, params=_known(params, cloader_param_names(synthesis)))
    ctrl._ibismc_folder = folder  # lets simulate() run the whole loop in C (see _FusedLoop)
    if not hasattr(ctrl, "saturated_code"):
        try:
            ctrl.saturated_code = int(getattr(ctrl, "STATUS_SATURATED", STATUS_SATURATED))
        except AttributeError:
            pass
    return ctrl


def cloader_param_names(synthesis) -> tuple[str, ...]:
    from .codegen import build
    return tuple(build(synthesis).flat_param_names)


def _known(params: Mapping[str, float] | None, names: Sequence[str]) -> dict[str, float] | None:
    if not params:
        return None
    return {k: float(v) for k, v in params.items() if k in names}


class GeneratedPythonController:
    """The generated <name>.py module's Controller; with a CasADi file, its law is the CasADi
    `law` Function under the module's own checks, saturation and integrator updates."""

    def __init__(self, path: Path, params: Mapping[str, float] | None = None,
                 casadi_file: Path | None = None):
        from .codegen.cloader import import_module_from_path
        self.module = import_module_from_path(Path(path))
        raw_law = _casadi_raw_law(casadi_file, self.module) if casadi_file else None
        self._c = self.module.Controller(_known(params, self.module.PARAM_NAMES), raw_law=raw_law)
        self.saturated_code = int(self.module.STATUS_SATURATED)

    def reset(self, q, ref=None):
        return self._c.reset(q, ref)

    def step(self, q, ref=None, dt: float = 0.0) -> float:
        return self._c.step(q, ref, dt)

    def __getattr__(self, item):  # u, U, sigma, e, x, status, chi, z, b
        return getattr(self.__dict__["_c"], item)


def _casadi_raw_law(path: Path, module) -> Callable:
    """The generated module's raw law (the tuple module.OUTPUTS) evaluated by CasADi."""
    from .codegen.casadi_export import load
    law = load(path)["law"]
    eta4 = list(module.PARAM_NAMES).index("eta4")

    def raw_law(P, q, chi, z, ref):
        _, U, sigma, e, x, b, u_raw = law(q, chi, z, ref, P)
        e = [float(v) for v in np.asarray(e).ravel()]
        x = [float(v) for v in np.asarray(x).ravel()]
        return (*x, *e, float(sigma), float(b), float(U), float(u_raw), e[0], e[1], e[2], P[eta4] * e[3])
    return raw_law


# ---------------------------------------------------------------------------------------
# The closed loop
# ---------------------------------------------------------------------------------------

@dataclass
class SimResult:
    """Samples at the controller instants t_k = k * period (the last one at the end of the run)."""

    t: np.ndarray
    q: np.ndarray  # (n, 4) physical state
    u: np.ndarray  # held physical input from t_k
    U: np.ndarray
    sigma: np.ndarray
    e: np.ndarray  # (n, 4)
    x: np.ndarray  # (n, 4) regular-form state as the controller computed it
    ctrl_status: np.ndarray
    status: str  # ok, diverged, left_domain, controller_fault
    end_time: float
    message: str
    settings: dict = field(default_factory=dict)
    wall_time_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == RUN_OK


class _Progress:
    """A stderr progress bar, shown only on a terminal and once a run has taken a second."""

    def __init__(self, total: float, enabled: bool, label: str = "simulating"):
        self.total = total
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()
        self.last = 0.0
        self.shown = False
        self.label = label
        self.bar = None
        if self.enabled:
            try:
                import tqdm  # noqa: F401
                self._tqdm = True
            except ImportError:
                self._tqdm = False

    def update(self, t: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.start < 1.0 or now - self.last < 0.1:
            return
        self.last = now
        if self._tqdm:
            import tqdm
            if self.bar is None:
                self.bar = tqdm.tqdm(total=self.total, unit="s(sim)", desc=self.label, leave=False)
            self.bar.n = min(t, self.total)
            self.bar.refresh()
        else:
            frac = min(1.0, t / self.total) if self.total else 1.0
            n = int(30 * frac)
            sys.stderr.write(f"\r{self.label} [{'#' * n}{'.' * (30 - n)}] {t:6.2f}/{self.total:g} s")
            sys.stderr.flush()
        self.shown = True

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.shown:
            sys.stderr.write("\r" + " " * 60 + "\r")
            sys.stderr.flush()


def initial_state(synthesis, initial: Mapping[str, float] | None = None) -> tuple[float, float, float, float]:
    m = synthesis.model
    values = dict(m.simulation.initial)
    values.update(initial or {})
    names = (m.unactuated.name, m.unactuated.velocity, m.actuated.name, m.actuated.velocity)
    return tuple(float(values.get(n, 0.0)) for n in names)  # type: ignore[return-value]


def domain_checker(synthesis) -> tuple[Callable[[Sequence[float]], str | None], dict]:
    """A function q -> None inside the validity domain, else the name of the first limit left."""
    m = synthesis.model
    names = (m.unactuated.name, m.unactuated.velocity, m.actuated.name, m.actuated.velocity)
    checks = [(i, n, float(lo), float(hi)) for i, n in enumerate(names)
              for lo, hi in [synthesis.domain.limits.get(n, (None, None))] if lo is not None]

    def outside(q):
        for i, n, lo, hi in checks:
            if not lo <= q[i] <= hi:
                return n
        return None
    return outside, {n: (lo, hi) for _, n, lo, hi in checks}


def simulate(synthesis, controller: Controller, *, duration: float | None = None,
             period: float | None = None, initial: Mapping[str, float] | None = None,
             substeps: int = DEFAULT_SUBSTEPS, plant: Plant | None = None, progress: bool = False,
             label: str = "simulating", fused: bool = True) -> SimResult:
    """Run the sampled closed loop from the model's initial state (or `initial`).

    With the C backend (double precision), a C plant kernel and a constant reference the
    whole loop runs in C (`fused`); it computes exactly what the Python loop computes.
    """
    m = synthesis.model
    duration = float(m.simulation.duration if duration is None else duration)
    h = float(m.simulation.controller_period if period is None else period)
    plant = plant or Plant(synthesis, substeps)
    n_steps = int(round(duration / h))
    ref_fn = reference_function(synthesis)
    outside, limits = domain_checker(synthesis)
    sat_code = getattr(controller, "saturated_code", getattr(controller, "STATUS_SATURATED", STATUS_SATURATED))
    q = initial_state(synthesis, initial)
    period_step = plant.period
    isfinite = math.isfinite

    names = (m.unactuated.name, m.unactuated.velocity, m.actuated.name, m.actuated.velocity)
    settings = {"duration_s": duration, "controller_period_s": h, "substeps": plant.substeps,
                "integrator": f"fixed-step RK4, {plant.substeps} steps per controller period ({plant.kernel} kernel)",
                "initial": dict(zip(("p1", "dp1", "p2", "dp2"), q)),
                "input_limit": m.input_limit, "zero_order_hold": True}
    if fused:
        wall = time.perf_counter()
        got = _try_fused(synthesis, controller, plant, ref_fn, n_steps, h, q,
                         {names.index(n): lim for n, lim in limits.items()}, sat_code)
        if got is not None:
            code, which, T_, Q_, Uo, UT, SIG, E_, X_, ST = got
            end_time = float(T_[-1])
            status, message = RUN_OK, "completed"
            if code == 1:
                status = RUN_DIVERGED
                message = f"the state is not finite (or beyond {DIVERGENCE_BOUND:g}) at t = {end_time:.4f} s"
            elif code == 2:
                status = RUN_LEFT_DOMAIN
                lo, hi = limits[names[which]]
                message = (f"{names[which]} = {Q_[-1, which]:.4g} left the domain [{lo:g}, {hi:g}] "
                           f"at t = {end_time:.4f} s")
            elif code == 3:
                status = RUN_FAULT
                message = (f"the controller reported status {int(ST[-1])} ({describe_status(int(ST[-1]))}) "
                           f"at t = {end_time:.4f} s")
            settings["loop"] = "C (generated controller and plant kernel in one library)"
            return SimResult(t=T_, q=Q_, u=Uo, U=UT, sigma=SIG, e=E_, x=X_, ctrl_status=ST, status=status,
                             end_time=end_time, message=message, settings=settings,
                             wall_time_s=time.perf_counter() - wall)
    settings["loop"] = "Python"
    ts, qs, us, Us, sig, es, xs, st = [], [], [], [], [], [], [], []
    status, message, end_time = RUN_OK, "completed", n_steps * h
    bar = _Progress(duration, progress, label)
    wall = time.perf_counter()
    controller.reset(q, ref_fn(0.0))
    try:
        for k in range(n_steps + 1):
            t = k * h
            last = k == n_steps
            u = controller.step(q, ref_fn(t), 0.0 if last else h)
            cs = int(controller.status)
            ts.append(t)
            qs.append(q)
            us.append(u)
            Us.append(controller.U)
            sig.append(controller.sigma)
            es.append(tuple(controller.e))
            xs.append(tuple(controller.x))
            st.append(cs)
            if cs and (cs & ~sat_code):
                status, end_time = RUN_FAULT, t
                message = f"the controller reported status {cs} ({describe_status(cs)}) at t = {t:.4f} s"
                break
            if last:
                break
            q = period_step(q, u, t, h)
            if not all(isfinite(v) and abs(v) < DIVERGENCE_BOUND for v in q):
                status, end_time = RUN_DIVERGED, t + h
                message = f"the state is not finite (or beyond {DIVERGENCE_BOUND:g}) at t = {t + h:.4f} s"
                ts.append(t + h)
                qs.append(tuple(v if isfinite(v) else math.nan for v in q))
                for lst, v in ((us, math.nan), (Us, math.nan), (sig, math.nan), (st, -1)):
                    lst.append(v)
                es.append((math.nan,) * 4)
                xs.append((math.nan,) * 4)
                break
            name = outside(q)
            if name is not None:
                status, end_time = RUN_LEFT_DOMAIN, t + h
                lo, hi = limits[name]
                message = f"{name} = {_value(q, m, name):.4g} left the domain [{lo:g}, {hi:g}] at t = {t + h:.4f} s"
                # record the state that left, with the controller evaluated there (no advance)
                controller.step(q, ref_fn(t + h), 0.0)
                ts.append(t + h)
                qs.append(q)
                us.append(controller.u)
                Us.append(controller.U)
                sig.append(controller.sigma)
                es.append(tuple(controller.e))
                xs.append(tuple(controller.x))
                st.append(int(controller.status))
                break
            if (k & 255) == 0:
                bar.update(t)
    finally:
        bar.close()
    wall = time.perf_counter() - wall
    return SimResult(t=np.asarray(ts), q=np.asarray(qs, dtype=float), u=np.asarray(us, dtype=float),
                     U=np.asarray(Us, dtype=float), sigma=np.asarray(sig, dtype=float),
                     e=np.asarray(es, dtype=float), x=np.asarray(xs, dtype=float),
                     ctrl_status=np.asarray(st, dtype=int), status=status, end_time=end_time,
                     message=message, settings=settings, wall_time_s=wall)


def _value(q, model, name) -> float:
    names = (model.unactuated.name, model.unactuated.velocity, model.actuated.name, model.actuated.velocity)
    return q[names.index(name)]


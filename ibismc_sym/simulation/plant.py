"""The plant of the closed-loop simulation: the model's own equations (paper eq. 2).

q = (p1, p1', p2, p2') in physical coordinates, integrated by fixed-step RK4 over
one controller period with the physical input u held (zero-order hold).  Within
a period the transformed input U is recomputed from the held u and the evolving
state (U = u + m l theta'^2 sin theta for the cart), as the real actuator would.
The disturbance of `simulation.disturbance` is added to the named coordinate's
acceleration, evaluated on the true state.  A plant may also carry constant extra
accelerations (`ExtraAcceleration`: on p1'', on p2'', and a matched one added to
U), switched on at a step time; they are trailing kernel parameters, so one
compiled kernel serves every value.

Two kernels compute the same thing: C rendered from templates/plant.c.j2 and
compiled once (ibismc_sym.core.cbuild), and `rk4_period` in Python over
sympy.lambdify'd accelerations, which also runs on numpy arrays (many plants at
once, for the batch simulation).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym.codegen.plant import plant_expressions
from ibismc_sym.core.cbuild import CompileError, build_shared
from ibismc_sym.core.symbols import T
from ibismc_sym.core.templating import render
from ibismc_sym.synthesis.dynamics import EXTRA_NAMES, extra_symbols, parameter_values, plant_accelerations

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["DEFAULT_SUBSTEPS", "Plant", "PlantEquations", "plant_equations", "rk4_period", "acceleration_function",
           "ExtraAcceleration", "plant_c_source"]

DEFAULT_SUBSTEPS = 4


@dataclass(frozen=True)
class ExtraAcceleration:
    """Constant accelerations added to the model's, from the time `t_on` on.

    Parameters
    ----------
    p1 : float
        Added to p1''.
    p2 : float
        Added to p2''.
    matched : float
        Added to the transformed input U: M12 * matched on p1'' and M22 * matched on p2''.
    t_on : float
        The step time: the terms act at (RK4 stage) times t >= t_on; 0 means from the start.
    """

    p1: float = 0.0
    p2: float = 0.0
    matched: float = 0.0
    t_on: float = 0.0

    def values(self) -> list[float]:
        """The values in `EXTRA_NAMES` order."""
        return [float(self.p1), float(self.p2), float(self.matched), float(self.t_on)]


Acceleration = Callable[..., Sequence[Any]]  # floats, arrays or CasADi symbols


@dataclass(frozen=True, eq=False)
class PlantEquations:
    """The plant's accelerations as data (sympy expressions pickle), turned into a function where used.

    Parameters
    ----------
    exprs : tuple of sympy.Expr
        (p1'', p2'').
    args : tuple of sympy.Symbol
        The function's arguments: p1, p1', p2, p2', u, t, then the parameters.
    param_names : tuple of str
        The trailing parameter arguments' names: the model's, then `EXTRA_NAMES` where present.
    """

    exprs: tuple[sympy.Expr, sympy.Expr]
    args: tuple[sympy.Symbol, ...]
    param_names: tuple[str, ...]

    def function(self, modules: str = "math") -> Acceleration:
        """acc(p1, p1', p2, p2', u, t, *params) -> (p1'', p2'').

        Parameters
        ----------
        modules : str, optional
            ``"math"`` for floats, ``"numpy"`` for arrays.

        Returns
        -------
        callable
        """
        mods: object = [{"select": _select}, "numpy"] if modules == "numpy" else modules
        return sympy.lambdify(list(self.args), list(self.exprs), modules=mods, cse=True)


def plant_equations(synthesis: Synthesis, with_disturbance: bool = True, extra: bool = False) -> PlantEquations:
    """The model's accelerations in the physical input, as `PlantEquations`.

    Parameters
    ----------
    synthesis : Synthesis
    with_disturbance : bool, optional
        Add the model's disturbance terms.
    extra : bool, optional
        Take the extra accelerations as the last parameters (`EXTRA_NAMES`).

    Returns
    -------
    PlantEquations
    """
    m = synthesis.model
    a1, a2 = plant_accelerations(synthesis, with_disturbance, extra)
    ps = [*m.parameter_symbols, *(extra_symbols() if extra else ())]
    return PlantEquations((a1, a2), (*m.state_symbols, m.symbol(m.physical_input), T, *ps),
                          (*(str(p) for p in m.parameter_symbols), *(EXTRA_NAMES if extra else ())))


def acceleration_function(synthesis: Synthesis, modules: str = "math", with_disturbance: bool = True,
                          extra: bool = False) -> tuple[Acceleration, list[str]]:
    """The accelerations as a function acc(p1, p1', p2, p2', u, t, *params) -> (p1'', p2'').

    Parameters
    ----------
    synthesis : Synthesis
    modules : str, optional
        ``"math"`` for floats, ``"numpy"`` for arrays.
    with_disturbance : bool, optional
        Add the model's disturbance terms.
    extra : bool, optional
        Take the extra accelerations as the last parameters (`EXTRA_NAMES`).

    Returns
    -------
    tuple
        The function, and the names of its trailing parameter arguments in order.
    """
    eq = plant_equations(synthesis, with_disturbance, extra)
    return eq.function(modules), list(eq.param_names)


def _select(condlist, choicelist, default=np.nan):
    """numpy.select (what lambdify prints for a Piecewise) as a chain of numpy.where: the same
    values, without select's broadcasting of every choice, which dominated the batch's RK4."""
    out = default
    for cond, choice in zip(reversed(condlist), reversed(choicelist)):
        out = np.where(cond, choice, out)
    return out


def rk4_period(acc: Acceleration, q: Sequence[Any], u: Any, t: float, h: float, n: int,
               params: Sequence[Any]) -> tuple[Any, Any, Any, Any]:
    """n classical RK4 steps of q' = (p1', acc_1, p2', acc_2) over [t, t + h], u held.

    The one RK4 of the Python simulations: the entries of q (and u, params) may be floats
    or numpy arrays of one shape, for one plant or many.

    Parameters
    ----------
    acc : callable
        acc(p1, p1', p2, p2', u, t, *params) -> (p1'', p2'').
    q : sequence
        (p1, p1', p2, p2') at t.
    u : float or array
        The held physical input.
    t, h : float
        Start and length of the period.
    n : int
        Number of RK4 steps.
    params : sequence
        The model parameters' values in acc's order.

    Returns
    -------
    tuple
        q at t + h.
    """
    q0, q1, q2, q3 = q
    dt = h / n
    hd = 0.5 * dt
    for s in range(n):
        ts = t + s * dt
        a1, b1 = acc(q0, q1, q2, q3, u, ts, *params)
        v2, w2 = q1 + hd * a1, q3 + hd * b1
        a2, b2 = acc(q0 + hd * q1, v2, q2 + hd * q3, w2, u, ts + hd, *params)
        v3, w3 = q1 + hd * a2, q3 + hd * b2
        a3, b3 = acc(q0 + hd * v2, v3, q2 + hd * w2, w3, u, ts + hd, *params)
        v4, w4 = q1 + dt * a3, q3 + dt * b3
        a4, b4 = acc(q0 + dt * v3, v4, q2 + dt * w3, w4, u, ts + dt, *params)
        q0 = q0 + dt / 6.0 * (q1 + 2.0 * v2 + 2.0 * v3 + v4)
        q2 = q2 + dt / 6.0 * (q3 + 2.0 * w2 + 2.0 * w3 + w4)
        q1 = q1 + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        q3 = q3 + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    return q0, q1, q2, q3


def plant_c_source(synthesis: Synthesis, with_disturbance: bool = True, extra: bool = False) -> str:
    """plant.c: the accelerations printed in canonical names (q0..q3, u, t, p0..), so no model
    name can clash with the generated code.

    Parameters
    ----------
    synthesis : Synthesis
    with_disturbance : bool, optional
        Add the model's disturbance terms.
    extra : bool, optional
        The extra accelerations as the last parameters p[] (`EXTRA_NAMES`).

    Returns
    -------
    str
        The C source defining ``plant_period``.
    """
    m = synthesis.model
    pe = plant_expressions(synthesis, with_disturbance, extra)

    def c(e):
        return sympy.ccode(e, standard="c99")
    return render("plant.c.j2", name=m.name, q_names=[str(s) for s in m.state_symbols], n_params=len(pe.p),
                  temps=[(str(s), c(e)) for s, e in pe.temps], acc=[c(e) for e in pe.accelerations])


class Plant:
    """q' = f(q, u, t) of the model with the held input u; `period(q, u, t, h)` integrates one period.

    Parameters
    ----------
    synthesis : Synthesis
        The model and its regular form (for the disturbance, written in x).
    substeps : int, optional
        RK4 steps per controller period.
    params : mapping, optional
        Model parameter values that replace the model file's (a plant with parameter error).
    kernel : {"auto", "c", "python"}, optional
        The C kernel where a compiler works ("auto"), or the one named.
    with_disturbance : bool, optional
        Include the model's disturbance.
    extra_acceleration : ExtraAcceleration, optional
        Constant extra accelerations (then the kernels take `EXTRA_NAMES` as their last
        parameters); None keeps the model's plant as it is.

    Attributes
    ----------
    kernel : str
        The kernel in use.
    param_vector : list of float
        The parameters' values in the kernels' order.
    c_source : str or None
        plant.c, for the fused C loop.
    rhs : callable
        rhs(q, u, t) -> q' as a numpy array, for checks against solve_ivp.
    """

    def __init__(self, synthesis: Synthesis, substeps: int = DEFAULT_SUBSTEPS,
                 params: Mapping[str, float] | None = None, kernel: str = "auto", with_disturbance: bool = True,
                 extra_acceleration: ExtraAcceleration | None = None):
        if kernel not in ("auto", "c", "python"):
            raise ValueError(f"unknown plant kernel {kernel!r}")
        self.substeps = int(substeps)
        extra = extra_acceleration is not None
        acc, names = acceleration_function(synthesis, "math", with_disturbance, extra)
        values = parameter_values(synthesis, params)
        if extra_acceleration is not None:
            values.update(zip(EXTRA_NAMES, extra_acceleration.values()))
        self.param_vector = [values[n] for n in names]
        self._acc = acc
        self.c_source: str | None = None
        self.kernel = "python"
        if kernel in ("auto", "c"):
            try:
                self._use_c(plant_c_source(synthesis, with_disturbance, extra))
            except (OSError, CompileError) as err:
                if kernel == "c":
                    raise CompileError(f"cannot compile the plant kernel: {err}") from err

    def _use_c(self, source: str) -> None:
        dll = ctypes.CDLL(str(build_shared({"plant.c": source}, ["plant.c"], "plant")))
        fn = dll.plant_period
        fn.restype = None
        fn.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_double, ctypes.c_double, ctypes.c_double,
                       ctypes.c_int, ctypes.POINTER(ctypes.c_double)]
        self._dll, self._fn = dll, fn
        self._qbuf = (ctypes.c_double * 4)()
        self._pbuf = (ctypes.c_double * max(1, len(self.param_vector)))(*self.param_vector)
        self.c_source = source
        self.kernel = "c"

    def period(self, q: Sequence[float], u: float, t: float, h: float) -> tuple[float, float, float, float]:
        """q at t + h from q at t, with u held.

        Parameters
        ----------
        q : sequence of 4 floats
        u : float
        t, h : float

        Returns
        -------
        tuple of 4 floats
        """
        if self.kernel == "c":
            buf = self._qbuf
            buf[0], buf[1], buf[2], buf[3] = q
            self._fn(buf, u, t, h, self.substeps, self._pbuf)
            return (buf[0], buf[1], buf[2], buf[3])
        return rk4_period(self._acc, q, u, t, h, self.substeps, self.param_vector)

    def rhs(self, q: Sequence[float], u: float, t: float) -> np.ndarray:
        """q' at (q, u, t).

        Parameters
        ----------
        q : sequence of 4 floats
        u, t : float

        Returns
        -------
        numpy.ndarray
        """
        a = self._acc(*q, u, t, *self.param_vector)
        return np.array([q[1], a[0], q[3], a[1]], dtype=float)

"""The gains the synthesis proposes where the model file gives none (docs/method.md, "The proposed gains").

The targets are the poles of an LQR: the plant linearized at rest, augmented with a chain of four
integrators on x1 = r (at the linear level chi1..chi3 and z span the integrals of x1 of order one
to four), weighted by the model's LQR weights (ibismc_sym.synthesis.lqr.lqr_weights).  The law's
linearized closed loop has eight poles too, but its structure fixes two of them: the (sigma, e4)
loop is closed on its own (sigma' = -kappa4 sigma, e4' = -eta4 e4 on sigma = 0), so its poles are
-kappa4 (with the boundary layer's slope) and -eta4, real; the other six are those of the
backstepping errors e1..e3 and their integrators, which kappa1..kappa3 and eta1..eta3 move.

- Six of the LQR's eight poles go to (e1..e3, chi1..chi3): the structure couples e2 and e3 by
  +-H11(0) (the Lyapunov design's cross terms), which bounds how slow those six can be, so the two
  poles left out are the fastest pair (or two real poles) whose removal leaves six the structure
  reaches; kappa1..kappa3, eta1..eta3 solve for them (Levenberg-Marquardt on the characteristic
  polynomial, many starts of the structured model, refined on `RestLinearization`).
- sigma's pole goes to `SIGMA_MULTIPLE` and z's to `Z_MULTIPLE` times the fastest placed pole:
  under the input limit a sliding loop faster than the outer loops winds up (the flagship's start
  leaves the domain with them at the fastest pole itself), and since z(0) = -e4(0) keeps sigma at 0
  from the start, these poles shape only what the disturbances and the limit do.
- kappa5 from the robustness condition kappa4 kappa5 >= sup |Delta db| + lambda for the
  scenarios' constant disturbances at rest (`SWITCHING_MARGIN`), else `SMALL_KAPPA5`.

Of several exact solutions, the one nearest backstepping's time-scale separation (each loop faster
than the one it serves: kappa1 <= kappa2 <= kappa3) is kept, then the one whose u at the file's
start is smallest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import sympy

from ibismc_sym.core.errors import AssumptionError
from ibismc_sym.core.outputs import significant
from ibismc_sym.core.symbols import CHI, ETA, GAIN_NAMES, KAPPA, U_SYM, R, X, Z
from ibismc_sym.model.types import Model
from ibismc_sym.synthesis.conditions import model_initial_state
from ibismc_sym.synthesis.design import Design
from ibismc_sym.synthesis.gain_placement import EXACT, choose_six
from ibismc_sym.synthesis.lqr import (
    DEFAULT_INPUT_SCALE,
    LQRError,
    LQRWeights,
    integral_augmented_poles,
    linearize_plant,
    lqr_weights,
)
from ibismc_sym.synthesis.regular_form import RegularForm
from ibismc_sym.synthesis.rest_linearization import RestLinearization

__all__ = ["GainProposal", "propose_gains", "SIGMA_MULTIPLE", "Z_MULTIPLE", "SWITCHING_MARGIN", "SMALL_KAPPA5",
           "PLACED_TOLERANCE", "PROPOSED_DIGITS", "SAMPLING_FRACTION", "CHATTER_FRACTION"]

SIGMA_MULTIPLE = 0.1  # sigma's pole, times the fastest placed LQR pole
Z_MULTIPLE = 0.25  # z's pole (eta4), times the fastest placed LQR pole
SWITCHING_MARGIN = 1.25  # kappa4 kappa5 = this times sup |Delta db| (lambda: a quarter of it)
SMALL_KAPPA5 = 1e-3  # the switching gain where the scenarios state no disturbance
# sign(sigma) sampled makes u jump by about 2 kappa4 kappa5 / |b| every sample: no more than this
# share of the input's scale (the flagship's start leaves the domain at ten times it)
CHATTER_FRACTION = 0.01
PLACED_TOLERANCE = 1e-3  # a pole within this share of its target's modulus is placed
PROPOSED_DIGITS = 5  # significant digits of the proposed gains, as a model file holds them
# No target faster than this share of the controller's rate (1/s per 1/period): a sampled loop
# cannot realize a pole near its own rate.
SAMPLING_FRACTION = 0.2


@dataclass(frozen=True)
class GainProposal:
    """The proposed gains and how they were found.

    Parameters
    ----------
    gains : dict of str to float
        All of GAIN_NAMES, to `PROPOSED_DIGITS` significant digits.
    lqr_poles : tuple of complex
        The eight poles of the LQR with the integral states.
    targets : tuple of complex
        The eight targets: six LQR poles, then sigma's and z's.
    achieved : tuple of complex
        The law's linearized poles with `gains`, each beside its target.
    roles : tuple of str
        What each target is ("LQR", "sigma", "z").
    left_out : tuple of complex
        The LQR poles sigma's and z's replace.
    weights : LQRWeights
    integral_time : float
        The integral states' time scale, s.
    residual : float
        The largest |achieved - target| / |target|.
    placed : bool
        residual <= PLACED_TOLERANCE.
    switching : str
        How kappa5 was chosen.
    notes : tuple of str, optional
    """

    gains: dict[str, float]
    lqr_poles: tuple[complex, ...]
    targets: tuple[complex, ...]
    achieved: tuple[complex, ...]
    roles: tuple[str, ...]
    left_out: tuple[complex, ...]
    weights: LQRWeights
    integral_time: float
    residual: float
    placed: bool
    switching: str
    notes: tuple[str, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class _Candidate:
    gains: dict[str, float]
    targets: tuple[complex, ...]
    achieved: tuple[complex, ...]
    residual: float
    placed: bool
    switching: str


# How far (a factor either way) the refinement may move a gain from the structured solution.
REFINE_SPAN = 30.0


def _matched(achieved: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, float]:
    """The achieved poles in the order of their targets, and the largest relative distance."""
    if not np.all(np.isfinite(achieved)):
        return achieved, math.inf
    cost = np.abs(achieved[:, None] - targets[None, :]) / np.abs(targets)[None, :]
    import scipy.optimize  # 0.5-1 s to import: only a proposal pays it (tests/test_layers.py)

    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    ordered = np.empty_like(targets)
    ordered[cols] = achieved[rows]
    return ordered, float(np.max(cost[rows, cols]))


class _Problem:
    """What the search reads of the model: the rest linearization, the disturbance's entry into
    sigma', and u at the start."""

    def __init__(self, model: Model, rf: RegularForm, design: Design):
        self.model = model
        self.lin = RestLinearization(model, rf, design)
        pv = model.parameter_values()
        zero = {x: 0 for x in X}
        self.coupling = float(sympy.sympify(design.H11).subs(pv).subs(zero).evalf())
        g_prime = float(sympy.sympify(rf.G_prime).subs(pv).subs({rf.p2: 0}).evalf())
        G2 = float(sympy.sympify(rf.G2).subs(pv).subs(zero).evalf())
        # a constant acceleration d per channel enters (x2', x4') as (dx2, dx4) d
        entry = {"unactuated": (1.0, 0.0), "actuated": (-g_prime, 1.0), "matched": (0.0, G2)}
        self.disturbances = [(entry[d.channel], abs(d.value)) for d in model.scenarios.disturbances]
        self.u_scale = float(model.input_limit) if model.input_limit else DEFAULT_INPUT_SCALE
        b_rest = sympy.sympify(design.b).xreplace({**pv, **zero, **{r: 0 for r in R}, **{c: 0 for c in CHI}, Z: 0})
        self._b0 = sympy.lambdify([[*KAPPA, *ETA]], b_rest, modules="numpy")  # b may hold the gains (x4* in x4)
        q0 = model_initial_state(model)
        x0 = [float(sympy.sympify(e).subs(pv).subs(dict(zip(model.state_symbols, q0))).evalf()) for e in rf.q_to_x]
        ref = [float(sympy.sympify(r).subs(pv).subs({model.symbol("t"): 0}).evalf()) for r in design.reference_chain]
        at = {**pv, **dict(zip(X, x0)), **dict(zip(R, ref)), **{c: 0 for c in CHI}}
        e4 = sympy.sympify(design.e[3]).xreplace(at)
        law = sympy.sympify(design.U).xreplace({**at, Z: -e4})
        u = sympy.sympify(rf.physical_input).xreplace({**at, U_SYM: law})
        self._u0 = sympy.lambdify([[*KAPPA, *ETA]], u, modules="numpy")
        self.at_rest = not any(x0) and not any(ref)

    def u0(self, gains: Sequence[float]) -> float:
        """|u| at the file's start with chi = 0 and z = -e4 (sigma = 0), inf where not finite."""
        if self.at_rest:
            return 0.0
        with np.errstate(all="ignore"):
            v = complex(self._u0([float(g) for g in gains]))
        return abs(v.real) if math.isfinite(v.real) and abs(v.imag) < 1e-9 else math.inf

    def chatter_cap(self, gains: Sequence[float]) -> float:
        """The kappa4 kappa5 at which sampled sign(sigma) makes u jump by `CHATTER_FRACTION` of its scale."""
        with np.errstate(all="ignore"):
            b0 = abs(float(np.real(self._b0([float(g) for g in gains]))))
        return CHATTER_FRACTION * self.u_scale * b0 / 2.0 if math.isfinite(b0) else 0.0

    def switching_need(self, gains: Sequence[float]) -> float:
        """sup |Delta db| at rest over the scenarios' constant disturbances (0: none)."""
        if not self.disturbances:
            return 0.0
        de4 = self.lin.jacobian(gains)[7] / gains[8]  # z' = eta4 e4: the row of z is eta4 de4
        return max(abs(dx2 * de4[1] + dx4 * de4[3]) * d for (dx2, dx4), d in self.disturbances)


def _sliding_gains(problem: _Problem, block: np.ndarray, sigma_pole: float, z_pole: float) -> tuple[list[float], str]:
    """kappa4, kappa5 and eta4 for the poles of sigma and z with block gains (kappa1..3, eta1..3).

    sigma's pole is kappa4 with sign(sigma) and kappa4 + kappa4 kappa5 / phi inside a boundary layer
    phi; kappa4 kappa5 follows the robustness condition where the scenarios state a disturbance,
    within what the switching allows: with sign(sigma), no more chattering than `CHATTER_FRACTION`
    of the input; with a boundary layer, no more than nine tenths of sigma's pole.
    """
    m = problem.model
    phi = None if m.switching == "sign" else float(m.boundary_layer)  # type: ignore[arg-type]  # sat, tanh have one
    gains = [block[0], block[1], block[2], sigma_pole, SMALL_KAPPA5, block[3], block[4], block[5], z_pole]
    need = problem.switching_need(gains)
    if need == 0.0:
        gains[3] = sigma_pole if phi is None else sigma_pole / (1.0 + SMALL_KAPPA5 / phi)
        return gains, (f"kappa5 = {SMALL_KAPPA5:g}: the scenarios state no disturbance, so the robustness condition "
                       "asks for no switching gain")
    wanted = SWITCHING_MARGIN * need
    cap = problem.chatter_cap(gains) if phi is None else 0.9 * phi * sigma_pole
    product = min(wanted, cap)
    why = (f"kappa4 kappa5 = {product:.4g} = {SWITCHING_MARGIN:g} sup |Delta db| at rest over the scenarios' "
           f"constant disturbances (sup |Delta db| = {need:.4g}): the robustness condition with a margin")
    if product < wanted and phi is None:
        why = (f"kappa4 kappa5 = {product:.4g}: the robustness condition asks {wanted:.4g} (sup |Delta db| = "
               f"{need:.4g} at rest over the scenarios' constant disturbances), but sign(sigma) sampled would make "
               f"u chatter by 2 kappa4 kappa5 / |b| per sample; it is capped at {100 * CHATTER_FRACTION:g} % of the "
               "input's scale, and the integral action removes the constant disturbances instead (switching: tanh "
               "with a boundary_layer meets more of the condition without chattering)")
    elif product < wanted:
        why = (f"kappa4 kappa5 = {product:.4g}: the robustness condition asks {wanted:.4g} (sup |Delta db| = "
               f"{need:.4g} at rest over the scenarios' constant disturbances), but inside the boundary layer "
               f"(phi = {phi:g}) the switching term adds kappa4 kappa5 / phi to sigma's pole; it is capped at nine "
               "tenths of that pole, and the integral action removes the constant disturbances instead (a wider "
               "boundary_layer meets more of the condition)")
    k4 = sigma_pole if phi is None else sigma_pole - product / phi
    gains[3], gains[4] = k4, product / k4
    return gains, why


def _inversions(gains: dict[str, float]) -> float:
    """How far the backstepping loops are from each being faster than the one it serves: the sum of
    log(kappa_i / kappa_(i+1)) where an outer loop is the faster (0: kappa1 <= kappa2 <= kappa3)."""
    k = [gains["kappa1"], gains["kappa2"], gains["kappa3"]]
    return sum(max(0.0, math.log(k[i] / k[i + 1])) for i in range(2))


def propose_gains(model: Model, rf: RegularForm, design: Design) -> GainProposal:
    """The gains that place the linearized closed loop's poles at an LQR's (see the module docstring).

    Parameters
    ----------
    model : Model
        A case II model; its gains are not read.
    rf : RegularForm
    design : Design
        The law with the gains as symbols.

    Returns
    -------
    GainProposal

    Raises
    ------
    AssumptionError
        The linearization at rest has no stabilizing LQR.
    """
    weights = lqr_weights(model)
    A, B = linearize_plant(model, rf)
    rest = {s: 0 for s in model.state_symbols}
    pv = model.parameter_values()
    c = [float(sympy.diff(rf.q_to_x[0], s).subs(pv).subs(rest).evalf()) for s in model.state_symbols]
    try:
        lqr_poles, T = integral_augmented_poles(A, B, c, weights)
    except LQRError as err:
        raise AssumptionError(f"design.gains: none given, and none can be proposed: {err}; give design.gains") from None
    problem = _Problem(model, rf, design)
    chosen = choose_six(lqr_poles, problem.coupling, SAMPLING_FRACTION / model.simulation.controller_period)
    fastest = float(np.max(np.abs(chosen.six)))
    sigma_pole, z_pole = SIGMA_MULTIPLE * fastest, Z_MULTIPLE * fastest
    targets = np.concatenate([chosen.six, [-sigma_pole, -z_pole]])
    best = None
    for block in chosen.solutions:
        candidate = _refined(problem, block, targets, sigma_pole, z_pole)
        g = candidate.gains
        key = (candidate.residual > PLACED_TOLERANCE, round(_inversions(g), 6),
               problem.u0([g[n] for n in GAIN_NAMES]), candidate.residual)
        if best is None or key < best[0]:
            best = (key, candidate)
    assert best is not None  # choose_six gives one gain set at least
    found = best[1]
    notes = tuple(n for n in (chosen.moved,) if n)
    if not found.placed:
        notes += (f"the closest gains found miss their targets by {100 * found.residual:.3g} %: the structure's "
                  "coupling of e2 and e3 bounds how slow the six can be; give design.gains, other design.lqr "
                  "weights, or run `ibismc-synth tune`",)
    return GainProposal(found.gains, tuple(complex(p) for p in lqr_poles), found.targets, found.achieved,
                        ("LQR",) * 6 + ("sigma", "z"), tuple(complex(lqr_poles[i]) for i in chosen.left_out),
                        weights, T, found.residual, found.placed, found.switching, notes)


def _refined(problem: _Problem, block_gains: np.ndarray, targets: np.ndarray, sigma_pole: float,
             z_pole: float) -> _Candidate:
    """The block's gains refined on the rest linearization with the sliding gains set, rounded.

    The structured polynomial is exact where H1 has no term linear in x4; otherwise the rest
    linearization adds its coupling and Levenberg-Marquardt moves the six gains from there.
    """
    gains, _ = _sliding_gains(problem, block_gains, sigma_pole, z_pole)
    fixed = (gains[3], gains[4], gains[8])
    wanted = np.real(np.poly(targets))
    scale = np.maximum(np.abs(wanted[1:]), 1e-300)

    def residual(log_g: np.ndarray) -> np.ndarray:
        g = np.exp(np.clip(log_g, -40.0, 40.0))
        A = problem.lin.jacobian([g[0], g[1], g[2], fixed[0], fixed[1], g[3], g[4], g[5], fixed[2]])
        if not np.all(np.isfinite(A)):
            return np.full(8, 1e6)
        return (np.real(np.poly(np.linalg.eigvals(A))) - wanted)[1:] / scale
    x0 = np.log(block_gains)
    if np.max(np.abs(residual(x0))) > EXACT:
        # within REFINE_SPAN of the structured solution: unbounded, the least-squares walk can trade a
        # smaller residual for a gain driven to 0 and another to 1e9 (gymnasium's InvertedPendulum did)
        span = math.log(REFINE_SPAN)
        import scipy.optimize  # see _matched

        sol = scipy.optimize.least_squares(residual, x0, method="trf", bounds=(x0 - span, x0 + span),
                                           xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if np.max(np.abs(sol.fun)) < np.max(np.abs(residual(x0))):
            x0 = sol.x
    gains, switching = _sliding_gains(problem, np.exp(x0), sigma_pole, z_pole)  # kappa5 with the refined block
    gains = [significant(v, PROPOSED_DIGITS) for v in gains]
    achieved, residual_ = _matched(problem.lin.poles(gains), targets)
    return _Candidate(dict(zip(GAIN_NAMES, gains)), tuple(complex(t) for t in targets),
                      tuple(complex(a) for a in achieved), residual_, residual_ <= PLACED_TOLERANCE, switching)

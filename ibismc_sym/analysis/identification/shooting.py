"""The multiple-shooting least-squares problem, solved by IPOPT, and its sensitivities at the optimum.

The unknowns are the free parameters, on a log scale where the datasheet value is positive
(z = log(p / p0): a damping of 1e-4 and a mass of 2 are moved alike, and stay positive) and as
p = p0 + s z otherwise (s = |p0|, or 1), and the state at every shooting node of every run.  A node
is placed every `stride` samples; between two nodes the model is integrated by RK4 with the logged
input held over each sample (`Plant.interval_function`), and the state it reaches must equal the
next node (the continuity constraints).  The objective is the mean over every measured signal at
every sample of its loss: half its squared residual divided by its noise level, or, for an
encoder's signal given with its quantization step, minus the log-likelihood of its quantized
reading (`quantized`).  The initial state of each
run is its first node: estimated with the parameters.  Multiple shooting keeps each interval short,
so a poor start or a lightly damped plant does not wreck the fit as a single long simulation would.

At the optimum the sensitivity of every residual to (z, the initial states) is the chain of the
intervals' Jacobians (`sensitivities`): the matrix the statistics read.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np

from ibismc_sym.analysis.identification.blocks import hessian_pattern, interval_functions, jacobian_pattern
from ibismc_sym.analysis.identification.plant import Plant
from ibismc_sym.analysis.identification.quantized import loss_function

__all__ = ["Segment", "Scaling", "Solution", "solve", "sensitivities", "initial_nodes"]


@dataclass(frozen=True)
class Segment:
    """One logged run (or the part of one) as the problem reads it.

    Parameters
    ----------
    name : str
        Where it came from, for the reports (``run.csv`` or ``run.csv [0, 7.0) s``).
    t : numpy.ndarray
        Sample times, strictly increasing, shape (N,).
    u : numpy.ndarray
        The physical input at each sample, held until the next, shape (N,).
    y : numpy.ndarray
        The measured signals, shape (N, len(channels)), in the model's units.
    channels : tuple of int
        The state index (0..3: p1, p1', p2, p2') of each column of `y`.
    names : tuple of str
        The model's name of each column of `y`.
    """

    name: str
    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    channels: tuple[int, ...]
    names: tuple[str, ...]

    @property
    def samples(self) -> int:
        """N."""
        return len(self.t)


@dataclass(frozen=True)
class Scaling:
    """How the free parameters are moved: p = p0 exp(z) (log) or p = p0 + scale z.

    Parameters
    ----------
    start : numpy.ndarray
        p0, the datasheet values.
    log : numpy.ndarray of bool
        Log scale (p0 > 0).
    lower, upper : numpy.ndarray
        Bounds on p (-inf/inf where none).
    """

    start: np.ndarray
    log: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def scale(self) -> np.ndarray:
        """s of the linear entries: |p0|, or 1 where p0 = 0."""
        return np.where(self.start != 0, np.abs(self.start), 1.0)

    def to_p(self, z: np.ndarray) -> np.ndarray:
        """p from z.

        Parameters
        ----------
        z : numpy.ndarray

        Returns
        -------
        numpy.ndarray
        """
        z = np.asarray(z, dtype=float)
        return np.where(self.log, self.start * np.exp(np.where(self.log, z, 0.0)), self.start + self.scale * z)

    def dp_dz(self, z: np.ndarray) -> np.ndarray:
        """The diagonal of dp/dz.

        Parameters
        ----------
        z : numpy.ndarray

        Returns
        -------
        numpy.ndarray
        """
        return np.where(self.log, self.to_p(z), self.scale)

    def z_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The bounds on z.

        Returns
        -------
        tuple of numpy.ndarray
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            lo = np.where(self.log, np.log(np.maximum(self.lower, 0.0) / self.start),
                          (self.lower - self.start) / self.scale)
            hi = np.where(self.log, np.log(self.upper / self.start), (self.upper - self.start) / self.scale)
        return np.where(np.isnan(lo), -np.inf, lo), np.where(np.isnan(hi), np.inf, hi)


@dataclass
class Solution:
    """The optimum.

    Parameters
    ----------
    z : numpy.ndarray
        The scaled free parameters.
    p : numpy.ndarray
        The free parameters.
    states : list of numpy.ndarray
        Per segment, the state at every sample, shape (N, 4) (the nodes and the integration between them).
    residuals : list of numpy.ndarray
        Per segment, measured minus modelled, shape (N, len(channels)), in the signals' units.
    status : str
        IPOPT's return status.
    success : bool
    iterations : int
    wall_s : float
        The solve's wall time.
    objective : float
        The mean loss (half the mean squared weighted residual under least squares).
    continuity : float
        The largest continuity defect at the optimum.
    nodes : list of numpy.ndarray
        Per segment, the nodes (4 x K+1).
    multipliers : tuple of numpy.ndarray
        IPOPT's multipliers of the constraints and the bounds (a warm start).
    """

    z: np.ndarray
    p: np.ndarray
    states: list[np.ndarray]
    residuals: list[np.ndarray]
    status: str
    success: bool
    iterations: int
    wall_s: float
    objective: float
    continuity: float
    nodes: list[np.ndarray] = field(default_factory=list)
    multipliers: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))


def _padded(segment: Segment, stride: int) -> tuple[int, np.ndarray, np.ndarray]:
    """K intervals, and u and h (each stride x K, column-major by interval); steps past the end have h = 0."""
    n = segment.samples
    intervals = max(1, math.ceil((n - 1) / stride))
    total = intervals * stride
    h = np.zeros(total)
    h[:n - 1] = np.diff(segment.t)
    u = np.full(total, float(segment.u[-1]))
    u[:n - 1] = segment.u[:n - 1]
    return intervals, u.reshape(intervals, stride).T, h.reshape(intervals, stride).T


def initial_nodes(segment: Segment, stride: int) -> np.ndarray:
    """A first guess of the state at every node (4 x K+1): the measured signals, the velocities not measured
    as the smoothed difference of their positions, a position not measured 0.

    Parameters
    ----------
    segment : Segment
    stride : int

    Returns
    -------
    numpy.ndarray
    """
    from scipy.signal import savgol_filter  # 1-1.5 s to import: only a fit pays it (tests/test_layers.py)

    n = segment.samples
    intervals, _, _ = _padded(segment, stride)
    full = np.zeros((n, 4))
    for col, ch in enumerate(segment.channels):
        full[:, ch] = segment.y[:, col]
    for pos, vel in ((0, 1), (2, 3)):
        if vel in segment.channels or pos not in segment.channels:
            continue
        window = min(n - (1 - n % 2), 31)
        smooth = savgol_filter(full[:, pos], window, 3) if window >= 5 else full[:, pos]
        full[:, vel] = np.gradient(smooth, segment.t) if n > 1 else 0.0
    index = np.minimum(np.arange(intervals + 1) * stride, n - 1)
    return full[index].T


def solve(plant: Plant, segments: Sequence[Segment], scaling: Scaling, sigma: Mapping[str, float], stride: int,
          substeps: int = 1, pinned: np.ndarray | None = None, warm: Solution | None = None,
          warm_duals: bool = False, max_iter: int = 200, steps: Mapping[str, float] | None = None) -> Solution:
    """Solve the multiple-shooting problem with IPOPT, its Hessian the Gauss-Newton one.

    The Hessian of the Lagrangian is replaced by J'J, J the residuals' Jacobian (constrained
    Gauss-Newton, Bock's choice for multiple-shooting estimation): it is positive semidefinite, it
    is built from one dense block per interval, and it drops only terms of the order of the
    residuals.  A signal in `steps` is fitted by the exact likelihood of its quantized readings
    (`quantized`) instead of least squares, and its block is J' diag(loss'') J.

    Parameters
    ----------
    plant : Plant
    segments : sequence of Segment
    scaling : Scaling
    sigma : mapping of str to float
        The noise level of each measured signal (by name): its residuals are divided by it (for a
        signal in `steps`, the noise under the quantizer).
    stride : int
        Samples per shooting interval.
    substeps : int, optional
        RK4 steps per sample.
    pinned : numpy.ndarray, optional
        Rows a with a . z = 0 imposed: the directions the data cannot determine, kept at the datasheet.
    warm : Solution, optional
        A warm start: an earlier solution of the same segments.
    warm_duals : bool, optional
        Start from its multipliers too, with a small barrier: only where the weights are the same
        (the multipliers scale with them).
    max_iter : int, optional
    steps : mapping of str to float, optional
        The quantization step of each signal fitted by the likelihood of its quantized readings.

    Returns
    -------
    Solution
    """
    steps = steps or {}
    n_free = len(plant.free)
    z = ca.MX.sym("z", n_free)
    start, log, scale = (ca.DM(v) for v in (scaling.start, scaling.log.astype(float), scaling.scale))
    p = log * (start * ca.exp(log * z)) + (1 - log) * (start + scale * z)
    dpdz = log * p + (1 - log) * scale
    variables, residuals, continuity, blocks, finals = [z], [], [], [], []
    guesses = [np.zeros(n_free) if warm is None else warm.z]
    shapes, layout = [], []
    offset = n_free
    functions: dict[tuple[int, bool], tuple[ca.Function, ca.Function, ca.Function]] = {}
    jac_blocks = []
    for index, seg in enumerate(segments):
        n_y = len(seg.channels)
        key = (n_y, any(n in steps for n in seg.names))
        if key not in functions:
            functions[key] = interval_functions(plant, stride, substeps, *key)
        residual, block, transition = functions[key]
        intervals, u, h = _padded(seg, stride)
        Y, Wt = _data(seg, stride, intervals, sigma)
        half = np.array([steps.get(n, 0.0) / (2.0 * sigma[n]) for n in seg.names])
        C = np.zeros((n_y, 4))
        C[np.arange(n_y), list(seg.channels)] = 1.0
        X = ca.MX.sym(f"X{index}", 4, intervals + 1)
        args = (X[:, :intervals], ca.DM(u), ca.DM(h), ca.repmat(p, 1, intervals), ca.DM(Y), ca.DM(Wt), ca.DM(C),
                ca.DM(np.repeat(half[:, None], intervals * stride, axis=1)))
        x_end, r = residual.map(intervals)(*args)
        blocks.append(ca.vec(block.map(intervals)(*args, ca.repmat(dpdz, 1, intervals))))
        continuity.append(ca.vec(x_end - X[:, 1:]))
        moved = transition.map(intervals)(X[:, :intervals], ca.DM(u), ca.DM(h), ca.repmat(p, 1, intervals),
                                          ca.repmat(dpdz, 1, intervals))
        jac_blocks.append(ca.vec(moved[1]))
        residuals.append(ca.sum2(r))
        # the last sample is the last node itself where the run ends on one
        w_last = np.zeros(n_y)
        if intervals * stride == seg.samples - 1:
            w_last = np.array([1.0 / sigma[n] for n in seg.names])
        y_last = seg.y[-1] if intervals * stride == seg.samples - 1 else np.zeros(n_y)
        e_last = ca.DM(w_last) * (ca.DM(y_last) - ca.DM(C) @ X[:, intervals])
        value, _, curvature = loss_function().map(n_y)(e_last.T, ca.DM(half).T)
        residuals.append(ca.sum2(value))
        CW = ca.DM(C * w_last[:, None])
        finals.append(ca.vec(CW.T @ (CW * curvature.T)))
        variables.append(ca.vec(X))
        guess = initial_nodes(seg, stride) if warm is None else warm.nodes[index]
        guesses.append(np.asarray(guess).ravel(order="F"))
        shapes.append(intervals + 1)
        layout.append((offset, intervals))
        offset += 4 * (intervals + 1)
    r_all = ca.vertcat(*residuals)
    g = ca.vertcat(*continuity)
    n_pin = 0
    if pinned is not None and len(pinned):
        g = ca.vertcat(g, ca.DM(np.asarray(pinned)) @ z)
        n_pin = len(pinned)
    w = ca.vertcat(*variables)
    n_w = w.shape[0]
    sp, scatter, _ = hessian_pattern(n_w, n_free, layout)
    lam_f, lam_g_sym = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    # the mean of the squared weighted residuals (about 1/2 at the optimum when the noise levels are
    # right): IPOPT's tolerances are absolute, and the sum's round-off would outgrow them on a long log
    mean = 1.0 / max(1, sum(s.samples * len(s.channels) for s in segments))
    hess = ca.Function("hess_gn", [w, ca.MX.sym("p", 0), lam_f, lam_g_sym],
                       [ca.MX(sp, (mean * lam_f) * (scatter @ ca.vertcat(*blocks, *finals)))])
    jac_sp, jac_scatter, constant = jacobian_pattern(n_w, n_free, layout, pinned)
    jac = ca.Function("jac_g_blocks", [w, ca.MX.sym("p", 0)],
                      [g, ca.MX(jac_sp, jac_scatter @ ca.vertcat(*jac_blocks, ca.DM(constant)))])
    nlp: dict[str, Any] = {"x": w, "f": mean * ca.sum1(r_all), "g": g}
    options: dict[str, Any] = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                               "ipopt.max_iter": max_iter, "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6,
                               "ipopt.acceptable_iter": 3, "hess_lag": hess, "jac_g": jac}
    start_from: dict[str, Any] = {}
    if warm is not None and warm_duals and len(warm.multipliers[0]):
        # from an optimum: the barrier small at once, so IPOPT does not walk away from it first
        options.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-8,
                        "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9})
        lam_g = np.zeros(g.shape[0])
        lam_g[:len(warm.multipliers[0])] = warm.multipliers[0][:g.shape[0]]
        start_from = {"lam_g0": lam_g, "lam_x0": warm.multipliers[1]}
    solver = ca.nlpsol("identify", "ipopt", nlp, options)
    zlo, zhi = scaling.z_bounds()
    lbx, ubx = np.full(n_w, -np.inf), np.full(n_w, np.inf)
    lbx[:n_free], ubx[:n_free] = zlo, zhi
    x0 = np.concatenate(guesses)
    x0[:n_free] = np.clip(x0[:n_free], zlo, zhi)
    tic = time.perf_counter()
    out: dict[str, Any] = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0, ubg=0, **start_from)
    wall = time.perf_counter() - tic
    stats = solver.stats()
    wopt = np.asarray(out["x"]).ravel()
    gopt = np.asarray(out["g"]).ravel()
    z_opt = wopt[:n_free]
    fitted = scaling.to_p(z_opt)
    states: list[np.ndarray] = []
    resid: list[np.ndarray] = []
    nodes: list[np.ndarray] = []
    offset = n_free
    for seg, k1 in zip(segments, shapes):
        at = wopt[offset:offset + 4 * k1].reshape(4, k1, order="F")
        offset += 4 * k1
        nodes.append(at)
        full = trajectory(plant, seg, fitted, at, stride, substeps)
        states.append(full)
        resid.append(seg.y - full[:, list(seg.channels)])
    defect = float(np.max(np.abs(gopt[:len(gopt) - n_pin]))) if len(gopt) > n_pin else 0.0
    return Solution(z=z_opt, p=fitted, states=states, residuals=resid, status=stats["return_status"],
                    success=bool(stats["success"]), iterations=int(stats["iter_count"]), wall_s=wall,
                    objective=float(out["f"]), continuity=defect, nodes=nodes,
                    multipliers=(np.asarray(out["lam_g"]).ravel(), np.asarray(out["lam_x"]).ravel()))


def _data(segment: Segment, stride: int, intervals: int,
          sigma: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The measurements and their weights per interval: (n_y x stride K) each, weight 0 past the run's end
    and at the last node (which has its own residual)."""
    total = intervals * stride
    n = segment.samples
    Y = np.zeros((len(segment.channels), total))
    Wt = np.zeros_like(Y)
    take = min(n, total)
    Y[:, :take] = segment.y[:take].T
    Wt[:, :take] = np.array([1.0 / sigma[name] for name in segment.names])[:, None]
    return Y, Wt


def trajectory(plant: Plant, segment: Segment, p: np.ndarray, nodes: np.ndarray, stride: int,
               substeps: int = 1) -> np.ndarray:
    """The state at every sample: each interval integrated from its node.

    Parameters
    ----------
    plant : Plant
    segment : Segment
    p : numpy.ndarray
        The free parameters.
    nodes : numpy.ndarray
        4 x K+1.
    stride, substeps : int

    Returns
    -------
    numpy.ndarray
        Shape (N, 4).
    """
    intervals, u, h = _padded(segment, stride)
    mapped = plant.interval_function(stride, substeps).map(intervals)
    _, inner = mapped(nodes[:, :intervals], u, h, np.tile(np.asarray(p, dtype=float)[:, None], (1, intervals)))
    every = np.hstack([np.asarray(inner), nodes[:, intervals:intervals + 1]])
    return every[:, :segment.samples].T


def sensitivities(plant: Plant, segment: Segment, scaling: Scaling, z: np.ndarray, nodes: np.ndarray, stride: int,
                  substeps: int = 1) -> np.ndarray:
    """d(state at every sample)/d(z, x0): the intervals' Jacobians chained from the first node.

    Parameters
    ----------
    plant : Plant
    segment : Segment
    scaling : Scaling
    z : numpy.ndarray
        The scaled parameters at the optimum.
    nodes : numpy.ndarray
        The nodes at the optimum, 4 x K+1.
    stride, substeps : int

    Returns
    -------
    numpy.ndarray
        Shape (N, 4, len(z) + 4): columns z, then the run's initial state.
    """
    n_free = len(plant.free)
    interval = plant.interval_function(stride, substeps)
    x0, u, h, p = (ca.SX.sym(n, *s) for n, s in (("x0", (4, 1)), ("u", (stride, 1)), ("h", (stride, 1)),
                                                    ("p", (n_free, 1))))
    x_end, inner = interval(x0, u, h, p)
    jac = ca.Function("interval_jacobians", [x0, u, h, p], [ca.jacobian(x_end, x0), ca.jacobian(x_end, p),
                                             ca.jacobian(ca.vec(inner), x0), ca.jacobian(ca.vec(inner), p)])
    intervals, U, H = _padded(segment, stride)
    fitted = scaling.to_p(z)
    Ax, Ap, Cx, Cp = (np.asarray(m) for m in jac.map(intervals)(nodes[:, :intervals], U, H,
                                                                 np.tile(fitted[:, None], (1, intervals))))
    # columns of interval i in the mapped outputs: Ax (4 x 4K), Ap (4 x nK), Cx (4 stride x 4K), Cp (4 stride x nK)
    dpdz = scaling.dp_dz(z)
    S = np.zeros((4, n_free + 4))
    S[:, n_free:] = np.eye(4)
    out = np.zeros((intervals * stride + 1, 4, n_free + 4))
    for i in range(intervals):
        ax, ap = Ax[:, 4 * i:4 * i + 4], Ap[:, n_free * i:n_free * (i + 1)] * dpdz
        cx, cp = Cx[:, 4 * i:4 * i + 4], Cp[:, n_free * i:n_free * (i + 1)] * dpdz
        inner_s = cx @ S
        inner_s[:, :n_free] += cp
        out[i * stride:(i + 1) * stride] = inner_s.reshape(stride, 4, n_free + 4)
        S_next = ax @ S
        S_next[:, :n_free] += ap
        S = S_next
    out[intervals * stride] = S
    return out[:segment.samples]

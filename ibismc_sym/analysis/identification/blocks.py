"""The shooting problem's derivatives, assembled from one small dense block per interval.

Every interval of every run has the same few unknowns (its node, 4 states, and the free
parameters), so the Gauss-Newton Hessian J'J of the residuals and the Jacobian of the continuity
constraints are sums and stacks of dense blocks: (4 + n) x (4 + n) per interval for the one, 4 x
(4 + n) for the other, computed by one CasADi function mapped over the intervals
(`interval_functions`).  Their places in the sparse matrices IPOPT reads are fixed by the layout
of the unknowns, so each is a constant sparse matrix times the blocks' entries
(`hessian_pattern`, `jacobian_pattern`): no symbolic differentiation of the whole problem, whose
graph is as long as the log.
"""

from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np
import scipy.sparse as sparse

from ibismc_sym.analysis.identification.plant import Plant
from ibismc_sym.analysis.identification.quantized import loss_function

__all__ = ["interval_functions", "hessian_pattern", "jacobian_pattern"]


def interval_functions(plant: Plant, stride: int, substeps: int, n_y: int,
                        quantized: bool = True) -> tuple[ca.Function, ca.Function, ca.Function]:
    """Per interval: the end state and the samples' loss, its Hessian block, and the transition's Jacobian.

    Each sample's loss is `quantized.loss_function` of its standardized residual: e^2/2 (least
    squares) where its half width Q is 0, the exact likelihood of a quantized reading elsewhere;
    the block is J' diag(loss'') J, the Gauss-Newton J'J where every Q is 0.

    Parameters
    ----------
    plant : Plant
    stride : int
        Samples per interval.
    substeps : int
        RK4 steps per sample.
    n_y : int
        Measured signals.
    quantized : bool, optional
        False: every Q is 0, and the loss is built as least squares alone (the quantized
        likelihood's tails cost some twice the interval's evaluation, even where Q is 0).

    Returns
    -------
    tuple of casadi.Function
        ``residual(x0, u, h, p, Y, W, C, Q) -> (x_end, loss)``, loss the sum over the interval's samples
        of the loss of e = W * (Y - C X) (C selects the measured channels) with half widths Q;
        ``block(..., D) -> vec(J' diag(loss'') J)``, J = de/d(x0, z) with dp/dz = diag(D);
        ``transition(x0, u, h, p, D) -> (x_end, vec(d x_end/d(x0, z)))``.
    """
    n_free = len(plant.free)
    interval = plant.interval_function(stride, substeps)
    x0, u, h = ca.SX.sym("x0", 4), ca.SX.sym("u", stride), ca.SX.sym("h", stride)
    p, D = ca.SX.sym("p", n_free), ca.SX.sym("D", n_free)
    Y, W = ca.SX.sym("Y", n_y, stride), ca.SX.sym("W", n_y, stride)
    C, Q = ca.SX.sym("C", n_y, 4), ca.SX.sym("Q", n_y, stride)
    x_end, inner = interval(x0, u, h, p)
    r = ca.vec(W * (Y - C @ inner))
    if quantized:
        value, _, curvature = loss_function().map(n_y * stride)(r.T, ca.vec(Q).T)
    else:
        value, curvature = 0.5 * (r ** 2).T, ca.SX.ones(1, n_y * stride)
    J = ca.jacobian(r, ca.vertcat(x0, p)) @ ca.diag(ca.vertcat(ca.DM.ones(4), D))
    A = ca.jacobian(x_end, ca.vertcat(x0, p)) @ ca.diag(ca.vertcat(ca.DM.ones(4), D))
    residual = ca.Function("interval_residual", [x0, u, h, p, Y, W, C, Q], [x_end, ca.sum2(value)])
    block = ca.Function("interval_block", [x0, u, h, p, Y, W, C, Q, D],
                        [ca.vec(ca.densify(J.T @ (J * curvature.T)))])
    transition = ca.Function("interval_transition", [x0, u, h, p, D], [x_end, ca.vec(ca.densify(A))])
    return residual, block, transition


def hessian_pattern(n_w: int, n_free: int, layout: Sequence[tuple[int, int]]) -> tuple[ca.Sparsity, ca.DM, int]:
    """The upper triangle of the Gauss-Newton Hessian from the intervals' dense blocks.

    Parameters
    ----------
    n_w : int
        The unknowns: the scaled parameters first, then each segment's nodes.
    n_free : int
        The free parameters.
    layout : sequence of (int, int)
        Per segment, the offset of its nodes among the unknowns and its number of intervals.

    Returns
    -------
    tuple
        The Hessian's sparsity, the constant matrix that sums the blocks' entries (every segment's
        blocks, column-major, then each segment's last node's 4 x 4 block) into its nonzeros, and
        the number of those entries.
    """
    m = 4 + n_free
    ga0, gb0 = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    a, b = ga0.ravel(order="F"), gb0.ravel(order="F")  # the block's column-major order
    rows, cols, sources = [], [], []
    source = 0
    for offset, intervals in layout:
        base = offset + 4 * np.arange(intervals)[:, None]
        ga = np.where(a < 4, base + a, a - 4)  # intervals x m^2 global indices
        gb = np.where(b < 4, base + b, b - 4)
        keep = ga <= gb
        rows.append(ga[keep])
        cols.append(gb[keep])
        sources.append((source + np.arange(intervals)[:, None] * m * m + np.arange(m * m))[keep])
        source += intervals * m * m
    for offset, intervals in layout:  # the last node's own residual
        last = offset + 4 * intervals
        la0, lb0 = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
        la, lb = la0.ravel(order="F"), lb0.ravel(order="F")
        keep = la <= lb
        rows.append(last + la[keep])
        cols.append(last + lb[keep])
        sources.append(source + np.arange(16)[keep])
        source += 16
    r, c, src = (np.concatenate(v) for v in (rows, cols, sources))
    pairs = np.unique(np.stack([c, r]), axis=1)  # sorted by column, then row: CasADi's nonzero order
    sp = ca.Sparsity.triplet(n_w, n_w, pairs[1].tolist(), pairs[0].tolist())
    key = c.astype(np.int64) * n_w + r
    nz = np.searchsorted(pairs[0].astype(np.int64) * n_w + pairs[1], key)
    A = sparse.csc_matrix((np.ones(len(src)), (nz, src)), shape=(pairs.shape[1], source))
    A.sum_duplicates()
    dm = ca.DM(ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist()), A.data.tolist())
    return sp, dm, source


def jacobian_pattern(n_w: int, n_free: int, layout: Sequence[tuple[int, int]],
                        pinned: np.ndarray | None) -> tuple[ca.Sparsity, ca.DM, np.ndarray]:
    """The continuity constraints' Jacobian from the intervals' transition blocks.

    Row 4 j + a of a segment's constraints is x_end_j[a] - X_{j+1}[a]: its derivative is the block
    d x_end_j / d(X_j, z) and -1 at X_{j+1}[a].  The pinned rows (a . z = 0) are constant.

    Parameters
    ----------
    n_w, n_free : int
        As `hessian_pattern`.
    layout : sequence of (int, int)
        As `hessian_pattern`.
    pinned : numpy.ndarray or None
        The pinned directions, one a row.

    Returns
    -------
    tuple
        The sparsity, the matrix that places the sources (every block's entries, then the
        constants) in its nonzeros, and the constants.
    """
    m = 4 + n_free
    ga0, gb0 = np.meshgrid(np.arange(4), np.arange(m), indexing="ij")
    a, b = ga0.ravel(order="F"), gb0.ravel(order="F")  # the 4 x m block's column-major order
    rows, cols, sources, constants = [], [], [], []
    source, row0 = 0, 0
    for offset, intervals in layout:
        j = np.arange(intervals)[:, None]
        rows.append((row0 + 4 * j + a).ravel())
        cols.append(np.where(b < 4, offset + 4 * j + b, b - 4).ravel())
        sources.append((source + j * 4 * m + np.arange(4 * m)).ravel())
        source += intervals * 4 * m
        row0 += 4 * intervals
    for (offset, intervals), r0 in zip(layout, np.cumsum([0] + [4 * k for _, k in layout])[:-1]):
        k = np.arange(4 * intervals)
        rows.append(r0 + k)
        cols.append(offset + 4 + k)
        sources.append(source + np.arange(len(k)))
        constants.append(-np.ones(len(k)))
        source += len(k)
    if pinned is not None and len(pinned):
        pr, pc = np.nonzero(np.ones_like(pinned))
        rows.append(row0 + pr)
        cols.append(pc)
        sources.append(source + np.arange(len(pr)))
        constants.append(np.asarray(pinned)[pr, pc])
        source += len(pr)
        row0 += len(pinned)
    r, c, src = (np.concatenate(v) for v in (rows, cols, sources))
    n_g = row0
    order = np.lexsort((r, c))  # CasADi's nonzeros: by column, then row; each (row, col) once
    sp = ca.Sparsity.triplet(n_g, n_w, r[order].tolist(), c[order].tolist())
    A = sparse.csc_matrix((np.ones(len(src)), (np.argsort(order), src)), shape=(len(src), source))
    dm = ca.DM(ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist()), A.data.tolist())
    return sp, dm, np.concatenate(constants) if constants else np.zeros(0)

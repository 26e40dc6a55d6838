"""PNG plots of closed-loop runs (matplotlib, Agg backend), like the paper's Fig. 2 to 4."""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from ibismc_sym import controllers
from ibismc_sym.core.outputs import write_atomic

if TYPE_CHECKING:
    from ibismc_sym.simulation.closed_loop import SimResult

__all__ = ["STYLES", "LABELS", "plot_outputs", "plot_errors", "angle_scale", "plot_outputs_single", "plot_convergence",
           "plot_outcome_maps", "OUTCOME_COLORS", "plot_swing_up"]

# Each controller kind's line style and legend label (ibismc_sym.controllers), and the published gains' run.
STYLES = {**{n: dict(k.style) for n, k in controllers.KINDS.items()},
          "published": {"color": "#8c6d1f", "lw": 1.4, "ls": ":"}}
LABELS = {**{n: k.label for n, k in controllers.KINDS.items()}, "published": "IBISMC, published gains"}


def _pyplot():
    # matplotlib's import takes 1 to 2 s; only a command that draws pays for it, not the basic
    # command a user runs on every edit of a model file (bench/bench_cli.py)
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 11, "axes.grid": True, "grid.alpha": 0.3,
                         "savefig.dpi": 110, "figure.dpi": 110, "svg.hashsalt": "ibismc",
                         "axes.titlesize": 12})
    return plt


def _write(fig, path: Path) -> Path:
    """The figure drawn into memory, then written atomically (ibismc_sym.core.outputs) and closed."""
    image = io.BytesIO()
    fig.savefig(image, format=path.suffix.lstrip(".") or "png", metadata={"Software": None})
    _pyplot().close(fig)
    write_atomic(path, image.getvalue())
    return path


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    return _write(fig, path)


def _style(name: str) -> dict:
    return STYLES.get(name, {"lw": 1.2})


def _ended(ax, res, y_at_end: float, name: str) -> None:
    if res.status != "ok":
        ax.plot([res.end_time], [y_at_end], "x", color=_style(name).get("color", "k"), ms=9, mew=2)


def plot_outputs(runs: Mapping[str, SimResult], folder: Path, names: Mapping[str, str], units: Mapping[str, str],
                 scales: Mapping[str, float], reference: float | tuple[np.ndarray, np.ndarray] = 0.0) -> list[Path]:
    """Cart position, pendulum angle and control input, every controller on one axis each.

    `reference` is p1's constant reference, or (t, r(t)) for a time-varying one (drawn as a curve).
    A run that ended early (status other than ok) is marked with an x where it ended.

    Parameters
    ----------
    runs : mapping of str to SimResult
        The runs by controller key; the keys of `STYLES` and `LABELS` get their style and label.
    folder : pathlib.Path
        Where the files are written (it must exist).
    names : mapping of str to str
        Display names of ``"p1"``, ``"p2"`` and ``"u"``; those of p1 and p2 also name the files.
    units : mapping of str to str
        Display units of ``"p1"``, ``"p2"`` and ``"u"``.
    scales : mapping of str to float
        Factors to display units of ``"p1"`` and ``"p2"`` (see `angle_scale`).
    reference : float or tuple of numpy.ndarray, optional
        p1's reference in model units (p2's is 0).

    Returns
    -------
    list of pathlib.Path
        <p1>_position.png, <p2>_angle.png and control_input.png (the whole run beside its first second).
    """
    plt = _pyplot()
    paths = []
    specs = [("p1", 0, f"{names['p1']}_position.png", _label(names['p1'], units['p1'])),
             ("p2", 2, f"{names['p2']}_angle.png", _label(names['p2'], units['p2']))]
    for key, col, fname, ylabel in specs:
        fig, ax = plt.subplots(figsize=(8, 4))
        for name, res in runs.items():
            y = res.q[:, col] * scales[key]
            ax.plot(res.t, y, label=LABELS.get(name, name), **_style(name))
            _ended(ax, res, y[-1], name)
        if key == "p1" and isinstance(reference, tuple):
            ax.plot(reference[0], np.asarray(reference[1]) * scales[key], color="0.4", lw=0.9, ls="--",
                    label="reference")
        else:
            ax.axhline(reference * scales[key] if key == "p1" else 0.0, color="0.4", lw=0.8)  # type: ignore[operator]  # noqa: E501  # p1: a float here
        ax.set_xlabel("time t [s]")
        ax.set_ylabel(ylabel)
        early = any(r.status != "ok" for r in runs.values())
        ax.set_title(f"{names[key]} over time" + (" (x: where a run ended early)" if early else ""))
        ax.legend(loc="best", fontsize=9)
        paths.append(_save(fig, folder / fname))
    # input: full run and a zoom on the first second
    fig, (ax, az) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [2, 1]})
    for name, res in runs.items():
        for a in (ax, az):
            a.plot(res.t, res.u, label=LABELS.get(name, name), **{**_style(name), "lw": 1.0})
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(_label(names['u'], units['u']))
    ax.set_title("control input")
    ax.legend(loc="best", fontsize=9)
    az.set_xlim(0, min(1.0, max(r.t[-1] for r in runs.values())))
    az.set_xlabel("time t [s]")
    az.set_ylabel(_label(names['u'], units['u']))
    az.set_title("first second")
    paths.append(_save(fig, folder / "control_input.png"))
    return paths


def plot_swing_up(runs: Mapping[str, Any], folder: Path, coords: Sequence[tuple[int, str, str, float]],
                  u_name: tuple[str, str], fname: str = "swing_up.png") -> Path:
    """The runs from hanging (ibismc_sym.simulation.swing_up_run.SwingUpRun), one per balance
    controller: the pendulum, the driven coordinate and u over time, each hand-over dotted.

    Parameters
    ----------
    runs : mapping of str to SwingUpRun
        By balance controller's kind (its style and label from `STYLES` and `LABELS`).
    folder : pathlib.Path
    coords : sequence of (int, str, str, float)
        Each drawn coordinate: its index in q, its display name and unit, its factor to display units.
    u_name : (str, str)
        The input's display name and unit.
    fname : str, optional

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    fig, axes = plt.subplots(len(coords) + 1, 1, figsize=(9, 2.4 * (len(coords) + 1)), sharex=True)
    for name, run in runs.items():
        style = {**_style(name), "lw": 1.0}
        for ax, (col, coord, unit, scale) in zip(axes, coords):
            ax.plot(run.t, run.q[:, col] * scale, label=LABELS.get(name, name), **style)
            ax.set_ylabel(_label(coord, unit))
        axes[-1].plot(run.t, run.u, label=LABELS.get(name, name), **style)
        for k in run.hand_overs:
            for ax in axes:
                ax.axvline(run.t[k], color=style.get("color", "k"), lw=0.8, ls=":")
    axes[-1].set_ylabel(_label(*u_name))
    axes[-1].set_xlabel("time t [s]")
    axes[0].set_title("from hanging at rest: swing-up, hand-over (dotted), balance")
    axes[0].legend(loc="best", fontsize=9)
    return _save(fig, folder / fname)


def plot_errors(res: SimResult, folder: Path, fname: str = "sliding_and_errors.png",
                title: str = "IBISMC") -> Path:
    """sigma and e1..e4 over time (one run).

    Parameters
    ----------
    res : SimResult
        The run, with the sliding variable and the errors as the controller computed them.
    folder : pathlib.Path
        Where the file is written (it must exist).
    fname : str, optional
        The file name.
    title : str, optional
        The controller's name in the figure title.

    Returns
    -------
    pathlib.Path
        The PNG written.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(5, 1, figsize=(8, 9), sharex=True)
    series = [("sigma", res.sigma, "sliding variable σ"), ("e1", res.e[:, 0], "e1 = x1 − r"),
              ("e2", res.e[:, 1], "e2 = x2 − x2*"), ("e3", res.e[:, 2], "e3"), ("e4", res.e[:, 3], "e4 = x4 − x4*")]
    for ax, (key, y, label) in zip(axes, series):
        ax.plot(res.t, y, color="#1f4e9c", lw=1.0)
        ax.set_ylabel(label, fontsize=9)
        finite = np.asarray(y)[np.isfinite(y)]
        if finite.size and key != "sigma":
            lim = float(np.max(np.abs(finite)))
            ax.set_ylim(-1.1 * lim if np.min(finite) < 0 else -0.05 * lim, 1.1 * lim if lim > 0 else 1)
    axes[0].set_title(f"{title}: sliding variable and backstepping errors (regular-form units)")
    axes[-1].set_xlabel("time t [s]")
    return _save(fig, folder / fname)


def _label(name: str, unit: str) -> str:
    """An axis label: the name, with its unit where the model file says it."""
    return f"{name} [{unit}]" if unit else name


def angle_scale(is_angle: bool) -> float:
    """The factor from model units to display units: 180/pi for an angle (degrees), else 1.

    Parameters
    ----------
    is_angle : bool
        The coordinate is an angle in radians.

    Returns
    -------
    float
    """
    return 180.0 / math.pi if is_angle else 1.0


def plot_outputs_single(published: SimResult, reference_run: SimResult, folder: Path,
                        names: Mapping[str, str], units: Mapping[str, str], scales: Mapping[str, float],
                        fname: str = "published_gains.png") -> Path:
    """The published-gain run (until it ended) beside the shipped gains: p1, p2 and u.

    The time axis ends at max(2 s, min(end of `reference_run`, 3 x the published run's end)).

    Parameters
    ----------
    published : SimResult
        The run with the paper's published gains; marked with an x where it ended early.
    reference_run : SimResult
        The run with the shipped gains.
    folder : pathlib.Path
        Where the file is written (it must exist).
    names, units : mapping of str to str
        Display names and units of ``"p1"``, ``"p2"`` and ``"u"``.
    scales : mapping of str to float
        Factors to display units of ``"p1"`` and ``"p2"`` (see `angle_scale`).
    fname : str, optional
        The file name.

    Returns
    -------
    pathlib.Path
        The PNG written.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    horizon = max(2.0, min(reference_run.t[-1], 3.0 * published.end_time))
    for res, name in ((reference_run, "ibismc"), (published, "published")):
        sel = res.t <= horizon
        label = LABELS[name] + (f" ({res.status} at {res.end_time:.3f} s)" if res.status != "ok" else "")
        axes[0].plot(res.t[sel], res.q[sel, 0] * scales["p1"], label=label, **_style(name))
        axes[1].plot(res.t[sel], res.q[sel, 2] * scales["p2"], label=label, **_style(name))
        axes[2].plot(res.t[sel], res.u[sel], label=label, **{**_style(name), "lw": 1.0})
        if res.status != "ok":
            for ax, col, sc in ((axes[0], 0, scales["p1"]), (axes[1], 2, scales["p2"])):
                ax.plot([res.end_time], [res.q[-1, col] * sc], "x", color=_style(name)["color"], ms=9, mew=2)
    axes[0].set_ylabel(_label(names['p1'], units['p1']))
    axes[1].set_ylabel(_label(names['p2'], units['p2']))
    axes[2].set_ylabel(_label(names['u'], units['u']))
    axes[2].set_xlabel("time t [s]")
    axes[0].set_title("published gains vs shipped gains (x: where a run ended)")
    axes[0].legend(loc="best", fontsize=9)
    return _save(fig, folder / fname)


def plot_convergence(history: Sequence[Mapping[str, float]], path: Path) -> Path:
    """A tuning run's best settled share and worst settling time against wall time.

    Parameters
    ----------
    history : sequence of mapping
        Per step of the search: elapsed_s, settled, worst_settle (ibismc_sym.analysis.tuning.TuneResult).
    path : pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    t = [h["elapsed_s"] for h in history]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    a.step(t, [100 * h["settled"] for h in history], where="post")
    a.set_xlabel("wall time [s]")
    a.set_ylabel("scenarios settled [%]")
    a.set_ylim(-2, 102)
    a.set_title("best so far: share settled")
    b.step(t, [h["worst_settle"] for h in history], where="post", color="C1")
    b.set_xlabel("wall time [s]")
    b.set_ylabel("worst settling time [s]")
    b.set_title("best so far: worst settling (unsettled: 2x run)")
    return _save(fig, path)


# One color per outcome class of ibismc_sym.analysis.robustness.OUTCOME_CLASSES, in its order.
OUTCOME_COLORS = ("#2ca02c", "#bcbd22", "#9467bd", "#ff7f0e", "#d62728", "#7f7f7f")


def plot_outcome_maps(g1: np.ndarray, g2: np.ndarray, classes: Mapping[str, np.ndarray], labels: Sequence[str],
                      axis_names: tuple[str, str], scale2: float, path: Path) -> Path:
    """Region-of-attraction maps: each start's outcome class on the (p1(0), p2(0)) grid, one panel per controller.

    Parameters
    ----------
    g1, g2 : numpy.ndarray
        The grid's p1(0) and p2(0) values.
    classes : mapping of str to numpy.ndarray
        Panel title -> the class index of each start, p1 major.
    labels : sequence of str
        The classes' names, in index order (the legend).
    axis_names : tuple of str
        The names of p1 and p2.
    scale2 : float
        p2's display scale (180/pi for an angle shown in degrees).
    path : pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    from matplotlib.colors import ListedColormap  # with pyplot: see _pyplot
    cmap = ListedColormap(OUTCOME_COLORS)
    fig, axes = plt.subplots(1, len(classes), figsize=(5.2 * len(classes), 4.2), squeeze=False)
    for ax, (title, cls) in zip(axes[0], classes.items()):
        ax.pcolormesh(g1, g2 * scale2, cls.reshape(len(g1), len(g2)).T, cmap=cmap, vmin=-0.5, vmax=5.5,
                      shading="nearest")
        share = 100.0 * np.mean(cls == 0)
        ax.set_title(f"{title}: {share:.0f} % settle")
        ax.set_xlabel(f"{axis_names[0]}(0)")
        ax.set_ylabel(f"{axis_names[1]}(0)" + (" [deg]" if scale2 != 1.0 else ""))
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in OUTCOME_COLORS]
    fig.legend(handles, list(labels), loc="lower center", ncol=6, fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return _write(fig, path)

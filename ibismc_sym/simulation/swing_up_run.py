"""A closed-loop run of the swing-up supervisor from hanging, and what it measured.

    run = swing_up_run(synthesis, supervisor, duration=10.0)
    swing_up_metrics(synthesis, run)   # time to upright, to settled, peak |u|, travel, energy error

The loop is the sampled one of ibismc_sym.simulation.closed_loop (controller at t_k, zero-order
hold, the model's equations by RK4 over the period), with two differences a swing-up needs: the
pendulum's angle is wrapped to (-pi, pi] after each period (the plant is 2 pi periodic in it, and
the record then shows the upright as 0 whichever way it came up), and the domain's bound on the
pendulum is not a stop (it starts hanging, outside it): only the driven coordinate's travel, the
track, ends a run ("left_domain").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from ibismc_sym.controllers.supervisor import BALANCE, FLAG_HANDED_OVER, SupervisorLike, wrap
from ibismc_sym.simulation.closed_loop import DIVERGENCE_BOUND, RUN_DIVERGED, RUN_LEFT_DOMAIN, RUN_OK
from ibismc_sym.simulation.metrics import settle_dwell
from ibismc_sym.simulation.mujoco import MujocoPlant
from ibismc_sym.simulation.plant import Plant
from ibismc_sym.synthesis import conditions

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["SwingUpRun", "swing_up_run", "swing_up_in_mujoco", "swing_up_metrics", "hanging_state"]


@dataclass
class SwingUpRun:
    """The samples of a supervised run, at t_k = k * period.

    Parameters
    ----------
    t : numpy.ndarray
    q : numpy.ndarray
        (n, 4) the state, the pendulum's angle wrapped.
    u : numpy.ndarray
        The held input from t_k.
    mode : numpy.ndarray
        The supervisor's mode at each sample (SWING 0, BALANCE 1).
    flags : numpy.ndarray
        The supervisor's status bits at each sample.
    energy : numpy.ndarray
        The pendulum's energy at each sample.
    status : str
        ok, diverged or left_domain.
    end_time : float
    message : str
    """

    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    mode: np.ndarray
    flags: np.ndarray
    energy: np.ndarray
    status: str
    end_time: float
    message: str

    @property
    def hand_overs(self) -> np.ndarray:
        """The sample indices at which the supervisor handed over to the balance controller."""
        return np.flatnonzero(self.flags & FLAG_HANDED_OVER)


def hanging_state(synthesis: Synthesis, pendulum_index: int) -> tuple[float, float, float, float]:
    """The pendulum hanging at rest (at pi), the rest of the state 0.

    Parameters
    ----------
    synthesis : Synthesis
    pendulum_index : int

    Returns
    -------
    tuple of 4 floats
    """
    q = [0.0, 0.0, 0.0, 0.0]
    q[pendulum_index] = math.pi
    return tuple(q)  # type: ignore[return-value]


def swing_up_run(synthesis: Synthesis, supervisor: SupervisorLike, *, duration: float = 10.0,
                 period: float | None = None, initial: Sequence[float] | None = None,
                 plant: Plant | None = None) -> SwingUpRun:
    """Run the supervised loop (the module's docstring) from `initial` (default hanging at rest).

    Parameters
    ----------
    synthesis : Synthesis
    supervisor : SupervisorLike
        `Supervisor`, or a backend's (`CasadiSupervisor`).
    duration : float, optional
        s.
    period : float, optional
        The controller's period (default the model's).
    initial : sequence of 4 floats, optional
        (p1, p1', p2, p2'); default `hanging_state`.
    plant : Plant, optional
        The plant (e.g. with other parameter values); default the model's, without its disturbance.

    Returns
    -------
    SwingUpRun
    """
    m = synthesis.model
    h = float(m.simulation.controller_period if period is None else period)
    plant = plant or Plant(synthesis, with_disturbance=False)
    pi = supervisor.pendulum_index
    q0 = list(initial if initial is not None else hanging_state(synthesis, pi))
    q0[pi] = wrap(q0[pi])

    def advance(q: list[float], u: float, t: float) -> list[float]:
        nxt = list(plant.period(q, u, t, h))
        nxt[pi] = wrap(nxt[pi])  # the plant is 2 pi periodic in the pendulum's angle
        return nxt

    return _loop(synthesis, supervisor, q0, int(round(duration / h)), h, advance)


def swing_up_in_mujoco(synthesis: Synthesis, supervisor: SupervisorLike, plant: MujocoPlant, *, duration: float = 10.0,
                       initial: Sequence[float] | None = None) -> SwingUpRun:
    """The supervised loop against MuJoCo's own integration (ibismc_sym.simulation.mujoco), one
    controller step per MuJoCo step; the rest as `swing_up_run` (the record's pendulum angle wrapped,
    MuJoCo's own state left as it integrates it).

    Parameters
    ----------
    synthesis : Synthesis
    supervisor : SupervisorLike
        `Supervisor`, or a backend's (`CasadiSupervisor`).
    plant : MujocoPlant
    duration : float, optional
        s.
    initial : sequence of 4 floats, optional
        Default `hanging_state`.

    Returns
    -------
    SwingUpRun
    """
    q0 = list(initial if initial is not None else hanging_state(synthesis, supervisor.pendulum_index))
    plant.reset(q0)

    def advance(q: list[float], u: float, t: float) -> list[float]:
        plant.step(u)
        return list(plant.state())

    return _loop(synthesis, supervisor, list(plant.state()), int(round(duration / plant.period)), plant.period,
                 advance)


def _loop(synthesis: Synthesis, supervisor: SupervisorLike, q: list[float], n_steps: int, h: float,
          advance: Callable[[list[float], float, float], list[float]]) -> SwingUpRun:
    """The sampled loop of the module's docstring, the plant's period by `advance`."""
    m = synthesis.model
    ref_fn = conditions.reference_function(synthesis)
    pi = supervisor.pendulum_index
    j = supervisor.law.driven_index
    track = m.domain.get(m.state_names[j])
    rows: dict[str, list[Any]] = {k: [] for k in ("t", "q", "u", "mode", "flags", "energy")}
    supervisor.reset(q, ref_fn(0.0))
    status, message, end = RUN_OK, "completed", n_steps * h
    for k in range(n_steps + 1):
        t = k * h
        u = supervisor.step(q, ref_fn(t), h)
        shown = list(q)
        shown[pi] = wrap(shown[pi])
        for key, value in (("t", t), ("q", tuple(shown)), ("u", u), ("mode", supervisor.mode),
                           ("flags", supervisor.flags), ("energy", supervisor.energy_value)):
            rows[key].append(value)
        if k == n_steps:
            break
        q = advance(q, u, t)
        if not all(math.isfinite(v) and abs(v) < DIVERGENCE_BOUND for v in q):
            status, end, message = RUN_DIVERGED, t + h, f"diverged at t = {t + h:.3f} s"
            break
        if track is not None and not track[0] <= q[j] <= track[1]:
            status, end = RUN_LEFT_DOMAIN, t + h
            message = f"{m.state_names[j]} = {q[j]:.4g} left its track [{track[0]:g}, {track[1]:g}] at t = {end:.3f} s"
            break
    return SwingUpRun(t=np.array(rows["t"]), q=np.array(rows["q"], dtype=float), u=np.array(rows["u"]),
                      mode=np.array(rows["mode"], dtype=int), flags=np.array(rows["flags"], dtype=int),
                      energy=np.array(rows["energy"]), status=status, end_time=end, message=message)


def swing_up_metrics(synthesis: Synthesis, run: SwingUpRun, target: float = 0.0,
                     bands: Sequence[float] | None = None) -> dict[str, Any]:
    """What a supervised run measured.

    Parameters
    ----------
    synthesis : Synthesis
    run : SwingUpRun
    target : float, optional
        E0, the energy the law pumps to (the hand-over's energy error is E - E0).
    bands : sequence of 4 floats, optional
        The absolute settling band per coordinate (default the model's,
        ibismc_sym.synthesis.conditions.settle_bands).

    Returns
    -------
    dict
        ``status``; ``upright_s``: the time of the last hand-over (None: none); ``hand_overs`` and
        ``fall_backs``: their counts; ``settled_s``: the first time after which every coordinate stays
        in its band to the end, held for the dwell of the one settling rule
        (ibismc_sym.simulation.metrics.settle_dwell), None where not; ``peak_u``; ``travel``: the
        largest |driven coordinate|; ``energy_error``: E - E0 at the last hand-over.
    """
    m = synthesis.model
    band = np.asarray(bands if bands is not None else conditions.settle_bands(m), dtype=float)
    ref_fn = conditions.reference_function(synthesis)
    r = np.array([ref_fn(float(t))[0] for t in run.t])
    dev = run.q - np.column_stack([r, np.zeros_like(r), np.zeros_like(r), np.zeros_like(r)])
    outside = np.flatnonzero(np.any(~(np.abs(dev) <= band), axis=1))
    settled = None
    if run.status == RUN_OK:
        t_in = float(run.t[0]) if outside.size == 0 else (
            float(run.t[outside[-1] + 1]) if outside[-1] + 1 < len(run.t) else math.inf)
        if run.end_time - t_in >= float(settle_dwell(run.end_time)) and run.mode[-1] == BALANCE:
            settled = t_in
    overs = run.hand_overs
    from_balance = np.flatnonzero((run.mode[1:] != BALANCE) & (run.mode[:-1] == BALANCE))
    driven = m.state_names.index(_driven_name(synthesis))
    return {
        "status": run.status, "message": run.message,
        "upright_s": float(run.t[overs[-1]]) if overs.size else None,
        "hand_overs": int(overs.size), "fall_backs": int(from_balance.size),
        "settled_s": settled,
        "peak_u": float(np.max(np.abs(run.u))),
        "travel": float(np.max(np.abs(run.q[:, driven]))),
        "energy_error": float(run.energy[overs[-1]] - target) if overs.size else None,
        "bands": band.tolist(),
    }


def _driven_name(synthesis: Synthesis) -> str:
    mech = synthesis.model.mechanics
    return mech.driven if mech is not None else synthesis.model.state_names[0]

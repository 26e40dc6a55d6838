"""The generated controller in closed loop with MuJoCo's own integration.

The plant is not the tool's: MuJoCo integrates the MJCF the model file was imported from
(`ibismc_sym.model.importers.mjcf`), with its own dynamics (constraints such as joint limits included),
at the controller's rate.  The chain may be any the import reads (a cart-pole, a Furuta pendulum
whose hinges are at right angles).  Every step the controller (the generated Python module or the
C library through ctypes: `ibismc_sym.controllers.ibismc.make_controller`, or the LQR baseline's
generated code) reads MuJoCo's qpos and qvel of the two joints, as the model file's coordinates
(qpos less the origin's offset the import measured them from), and writes MuJoCo's ctrl of the
actuator, which MuJoCo clamps to its ctrlrange.  MuJoCo's integrator is set to RK4, as the tool's own
simulation uses, and its timestep to the controller period (1 ms) unless a shorter timestep is
given: then the controller's u is held (zero-order hold) over the whole steps of MuJoCo's timestep
that make one period, so that a controller sampled at 100 Hz runs against MuJoCo's integration at
1 kHz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from ibismc_sym.core.errors import UsageError
from ibismc_sym.model.importers.mujoco_compiled import mujoco_module, read_compiled

__all__ = ["BANDS", "MujocoRun", "MujocoPlant", "run_in_mujoco"]

# settled: inside these for the last second of the run (p1, p1', p2, p2'), as the scenarios' defaults
BANDS = (0.02, 0.05, 0.0175, 0.05)


@dataclass(frozen=True)
class MujocoRun:
    """One closed-loop run in MuJoCo.

    Parameters
    ----------
    settled : bool
        Inside `BANDS` at every controller sample of the last second.
    final : tuple of float
        (p1, p1', p2, p2') at the end.
    peak_u : float
        The largest |ctrl| written.
    steps : int
        Controller steps run (each `MujocoPlant.substeps` MuJoCo steps).
    beyond_range : bool, optional
        A sample passed a limited joint's range: MuJoCo's end stop acted (the model file has none).
    """

    settled: bool
    final: tuple[float, float, float, float]
    peak_u: float
    steps: int
    beyond_range: bool = False


class MujocoPlant:
    """An MJCF model and the joints and actuator a model file names, ready to step.

    Parameters
    ----------
    mjcf : str or pathlib.Path
        The MJCF file the model file was imported from.
    unactuated, actuated : str
        The model file's coordinate names (the import's names for the MJCF joints).
    actuator : str, optional
        The MJCF actuator's name (the only one by default).
    period : float, optional
        The controller's period (default 1 ms): one `step` holds u over it.
    timestep : float, optional
        MuJoCo's timestep (default `period`); `period` must be a whole number of them.

    Raises
    ------
    UsageError
        A joint the model file names is not in `mjcf`, or `period` is not whole timesteps.
    """

    def __init__(self, mjcf: str | Path, unactuated: str, actuated: str, actuator: str | None = None,
                 period: float = 1e-3, timestep: float | None = None):
        timestep = period if timestep is None else float(timestep)
        substeps = int(round(period / timestep)) if timestep > 0 else 0
        if substeps < 1 or abs(substeps * timestep - period) > 1e-9 * period:
            raise UsageError(f"the controller period {period:g} s is not a whole number of MuJoCo timesteps "
                             f"{timestep:g} s")
        self.mujoco = mujoco = mujoco_module()
        chain = read_compiled(mjcf, actuator)
        by_coordinate = {jt.coordinate: jt for jt in chain.joints}
        for role, name in (("unactuated", unactuated), ("actuated", actuated)):
            if name not in by_coordinate:
                raise UsageError(f"{mjcf} has no joint the import names {name!r} (the {role} coordinate; its "
                                 f"joints' coordinates: {', '.join(by_coordinate)})")
        first, second = by_coordinate[unactuated], by_coordinate[actuated]
        self.joints = (first.index, second.index)
        self.offsets = (first.offset, second.offset)
        self.model = mujoco.MjModel.from_xml_path(str(mjcf))
        self.model.opt.timestep = timestep
        self.model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
        self.actuator = chain.actuator.index
        self.period = period
        self.timestep = timestep
        self.substeps = substeps
        self.data = mujoco.MjData(self.model)
        # a hinge or slide joint has one qpos and one qvel: their addresses
        self._qpos = tuple(int(self.model.jnt_qposadr[j]) for j in self.joints)
        self._qvel = tuple(int(self.model.jnt_dofadr[j]) for j in self.joints)
        # the joints' ranges where MuJoCo limits them, in the model's coordinates (p1, p2), else None
        self.ranges = tuple((float(self.model.jnt_range[j][0]) - o, float(self.model.jnt_range[j][1]) - o)
                            if self.model.jnt_limited[j] else None for j, o in zip(self.joints, self.offsets))

    def reset(self, q: Sequence[float]) -> None:
        """Start from (p1, p1', p2, p2').

        Parameters
        ----------
        q : sequence of float
        """
        self.mujoco.mj_resetData(self.model, self.data)
        (i, j), (k, l), (o1, o2), d = self._qpos, self._qvel, self.offsets, self.data
        d.qpos[i], d.qvel[k], d.qpos[j], d.qvel[l] = q[0] + o1, q[1], q[2] + o2, q[3]
        self.mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[float, float, float, float]:
        """(p1, p1', p2, p2') now.

        Returns
        -------
        tuple of float
        """
        (i, j), (k, l), (o1, o2), d = self._qpos, self._qvel, self.offsets, self.data
        return float(d.qpos[i]) - o1, float(d.qvel[k]), float(d.qpos[j]) - o2, float(d.qvel[l])

    def step(self, u: float) -> None:
        """Hold ctrl = u for one controller period (`substeps` MuJoCo timesteps).

        Parameters
        ----------
        u : float
        """
        self.data.ctrl[self.actuator] = u
        for _ in range(self.substeps):
            self.mujoco.mj_step(self.model, self.data)


def run_in_mujoco(plant: MujocoPlant, controller: Any, q0: Sequence[float], duration: float) -> MujocoRun:
    """Run a controller against MuJoCo from q0, one controller step per period (`MujocoPlant.step`).

    Parameters
    ----------
    plant : MujocoPlant
    controller : Controller
        With ``reset(q)`` and ``step(q, ref, dt) -> u`` (the generated code's interface).
    q0 : sequence of float
        (p1, p1', p2, p2') at t = 0.
    duration : float
        Seconds.

    Returns
    -------
    MujocoRun
    """
    plant.reset(q0)
    q = plant.state()
    controller.reset(q)
    steps = int(round(duration / plant.period))
    tail = int(round(1.0 / plant.period))
    inside = 0
    peak = 0.0
    beyond = False
    limits = [(i, r) for i, r in ((0, plant.ranges[0]), (2, plant.ranges[1])) if r is not None]
    for n in range(steps):
        u = float(controller.step(q, None, plant.period))
        if not math.isfinite(u):
            u = 0.0
        peak = max(peak, abs(u))
        plant.step(u)
        q = plant.state()
        if not all(math.isfinite(v) for v in q) or abs(q[2]) > 10.0:
            return MujocoRun(False, q, peak, n + 1, beyond)
        beyond = beyond or any(not lo <= q[i] <= hi for i, (lo, hi) in limits)
        if n >= steps - tail:
            inside += all(abs(v) <= b for v, b in zip(q, BANDS))
    return MujocoRun(inside == tail, q, peak, steps, beyond)

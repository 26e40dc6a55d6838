"""The plant and the generated controller as python-control systems, and the plant's A, B.

`linearize(synthesis)` gives A, B (and C, D: the coordinates measured) of the plant at rest, in
the physical input u, with numpy alone; `.statespace()` makes them a python-control
`StateSpace`. `plant_system` and `controller_system` are python-control `NonlinearIOSystem`s, so
that ``control.input_output_response`` runs the generated controller against the plant (or
against a plant of the user's own):

- continuous (``dt=0``): the plant's equations, and the law with its integrators chi1..chi3 and
  z as states (chi' and z' from the generated law, frozen where the step freezes them: saturated,
  singular or in the LQR fallback);
- sampled (``dt`` = the controller period): the generated step itself, and the plant integrated
  over each period by the simulation's RK4 with u held, which is the closed loop `simulate` runs.

Every signal is named: the plant's states and outputs are the model's coordinates and velocities,
its input the physical input; the controller reads those names and writes the input's, so
``control.interconnect([plant, controller], inputs=[], outputs=...)`` connects them by name.
python-control is the optional extra ``ibismc-sym[control]``, imported when one of these systems
is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from ibismc_sym.controllers.ibismc import generated_module
from ibismc_sym.core.errors import ToolError
from ibismc_sym.core.interface import Status
from ibismc_sym.simulation.plant import DEFAULT_SUBSTEPS, acceleration_function, rk4_period
from ibismc_sym.synthesis import conditions
from ibismc_sym.synthesis.dynamics import parameter_values
from ibismc_sym.synthesis.lqr import plant_linearization

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["PlantLinearization", "linearize", "plant_system", "controller_system", "controller_initial_state",
           "closed_loop_system", "CONTROLLER_STATES"]

CONTROLLER_STATES = ("chi1", "chi2", "chi3", "z")
# where the step does not advance the integrators (templates/controller.py.j2, `advance`)
_FROZEN = int(Status.SATURATED | Status.SINGULAR | Status.FALLBACK | Status.NONFINITE_INPUT | Status.BAD_PARAMS)


def _control() -> Any:
    try:
        import control  # an optional extra: only these adapters need it
    except ImportError:
        raise ToolError("python-control is not installed: pip install 'ibismc-sym[control]'") from None
    return control


@dataclass(frozen=True, eq=False)
class PlantLinearization:
    """The plant at rest, x' = A x + B u, y = C x + D u, x = (p1, p1', p2, p2').

    Parameters
    ----------
    A, B, C, D : numpy.ndarray
        (4, 4), (4, 1), (2, 4) and (2, 1): the Jacobians at q = 0, u = 0; y the two coordinates.
    states, inputs, outputs : tuple of str
        The model's names of x, u and y.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def statespace(self) -> Any:
        """The linearization as a python-control StateSpace, its signals named.

        Returns
        -------
        control.StateSpace
        """
        return _control().ss(self.A, self.B, self.C, self.D, states=list(self.states), inputs=list(self.inputs),
                             outputs=list(self.outputs), name="plant at rest")


def linearize(synthesis: Synthesis) -> PlantLinearization:
    """A, B, C, D of the model's plant (no disturbance) linearized at rest, in the physical input.

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    PlantLinearization
        Its `statespace()` is the python-control StateSpace.
    """
    m = synthesis.model
    A, B = plant_linearization(synthesis)
    C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return PlantLinearization(A, B, C, np.zeros((2, 1)), tuple(m.state_names), (m.physical_input,),
                              (m.unactuated.name, m.actuated.name))


def plant_system(synthesis: Synthesis, dt: float = 0.0, disturbance: bool = True,
                 substeps: int = DEFAULT_SUBSTEPS, name: str = "plant") -> Any:
    """The model's plant as a python-control NonlinearIOSystem: states and outputs q, input u.

    Parameters
    ----------
    synthesis : Synthesis
    dt : float, optional
        0: continuous, q' = f(q, u, t); > 0: sampled, q at the next sample from RK4 over dt with u
        held (the simulation's plant).
    disturbance : bool, optional
        Add the model's `simulation.disturbance`.
    substeps : int, optional
        RK4 steps per sample (sampled only).
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
    """
    ct = _control()
    m = synthesis.model
    acc, names = acceleration_function(synthesis, "math", with_disturbance=disturbance)
    values = parameter_values(synthesis)
    params = [values[n] for n in names]

    def rhs(t, x, u, p):
        a1, a2 = acc(*x, float(np.ravel(u)[0]), t, *params)
        return np.array([x[1], a1, x[3], a2], dtype=float)

    def sample(t, x, u, p):
        return np.array(rk4_period(acc, x, float(np.ravel(u)[0]), t, dt, substeps, params), dtype=float)

    states = list(m.state_names)
    return ct.nlsys(sample if dt else rhs, None, inputs=[m.physical_input], outputs=states, states=states,
                    dt=dt if dt else 0, name=name)


def controller_initial_state(synthesis: Synthesis, q0: Sequence[float] | None = None,
                             ref0: Sequence[float] | None = None) -> np.ndarray:
    """The controller's integrators at the start, as the step's reset sets them: chi = 0, z = -e4.

    Parameters
    ----------
    synthesis : Synthesis
    q0 : sequence of 4 floats, optional
        The start (default the model's `simulation.initial`).
    ref0 : sequence of 5 floats, optional
        The reference chain at the start (default the model's at t = 0).

    Returns
    -------
    numpy.ndarray
        (chi1, chi2, chi3, z).
    """
    mod = generated_module(synthesis)
    q = np.asarray(conditions.initial_state(synthesis) if q0 is None else q0, dtype=float)
    r = np.asarray(conditions.reference_function(synthesis)(0.0) if ref0 is None else ref0, dtype=float)
    chi, z, _ = mod.reset_arrays(mod.param_vector(), q, r)
    return np.array([*np.ravel(chi), float(z)])


def controller_system(synthesis: Synthesis, dt: float = 0.0, params: dict[str, float] | None = None,
                      name: str = "controller") -> Any:
    """The generated controller (its numpy module) as a python-control NonlinearIOSystem.

    Parameters
    ----------
    synthesis : Synthesis
    dt : float, optional
        0: continuous, the law's integrators as states with their rates; > 0: the generated step
        sampled every dt (the firmware's controller).
    params : dict, optional
        Parameter values by flat name (gains, u_limit, ...) replacing the defaults.
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        States chi1, chi2, chi3, z (start them at `controller_initial_state`); inputs the model's
        coordinates and velocities; output the physical input. The reference is the model's, r(t).
    """
    ct = _control()
    m = synthesis.model
    mod = generated_module(synthesis)
    P = mod.param_vector(params)
    ref = conditions.reference_function(synthesis)

    last: dict[tuple, tuple] = {}

    def evaluate(t, x, q, h):
        # python-control asks for the output several times at one point: compute it once
        key = (float(t), *map(float, x), *map(float, q), h)
        if key not in last:
            last.clear()
            last[key] = mod.step_scalar(P, q, ref(t), x[:3], x[3], h)
        return last[key]

    def rates(t, x, q, p):
        out, _, _ = evaluate(t, x, q, 0.0)
        frozen = int(out["status"]) & _FROZEN
        return np.zeros(4) if frozen else np.array([*out["chi_dot"], out["z_dot"]], dtype=float)

    def sample(t, x, q, p):
        _, chi, z = evaluate(t, x, q, dt)
        return np.array([*chi, z], dtype=float)

    def output(t, x, q, p):
        return np.array([evaluate(t, x, q, 0.0)[0]["u"]], dtype=float)

    return ct.nlsys(sample if dt else rates, output, inputs=list(m.state_names), outputs=[m.physical_input],
                    states=list(CONTROLLER_STATES), dt=dt if dt else 0, name=name)


def closed_loop_system(synthesis: Synthesis, dt: float = 0.0, plant: Any = None, controller: Any = None) -> Any:
    """The plant and the controller connected by their names, with no external input.

    Parameters
    ----------
    synthesis : Synthesis
    dt : float, optional
        0: continuous; > 0: both sampled every dt.
    plant, controller : control.NonlinearIOSystem, optional
        Systems of one's own in place of `plant_system` and `controller_system` (the same names).

    Returns
    -------
    control.InterconnectedSystem
        States: the plant's, then the controller's; outputs: q and u.
    """
    ct = _control()
    m = synthesis.model
    plant = plant if plant is not None else plant_system(synthesis, dt)
    controller = controller if controller is not None else controller_system(synthesis, dt)
    return ct.interconnect([plant, controller], inputs=[], outputs=[*m.state_names, m.physical_input],
                           name="closed loop")

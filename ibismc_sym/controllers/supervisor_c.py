"""The generated C supervisor (``<name>_step_supervised``) as a controller, through ctypes.

    sup = CSupervisor(synthesis, law, region)
    u = sup.step(q, ref, dt)      # sup.mode, sup.flags, sup.energy_value, sup.status

It compiles ``<name>.c`` (the balance law, as generated for every model) and
``<name>_supervisor.c`` (ibismc_sym.codegen.supervisor) into one library and steps the C; the
same interface as ibismc_sym.controllers.supervisor.Supervisor, which it agrees with to rounding.
"""

from __future__ import annotations

import ctypes
import math
from typing import TYPE_CHECKING, Sequence

from ibismc_sym.codegen import render_all
from ibismc_sym.codegen.supervisor import render_supervisor
from ibismc_sym.controllers.supervisor import SWING, HandOverRegion
from ibismc_sym.core import interface
from ibismc_sym.core.cbuild import BASE_FLAGS, build_shared
from ibismc_sym.synthesis.swing_up import SwingUpLaw

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["CSupervisor", "OPAQUE_BYTES"]

# The balance law's parameter struct and the supervisor's state (which holds the law's state) are
# passed as opaque buffers of this size: the caller needs no layout of them (the C fills them).
OPAQUE_BYTES = 1 << 14


class CSupervisor:
    """The C supervisor of a synthesis's model.

    Parameters
    ----------
    synthesis : Synthesis
    law : SwingUpLaw
    region : HandOverRegion
        Its boxes are the C's defaults (`<name>_sup_default_params`).
    single : bool, optional
        The single-precision build.

    Attributes
    ----------
    mode, flags, status : int
        The mode that ran, the supervisor's flags and the balance law's status at the last step.
    energy_value : float
        E at the last step (0 where it was not finite).
    u : float
    """

    def __init__(self, synthesis: Synthesis, law: SwingUpLaw, region: HandOverRegion, single: bool = False):
        files = {k: v for k, v in render_all(synthesis, casadi=False).items() if k.endswith((".c", ".h"))}
        files.update({k: v.encode() for k, v in render_supervisor(synthesis, law, region.enter, region.leave).items()})
        name = synthesis.model.name
        self.name = name
        flags = (*BASE_FLAGS, *((f"-D{name.upper()}_SINGLE",) if single else ()))
        lib_path = build_shared(files, [f"{name}.c", f"{name}_supervisor.c"],
                                f"libsup{name}-{'f32' if single else 'f64'}", flags)
        self._lib = ctypes.CDLL(str(lib_path))
        real = ctypes.c_float if single else ctypes.c_double
        self._real = real

        class Output(ctypes.Structure):  # <name>_sup_output, as core.interface lays it out
            _fields_ = [(n, real if is_real else ctypes.c_int) for n, is_real, _ in interface.SUPERVISOR_OUTPUTS]

        class Head(ctypes.Structure):  # <name>_sup_state's first members, as supervisor.h.j2 lays them out
            _fields_ = [("mode", ctypes.c_int), ("balance_status", ctypes.c_int),
                        *((n, real if is_real else ctypes.c_int) for n, is_real, _ in interface.SUPERVISOR_ADAPT_STATE)]

        self._Head = Head
        self._Output = Output
        self._out = Output()
        self._state = ctypes.create_string_buffer(OPAQUE_BYTES)
        self._params = ctypes.create_string_buffer(OPAQUE_BYTES)
        self._sup_params = ctypes.create_string_buffer(OPAQUE_BYTES)
        self._step = getattr(self._lib, f"{name}_step_supervised")
        self._step.restype = ctypes.c_int
        getattr(self._lib, f"{name}_default_params")(self._params)
        getattr(self._lib, f"{name}_sup_default_params")(self._sup_params)
        self._init = getattr(self._lib, f"{name}_sup_init")
        self.mode, self.flags, self.status, self.energy_value, self.u = SWING, 0, 0, 0.0, 0.0
        self.reset(())

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int:
        """Start swinging (`<name>_sup_init`).

        Parameters
        ----------
        q : sequence of floats
            Unused (the mode rule reads q at the first step).
        ref : sequence of floats, optional
            Unused.

        Returns
        -------
        int
            0.
        """
        self._init(self._state)
        self.mode, self.flags, self.status = SWING, 0, 0
        return 0

    @property
    def adaptation(self) -> tuple[float, ...]:
        """The swing-up law's own state in the C's struct (interface.SUPERVISOR_ADAPT_STATE order).

        Returns
        -------
        tuple of float
            shift, rate_sign, armed.
        """
        head = self._Head.from_buffer(self._state)
        return tuple(float(getattr(head, n)) for n, _, _ in interface.SUPERVISOR_ADAPT_STATE)

    def raw_step(self, q: Sequence[float] | None, ref: Sequence[float] | None, dt: float,
                 null_state: bool = False) -> float:
        """One step with any input, NULL pointers included (None; `null_state` for the state).

        Parameters
        ----------
        q : sequence of 4 floats or None
        ref : sequence of 5 floats or None
        dt : float
        null_state : bool, optional

        Returns
        -------
        float
            out->u (0 where the output was not written).
        """
        arr4, arr5 = self._real * 4, self._real * 5
        qa = None if q is None else arr4(*q)
        ra = None if ref is None else arr5(*list(ref)[:5])
        self._out = self._Output()
        self.flags = int(self._step(None if null_state else self._state, self._sup_params, self._params, qa, ra,
                                    self._real(dt), ctypes.byref(self._out)))
        self.mode, self.status = int(self._out.mode), int(self._out.status)
        self.energy_value, self.u = float(self._out.energy), float(self._out.u)
        return self.u

    def step(self, q: Sequence[float], ref: Sequence[float] | None, dt: float) -> float:
        """One sample (`<name>_step_supervised`).

        Parameters
        ----------
        q : sequence of 4 floats
        ref : sequence of floats or None
            r0..r4 (None: 0).
        dt : float

        Returns
        -------
        float
            u.
        """
        u = self.raw_step([float(v) for v in q], None if ref is None else [float(v) for v in ref], float(dt))
        return u if math.isfinite(u) else 0.0

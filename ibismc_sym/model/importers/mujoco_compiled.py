"""What MuJoCo's compiled model says of a two-joint chain: numbers only, no symbols.

MuJoCo compiles the MJCF (`mujoco.MjModel`), and this module reads its compiled figures: each
body's frame (position and quaternion in its parent's), centre of mass, principal inertia and its
frame, mass and gravity compensation; each joint's kind, axis and anchor in its body's frame,
range, damping, armature, stiffness and spring reference; the actuator's joint, gear, gain, affine
bias and control range; gravity and the disable flags.  What the model cannot represent is refused
(`UsageError`), and what it leaves out is noted.

It also finds the origin of the model's coordinates: the equilibrium of gravity and the springs
nearest MuJoCo's qpos = 0, found with MuJoCo's own generalized forces (``qfrc_bias - qfrc_passive``
at rest).  The method needs the origin to be an equilibrium (assumption A2), and an MJCF's qpos = 0
often is not one: gymnasium's inverted pendulum has its pole's centre of mass 0.5 mm off the
vertical through the hinge.  The model file's coordinate is then MuJoCo's qpos less that offset.

mujoco is an optional extra (``pip install ibismc-sym[mujoco]``), imported only by `mujoco_module`.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ibismc_sym.core.errors import ToolError, UsageError
from ibismc_sym.model.names import name_problem

__all__ = ["Actuator", "Body", "CompiledChain", "EXTRA", "Joint", "compile_mjcf", "identifier", "mujoco_module",
           "read_compiled"]

EXTRA = "ibismc-sym[mujoco]"
# an equilibrium's generalized forces, relative to their size near it, below which it is one
_EQUILIBRIUM_TOL = 1e-12


def mujoco_module() -> Any:
    """The mujoco module, or the error that names the extra to install (exit status 5).

    Returns
    -------
    module

    Raises
    ------
    ToolError
        mujoco is not installed.
    """
    try:
        import mujoco  # optional heavy dependency: only `ibismc-synth import` and its tests need it
    except ImportError:
        raise ToolError(f"MuJoCo is not installed: pip install '{EXTRA}' (the mujoco extra)") from None
    return mujoco


def compile_mjcf(path: str | Path) -> Any:
    """MuJoCo's compiled model of an MJCF file.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    mujoco.MjModel

    Raises
    ------
    ToolError
        mujoco is not installed.
    UsageError
        MuJoCo cannot read or compile the file.
    """
    mujoco = mujoco_module()
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as error:  # MuJoCo's parse and compile errors
        raise UsageError(f"MuJoCo cannot compile {path}: {str(error).strip().splitlines()[0]}") from None


def identifier(text: str, taken: set[str], fallback: str) -> str:
    """A declared name from an MJCF name: letters, digits and '_', valid and not taken.

    Parameters
    ----------
    text : str
        The MJCF's name (may be empty).
    taken : set of str
        Names already used; the new one is added.
    fallback : str
        The name where `text` gives none.

    Returns
    -------
    str
    """
    name = re.sub(r"[^A-Za-z0-9_]", "_", text or "").strip("_") or fallback
    if not name[0].isalpha():
        name = f"{fallback}_{name}"
    base, n = name, 1
    while name_problem(name) or name in taken:
        n += 1
        name = f"{base}_{n}"
    taken.add(name)
    return name


@dataclass(frozen=True)
class Joint:
    """One joint of the chain, as compiled.

    Parameters
    ----------
    index : int
        MuJoCo's joint id (0 or 1; also its qpos and qvel address).
    name : str
        The MJCF's name ('' where it has none).
    coordinate, velocity : str
        The model file's names for its coordinate and velocity.
    kind : str
        ``slide`` or ``hinge``.
    body : int
        The body it moves.
    axis, anchor : tuple of float
        The axis and the anchor in the body's frame.
    range : tuple of float or None
        Its range in MuJoCo's qpos, where limited.
    damping, armature, stiffness, springref, qpos0 : float
        MuJoCo's figures (springref and qpos0 in qpos).
    offset : float
        MuJoCo's qpos at the model's origin: the model's coordinate is qpos - offset.
    """

    index: int
    name: str
    coordinate: str
    velocity: str
    kind: str
    body: int
    axis: tuple[float, float, float]
    anchor: tuple[float, float, float]
    range: tuple[float, float] | None
    damping: float
    armature: float
    stiffness: float
    springref: float
    qpos0: float
    offset: float = 0.0


@dataclass(frozen=True)
class Body:
    """One body with its frame and inertia, as compiled.

    Parameters
    ----------
    index, parent : int
        MuJoCo's body ids.
    name : str
        A name for it (the MJCF's, or ``body<N>``).
    pos, quat : tuple of float
        Its frame in its parent's (quaternion w, x, y, z).
    ipos, iquat : tuple of float
        Its centre of mass and principal axes in its own frame.
    inertia : tuple of float
        The principal moments of inertia about the centre of mass.
    mass, gravcomp : float
        Mass; the share of its weight MuJoCo compensates.
    joints : tuple of int
        Its joints, in MuJoCo's order.
    """

    index: int
    parent: int
    name: str
    pos: tuple[float, ...]
    quat: tuple[float, ...]
    ipos: tuple[float, ...]
    iquat: tuple[float, ...]
    inertia: tuple[float, ...]
    mass: float
    gravcomp: float
    joints: tuple[int, ...]


@dataclass(frozen=True)
class Actuator:
    """The actuator that is the input: force = gear (gain ctrl + bias0 + bias1 length + bias2 rate).

    Parameters
    ----------
    index : int
        MuJoCo's actuator id.
    name : str
        The MJCF's name.
    joint : int
        The joint it drives.
    gear, gain : float
        Its gear and gain.
    bias : tuple of float
        Its affine bias (0, 0, 0 where none).
    ctrlrange : tuple of float or None
        Its control range, where MuJoCo clamps ctrl.
    """

    index: int
    name: str
    joint: int
    gear: float
    gain: float
    bias: tuple[float, float, float]
    ctrlrange: tuple[float, float] | None


@dataclass
class CompiledChain:
    """A two-joint chain as MuJoCo compiled it (`read_compiled`).

    Parameters
    ----------
    source : str
        The MJCF file as named.
    model_name : str
        The MJCF's model name ('' where none).
    version : str
        mujoco's version.
    joints : list of Joint
        In MuJoCo's order.
    bodies : list of Body
        Every body but the world, parents before children.
    actuator : Actuator
    gravity : tuple of float
        The gravity vector (0 where disabled).
    notes : list of str
        What the model leaves out.
    taken : set of str
        The names the joints' coordinates and velocities took.
    equilibrium_found : bool
        Whether an equilibrium near qpos = 0 was found (the offsets are 0 where not).
    """

    source: str
    model_name: str
    version: str
    joints: list[Joint]
    bodies: list[Body]
    actuator: Actuator
    gravity: tuple[float, float, float]
    notes: list[str] = field(default_factory=list)
    taken: set[str] = field(default_factory=set)
    equilibrium_found: bool = True


def _refuse(message: str) -> UsageError:
    return UsageError(f"not a two-joint chain the import reads: {message}")


def _disabled(mujoco: Any, model: Any, flag: str) -> bool:
    bit = getattr(mujoco.mjtDisableBit, flag, None)
    return bit is not None and bool(int(model.opt.disableflags) & int(bit))


def _actuator(mujoco: Any, model: Any, path: str | Path, wanted: str | None, notes: list[str]) -> Actuator:
    """The input's actuator: the only one, or the one named; the others must exert no force at ctrl = 0."""
    name_of = lambda i: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or ""  # noqa: E731
    if model.nu == 0:
        raise _refuse("it has no actuator")
    if _disabled(mujoco, model, "mjDSBL_ACTUATION"):
        raise _refuse("its actuation is disabled (<flag actuation=\"disable\"/>)")
    if wanted is None and model.nu > 1:
        names = [name_of(i) for i in range(model.nu)]
        raise UsageError(f"{path} has {model.nu} actuators ({', '.join(names)}): name one with --actuator")
    k = 0 if wanted is None else mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, wanted)
    if k < 0:
        raise UsageError(f"{path} has no actuator named {wanted!r}")
    aname = name_of(k)
    if int(model.actuator_trntype[k]) != int(mujoco.mjtTrn.mjTRN_JOINT):
        raise _refuse(f"actuator {aname} does not act on a joint")
    if int(model.actuator_dyntype[k]) != int(mujoco.mjtDyn.mjDYN_NONE):
        raise _refuse(f"actuator {aname} has activation dynamics (dyntype); the method needs a direct input")
    affine = (int(mujoco.mjtBias.mjBIAS_NONE), int(mujoco.mjtBias.mjBIAS_AFFINE))
    if int(model.actuator_gaintype[k]) != int(mujoco.mjtGain.mjGAIN_FIXED) or \
            int(model.actuator_biastype[k]) not in affine:
        raise _refuse(f"actuator {aname}'s gain or bias is not affine")
    bias = tuple(float(v) for v in model.actuator_biasprm[k, :3]) \
        if int(model.actuator_biastype[k]) == int(mujoco.mjtBias.mjBIAS_AFFINE) else (0.0, 0.0, 0.0)
    clamped = bool(model.actuator_ctrllimited[k]) and not _disabled(mujoco, model, "mjDSBL_CLAMPCTRL")
    if bool(model.actuator_forcelimited[k]):
        notes.append(f"actuator {aname}'s forcerange is left out: input.limit bounds the control instead")
    for i in range(model.nu):
        if i == k:
            continue
        if int(model.actuator_biastype[i]) != int(mujoco.mjtBias.mjBIAS_NONE) and \
                np.any(model.actuator_biasprm[i] != 0):
            raise _refuse(f"actuator {name_of(i)} exerts a force with its ctrl held at 0 (its bias): remove it, "
                          "or make it the input with --actuator")
        notes.append(f"actuator {name_of(i)} is left out (held at 0)")
    return Actuator(index=k, name=aname, joint=int(model.actuator_trnid[k, 0]), gear=float(model.actuator_gear[k, 0]),
                    gain=float(model.actuator_gainprm[k, 0]), bias=bias,  # type: ignore[arg-type]
                    ctrlrange=tuple(float(v) for v in model.actuator_ctrlrange[k]) if clamped else None)  # type: ignore[arg-type]


def _check_forces(mujoco: Any, model: Any, notes: list[str]) -> None:
    """Refuse what changes the accelerations beyond the chain's own (constraints, tendons' springs), note
    what is left out (dry friction, fluid forces)."""
    if model.neq > 0 and np.any(model.eq_active0):
        raise _refuse("it has equality constraints (the method is for an open chain)")
    if model.ntendon > 0 and (np.any(model.tendon_stiffness != 0) or np.any(model.tendon_damping != 0)):
        raise _refuse("a tendon has stiffness or damping (forces the import does not model)")
    if float(model.opt.density) > 0 or float(model.opt.viscosity) > 0:
        notes.append("MuJoCo's fluid forces (option density and viscosity) are left out")
    for j in range(2):
        if float(model.dof_frictionloss[j]) > 0 and not _disabled(mujoco, model, "mjDSBL_FRICTIONLOSS"):
            jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or str(j)
            notes.append(f"joint {jname}'s frictionloss {float(model.dof_frictionloss[j]):g} (dry friction) is "
                         "left out: the method needs smooth dynamics")
        if hasattr(model, "jnt_actfrclimited") and bool(model.jnt_actfrclimited[j]):
            jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or str(j)
            notes.append(f"joint {jname}'s actuatorfrcrange is left out: input.limit bounds the control instead")


def _rest_forces(mujoco: Any, model: Any) -> Any:
    """q -> MuJoCo's generalized force of gravity and the springs at rest, without the actuators: the
    model's dV/dq."""
    data = mujoco.MjData(model)

    def forces(q: np.ndarray) -> np.ndarray:
        data.qpos[:] = q
        data.qvel[:] = 0
        data.ctrl[:] = 0
        mujoco.mj_forward(model, data)
        return np.asarray(data.qfrc_bias - data.qfrc_passive, dtype=float)

    return forces


def _equilibrium(mujoco: Any, model: Any, kinds: list[str], ranges: list[tuple[float, float] | None]) -> \
        np.ndarray | None:
    """The equilibrium of gravity and the springs nearest qpos = 0 (exactly 0 in a coordinate that is at
    one already), or None where none is found within the joints' ranges (and half a turn for a hinge)."""
    forces = _rest_forces(mujoco, model)
    zero = np.zeros(2)
    probes = [forces(zero)] + [forces(s * 0.5 * np.eye(2)[j]) for j in range(2) for s in (-1, 1)]
    scale = max(float(np.max(np.abs(p))) for p in probes)
    if scale == 0 or float(np.max(np.abs(probes[0]))) <= _EQUILIBRIUM_TOL * scale:
        return zero
    from scipy.optimize import least_squares  # 0.5-1 s to import: only `import` pays it (tests/test_layers.py)

    solution = least_squares(forces, zero, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    q = np.where(np.abs(solution.x) < 1e-13, 0.0, solution.x)
    if float(np.max(np.abs(forces(q)))) > _EQUILIBRIUM_TOL * scale:
        return None
    for j in range(2):
        if kinds[j] == "hinge" and abs(q[j]) > math.pi:
            return None
        limits = ranges[j]
        if limits is not None and not limits[0] <= q[j] <= limits[1]:
            return None
    return q


def read_compiled(path: str | Path, actuator: str | None = None) -> CompiledChain:
    """Compile an MJCF file with MuJoCo and read its two-joint chain's figures.

    Parameters
    ----------
    path : str or pathlib.Path
        The MJCF (XML) file.
    actuator : str, optional
        The actuator's name; needed only where the model has more than one.

    Returns
    -------
    CompiledChain

    Raises
    ------
    ToolError
        mujoco is not installed (exit status 5).
    UsageError
        The file does not compile, or is not a chain of two slide or hinge joints driven by one
        actuator on one of them with no forces the import does not model.
    """
    mujoco = mujoco_module()
    model = compile_mjcf(path)
    name_of = lambda kind, i: mujoco.mj_id2name(model, kind, i) or ""  # noqa: E731
    if model.njnt != 2 or model.nq != 2 or model.nv != 2:
        raise _refuse(f"it has {model.njnt} joints ({model.nq} position coordinates); the method is for two")
    kinds = {int(mujoco.mjtJoint.mjJNT_SLIDE): "slide", int(mujoco.mjtJoint.mjJNT_HINGE): "hinge"}
    notes: list[str] = []
    taken: set[str] = set()
    no_damping, no_springs = _disabled(mujoco, model, "mjDSBL_DAMPER"), _disabled(mujoco, model, "mjDSBL_SPRING")
    raw: list[dict[str, Any]] = []
    for j in range(2):
        kind = kinds.get(int(model.jnt_type[j]))
        jname = name_of(mujoco.mjtObj.mjOBJ_JOINT, j)
        if kind is None:
            raise _refuse(f"joint {jname or j} is neither a slide nor a hinge")
        coordinate = identifier(jname, taken, f"q{j + 1}")
        limited = bool(model.jnt_limited[j]) if hasattr(model, "jnt_limited") else bool(model.jnt_range[j].any())
        raw.append(dict(index=j, name=jname, coordinate=coordinate,
                        velocity=identifier(f"d{coordinate}", taken, f"dq{j + 1}"), kind=kind,
                        body=int(model.jnt_bodyid[j]), axis=tuple(float(v) for v in model.jnt_axis[j]),
                        anchor=tuple(float(v) for v in model.jnt_pos[j]),
                        range=tuple(float(v) for v in model.jnt_range[j]) if limited else None,
                        damping=0.0 if no_damping else float(model.dof_damping[j]),
                        armature=float(model.dof_armature[j]),
                        stiffness=0.0 if no_springs else float(model.jnt_stiffness[j]),
                        springref=float(model.qpos_spring[j]), qpos0=float(model.qpos0[j])))
    _check_forces(mujoco, model, notes)
    chosen = _actuator(mujoco, model, path, actuator, notes)
    rest = copy.copy(model)  # fluid forces are left out of the model: out of its rest forces too
    rest.opt.density = rest.opt.viscosity = 0.0
    offsets = _equilibrium(mujoco, rest, [r["kind"] for r in raw], [r["range"] for r in raw])
    found = offsets is not None
    if offsets is None:
        offsets = np.zeros(2)
        notes.append("no equilibrium of gravity and the springs was found near qpos = 0: the coordinates are "
                     "MuJoCo's qpos, and the origin is not an equilibrium (assumption A2 will fail)")
    joints = [Joint(**r, offset=float(offsets[r["index"]])) for r in raw]
    bodies = []
    for b in range(1, model.nbody):
        adr, num = int(model.body_jntadr[b]), int(model.body_jntnum[b])
        bodies.append(Body(index=b, parent=int(model.body_parentid[b]),
                           name=name_of(mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}",
                           pos=tuple(float(v) for v in model.body_pos[b]),
                           quat=tuple(float(v) for v in model.body_quat[b]),
                           ipos=tuple(float(v) for v in model.body_ipos[b]),
                           iquat=tuple(float(v) for v in model.body_iquat[b]),
                           inertia=tuple(float(v) for v in model.body_inertia[b]), mass=float(model.body_mass[b]),
                           gravcomp=float(model.body_gravcomp[b]) if hasattr(model, "body_gravcomp") else 0.0,
                           joints=tuple(range(adr, adr + num)) if adr >= 0 else ()))
    gravity = (0.0, 0.0, 0.0) if _disabled(mujoco, model, "mjDSBL_GRAVITY") else \
        tuple(float(v) for v in model.opt.gravity)
    return CompiledChain(source=str(path), model_name=name_of(mujoco.mjtObj.mjOBJ_MODEL, 0) or "",
                         version=str(mujoco.__version__), joints=joints, bodies=bodies, actuator=chosen,
                         gravity=gravity, notes=notes, taken=taken, equilibrium_found=found)  # type: ignore[arg-type]

"""`ibismc-synth import`: a MuJoCo MJCF model of a two-joint chain -> a `mechanics`-form model file.

MuJoCo compiles the MJCF and its compiled figures are read (`mujoco_compiled`); the chain's
energies are built from its own kinematics (`chain_energies`): any two slide or hinge joints, the
hinges' axes in any direction (a Furuta pendulum, a pendulum on a turntable), centres of mass off
the axes, each body's full inertia, armature, damping and stiffness.  The input's generalized
force is the actuator's on its joint, gear (gain u + bias), in the control u.  The model file's
loader then derives M11..M22 from the energies (`ibismc_sym.model.mechanics`): the file holds no
hand step.  Before the file is returned it is loaded, and its accelerations are compared with
MuJoCo's `mj_forward` over the domain (`mjcf_check`).

The coordinates are MuJoCo's qpos measured from the equilibrium of gravity and the springs nearest
qpos = 0 (the method needs the origin to be one).  The coordinate roles: the actuator's joint is
the actuated coordinate unless that puts the chain outside the method's class and the other way
round does not (a cart-pole's cart is p1, as in the paper), or the command line says (`roles`).
mujoco is an optional extra (``pip install ibismc-sym[mujoco]``); without it the command exits 5
naming the extra.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy
from sympy.printing.str import StrPrinter

from ibismc_sym.core.errors import UsageError
from ibismc_sym.model.importers.chain_energies import MjcfChain, chain_energies
from ibismc_sym.model.importers.mjcf_check import check_against_mujoco
from ibismc_sym.model.importers.mujoco_compiled import (
    EXTRA,
    CompiledChain,
    Joint,
    identifier,
    mujoco_module,
    read_compiled,
)
from ibismc_sym.model.loading import load_model_text

__all__ = ["EXTRA", "MjcfChain", "import_mjcf", "mujoco_module", "read_chain", "roles"]

_INSIDE = 0.98  # a domain stops this far inside the first point where the input no longer reaches p2


def read_chain(path: str | Path, actuator: str | None = None) -> MjcfChain:
    """Compile an MJCF file with MuJoCo and build T, V, R and the input's force from its figures.

    Parameters
    ----------
    path : str or pathlib.Path
        The MJCF (XML) file.
    actuator : str, optional
        The actuator's name; needed only where the model has more than one.

    Returns
    -------
    MjcfChain

    Raises
    ------
    ToolError
        mujoco is not installed (exit status 5).
    UsageError
        The file does not compile, or is not a chain of two slide or hinge joints driven by one
        actuator on one of them.
    """
    return chain_energies(read_compiled(path, actuator))


class _Printer(StrPrinter):
    """sympy's text with the MJCF's numbers as the decimals they were written as (0.36, not 9/25)."""

    def _print_Float(self, expr: sympy.Float) -> str:
        return repr(float(expr))


def _decimals(expr: sympy.Expr) -> sympy.Expr:
    """Every number to 14 significant digits (the round-off of MuJoCo's frames goes: 0.15, not
    0.14999999999999997, and 1, not 0.9999999999999998; the accelerations stay within 1e-11 of
    MuJoCo's on skew 3-D chains, 1e-14 on aligned ones), a rational with a denominator above 16 as a
    Float (printed as its shortest decimal)."""
    out = {}
    for r in expr.atoms(sympy.Rational):
        if r.q == 1:
            continue
        rounded = sympy.Rational(f"{float(r):.14g}")
        out[r] = rounded if rounded.q <= 16 else sympy.Float(float(rounded), 17)
    return expr.xreplace(out)


def _text(expr: sympy.Expr, velocities: tuple = ()) -> str:
    """An energy as text: collected by the velocities' monomials, the figures as decimals."""
    expr = sympy.expand(_decimals(sympy.expand(expr)))
    if velocities:
        expr = sympy.collect(expr, [a * b for i, a in enumerate(velocities) for b in velocities[i:]])
    return _Printer().doprint(expr)


def roles(chain: MjcfChain, unactuated: str | None, actuated: str | None) -> tuple[int, int]:
    """(p1, p2) as joint indices: as asked, or the actuator's joint as p2 where that is in the method's
    class, else as p1 where that is.

    Parameters
    ----------
    chain : MjcfChain
    unactuated, actuated : str or None
        The MJCF joint names the command line gave for p1 and p2.

    Returns
    -------
    tuple of int

    Raises
    ------
    UsageError
        A joint named is not in the model, or both name the same.
    """
    by_name = {jt.name: j for j, jt in enumerate(chain.joints)}
    for flag, name in (("--unactuated", unactuated), ("--actuated", actuated)):
        if name is not None and name not in by_name:
            raise UsageError(f"{flag}: the model has no joint {name!r} (its joints: {', '.join(by_name)})")
    if unactuated is not None and actuated is not None:
        if unactuated == actuated:
            raise UsageError("--unactuated and --actuated name the same joint")
        return by_name[unactuated], by_name[actuated]
    if unactuated is not None:
        return by_name[unactuated], 1 - by_name[unactuated]
    if actuated is not None:
        return 1 - by_name[actuated], by_name[actuated]
    driven = chain.compiled.actuator.joint
    for p1, p2 in ((1 - driven, driven), (driven, 1 - driven)):
        if _in_class(chain, p1, p2):
            return p1, p2
    return 1 - driven, driven  # neither: the loader says why, at the section


def _in_class(chain: MjcfChain, p1: int, p2: int, points: int = 24) -> bool:
    """Whether the roles put the chain in the method's class, as `ibismc_sym.model.mechanics.derive` decides
    it (the input reaches p2'', and M12/M22, a ratio of the inertia's entries, depends on p2 alone), at
    random points rather than symbolically: the loader derives the chosen roles exactly, and says why
    where they are not in the class."""
    s = chain.symbols
    q = [s[jt.coordinate] for jt in chain.joints]
    v = [s[jt.velocity] for jt in chain.joints]
    values = {s[n]: val for n, val in chain.parameters.items()}
    m = sympy.lambdify(q, [[sympy.diff(chain.kinetic, v[i], v[j]).subs(values) for j in (p1, p2)] for i in (p1, p2)],
                       "numpy")
    k = (p1, p2).index(chain.compiled.actuator.joint)
    rng = np.random.default_rng(0)
    spans = [(-np.pi, np.pi) if jt.kind == "hinge" else (-1.0, 1.0) for jt in chain.joints]

    def ratio(a: float, b: float) -> tuple[float, float]:
        """(M12/M22 up to det, the input's reach of p2'') with p1 = a, p2 = b: adj[0][k]/adj[1][k], adj[1][k]."""
        point = [0.0, 0.0]
        point[p1], point[p2] = a, b
        (m11, m12), (m21, m22) = np.asarray(m(*point), dtype=float)
        top, bottom = (m22, -m21) if k == 0 else (-m12, m11)
        return (top / bottom if bottom else np.inf), bottom

    reach = 0.0
    for _ in range(points):
        b = rng.uniform(*spans[p2])
        first, second = (ratio(rng.uniform(*spans[p1]), b) for _ in range(2))
        reach = max(reach, abs(first[1]), abs(second[1]))
        if np.isfinite(first[0]) and np.isfinite(second[0]) and \
                abs(first[0] - second[0]) > 1e-9 * (1 + abs(first[0])):
            return False
    return reach > 0


def _range(jt: Joint) -> tuple[float, float] | None:
    """The joint's range in the model's coordinate (qpos - offset)."""
    return None if jt.range is None else (jt.range[0] - jt.offset, jt.range[1] - jt.offset)


def _reach(chain: MjcfChain, j1: Joint, j2: Joint, low: float, high: float) -> tuple[float, float] | None:
    """Where p1 is the driven joint, M22 is -m12/det: [low, high] narrowed to stop `_INSIDE` of the way
    to the nearest zeros of m12 = d2T/dp1'dp2' around 0 (a hinge's within a turn, a slide's within
    [low, high]), as the tool's own domain search stops; None where that leaves it as it is."""
    if chain.compiled.actuator.joint != j1.index:
        return None  # M22 = m11/det: never 0
    s = chain.symbols
    m12 = sympy.diff(chain.kinetic, s[j1.velocity], s[j2.velocity]).subs(
        {s[n]: v for n, v in chain.parameters.items()})
    f = sympy.lambdify((s[j1.coordinate], s[j2.coordinate]), m12, "numpy")
    r1 = _range(j1) or ((-np.pi, np.pi) if j1.kind == "hinge" else (-1.0, 1.0))
    p1 = np.linspace(r1[0], r1[1], 25)[:, None]
    bounds = [low, high]
    for side, end in enumerate((-np.pi, np.pi) if j2.kind == "hinge" else (low, high)):
        p2 = np.linspace(0.0, end, 4001)[None, :]
        values = np.broadcast_to(np.asarray(f(p1, p2), dtype=float), (p1.shape[0], p2.shape[1]))
        signs = np.sign(values)
        bad = np.any((signs != signs[:, :1]) | (values == 0), axis=0)
        if bad.any():
            stop = _INSIDE * float(p2[0, max(int(np.argmax(bad)) - 1, 0)])  # the last point before it
            bounds[side] = max(bounds[side], stop) if side == 0 else min(bounds[side], stop)
    return None if bounds == [low, high] else (bounds[0], bounds[1])


def _domain(chain: MjcfChain, j1: Joint, j2: Joint) -> tuple[dict[str, tuple[float, float]], list[str]]:
    """The joints' ranges, p2's narrowed to where the input reaches it (M22 != 0), and what the file's
    comments say of it."""
    domain = {jt.coordinate: r for jt in (j1, j2) if (r := _range(jt)) is not None}
    said = []
    if j2.coordinate in domain:
        narrowed = _reach(chain, j1, j2, *domain[j2.coordinate])
        if narrowed is not None:
            low, high = domain[j2.coordinate]
            said.append(f"# {j2.coordinate}'s range [{low:.6g}, {high:.6g}] comes near or holds points where the "
                        f"input no longer reaches it (d2T/d({j1.velocity})d({j2.velocity}) = 0, M22 = 0): its "
                        f"domain stops {100 * (1 - _INSIDE):g} % inside them")
            domain[j2.coordinate] = narrowed
    return domain, said


def _scalar(text: str) -> str:
    """An expression as a YAML scalar: plain where YAML reads it back unchanged, else quoted."""
    if text[:1] in "[]{},#&*!|>'\"%@`?:-" or ": " in text or " #" in text:
        return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return text


def _number(value: float) -> str:
    return repr(float(value))


def _model_name(compiled: CompiledChain, path: str | Path, name: str | None) -> str:
    """The model's name: as asked, else the MJCF's model name or file name, as an identifier (it
    starts with a letter) of at most 40 characters."""
    return identifier(name or compiled.model_name or Path(path).stem, set(), "imported")[:40]


def _coordinate_line(jt: Joint) -> str:
    origin = f"; {jt.coordinate} = its qpos - ({_number(jt.offset)})" if jt.offset else ""
    return f"  {jt.coordinate}: {jt.velocity}   # MJCF {jt.kind} joint {jt.name}{origin}"


def import_mjcf(path: str | Path, unactuated: str | None = None, actuated: str | None = None,
                actuator: str | None = None, name: str | None = None) -> str:
    """The `mechanics`-form model file of an MJCF two-joint chain, as text.

    Parameters
    ----------
    path : str or pathlib.Path
        The MJCF file.
    unactuated, actuated : str, optional
        The MJCF joint names of p1 and p2 (default: see `roles`).
    actuator : str, optional
        The MJCF actuator's name (needed where there are several).
    name : str, optional
        The model's name (default: the MJCF's model name or file name, as an identifier).

    Returns
    -------
    str
        The model file, commented: where each figure came from, what was left out. It is checked
        by loading it (`ibismc_sym.model.loading.load_model_text`) and comparing its accelerations
        with MuJoCo's (`mjcf_check.check_against_mujoco`) before it is returned.

    Raises
    ------
    ToolError
        mujoco is not installed.
    UsageError
        The file is not a chain the import reads, or a joint or actuator named is not in it.
    IbismcError
        The model's accelerations differ from MuJoCo's (a defect of the import, exit status 1).
    """
    chain = read_chain(path, actuator)
    compiled = chain.compiled
    p1, p2 = roles(chain, unactuated, actuated)
    j1, j2 = chain.joints[p1], chain.joints[p2]
    model_name = _model_name(compiled, path, name)
    a = compiled.actuator
    domain, domain_notes = _domain(chain, j1, j2)
    lines = [f"name: {model_name}",
             f"description: Imported from the MuJoCo model {Path(path).name} by ibismc-synth import",
             f"# Written by `ibismc-synth import {Path(path).name}` from MuJoCo's compiled model (mujoco "
             f"{compiled.version}):",
             "# each body's mass, centre of mass and inertia, the joints' axes, damping, armature and",
             "# stiffness, the actuator's gear and control range, and gravity.  T and V are the chain's",
             "# energies as MuJoCo's kinematics give them; the tool derives M11..M22 from them (see",
             "# derivation.md), and they match MuJoCo's accelerations (mj_forward) on the domain.  Contacts",
             "# and joint limits are not part of the model: the domain below is the joints' ranges."]
    if any(jt.offset for jt in (j1, j2)):
        lines.append("# The coordinates are measured from the equilibrium of gravity and the springs nearest "
                     "MuJoCo's qpos = 0.")
    lines += [f"# Left out: {note}." for note in compiled.notes]
    lines += ["coordinates:                 # each with its velocity, in the regular form's order (p1, p2)",
              _coordinate_line(j1), _coordinate_line(j2), "parameters:"]
    for pname, value in chain.parameters.items():
        what = chain.descriptions.get(pname, "")
        lines.append(f"  {pname}: {_number(value)}" + (f"   # {what}" if what else ""))
    velocities = tuple(chain.symbols[jt.velocity] for jt in (j1, j2))
    lines += ["mechanics:",
              f"  kinetic: {_scalar(_text(chain.kinetic, velocities))}",
              f"  potential: {_scalar(_text(chain.potential))}"]
    if chain.dissipation != 0:
        lines.append(f"  dissipation: {_scalar(_text(chain.dissipation))}   # the joints' damping")
    driven = chain.joints[a.joint]
    lines.append(f"  input: {{{driven.coordinate}: {_scalar(_text(chain.input_force))}}}   # actuator "
                 f"{a.name or 0}: gear {a.gear:g} on joint {driven.name}")
    lines += ["input:", "  transformed: U", f"  physical: {chain.control.name}              # MuJoCo's ctrl"]
    if a.ctrlrange is not None:
        low, high = a.ctrlrange
        limit = min(abs(low), abs(high))
        if low != -high:
            lines.append(f"  # the ctrlrange [{low:g}, {high:g}] is not symmetric: the limit is the smaller side")
        if limit > 0:
            lines.append(f"  limit: {_number(limit)}                  # the actuator's ctrlrange")
    lines += domain_notes
    if domain:
        lines.append("domain: {" + ", ".join(f"{c}: [{_number(lo)}, {_number(hi)}]" for c, (lo, hi) in domain.items())
                     + "}   # the joints' ranges")
    box = {}
    for jt in (j1, j2):
        # starts as far as the cart-pendulum example's (0.6 m, 1 rad), within a quarter of a slide's
        # domain and half a hinge's
        half = 0.6 if jt.kind == "slide" else 1.0
        if jt.coordinate in domain:
            share = 0.25 if jt.kind == "slide" else 0.5
            half = min(half, share * min(abs(domain[jt.coordinate][0]), abs(domain[jt.coordinate][1])))
        box[jt.coordinate] = half
    lines += ["design:",
              f"  case: II                  # regulate {j1.coordinate}, balance {j2.coordinate}",
              f"  lqr: {{Q: {{{j1.coordinate}: 10, {j1.velocity}: 1, {j2.coordinate}: 100, {j2.velocity}: 1}}, "
              "R: 0.01}   # the examples' weights",
              "  # No gains: the synthesis proposes them (the linearized loop's poles at those of the LQR",
              f"  # above, with integral states); ibismc-synth tune {model_name}.yaml searches from there",
              "  switching: sign",
              f"reference: {{{j1.coordinate}: 0}}",
              "simulation:",
              f"  initial: {{{j1.coordinate}: {box[j1.coordinate] / 3:.3g}, "
              f"{j2.coordinate}: {box[j2.coordinate] / 3:.3g}}}",
              "  duration: 10",
              "  controller_period: 0.001",
              "scenarios:                   # what `tune` and `robustness` judge the gains on",
              "  box: {" + ", ".join(f"{c}: [{-h:.3g}, {h:.3g}]" for c, h in box.items()) + "}",
              "  count: 6",
              "  uncertainty: {" + ", ".join(f"{n}: 0.1" for n in chain.parameters
                                             if n.startswith(("m_", "J_"))) + "}   # relative",
              "  draws: 1",
              "  seed: 0",
              ""]
    text = "\n".join(lines)
    model = load_model_text(text, f"<imported from {Path(path).name}>")  # the file it writes reads back
    check_against_mujoco(model, compiled)
    return text

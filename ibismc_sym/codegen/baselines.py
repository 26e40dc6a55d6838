"""The baselines (LQR, twisting SOSMC) as generated code: C for the batch engine and a numpy module.

    files = render_baseline(law, "cart_pendulum")   # {"cart_pendulum_lqr.h": ..., ".c": ..., ".py": ...}

Each baseline is emitted with the controller contract every simulator reads
(ibismc_sym.core.interface): a `<prefix>_params` struct of its flat parameters, a
`<prefix>_state`, the `<prefix>_output` record of `interface.OUTPUT_FIELDS` with a status,
and `<prefix>_init` / `<prefix>_step` (C, double precision: these are the host's
yardsticks, not firmware); the Python module has `reset_arrays` / `step_arrays` over numpy
arrays and a scalar `Controller` on top of them.  Both evaluate the same CSE'd expressions,
printed by the printers of the IBISMC's code, so the batch engine's C and numpy paths and
the scalar simulation run one law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import sympy

from ibismc_sym.codegen.printers import CPrinter, PyPrinter, float_literal, series_context, series_of
from ibismc_sym.core import interface
from ibismc_sym.core.symbols import R, X
from ibismc_sym.core.templating import render
from ibismc_sym.core.version import __version__
from ibismc_sym.synthesis.baseline_laws import U_PHYS, U_TRANS, BaselineLaw

__all__ = ["prefix", "render_baseline", "BaselineCode"]

# Each baseline's state, in the order of `<prefix>_state` and of the Python module's state tuple.


def prefix(name: str, kind: str) -> str:
    """The C prefix of a model's baseline: ``<name>_<kind>``.

    Parameters
    ----------
    name : str
        The model's name.
    kind : str
        "lqr" or "sosmc".

    Returns
    -------
    str
    """
    return f"{name}_{kind}"


@dataclass(frozen=True)
class _Block:
    temps: tuple[tuple[sympy.Symbol, sympy.Expr], ...]
    outputs: tuple[sympy.Expr, ...]


def _cse(exprs: Sequence[sympy.Expr], tag: str) -> _Block:
    temps, reduced = sympy.cse(list(exprs), symbols=sympy.numbered_symbols(f"{tag}_", real=True), order="canonical")
    return _Block(tuple(temps), tuple(reduced))


def _blocks(law: BaselineLaw) -> dict[str, _Block]:
    """The CSE'd expressions: x(q), U(u, q), and for the SOSMC u(U, q) and (H1, H2, G2)(x)."""
    blocks = {"x": _cse(law.x, "xa"), "U_of_u": _cse([law.U_of_u], "ua")}
    if law.H:
        blocks["u_of_U"] = _cse([law.u_of_U], "va")
        blocks["H"] = _cse(law.H, "ha")
    return blocks


def _names(law: BaselineLaw, q: str, param: str, temps: Sequence[sympy.Symbol]) -> dict[sympy.Symbol, str]:
    names = {s: q.format(i=i) for i, s in enumerate(law.q_symbols)}
    names.update({s: param.format(n=n) for s, n in zip(law.param_symbols, law.model_parameters)})
    names.update({x: f"x{i + 1}" for i, x in enumerate(X)})
    names.update({r: f"r{i}" for i, r in enumerate(R[:5])})
    names[U_PHYS], names[U_TRANS] = "u", "U"
    names.update({t: str(t) for t in temps})
    return names


def _lines(block: _Block, printer, declare: str) -> tuple[list[str], list[str]]:
    temps = [f"{declare}{printer.doprint(s)} = {printer.doprint(e)};" if declare else
             f"{printer.doprint(s)} = {printer.doprint(e)}" for s, e in block.temps]
    return temps, [printer.doprint(e) for e in block.outputs]


def _printed(law: BaselineLaw, printer, declare: str) -> dict[str, dict[str, list[str]]]:
    return {key: dict(zip(("temps", "values"), _lines(block, printer, declare)))
            for key, block in _blocks(law).items()}


@dataclass(frozen=True)
class BaselineCode:
    """A baseline's generated files and what the simulators need to load them.

    Parameters
    ----------
    kind, title, prefix : str
        Its controller kind, its title and the C prefix of its generated symbols.
    files : dict of str to str
        ``<prefix>.h``, ``<prefix>.c`` and ``<prefix>.py``.
    param_names : tuple of str
        The flat parameters, the order of `<prefix>_params`.
    defaults : tuple of float
    state_names : tuple of str
    """

    kind: str
    title: str
    prefix: str
    files: dict[str, str]
    param_names: tuple[str, ...]
    defaults: tuple[float, ...]
    state_names: tuple[str, ...]


def render_baseline(law: BaselineLaw, name: str) -> BaselineCode:
    """The C and Python code of a baseline of the model `name`.

    Parameters
    ----------
    law : BaselineLaw
    name : str
        The model's name (the C prefix is ``<name>_<kind>``).

    Returns
    -------
    BaselineCode
    """
    pre = prefix(name, law.kind)
    blocks = _blocks(law)
    temps = [s for b in blocks.values() for s, _ in b.temps]
    cprinter = CPrinter(pre, _names(law, "q[{i}]", "p->{n}", temps))
    c_code = _printed(law, cprinter, "const double ")
    pyprinter = PyPrinter(_names(law, "q{i}", "p_{n}", temps), numpy=True)
    py_code = _printed(law, pyprinter, "")
    ctx: dict[str, Any] = {
        "name": name, "prefix": pre, "PREFIX": pre.upper(), "kind": law.kind, "title": law.title,
        "version": __version__, "param_names": list(law.param_names),
        "defaults": [float_literal(v) for v in law.param_defaults],
        "model_parameters": list(law.model_parameters),
        "state_names": list(law.state_names), "output_fields": interface.OUTPUT_FIELDS,
        "status": {s.name: int(s) for s in interface.STATUS_MEMBERS},
        "functions": sorted(cprinter.used_functions | {"fabs", "copysign"}),
        "c": c_code, "py": py_code,
        "g_series": series_context(series_of(e for b in blocks.values()
                                             for e in (*b.outputs, *(v for _, v in b.temps)))),
    }
    files = {f"{pre}.h": render("baselines/baseline.h.j2", **ctx),
             f"{pre}.c": render(f"baselines/{law.kind}.c.j2", **ctx),
             f"{pre}.py": render(f"baselines/{law.kind}.py.j2", **ctx)}
    return BaselineCode(law.kind, law.title, pre, files, law.param_names, law.param_defaults, law.state_names)

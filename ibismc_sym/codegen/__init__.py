"""Code generation: the synthesized controller as C99, a Python module and CasADi Functions.

    write_code(synthesis, folder) -> list of written paths

writes into `folder` (OUTDIR/<name>, created by the caller):

    <name>.h, <name>.c            C99, one source for double and -D<NAME>_SINGLE float
    example_main.c, Makefile, CMakeLists.txt
    <name>.py                     standard library + numpy only
    <name>.casadi                 serialized CasADi Functions law, errors, du_dq
    <name>_interface.json         the interface: model parameters, parameter layout, outputs, status bits

Output is deterministic: the same synthesis gives byte-identical files.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from ibismc_sym.codegen.c import render_c
from ibismc_sym.codegen.casadi_export import serialize
from ibismc_sym.codegen.law import CodegenError, LawExpressions, law_expressions
from ibismc_sym.codegen.python import render_python
from ibismc_sym.core import interface
from ibismc_sym.core.outputs import write_atomic

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["write_code", "render_all", "law_expressions", "LawExpressions", "CodegenError", "contract"]


def contract(le: LawExpressions) -> dict:
    """The controller's interface as data: what `<name>_interface.json` holds.

    Parameters
    ----------
    le : LawExpressions
        The controller's expressions.

    Returns
    -------
    dict
        name, q names, model parameters, the parameter struct's fields, the flat
        parameter names with their defaults, the law's outputs and the status bits.
    """
    return {
        "name": le.name,
        "q": list(le.q_names),
        "model_parameters": list(le.param_names),
        "params": [{"name": f.name, "length": f.length} for f in interface.param_fields(le.param_names)],
        "defaults": dict(zip(le.flat_param_names, le.flat_param_defaults)),
        "outputs": [{"name": o.name, "macro": o.macro, "doc": o.doc} for o in interface.LAW_OUTPUTS],
        "status": {s.name: int(s) for s in interface.STATUS_MEMBERS},
        "domain": [{"index": d.index, "name": d.name, "low": d.low, "high": d.high} for d in le.domain],
    }


def render_all(synthesis: Synthesis, casadi: bool = True) -> dict[str, bytes]:
    """File name -> content of every generated file (nothing is written).

    Parameters
    ----------
    synthesis : Synthesis
        A certified synthesis.
    casadi : bool, optional
        Include ``<name>.casadi``.

    Returns
    -------
    dict of str to bytes
    """

    le = law_expressions(synthesis)
    files: dict[str, bytes] = {}
    for fname, text in {**render_c(le), **render_python(le)}.items():
        files[fname] = text.encode("utf-8")
    files[f"{le.name}_interface.json"] = (json.dumps(contract(le), indent=2) + "\n").encode("utf-8")
    if casadi:
        files[f"{le.name}.casadi"] = serialize(le)
    return files


def write_code(synthesis: Synthesis, folder: Path) -> list[Path]:
    """Write the generated files into folder (which must exist).

    Parameters
    ----------
    synthesis : Synthesis
        A certified synthesis.
    folder : path
        The output folder, OUTDIR/<name>.

    Returns
    -------
    list of pathlib.Path
        The written files, sorted; a file whose content is unchanged keeps its timestamp.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"output folder {folder} does not exist")
    written = []
    for fname, data in sorted(render_all(synthesis).items()):
        path = folder / fname
        write_atomic(path, data)
        written.append(path)
    return written

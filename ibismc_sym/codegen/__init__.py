"""Code generation: the synthesized controller as C99, a Python module and CasADi Functions.

    write_code(synthesis, folder) -> list of written paths

writes into `folder` (OUTDIR/<name>, created by the caller):

    <name>.h, <name>.c            C99, one source for double and -D<NAME>_SINGLE float
    example_main.c, Makefile, CMakeLists.txt
    <name>.py                     standard library + numpy only
    <name>.casadi                 serialized CasADi Functions law, errors, du_dq
    <name>_interface.json         the interface: model parameters, parameter layout, outputs, status bits
    <name>_misra.md               the MISRA C:2012 deviation record of the C files (ibismc_sym.codegen.misra)

and, where the model declares its sensors (a `sensors` section), the estimator beside the law:

    <name>_estimator.h, .c        C99, the same precision switch; <name>_init_measured / _step_measured
    <name>_estimator.py           numpy only: `Estimator` (one run), `init_arrays` / `step_arrays`

which the Makefile, CMakeLists.txt and example_main.c then build and call, and the interface
gains an ``estimator`` entry (its measured signals, parameters and state).  A model without
sensors gets exactly the files it got before.

Output is deterministic: the same synthesis gives byte-identical files.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from ibismc_sym import estimators
from ibismc_sym.codegen.c import render_c
from ibismc_sym.codegen.casadi_export import serialize
from ibismc_sym.codegen.estimator import estimator_parameters, render_estimator
from ibismc_sym.codegen.law import LawExpressions, law_expressions
from ibismc_sym.codegen.law_symbols import CodegenError
from ibismc_sym.codegen.misra import record_name, render_record
from ibismc_sym.codegen.python import render_python
from ibismc_sym.core import interface
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.synthesis.estimators import EstimatorDesign, design_estimator

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["write_code", "render_all", "law_expressions", "LawExpressions", "CodegenError", "contract",
           "declared_estimator", "estimator_contract"]


def declared_estimator(synthesis: Synthesis) -> EstimatorDesign | None:
    """The estimator of the model's `sensors` section, or None where the model declares none.

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    EstimatorDesign or None
    """
    sensors = synthesis.model.sensors
    return None if sensors is None else design_estimator(synthesis, sensors)


def estimator_contract(design: EstimatorDesign, le: LawExpressions) -> dict:
    """The estimator's part of the interface: what the ``estimator`` entry of `<name>_interface.json` holds.

    Parameters
    ----------
    design : EstimatorDesign
    le : LawExpressions
        The law's expressions (its q names).

    Returns
    -------
    dict
        kind, the measured signals (the layout of y) with their index in q, the delay, the
        sample period designed for, the parameter struct's fields with the flat defaults, the
        state struct's fields, and the status bits the estimator sets.
    """
    names, values = estimator_parameters(design)
    fields = estimators.kind(design.kind).all_param_fields(design.n_y)
    state = estimators.kind(design.kind).all_state_fields(design.n_y, design.delay)
    return {
        "kind": design.kind,
        "measured": [{"name": le.q_names[i], "index": i, "resolution": r, "noise": n}
                     for i, r, n in zip(design.measured, design.resolution, design.noise)],
        "delay": design.delay, "period": design.period,
        "params": [{"name": f.name, "length": f.length} for f in fields],
        "defaults": dict(zip(names, values)),
        "state": [{"name": f.name, "length": f.length} for f in state],
        "status": {s.name: int(s) for s in (interface.Status.MEASUREMENT_STALE, interface.Status.MEASUREMENT_LOST)},
    }


def contract(le: LawExpressions, estimator: EstimatorDesign | None = None) -> dict:
    """The controller's interface as data: what `<name>_interface.json` holds.

    Parameters
    ----------
    le : LawExpressions
        The controller's expressions.
    estimator : EstimatorDesign, optional
        The declared estimator (`declared_estimator`): adds the ``estimator`` entry.

    Returns
    -------
    dict
        name, q names, model parameters, the parameter struct's fields, the flat
        parameter names with their defaults, the law's outputs and the status bits.
    """
    out = {
        "name": le.name,
        "q": list(le.q_names),
        "model_parameters": list(le.param_names),
        "params": [{"name": f.name, "length": f.length} for f in interface.param_fields(le.param_names)],
        "defaults": dict(zip(le.flat_param_names, le.flat_param_defaults)),
        "outputs": [{"name": o.name, "macro": o.macro, "doc": o.doc} for o in interface.LAW_OUTPUTS],
        "status": {s.name: int(s) for s in interface.STATUS_MEMBERS},
        "domain": [{"index": d.index, "name": d.name, "low": d.low, "high": d.high} for d in le.domain],
    }
    if estimator is not None:
        out["estimator"] = estimator_contract(estimator, le)
    return out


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
    design = declared_estimator(synthesis)
    texts = {**render_c(le, design), **render_python(le)}
    if design is not None:
        texts.update(render_estimator(design, le))
    texts[record_name(le.name)] = render_record(le.name, sorted(texts))
    files: dict[str, bytes] = {}
    for fname, text in texts.items():
        files[fname] = text.encode("utf-8")
    files[f"{le.name}_interface.json"] = (json.dumps(contract(le, design), indent=2) + "\n").encode("utf-8")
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

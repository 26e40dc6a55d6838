"""The firmware project's files in folder/firmware: the image's C sources (startup code, linker
script, the plant in float, the closed-loop main, the size, libm and hostile-input probes), the
glue's MISRA C:2012 deviation record (misra.md) and the CMake
toolchain file and project, from the templates in templates/firmware/."""

from __future__ import annotations

import math
from pathlib import Path

import sympy

from ibismc_sym.codegen import declared_estimator, law_expressions
from ibismc_sym.codegen.c import context as c_context
from ibismc_sym.codegen.misra import GLUE, render_record
from ibismc_sym.codegen.plant import plant_expressions
from ibismc_sym.codegen.printers import CPrinter, float_literal
from ibismc_sym.core import interface
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.core.symbols import T
from ibismc_sym.core.templating import render
from ibismc_sym.core.version import __version__
from ibismc_sym.simulation.plant import DEFAULT_SUBSTEPS
from ibismc_sym.synthesis.conditions import domain_checker, initial_state
from ibismc_sym.synthesis.stages import Synthesis
from ibismc_sym.synthesis.swing_up import swing_up_law
from ibismc_sym.targets.firmware.toolchain import CPU_FLAGS, OPT_FLAGS, FirmwareError

__all__ = ["LIBM_GRID", "LIBM_DOMAINS", "FUZZ_STEPS", "SWING_UP_DURATION", "write_project", "has_swing_up"]

# The supervised loop's run from hanging at rest (pil_main.c -DPIL_SWING_UP), s: the bundled
# example's hand-over comes at 5.6 s and its settling at 9.7 s (docs/swing-up.md).
SWING_UP_DURATION = 12.0

# Hostile-input calls of the step that the fuzz image times on the MCU (fuzz_main.c): the observed worst case.
FUZZ_STEPS = 20000

# Arguments of the libm comparison (single-argument functions; the others are not compared).
LIBM_GRID = 4001
LIBM_DOMAINS = {"sin": ("-4.0", "4.0"), "cos": ("-4.0", "4.0"), "tan": ("-1.5", "1.5"), "atan": ("-4.0", "4.0"),
                "asin": ("-1.0", "1.0"), "acos": ("-1.0", "1.0"), "sinh": ("-4.0", "4.0"),
                "cosh": ("-4.0", "4.0"), "tanh": ("-4.0", "4.0"), "asinh": ("-4.0", "4.0"),
                "acosh": ("1.0", "5.0"), "atanh": ("-0.999", "0.999"), "exp": ("-4.0", "4.0"),
                "log": ("0.001", "4.0"), "sqrt": ("0.0", "4.0")}


def _plant_c(synthesis: Synthesis) -> dict:
    """Template context of plant.c: the accelerations in float, with CSE, and the reference."""
    m = synthesis.model
    pe = plant_expressions(synthesis)
    Q, P, usub, tsub, reps = pe.q, pe.p, pe.u, pe.t, pe.temps
    a1, a2 = pe.accelerations
    names = {**{q: f"q[{i}]" for i, q in enumerate(Q)}, usub: "u", tsub: "t",
             **{p: str(p) for p in P}, **{s: str(s) for s, _ in reps}}
    printer = CPrinter("plant", names)
    cse = [(str(s), printer.doprint(e)) for s, e in reps]
    a1_text, a2_text = printer.doprint(a1), printer.doprint(a2)
    values = m.parameter_values()
    params = [(str(p), float_literal(float(values[s]))) for p, s in zip(P, m.parameter_symbols)]
    chain = [sympy.sympify(r).subs(values).xreplace({T: tsub}) for r in synthesis.design.reference_chain]
    ref_reps, ref_red = sympy.cse(chain, symbols=sympy.numbered_symbols("r"))
    rprinter = CPrinter("plant", {tsub: "t", **{s: str(s) for s, _ in ref_reps}})
    ref_cse = [(str(s), rprinter.doprint(e)) for s, e in ref_reps]
    ref = [rprinter.doprint(e) for e in ref_red]
    functions = sorted(printer.used_functions | rprinter.used_functions)
    return {"cse": cse, "a1": a1_text, "a2": a2_text, "params": params, "ref_cse": ref_cse, "ref": ref,
            "plant_functions": functions}


def _loop_context(synthesis: Synthesis) -> dict:
    m = synthesis.model
    h = float(m.simulation.controller_period)
    _, limits = domain_checker(synthesis)
    names = m.state_names
    return {"n_steps": int(round(float(m.simulation.duration) / h)), "substeps": DEFAULT_SUBSTEPS,
            "h": float_literal(h), "q0": [float_literal(v) for v in initial_state(synthesis)],
            "limits": [(names.index(n), float_literal(lo), float_literal(hi)) for n, (lo, hi) in limits.items()]}


def libm_functions(synthesis: Synthesis) -> list[str]:
    """The single-argument libm functions the firmware loop calls (the plant's and the controller's,
    as their code generators print them) that the libm comparison checks, sorted.

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    list of str
        libm base names (``sin``, ``atan``, ...), each a key of `LIBM_DOMAINS`.
    """
    controller = c_context(law_expressions(synthesis))
    # with the log and copysign of the controller's own atanh, which the single-precision build
    # compiles out (<NAME>_OWN_ATANH 0) but another build may select
    used = (set(_plant_c(synthesis)["plant_functions"]) | set(controller["functions"])
            | set(controller["own_atanh_only"]))
    return sorted(fn for fn in used if fn in LIBM_DOMAINS)


def _estimator_context(synthesis: Synthesis, folder: Path) -> dict | None:
    """The measured loop's sensors (None where the model declares none): per measured signal its
    index in q and its quantization step, the delay, the estimator's kind."""
    design = declared_estimator(synthesis)
    if design is None:
        return None
    name = synthesis.model.name
    if not (Path(folder) / f"{name}_estimator.c").is_file():
        raise FirmwareError(f"{Path(folder) / (name + '_estimator.c')} not found: write the generated code first")
    return {"kind": design.kind, "n_y": design.n_y, "delay": design.delay,
            "signals": [(i, float_literal(r) if r > 0 else None) for i, r in zip(design.measured, design.resolution)]}


def has_swing_up(synthesis: Synthesis, folder: Path) -> bool:
    """Whether the firmware runs the swing-up supervisor: the model has `design.swing_up` and the
    folder holds its generated ``<name>_supervisor.c`` (the pipeline writes it with the code; a
    folder of the law's code alone, as the MISRA gate writes, gets the firmware of the law alone,
    and the firmware target's summary says so).

    Parameters
    ----------
    synthesis : Synthesis
    folder : Path
        OUTDIR/<name>.

    Returns
    -------
    bool
    """
    name = synthesis.model.name
    return synthesis.model.swing_up is not None and (Path(folder) / f"{name}_supervisor.c").is_file()


def _swing_up_context(synthesis: Synthesis) -> dict:
    """The supervised loop's run: from hanging at rest, the pendulum's and the driven coordinate's
    indices, the track (the driven coordinate's domain), the samples."""
    m = synthesis.model
    law = swing_up_law(m)
    pendulum, driven = m.state_names.index(law.pendulum), m.state_names.index(law.driven)
    q0 = [float_literal(math.pi if i == pendulum else 0.0) for i in range(4)]
    track = m.domain.get(law.driven)
    h = float(m.simulation.controller_period)
    return {"n_steps": int(round(SWING_UP_DURATION / h)), "q0": q0, "pendulum": pendulum, "driven": driven,
            "track": None if track is None else [float_literal(v) for v in track]}


def write_project(synthesis: Synthesis, folder: Path) -> Path:
    """Write the firmware project into folder/firmware (folder holds the generated <name>.c/.h).

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    folder : Path
        OUTDIR/<name>, where `ibismc_sym.codegen.write_code` wrote the controller.

    Returns
    -------
    Path
        The project folder, folder/firmware.
    """
    name = synthesis.model.name
    folder = Path(folder)
    if not (folder / f"{name}.c").is_file():
        raise FirmwareError(f"{folder / (name + '.c')} not found: write the generated code first")
    project = folder / "firmware"
    project.mkdir(parents=True, exist_ok=True)
    plant = _plant_c(synthesis)
    swing_up = _swing_up_context(synthesis) if has_swing_up(synthesis, folder) else None
    ctx = {"name": name, "NAME": name.upper(), "version": __version__, "cpu_flags": " ".join(CPU_FLAGS),
           "opt": " ".join(OPT_FLAGS), **plant, **_loop_context(synthesis), "n": LIBM_GRID,
           "libm_functions": [(fn, *LIBM_DOMAINS[fn]) for fn in libm_functions(synthesis)],
           "fault_mask": ~int(interface.INFORMATIONAL_STATUS), "estimator": _estimator_context(synthesis, folder),
           "fuzz_steps": FUZZ_STEPS, "swing_up": swing_up}
    files = {"startup.c": "startup.c.j2", "mps2_an386.ld": "mps2_an386.ld.j2", "plant.c": "plant.c.j2",
             "plant.h": "plant.h.j2", "pil_main.c": "pil_main.c.j2", "size_main.c": "size_main.c.j2",
             "fuzz_main.c": "fuzz_main.c.j2",
             "libm_check.c": "libm_check.c.j2", "arm-none-eabi.cmake": "arm-none-eabi.cmake.j2",
             "CMakeLists.txt": "CMakeLists.txt.j2"}
    texts = {out: render(f"firmware/{template}", **ctx) for out, template in files.items()}
    texts["misra.md"] = render_record(name, list(GLUE))  # the glue's MISRA C:2012 deviation record
    for out, text in texts.items():
        write_atomic(project / out, text)  # unchanged: make does not rebuild
    return project

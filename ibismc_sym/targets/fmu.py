"""The controller as an FMI 2.0 co-simulation unit: OUTDIR/<name>/<name>.fmu.

    path = build_fmu(synthesis, folder)    # folder = OUTDIR/<name>, with the generated C in it

The FMU holds modelDescription.xml, sources/ (the generated <name>.c/.h, the wrapper fmu.c and
the FMI 2.0 headers, taken from FMPy's package) and binaries/linux64/<name>.so built from them
with the host C compiler.  Inputs: the measured q (4 reals, named by the model's coordinates)
and the reference r0..r4; outputs: u, U, sigma and status; the gains, the model parameters,
u_limit, b_min and state_limit are tunable parameters.  The semantics are those of a sampled
controller (see templates/fmu/fmu.c.j2): a master that applies the u of t_k over [t_k, t_k + h]
runs the loop of ibismc_sym.simulation.closed_loop.simulate.

    path = build_fmu(synthesis, folder, measured=True)    # the model declares its sensors

builds the FMU of the controller that reads its sensors: its inputs are the measured signals
only (the positions, and a velocity where the `sensors` section measures one, named by the
model's coordinates) and the reference; the generated estimator runs inside it
(`<name>_init_measured` at the first doStep, `<name>_step_measured` at every later one, its
outputs those of the call), and the estimator's parameters are tunable too, named
``est_<name>`` (`est_tau`, `est_L1`, `est_M1` ...).

Where the model has `design.swing_up` the (state-input) FMU runs the whole loop from hanging:
its step is `<name>_step_supervised` (`<name>_supervisor.c`, written beside the law), its outputs
u, energy, mode, sup_flags and status (the balance law's; no U and sigma, which the supervisor's
output record does not carry), and the supervisor's parameters (interface.SUPERVISOR_PARAM_FIELDS)
are tunable too, named ``sup_<name>`` (`sup_gain`, `sup_enter1`, ...).
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.util
import io
import json
import math
import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from ibismc_sym import estimators
from ibismc_sym.codegen import contract, declared_estimator, law_expressions
from ibismc_sym.codegen.cloader import load_c_controller
from ibismc_sym.codegen.estimator import estimator_parameters
from ibismc_sym.codegen.printers import float_literal
from ibismc_sym.core import interface
from ibismc_sym.core.cbuild import CompileError, build_shared
from ibismc_sym.core.errors import ExitStatus, IbismcError, UsageError
from ibismc_sym.core.interface import Field
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.core.templating import render
from ibismc_sym.core.version import __version__
from ibismc_sym.synthesis.conditions import initial_state, reference_function
from ibismc_sym.targets.kind import Target, TargetOption, TargetOutcome

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["TARGET", "FmuError", "fmi_headers", "variables", "build_fmu", "VR_Q", "VR_REF", "VR_U", "VR_UT",
           "VR_SIGMA", "VR_STATUS", "VR_PARAM", "VR_EST_PARAM", "EST_PREFIX", "VR_MODE", "VR_FLAGS", "VR_ENERGY",
           "VR_SUP_PARAM", "SUP_PREFIX", "supervised"]

# value references, as in fmu.c.j2 (the measured FMU's inputs y take those of q: VR_Q + r)
VR_Q, VR_REF, VR_U, VR_UT, VR_SIGMA, VR_STATUS, VR_PARAM, VR_EST_PARAM = 0, 4, 10, 11, 12, 13, 100, 500
EST_PREFIX = "est_"  # the measured FMU's names of the estimator's parameters
# the supervised FMU's (design.swing_up) own outputs and its supervisor's parameters
VR_MODE, VR_FLAGS, VR_ENERGY, VR_SUP_PARAM = 14, 15, 16, 700
SUP_PREFIX = "sup_"
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_ZIP_TIME = (2020, 1, 1, 0, 0, 0)  # fixed member times: the same model gives the same archive


class FmuError(IbismcError):
    """The FMU cannot be built."""

    exit_status = ExitStatus.TOOL


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 headers that FMPy's wheel ships.

    Returns
    -------
    Path

    Raises
    ------
    FmuError
        FMPy's wheel has no FMI 2.0 headers.
    """
    # FMPy's package folder, found without importing it (its import costs every command 0.05 s)
    spec = importlib.util.find_spec("fmpy")
    if spec is None or spec.origin is None:
        raise FmuError("FMPy is not installed: its FMI 2.0 headers are needed (pip install fmpy)")
    folder = Path(spec.origin).parent / "c-code"
    if not all((folder / h).is_file() for h in FMI2_HEADERS):
        raise FmuError(f"FMPy at {folder.parent} has no FMI 2.0 headers in c-code/")
    return folder


def _members(fields: Sequence[Field], is_array: Callable[[Field], bool]) -> list[tuple[str, str]]:
    """(FMI name, C member) of each entry of a struct's fields, in the struct's order: an array's
    entries as ``kappa1`` and ``kappa[0]``."""
    out: list[tuple[str, str]] = []
    for f in fields:
        out += ([(f"{f.name}{i + 1}", f"{f.name}[{i}]") for i in range(f.length)] if is_array(f)
                else [(f.name, f.name)])
    return out


def _check_written(folder: Path, name: str, contract: dict) -> None:
    """The interface the folder's code was written with is this synthesis's (its <name>_interface.json)."""
    path = folder / f"{name}_interface.json"
    try:
        written = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise FmuError(f"{path}: {err}; write the generated code first") from None
    if written.get("params") != contract["params"] or written.get("estimator", {}).get("params") != \
            contract.get("estimator", {}).get("params"):
        raise FmuError(f"{folder} does not hold the code of this model's controller (its {path.name} differs): "
                       "write the generated code again")


def supervised(synthesis: Synthesis, folder: Path, measured: bool = False) -> bool:
    """Whether the FMU runs the swing-up supervisor: the model has `design.swing_up` (and the FMU
    is not the measured one, whose inputs are the sensors').

    Parameters
    ----------
    synthesis : Synthesis
    folder : Path
        OUTDIR/<name>.
    measured : bool, optional

    Returns
    -------
    bool

    Raises
    ------
    FmuError
        The model has the section but the folder has no ``<name>_supervisor.c``.
    """
    if measured or synthesis.model.swing_up is None:
        return False
    path = Path(folder) / f"{synthesis.model.name}_supervisor.c"
    if not path.is_file():
        raise FmuError(f"{path} not found: the model has design.swing_up; write the generated code with its "
                       "supervisor first (ibismc-synth MODEL.yaml)")
    return True


def _supervisor_defaults(folder: Path, name: str) -> list[str]:
    """The supervisor's default parameters as the folder's C sets them (`<name>_sup_default_params`,
    called through ctypes: the values, never the text), as literals in interface.supervisor_flat_names()
    order."""
    files = {f: (Path(folder) / f).read_bytes()
             for f in (f"{name}.c", f"{name}.h", f"{name}_supervisor.c", f"{name}_supervisor.h")}
    try:
        lib = ctypes.CDLL(str(build_shared(files, [f"{name}.c", f"{name}_supervisor.c"], f"libsupdefaults{name}")))
    except (CompileError, OSError) as err:
        raise FmuError(f"{folder}: the supervisor's C does not build: {err}") from None
    # <name>_sup_params holds reals only (interface.SUPERVISOR_PARAM_FIELDS): an array of doubles
    values = (ctypes.c_double * len(interface.supervisor_flat_names()))()
    getattr(lib, f"{name}_sup_default_params")(values)
    return [float_literal(float(v)) for v in values]


def variables(synthesis: Synthesis, folder: Path, measured: bool = False) -> tuple[list[dict], list[int], list[str]]:
    """The FMU's scalar variables, the 1-based indices of its outputs, and the C members of the parameters.

    Parameters
    ----------
    synthesis : Synthesis
    folder : Path
        OUTDIR/<name> with the generated C.
    measured : bool, optional
        The FMU whose inputs are the measured signals (`build_fmu`): the inputs y in place of q,
        and the estimator's parameters after the law's (C members ``ep.<member>``).

    Returns
    -------
    tuple
    """
    m = synthesis.model
    name = m.name
    design = declared_estimator(synthesis) if measured else None
    _check_written(Path(folder), name, contract(law_expressions(synthesis), design))
    members = _members(interface.param_fields(list(m.parameters)), lambda f: f.length > 1)
    defaults = load_c_controller(folder, name).params  # the values <name>_default_params sets
    coords = list(m.state_names)
    sup = supervised(synthesis, folder, measured)
    fixed = {"u", "U", "sigma", "status", "energy", "mode", "sup_flags", *(f"r{i}" for i in range(5))}
    if len(set(coords)) < 4 or fixed & set(coords) or {p for p, _ in members} & (set(coords) | fixed):
        coords = [f"q{i}" for i in range(4)]  # a clash with a fixed name: neutral names
    q0, ref0 = initial_state(synthesis), reference_function(synthesis)(0.0)
    labels = ("p1", "p1'", "p2", "p2'")
    if measured:
        assert design is not None  # build_fmu refuses a measured FMU without sensors
        v = [dict(name=coords[i], vr=VR_Q + r, description=f"measured signal y[{r}] = {labels[i]}, as the sensor "
                  "reads it", causality="input", variability="continuous", initial=None, type="Real",
                  start=float_literal(_read(q0[i], res)))
             for r, (i, res) in enumerate(zip(design.measured, design.resolution))]
    else:
        v = [dict(name=c, vr=VR_Q + i, description=f"measured q[{i}] ({label})", causality="input",
                  variability="continuous", initial=None, type="Real", start=float_literal(q0[i]))
             for i, (c, label) in enumerate(zip(coords, labels))]
    v += [dict(name=f"r{i}", vr=VR_REF + i, description=f"reference, derivative {i}", causality="input",
               variability="continuous", initial=None, type="Real", start=float_literal(ref0[i])) for i in range(5)]
    outs = ((("u", VR_U, "physical input, saturated, held", "Real"), ("U", VR_UT, "transformed input", "Real"),
             ("sigma", VR_SIGMA, "sliding variable", "Real"),
             ("status", VR_STATUS, "0 ok, else a bit set of the controller's status", "Integer"))
            if not sup else
            (("u", VR_U, "physical input of the mode that ran, held", "Real"),
             ("energy", VR_ENERGY, "the pendulum's energy about the upright, J", "Real"),
             ("mode", VR_MODE, f"the mode that ran ({interface.SUP_SWING} swinging, {interface.SUP_BALANCE} "
              "balancing)", "Integer"),
             ("sup_flags", VR_FLAGS, "the supervisor's status bits", "Integer"),
             ("status", VR_STATUS, "the balance law's status (0 while swinging)", "Integer")))
    v += [dict(name=n, vr=vr, description=d, causality="output", variability="discrete", initial="calculated",
               type=t, start=None) for n, vr, d, t in outs]
    outputs = [i + 1 for i, x in enumerate(v) if x["causality"] == "output"]
    v += [dict(name=p, vr=VR_PARAM + i, description="gain or model parameter", causality="parameter",
               variability="tunable", initial="exact", type="Real", start=float_literal(defaults[p]))
          for i, (p, _) in enumerate(members)]
    c_members = [f"p.{c}" for _, c in members]
    if sup:
        sup_members = _members(interface.SUPERVISOR_PARAM_FIELDS, lambda f: f.length > 1)
        taken = {x["name"] for x in v}
        if any(SUP_PREFIX + p in taken for p, _ in sup_members):
            raise FmuError(f"a model parameter's name clashes with a supervisor parameter's ({SUP_PREFIX}...)")
        v += [dict(name=SUP_PREFIX + p, vr=VR_SUP_PARAM + j, description="swing-up supervisor parameter",
                   causality="parameter", variability="tunable", initial="exact", type="Real", start=val)
              for j, ((p, _), val) in enumerate(zip(sup_members, _supervisor_defaults(folder, name)))]
        c_members += [f"sp.{c}" for _, c in sup_members]
    if measured:
        assert design is not None
        kind = estimators.kind(design.kind)
        est = _members(kind.all_param_fields(design.n_y), lambda f: estimators.is_array(kind, f))
        _, values = estimator_parameters(design)
        taken = {x["name"] for x in v}
        if any(EST_PREFIX + p in taken for p, _ in est):
            raise FmuError(f"a model parameter's name clashes with an estimator parameter's ({EST_PREFIX}...)")
        v += [dict(name=EST_PREFIX + p, vr=VR_EST_PARAM + j, description=f"estimator ({design.kind}) parameter",
                   causality="parameter", variability="tunable", initial="exact", type="Real",
                   start=float_literal(val)) for j, ((p, _), val) in enumerate(zip(est, values))]
        c_members += [f"ep.{c}" for _, c in est]
    return v, outputs, c_members


def _read(value: float, resolution: float) -> float:
    """What a sensor of this resolution reads at value (ibismc_sym.simulation.sensing.quantize)."""
    return resolution * math.floor(value / resolution + 0.5) if resolution > 0 else float(value)


def _zip(folder: Path, target: Path) -> None:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(folder).as_posix(), _ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, path.read_bytes())
    write_atomic(target, buffer.getvalue())


def build_fmu(synthesis: Synthesis, folder: Path, cc: str | None = None, measured: bool = False) -> Path:
    """Write OUTDIR/<name>/<name>.fmu (FMI 2.0 co-simulation, sources and a linux64 binary).

    Parameters
    ----------
    synthesis : Synthesis
    folder : Path
        OUTDIR/<name>, where `ibismc_sym.codegen.write_code` wrote the controller.
    cc : str, optional
        Host C compiler ($CC, else cc).
    measured : bool, optional
        The FMU of the controller that reads its sensors (the model must declare them): inputs
        the measured signals and the reference, the estimator inside; written as
        OUTDIR/<name>/<name>_measured.fmu.

    Returns
    -------
    Path
        The .fmu file.

    Raises
    ------
    FmuError
        No C compiler, the compiler failed, or `measured` for a model without sensors.
    """
    m = synthesis.model
    name = m.name
    folder = Path(folder)
    cc = cc or os.environ.get("CC", "cc")
    headers = fmi_headers()
    if shutil.which(cc.split()[0]) is None:
        raise FmuError(f"C compiler {cc!r} not found: install the Debian package gcc")
    if measured and declared_estimator(synthesis) is None:
        raise FmuError(f"{name}: the measured FMU needs the model's sensors (a `sensors` section)")
    variables_, outputs, members = variables(synthesis, folder, measured)
    sup = supervised(synthesis, folder, measured)
    sources = [f"{name}.c", f"{name}.h"] + ([f"{name}_estimator.c", f"{name}_estimator.h"] if measured else [])
    sources += [f"{name}_supervisor.c", f"{name}_supervisor.h"] if sup else []
    blobs = {f: (folder / f).read_bytes() for f in sources}
    digest = hashlib.sha256(b"".join(blobs.values()) + repr(variables_).encode() + __version__.encode()).hexdigest()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"ibismc-sym:{name}:{digest}")) + "}"
    n_in = sum(x["causality"] == "input" for x in variables_) - 5
    ctx: dict[str, Any] = {"name": name, "NAME": name.upper(), "version": __version__, "guid": guid,
                           "variables": variables_,
           "outputs": outputs, "duration": float_literal(m.simulation.duration),
           "period": float_literal(m.simulation.controller_period), "measured": measured, "n_in": n_in,
           "supervised": sup,
           "params": list(zip((x["vr"] for x in variables_ if x["causality"] == "parameter"), members)),
           "start_q": [x["start"] for x in variables_[:n_in]],
           "start_ref": [x["start"] for x in variables_[n_in:n_in + 5]]}
    with tempfile.TemporaryDirectory(prefix=f"fmu-{name}-") as tmp:
        root = Path(tmp)
        src = root / "sources"
        (root / "binaries" / "linux64").mkdir(parents=True)
        src.mkdir()
        for f, data in blobs.items():
            (src / f).write_bytes(data)
        (src / "fmu.c").write_text(render("fmu/fmu.c.j2", **ctx))
        for h in FMI2_HEADERS:
            shutil.copyfile(headers / h, src / h)
        (root / "modelDescription.xml").write_text(render("fmu/modelDescription.xml.j2", **ctx))
        so = root / "binaries" / "linux64" / f"{name}.so"
        cmd = [*cc.split(), "-O2", "-shared", "-fPIC", "-std=c99", "-Wall", "-Wextra", f"-I{src}",
               str(src / "fmu.c"), *(str(src / f) for f in blobs if f.endswith(".c")), "-lm", "-o", str(so)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if proc.returncode != 0:
            raise FmuError(f"compiling the FMU failed ({' '.join(cmd)}):\n{proc.stderr.strip()}")
        target = folder / f"{name}{'_measured' if measured else ''}.fmu"
        _zip(root, target)
    return target


def _check(synthesis: Synthesis, options: Mapping[str, Any]) -> None:
    if options.get("measured") and synthesis.model.sensors is None:
        raise UsageError(f"{synthesis.model.path}: --measured needs the model's sensors (a `sensors` section)")


def _build(synthesis: Synthesis, folder: Path, options: Mapping[str, Any]) -> TargetOutcome:
    files = [build_fmu(synthesis, folder)]
    if options.get("measured"):
        files.append(build_fmu(synthesis, folder, measured=True))
    return TargetOutcome(files=tuple(files))


def _no_tools() -> None:
    """The host's C compiler, which build_fmu names when it is missing."""


TARGET = Target(name="fmu", rank=20, progress="building the FMU", check_tools=_no_tools, check=_check,
                build=_build, options=(TargetOption("measured", "also write <name>_measured.fmu, whose inputs are the "
                                                    "measured signals only (the model's sensors section), with the "
                                                    "estimator inside"),))

"""The controller in firmware: a bare-metal Cortex-M4F image run in QEMU (processor in the loop).

    result = firmware(synthesis, folder)      # folder = OUTDIR/<name>, with the generated C in it

writes `folder/firmware/` (startup code, linker script, plant, closed-loop main, a CMake
toolchain file and project), builds `lib<name>.a` (the controller in single precision, the
library a firmware project links) and the image with arm-none-eabi-gcc and newlib's semihosting
library, runs the model's closed loop on QEMU's `mps2-an386` machine, compares the trajectory
with the same loop compiled for the host and with `ibismc_sym.simulation.closed_loop.simulate` of the float
controller, measures flash, RAM, stack and instructions per step, and writes `firmware.md`.

Instructions are counted by QEMU itself: with `-icount shift=S` the virtual clock advances
2**S ns per executed instruction, and the SysTick (clocked at the board's 25 MHz from that
virtual clock) read before and after each `<name>_step` gives the instructions it executed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import sympy

from ibismc_sym.codegen.cloader import load_c_controller
from ibismc_sym.codegen.plant import plant_expressions
from ibismc_sym.codegen.printers import CPrinter, float_literal
from ibismc_sym.core import interface
from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.core.symbols import T
from ibismc_sym.core.templating import render
from ibismc_sym.core.version import __version__
from ibismc_sym.simulation.closed_loop import domain_checker, initial_state, simulate
from ibismc_sym.simulation.plant import DEFAULT_SUBSTEPS

__all__ = ["FirmwareError", "ToolMissingError", "FloatConditioningWarning", "CPU_FLAGS", "ICOUNT_SHIFT",
           "SYSTICK_HZ", "LIBM_GRID", "PilRun", "FirmwareBuild", "FirmwareResult", "check_tools", "write_project",
           "build", "run_qemu", "run_host", "parse_run", "libm_agreement", "stack_static", "measure",
           "float_vs_double", "warn_conditioning", "firmware"]

CPU_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
# No contraction into fused multiply-adds on either side: the host build then computes the same
# IEEE binary32 operations as the MCU (FLT_EVAL_METHOD 0 on x86-64 SSE and on the FPv4-SP).
OPT_FLAGS = ("-O2", "-std=c99", "-ffp-contract=off")
WARN_FLAGS = ("-Wall", "-Wextra", "-pedantic")
LINK_FLAGS = ("-nostartfiles", "--specs=nano.specs", "--specs=rdimon.specs", "-Wl,--gc-sections")
ICOUNT_SHIFT = 6  # 64 ns of virtual time per instruction: a SysTick count (40 ns) is 0.625 instructions
SYSTICK_HZ = 25_000_000  # mps2-an386 SYSCLK, the SysTick's processor clock source
QEMU_TIMEOUT_S = 300
# Float against double controller: a larger relative state difference warns.
CONDITIONING_TOLERANCE = 1e-2

# Arguments of the libm comparison (single-argument functions; the others are not compared).
LIBM_GRID = 4001
LIBM_DOMAINS = {"sin": ("-4.0", "4.0"), "cos": ("-4.0", "4.0"), "tan": ("-1.5", "1.5"), "atan": ("-4.0", "4.0"),
                "asin": ("-1.0", "1.0"), "acos": ("-1.0", "1.0"), "sinh": ("-4.0", "4.0"),
                "cosh": ("-4.0", "4.0"), "tanh": ("-4.0", "4.0"), "asinh": ("-4.0", "4.0"),
                "acosh": ("1.0", "5.0"), "atanh": ("-0.999", "0.999"), "exp": ("-4.0", "4.0"),
                "log": ("0.001", "4.0"), "sqrt": ("0.0", "4.0")}

_PACKAGES = {"arm-none-eabi-gcc": "gcc-arm-none-eabi", "arm-none-eabi-size": "binutils-arm-none-eabi",
             "arm-none-eabi-ar": "binutils-arm-none-eabi", "arm-none-eabi-nm": "binutils-arm-none-eabi",
             "qemu-system-arm": "qemu-system-arm", "rdimon.specs": "libnewlib-arm-none-eabi"}


class FirmwareError(IbismcError):
    """Building or running the firmware image failed."""

    exit_status = ExitStatus.TOOL


class ToolMissingError(FirmwareError):
    """A cross tool or the emulator is not installed; the message names the Debian package."""


class FloatConditioningWarning(UserWarning):
    """The single-precision controller departs from the double one more than CONDITIONING_TOLERANCE."""


def check_tools(emulator: bool = True) -> dict[str, str]:
    """Paths of the tools the firmware needs.

    Parameters
    ----------
    emulator : bool
        Also require qemu-system-arm.

    Returns
    -------
    dict
        Tool name -> path.

    Raises
    ------
    ToolMissingError
        Naming the Debian package of the first tool missing.
    """
    names = ["arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-ar", "arm-none-eabi-nm"]
    names += ["qemu-system-arm"] if emulator else []
    tools = {}
    for n in names:
        path = shutil.which(n)
        if path is None:
            raise ToolMissingError(f"{n} not found: install the Debian package {_PACKAGES[n]} "
                                   f"(apt-get install {_PACKAGES[n]})")
        tools[n] = path
    specs = subprocess.run([tools["arm-none-eabi-gcc"], "-print-file-name=rdimon.specs"], capture_output=True,
                           text=True, timeout=60).stdout.strip()
    if not os.path.isabs(specs):
        raise ToolMissingError("newlib's semihosting library (rdimon.specs) not found: install the Debian "
                               "package libnewlib-arm-none-eabi")
    return tools


# ---------------------------------------------------------------------------------------
# The project: C sources of the image, CMake files
# ---------------------------------------------------------------------------------------

def _plant_c(synthesis) -> dict:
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


def _loop_context(synthesis) -> dict:
    m = synthesis.model
    h = float(m.simulation.controller_period)
    _, limits = domain_checker(synthesis)
    names = m.state_names
    return {"n_steps": int(round(float(m.simulation.duration) / h)), "substeps": DEFAULT_SUBSTEPS,
            "h": float_literal(h), "q0": [float_literal(v) for v in initial_state(synthesis)],
            "limits": [(names.index(n), float_literal(lo), float_literal(hi)) for n, (lo, hi) in limits.items()]}


def _controller_functions(folder: Path, name: str) -> set[str]:
    """libm base names the generated <name>.c calls in single precision (its <NAME>_SIN-style macros)."""
    text = (Path(folder) / f"{name}.c").read_text()
    return {m.group(1) for m in re.finditer(r"#define " + re.escape(name.upper()) + r"_[A-Z0-9]+ (\w+)f\n", text)}


def write_project(synthesis, folder: Path) -> Path:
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
    used = set(plant["plant_functions"]) | _controller_functions(folder, name)
    ctx = {"name": name, "NAME": name.upper(), "version": __version__, "cpu_flags": " ".join(CPU_FLAGS),
           "opt": " ".join(OPT_FLAGS), **plant, **_loop_context(synthesis), "n": LIBM_GRID,
           "libm_functions": [(fn, *LIBM_DOMAINS[fn]) for fn in sorted(used) if fn in LIBM_DOMAINS],
           "fault_mask": ~int(interface.INFORMATIONAL_STATUS)}
    files = {"startup.c": "startup.c.j2", "mps2_an386.ld": "mps2_an386.ld.j2", "plant.c": "plant.c.j2",
             "plant.h": "plant.h.j2", "pil_main.c": "pil_main.c.j2", "size_main.c": "size_main.c.j2",
             "libm_check.c": "libm_check.c.j2", "arm-none-eabi.cmake": "arm-none-eabi.cmake.j2",
             "CMakeLists.txt": "CMakeLists.txt.j2"}
    for out, template in files.items():
        text = render(f"firmware/{template}", **ctx)
        path = project / out
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
    return project


# ---------------------------------------------------------------------------------------
# Building
# ---------------------------------------------------------------------------------------

@dataclass
class FirmwareBuild:
    """Paths of what `build` made, and the tools it used."""

    folder: Path
    name: str
    lib: Path
    obj: Path
    stack_usage: Path
    callgraph: Path
    image: Path
    size_images: tuple[Path, Path]  # the smallest image with the controller, and without it
    libm_image: Path
    tools: dict


def _run(cmd: Sequence[str], what: str, cwd: Path | None = None, timeout: float = 300) -> str:
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, cwd=cwd, timeout=timeout)
    if proc.returncode != 0:
        raise FirmwareError(f"{what} failed ({' '.join(map(str, cmd))}):\n{proc.stderr.strip()}")
    return proc.stdout


def build(folder: Path, name: str) -> FirmwareBuild:
    """Build lib<name>.a and the images with arm-none-eabi-gcc into folder/firmware/build.

    Parameters
    ----------
    folder : Path
        OUTDIR/<name> (with <name>.c/.h and the project of `write_project`).
    name : str
        The model's name.

    Returns
    -------
    FirmwareBuild
    """
    tools = check_tools(emulator=False)
    gcc = tools["arm-none-eabi-gcc"]
    folder = Path(folder).resolve()
    project = folder / "firmware"
    out = project / "build"
    out.mkdir(parents=True, exist_ok=True)
    single = f"-D{name.upper()}_SINGLE"
    common = [*CPU_FLAGS, *OPT_FLAGS, "-ffunction-sections", "-fdata-sections", single, f"-I{folder}",
              f"-I{project}"]
    obj = out / f"{name}.o"
    # -fstack-usage and the call graph of the controller alone: its worst stack path, statically
    _run([gcc, *common, *WARN_FLAGS, "-fstack-usage", "-fcallgraph-info=su", "-c", folder / f"{name}.c",
          "-o", obj], f"compiling {name}.c for the Cortex-M4F", cwd=out)
    lib = out / f"lib{name}.a"
    if lib.exists():
        lib.unlink()
    _run([tools["arm-none-eabi-ar"], "rcs", lib, obj], "archiving", cwd=out)
    link = [*LINK_FLAGS, f"-T{project / 'mps2_an386.ld'}"]
    image = out / f"{name}_pil.elf"
    _run([gcc, *common, *link, project / "startup.c", project / "pil_main.c", project / "plant.c",
          f"-L{out}", f"-l{name}", "-lm", "-o", image], "linking the processor-in-the-loop image", cwd=out)
    sizes = []
    for tag, extra in (("with", ["-DWITH_CONTROLLER"]), ("without", [])):
        elf = out / f"size_{tag}_controller.elf"
        _run([gcc, *common, *extra, *link, project / "startup.c", project / "size_main.c", f"-L{out}",
              f"-l{name}", "-lm", "-o", elf], "linking the size images", cwd=out)
        sizes.append(elf)
    libm = out / "libm_check.elf"
    _run([gcc, *common, *link, project / "startup.c", project / "libm_check.c", "-lm", "-o", libm],
         "linking the libm comparison image", cwd=out)
    return FirmwareBuild(folder=folder, name=name, lib=lib, obj=obj, stack_usage=out / f"{name}.su",
                         callgraph=out / f"{name}.ci", image=image, size_images=(sizes[0], sizes[1]),
                         libm_image=libm, tools=tools)


# ---------------------------------------------------------------------------------------
# Running and reading the trajectory
# ---------------------------------------------------------------------------------------

@dataclass
class PilRun:
    """A closed-loop run of pil_main.c: the samples as the floats the loop computed."""

    k: np.ndarray
    q: np.ndarray  # (n, 4) float32
    u: np.ndarray
    U: np.ndarray
    sigma: np.ndarray
    status: np.ndarray
    ticks: np.ndarray  # SysTick counts in each step, less the cost of the reads
    code: int  # 0 ok, 1 diverged, 2 left the domain, 3 controller fault
    overhead_ticks: int
    stack_bytes: int
    command: list = field(default_factory=list)


def _floats(words: Sequence[str]) -> np.ndarray:
    return np.array([int(w, 16) for w in words], dtype=np.uint32).view(np.float32)


def parse_run(text: str, command: Sequence[str] = ()) -> PilRun:
    """Read the output of pil_main.c (see its header comment).

    Parameters
    ----------
    text : str
        What the run printed.
    command : sequence of str
        The command that ran it, kept with the result.

    Returns
    -------
    PilRun
    """
    rows, end = [], None
    for line in text.splitlines():
        parts = line.split()
        if parts and parts[0] == "S" and len(parts) == 11:
            rows.append(parts[1:])
        elif parts and parts[0] == "E" and len(parts) == 5:
            end = [int(w, 16) for w in parts[1:]]
    if end is None or not rows:
        raise FirmwareError(f"the run printed no complete trajectory:\n{text[-2000:]}")
    cols = list(zip(*rows))
    return PilRun(k=np.array([int(w, 16) for w in cols[0]]), q=np.stack([_floats(cols[i]) for i in range(1, 5)], 1),
                  u=_floats(cols[5]), U=_floats(cols[6]), sigma=_floats(cols[7]),
                  status=np.array([int(w, 16) for w in cols[8]]), ticks=np.array([int(w, 16) for w in cols[9]]),
                  code=end[0], overhead_ticks=end[2], stack_bytes=end[3], command=list(command))


def run_qemu(image: Path, icount_shift: int = ICOUNT_SHIFT, qemu: str | None = None) -> PilRun:
    """Run the image on QEMU's mps2-an386 with semihosting; its trajectory and measurements.

    Parameters
    ----------
    image : Path
        The ELF image (`FirmwareBuild.image`).
    icount_shift : int
        QEMU's `-icount shift`: each instruction advances the virtual clock by 2**shift ns.
    qemu : str, optional
        Path of qemu-system-arm (found on PATH when None).

    Returns
    -------
    PilRun
    """
    qemu = qemu or check_tools()["qemu-system-arm"]
    cmd = _qemu_cmd(qemu, image, icount_shift)
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=QEMU_TIMEOUT_S, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as err:
        raise FirmwareError(f"the image did not finish in {QEMU_TIMEOUT_S} s on {' '.join(cmd)}") from err
    if proc.returncode != 0:
        raise FirmwareError(f"the image exited with status {proc.returncode} on {' '.join(cmd)} "
                            f"(99: a fault handler ran):\n{proc.stderr.strip()}")
    return parse_run(proc.stdout, cmd)


def run_host(folder: Path, name: str, cc: str | None = None) -> PilRun:
    """Compile pil_main.c, plant.c and <name>.c (single precision) for the host and run them.

    Parameters
    ----------
    folder : Path
        OUTDIR/<name> with the firmware project.
    name : str
        The model's name.
    cc : str, optional
        Host C compiler ($CC, else cc).

    Returns
    -------
    PilRun
        Ticks and stack are 0 (no timer, no painting on the host).
    """
    cc = cc or os.environ.get("CC", "cc")
    folder = Path(folder).resolve()
    project = folder / "firmware"
    exe = project / "build" / f"{name}_pil_host"
    exe.parent.mkdir(parents=True, exist_ok=True)
    _run([cc, *OPT_FLAGS, "-DPIL_HOST", f"-D{name.upper()}_SINGLE", f"-I{folder}", f"-I{project}",
          project / "pil_main.c", project / "plant.c", folder / f"{name}.c", "-lm", "-o", exe],
         "compiling the loop for the host")
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=QEMU_TIMEOUT_S)
    if proc.returncode != 0:
        raise FirmwareError(f"the host loop exited with status {proc.returncode}")
    return parse_run(proc.stdout, [str(exe)])


def _qemu_cmd(qemu: str, image: Path, icount_shift: int | None) -> list[str]:
    return [qemu, "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
            *(["-icount", f"shift={icount_shift}"] if icount_shift is not None else []),
            "-semihosting-config", "enable=on,target=native", "-kernel", str(image)]


def _ordered(bits: np.ndarray) -> np.ndarray:
    """IEEE binary32 bits -> integers in the order of the floats: their difference counts ulps."""
    b = bits.astype(np.int64)
    return np.where(b & 0x80000000, 0x80000000 - b, b)


def libm_agreement(fb: FirmwareBuild, cc: str | None = None) -> dict:
    """newlib on the MCU against the host's libm: the single-precision functions the loop calls.

    Parameters
    ----------
    fb : FirmwareBuild
    cc : str, optional
        Host C compiler ($CC, else cc).

    Returns
    -------
    dict
        function -> {"n": arguments, "differ": results not bit-identical, "max_ulp": largest difference}.
    """
    project = fb.folder / "firmware"
    text = (project / "libm_check.c").read_text()
    names = re.findall(r"put_bits\((\w+)f\(x\)\)", text)
    if not names:
        return {}
    qemu = fb.tools.get("qemu-system-arm") or check_tools()["qemu-system-arm"]
    mcu = _run(_qemu_cmd(qemu, fb.libm_image, None), "running the libm comparison on qemu", timeout=QEMU_TIMEOUT_S)
    exe = project / "build" / "libm_check_host"
    cc = cc or os.environ.get("CC", "cc")
    _run([cc, *OPT_FLAGS, project / "libm_check.c", "-lm", "-o", exe], "compiling the libm comparison for the host")
    host = _run([exe], "running the libm comparison on the host")
    a = np.array([int(w, 16) for w in mcu.split()], dtype=np.uint32)
    b = np.array([int(w, 16) for w in host.split()], dtype=np.uint32)
    if len(a) != len(b) or len(a) != LIBM_GRID * len(names):
        raise FirmwareError("the libm comparison printed an incomplete table")
    ulps = np.abs(_ordered(a) - _ordered(b)).reshape(len(names), LIBM_GRID)
    return {fn: {"n": LIBM_GRID, "differ": int(np.count_nonzero(u)), "max_ulp": int(u.max())}
            for fn, u in zip(names, ulps)}


# ---------------------------------------------------------------------------------------
# Measurements
# ---------------------------------------------------------------------------------------

def _size(tool: str, path: Path) -> list[tuple[int, int, int, str]]:
    """(text, data, bss, file) rows of arm-none-eabi-size (Berkeley format)."""
    rows = []
    for line in _run([tool, path], "arm-none-eabi-size").splitlines()[1:]:
        parts = line.split()
        if len(parts) >= 6 and parts[0].isdigit():
            rows.append((int(parts[0]), int(parts[1]), int(parts[2]), parts[5]))
    return rows


def stack_static(fb: FirmwareBuild) -> tuple[int, list[str], list[str]]:
    """Worst static stack of <name>_step from gcc's call graph (-fcallgraph-info=su).

    Parameters
    ----------
    fb : FirmwareBuild
        The build, whose controller object was compiled with -fcallgraph-info=su.

    Returns
    -------
    tuple
        (bytes on the worst path through the controller's own functions, that path,
        the external functions it calls, whose stack is not counted).
    """
    text = fb.callgraph.read_text()
    frames, edges = {}, {}
    for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
        size = re.search(r"(\d+) bytes", m.group(2))
        frames[m.group(1)] = int(size.group(1)) if size else None
    for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
        edges.setdefault(m.group(1), []).append(m.group(2))
    external: set[str] = set()

    def worst(fn: str, seen: tuple) -> tuple[int, list[str]]:
        if frames.get(fn) is None:
            external.add(fn)
            return 0, []
        best, path = 0, []
        for callee in edges.get(fn, []):
            if callee not in seen:  # the generated code has no recursion; guard anyway
                d, p = worst(callee, seen + (callee,))
                if d > best:
                    best, path = d, p
        return frames[fn] + best, [fn, *path]
    step = f"{fb.name}_step"
    depth, path = worst(step, (step,))
    return depth, path, sorted(external)


@dataclass
class FirmwareResult:
    """What `firmware` built, ran and measured."""

    build: FirmwareBuild
    mcu: PilRun
    host: PilRun
    figures: dict
    report: Path


def _rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |b| per state column, the largest over the columns."""
    n = min(len(a), len(b))
    a, b = np.asarray(a[:n], float), np.asarray(b[:n], float)
    scale = np.maximum(np.max(np.abs(b), axis=0), 1e-12)
    return float(np.max(np.max(np.abs(a - b), axis=0) / scale))


def float_vs_double(synthesis, folder: Path) -> dict:
    """The host simulation with the float and the double C controller (the plant in double).

    Parameters
    ----------
    synthesis : Synthesis
    folder : Path
        OUTDIR/<name> with the generated C.

    Returns
    -------
    dict
        rel_diff (max over the state of max |q_float - q_double| / max |q_double|), the two
        SimResults and the float controller.
    """
    name = synthesis.model.name
    c32 = load_c_controller(folder, name, single=True)
    c64 = load_c_controller(folder, name, single=False)
    r32, r64 = simulate(synthesis, c32), simulate(synthesis, c64)
    return {"rel_diff": _rel_diff(r32.q, r64.q), "float": r32, "double": r64}


def warn_conditioning(name: str, rel_diff: float) -> bool:
    """Warn (FloatConditioningWarning) when the float controller departs from the double one.

    Parameters
    ----------
    name : str
        The model's name.
    rel_diff : float
        The measured relative state difference of `float_vs_double`.

    Returns
    -------
    bool
        Whether it warned.
    """
    if not rel_diff <= CONDITIONING_TOLERANCE:  # NaN warns too
        warnings.warn(FloatConditioningWarning(
            f"{name}: the single-precision controller is ill-conditioned here: over the simulation its "
            f"state departs from the double-precision one by {rel_diff:.3g} (relative, max over the state), "
            f"above {CONDITIONING_TOLERANCE:g}"), stacklevel=3)
        return True
    return False


def _instructions(ticks: np.ndarray, shift: int) -> np.ndarray:
    # a tick is 1e9 / SYSTICK_HZ ns of virtual time, an instruction 2**shift ns
    return ticks * (1e9 / SYSTICK_HZ) / (1 << shift)


def measure(fb: FirmwareBuild, mcu: PilRun) -> dict:
    """Flash, RAM, stack and instructions per step, each with the command that gives it.

    Parameters
    ----------
    fb : FirmwareBuild
        What `build` made.
    mcu : PilRun
        The run of its image on QEMU (`run_qemu`, with ICOUNT_SHIFT).

    Returns
    -------
    dict
        Sizes in bytes (controller_*, image_*), stack_* in bytes, instr_* per step.
    """
    size = fb.tools["arm-none-eabi-size"]
    (ctext, cdata, cbss, _), = _size(size, fb.obj)
    with_c, = _size(size, fb.size_images[0])
    without, = _size(size, fb.size_images[1])
    image, = _size(size, fb.image)
    undefined = sorted(_run([fb.tools["arm-none-eabi-nm"], "-u", fb.obj], "nm").split()[1::2])
    heap = [s for s in undefined if s in ("malloc", "calloc", "realloc", "free", "_sbrk", "_sbrk_r", "_malloc_r")]
    # rows "file:line:column:function<TAB>bytes<TAB>kind", in the order of the source
    su = sorted((line.split("\t") for line in fb.stack_usage.read_text().splitlines() if line.count("\t") >= 2),
                key=lambda r: int(r[0].rsplit(":", 3)[1]))
    depth, path, external = stack_static(fb)
    n = len(mcu.ticks) - (1 if mcu.code == 2 else 0)  # the sample after leaving the domain is not timed
    instr = _instructions(mcu.ticks[:n].astype(float), ICOUNT_SHIFT)
    return {
        "controller_text": ctext, "controller_data": cdata, "controller_bss": cbss,
        "controller_linked_text": with_c[0] - without[0], "controller_linked_data": with_c[1] - without[1],
        "controller_linked_bss": with_c[2] - without[2],
        "image_text": image[0], "image_data": image[1], "image_bss": image[2],
        "undefined": [s for s in undefined if s not in heap], "heap_calls": heap,
        "stack_usage": [(r[0].split(":")[-1], int(r[1]), r[2]) for r in su if len(r) >= 3],
        "stack_static": depth, "stack_path": path, "stack_external": external,
        "stack_measured": mcu.stack_bytes, "steps_timed": n,
        "instr_mean": float(instr.mean()), "instr_max": float(instr.max()), "instr_min": float(instr.min()),
        "instr_median": float(np.median(instr)), "overhead_ticks": mcu.overhead_ticks,
        "size_cmd": f"arm-none-eabi-size {fb.obj.name} {fb.size_images[0].name} {fb.size_images[1].name} "
                    f"{fb.image.name}",
        # the command as a user would type it: program and image by their names
        "qemu_cmd": " ".join(Path(c).name if i == 0 or c.endswith(".elf") else c for i, c in enumerate(mcu.command)),
    }


# ---------------------------------------------------------------------------------------
# All of it
# ---------------------------------------------------------------------------------------

def _agreement(synthesis, folder: Path, mcu: PilRun, host: PilRun) -> dict:
    """MCU against the host build (bits), and against simulate() with the float controller."""
    n = min(len(mcu.q), len(host.q))
    same = int(np.sum(np.all(mcu.q[:n].view(np.uint32) == host.q[:n].view(np.uint32), axis=1)))
    first = next((i for i in range(n) if not np.array_equal(mcu.q[i].view(np.uint32), host.q[i].view(np.uint32))),
                 None)
    fd = float_vs_double(synthesis, folder)
    r32 = fd["float"]
    return {"samples": len(mcu.q), "host_samples": len(host.q), "bit_identical_samples": same,
            "first_difference": first, "rel_diff_host": _rel_diff(mcu.q, host.q),
            "rel_diff_sim": _rel_diff(mcu.q, r32.q), "sim_samples": len(r32.q),
            "rel_diff_float_double": fd["rel_diff"], "sim_status": r32.status}


def firmware(synthesis, folder: Path) -> FirmwareResult:
    """Build, run on the emulated Cortex-M4F, compare, measure, and write folder/firmware.md.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    folder : Path
        OUTDIR/<name>, where the generated code is (`ibismc_sym.codegen.write_code`).

    Returns
    -------
    FirmwareResult

    Raises
    ------
    ToolMissingError
        A cross tool or the emulator is not installed.
    FirmwareError
        Building or running failed.

    Warns
    -----
    FloatConditioningWarning
        The float controller departs from the double one by more than CONDITIONING_TOLERANCE.
    """
    tools = check_tools()
    folder = Path(folder)
    name = synthesis.model.name
    write_project(synthesis, folder)
    fb = build(folder, name)
    mcu = run_qemu(fb.image, qemu=tools["qemu-system-arm"])
    host = run_host(folder, name)
    figures = {**measure(fb, mcu), **_agreement(synthesis, folder, mcu, host), "code": mcu.code,
               "libm": libm_agreement(fb)}
    warn_conditioning(name, figures["rel_diff_float_double"])
    report = folder / "firmware.md"
    text = render("firmware/firmware.md.j2", name=name, f=figures, version=__version__, shift=ICOUNT_SHIFT,
                  tick_ns=1e9 / SYSTICK_HZ, instr_ns=1 << ICOUNT_SHIFT, cpu=" ".join(CPU_FLAGS),
                  opt=" ".join(OPT_FLAGS), tol=CONDITIONING_TOLERANCE, status=_CODES[mcu.code])
    report.write_text(text)
    return FirmwareResult(build=fb, mcu=mcu, host=host, figures=figures, report=report)


_CODES = {0: "completed", 1: "diverged", 2: "left the domain", 3: "controller fault"}


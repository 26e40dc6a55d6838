"""What the build and the runs measure: flash and RAM (arm-none-eabi-size), the step's stack
(gcc's call graph, and painted on the MCU), instructions per step (QEMU's virtual clock read by the
SysTick), and how far the float controller's trajectory is from the host's, simulate()'s and the
double controller's."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np

from ibismc_sym.codegen.cloader import load_c_controller
from ibismc_sym.core.interface import describe_status, is_fault
from ibismc_sym.simulation.closed_loop import simulate
from ibismc_sym.synthesis.stages import Synthesis
from ibismc_sym.targets.firmware.building import FirmwareBuild
from ibismc_sym.targets.firmware.runs import ICOUNT_SHIFT, PilRun, run_fuzz
from ibismc_sym.targets.firmware.toolchain import _run

__all__ = ["SYSTICK_HZ", "CONDITIONING_TOLERANCE", "FloatConditioningWarning", "stack_static", "measure",
           "measure_measured", "measure_fuzzed", "float_vs_double", "warn_conditioning"]

SYSTICK_HZ = 25_000_000  # mps2-an386 SYSCLK, the SysTick's processor clock source
# Float against double controller: a larger relative state difference warns.
CONDITIONING_TOLERANCE = 1e-2


class FloatConditioningWarning(UserWarning):
    """The single-precision controller departs from the double one more than CONDITIONING_TOLERANCE."""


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
    frames: dict[str, int | None] = {}
    edges: dict[str, list[str]] = {}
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
        return frames[fn] + best, [fn, *path]  # type: ignore[operator]  # not None: tested above
    step = f"{fb.name}_step"
    depth, path = worst(step, (step,))
    return depth, path, sorted(external)


def _rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |b| per state column, the largest over the columns."""
    n = min(len(a), len(b))
    a, b = np.asarray(a[:n], float), np.asarray(b[:n], float)
    scale = np.maximum(np.max(np.abs(b), axis=0), 1e-12)
    return float(np.max(np.max(np.abs(a - b), axis=0) / scale))


def float_vs_double(synthesis: Synthesis, folder: Path) -> dict:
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
        # the observed worst case over hostile inputs (fuzz_main.c), with the emulator of this run
        **measure_fuzzed(fb, mcu.command[0] if mcu.command else None),
    }


def measure_fuzzed(fb: FirmwareBuild, qemu: str | None = None) -> dict:
    """Instructions per step over hostile inputs: the hostile-input image run on QEMU.

    Parameters
    ----------
    fb : FirmwareBuild
        With its `fuzz_image`.
    qemu : str, optional
        Path of qemu-system-arm.

    Returns
    -------
    dict
        fuzz_steps, fuzz_instr_max (the observed worst case), fuzz_instr_median, fuzz_status_of_max
        (the status of the slowest call), fuzz_instr_max_working (the slowest call whose status has
        no fault bit), fuzz_stack (the deepest stack a call used, bytes) and fuzz_cmd; {} without
        the image.
    """
    if fb.fuzz_image is None:
        return {}
    run = run_fuzz(fb.fuzz_image, qemu=qemu)
    instr = _instructions(run.ticks.astype(float), ICOUNT_SHIFT)
    worst = int(np.argmax(instr))
    working = ~np.array([is_fault(int(s)) for s in run.status], dtype=bool)
    return {"fuzz_steps": int(len(instr)), "fuzz_instr_max": float(instr[worst]),
            "fuzz_instr_median": float(np.median(instr)), "fuzz_status_of_max": describe_status(int(run.status[worst])),
            "fuzz_instr_max_working": float(instr[working].max()) if working.any() else float("nan"),
            "fuzz_stack": run.stack_bytes,
            "fuzz_cmd": " ".join(Path(c).name if i == 0 or c.endswith(".elf") else c
                                 for i, c in enumerate(run.command))}


def _agreement(synthesis: Synthesis, folder: Path, mcu: PilRun, host: PilRun) -> dict:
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


def measure_measured(fb: FirmwareBuild, mcu: PilRun, host: PilRun, replay: PilRun, kind: str) -> dict:
    """The loop whose controller reads its sensors: instructions per `<name>_step_measured` (the
    estimator and the law in one call), the estimator's flash, and the run against its host build.

    Parameters
    ----------
    fb : FirmwareBuild
        What `build` made, with the estimator (`FirmwareBuild.estimator_obj`).
    mcu : PilRun
        The run of `FirmwareBuild.measured_image` on QEMU.
    host : PilRun
        The same loop built for the host (`run_host(..., measured=True)`).
    replay : PilRun
        The host's controller on the MCU's trajectory (`run_host(..., measured=True, replay=mcu)`):
        the same measurements, so its outputs are the MCU's up to the libm functions' ulps.
    kind : str
        The estimator's kind.

    Returns
    -------
    dict
        kind, estimator_text/data/bss (bytes of its object), instr_* per step (the first sample,
        `<name>_init_measured`, not counted), the samples, how many of them are bit-identical to
        the host's (state and input), the first that is not, the largest relative difference of
        the state and of the input; on the replay (``replay_*``) the samples, those whose u, U,
        sigma and status are bit-identical and the largest relative difference of u; the run's
        code and its command.
    """
    assert fb.estimator_obj is not None  # measured only where the model declares sensors
    (etext, edata, ebss, _), = _size(fb.tools["arm-none-eabi-size"], fb.estimator_obj)
    n = len(mcu.ticks) - (1 if mcu.code == 2 else 0)
    instr = _instructions(mcu.ticks[1:n].astype(float), ICOUNT_SHIFT)
    m = min(len(mcu.q), len(host.q))
    rows = np.column_stack([mcu.q[:m], mcu.u[:m]]).view(np.uint32)
    host_rows = np.column_stack([host.q[:m], host.u[:m]]).view(np.uint32)
    equal = np.all(rows == host_rows, axis=1)
    u_scale = max(float(np.max(np.abs(host.u[:m]))), 1e-12)
    r = min(len(mcu.u), len(replay.u))
    same = np.all(np.column_stack([mcu.u[:r], mcu.U[:r], mcu.sigma[:r]]).view(np.uint32)
                  == np.column_stack([replay.u[:r], replay.U[:r], replay.sigma[:r]]).view(np.uint32), axis=1)
    same &= mcu.status[:r] == replay.status[:r]
    return {"kind": kind, "estimator_text": etext, "estimator_data": edata, "estimator_bss": ebss,
            "instr_mean": float(instr.mean()), "instr_median": float(np.median(instr)),
            "instr_min": float(instr.min()), "instr_max": float(instr.max()), "steps_timed": len(instr),
            "samples": len(mcu.q), "host_samples": len(host.q), "bit_identical_samples": int(np.sum(equal)),
            "first_difference": next((i for i in range(m) if not equal[i]), None),
            "rel_diff_host": _rel_diff(mcu.q, host.q),
            "u_rel_diff_host": float(np.max(np.abs(mcu.u[:m] - host.u[:m]))) / u_scale,
            "replay_samples": r, "replay_bit_identical": int(np.sum(same)),
            "replay_u_rel_diff": float(np.max(np.abs(mcu.u[:r] - replay.u[:r]))) / u_scale,
            "replay_status_equal": bool(np.array_equal(mcu.status[:r], replay.status[:r])), "code": mcu.code,
            "qemu_cmd": " ".join(Path(c).name if i == 0 or c.endswith(".elf") else c
                                 for i, c in enumerate(mcu.command))}

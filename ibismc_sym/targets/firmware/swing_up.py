"""The whole loop from hanging on the emulated MCU: the swing-up image (pil_main.c with
-DPIL_SWING_UP) on QEMU and the same loop built for the host, read back and compared.

    mcu = run_swing_up_qemu(fb)
    host = run_swing_up_host(folder, name)
    figures = measure_swing_up(fb, mcu, host)
"""

from __future__ import annotations

import os
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ibismc_sym.core import interface
from ibismc_sym.targets.firmware.building import FirmwareBuild
from ibismc_sym.targets.firmware.measurements import _instructions, _size
from ibismc_sym.targets.firmware.runs import ICOUNT_SHIFT, QEMU_TIMEOUT_S, _floats, _qemu
from ibismc_sym.targets.firmware.toolchain import OPT_FLAGS, FirmwareError, _run

__all__ = ["SwingUpPilRun", "parse_swing_up", "run_swing_up_qemu", "run_swing_up_host", "measure_swing_up"]


@dataclass
class SwingUpPilRun:
    """A run of the supervised loop: each sample as the floats the loop computed.

    Parameters
    ----------
    k : numpy.ndarray
    q : numpy.ndarray
        (n, 4) float32 plant state (the pendulum's angle wrapped).
    u, energy : numpy.ndarray
        The input the supervisor gave and the pendulum's energy it read.
    mode, flags, status : numpy.ndarray
        The mode that ran, the supervisor's flags, the balance law's status.
    ticks : numpy.ndarray
        SysTick counts in each `<name>_step_supervised`, less the cost of the reads.
    code : int
        0 ok, 1 diverged, 2 left the track.
    overhead_ticks, stack_bytes : int
    command : list, optional
    """

    k: np.ndarray
    q: np.ndarray
    u: np.ndarray
    energy: np.ndarray
    mode: np.ndarray
    flags: np.ndarray
    status: np.ndarray
    ticks: np.ndarray
    code: int
    overhead_ticks: int
    stack_bytes: int
    command: list = field(default_factory=list)


def parse_swing_up(text: str, command: Sequence[str] = ()) -> SwingUpPilRun:
    """Read the output of pil_main.c built with -DPIL_SWING_UP (its header comment).

    Parameters
    ----------
    text : str
    command : sequence of str

    Returns
    -------
    SwingUpPilRun

    Raises
    ------
    FirmwareError
        No complete record.
    """
    rows, end = [], None
    for line in text.splitlines():
        parts = line.split()
        if parts and parts[0] == "W" and len(parts) == 12:
            rows.append(parts[1:])
        elif parts and parts[0] == "E" and len(parts) == 5:
            end = [int(w, 16) for w in parts[1:]]
    if end is None or not rows:
        raise FirmwareError(f"the swing-up run printed no complete record:\n{text[-2000:]}")
    cols = list(zip(*rows))

    def ints(i: int) -> np.ndarray:
        return np.array([int(w, 16) for w in cols[i]])
    return SwingUpPilRun(k=ints(0), q=np.stack([_floats(cols[i]) for i in range(1, 5)], 1), u=_floats(cols[5]),
                         energy=_floats(cols[6]), mode=ints(7), flags=ints(8), status=ints(9), ticks=ints(10),
                         code=end[0], overhead_ticks=end[2], stack_bytes=end[3], command=list(command))


def run_swing_up_qemu(fb: FirmwareBuild, icount_shift: int = ICOUNT_SHIFT, qemu: str | None = None) -> SwingUpPilRun:
    """Run the swing-up image on QEMU's mps2-an386 (as `ibismc_sym.targets.firmware.runs.run_qemu`).

    Parameters
    ----------
    fb : FirmwareBuild
        With its `swing_up_image`.
    icount_shift : int, optional
    qemu : str, optional

    Returns
    -------
    SwingUpPilRun
    """
    if fb.swing_up_image is None:
        raise FirmwareError(f"{fb.name}: the firmware was built without the swing-up supervisor")
    text, cmd = _qemu(fb.swing_up_image, icount_shift, qemu or fb.tools.get("qemu-system-arm"))
    return parse_swing_up(text, cmd)


def run_swing_up_host(folder: Path, name: str, cc: str | None = None,
                      replay: SwingUpPilRun | None = None) -> SwingUpPilRun:
    """Compile the supervised loop (pil_main.c -DPIL_SWING_UP, plant.c, <name>.c and
    <name>_supervisor.c, single precision) for the host and run it.

    Parameters
    ----------
    folder : Path
        OUTDIR/<name> with the firmware project.
    name : str
    cc : str, optional
        Host C compiler ($CC, else cc).
    replay : SwingUpPilRun, optional
        A run on the MCU whose state the host's loop takes at every later sample in place of its
        own plant's (-DPIL_REPLAY): the host's supervisor fed the MCU's states.

    Returns
    -------
    SwingUpPilRun
        Ticks and stack are 0.
    """
    cc = cc or os.environ.get("CC", "cc")
    folder = Path(folder).resolve()
    project = folder / "firmware"
    exe = project / "build" / f"{name}_swing_up{'_replay' if replay is not None else ''}_host"
    exe.parent.mkdir(parents=True, exist_ok=True)
    feed = None
    if replay is not None:
        bits = np.ascontiguousarray(replay.q[1:], dtype=np.float32).view(np.uint32)
        feed = "".join(" ".join(f"{w:08x}" for w in row) + "\n" for row in bits)
    extra = ["-DPIL_REPLAY"] if replay is not None else []
    _run([cc, *OPT_FLAGS, "-DPIL_HOST", "-DPIL_SWING_UP", *extra, f"-D{name.upper()}_SINGLE", f"-I{folder}",
          f"-I{project}",
          project / "pil_main.c", project / "plant.c", folder / f"{name}.c", folder / f"{name}_supervisor.c", "-lm",
          "-o", exe], "compiling the swing-up loop for the host")
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=QEMU_TIMEOUT_S, input=feed)
    if proc.returncode != 0:
        raise FirmwareError(f"the host's swing-up loop exited with status {proc.returncode}")
    return parse_swing_up(proc.stdout, [str(exe)])


def _replay_figures(mcu: SwingUpPilRun, replay: SwingUpPilRun) -> dict:
    n = min(len(mcu.u), len(replay.u))
    du = np.abs(mcu.u[:n].astype(float) - replay.u[:n].astype(float))
    scale = max(1.0, float(np.max(np.abs(mcu.u[:n]))))
    return {"replay_samples": int(n),
            "replay_u_bit_identical": int(np.count_nonzero(mcu.u[:n].view(np.uint32) == replay.u[:n].view(np.uint32))),
            "replay_max_abs_du": float(np.max(du)), "replay_max_rel_du": float(np.max(du) / scale),
            "modes_equal": bool(n == len(mcu.u) and np.array_equal(mcu.mode[:n], replay.mode[:n])),
            "flags_equal": bool(n == len(mcu.u) and np.array_equal(mcu.flags[:n], replay.flags[:n]))}


def measure_swing_up(fb: FirmwareBuild, mcu: SwingUpPilRun, host: SwingUpPilRun, replay: SwingUpPilRun,
                     period: float) -> dict:
    """What the supervised loop measured on the MCU, and its agreement with the host's build.

    Parameters
    ----------
    fb : FirmwareBuild
    mcu, host : SwingUpPilRun
        The run on the MCU and the host's own run of the same loop.
    replay : SwingUpPilRun
        The host's supervisor fed the MCU's states (`run_swing_up_host(..., replay=mcu)`).
    period : float
        The controller's period, s.

    Returns
    -------
    dict
        samples (MCU, host), u_bit_identical and max_abs_du (the host's own run against the MCU's,
        over the common samples: they part where newlib's and glibc's sinf/cosf differ by an ulp),
        replay_u_bit_identical, replay_max_abs_du, replay_max_rel_du (the host's supervisor on the
        MCU's states: the same u but for those ulps), modes_equal / flags_equal (the replay's), hand_overs,
        upright_s (the last hand-over's time), fall_backs, peak_u,
        instructions per step swinging and balancing (median, max; the hand-over's sample counted
        balancing), stack_bytes, the supervisor object's text/data/bss, the run's code.
    """
    n = min(len(mcu.u), len(host.u))
    same_u = int(np.count_nonzero(mcu.u[:n].view(np.uint32) == host.u[:n].view(np.uint32)))
    instr = _instructions(mcu.ticks, ICOUNT_SHIFT)
    balancing = mcu.mode == interface.SUP_BALANCE
    overs = np.flatnonzero(mcu.flags & int(interface.SupervisorFlag.HANDED_OVER))
    backs = np.flatnonzero(mcu.flags & int(interface.SupervisorFlag.FELL_BACK))

    def stats(sel: np.ndarray) -> dict:
        return {"median": float(np.median(instr[sel])), "max": float(np.max(instr[sel]))} if sel.any() else {}
    text = data = bss = None
    if fb.supervisor_obj is not None:
        (text, data, bss, _), = _size(fb.tools["arm-none-eabi-size"], fb.supervisor_obj)
    return {"samples": int(len(mcu.u)), "host_samples": int(len(host.u)), "u_bit_identical": same_u,
            "max_abs_du": float(np.max(np.abs(mcu.u[:n].astype(float) - host.u[:n].astype(float)))),
            **_replay_figures(mcu, replay),
            "hand_overs": int(overs.size), "fall_backs": int(backs.size),
            "upright_s": float(mcu.k[overs[-1]] * period) if overs.size else None,
            "peak_u": float(np.max(np.abs(mcu.u))), "instr_swing": stats(~balancing),
            "instr_balance": stats(balancing), "stack_bytes": int(mcu.stack_bytes),
            "supervisor_text": text, "supervisor_data": data, "supervisor_bss": bss, "code": int(mcu.code),
            "command": " ".join(str(c) for c in mcu.command)}

"""Running the images and reading what they print: the closed loop on QEMU's mps2-an386 (with
`-icount`, so the SysTick counts instructions) and the same loop built for the host, and newlib's
libm on the MCU against the host's."""

from __future__ import annotations

import os
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ibismc_sym.targets.firmware.building import FirmwareBuild
from ibismc_sym.targets.firmware.project import LIBM_GRID
from ibismc_sym.targets.firmware.toolchain import OPT_FLAGS, FirmwareError, _run, check_tools

__all__ = ["ICOUNT_SHIFT", "QEMU_TIMEOUT_S", "PilRun", "parse_run", "run_qemu", "run_host", "libm_agreement"]

ICOUNT_SHIFT = 6  # 64 ns of virtual time per instruction: a SysTick count (40 ns) is 0.625 instructions
QEMU_TIMEOUT_S = 300


@dataclass
class PilRun:
    """A closed-loop run of pil_main.c: the samples as the floats the loop computed.

    Parameters
    ----------
    k : numpy.ndarray
        The sample index of each row.
    q : numpy.ndarray
        (n, 4) float32 plant state.
    u, U, sigma : numpy.ndarray
        The held input, the transformed input and the sliding variable.
    status : numpy.ndarray
        The controller's status bits.
    ticks : numpy.ndarray
        SysTick counts in each step, less the cost of the reads.
    code : int
        0 ok, 1 diverged, 2 left the domain, 3 controller fault.
    overhead_ticks : int
        The cost of reading the SysTick counter, subtracted from `ticks`.
    stack_bytes : int
        The stack the run used (painted and checked).
    command : list, optional
        The command that ran it.
    """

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


def run_host(folder: Path, name: str, cc: str | None = None, measured: bool = False,
             replay: PilRun | None = None) -> PilRun:
    """Compile pil_main.c, plant.c and <name>.c (single precision) for the host and run them.

    Parameters
    ----------
    folder : Path
        OUTDIR/<name> with the firmware project.
    name : str
        The model's name.
    cc : str, optional
        Host C compiler ($CC, else cc).
    measured : bool, optional
        The loop whose controller reads its sensors (-DPIL_MEASURED, with <name>_estimator.c).
    replay : PilRun, optional
        With `measured`: a run on the MCU whose state the host loop takes at every sample in
        place of its own plant's (-DPIL_REPLAY), so that its controller sees the MCU's
        measurements.

    Returns
    -------
    PilRun
        Ticks and stack are 0 (no timer, no painting on the host).
    """
    cc = cc or os.environ.get("CC", "cc")
    folder = Path(folder).resolve()
    project = folder / "firmware"
    tag = ("_measured" if measured else "") + ("_replay" if replay is not None else "")
    exe = project / "build" / f"{name}_pil{tag}_host"
    exe.parent.mkdir(parents=True, exist_ok=True)
    extra: list[str | Path] = ["-DPIL_MEASURED", folder / f"{name}_estimator.c"] if measured else []
    extra += ["-DPIL_REPLAY"] if replay is not None else []
    feed = None
    if replay is not None:
        bits = np.ascontiguousarray(replay.q[1:], dtype=np.float32).view(np.uint32)
        feed = "".join(" ".join(f"{w:08x}" for w in row) + "\n" for row in bits)
    _run([cc, *OPT_FLAGS, "-DPIL_HOST", f"-D{name.upper()}_SINGLE", f"-I{folder}", f"-I{project}",
          project / "pil_main.c", project / "plant.c", folder / f"{name}.c", *extra, "-lm", "-o", exe],
         "compiling the loop for the host")
    proc = subprocess.run([str(exe)], capture_output=True, text=True, timeout=QEMU_TIMEOUT_S, input=feed)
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


def libm_agreement(fb: FirmwareBuild, functions: Sequence[str], cc: str | None = None) -> dict:
    """newlib on the MCU against the host's libm: the single-precision functions the loop calls.

    Parameters
    ----------
    fb : FirmwareBuild
    functions : sequence of str
        The functions libm_check.c compares, in its order (`ibismc_sym.targets.firmware.project.libm_functions`).
    cc : str, optional
        Host C compiler ($CC, else cc).

    Returns
    -------
    dict
        function -> {"n": arguments, "differ": results not bit-identical, "max_ulp": largest difference}.
    """
    project = fb.folder / "firmware"
    names = list(functions)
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

"""firmware.md: what the processor-in-the-loop run built, ran and measured.

    result = run_firmware(synthesis, folder)            # ibismc_sym.targets.firmware
    write_firmware_report(synthesis, result, folder)    # folder/firmware.md

Nothing here builds or runs: the figures, and how they were taken (`FirmwareResult.setup`), are
`ibismc_sym.targets.firmware`'s.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.core.templating import render
from ibismc_sym.core.version import __version__

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["FIRMWARE_TEMPLATE", "FirmwareFigures", "firmware_markdown", "write_firmware_report"]


class FirmwareFigures(Protocol):
    """What firmware.md shows of a run (ibismc_sym.targets.firmware.FirmwareResult has it)."""

    figures: dict[str, Any]

    @property
    def setup(self) -> dict[str, Any]: ...

    @property
    def status(self) -> str: ...

FIRMWARE_TEMPLATE = "reports/firmware.md.j2"


def firmware_markdown(synthesis: Synthesis, result: FirmwareFigures) -> str:
    """firmware.md, rendered from templates/reports/firmware.md.j2.

    Parameters
    ----------
    synthesis : Synthesis
    result : FirmwareFigures

    Returns
    -------
    str
    """
    setup = result.setup
    shift = setup["icount_shift"]
    return render(FIRMWARE_TEMPLATE, name=synthesis.model.name, f=result.figures, version=__version__, shift=shift,
                  tick_ns=1e9 / setup["systick_hz"], instr_ns=1 << shift, cpu=setup["cpu_flags"],
                  opt=setup["opt_flags"], tol=setup["conditioning_tolerance"], status=result.status)


def write_firmware_report(synthesis: Synthesis, result: FirmwareFigures, folder: str | Path) -> Path:
    """folder/firmware.md, written atomically.

    Parameters
    ----------
    synthesis : Synthesis
    result : FirmwareFigures
        What `ibismc_sym.targets.firmware.run_firmware` built, ran and measured.
    folder : path
        OUTDIR/<name>.

    Returns
    -------
    pathlib.Path
        folder/firmware.md.
    """
    path = Path(folder) / "firmware.md"
    write_atomic(path, firmware_markdown(synthesis, result))
    return path

"""The firmware target: build, run on the emulated Cortex-M4F, measure, and write firmware.md.

    result = firmware(synthesis, folder)     # a FirmwareResult, with .report = folder/firmware.md
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

from ibismc_sym.reports.firmware_report import write_firmware_report
from ibismc_sym.targets.firmware.run import FirmwareResult, run_firmware
from ibismc_sym.targets.firmware.toolchain import check_tools
from ibismc_sym.targets.kind import Target, TargetOutcome

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["firmware", "TARGET"]


def firmware(synthesis: Synthesis, folder: str | Path) -> FirmwareResult:
    """Build, run on the emulated Cortex-M4F, compare, measure, and write folder/firmware.md.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    folder : path
        OUTDIR/<name>, where the generated code is (`ibismc_sym.codegen.write_code`).

    Returns
    -------
    FirmwareResult
        With `report` the path of firmware.md.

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
    result = run_firmware(synthesis, Path(folder))
    result.report = write_firmware_report(synthesis, result, Path(folder))
    return result


def _summary(synthesis: Synthesis, f: Mapping[str, Any]) -> tuple[str, ...]:
    lines = [f"  controller {f['controller_text'] + f['controller_data']} B flash, stack "
             f"{f['stack_measured']} B, {f['instr_mean']:.0f} instructions per step (max "
             f"{f['instr_max']:.0f}); state within {f['rel_diff_host']:.1e} of the host build"]
    if f.get("measured"):
        e = f["measured"]
        lines.append(f"  with the {e['kind']} estimator: {e['instr_mean']:.0f} instructions per "
                     f"{synthesis.model.name}_step_measured (max {e['instr_max']:.0f}); u within "
                     f"{e['replay_u_rel_diff']:.1e} of the host build on the same measurements")
    w = f.get("swing_up")
    if w:
        upright = "no hand-over" if w["upright_s"] is None else f"upright at {w['upright_s']:.2f} s"
        lines.append(f"  from hanging: {upright}, {w['hand_overs']} hand-over(s), {w['fall_backs']} fall-back(s); "
                     f"{w['instr_balance'].get('max', 0):.0f} instructions per supervised step (max); u within "
                     f"{w['replay_max_rel_du']:.1e} of the host build on the MCU's states")
    elif synthesis.model.swing_up is not None:
        lines.append(f"  no {synthesis.model.name}_supervisor.c beside the code: the firmware of the law alone, "
                     "not the loop from hanging (write the code with ibismc-synth MODEL.yaml)")
    return tuple(lines)


def _build(synthesis: Synthesis, folder: Path, options: Mapping[str, Any]) -> TargetOutcome:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = firmware(synthesis, folder)
    assert result.report is not None  # firmware() writes it
    return TargetOutcome(files=(result.report, folder / "firmware"), summary=_summary(synthesis, result.figures),
                         warnings=tuple(str(w.message) for w in caught))


def _no_options(synthesis: Synthesis, options: Mapping[str, Any]) -> None:
    """The firmware takes the model as it is."""


TARGET = Target(name="firmware", rank=10,
                progress="building and running the firmware on qemu-system-arm (mps2-an386)",
                check_tools=check_tools, check=_no_options, build=_build)

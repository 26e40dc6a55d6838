"""What the swing-up backend tests share (tests/test_swing_up_*.py): the bundled example's
hand-over region, fixed so that a test is of the code, not of the region's measurement, and a
folder holding the law's code and its supervisor."""

from pathlib import Path

from ibismc_sym.codegen import render_all
from ibismc_sym.codegen.supervisor import render_supervisor
from ibismc_sym.controllers.supervisor import HandOverRegion
from ibismc_sym.synthesis.swing_up import swing_up_law

# examples/cart_pendulum_swing_up.yaml's region as analysis.handover measured it once
REGION = HandOverRegion(enter=(0.315, 0.63, 0.21, 1.05), leave=(1.2637827436081541, 4.9283341651483115,
                                                                0.6405649365306756, 6.792573800133145))


def write_code(synthesis, folder: Path, supervisor: bool = True) -> Path:
    """The law's generated files (no CasADi) in folder, and the supervisor's with REGION."""
    folder.mkdir(parents=True, exist_ok=True)
    for k, v in render_all(synthesis, casadi=False).items():
        (folder / k).write_bytes(v)
    if supervisor:
        for k, v in render_supervisor(synthesis, swing_up_law(synthesis.model), REGION.enter, REGION.leave).items():
            (folder / k).write_text(v)
    return folder

"""What a model with `design.swing_up` adds to OUTDIR/<name>: the supervisor's code and swing_up.json.

    write_swing_up(study, folder)

The study (ibismc_sym.analysis.swing_up_study) holds the supervisor's generated files and the
data; this module only writes them.  A model without the section gets none of these.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ibismc_sym.core.outputs import write_atomic, write_json

if TYPE_CHECKING:
    from ibismc_sym.analysis.swing_up_study import SwingUpStudy

__all__ = ["write_swing_up"]


def write_swing_up(study: SwingUpStudy | None, folder: Path) -> list[Path]:
    """Write the supervisor's files and swing_up.json (nothing for a model without `design.swing_up`).

    Parameters
    ----------
    study : SwingUpStudy or None
        `ibismc_sym.analysis.swing_up_study.swing_up_study`'s result.
    folder : pathlib.Path
        OUTDIR/<name>.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    if study is None:
        return []
    written = []
    for fname, text in study.files.items():
        write_atomic(folder / fname, text)
        written.append(folder / fname)
    write_json(folder / "swing_up.json", study.data)
    written.append(folder / "swing_up.json")
    return written

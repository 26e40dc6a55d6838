"""The model file's `sensors` section: each measured signal's quantization and noise, the delay, and
the estimator, whose settings come from the estimator kinds' registry (`ibismc_sym.estimators`)."""

from __future__ import annotations

from typing import Any, Optional

from pydantic import create_model

from ibismc_sym import estimators
from ibismc_sym.model.schema_values import (
    Counts,
    Delay,
    EstimatorKind,
    NonNegative,
    Pole,
    Positive,
    Section,
    _section,
    _shape,
)

__all__ = ["EstimatorSection", "MeasuredSignal", "SensorsSection"]


class MeasuredSignal(Section):
    """One entry of `sensors.measured`: the signal's quantization and noise (none where absent).

    Parameters
    ----------
    counts_per_rev : int, optional
        An encoder's counts per revolution: the step is 2 pi / counts, in radians.
    per_count : float, optional
        The step of one count in the signal's own unit (a length per count on a cart).
    noise : float, optional
        The standard deviation of the additive white noise, in the signal's unit.
    """

    counts_per_rev: Counts = None
    per_count: Positive = None
    noise: NonNegative = 0.0


# A setting's value, by the vocabulary of the estimator kinds (ibismc_sym.estimators.kind.Setting).
_SETTING_TYPES: dict[str, Any] = {
    "positive": Positive,
    "positive_map": _section(dict[str, Positive]),
    "poles": _section(tuple[Pole, ...], _shape(
        lambda v: None if isinstance(v, list) else "expected a list of four poles, e.g. [-20, -25, -30+5j, -30-5j]")),
}


def _estimator_section() -> type[Section]:
    """`sensors.estimator`: the kind and every key some kind reads (the loader refuses another kind's)."""
    fields: dict[str, Any] = {"kind": (EstimatorKind, "filtered_difference")}
    docs = ["kind : str, optional", "    " + ", ".join(estimators.NAMES) + "."]
    for k in estimators.KINDS.values():
        for setting in k.settings:
            if setting.name in fields:
                raise TypeError(f"estimator setting {setting.name!r} is declared by two kinds")  # a registry defect
            fields[setting.name] = (_SETTING_TYPES[setting.type], None)
            docs += [f"{setting.name} : {setting.type.replace('_', ' ')}, optional", f"    {k.name}: {setting.doc}."]
    doc = ("`sensors.estimator`: the kind and the settings it reads (the loader refuses another kind's).\n\n"
           "    Parameters\n    ----------\n" + "".join(f"    {line}\n" for line in docs))
    return create_model("EstimatorSection", __base__=Section, __doc__=doc, **fields)


EstimatorSection = _estimator_section()


class SensorsSection(Section):
    """`sensors`: what the controller measures, how, how late, and the estimator of the rest.

    Parameters
    ----------
    measured : dict of str to MeasuredSignal, optional
        The measured signals by coordinate or velocity name (absent: both positions, exact).
    delay : int, optional
        Samples between taking a measurement and using it.
    estimator : EstimatorSection, optional
    """

    measured: _section(dict[str, Optional[_section(MeasuredSignal)]]) = None
    delay: Delay = 0
    estimator: _section(EstimatorSection) = EstimatorSection()

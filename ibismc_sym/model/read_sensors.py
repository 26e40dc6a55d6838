"""The `sensors` section, read: the measured signals named by the state, their quantization and
noise, the delay, and the estimator kind with the settings it reads (`ibismc_sym.estimators`),
each checked for what the kind needs of the measurements.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

from ibismc_sym import estimators
from ibismc_sym.model.draft import Draft, Reading, valid
from ibismc_sym.model.sensors import EstimatorSpec, Sensors, SignalSensor

__all__ = ["STEPS"]


def _read_sensors(rd: Reading, draft: Draft) -> None:
    """The optional `sensors` section: measured signals named by the state, each estimator's own
    settings, what the estimator needs (positions to differentiate, a process noise per
    coordinate, four poles in conjugate pairs), and the noise stated in one place only."""
    section = rd.doc.sensors
    if section is None or not valid(section):
        return
    names, coords = draft.state_names, draft.coordinate_names
    if len(names) < 4:
        return  # the coordinates' problems are reported already
    measured = {n: e for n, e in rd.named_entries(section.measured, ("sensors", "measured"), names,
                                                "coordinate or velocity").items() if valid(e)}
    if section.measured is None:
        measured = {c: None for c in coords}
    signals = []
    for name in (n for n in names if n in measured):
        entry = measured[name]
        signal = _signal(rd, name, entry)
        if signal is not None:
            signals.append(signal)
    if section.measured == {}:
        rd.add(rd.node("sensors", "measured"), "sensors.measured", "measure at least one signal")
        return
    spec = section.estimator
    if not valid(spec) or not valid(spec.kind):
        return
    _check_estimator(rd, spec, names, coords, tuple(s.name for s in signals))
    if valid(rd.doc.scenarios) and rd.doc.scenarios is not None and rd.doc.scenarios.noise is not None:
        rd.add(rd.node("scenarios", "noise", "[key]"), "scenarios.noise",
               "with a sensors section, give each signal's noise there (sensors.measured.<name>.noise)")
    own = estimators.kind(spec.kind).settings
    draft.sensors = Sensors(tuple(signals), section.delay if valid(section.delay) else 0, EstimatorSpec(
        spec.kind, **{st.name: _valid_setting(getattr(spec, st.name), st.type) for st in own}))


def _valid_setting(value: Any, kind: str) -> Any:
    """A setting's value with its reported parts left out (None: absent, the kind's default)."""
    if value is None or not valid(value):
        return None
    if kind == "positive_map":
        return {k: v for k, v in value.items() if valid(v)}
    if kind == "poles":
        return tuple(p for p in value if valid(p))
    return value


def _signal(rd: Reading, name: str, entry: Any) -> SignalSensor | None:
    """One measured signal: its step from counts per revolution or a step per count (not both)."""
    if entry is None:
        return SignalSensor(name)
    counts, step = entry.counts_per_rev, entry.per_count
    if counts is not None and step is not None and valid(counts) and valid(step):
        rd.add(rd.node("sensors", "measured", name, "per_count", "[key]"), f"sensors.measured.{name}.per_count",
               "give either counts_per_rev or per_count, not both")
        return None
    resolution = 2.0 * math.pi / counts if counts is not None and valid(counts) else (
        step if step is not None and valid(step) else 0.0)
    return SignalSensor(name, float(resolution), float(entry.noise) if valid(entry.noise) else 0.0)


_KEY_NAMES = {"coordinates": "coordinate", "measured coordinates": "measured coordinate",
              "measured signals": "measured signal"}


def _check_estimator(rd: Reading, spec: Any, names: Sequence[str], coords: Sequence[str],
                     measured: Sequence[str]) -> None:
    """What the chosen estimator reads (`ibismc_sym.estimators`: its settings' keys and values), and
    what it needs of the measurements."""
    kind = estimators.kind(spec.kind)
    own = tuple(st.name for st in kind.settings)
    for key in type(spec).model_fields:
        if key != "kind" and key not in own and key in spec.model_fields_set:
            rd.add(rd.node("sensors", "estimator", key, "[key]"), f"sensors.estimator.{key}",
                   f"{key} is not a setting of {kind.name} (it reads {', '.join(own)})")
    loc = ("sensors", "estimator")
    if kind.differentiates:
        observers = " or ".join(k.name for k in estimators.KINDS.values() if not k.differentiates)
        for position, velocity in ((names[0], names[1]), (names[2], names[3])):
            if velocity not in measured and position not in measured:
                rd.add(rd.node("sensors", "measured"), "sensors.measured",
                       f"{kind.name} differentiates the measured positions: measure {position} (or {velocity}), "
                       f"or use {observers}")
    allowed = {"coordinates": list(coords), "measured coordinates": [c for c in coords if c in measured],
               "measured signals": list(measured)}
    for setting in kind.settings:
        value = getattr(spec, setting.name)
        if setting.type == "positive_map" and setting.keys is not None:
            given = rd.named_entries(value, (*loc, setting.name), allowed[setting.keys], _KEY_NAMES[setting.keys])
            missing = [c for c in allowed[setting.keys] if c not in given]
            if setting.every_key and missing and valid(value):
                at = rd.node(*loc, setting.name) if value is not None else rd.node(*loc)
                example = ", ".join(f"{c}: {v:g}" for c, v in zip(coords, setting.example))
                rd.add(at, f"sensors.estimator.{setting.name}",
                       f"the {kind.title} needs {setting.needs} on {' and '.join(missing)} "
                       f"(e.g. {setting.name}: {{{example}}})")
        if setting.type == "poles" and value is not None and valid(value):
            _check_poles(rd, value, (*loc, setting.name))


def _check_poles(rd: Reading, value: Sequence[Any], loc: tuple[str, ...]) -> None:
    """Four continuous-time poles, complex ones in conjugate pairs."""
    poles = [p for p in value if valid(p)]
    where = ".".join(loc)
    if len(value) != 4:
        rd.add(rd.node(*loc), where, f"expected four poles (the state's dimension), got {len(value)}")
    elif len(poles) == 4 and sorted(poles, key=_pole_key) != sorted((p.conjugate() for p in poles), key=_pole_key):
        rd.add(rd.node(*loc), where, "complex poles must come in conjugate pairs (-30+5j with -30-5j)")


def _pole_key(p: complex) -> tuple[float, float]:
    return (round(p.real, 12), round(p.imag, 12))


# In the order they must run.
STEPS: tuple[Callable[[Reading, Draft], None], ...] = (
    _read_sensors,
)

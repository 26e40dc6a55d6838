"""The swing-up law's adapted energy target and its coasting angle (controllers.supervisor.adapt_target):
the events' arithmetic by hand, the design.swing_up keys' validation, and every backend (C, CasADi,
generated Python) carrying the law's state with the Python supervisor's u, modes, flags and shift to
1e-12 along a swing-up on a drawn plant where the target moves both ways."""

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.analysis.handover import build_supervisor
from ibismc_sym.codegen import render_all
from ibismc_sym.codegen.pyloader import module_from_source
from ibismc_sym.codegen.supervisor import render_supervisor
from ibismc_sym.controllers.supervisor import Adaptation, HandOverRegion, SwingLaw, adapt_target, swing_input
from ibismc_sym.controllers.supervisor_c import CSupervisor
from ibismc_sym.core import interface
from ibismc_sym.core.cbuild import compiler_available
from ibismc_sym.core.errors import ModelError
from ibismc_sym.model.loading import load_model
from ibismc_sym.simulation.plant import Plant
from ibismc_sym.simulation.swing_up_run import swing_up_run
from ibismc_sym.synthesis import conditions
from ibismc_sym.synthesis.stages import synthesize
from ibismc_sym.synthesis.swing_up import swing_up_law

ROOT = Path(__file__).resolve().parents[1]
ENTER = (0.9, 1.8, 0.3, 1.5)
LAW = SwingLaw(gain=10.0, target=0.001, limit=10.0, centering=0.3, pump=30.0, driven_index=0, adapt=0.5,
               band=0.004, coast=2.0)


def test_a_turning_point_short_of_the_box_raises_the_target():
    armed = Adaptation(shift=0.0, rate_sign=1, armed=1)
    E = -0.003  # at rest 0.5 rad short: E is the potential missing there
    after = adapt_target(LAW, ENTER, armed, (0.0, 0.0, 0.5, -0.01), E)
    assert after == Adaptation(shift=0.5 * 0.003, rate_sign=-1, armed=0)
    # the same turn unarmed (the law was still pumping) or with adapt 0 leaves the target
    assert adapt_target(LAW, ENTER, Adaptation(0.0, 1, 0), (0.0, 0.0, 0.5, -0.01), E).shift == 0.0
    off = SwingLaw(10.0, 0.001, 10.0, 0.3, 30.0, 0)
    assert adapt_target(off, ENTER, armed, (0.0, 0.0, 0.5, -0.01), E) == Adaptation(0.0, -1, 1)


def test_a_pass_faster_than_the_box_lowers_it_and_the_band_bounds_it():
    E, rate = 0.002, 3.0
    after = adapt_target(LAW, ENTER, Adaptation(0.0, 1, 1), (0.0, 0.0, 0.1, rate), E)
    assert after.shift == pytest.approx(-0.5 * E * (1 - (1.5 / rate) ** 2), rel=1e-15) and after.armed == 0
    # once per pass: disarmed inside the box's angle, armed again outside it where E reaches the target
    again = adapt_target(LAW, ENTER, after, (0.0, 0.0, 0.05, rate), E)
    assert again.shift == after.shift and again.armed == 0
    assert adapt_target(LAW, ENTER, again, (0.0, 0.0, 0.4, rate), E).armed == 1
    big = adapt_target(LAW, ENTER, Adaptation(0.0, 1, 1), (0.0, 0.0, 2.5, -1.0), -0.05)
    assert big.shift == LAW.band


def test_no_pumping_within_the_coasting_angle():
    u_coast, _ = swing_input(LAW, (0.2, 0.5, 0.5, 2.0), 0.0, 1.0, 0.0, 1.0, 0.001, coast_angle=0.6)
    assert u_coast == pytest.approx(-(0.2 / 0.09 + 2 * 0.5 / 0.3), rel=1e-12)  # the centering alone
    u_pump, _ = swing_input(LAW, (0.2, 0.5, 0.7, 2.0), 0.0, 1.0, 0.0, 1.0, 0.001, coast_angle=0.6)
    assert u_pump == pytest.approx(u_coast + 10.0 * 0.001, rel=1e-12)


@pytest.mark.parametrize("key", ["adapt", "band", "coast"])
def test_a_negative_key_is_refused_where_it_is_written(tmp_path, key):
    text = (ROOT / "examples" / "furuta_qube_swing_up.yaml").read_text()
    assert "  swing_up: {}" in text
    path = tmp_path / "qube.yaml"
    path.write_text(text.replace("  swing_up: {}", f"  swing_up: {{{key}: -1}}", 1))
    with pytest.raises(ModelError) as err:
        load_model(str(path))
    line = next(i for i, s in enumerate(path.read_text().splitlines(), 1) if "swing_up:" in s)
    assert key in str(err.value) and f"qube.yaml:{line}:" in str(err.value)


def test_the_keys_are_proposed_and_can_be_set(tmp_path):
    text = (ROOT / "examples" / "furuta_qube_swing_up.yaml").read_text()
    path = tmp_path / "qube.yaml"
    path.write_text(text.replace("  swing_up: {}", "  swing_up: {adapt: 0, band: 0.002, coast: 1.5}", 1))
    law = swing_up_law(load_model(str(path)))
    assert (law.adapt, law.band, law.coast) == (0.0, 0.002, 1.5)
    assert not any(p.split(":")[0] in ("adapt", "band", "coast") for p in law.proposed)
    proposed = swing_up_law(load_model(str(ROOT / "examples" / "furuta_qube_swing_up.yaml")))
    assert proposed.adapt > 0 and proposed.band == pytest.approx(0.25 * abs(proposed.hanging_energy))
    assert {p.split(":")[0] for p in proposed.proposed} >= {"adapt", "band", "coast"}


@pytest.mark.slow
@pytest.mark.skipif(not compiler_available(), reason="no C compiler")
def test_every_backend_carries_the_adapted_target():
    """The QUBE on two ±20 % draws, one where the target rises and one where it falls: the C (its state read from its
    struct), the CasADi graph and the generated Python module, fed the Python supervisor's states,
    give its u to 1e-12, its modes and flags, and its shift at every sample."""
    pytest.importorskip("casadi")
    from ibismc_sym.controllers.supervisor_casadi import CasadiSupervisor
    s = synthesize(load_model(str(ROOT / "examples" / "furuta_qube_swing_up.yaml")))
    law = swing_up_law(s.model)
    region = HandOverRegion(enter=ENTER, leave=(2.85, 18.89006062056405, 0.6, 8.515245723576685))
    rng = np.random.default_rng(0)
    names = ("Jr", "Lr", "mp", "lp", "Jp", "Dr", "Dp", "kt", "km", "Rm")
    draws = [{n: s.model.parameters[n] * (1 + rng.uniform(-0.2, 0.2)) for n in names} for _ in range(2)]
    name = s.model.name
    balance = module_from_source(render_all(s, casadi=False)[f"{name}.py"].decode(), name)
    texts = render_supervisor(s, law, region.enter, region.leave)
    generated = module_from_source(texts[f"{name}_supervisor.py"], f"{name}_supervisor_adapt")
    ref_fn = conditions.reference_function(s)
    h = s.model.simulation.controller_period
    # draw 1: the target rises, then the catch; draw 0: it falls at three too fast passes, then the catch
    for index, direction in ((1, 1.0), (0, -1.0)):
        shifts: list[float] = []
        run = swing_up_run(s, _Recording(build_supervisor(s, region, "ibismc", "c", law), shifts), duration=5.0,
                           plant=Plant(s, params=draws[index], with_disturbance=False))
        assert np.sum(np.diff(shifts) * direction > 0) >= 1 and np.any(run.mode == 1)
        c, cas = CSupervisor(s, law, region), CasadiSupervisor(s, law, region)
        gen = generated.Supervisor(balance.Controller())
        for k, (q, t) in enumerate(zip(run.q, run.t)):
            u = c.step(q, ref_fn(t), h), cas.step(q, ref_fn(t), h), gen.step(q, ref_fn(t), h)
            assert max(abs(v - run.u[k]) for v in u) <= 1e-12, k
            assert (c.mode, cas.mode, gen.mode) == (run.mode[k],) * 3 and c.flags == run.flags[k] == gen.flags
            assert abs(c.adaptation[0] - shifts[k]) <= 1e-12 and abs(cas.adapt_state[0] - shifts[k]) <= 1e-12
            assert abs(gen.shift - shifts[k]) <= 1e-12
            assert c.adaptation[1:] == tuple(cas.adapt_state[1:]) == (gen.rate_sign, gen.armed)


class _Recording:
    """The Python supervisor, its shift recorded after each step."""

    def __init__(self, sup, shifts):
        self._sup, self._shifts = sup, shifts

    def __getattr__(self, name):
        return getattr(self._sup, name)

    def step(self, q, ref, dt):
        u = self._sup.step(q, ref, dt)
        self._shifts.append(self._sup.adaptation.shift)
        return u

    def reset(self, q, ref=None):
        return self._sup.reset(q, ref)


@pytest.mark.skipif(not compiler_available(), reason="no C compiler")
def test_the_c_step_stays_finite_with_broken_adaptation_parameters(examples):
    s = examples("cart_pendulum_swing_up")
    law = swing_up_law(s.model)
    region = HandOverRegion(enter=(0.315, 0.63, 0.21, 1.05), leave=(1.26, 4.93, 0.64, 6.79))
    c = CSupervisor(s, law, region)
    flat = interface.supervisor_flat_names()
    values = ctypes.cast(c._sup_params, ctypes.POINTER(ctypes.c_double))
    rng = np.random.default_rng(3)
    for _ in range(2000):
        for key in ("adapt", "band", "coast"):
            values[flat.index(key)] = float(rng.choice([math.nan, math.inf, -math.inf, -1.0, 0.0, 1e308, 2.0]))
        q = [float(rng.normal(0, 2)) for _ in range(4)]
        u = c.raw_step(q, None, 1e-3)
        assert math.isfinite(u) and abs(u) <= law.limit + 1e-9 and c.mode in (0, 1), q

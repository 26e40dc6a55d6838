"""design.swing_up: the section, the pendulum's energy, the pumping law, the hand-over rule and region."""

import math
from pathlib import Path

import numpy as np
import pytest
import sympy

from ibismc_sym.analysis.handover import build_supervisor, handover_region
from ibismc_sym.controllers.supervisor import (
    BALANCE,
    FLAG_FELL_BACK,
    FLAG_HANDED_OVER,
    SWING,
    HandOverRegion,
    Supervisor,
    SwingLaw,
    supervisor_step,
    swing_input,
    wrap,
)
from ibismc_sym.core.errors import ModelError
from ibismc_sym.model.loading import load_model
from ibismc_sym.simulation.swing_up_run import swing_up_run
from ibismc_sym.synthesis.stages import synthesize
from ibismc_sym.synthesis.swing_up import swing_up_law

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "cart_pendulum_swing_up.yaml"


@pytest.fixture(scope="module")
def model():
    return load_model(str(EXAMPLE))


@pytest.fixture(scope="module")
def synthesis(model):
    return synthesize(model)


def test_energy_is_the_hand_derivation(model):
    """A rod of mass m, half-length l on a cart: E = (1/2)(4/3 m l^2) dtheta^2 + m g l (cos theta - 1)."""
    law = swing_up_law(model)
    p = model.parameters
    th, dth = model.symbol("theta"), model.symbol("dtheta")
    hand = sympy.Rational(1, 2) * (sympy.Rational(4, 3) * p["m"] * p["l"] ** 2) * dth ** 2 \
        + p["m"] * p["g"] * p["l"] * (sympy.cos(th) - 1)
    assert law.pendulum == "theta" and law.driven == "x"
    rng = np.random.default_rng(1)
    E = sympy.lambdify(model.state_symbols, law.energy)
    H = sympy.lambdify((th, dth), hand)
    for q in rng.uniform(-4, 4, size=(20, 4)):
        assert E(*q) == pytest.approx(H(q[2], q[3]), rel=1e-12, abs=1e-12)
    assert law.hanging_energy == pytest.approx(-2 * p["m"] * p["g"] * p["l"], rel=1e-12)


def test_the_law_pumps_energy(model, synthesis):
    """dE/dt, from the model's own equations by finite differences along the plant, has the sign of
    E0 - E where the law is not centering (the cart at rest at 0): the energy goes toward E0; and the
    law's input map u = c + s a gives the cart the acceleration a the law asks for."""
    from ibismc_sym.simulation.plant import Plant
    law = swing_up_law(model)
    E, b, c, s = law.functions(model)
    numbers = SwingLaw(law.gain, law.target, law.limit, law.centering, law.pump, 0)
    plant = Plant(synthesis, with_disturbance=False)
    rng = np.random.default_rng(2)
    checked = 0
    for _ in range(40):
        q = [0.0, 0.0, rng.uniform(-3, 3), rng.uniform(-4, 4)]
        if abs(q[3] * math.cos(q[2])) < 0.2:
            continue
        u, clamped = swing_input(numbers, q, E(*q), b(*q), c(*q), s(*q))
        h = 1e-5
        nxt = plant.period(q, u, 0.0, h)
        E_next = E(*nxt)
        E_free = E(*plant.period(q, c(*q), 0.0, h))  # u = c: the cart not accelerated
        # the acceleration's share of dE/dt: toward E0
        assert (E_next - E_free) * (law.target - E(*q)) > 0
        if abs(u) < law.limit:  # the cart's acceleration is the law's pumping term
            pump = min(max(law.gain * (law.target - E(*q)) * (1.0 if b(*q) >= 0 else -1.0), -law.pump), law.pump)
            assert (nxt[1] - q[1]) / h == pytest.approx(pump, rel=1e-3, abs=1e-3)
        checked += 1
    assert checked > 10


def test_equations_form_is_refused(tmp_path):
    text = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
    assert "mechanics:" not in text
    text = text.replace("  switching: sign", "  switching: sign\n  swing_up: {}", 1)
    assert "swing_up" in text
    path = tmp_path / "cart.yaml"
    path.write_text(text)
    with pytest.raises(ModelError) as err:
        load_model(str(path))
    message = str(err.value)
    assert "design.swing_up" in message and "mechanics" in message
    line = next(i for i, s in enumerate(text.splitlines(), 1) if "swing_up" in s)
    assert f"cart.yaml:{line}:" in message


def test_the_mode_rule_has_hysteresis():
    region = HandOverRegion(enter=(1, 1, 0.1, 1), leave=(2, 2, 0.3, 2))
    assert supervisor_step(SWING, (0, 0, 0.2, 0), region, False) == (SWING, 0)  # between: stays swinging
    assert supervisor_step(SWING, (0, 0, 0.05, 0), region, False) == (BALANCE, FLAG_HANDED_OVER)
    assert supervisor_step(BALANCE, (0, 0, 0.2, 0), region, False) == (BALANCE, 0)  # between: stays
    assert supervisor_step(BALANCE, (0, 0, 0.4, 0), region, False) == (SWING, FLAG_FELL_BACK)
    assert supervisor_step(BALANCE, (0, 0, 0.0, 0), region, True) == (SWING, FLAG_FELL_BACK)
    assert wrap(2 * math.pi + 0.1) == pytest.approx(0.1) and wrap(-math.pi) == pytest.approx(math.pi)


class _Recording:
    """A balance controller that records its resets."""

    def __init__(self):
        self.resets, self.u, self.U, self.sigma, self.e, self.x, self.status = [], 0.0, 0.0, 0.0, (0,) * 4, (0,) * 4, 0

    def reset(self, q, ref=None):
        self.resets.append(list(q))
        return 0

    def step(self, q, ref, dt):
        return 0.0


def test_hand_over_resets_the_balance_law_inside_the_enter_box_only(synthesis):
    law = swing_up_law(synthesis.model)
    E, b, c, s = law.functions(synthesis.model)
    region = HandOverRegion(enter=(0.3, 0.6, 0.2, 1.0), leave=(0.6, 1.2, 0.4, 2.0))
    balance = _Recording()
    sup = Supervisor(SwingLaw(law.gain, law.target, law.limit, law.centering, law.pump, 0),
                     lambda *q: (E(*q), b(*q), c(*q), s(*q)), region, balance, 2)
    run = swing_up_run(synthesis, sup, duration=12.0)
    for k in run.hand_overs:
        d = run.q[k]
        assert region.inside(region.enter, d)
    assert len(balance.resets) == len(run.hand_overs)
    assert np.all(np.abs(run.u) <= law.limit + 1e-12)
    # the swing brings the energy from the hanging rest's to near E0
    assert run.energy[0] == pytest.approx(law.hanging_energy)
    assert np.max(run.energy) > 0.1 * law.hanging_energy


def test_region_is_measured_and_leave_contains_enter(synthesis):
    region, evidence = handover_region(synthesis, "lqr")
    assert evidence.attempts[-1][1] == evidence.starts == 81
    assert all(lv >= en for en, lv in zip(region.enter, region.leave))
    sup = build_supervisor(synthesis, region, "lqr", "python")
    assert sup.mode == SWING and sup.pendulum_index == 2


@pytest.mark.slow
def test_from_hanging_it_swings_up_and_settles_with_lqr_balancing(synthesis):
    """The example's swing-up with the LQR as balance controller: one hand-over, inside the measured
    box, no fall-back, settled by the one settling rule, the cart on its track, |u| within the limits."""
    from ibismc_sym.simulation.swing_up_run import swing_up_metrics
    region, _ = handover_region(synthesis, "lqr")
    run = swing_up_run(synthesis, build_supervisor(synthesis, region, "lqr", "auto"), duration=20.0)
    m = swing_up_metrics(synthesis, run, swing_up_law(synthesis.model).target)
    assert m["status"] == "ok" and m["hand_overs"] == 1 and m["fall_backs"] == 0
    assert m["settled_s"] is not None and m["settled_s"] < 20.0
    assert all(region.inside(region.enter, run.q[k]) for k in run.hand_overs)
    assert m["travel"] < 1.5 and m["peak_u"] <= 100.0
    assert abs(run.q[-1, 2]) < 0.04 and run.mode[-1] == BALANCE


@pytest.mark.slow
def test_the_mujoco_cart_pole_swings_up_in_mujocos_own_integration():
    """examples/mujoco/cart_pole.yaml (an import, with its energies) without a swing_up section: the
    law with every number proposed, the IBISMC catching, MuJoCo integrating the MJCF."""
    pytest.importorskip("mujoco")
    from ibismc_sym.model.types import SwingUpSettings
    from ibismc_sym.simulation.mujoco import MujocoPlant
    from ibismc_sym.simulation.swing_up_run import swing_up_in_mujoco, swing_up_metrics
    s = synthesize(load_model(str(ROOT / "examples" / "mujoco" / "cart_pole.yaml")))
    law = swing_up_law(s.model, SwingUpSettings())  # every number proposed
    region, _ = handover_region(s, "ibismc")
    plant = MujocoPlant(ROOT / "examples" / "mujoco" / "cart_pole.xml", "x", "theta")
    run = swing_up_in_mujoco(s, build_supervisor(s, region, "ibismc", "auto", law), plant, duration=16.0)
    m = swing_up_metrics(s, run, law.target)
    assert m["status"] == "ok" and m["hand_overs"] == 1 and m["fall_backs"] == 0
    assert m["settled_s"] is not None and m["travel"] < 2.0
    assert all(region.inside(region.enter, run.q[k]) for k in run.hand_overs)


@pytest.mark.slow
def test_the_rotary_pendulum_mjcf_swings_up_in_mujocos_own_integration():
    """examples/mujoco/furuta_swing_up.yaml, the import of a rotary pendulum's MJCF (the arm about the
    vertical, the pendulum about the arm) with its swing_up section: from hanging at rest, MuJoCo
    integrating the MJCF and its motor, the IBISMC catches inside its measured box and the arm
    stays inside the file's travel."""
    pytest.importorskip("mujoco")
    from ibismc_sym.simulation.mujoco import MujocoPlant
    from ibismc_sym.simulation.swing_up_run import swing_up_in_mujoco, swing_up_metrics
    s = synthesize(load_model(str(ROOT / "examples" / "mujoco" / "furuta_swing_up.yaml")))
    law = swing_up_law(s.model)
    region, evidence = handover_region(s, "ibismc")
    assert evidence.starts == 81 and evidence.attempts[-1][1] == 81
    plant = MujocoPlant(ROOT / "examples" / "mujoco" / "furuta_swing_up.xml", "theta", "alpha")
    run = swing_up_in_mujoco(s, build_supervisor(s, region, "ibismc", "auto", law), plant, duration=10.0)
    m = swing_up_metrics(s, run, law.target)
    assert m["status"] == "ok" and m["hand_overs"] == 1 and m["fall_backs"] == 0
    assert m["settled_s"] is not None and m["settled_s"] < 9.0
    assert m["travel"] < 3.0 and m["peak_u"] <= 10.0
    assert all(region.inside(region.enter, run.q[k]) for k in run.hand_overs)
    assert abs(run.q[-1, 2]) < 0.02


@pytest.mark.slow
def test_the_pipeline_writes_the_supervisor_only_with_the_section(tmp_path):
    import json

    from ibismc_sym.cli import main
    assert main([str(EXAMPLE), "-o", str(tmp_path), "--no-simulate", "-q"]) == 0
    out = tmp_path / "cart_pendulum_swing_up"
    for suffix in ("_supervisor.h", "_supervisor.c", "_supervisor.py"):
        assert (out / f"cart_pendulum_swing_up{suffix}").is_file()
    data = json.loads((out / "swing_up.json").read_text())
    proposed = swing_up_law(load_model(str(EXAMPLE))).gain
    assert data["pendulum"] == "theta" and data["law"]["gain"] == pytest.approx(proposed, rel=1e-8)
    assert "from_hanging" not in data and any(p.startswith("pump:") for p in data["proposed"])
    assert data["region"]["attempts"][-1]["settled"] == 81
    assert all(lv >= en for en, lv in zip(data["region"]["enter"], data["region"]["leave"]))
    assert main([str(ROOT / "examples" / "cart_pendulum.yaml"), "-o", str(tmp_path), "--no-simulate", "-q"]) == 0
    assert not list((tmp_path / "cart_pendulum").glob("*supervisor*"))
    assert not (tmp_path / "cart_pendulum" / "swing_up.json").exists()


QUBE = ROOT / "examples" / "furuta_qube_swing_up.yaml"


def test_the_furuta_law_is_on_the_arms_acceleration_through_the_motor():
    """The QUBE's law: b has the sign of -dalpha cos(alpha) (Astrom and Furuta's sgn(dalpha cos alpha) on the
    arm's acceleration), and the voltage u = c + s a the law maps it to gives the arm that acceleration in the
    model's plant (back-EMF and the pendulum's reaction included), by finite differences."""
    from ibismc_sym.simulation.plant import Plant
    s = synthesize(load_model(str(QUBE)))
    law = swing_up_law(s.model)
    E, b, c, sl = law.functions(s.model)
    plant = Plant(s, with_disturbance=False)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = [rng.uniform(-1, 1), rng.uniform(-5, 5), rng.uniform(-3, 3), rng.uniform(-8, 8)]
        assert math.copysign(1.0, b(*q)) == math.copysign(1.0, -q[3] * math.cos(q[2]))
        a = rng.uniform(-50, 50)
        h = 1e-6
        nxt = plant.period(q, c(*q) + sl(*q) * a, 0.0, h)
        assert (nxt[1] - q[1]) / h == pytest.approx(a, rel=1e-3, abs=1e-2)
    assert law.limit == 10.0 and law.pump > 0 and law.target > 0


@pytest.mark.slow
@pytest.mark.parametrize("balance", ["lqr", "ibismc"])
def test_the_qube_furuta_swings_up_and_settles_within_5_s(balance: str):
    """From hanging at rest at 1 kHz, the QUBE example's proposed swing-up and the LQR, or the IBISMC with
    the file's tuned gains: one hand-over inside the enter box, no fall-back, settled by the one settling
    rule within 5 s, |V| <= 10, the arm on its travel."""
    from ibismc_sym.simulation.swing_up_run import swing_up_metrics
    s = synthesize(load_model(str(QUBE)))
    law = swing_up_law(s.model)
    region, _ = handover_region(s, balance)
    run = swing_up_run(s, build_supervisor(s, region, balance, "c", law), duration=7.0)
    m = swing_up_metrics(s, run, law.target)
    assert m["status"] == "ok" and m["hand_overs"] == 1 and m["fall_backs"] == 0
    assert region.inside(region.enter, run.q[run.hand_overs[0]])
    assert m["settled_s"] is not None and m["settled_s"] <= 5.0
    assert m["peak_u"] <= 10.0 and m["travel"] < 3.0

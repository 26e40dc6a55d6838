"""The CasADi supervisor (codegen.casadi_supervisor): along a whole swing-up run it gives the Python
and the C supervisors' u to 1e-12, and their modes and flags; and the graph's rule on single states."""

import math

import numpy as np
import pytest
from swing_up_support import REGION

pytest.importorskip("casadi")

from ibismc_sym.analysis.handover import build_supervisor  # noqa: E402
from ibismc_sym.codegen.casadi_export import loads  # noqa: E402
from ibismc_sym.codegen.casadi_supervisor import (  # noqa: E402
    SUPERVISOR_FUNCTION,
    serialize_supervisor,
    sup_vector,
    supervisor_function,
)
from ibismc_sym.codegen.law import law_expressions  # noqa: E402
from ibismc_sym.controllers.supervisor import BALANCE  # noqa: E402
from ibismc_sym.controllers.supervisor_c import CSupervisor  # noqa: E402
from ibismc_sym.controllers.supervisor_casadi import CasadiSupervisor  # noqa: E402
from ibismc_sym.core import interface  # noqa: E402
from ibismc_sym.core.cbuild import compiler_available  # noqa: E402
from ibismc_sym.simulation.swing_up_run import swing_up_run  # noqa: E402
from ibismc_sym.synthesis import conditions  # noqa: E402
from ibismc_sym.synthesis.swing_up import swing_up_law  # noqa: E402

F = interface.SupervisorFlag


@pytest.fixture(scope="module")
def synthesis(examples):
    return examples("cart_pendulum_swing_up")


def _call(f, synthesis, law, mode, q, fault=0.0, dt=1e-3, sup=None, chi=(0, 0, 0), z=0.0, adapt=(0.0, 0.0, 0.0)):
    params = [float(v) for v in law_expressions(synthesis).flat_param_defaults]
    out = f(float(mode), fault, q, list(chi), z, [0.0] * 5, dt, params,
            sup if sup is not None else sup_vector(law, REGION.enter, REGION.leave), adapt)
    return int(float(out[0])), int(float(out[1])), float(out[2]), float(out[3])


def _first_push(synthesis, law):
    """u at the hanging rest from the law's own expressions: u = c + s A (the pumping term at its bound)."""
    at = dict(zip(synthesis.model.state_symbols, (0.0, 0.0, math.pi, 0.0)))
    return float(law.input_offset.subs(at)) + float(law.input_slope.subs(at)) * law.pump


def test_the_graph_rule_on_single_states(synthesis):
    law = swing_up_law(synthesis.model)
    f = supervisor_function(synthesis, law)
    # hanging at rest: swinging, the first push (sgn 0 = +1), the pumping term at its bound
    mode, flags, u, energy = _call(f, synthesis, law, 0, [0.0, 0.0, math.pi, 0.0])
    assert mode == interface.SUP_SWING and flags == F.SWING_SATURATED
    assert u == pytest.approx(_first_push(synthesis, law), rel=1e-12)
    assert energy == pytest.approx(law.hanging_energy, rel=1e-12)
    # near the upright: the hand-over, the balance law ran
    mode, flags, u, _ = _call(f, synthesis, law, 0, [0.0, 0.0, 0.05, 0.0])
    assert mode == interface.SUP_BALANCE and flags == F.HANDED_OVER | F.BALANCE_RAN and math.isfinite(u)
    # between the boxes the mode stays; outside the leave box, or on a fault, it falls back
    assert _call(f, synthesis, law, 1, [0.0, 0.0, 0.4, 0.0])[:2] == (BALANCE, F.BALANCE_RAN)
    assert _call(f, synthesis, law, 0, [0.0, 0.0, 0.4, 0.0])[0] == interface.SUP_SWING
    assert _call(f, synthesis, law, 1, [0.0, 0.0, 0.7, 0.0])[:2] == (0, F.FELL_BACK | F.SWING_SATURATED)
    assert _call(f, synthesis, law, 1, [0.0, 0.0, 0.0, 0.0], fault=1.0)[1] & F.FELL_BACK
    # non-finite input or a negative dt: u = 0, swinging, NONFINITE; an angle of 2 pi + 0.05 is wrapped
    for q, dt in (([math.nan, 0, 3, 0], 1e-3), ([0, 0, math.inf, 0], 1e-3), ([0, 0, 3, 0], -1e-3)):
        assert _call(f, synthesis, law, 1, q, dt=dt) == (0, F.NONFINITE, 0.0, 0.0)
    assert _call(f, synthesis, law, 0, [0.0, 0.0, 2 * math.pi + 0.05, 0.0])[0] == BALANCE
    # a broken centering time (0) is a NONFINITE swing, as the C's denominator guard has it
    sup = sup_vector(law, REGION.enter, REGION.leave)
    sup[interface.supervisor_flat_names().index("centering")] = 0.0
    flags, u = _call(f, synthesis, law, 0, [0.1, 0.0, 3.0, 0.0], sup=sup)[1:3]
    assert flags & F.NONFINITE and u == 0.0


def test_serialized_function_loads_by_name(synthesis):
    law = swing_up_law(synthesis.model)
    f = loads(serialize_supervisor(synthesis, law))[SUPERVISOR_FUNCTION]
    u = _call(f, synthesis, law, 0, [0.0, 0.0, math.pi, 0.0])[2]
    assert u == pytest.approx(_first_push(synthesis, law), rel=1e-12)


@pytest.mark.slow
@pytest.mark.skipif(not compiler_available(), reason="no C compiler")
def test_casadi_agrees_with_python_and_c_along_a_swing_up(synthesis):
    """The Python supervisor (balance law in C) swings up and catches; the CasADi and the C
    supervisors, fed its states, give its u to 1e-12 and its modes and flags at every sample."""
    law = swing_up_law(synthesis.model)
    run = swing_up_run(synthesis, build_supervisor(synthesis, REGION, "ibismc", "c", law), duration=16.0)
    assert run.mode[-1] == BALANCE and len(run.hand_overs) == 1
    ref_fn = conditions.reference_function(synthesis)
    h = synthesis.model.simulation.controller_period
    cas, c = CasadiSupervisor(synthesis, law, REGION), CSupervisor(synthesis, law, REGION)
    rows = []
    for q, t in zip(run.q, run.t):
        rows.append((cas.step(q, ref_fn(t), h), cas.mode, cas.flags, cas.energy_value,
                     c.step(q, ref_fn(t), h), c.mode, c.flags))
    u_cas, m_cas, f_cas, e_cas, u_c, m_c, f_c = (np.array(col) for col in zip(*rows))
    assert np.max(np.abs(u_cas - run.u)) <= 1e-12 and np.max(np.abs(u_cas - u_c)) <= 1e-12
    assert m_cas.tolist() == run.mode.tolist() == m_c.tolist()
    assert f_cas.tolist() == run.flags.tolist() == f_c.tolist()
    assert np.max(np.abs(e_cas - run.energy)) <= 1e-12


HOSTILE = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 5e-324, 1e30, 3.0]


def test_finite_under_hostile_inputs(synthesis):
    """Any q, ref, dt, mode and integral state: u and E finite, the mode one of the two, NONFINITE
    with u = 0 where an input is not finite (the C supervisor's contract, on the graph)."""
    law = swing_up_law(synthesis.model)
    f = supervisor_function(synthesis, law)
    params = [float(v) for v in law_expressions(synthesis).flat_param_defaults]
    sup = sup_vector(law, REGION.enter, REGION.leave)
    rng, other = np.random.default_rng(7), np.random.default_rng(8)
    balanced = 0
    for _ in range(400):
        spread = 2.0 if rng.random() < 0.5 else 0.05  # half of them near the upright: the balance law runs
        q = [float(rng.choice(HOSTILE)) if rng.random() < 0.2 else float(rng.normal(0, spread)) for _ in range(4)]
        ref = [float(rng.choice(HOSTILE)) if rng.random() < 0.1 else 0.0 for _ in range(5)]
        dt = float(rng.choice([1e-3, 0.0, -1e-3, math.nan, math.inf, 1e9]))
        mode = float(rng.integers(0, 2))
        chi = [float(rng.choice(HOSTILE)) if rng.random() < 0.3 else 0.0 for _ in range(3)]
        adapt = [float(other.choice(HOSTILE)) if other.random() < 0.3 else 0.0, float(other.integers(-1, 2)),
                 float(other.integers(0, 2))]  # the law's state: any shift, sign and armed
        m, flags, u, energy, _, _, state = (np.asarray(v, dtype=float).ravel() for v in
                                            f(mode, float(rng.integers(0, 2)), q, chi, 0.0, ref, dt, params, sup,
                                              adapt))
        # the shift stays finite, and within the band where the law swung
        assert math.isfinite(state[0]) or not math.isfinite(adapt[0])
        if m[0] == interface.SUP_SWING and int(flags[0]) != F.NONFINITE:
            assert abs(state[0]) <= law.band
        balanced += m[0] == interface.SUP_BALANCE
        assert math.isfinite(u[0]) and math.isfinite(energy[0]) and m[0] in (0.0, 1.0), (q, ref, dt)
        if not all(math.isfinite(v) for v in (*q, ref[0], dt)) or dt < 0:
            assert int(flags[0]) == F.NONFINITE and u[0] == 0.0
        elif m[0] == interface.SUP_SWING:
            assert abs(u[0]) <= law.limit
    assert balanced > 50  # the balance branch was exercised


def test_every_backend_reads_the_one_contract(synthesis):
    """The modes, flags, parameters and output record of core.interface, in the C header, the
    generated Python module, the Python supervisor and the CasADi graph's parameter vector."""
    from ibismc_sym.codegen.pyloader import module_from_source
    from ibismc_sym.codegen.supervisor import render_supervisor
    from ibismc_sym.controllers import supervisor as py
    law = swing_up_law(synthesis.model)
    name, upper = synthesis.model.name, synthesis.model.name.upper()
    files = render_supervisor(synthesis, law, REGION.enter, REGION.leave)
    header = files[f"{name}_supervisor.h"]
    module = module_from_source(files[f"{name}_supervisor.py"], f"{name}_supervisor_contract")
    for flag in interface.SupervisorFlag:
        if flag:
            assert f"#define {upper}_SUP_{flag.name} {int(flag)} " in header
            assert getattr(module, str(flag.name)) == int(flag)
    assert (py.FLAG_BALANCE, py.FLAG_HANDED_OVER, py.FLAG_FELL_BACK, py.FLAG_SWING_SATURATED, py.FLAG_NONFINITE) == (
        F.BALANCE_RAN, F.HANDED_OVER, F.FELL_BACK, F.SWING_SATURATED, F.NONFINITE)
    assert (module.SWING, module.BALANCE, py.SWING, py.BALANCE) == (interface.SUP_SWING, interface.SUP_BALANCE) * 2
    state = header[header.index(f"}} {name}_sup_params;"):header.index(f"}} {name}_sup_state;")]
    members = [line.split()[1].rstrip(";") for line in state.splitlines() if line.startswith("    ")]
    assert members == ["mode", "balance_status", *(n for n, _, _ in interface.SUPERVISOR_ADAPT_STATE), "balance"]
    body = header[header.index("} " + name + "_sup_state;"):header.index(f"}} {name}_sup_output;")]
    assert [line.split()[1].rstrip(";") for line in body.splitlines()[3:]] == [
        n for n, _, _ in interface.SUPERVISOR_OUTPUTS]
    assert list(module.PARAMS) == [f.name for f in interface.SUPERVISOR_PARAM_FIELDS]
    flat = sup_vector(law, REGION.enter, REGION.leave)
    assert len(flat) == supervisor_function(synthesis, law).size1_in(8) == len(interface.supervisor_flat_names())
    assert flat[:5] == [law.gain, law.target, law.limit, law.centering, law.pump] and flat[5:9] == list(REGION.enter)
    assert flat[13:] == [law.adapt, law.band, law.coast] and interface.supervisor_flat_names()[13:] == (
        "adapt", "band", "coast")

"""`ibismc-synth import`: MuJoCo MJCF planar two-joint chains -> `mechanics`-form model files whose
derived accelerations are MuJoCo's own (mj_forward at random states and inputs, to 1e-9)."""

from __future__ import annotations

import re
import sys

import numpy as np
import pytest
import sympy

from ibismc_sym.cli import main
from ibismc_sym.model.loading import load_model_text

CART_POLE = """
<mujoco model="cart_pole">
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"><flag contact="disable"/></option>
  <worldbody>
    <body name="cart">
      <joint name="slider" type="slide" axis="1 0 0" range="-2 2" damping="0.3" armature="0.05"/>
      <geom type="box" size="0.15 0.1 0.05" mass="2.5"/>
      <body name="pole" pos="0 0 0.05">
        <joint name="hinge" type="hinge" axis="0 1 0" damping="0.01"/>
        <geom type="capsule" fromto="0 0 0 0.02 0 0.6" size="0.02" mass="0.3"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor name="push" joint="slider" gear="2.5" ctrllimited="true" ctrlrange="-20 20"/></actuator>
</mujoco>
"""

# a pendulum on a hinge (unactuated) balanced by a wheel on a parallel hinge at its tip (actuated)
INERTIA_WHEEL = """
<mujoco model="wheel_pendulum">
  <option gravity="0 0 -9.81"><flag contact="disable"/></option>
  <worldbody>
    <body name="arm" pos="0 0 1" euler="0 0 0.4">
      <joint name="q1" type="hinge" axis="0 1 0" damping="0.002"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.01" mass="0.2"/>
      <body name="wheel" pos="0 0.02 0.3">
        <joint name="q2" type="hinge" axis="0 1 0" damping="0.0001" armature="1e-5"/>
        <geom type="cylinder" fromto="0 -0.005 0 0 0.005 0" size="0.08" mass="0.15"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor name="torque" joint="q2" ctrllimited="true" ctrlrange="-0.5 0.5"/></actuator>
</mujoco>
"""

# TORA in a horizontal plane: a cart on a spring, an eccentric rotor (gravity along the rotor's axis)
TORA = """
<mujoco model="tora">
  <option gravity="0 0 -9.81"><flag contact="disable"/></option>
  <worldbody>
    <body name="cart">
      <joint name="xc" type="slide" axis="1 0 0" stiffness="186.3" damping="0.33"/>
      <geom type="box" size="0.1 0.1 0.02" mass="1.36"/>
      <body name="rotor">
        <joint name="th" type="hinge" axis="0 0 1"/>
        <geom type="sphere" pos="0.0592 0 0" size="0.01" mass="0.096"/>
      </body>
    </body>
  </worldbody>
  <actuator><general name="tau" joint="th" gainprm="0.8" biastype="affine" biasprm="0 0 -0.01"/></actuator>
</mujoco>
"""

# the same cart-pole with the slide tilted in the x-z plane and a second actuator: named with --actuator
TILTED = CART_POLE.replace('axis="1 0 0"', 'axis="0.8 0 0.6"').replace(
    "</actuator>", '<motor name="spare" joint="hinge"/></actuator>')

PENDUBOT = """
<mujoco model="pendubot">
  <option gravity="0 0 -9.81"><flag contact="disable"/></option>
  <worldbody>
    <body name="link1">
      <joint name="shoulder" type="hinge" axis="0 1 0"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.01" mass="0.2"/>
      <body name="link2" pos="0 0 0.3">
        <joint name="elbow" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.01" mass="0.1"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor name="tau" joint="shoulder"/></actuator>
</mujoco>
"""

MODELS = {"cart_pole": (CART_POLE, {}), "inertia_wheel": (INERTIA_WHEEL, {}), "tora": (TORA, {}),
          "tilted": (TILTED, {"actuator": "push"})}


def _imported(tmp_path, xml: str, **kwargs):
    from ibismc_sym.model.importers.mjcf import import_mjcf
    path = tmp_path / "model.xml"
    path.write_text(xml)
    return path, import_mjcf(path, **kwargs)


def _accelerations(model):
    """(q, dq, u) -> (p1'', p2'') of the loaded model, through U from u."""
    p1, v1, p2, v2 = model.state_symbols
    U = model.symbol(model.transformed_input)
    u = model.symbol(model.physical_input)
    values = model.parameter_values()
    # u = a U + b: U = (u - b)/a
    a = sympy.diff(model.physical_input_expr, U)
    b = model.physical_input_expr.subs(U, 0)
    U_of_u = (u - b) / a
    exprs = [(model.M11 + model.M12 * U_of_u).subs(values), (model.M21 + model.M22 * U_of_u).subs(values)]
    return sympy.lambdify((p1, v1, p2, v2, u), exprs, "numpy")


@pytest.mark.parametrize("which", sorted(MODELS))
def test_derived_accelerations_are_mujocos(tmp_path, which):
    mujoco = pytest.importorskip("mujoco")
    xml, kwargs = MODELS[which]
    path, text = _imported(tmp_path, xml, **kwargs)
    model = load_model_text(text, "imported.yaml")
    assert model.mechanics is not None
    mj = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(mj)
    names = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(2)]
    coordinate = {n: n for n in names}
    roles = [names.index(coordinate[model.unactuated.name]), names.index(coordinate[model.actuated.name])]
    # the coordinates are qpos less the origin's offset, where the file's comments give one (a pole whose
    # centre of mass is off the vertical through its hinge is upright off qpos = 0)
    offsets = {m.group(1): float(m.group(2)) for m in re.finditer(r"(\w+) = its qpos - \(([^)]+)\)", text)}
    offset = np.array([offsets.get(n, 0.0) for n in names])
    actuator = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, kwargs.get("actuator", "")) \
        if kwargs.get("actuator") else 0
    f = _accelerations(model)
    rng = np.random.default_rng(0)
    for _ in range(20):
        qpos = rng.uniform(-1.0, 1.0, 2)
        qvel = rng.uniform(-3.0, 3.0, 2)
        ctrl = rng.uniform(-0.4, 0.4) * (mj.actuator_ctrlrange[actuator, 1] if mj.actuator_ctrllimited[actuator] else 1)
        data.qpos[:], data.qvel[:] = qpos, qvel
        data.ctrl[:] = 0
        data.ctrl[actuator] = ctrl
        mujoco.mj_forward(mj, data)
        q = qpos - offset
        state = (q[roles[0]], qvel[roles[0]], q[roles[1]], qvel[roles[1]], ctrl)
        ours = np.array(f(*state), dtype=float)
        theirs = np.array([data.qacc[roles[0]], data.qacc[roles[1]]])
        assert np.allclose(ours, theirs, rtol=1e-9, atol=1e-9), (which, state, ours, theirs)


def test_roles_limit_domain_and_scenarios(tmp_path):
    pytest.importorskip("mujoco")
    _, text = _imported(tmp_path, CART_POLE)
    model = load_model_text(text)
    # the cart is p1 as in the paper (the pole as p1 is outside the method's class)
    assert (model.unactuated.name, model.actuated.name) == ("slider", "hinge")
    assert model.input_limit == 20.0 and model.domain == {"slider": (-2.0, 2.0)}
    assert model.scenarios is not None and "m_pole" in model.scenarios.uncertainty
    assert "# Written by `ibismc-synth import" in text and "mechanics:" in text and "dynamics:" not in text
    _, text = _imported(tmp_path, INERTIA_WHEEL)
    model = load_model_text(text)
    assert (model.unactuated.name, model.actuated.name) == ("q1", "q2")


def test_cli_import_writes_the_file_and_exit_3_outside_the_class(tmp_path, capsys):
    pytest.importorskip("mujoco")
    xml = tmp_path / "pendubot.xml"
    xml.write_text(PENDUBOT)
    out = tmp_path / "pendubot.yaml"
    assert main(["import", str(xml), "-o", str(out), "-q"]) == 0
    assert load_model_text(out.read_text()).unactuated.name == "shoulder"
    assert main(["import", str(xml), "--actuated", "shoulder", "-o", str(tmp_path / "p2.yaml"), "-q"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    # the forced order's reason first, then why the other order does not hold either
    assert len(err) == 2, err
    assert "mechanics.kinetic: with elbow in the p1 role and shoulder in the p2 role: the input reaches" in err[0]
    assert "with shoulder in the p1 role and elbow in the p2 role: the reference names elbow" in err[1]
    assert not (tmp_path / "p2.yaml").exists()
    assert main(["import", str(xml), "--actuated", "wrist", "-q"]) == 2
    assert "no joint 'wrist'" in capsys.readouterr().err


def test_without_mujoco_import_exits_5_naming_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` raises ImportError
    xml = tmp_path / "m.xml"
    xml.write_text(CART_POLE)
    assert main(["import", str(xml), "-q"]) == 5
    assert "ibismc-sym[mujoco]" in capsys.readouterr().err

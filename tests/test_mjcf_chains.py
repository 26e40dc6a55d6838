"""`ibismc-synth import` beyond the plane: gymnasium's InvertedPendulum as it ships, a QUBE-Servo 2
Furuta pendulum (examples/mujoco/furuta.xml), slide+hinge and hinge+hinge chains with their axes
in arbitrary directions, centres of mass off the axes, products of inertia, armature, damping,
stiffness and gravity compensation.  Each imported file's accelerations are compared with
MuJoCo's own (`mj_forward`'s qacc of the MJCF as it is) over the domain, to 1e-9, and the origin
the import measured the coordinates from with MuJoCo's equilibrium."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.cli import main
from ibismc_sym.core.errors import UsageError
from ibismc_sym.model.loading import load_model_text

ROOT = Path(__file__).resolve().parents[1]
FURUTA = ROOT / "examples" / "mujoco" / "furuta.xml"

# a carriage on a spring along a tilted rail carrying a rod on a hinge whose axis is neither along
# nor across the rail; both bodies turned by Euler angles, centres of mass off the axes, full inertia
SLIDE_HINGE = """
<mujoco model="slide_hinge_3d">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"><flag contact="disable"/></option>
  <worldbody>
    <body name="carriage" pos="0.1 -0.2 0.3" euler="0.3 -0.2 0.5">
      <joint name="s" type="slide" axis="0.6 0.3 -0.2" range="-1 1" stiffness="40" springref="0.05"
             damping="0.4" armature="0.02"/>
      <inertial pos="0.01 0.02 -0.03" mass="1.3" fullinertia="0.03 0.04 0.05 0.004 -0.003 0.002"/>
      <body name="rod" pos="0.05 0.02 0.1" euler="0.1 0.2 -0.4">
        <joint name="h" type="hinge" axis="0.2 1 0.3" pos="0.01 -0.02 0" damping="0.02" stiffness="0.3"
               armature="0.001"/>
        <inertial pos="0.003 -0.004 0.25" mass="0.4" fullinertia="0.009 0.008 0.002 0.0007 -0.0004 0.0005"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor name="push" joint="s" gear="3" ctrllimited="true" ctrlrange="-5 5"/></actuator>
</mujoco>
"""

# a Furuta-like chain at odd angles: a base turning about a tilted axis (with a ref and a spring),
# a link on a second hinge in another direction, anchored off its body's origin, partly
# gravity-compensated, with products of inertia that enter through both hinges
HINGE_HINGE = """
<mujoco model="hinge_hinge_3d">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"><flag contact="disable"/></option>
  <worldbody>
    <body name="base" pos="0 0 0.2" euler="0.2 0.1 0.3">
      <joint name="q1" type="hinge" axis="0.2 -0.3 1" pos="0.01 0 0" damping="0.003" armature="2e-5"
             stiffness="0.05" ref="0.1"/>
      <inertial pos="0.04 0.005 0.01" mass="0.12" fullinertia="8e-5 6e-5 1e-4 3e-6 -2e-6 4e-6"/>
      <body name="link" pos="0.09 0.01 0.02" euler="0.05 -0.1 0.2" gravcomp="0.3">
        <joint name="q2" type="hinge" axis="1 0.4 0.2" pos="0 0.003 -0.002" damping="0.0006" armature="1e-6"
               stiffness="0.002"/>
        <inertial pos="0.004 -0.003 0.07" mass="0.03" fullinertia="4e-5 3.8e-5 3e-6 1e-6 -2e-6 1.5e-6"/>
      </body>
    </body>
  </worldbody>
  <actuator><general name="motor" joint="q1" gainprm="0.005" biastype="affine" biasprm="0 0 -0.0002"
                     ctrllimited="true" ctrlrange="-8 8"/></actuator>
</mujoco>
"""

# a slide and a hinge in one body, a jointless body welded below it: a pendulum on a rotating base
# whose hinge is tangential
TURNTABLE = """
<mujoco model="turntable">
  <option gravity="0 0 -9.81"><flag contact="disable"/></option>
  <worldbody>
    <body name="table">
      <joint name="slide" type="slide" axis="0 0 1" stiffness="200" damping="1"/>
      <joint name="turn" type="hinge" axis="0 0 1" damping="0.01"/>
      <geom type="cylinder" size="0.15 0.01" mass="0.8"/>
      <body name="post" pos="0.1 0 0.02" quat="0.9 0.1 0.2 0.3">
        <geom type="box" size="0.01 0.02 0.03" mass="0.05"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor name="lift" joint="slide" ctrllimited="true" ctrlrange="-20 20"/></actuator>
</mujoco>
"""

CHAINS = {"slide_hinge": SLIDE_HINGE, "hinge_hinge": HINGE_HINGE}


def _gymnasium_pendulum() -> Path:
    pytest.importorskip("mujoco")
    gymnasium = pytest.importorskip("gymnasium")
    path = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "inverted_pendulum.xml"
    assert path.is_file(), path
    return path


def _offsets(text: str) -> dict[str, float]:
    """The model file's word for its origin: `coordinate = its qpos - (offset)` in a coordinate's comment."""
    return {m.group(1): float(m.group(2)) for m in re.finditer(r"# MJCF \w+ joint \w+; (\w+) = its qpos - \(([^)]+)\)",
                                                              text)}


def _accelerations(model):
    """(p1, p1', p2, p2', u) -> (p1'', p2'') of a loaded model, through U from u (as the planar tests')."""
    import sympy
    p1, v1, p2, v2 = model.state_symbols
    U, u = model.symbol(model.transformed_input), model.symbol(model.physical_input)
    values = model.parameter_values()
    a = sympy.diff(model.physical_input_expr, U)
    U_of_u = (u - model.physical_input_expr.subs(U, 0)) / a
    f = sympy.lambdify((p1, v1, p2, v2, u, *values), [model.M11 + model.M12 * U_of_u, model.M21 + model.M22 * U_of_u])
    return lambda *state: f(*state, *values.values())


def _agrees_with_mujoco(path: Path, text: str, count: int = 60, actuator: int = 0) -> float:
    """The largest |ours - MuJoCo's qacc| / (1 + |qacc|) over states inside the domain and the joints'
    ranges, and that the model's origin is MuJoCo's equilibrium."""
    import mujoco
    model = load_model_text(text, "imported.yaml")
    mj = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(mj)
    names = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(2)]
    offsets = _offsets(text)
    joint = {c.name: names.index(c.name) for c in (model.unactuated, model.actuated)}
    offset = {c: offsets.get(c, 0.0) for c in joint}
    # the origin: at rest with the input's force 0 (ctrl 0, the motor's bias is a velocity's), MuJoCo does not move
    for c, j in joint.items():
        data.qpos[j] = offset[c]
    data.qvel[:] = 0
    data.ctrl[:] = 0
    mujoco.mj_forward(mj, data)
    assert np.max(np.abs(data.qacc)) < 1e-9, (data.qacc, offset)
    boxes = {}
    for c, j in joint.items():
        low, high = model.domain.get(c, (-np.pi, np.pi) if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
                                     else (-1.0, 1.0))
        if mj.jnt_limited[j]:  # strictly inside the joint's range: no limit force
            low = max(low, mj.jnt_range[j, 0] - offset[c] + 1e-6)
            high = min(high, mj.jnt_range[j, 1] - offset[c] - 1e-6)
        boxes[c] = (low, high)
    f = _accelerations(model)
    rng = np.random.default_rng(1)
    ctrl = mj.actuator_ctrlrange[actuator] if mj.actuator_ctrllimited[actuator] else (-1.0, 1.0)
    worst = 0.0
    for _ in range(count):
        q = {c: rng.uniform(*boxes[c]) for c in joint}
        v = {c: rng.uniform(-4.0, 4.0) for c in joint}
        u = rng.uniform(*ctrl)
        for c, j in joint.items():
            data.qpos[j], data.qvel[j] = q[c] + offset[c], v[c]
        data.ctrl[:] = 0
        data.ctrl[actuator] = u
        mujoco.mj_forward(mj, data)
        p1, p2 = model.unactuated.name, model.actuated.name
        ours = np.array(f(q[p1], v[p1], q[p2], v[p2], u), dtype=float)
        theirs = np.array([data.qacc[joint[p1]], data.qacc[joint[p2]]])
        assert np.allclose(ours, theirs, rtol=1e-9, atol=1e-9), (q, v, u, ours, theirs)
        worst = max(worst, float(np.max(np.abs(ours - theirs) / (1 + np.abs(theirs)))))
    return worst


def _import(tmp_path: Path, xml: str, **kwargs) -> tuple[Path, str]:
    from ibismc_sym.model.importers.mjcf import import_mjcf
    path = tmp_path / "chain.xml"
    path.write_text(xml)
    return path, import_mjcf(path, **kwargs)


def _unversioned(text: str) -> list[str]:  # the header names the mujoco version it was written with
    return [line for line in text.splitlines() if not line.startswith("# Written by")]


def test_gymnasium_inverted_pendulum_as_it_ships_is_mujocos():
    from ibismc_sym.model.importers.mjcf import import_mjcf
    path = _gymnasium_pendulum()
    text = import_mjcf(path)
    model = load_model_text(text)
    assert (model.unactuated.name, model.actuated.name) == ("slider", "hinge")
    # the pole's centre of mass is 0.5 mm off the vertical through the hinge: upright is at -atan(0.0005/0.3)
    assert _offsets(text)["hinge"] == pytest.approx(-np.arctan2(0.0005, 0.3), abs=1e-12)
    assert "slider" not in _offsets(text)
    # its range (+-90 degrees) reaches where the input no longer reaches the pole: the domain stops inside
    low, high = model.domain["hinge"]
    assert -np.pi / 2 < low < -1.5 and 1.5 < high < np.pi / 2
    assert model.domain["slider"] == (-1.0, 1.0) and model.input_limit == 3.0
    assert _agrees_with_mujoco(path, text, count=100) < 1e-9


def test_furuta_imports_as_shipped_and_is_mujocos():
    pytest.importorskip("mujoco")
    from ibismc_sym.model.importers.mjcf import import_mjcf
    text = import_mjcf(FURUTA)
    assert _unversioned(text) == _unversioned((FURUTA.parent / "furuta.yaml").read_text())
    model = load_model_text(text)
    # the arm is p1 (driven, tracked), the pendulum p2: M12/M22 then depends on the pendulum alone
    assert (model.unactuated.name, model.actuated.name) == ("theta", "alpha")
    assert model.parameters["a_theta"] == 4e-6 and model.parameters["b_theta"] == 0.0015
    assert model.parameters["b_alpha"] == 0.0005 and model.parameters["gear"] == 0.005
    assert {"J_pendulum_xx", "J_pendulum_yy", "J_pendulum_zz", "J_arm", "J_hub"} <= set(model.parameters)
    assert "sin(alpha)**2" in text and "-0.00021*dtheta" in text and not _offsets(text)
    assert _agrees_with_mujoco(FURUTA, text) < 1e-9


@pytest.mark.parametrize("which", sorted(CHAINS))
def test_chains_in_arbitrary_directions_are_mujocos(tmp_path, which):
    pytest.importorskip("mujoco")
    path, text = _import(tmp_path, CHAINS[which])
    model = load_model_text(text)
    assert _agrees_with_mujoco(path, text) < 1e-9
    assert set(_offsets(text)) == {model.unactuated.name, model.actuated.name}  # q = 0 is no equilibrium
    if which == "hinge_hinge":
        # the link is turned by two hinges that are not parallel: its full inertia enters, products too, in
        # the frame of its hinges (1 along q2's axis); turned back to the link's frame it is the MJCF's
        names = [f"J_link_{i}{k}" for i in "123" for k in "123" if i <= k]
        assert set(names) <= set(model.parameters)
        p = model.parameters
        tensor = np.array([[p[f"J_link_{min(i, k)}{max(i, k)}"] for k in "123"] for i in "123"])
        axis = np.array([1, 0.4, 0.2]) / np.linalg.norm([1, 0.4, 0.2])
        written = np.array([[4e-5, 1e-6, -2e-6], [1e-6, 3.8e-5, 1.5e-6], [-2e-6, 1.5e-6, 3e-6]])  # fullinertia
        assert tensor[0, 0] == pytest.approx(axis @ written @ axis, rel=1e-12)
        assert sorted(np.linalg.eigvalsh(tensor)) == pytest.approx(sorted(np.linalg.eigvalsh(written)), rel=1e-12)
        assert (model.unactuated.name, model.actuated.name) == ("q1", "q2")
    else:
        assert {"k_s", "a_s", "b_s", "k_h", "a_h", "b_h", "J_rod", "gear"} <= set(model.parameters)
        assert (model.unactuated.name, model.actuated.name) == ("s", "h")


def test_two_joints_in_one_body(tmp_path):
    pytest.importorskip("mujoco")
    path, text = _import(tmp_path, TURNTABLE)
    assert _agrees_with_mujoco(path, text) < 1e-9
    assert "slide" in _offsets(text)  # the spring's equilibrium under the table's weight


def test_the_import_refuses_to_write_a_model_mujoco_disagrees_with(tmp_path, monkeypatch, capsys):
    pytest.importorskip("mujoco")
    from ibismc_sym.model.importers import chain_energies, mjcf
    original = chain_energies.chain_energies

    def heavier(compiled):  # a wrong kinetic energy: 1 % too much
        chain = original(compiled)
        chain.kinetic = chain.kinetic * 1.01
        return chain

    monkeypatch.setattr(mjcf, "chain_energies", heavier)
    xml = tmp_path / "chain.xml"
    xml.write_text(TURNTABLE)
    out = tmp_path / "chain.yaml"
    assert main(["import", str(xml), "-o", str(out), "-q"]) == 1
    assert "differ from MuJoCo's" in capsys.readouterr().err and not out.exists()


@pytest.mark.parametrize("change, message", [
    ('<equality><joint joint1="s" joint2="h"/></equality></mujoco>', "equality constraints"),
    ('<actuator><position name="hold" joint="h" kp="2"/></actuator></mujoco>', "exerts a force with its ctrl held"),
])
def test_what_the_import_cannot_model_is_refused(tmp_path, capsys, change, message):
    pytest.importorskip("mujoco")
    xml = tmp_path / "chain.xml"
    xml.write_text(SLIDE_HINGE.replace("</mujoco>", change))
    assert main(["import", str(xml), "--actuator", "push", "-o", str(tmp_path / "m.yaml"), "-q"]) == 2
    assert message in capsys.readouterr().err


def test_mujoco_closed_loop_on_the_furuta_and_on_an_offset_origin():
    """MujocoPlant reads and writes the model's coordinates on a 3-D chain: an LQR designed on MuJoCo's
    own linearization (about the model's origin, in the plant's coordinates) holds the Furuta up."""
    mujoco = pytest.importorskip("mujoco")
    from scipy.linalg import solve_continuous_are

    from ibismc_sym.simulation.mujoco import MujocoPlant, run_in_mujoco
    plant = MujocoPlant(FURUTA, "theta", "alpha")
    plant.reset((0.1, -0.2, 0.05, 0.3))
    assert plant.state() == pytest.approx((0.1, -0.2, 0.05, 0.3), abs=1e-15)
    alpha = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_JOINT, "alpha")
    assert plant.data.qpos[alpha] == 0.05
    # MuJoCo's own linearization about the origin (central differences of mj_forward's qacc), with the
    # MJCF's joint order mapped to (p1, p1', p2, p2') by name
    theta = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_JOINT, "theta")
    data = mujoco.MjData(plant.model)

    def flow(x: np.ndarray, u: float) -> np.ndarray:
        data.qpos[theta], data.qvel[theta], data.qpos[alpha], data.qvel[alpha] = x
        data.ctrl[0] = u
        mujoco.mj_forward(plant.model, data)
        return np.array([x[1], data.qacc[theta], x[3], data.qacc[alpha]])

    h = 1e-6
    A = np.column_stack([(flow(h * e, 0.0) - flow(-h * e, 0.0)) / (2 * h) for e in np.eye(4)])
    B = ((flow(np.zeros(4), h) - flow(np.zeros(4), -h)) / (2 * h))[:, None]
    Q, R = np.diag([10.0, 0.1, 10.0, 0.1]), np.array([[0.1]])
    K = np.linalg.solve(R, B.T @ solve_continuous_are(A, B, Q, R))

    class Lqr:
        def reset(self, q, ref=None):
            return 0

        def step(self, q, ref=None, dt=0.0):
            return float(-(K @ np.asarray(q))[0])

    run = run_in_mujoco(plant, Lqr(), (0.2, 0.0, 0.1, 0.0), 5.0)
    assert run.settled, run
    # gymnasium's pendulum: the model's origin is MuJoCo's qpos less the offset, and at rest there
    gym = MujocoPlant(_gymnasium_pendulum(), "slider", "hinge")
    assert gym.offsets[0] == 0 and gym.offsets[1] == pytest.approx(-np.arctan2(0.0005, 0.3), abs=1e-12)
    gym.reset((0, 0, 0, 0))
    assert gym.data.qpos[1] == gym.offsets[1] and np.max(np.abs(gym.data.qacc)) < 1e-9
    with pytest.raises(UsageError, match="no joint the import names 'cart'"):
        MujocoPlant(_gymnasium_pendulum(), "cart", "hinge")


@pytest.mark.slow
def test_gymnasium_inverted_pendulum_synthesizes():
    from ibismc_sym.model.importers.mjcf import import_mjcf
    from ibismc_sym.synthesis.stages import synthesize
    synthesis = synthesize(load_model_text(import_mjcf(_gymnasium_pendulum())))
    assert all(a.status != "fail" for a in synthesis.assumptions), synthesis.assumptions


@pytest.mark.slow
def test_furuta_synthesizes():
    """The QUBE-Servo 2's Furuta imported from its MJCF (motor, damping, the pendulum's own inertia)
    synthesizes within a 15 s symbolic budget, its gains proposed (it took about 60 s of CPU before
    the bounded simplification and the exact zero tests)."""
    pytest.importorskip("mujoco")
    from ibismc_sym.core.budget import symbolic_budget
    from ibismc_sym.model.importers.mjcf import import_mjcf
    from ibismc_sym.synthesis.stages import synthesize
    model = load_model_text(import_mjcf(FURUTA))
    with symbolic_budget(15.0):
        synthesis = synthesize(model)
    assert all(a.status != "fail" for a in synthesis.assumptions) and synthesis.certificate
    assert all(c.holds for c in synthesis.certificate) and synthesis.model.gains_source == "proposed"

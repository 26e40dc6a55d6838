"""Model texts for the synthesis tests: the bundled examples and variants that break one thing."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The model file with the paper's published gains, frozen: tests edit it line by line.
CART = (ROOT / "tests" / "models" / "paper_cart_pendulum.yaml").read_text()
IWP = (ROOT / "examples" / "inertia_wheel_pendulum.yaml").read_text()


def variant(base: str, *replacements: tuple[str, str]) -> str:
    """base with each (old, new) replaced once; fails loudly when old is absent."""
    for old, new in replacements:
        assert old in base, f"{old!r} not in the base model"
        base = base.replace(old, new, 1)
    return base


# A regular (G = 0) plant x'' = g sin(theta), theta'' = U: H1d = g sin x3 factors with
# H12 = sin, which stops being invertible at pi/2.
SINE_PLANT = """\
name: sine_plant
coordinates:
  unactuated: {name: x, velocity: dx}
  actuated: {name: theta, velocity: dtheta}
parameters: {g: 9.81}
dynamics: {M11: g*sin(theta), M12: 0, M21: 0, M22: 1}
input: {transformed: U, physical: u, u: U}
domain: {theta: [-1, 1]}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 1, kappa4: 1, kappa5: 0.1}
"""

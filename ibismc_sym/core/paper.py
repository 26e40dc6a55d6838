"""The paper the method comes from, and its benchmark as published.

Ullah, Khan, Mehmood and Akmeliawati, "Integral backstepping integral sliding mode
control of underactuated nonlinear electromechanical systems". Its section 4.3 simulates a
cart with an inverted rod pendulum; Table 1 compares the IBISMC with a second-order sliding
mode controller (SOSMC, Riachy et al. 2008) on it.

Every value is the paper's, as printed, so that the reports can set ours beside it; nothing
here is derived. Where the printed value is known to be wrong or incomplete the comment says
so: the start angle is in degrees, eta1..eta4 are not published, and Table 1's cart IBISMC
undershoot is garbled.
"""

from __future__ import annotations

__all__ = ["AUTHORS", "TITLE", "PARAMETERS", "PUBLISHED_KAPPAS", "UNPUBLISHED_ETA", "PUBLISHED_GAINS",
           "START", "START_ANGLE_DEG", "REFERENCE", "DISTURBANCE", "TABLE1", "TABLE1_NAMES",
           "TABLE1_COLUMNS", "IBISMC_SETTLING_S", "SOSMC_SETTLING_S"]

import math
from typing import Mapping

AUTHORS: tuple[str, ...] = ("Ullah", "Khan", "Mehmood", "Akmeliawati")
TITLE = "Integral backstepping integral sliding mode control of underactuated nonlinear electromechanical systems"

# Section 4.3: rod mass m (kg), cart mass M (kg), length l (m), gravity g (m/s^2).
PARAMETERS: Mapping[str, float] = {"m": 0.23, "M": 2.5, "l": 0.36, "g": 9.81}

# The published design gains, kappa1..kappa5.
PUBLISHED_KAPPAS: Mapping[str, float] = {"kappa1": 5.65, "kappa2": 2.65, "kappa3": 4.35, "kappa4": 2.09,
                                         "kappa5": 0.003}
# The paper gives no eta1..eta4; the report runs the published kappas with this for each.
UNPUBLISHED_ETA = 0.05
PUBLISHED_GAINS: Mapping[str, float] = {**PUBLISHED_KAPPAS,
                                        **{f"eta{i}": UNPUBLISHED_ETA for i in range(1, 5)}}

# The start (x, x', theta, theta') = (0.2 m, 0, 45, 0): the angle is printed without a unit
# and is in degrees (Table 1's pendulum overshoot is 0.8 rad written in degrees).
START_ANGLE_DEG = 45.0
START: Mapping[str, float] = {"x": 0.2, "dx": 0.0, "theta": math.radians(START_ANGLE_DEG), "dtheta": 0.0}
REFERENCE = 0.0  # for the cart position
# The matched perturbation, added to theta'', in the regular-form state x1..x4.
DISTURBANCE = "x1 + 3*sin(x3)"

# Table 1, metric -> one value per column of TABLE1_COLUMNS, as printed. Overshoot and
# undershoot are the signal's largest and smallest values (m for the cart, degrees for the
# pendulum).
TABLE1_COLUMNS = ("cart SOSMC", "cart IBISMC", "pendulum SOSMC", "pendulum IBISMC")
TABLE1: Mapping[str, tuple[float | str, ...]] = {
    "rise_time": (0.1663, 2.7753, 0.1283, 0.1813),
    "settling_time": (8.752, 3.1214, 2.5847, 2.0427),
    "peak_time": (0.5192, 0.5630, 0.5291, 0.0),
    "overshoot": (0.6159, 0.5477, 45.8366, 45.8366),
    "undershoot": (-0.952, "-0.56e5 (garbled)", -49.96, -17.09),
}
# The rows' names, saying what the printed numbers are: the "overshoot" and "undershoot" are not
# percentages but the signal's extreme values, and the "peak time" is the time of the largest.
TABLE1_NAMES: Mapping[str, str] = {"rise_time": "rise time (s)", "settling_time": "settling time (s)",
                                   "peak_time": "\"peak time\": time of the largest value (s)",
                                   "overshoot": "\"peak overshoot\": largest value (m, deg)",
                                   "undershoot": "\"peak undershoot\": smallest value (m, deg)"}

# Table 1's settling times by coordinate: what the tuned IBISMC has to meet or beat.
# (the settling times are numbers; only the undershoot row holds a garbled text)
IBISMC_SETTLING_S: Mapping[str, float] = {"cart": TABLE1["settling_time"][1], "pendulum": TABLE1["settling_time"][3]}  # type: ignore[dict-item]  # noqa: E501
SOSMC_SETTLING_S: Mapping[str, float] = {"cart": TABLE1["settling_time"][0], "pendulum": TABLE1["settling_time"][2]}  # type: ignore[dict-item]  # noqa: E501

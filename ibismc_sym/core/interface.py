"""The controller's interface, defined once.

What a generated controller *is*, for every backend: the outputs of the raw law
and their order, the layout of the parameter set, the integrator state, the
output record of one step, and the status bits with their meanings.  The C and
Python templates, the C loader, the CasADi adapter, the simulators and the tuner
all read these tables; none of them spells an index, a member or a bit itself.

What one step does (input checks, the singular case, saturation, frozen
integrators, clamping) exists only in the generated code (templates/); the
tables here are its vocabulary.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Sequence

__all__ = [
    "LawOutput", "LAW_OUTPUTS", "N_LAW", "law_index", "Field", "TUNING_FIELDS", "STATE_FIELDS",
    "OUTPUT_FIELDS", "Status", "STATUS_DOC", "STATUS_SHORT", "STATUS_MEMBERS", "INFORMATIONAL_STATUS",
    "describe_status", "is_fault",
    "SINGULAR_LAWS", "DEFAULT_SINGULAR_LAW", "param_fields", "flat_param_names", "N_Q", "N_REF", "N_CHI",
    "estimator_param_fields", "estimator_state_fields", "estimator_member_is_array", "param_assignments",
    "SUP_SWING", "SUP_BALANCE", "SupervisorFlag", "SUPERVISOR_FLAG_DOC", "SUPERVISOR_PARAM_FIELDS",
    "SUPERVISOR_OUTPUTS", "SUPERVISOR_ADAPT_STATE", "supervisor_flat_names",
]

N_Q = 4  # q = (p1, p1', p2, p2')
N_REF = 5  # ref = (r, r', r'', r''', r'''')
N_CHI = 3  # chi1..chi3


@dataclass(frozen=True)
class LawOutput:
    """One entry of the raw law's output vector y (C `<name>_law`, Python `law_scalar`).

    Parameters
    ----------
    name : str
        Python name of the value, as in the generated module's `OUTPUTS`.
    macro : str
        Suffix of the C index macro `<NAME>_Y_<macro>`.
    doc : str
        What the value is, for the header and the documentation.
    """

    name: str
    macro: str
    doc: str


LAW_OUTPUTS: tuple[LawOutput, ...] = (
    LawOutput("x1", "X1", "x1 = p1 - G(p2)"), LawOutput("x2", "X2", "x2 = x1'"),
    LawOutput("x3", "X3", "x3 = p2"), LawOutput("x4", "X4", "x4 = p2'"),
    LawOutput("e1", "E1", "e1 = x1 - r"), LawOutput("e2", "E2", "e2 = x2 - x2*"),
    LawOutput("e3", "E3", "e3, the third error"), LawOutput("e4", "E4", "e4 = x4 - x4*"),
    LawOutput("sigma", "SIGMA", "sigma = e4 + z"), LawOutput("b", "B", "b, coefficient of U in sigma'"),
    LawOutput("U", "U_TRANSFORMED", "U, the law (transformed input)"),
    LawOutput("u", "U_PHYSICAL", "u, physical input (not saturated)"),
    LawOutput("chi1_dot", "CHI1_DOT", "chi1' = e1"), LawOutput("chi2_dot", "CHI2_DOT", "chi2' = e2"),
    LawOutput("chi3_dot", "CHI3_DOT", "chi3' = e3"), LawOutput("z_dot", "Z_DOT", "z' = eta4 e4"),
)
N_LAW = len(LAW_OUTPUTS)
_LAW_INDEX = {o.name: i for i, o in enumerate(LAW_OUTPUTS)}


def law_index(name: str) -> int:
    """Index of a law output in y.

    Parameters
    ----------
    name : str
        The output's name (`LawOutput.name`), e.g. ``"b"``.

    Returns
    -------
    int
        Its position in the raw law's output vector.
    """
    return _LAW_INDEX[name]


@dataclass(frozen=True)
class Field:
    """A member of one of the C structs (and the matching Python attribute).

    Parameters
    ----------
    name : str
        Member name.
    length : int
        1 for a scalar, else the array length.
    doc : str
        Comment in the header.
    """

    name: str
    length: int
    doc: str

    def flat_names(self) -> tuple[str, ...]:
        """The member's entries as flat names: ``kappa1..kappa5`` for an array, else the name."""
        return (self.name,) if self.length == 1 else tuple(f"{self.name}{i}" for i in range(1, self.length + 1))


# After the model parameters, in this order, in <name>_params and every flat parameter vector.
TUNING_FIELDS: tuple[Field, ...] = (
    Field("kappa", 5, "kappa1..kappa5"),
    Field("eta", 4, "eta1..eta4"),
    Field("u_limit", 1, "|u| bound; <= 0 means none"),
    Field("b_min", 1, "|b| below this is singular"),
    Field("state_limit", 1, "bound of |chi_i| and |z|"),
    Field("lqr_k", 4, "u = -lqr_k (q - q_ref) while singular (design.singular lqr)"),
)
STATE_FIELDS: tuple[Field, ...] = (Field("chi", N_CHI, "chi1..chi3"), Field("z", 1, "integral sliding state"))
# <name>_output, then `int status`.
OUTPUT_FIELDS: tuple[Field, ...] = (
    Field("u", 1, "physical input, saturated"),
    Field("U", 1, "transformed input (eq. 2)"),
    Field("sigma", 1, "sliding variable"),
    Field("e", 4, "e1..e4"),
    Field("x", 4, "regular-form state"),
    Field("b", 1, "coefficient of U in sigma'"),
)


def param_fields(model_parameters: Sequence[str]) -> tuple[Field, ...]:
    """The members of `<name>_params` in order: the model parameters, then `TUNING_FIELDS`.

    Parameters
    ----------
    model_parameters : sequence of str
        The model file's parameter names, in file order.

    Returns
    -------
    tuple of Field
    """
    return (*(Field(n, 1, "model parameter") for n in model_parameters), *TUNING_FIELDS)


def flat_param_names(model_parameters: Sequence[str]) -> tuple[str, ...]:
    """The flat parameter vector's names, in struct order (``m, ..., kappa1, ..., state_limit``).

    Parameters
    ----------
    model_parameters : sequence of str
        The model file's parameter names, in file order.

    Returns
    -------
    tuple of str
    """
    return tuple(n for f in param_fields(model_parameters) for n in f.flat_names())


def param_assignments(fields: Sequence[Field]) -> list[tuple[str, int]]:
    """How a flat parameter vector fills a params struct: (member lvalue, index in the vector), in
    struct order (``kappa[2]`` for an array's entry).

    Parameters
    ----------
    fields : sequence of Field

    Returns
    -------
    list of (str, int)
    """
    out, i = [], 0
    for f in fields:
        for j in range(f.length):
            out.append((f"{f.name}[{j}]" if f.length > 1 else f.name, i))
            i += 1
    return out


def estimator_param_fields(kind: str, n_y: int) -> tuple[Field, ...]:
    """The members of `<name>_estimator_params` for an estimator kind with n_y measured signals.

    Parameters
    ----------
    kind : str
        ibismc_sym.model.sensors.ESTIMATORS.
    n_y : int

    Returns
    -------
    tuple of Field
    """
    own = {
        "filtered_difference": (Field("tau", 1, "the filter's time constant, s"),),
        "levant": (Field("lambda0", 1, "the differentiator's gain on sign(e)"),
                   Field("lambda1", 1, "the differentiator's gain on |e|^(1/2) sign(e)"),
                   Field("L", 2, "bound of |p1''| and |p2''|")),
        "kalman": (Field("Ad", 16, "e^(A h), row major"), Field("Bd", 4, "integral of e^(A s) ds B"),
                   Field("M", 4 * n_y, "the correction gain, row major (4 x n_y)")),
    }
    own["luenberger"] = own["kalman"]
    return (*own[kind], Field("stale_limit", 1, "samples in a row without a fresh measurement before "
                                                "MEASUREMENT_LOST"))


def estimator_state_fields(kind: str, n_y: int, delay: int) -> tuple[Field, ...]:
    """The members of `<name>_estimator_state` (every one a real), for an estimator kind.

    Parameters
    ----------
    kind : str
    n_y : int
        Measured signals.
    delay : int
        Samples of measurement delay (the observers keep the inputs of the last delay + 1 periods).

    Returns
    -------
    tuple of Field
    """
    own = {
        "filtered_difference": (Field("y_last", n_y, "the last fresh measurement"),
                                Field("v", 2, "the velocity estimates")),
        "levant": (Field("y_last", n_y, "the last fresh measurement"), Field("z0", 2, "the positions' estimates"),
                   Field("z1", 2, "the velocities' estimates")),
        "kalman": (Field("e", 4, "the estimate of the delayed state"),
                   Field("u_hist", delay + 1, "the inputs of the last periods, oldest first")),
    }
    own["luenberger"] = own["kalman"]
    return (*own[kind], Field("u_last", 1, "the input applied over the last period"),
            Field("stale", 1, "samples in a row without a fresh measurement"),
            Field("started", 1, "1 once a fresh, finite measurement started the estimate"))


def estimator_member_is_array(f: Field) -> bool:
    """Whether an estimator struct member is a C array (also where one entry is enough: the delay's
    input buffer, the last measurement and the gain keep their shape for every n_y and delay).

    Parameters
    ----------
    f : Field

    Returns
    -------
    bool
    """
    return f.length > 1 or f.name in ("u_hist", "y_last", "M")


class Status(enum.IntFlag):
    """The status bit set of `<name>_init` and `<name>_step` (0: ok)."""

    OK = 0
    NONFINITE_INPUT = 1
    OUT_OF_DOMAIN = 2
    SINGULAR = 4
    SATURATED = 8
    STATE_LIMIT = 16
    BAD_PARAMS = 32
    NULL_ARGUMENT = 64
    B_FLOORED = 128
    FALLBACK = 256
    MEASUREMENT_STALE = 512
    MEASUREMENT_LOST = 1024


STATUS_DOC: dict[Status, str] = {
    Status.NONFINITE_INPUT: "q, ref, dt or the state is NaN/Inf (or dt < 0): u = 0, the state is left unchanged",
    Status.OUT_OF_DOMAIN: "q is outside the validity domain of the synthesis; the law is still applied "
                          "when it is finite",
    Status.SINGULAR: "|b| < b_min, or a value of the law is not finite: u = U = 0, the integrators are "
                     "not advanced",
    Status.SATURATED: "|u| > u_limit (u_limit > 0): u is clamped to +-u_limit and the integrators are "
                      "frozen for this step (no windup)",
    Status.STATE_LIMIT: "an integrator reached +-state_limit and was clamped",
    Status.BAD_PARAMS: "a parameter is not finite, or b_min < 0, or state_limit <= 0",
    Status.NULL_ARGUMENT: "s, p, q or out is NULL",
    Status.B_FLOORED: "design.singular floor: |b| < b_min, the law used b_min with the sign of b "
                      "(+b_min for b = 0) in place of b; the integrators advanced as usual",
    Status.FALLBACK: "design.singular lqr: |b| < b_min or a value of the law is not finite, "
                     "u = -lqr_k (q - q_ref) with q_ref = (r, r', 0, 0), clamped to +-u_limit, U = 0, "
                     "the integrators are not advanced",
    Status.MEASUREMENT_STALE: "the estimator had no fresh, finite measurement this sample: the state is "
                              "its prediction",
    Status.MEASUREMENT_LOST: "more than stale_limit samples in a row without a fresh, finite measurement",
}
# Short meanings, for messages and reports.
STATUS_SHORT: dict[Status, str] = {
    Status.NONFINITE_INPUT: "non-finite input or result", Status.OUT_OF_DOMAIN: "state out of the domain",
    Status.SINGULAR: "singular law (|b| below b_min, or a non-finite value)", Status.SATURATED: "saturated",
    Status.STATE_LIMIT: "integrator state limit", Status.BAD_PARAMS: "bad parameters",
    Status.NULL_ARGUMENT: "NULL argument", Status.B_FLOORED: "b floored at b_min",
    Status.FALLBACK: "LQR fallback while singular", Status.MEASUREMENT_STALE: "stale measurement",
    Status.MEASUREMENT_LOST: "measurement lost",
}
# Every member, OK included (iterating a Flag class skips 0 on Python >= 3.11).
STATUS_MEMBERS: tuple[Status, ...] = tuple(Status.__members__.values())
# Bits that describe a working step; any other bit is a fault (a simulation run ends on it).
INFORMATIONAL_STATUS = Status.SATURATED | Status.B_FLOORED | Status.FALLBACK | Status.MEASUREMENT_STALE
# What a controller does where the law is singular (|b| < b_min): model key `design.singular`.
SINGULAR_LAWS = ("zero", "floor", "lqr")
# The default: floor and lqr settle equally often (region of attraction and Monte Carlo of
# `ibismc-synth robustness --quick`, cart-pendulum and TORA), both more than zero; floor is the simpler.
DEFAULT_SINGULAR_LAW = "floor"


def describe_status(status: int) -> str:
    """The meanings of the bits set in a status, comma separated ("ok" for 0).

    Parameters
    ----------
    status : int
        A status bit set.

    Returns
    -------
    str
    """
    names = [STATUS_SHORT[bit] for bit in STATUS_MEMBERS if bit and int(status) & bit]
    return ", ".join(names) if names else "ok"


def is_fault(status: int) -> bool:
    """Whether a status has a bit other than the informational ones.

    Parameters
    ----------
    status : int
        A status bit set.

    Returns
    -------
    bool
    """
    return bool(int(status) & ~int(INFORMATIONAL_STATUS))


# The swing-up supervisor (docs/swing-up.md): its modes, its own status bits (the balance law's
# Status is unchanged beside them), its parameter set and its output record, for every backend.
SUP_SWING, SUP_BALANCE = 0, 1


class SupervisorFlag(enum.IntFlag):
    """The supervisor's status bits of one sample (`<name>_step_supervised`'s return, `out->flags`)."""

    NONE = 0
    BALANCE_RAN = 1
    HANDED_OVER = 2
    FELL_BACK = 4
    SWING_SATURATED = 8
    NONFINITE = 16


SUPERVISOR_FLAG_DOC: dict[SupervisorFlag, str] = {
    SupervisorFlag.BALANCE_RAN: "the balance law ran this sample",
    SupervisorFlag.HANDED_OVER: "this sample entered the balance mode",
    SupervisorFlag.FELL_BACK: "this sample left the balance mode (left the leave box, or the balance law faulted)",
    SupervisorFlag.SWING_SATURATED: "the swing-up law, or its pumping term, met its bound",
    SupervisorFlag.NONFINITE: "a NULL pointer, or q, ref, dt, E, b, c, s or u not finite: u = 0, swinging",
}
# <name>_sup_params, in this order; also the CasADi supervisor's flat `sup` vector.
SUPERVISOR_PARAM_FIELDS: tuple[Field, ...] = (
    Field("gain", 1, "k, the driven coordinate's acceleration per J"),
    Field("energy", 1, "E0, J"),
    Field("limit", 1, "L, the bound on |u| while swinging"),
    Field("centering", 1, "tau, s"),
    Field("pump", 1, "A, the bound on the pumping acceleration"),
    Field("enter", 4, "half-widths of the hand-over box about (r, 0, 0, 0)"),
    Field("leave", 4, "half-widths of the fall-back box"),
    Field("adapt", 1, "the target's adaptation per half swing (0: E0 throughout)"),
    Field("band", 1, "the adapted target's bound about E0, J"),
    Field("coast", 1, "no pumping with the pendulum within coast x the enter box's angle of the upright"),
)
# The swing-up law's own state in <name>_sup_state (besides the mode and the balance law's), reset by
# <name>_sup_init: name, whether it is a real (else an int), meaning.
SUPERVISOR_ADAPT_STATE: tuple[tuple[str, bool, str], ...] = (
    ("shift", True, "the adapted target's shift from E0, J (0 at init)"),
    ("rate_sign", False, "the pendulum's rate's sign at its last nonzero sample (0: none yet)"),
    ("armed", False, "1 once E reached the target outside the enter box since the last adaptation"),
)
# <name>_sup_output's members in order: name, whether it is a real (else an int), meaning.
SUPERVISOR_OUTPUTS: tuple[tuple[str, bool, str], ...] = (
    ("u", True, "the physical input"), ("energy", True, "E at this sample"),
    ("mode", False, "the mode that ran"), ("flags", False, "a bit set of the supervisor's flags"),
    ("status", False, "the balance law's status (0 while swinging)"),
)


def supervisor_flat_names() -> tuple[str, ...]:
    """The supervisor's flat parameter vector's names (``gain, ..., enter1..enter4, leave1..leave4``).

    Returns
    -------
    tuple of str
    """
    return tuple(n for f in SUPERVISOR_PARAM_FIELDS for n in f.flat_names())

"""Body parameters of the three-segment arm, in SI units, validated on construction."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

from .names import CONVENTIONS, MODELS, PARAMETER_UNITS, UPRIGHT, Convention

# The names and units have one home, arm3.names; UNITS is the parameters' part of it.
UNITS = PARAMETER_UNITS


# The units of a parameter by its kind (the letters before the segment number).
KIND_UNITS = {"L": "m", "z": "m", "m": "kg", "g": "m/s2", "I": "kg.m2", "c": "N.m.s/rad"}


def checks(n: int, points: tuple[str, ...] = ()) -> tuple[tuple[str, str], ...]:
    """The validity rules of an n-segment body with the named points of interest, in the
    order they are checked (the first failure is reported); every model's C and Python
    validation is generated from them."""
    return (
        *(
            rule
            for i in range(1, n + 1)
            for rule in (
                (f"m{i}", "positive"),
                (f"L{i}", "positive"),
                (f"z{i}", "com"),
                (f"I{i}", "nonnegative"),
                (f"c{i}", "nonnegative"),
            )
        ),
        ("g", "nonnegative"),
        *((f"{p}_{k}", "nonnegative") for p in points for k in ("d", "m")),
    )


CHECKS: tuple[tuple[str, str], ...] = checks(3)  # the paper's arm


POINT_UNITS = {"d": "m", "m": "kg"}  # <point>_d, <point>_m of a point of interest


def parameter_unit(name: str) -> str:
    """The FMI unit of parameter ``name`` (L1, z12, g, ..., ball_d, ball_m)."""
    head, _, kind = name.rpartition("_")
    if head and kind in POINT_UNITS:
        return POINT_UNITS[kind]
    return KIND_UNITS[name.rstrip("0123456789")]


def check_value(name: str, rule: str, value: float, *lengths: float) -> str:
    """'' if ``value`` [SI] of field ``name`` obeys ``rule``, else the error message;
    ``lengths`` are L1..LN [m] (the bound of z_i)."""
    unit = parameter_unit(name).replace("m/s2", "m/s^2")
    if rule == "positive" and not value > 0.0:
        return f"{name} must be > 0 {unit}, got {value!r}"
    if rule == "nonnegative" and not value >= 0.0:
        # I and c have compound units; their message has always named only the bound.
        suffix = f" {unit}" if name == "g" or "_" in name else ""
        return f"{name} must be >= 0{suffix}, got {value!r}"
    if rule == "com":
        L = lengths[int(name[1:]) - 1]
        if not 0.0 < value <= L:
            return f"{name} must lie in (0, L{name[1:]}] = (0, {L!r}] m, got {value!r}"
    return ""


def validate_values(values, n: int, points: tuple[str, ...] = ()) -> str:
    """'' if the parameter ``values`` (name -> value) of an n-segment body with the named
    points of interest are valid, else the first error, in the order of ArmParameters:
    finiteness in ``values`` order, then ``checks``."""
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return f"{name} must be a real number, got {value!r}"
        if not math.isfinite(value):
            return f"{name} must be finite, got {value!r}"
    lengths = [float(values[f"L{i}"]) for i in range(1, n + 1)]
    for name, rule in checks(n, points):
        message = check_value(name, rule, float(values[name]), *lengths)
        if message:
            return message
    return ""


@dataclass(frozen=True, slots=True)
class ArmParameters:
    """Parameters of the planar three-segment arm (Al-Zu'be et al., section II.A).

    Segment i runs from its proximal joint to its distal joint; it carries one
    point mass ``m_i`` at distance ``z_i`` from the proximal joint, plus an optional
    moment of inertia ``I_i`` about that mass point (0 gives the paper's point masses).
    Segment 1 hangs from the fixed shoulder joint A at the origin.

    Attributes
    ----------
    L1, L2, L3 : float
        Segment lengths [m] (upper arm, forearm, hand). Paper: 0.36, 0.30, 0.20.
    z1, z2, z3 : float
        Distance from the proximal joint to the segment's mass point [m], in (0, L_i].
        Paper: 0.16, 0.13, 0.10.
    m1, m2, m3 : float
        Point masses [kg]. Paper: 2.07, 1.16, 0.54.
    g : float
        Gravitational acceleration [m/s^2], >= 0. Paper: 9.81.
    I1, I2, I3 : float
        Moment of inertia of segment i about its mass point [kg m^2], >= 0. Default 0.
    c1, c2, c3 : float
        Viscous damping of the shoulder, elbow and wrist [N m s/rad], >= 0, acting on the
        relative joint rates (u1, u2 - u1, u3 - u2). Default 0.
    convention : {"upright", "hanging"}
        ``"upright"`` is the paper's: y_i = +cos(theta_i) and P = +g m y, so theta = 0
        points the arm straight up (an inverted pendulum). ``"hanging"``: y_i = -cos(theta_i),
        so theta = 0 points straight down.

    Raises
    ------
    ValueError
        On construction, naming the offending field, for a non-finite value, m <= 0,
        L <= 0, z outside (0, L], negative g, inertia or damping, or an unknown convention.
    """

    L1: float = 0.36
    L2: float = 0.30
    L3: float = 0.20
    z1: float = 0.16
    z2: float = 0.13
    z3: float = 0.10
    m1: float = 2.07
    m2: float = 1.16
    m3: float = 0.54
    g: float = 9.81
    I1: float = 0.0
    I2: float = 0.0
    I3: float = 0.0
    c1: float = 0.0
    c2: float = 0.0
    c3: float = 0.0
    convention: Convention = UPRIGHT

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "convention":
                continue
            value = getattr(self, f.name)
            # numbers.Real also admits numpy scalars (np.int64, np.float32) from grids.
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{f.name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value!r}")
            # Store plain floats so hashing, equality and the FMU state are type-stable.
            object.__setattr__(self, f.name, float(value))
        for name, rule in CHECKS:
            message = check_value(name, rule, getattr(self, name), self.L1, self.L2, self.L3)
            if message:
                raise ValueError(message)
        if self.convention not in CONVENTIONS:
            raise ValueError(f"convention must be one of {CONVENTIONS}, got {self.convention!r}")

    @property
    def sign(self) -> float:
        """+1 for the upright (paper) convention, -1 for hanging: y_i = sign * cos(theta_i)."""
        return 1.0 if self.convention == UPRIGHT else -1.0

    @property
    def lengths(self) -> tuple[float, float, float]:
        """(L1, L2, L3) [m]."""
        return (self.L1, self.L2, self.L3)

    @property
    def coms(self) -> tuple[float, float, float]:
        """(z1, z2, z3) [m]."""
        return (self.z1, self.z2, self.z3)

    @property
    def masses(self) -> tuple[float, float, float]:
        """(m1, m2, m3) [kg]."""
        return (self.m1, self.m2, self.m3)

    @classmethod
    def from_anthropometry(
        cls,
        height: float,
        mass: float,
        *,
        table=None,
        **overrides: float | str,
    ) -> ArmParameters:
        """The arm of a person of ``height`` [m] and body ``mass`` [kg] from a segment table.

        Default table: D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th
        ed. (2009), Table 4.1 (segment mass / M: 0.028, 0.016, 0.006; centre of mass from the
        proximal end / L: 0.436, 0.430; radius of gyration about the centre of mass / L:
        0.322, 0.303) and Figure 4.1 (L / H = 0.186, 0.146, 0.108); the hand's centre of mass
        (0.3624 L3) and gyration (0.235 L3) are de Leva's (1996) wrist-to-fingertip values,
        because Winter's are of wrist to knuckle II, not of L3 (see ``arm3.anthropometry``,
        docs/anthropometry_sources.md). ``table``: a name of ``arm3.anthropometry.TABLES``
        ("winter", "de_leva_male", "de_leva_female": de Leva 1996, Table 4, whose hand row
        runs from the wrist to the fingertip like L3) or three ``SegmentFractions``. Sets
        L, z, m and I (I_i = m_i (rho_i L_i)^2 about the mass point); ``overrides`` sets any
        other field (``g``, ``c1``, ``convention``) or replaces a table value. Raises
        ValueError naming the field (``height``, ``mass``, ``table``,
        ``table[i].<fraction>`` or an ArmParameters field).
        """
        from .anthropometry import WINTER_2009, segment_values

        unknown = sorted(set(overrides) - {f.name for f in fields(cls)})
        if unknown:
            raise ValueError(f"{unknown[0]} is not an ArmParameters field")
        values = segment_values(height, mass, WINTER_2009 if table is None else table)
        return cls(**{**values, **overrides})

    def replace(self, **changes: float | str) -> ArmParameters:
        """A validated copy with ``changes`` applied (``dataclasses.replace``)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, float | str]:
        """Every field by name; numbers in the SI units of ``UNITS``."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def check_model(model: str) -> str:
    """Return ``model`` if it is ``"corrected"`` or ``"printed"``, else raise ValueError."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    return model

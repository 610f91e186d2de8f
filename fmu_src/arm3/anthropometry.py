"""Body parameters of the arm from a person's height and mass: Winter's or de Leva's table.

Source: D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed. (Wiley,
2009), chapter 4:

- **Table 4.1** (after Dempster, 1955): segment mass / total body mass, centre-of-mass
  location / segment length from the proximal end, radius of gyration about the centre of
  mass / segment length;
- **Figure 4.1** (Winter's credit: Drillis & Contini, 1966; not the paper's reference [5],
  Drillis, Contini & Bluestein 1964): segment lengths / body height H.

=========  ==========  ===========  =====================  ======================
segment    mass / M    length / H   COM / L (proximal)     radius of gyration / L
=========  ==========  ===========  =====================  ======================
upper arm  0.028       0.186        0.436                  0.322
forearm    0.016       0.146        0.430                  0.303
hand       0.006       0.108        0.3624 (*)             0.235 (*)
=========  ==========  ===========  =====================  ======================

(*) of wrist to fingertip, from de Leva (1996); Table 4.1's own hand values, 0.506 and
0.297, are of wrist to knuckle II.

Table 4.1 measures the hand from the wrist axis to knuckle II of the middle finger, Figure
4.1 from the wrist to the fingertip, the model's L3. Winter gives no wrist-to-knuckle length,
so his hand fractions (0.506, 0.297) cannot be applied to L3: doing so (as this module did
before) puts the hand's centre of mass ~40 % too far out and its inertia about the wrist
~80 % too high. ``WINTER_2009``'s hand therefore keeps Winter's mass fraction (0.006) and
length (0.108 H) and takes its centre of mass (0.3624 L3) and radius of gyration (0.235 L3)
from de Leva (1996)'s wrist-to-fingertip hand (WJC-DAC3, males), the one published row
measured on the model's own endpoints. ``WINTER_2009_TABLE_4_1_HAND`` keeps Winter's row as
printed, of its own length. See docs/anthropometry_sources.md.

Each segment becomes the model's point mass m_i = mass fraction * M at z_i = COM fraction
* L_i with the moment of inertia I_i = m_i (rho_i L_i)^2 about it, which reproduces the
segment's mass, first and second moments about its proximal joint exactly.
Standard library only (the FMU bundles arm3).
"""

from __future__ import annotations

import math
import numbers
from typing import NamedTuple


class SegmentFractions(NamedTuple):
    """One row of the segment table: every entry dimensionless."""

    mass: float  # segment mass / body mass M
    length: float  # segment length / body height H
    com: float  # centre of mass from the proximal joint / segment length
    gyration: float  # radius of gyration about the centre of mass / segment length


# de Leva (1996), Table 4 (as transcribed in three public copies that agree, see
# docs/anthropometry_sources.md): upper arm SJC-EJC, forearm EJC-WJC and the alternative hand
# row WJC-DAC3 (wrist joint centre to the tip of the middle finger: the model's own hand, so
# every fraction belongs to the length it is applied to); lengths are the sample's mean
# segment lengths over its mean stature (males 1741 mm, females 1735 mm); the radius of
# gyration is the "transverse" column (the mediolateral axis of sagittal-plane flexion).
DE_LEVA_1996_MALE: tuple[SegmentFractions, SegmentFractions, SegmentFractions] = (
    SegmentFractions(mass=0.0271, length=281.7 / 1741.0, com=0.5772, gyration=0.269),
    SegmentFractions(mass=0.0162, length=268.9 / 1741.0, com=0.4574, gyration=0.265),
    SegmentFractions(mass=0.0061, length=187.9 / 1741.0, com=0.3624, gyration=0.235),
)
DE_LEVA_1996_FEMALE: tuple[SegmentFractions, SegmentFractions, SegmentFractions] = (
    SegmentFractions(mass=0.0255, length=275.1 / 1735.0, com=0.5754, gyration=0.260),
    SegmentFractions(mass=0.0138, length=264.3 / 1735.0, com=0.4559, gyration=0.257),
    SegmentFractions(mass=0.0056, length=170.1 / 1735.0, com=0.3427, gyration=0.208),
)
_DL_HAND = DE_LEVA_1996_MALE[2]  # wrist to middle fingertip
# Winter (2009), Table 4.1 (mass, COM, radius of gyration) and Figure 4.1 (lengths); the
# hand's COM and gyration are of wrist to fingertip, from de Leva (1996) (module docstring).
WINTER_2009: tuple[SegmentFractions, SegmentFractions, SegmentFractions] = (
    SegmentFractions(mass=0.028, length=0.186, com=0.436, gyration=0.322),  # upper arm
    SegmentFractions(mass=0.016, length=0.146, com=0.430, gyration=0.303),  # forearm
    SegmentFractions(mass=0.006, length=0.108, com=_DL_HAND.com, gyration=_DL_HAND.gyration),
)
# Winter's Table 4.1 hand as printed: fractions of wrist to knuckle II (not of L3); length is
# Figure 4.1's wrist-to-fingertip L3 / H, the length it must NOT be applied to.
WINTER_2009_TABLE_4_1_HAND = SegmentFractions(mass=0.006, length=0.108, com=0.506, gyration=0.297)
TABLES = {
    "winter": WINTER_2009,
    "de_leva_male": DE_LEVA_1996_MALE,
    "de_leva_female": DE_LEVA_1996_FEMALE,
}
"""The named segment tables of ``ArmParameters.from_anthropometry(table=...)``. Every
fraction is of the length it is applied to: de Leva's hand row has the model's own endpoints
(wrist to middle fingertip), and Winter's hand borrows that row's centre of mass and gyration
(see the module docstring)."""
WINTER_2009_SOURCE = (
    "D. A. Winter, Biomechanics and Motor Control of Human Movement, 4th ed., Wiley 2009: "
    "Table 4.1 (mass, centre of mass, radius of gyration) and Figure 4.1 (segment lengths); "
    "hand centre of mass and radius of gyration (wrist to fingertip) from P. de Leva, "
    "J Biomech 29(9):1223-1230, 1996, Table 4 (males, WJC-DAC3)"
)


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return float(value)


def segment_values(
    height: float, mass: float, table: tuple[SegmentFractions, ...] | str = WINTER_2009
) -> dict[str, float]:
    """``L1..3`` [m], ``z1..3`` [m], ``m1..3`` [kg], ``I1..3`` [kg m^2] of a person of
    ``height`` [m] and body ``mass`` [kg] from ``table`` (three rows: upper arm, forearm,
    hand; or a name of ``TABLES``). Raises ValueError naming ``height``, ``mass`` or
    ``table``."""
    if isinstance(table, str):
        if table not in TABLES:
            raise ValueError(f"table must be one of {sorted(TABLES)}, got {table!r}")
        table = TABLES[table]
    height = _positive("height", height)
    mass = _positive("mass", mass)
    if len(table) != 3:
        raise ValueError(f"table must have 3 rows (upper arm, forearm, hand), got {len(table)}")
    out: dict[str, float] = {}
    for i, row in enumerate(table, start=1):
        for field in SegmentFractions._fields:
            _positive(f"table[{i - 1}].{field}", getattr(row, field))
        if row.com > 1.0:
            raise ValueError(f"table[{i - 1}].com must be <= 1, got {row.com!r}")
        L = row.length * height
        m = row.mass * mass
        out[f"L{i}"] = L
        out[f"z{i}"] = row.com * L
        out[f"m{i}"] = m
        out[f"I{i}"] = m * (row.gyration * L) ** 2
    return out


class DeLevaSegment(NamedTuple):
    """One row of de Leva (1996), Table 4 (male), with the endpoints it was measured on.

    length [m]: the mean segment length of de Leva's reference male (1.741 m, 73.0 kg)
    between ``origin`` and ``other``; mass: segment mass / body mass; com: centre of mass
    from ``origin`` / length; gyration: radius of gyration about the mediolateral axis
    (motion in the sagittal plane: de Leva's "transverse" column, see ``DE_LEVA_1996``) /
    length; origin_proximal: True if ``origin`` is the segment's proximal joint in the model
    (the trunk is measured from the top, the model hangs it from the hip).
    """

    origin: str
    other: str
    length: float
    mass: float
    com: float
    gyration: float
    origin_proximal: bool


DE_LEVA_1996: dict[str, DeLevaSegment] = {
    # Trunk: suprasternale (SUPR) to the mid hip joint centres (MIDH); the model's trunk runs
    # from the hips (its proximal joint, the fixed point A) up to the shoulders, taken at
    # suprasternale height, so its COM sits at (1 - 0.4486) L from the hips.
    "trunk": DeLevaSegment("SUPR", "MIDH", 0.5319, 0.4346, 0.4486, 0.347, False),
    "upper_arm": DeLevaSegment("SJC", "EJC", 0.2817, 0.0271, 0.5772, 0.269, True),
    "forearm": DeLevaSegment("EJC", "WJC", 0.2689, 0.0162, 0.4574, 0.265, True),
    # Hand: wrist joint centre to the third metacarpale (MET3, the knuckle), not the fingertip.
    "hand": DeLevaSegment("WJC", "MET3", 0.0862, 0.0061, 0.7900, 0.513, True),
}
DE_LEVA_1996_BODY = (1.741, 73.0)  # [m, kg] de Leva's reference male (stature, body mass)
DE_LEVA_1996_SOURCE = (
    "P. de Leva, Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters, "
    "J Biomech 29(9):1223-1230, 1996: Table 4 (male; mass, CM from the origin endpoint, radii "
    "of gyration; the 'transverse' column taken as the axis normal to the sagittal plane) and "
    "its mean segment lengths of the reference male (1.741 m, 73.0 kg)"
)


def de_leva_values(
    segment: str, *, body_mass: float = DE_LEVA_1996_BODY[1], stature: float = DE_LEVA_1996_BODY[0]
) -> dict[str, float]:
    """``{L, z, m, I}`` [m, m, kg, kg m^2] of ``segment`` from ``DE_LEVA_1996`` for a body of
    ``body_mass`` [kg] and ``stature`` [m] (lengths scale with stature). Each fraction is
    applied to the length it was measured on; z is measured from the model's proximal joint.
    """
    row = DE_LEVA_1996[segment]
    L = row.length * _positive("stature", stature) / DE_LEVA_1996_BODY[0]
    m = row.mass * _positive("body_mass", body_mass)
    z = (row.com if row.origin_proximal else 1.0 - row.com) * L
    return {"L": L, "z": z, "m": m, "I": m * (row.gyration * L) ** 2}

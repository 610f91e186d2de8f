"""An independent transcription of the anthropometry fix, kept as a test reference for
``arm3.anthropometry`` (which implements it: de Leva's tables, and Winter's hand with de
Leva's wrist-to-fingertip centre of mass and gyration).

The bug: a segment table's centre-of-mass and gyration fractions are fractions of the length
between *that table's* endpoints. Winter's (2009) Table 4.1 measures the hand from the wrist
axis to knuckle II of the middle finger, but arm3 applies the fractions to L3 = 0.108 H, which
Winter's Figure 4.1 measures from the wrist to the fingertip. The fix adds a ``reference``
length to each row (the length the fractions belong to) beside the kinematic ``length``;
de Leva (1996) has a hand row whose endpoints are the model's own (wrist joint centre to the
tip of the middle finger, DAC3), so that row needs no reference length at all.

Sources (docs/anthropometry_sources.md): de Leva P. (1996) Adjustments to Zatsiorsky-
Seluyanov's segment inertia parameters. J Biomech 29(9):1223-1230, Table 4 (as transcribed
in three independent public copies that agree; the paper itself was not read here).
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Row(NamedTuple):
    """One segment: fractions of body mass M, of stature H, and of the reference length."""

    mass: float  # segment mass / M
    length: float  # kinematic length (proximal joint to distal joint or fingertip) / H
    com: float  # centre of mass from the proximal end / reference length
    gyration: float  # radius of gyration about the CoM, flexion axis / reference length
    reference: float | None = None  # reference length / H; None: the same as ``length``


def _h(mm: float, stature_mm: float) -> float:
    return mm / stature_mm


# de Leva (1996) Table 4, males (mean stature 1741 mm, mass 73.0 kg): upper arm SJC-EJC,
# forearm EJC-WJC, hand WJC-DAC3 (the table's alternative hand row). ``gyration`` is the
# "transverse" column, read as the mediolateral (flexion-extension) axis; see the doc.
DE_LEVA_1996_MALE = (
    Row(0.0271, _h(281.7, 1741.0), 0.5772, 0.269),
    Row(0.0162, _h(268.9, 1741.0), 0.4574, 0.265),
    Row(0.0061, _h(187.9, 1741.0), 0.3624, 0.235),
)
# Females (mean stature 1735 mm, mass 61.9 kg).
DE_LEVA_1996_FEMALE = (
    Row(0.0255, _h(275.1, 1735.0), 0.5754, 0.260),
    Row(0.0138, _h(264.3, 1735.0), 0.4559, 0.257),
    Row(0.0056, _h(170.1, 1735.0), 0.3427, 0.208),
)

# Winter (2009) as arm3 has it today (Table 4.1 fractions, Figure 4.1 lengths): the hand row
# has no reference length, because Winter gives no wrist-to-knuckle-II length. A fixed Winter
# table needs one from a cited source (see the doc for the candidates); until then
# ``segment_values`` refuses it instead of silently using the fingertip length.
WINTER_2009_AS_CODED = (
    Row(0.028, 0.186, 0.436, 0.322),
    Row(0.016, 0.146, 0.430, 0.303),
    Row(0.006, 0.108, 0.506, 0.297),
)
WINTER_HAND_NEEDS_REFERENCE = True


def segment_values(height: float, mass: float, table, *, winter_hand_reference=None) -> dict:
    """L1..3 [m], z1..3 [m], m1..3 [kg], I1..3 [kg m^2] (about each CoM) of a person of
    ``height`` [m] and ``mass`` [kg]. ``winter_hand_reference`` [-]: wrist-to-knuckle-II
    length / H, required for ``WINTER_2009_AS_CODED``."""
    if not (math.isfinite(height) and height > 0 and math.isfinite(mass) and mass > 0):
        raise ValueError(f"height and mass must be finite and > 0, got {height!r}, {mass!r}")
    rows = list(table)
    if table is WINTER_2009_AS_CODED:
        if winter_hand_reference is None:
            raise ValueError(
                "table WINTER_2009: the hand's fractions are of wrist to knuckle II, "
                "not of L3 (wrist to fingertip); pass winter_hand_reference [/H]"
            )
        rows[2] = rows[2]._replace(reference=winter_hand_reference)
    out = {}
    for i, row in enumerate(rows, start=1):
        length = row.length * height
        ref = (row.reference if row.reference is not None else row.length) * height
        m = row.mass * mass
        out[f"L{i}"], out[f"m{i}"] = length, m
        out[f"z{i}"] = row.com * ref
        out[f"I{i}"] = m * (row.gyration * ref) ** 2
    return out


def hand_about_wrist(values: dict) -> tuple[float, float]:
    """(CoM distance from the wrist [m], moment of inertia about the wrist [kg m^2])."""
    return values["z3"], values["I3"] + values["m3"] * values["z3"] ** 2

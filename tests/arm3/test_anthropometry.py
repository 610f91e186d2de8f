"""ArmParameters.from_anthropometry: Winter's (2009) Table 4.1 / Figure 4.1 fractions, with
the hand's centre of mass and gyration of wrist to fingertip (de Leva 1996)."""

import math

import pytest
from arm3 import ArmParameters
from arm3.anthropometry import (
    WINTER_2009,
    WINTER_2009_TABLE_4_1_HAND,
    SegmentFractions,
    segment_values,
)


def test_winter_table_numbers():
    # Winter, 4th ed., Table 4.1 (mass, COM from proximal, gyration about COM) + Fig. 4.1;
    # the hand's COM and gyration are de Leva's (1996) wrist-to-fingertip (WJC-DAC3) values.
    assert [r.mass for r in WINTER_2009] == [0.028, 0.016, 0.006]
    assert [r.length for r in WINTER_2009] == [0.186, 0.146, 0.108]
    assert [r.com for r in WINTER_2009] == [0.436, 0.430, 0.3624]
    assert [r.gyration for r in WINTER_2009] == [0.322, 0.303, 0.235]
    assert WINTER_2009_TABLE_4_1_HAND[2:] == (0.506, 0.297)  # Table 4.1: of wrist-knuckle II


def test_winter_hand_is_measured_on_l3():
    """The hand's COM sits 0.3624 L3 from the wrist: 70.4 mm at 1.80 m, not the 98.4 mm of
    Table 4.1's wrist-to-knuckle fractions applied to L3 (the old, 40 % too far out hand);
    the inertia about the wrist is below the old one by the reported factor (1.8)."""
    p = ArmParameters.from_anthropometry(1.80, 80.0)
    assert p.z3 == pytest.approx(0.3624 * 0.108 * 1.80, rel=1e-15)
    assert p.z3 == pytest.approx(0.0704, abs=1e-4)
    old = segment_values(1.80, 80.0, (*WINTER_2009[:2], WINTER_2009_TABLE_4_1_HAND))
    assert old["z3"] / p.z3 == pytest.approx(0.506 / 0.3624, rel=1e-14)
    i_wrist = p.I3 + p.m3 * p.z3**2
    i_old = old["I3"] + old["m3"] * old["z3"] ** 2
    assert 1.7 < i_old / i_wrist < 1.9


def test_adult_values_by_hand():
    p = ArmParameters.from_anthropometry(1.80, 80.0, convention="hanging", c1=0.1)
    assert p.L1 == pytest.approx(0.186 * 1.80, rel=1e-15)
    assert p.L3 == pytest.approx(0.108 * 1.80, rel=1e-15)
    assert p.m2 == pytest.approx(0.016 * 80.0, rel=1e-15)
    assert p.z2 == pytest.approx(0.430 * 0.146 * 1.80, rel=1e-15)
    assert p.I1 == pytest.approx(0.028 * 80.0 * (0.322 * 0.186 * 1.80) ** 2, rel=1e-15)
    assert p.I3 == pytest.approx(0.006 * 80.0 * (0.235 * 0.108 * 1.80) ** 2, rel=1e-15)
    assert p.convention == "hanging" and p.c1 == 0.1 and p.g == 9.81


def test_point_mass_plus_inertia_reproduces_the_segment_moments():
    # A uniform rod of mass m, length L: z = L/2, rho = 1/sqrt(12): I about the proximal
    # joint must be m L^2 / 3 (parallel-axis theorem), independent of the table's numbers.
    rod = (SegmentFractions(mass=0.1, length=0.5, com=0.5, gyration=1 / math.sqrt(12)),) * 3
    v = segment_values(2.0, 10.0, rod)
    m, L = 1.0, 1.0
    assert v["I1"] + v["m1"] * v["z1"] ** 2 == pytest.approx(m * L**2 / 3, rel=1e-14)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"height": 0.0, "mass": 70.0}, "height"),
        ({"height": 1.7, "mass": -1.0}, "mass"),
        ({"height": float("nan"), "mass": 70.0}, "height"),
        ({"height": 1.7, "mass": True}, "mass"),
        ({"height": 1.7, "mass": 70.0, "g": -1.0}, "g"),
        ({"height": 1.7, "mass": 70.0, "gee": 9.8}, "gee"),
    ],
)
def test_errors_name_the_field(kwargs, field):
    with pytest.raises(ValueError) as exc:
        ArmParameters.from_anthropometry(**kwargs)
    assert str(exc.value).startswith(field)


def test_bad_table_row_is_named():
    bad = (WINTER_2009[0], WINTER_2009[1]._replace(com=1.5), WINTER_2009[2])
    with pytest.raises(ValueError, match=r"^table\[1\]\.com"):
        ArmParameters.from_anthropometry(1.7, 70.0, table=bad)


@pytest.mark.parametrize(
    "name, stature_mm, lengths_mm",
    [("de_leva_male", 1741.0, (281.7, 268.9, 187.9)),
     ("de_leva_female", 1735.0, (275.1, 264.3, 170.1))],
)  # fmt: skip
def test_de_leva_table_reproduces_its_own_lengths_and_fractions(name, stature_mm, lengths_mm):
    """de Leva (1996) Table 4 at its sample's mean stature: the segment lengths [mm] come
    back, and the hand (wrist to middle fingertip, the model's L3) keeps its own fractions:
    CoM 36.24 % (male) of L3 from the wrist, the independent draft agrees."""
    from tests.reference import anthropometry_draft as draft

    p = ArmParameters.from_anthropometry(stature_mm / 1000.0, 70.0, table=name)
    for i, mm in enumerate(lengths_mm, start=1):
        assert getattr(p, f"L{i}") == pytest.approx(mm / 1000.0, rel=1e-14)
    ref = draft.segment_values(stature_mm / 1000.0, 70.0, {
        "de_leva_male": draft.DE_LEVA_1996_MALE, "de_leva_female": draft.DE_LEVA_1996_FEMALE
    }[name])  # fmt: skip
    for key, v in ref.items():
        assert getattr(p, key) == pytest.approx(v, rel=1e-14), key
    if name == "de_leva_male":
        assert p.z3 / p.L3 == pytest.approx(0.3624, rel=1e-14)
        assert p.m3 == pytest.approx(0.0061 * 70.0, rel=1e-14)


def test_unknown_table_names_the_field():
    with pytest.raises(ValueError, match="^table must be one of"):
        ArmParameters.from_anthropometry(1.8, 80.0, table="dempster")

"""tests.reference.anthropometry_draft (an independent transcription of de Leva's table and of
the hand fix) against the tables' own numbers and against the old, wrong hand."""

from __future__ import annotations

import pytest
from arm3.anthropometry import segment_values as arm3_segment_values

from tests.reference import anthropometry_draft as draft

# de Leva (1996) Table 4 segment lengths [mm] at the sample's mean stature [mm].
DE_LEVA_LENGTHS = {
    "male": (1741.0, (281.7, 268.9, 187.9)),
    "female": (1735.0, (275.1, 264.3, 170.1)),
}
TABLES = {"male": draft.DE_LEVA_1996_MALE, "female": draft.DE_LEVA_1996_FEMALE}


@pytest.mark.parametrize("sex", ["male", "female"])
def test_de_leva_lengths_at_the_samples_stature(sex):
    stature, lengths = DE_LEVA_LENGTHS[sex]
    v = draft.segment_values(stature / 1000.0, 70.0, TABLES[sex])
    for i, mm in enumerate(lengths, start=1):
        assert v[f"L{i}"] == pytest.approx(mm / 1000.0, rel=1e-14)


def test_de_leva_hand_has_the_models_endpoints():
    """Hand 2 of Table 4 runs from the wrist joint centre to the middle fingertip, as L3
    does; its length / stature (0.1079) is Winter's Figure 4.1 hand (0.108)."""
    assert draft.DE_LEVA_1996_MALE[2].length == pytest.approx(0.108, abs=1e-3)
    assert draft.DE_LEVA_1996_MALE[2].reference is None


def test_the_reported_hand_error():
    """arm3 before the fix (Winter's knuckle fractions on L3) against de Leva's
    wrist-to-fingertip hand, at 1.80 m, 80 kg: the CoM is 40 % further out and the inertia
    about the wrist 82 % higher (58 % with the sagittal radius, the issue's figure)."""
    now = draft.segment_values(1.80, 80.0, draft.WINTER_2009_AS_CODED, winter_hand_reference=0.108)
    fixed = draft.segment_values(1.80, 80.0, draft.DE_LEVA_1996_MALE)
    z_now, i_now = draft.hand_about_wrist(now)
    z_fix, i_fix = draft.hand_about_wrist(fixed)
    assert z_now / z_fix == pytest.approx(1.397, abs=1e-3)
    assert i_now / i_fix == pytest.approx(1.817, abs=1e-3)
    sagittal = draft.DE_LEVA_1996_MALE[2]._replace(gyration=0.288)
    table = (*draft.DE_LEVA_1996_MALE[:2], sagittal)
    _, i_sag = draft.hand_about_wrist(draft.segment_values(1.80, 80.0, table))
    assert i_now / i_sag == pytest.approx(1.582, abs=1e-3)


def test_winter_hand_needs_its_reference_length():
    with pytest.raises(ValueError, match="knuckle II"):
        draft.segment_values(1.80, 80.0, draft.WINTER_2009_AS_CODED)
    v = draft.segment_values(1.80, 80.0, draft.WINTER_2009_AS_CODED, winter_hand_reference=0.07)
    assert v["L3"] == pytest.approx(0.108 * 1.80)
    assert v["z3"] == pytest.approx(0.506 * 0.07 * 1.80)
    assert v["L1"] == arm3_segment_values(1.80, 80.0)["L1"]

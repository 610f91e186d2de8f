"""t_pred over integrators (study.grids.t_pred, the ``t_pred`` stage): the DOP853 rows
against an independent scipy DOP853 run, the DOPRI5 rows against the grid stage's own
predictability, shared starts, metrics, and the report sentences fed tables."""

from __future__ import annotations

import copy
import dataclasses

import arm3
import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

from study.grids import members
from study.grids import run as compute
from study.grids import t_pred as tp
from study.grids import t_pred_report as tr
from study.grids.engine import Integrator
from tests.study.grids.test_grids import SMALL, validate_grids


def settings(horizon: float, **over):
    """The repository's grids section with every grid horizon ``horizon`` [s]."""
    raw = copy.deepcopy(SMALL)
    for g in ("initial", "torque", "body"):
        raw[g]["horizon"] = horizon
    raw["ftle_horizons"] = [horizon]
    raw.update(over)
    return validate_grids(raw, "grids")


I1, I2 = (members.Case(c, 1.0, (0.0, 0.0, 0.0, 1.0, 1.0, 1.0)) for c in ("I-1", "I-2"))


def scipy_parting(y0, p, rtol: float, horizon: float, dt: float, threshold: float) -> float:
    """The test's own t_pred: scipy DOP853 at rtol = atol and at rtol / 10 on a uniform
    output grid, first sample where an angle differs by more than ``threshold``."""
    rhs = arm3.make_rhs(p)
    t = np.linspace(0.0, horizon, int(round(horizon / dt)) + 1)
    ys = [
        solve_ivp(lambda s, y: rhs(s, tuple(y), (0.0, 0.0, 0.0)), (0.0, horizon), y0,
                  method="DOP853", rtol=r, atol=r, t_eval=t).y
        for r in (rtol, rtol / 10)
    ]  # fmt: skip
    gap = np.max(np.abs(ys[0][:3] - ys[1][:3]), axis=0)
    return float(t[np.argmax(gap > threshold)]) if (gap > threshold).any() else np.inf


@pytest.mark.slow
def test_dop853_t_pred_equals_an_independent_scipy_run():
    """Upright I-2 over 5 s at the grid's pair (1e-10 / 1e-11): the table's DOP853 t_pred is
    the parting time of the test's own two scipy runs, and it is finite (they part)."""
    s = settings(5.0, conventions=["upright"], t_pred_integrators=["dop853"], t_pred_rtols=[])
    table = tp.t_pred_table(s, [I2], arm3.ArmParameters())
    (row,) = table.itertuples()
    ref = scipy_parting(np.array(I2.y0), arm3.ArmParameters(), s.rtol, 5.0,
                        s.output_interval, s.threshold)  # fmt: skip
    assert np.isfinite(ref) and row.t_pred == ref
    assert (row.integrator, row.rtol, row.rtol_tight) == ("dop853", s.rtol, s.rtol / 10)
    assert row.integrator_label == tp.LABELS["dop853"] and row.rhs_group > 0


def test_dopri5_rows_equal_the_grid_stage_predictability_and_shared_starts_share():
    """The dopri5 rows are the grid stage's own t_pred at every pair (the same compiled
    integration); I-1 and I-2 start alike, so their rows are equal; the hanging arm does
    not part within 2 s while the upright one parts at the coarse pair."""
    s = settings(2.0, t_pred_integrators=["dopri5"], t_pred_rtols=[1e-6])
    s = dataclasses.replace(s, rtol=1e-4, atol=1e-4)  # coarse: the upright pair parts by 2 s
    p = arm3.ArmParameters()
    table = tp.t_pred_table(s, [I1, I2], p)
    assert len(table) == 2 * 2 * 2  # conventions x pairs x cases
    base = Integrator.from_settings(s)
    pred = compute.predictability(dataclasses.replace(s, t_pred_rtols=()), [I2], p, 2.0, base)
    for conv in ("upright", "hanging"):
        mine = table[(table.convention == conv) & (table.rtol == 1e-4)]
        want = pred.set_index("convention").loc[conv, "t_pred"]
        assert (mine.t_pred == want).all()
        cols = ["t_pred", "diff_1s", "diff_horizon", "rhs_group"]
        a, b = (mine[mine.case == c][cols].to_numpy() for c in ("I-1", "I-2"))
        assert np.array_equal(a, b)
    up = table[table.convention == "upright"].set_index("rtol").t_pred
    hang = table[table.convention == "hanging"]
    assert np.isfinite(up.loc[1e-4]).all() and np.isinf(hang.t_pred).all()
    assert tp.rtols(s) == [1e-4, 1e-6]


def test_rtols_lists_the_grid_pair_first_without_repeats():
    s = settings(1.0, t_pred_rtols=[1e-12, 1e-10])
    assert tp.rtols(s) == [s.rtol, 1e-12] and s.rtol == 1e-10
    assert tp.horizon(s) == 1.0


def table_of(values: dict) -> pd.DataFrame:
    """A t_pred table: {(convention, integrator, rtol): [t_pred per case I-1, I-3]}."""
    rows = []
    for (conv, name, r), vals in values.items():
        for case, v in zip(("I-1", "I-3"), vals):
            rows.append({"case": case, "convention": conv, "integrator": name,
                         "integrator_label": tp.LABELS[name], "rtol": r, "rtol_tight": r / 10,
                         "t_pred": v, "diff_1s": 1e-7, "diff_horizon": 1.0, "horizon": 5.0,
                         "rhs_group": 10})  # fmt: skip
    return pd.DataFrame(rows)


FED = table_of({
    ("upright", "dopri5", 1e-10): [3.84, 3.76], ("upright", "dopri5", 1e-12): [4.36, 4.07],
    ("upright", "dop853", 1e-10): [4.16, 3.99], ("upright", "dop853", 1e-12): [4.66, 4.2],
    ("hanging", "dopri5", 1e-10): [np.inf, np.inf], ("hanging", "dop853", 1e-10): [np.inf] * 2,
})  # fmt: skip


def test_metrics_give_the_range_over_integrators_and_pairs():
    m = tp.metrics(FED, None)
    assert m["range"] == {"upright": [3.76, 4.66], "hanging": None}
    assert m["by_pair"]["upright dop853 1e-12/1e-13"] == [4.2, 4.66]
    assert m["by_pair"]["hanging dopri5 1e-10/1e-11"] is None and m["wall_s"] is None


def test_report_states_the_range_naming_integrators_and_tolerances():
    text = tr.integrators_sentence(FED)
    assert "the upright t_pred spans 3.76-4.66 s" in text
    assert "DOP853 1e-12/1e-13: 4.2-4.66 s" in text and "DOPRI5 1e-10/1e-11: 3.76-3.84 s" in text
    assert tp.LABELS["dop853"] in text and "1e-10/1e-11, 1e-12/1e-13" in text
    assert "in the hanging convention no pair parts within 5 s" in text
    assert "within each integrator the tighter pair parts later" in text
    clause = tr.sensitivity_clause(FED, "upright")
    pairs = "1e-10/1e-11, 1e-12/1e-13"
    assert clause == f"; over DOPRI5 and DOP853 at the pairs {pairs} it spans 3.76-4.66 s"
    assert tr.sensitivity_clause(FED, "hanging") == ""
    assert tr.sensitivity_clause(None, "upright") == ""
    rows = tr.range_table(FED)
    assert list(rows["t_pred over the cases [s]"]) == [
        "3.76-3.84", "4.07-4.36", "3.99-4.16", "4.2-4.66", "never", "never"
    ]  # fmt: skip


def test_report_does_not_claim_later_parting_when_a_tighter_pair_parts_earlier():
    t = FED.copy()
    t.loc[(t.integrator == "dop853") & (t.rtol == 1e-12) & (t.case == "I-3"), "t_pred"] = 3.9
    assert not tr.later_when_tighter(t)
    assert "tighter pair parts later" not in tr.integrators_sentence(t)

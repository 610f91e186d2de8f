"""Accurate grids: members recomputed from their stored rows with another
integrator, the compiled variational run against the numpy one, the predictability
horizon, exact delta selection, Wilson intervals, and report sentences that follow the
tables."""

from __future__ import annotations

import copy
import dataclasses

import arm3
import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

from study.grids import members, tables
from study.grids import report as rep
from study.grids import run as compute
from study.params import load_params
from study.report.markdown import share, wilson
from tests.study import ROOT
from tests.study.grids.test_grids import SMALL, validate_grids

# Upright I-2 over 1-1.5 s with large perturbations: members diverge within the horizon.
LONG = copy.deepcopy(SMALL)
LONG.update(conventions=["upright", "hanging"], ftle_horizons=[0.5, 1.0], chunk=16)
LONG["initial"] = {
    "horizon": 1.5,
    "deltas": {"min": 1e-4, "max": 1e-2, "count": 2},
    "directions": 3,
}
LONG["torque"] = {
    "horizon": 1.0,
    "amplitudes": {"min": 0.1, "max": 0.1, "count": 1},
    "joints": [2],
    "kinds": ["constant", "pulse"],
    "signs": [1],
    "pulse_start": 0.2,
    "pulse_width": 0.1,
}
LONG["body"] = {"horizon": 1.0, "fields": ["m1", "L2", "z3"], "rel": [0.05], "samples": 3}
I2 = [members.Case("I-2", 1.0, (0.0, 0.0, 0.0, 1.0, 1.0, 1.0))]


@pytest.fixture(scope="module")
def long_results():
    s = validate_grids(copy.deepcopy(LONG), "grids")
    return s, compute.run_grids(s, I2, arm3.ArmParameters(), workers=1)


def _dop853(row, grid: str, t: np.ndarray) -> np.ndarray:
    """States (n, 6) of one member from its table row alone, by scipy DOP853 at 1e-12."""
    p = arm3.ArmParameters().replace(convention=row["convention"])
    if grid == "body":
        p = p.replace(
            **{c[2:]: getattr(p, c[2:]) * row[c] for c in row.index if c.startswith("f_")}
        )
    rhs = arm3.make_rhs(p)
    y = np.array(
        [row[f"{n}_0"] for n in ("theta1", "theta2", "theta3", "omega1", "omega2", "omega3")]
    )
    c = np.array([row[f"tau{j}_const"] for j in (1, 2, 3)])
    pulse = np.array([row[f"tau{j}_pulse"] for j in (1, 2, 3)])
    a, b = row["pulse_start"], row["pulse_end"]
    edges = sorted({0.0, t[-1], *[e for e in (a, b) if 0 < e < t[-1] and np.any(pulse)]})
    out = [y[None]]
    for lo, hi in zip(edges[:-1], edges[1:]):
        tau = c + (pulse if a <= lo < b else 0.0)
        ts = t[(t > lo) & (t <= hi)]
        sol = solve_ivp(lambda _t, z, tau=tau: rhs(_t, z, tau), (lo, hi), y, method="DOP853",
                        t_eval=ts, rtol=1e-12, atol=1e-12)  # fmt: skip
        out.append(sol.y.T)
        y = sol.y[:, -1]
    return np.concatenate(out)


@pytest.mark.slow
def test_stored_rows_recompute_with_dop853(long_results):
    """A seeded sample of members per grid, rebuilt from nothing but their table rows (y0,
    torques, pulse window, body factors, convention) and the case's initial state,
    reproduces the stored divergence time and deviations within the predictability
    horizon."""
    s, res = long_results
    rng = np.random.default_rng(1)
    y_ref = np.array(I2[0].y0)
    crossed = 0
    for g, df in res.tables.items():
        horizon = float(df["horizon"].iloc[0])
        t = np.round(np.arange(0, horizon / s.output_interval + 0.5) * s.output_interval, 12)
        refs = {}
        for i in rng.choice(len(df), size=min(4, len(df)), replace=False):
            row = df.iloc[i]
            conv = row["convention"]
            if conv not in refs:
                ref_row = row.copy()
                for j, n in enumerate(("theta1", "theta2", "theta3", "omega1", "omega2", "omega3")):
                    ref_row[f"{n}_0"] = y_ref[j]
                for c in row.index:
                    if c.startswith(("tau", "f_")):
                        ref_row[c] = 1.0 if c.startswith("f_") else 0.0
                refs[conv] = _dop853(ref_row, "initial", t)
            y = _dop853(row, g, t)
            d = y - refs[conv]
            dth = np.max(np.abs(d[:, :3]), axis=1)
            win = t < min(row["t_pred"], horizon)
            over = (dth > s.threshold) & win
            t_ex = t[np.argmax(over)] if over.any() else np.nan
            if np.isfinite(row["t_exceed"]) and row["t_exceed"] < row["t_pred"]:
                crossed += 1
                # Same crossing sample, or the next one when the deviation sits on the threshold.
                assert abs(t_ex - row["t_exceed"]) <= s.output_interval + 1e-12, (g, i)
            else:
                assert not over.any(), (g, i)
            for h in (0.5, 1.0):
                if h <= horizon and h < row["t_pred"]:
                    k = int(round(h / s.output_interval))
                    stored = row[f"dtheta_{h:g}s"]
                    assert abs(np.max(np.abs(d[k, :3])) - stored) <= 1e-6 * max(1.0, stored), (
                        g,
                        i,
                        h,
                    )
                    assert abs(np.linalg.norm(d[k]) - row[f"dev_{h:g}s"]) <= 1e-6 * max(
                        1.0, row[f"dev_{h:g}s"]
                    )
    assert crossed >= 2  # the check covers members that diverge, not only quiet ones


def test_predictability_horizon_and_flags(long_results):
    s, res = long_results
    pred = res.pred.set_index("convention")["t_pred"]
    # Over 1.5 s the upright references agree to ~1e-7 and the hanging ones to ~1e-9.
    assert np.isinf(pred["upright"]) and np.isinf(pred["hanging"])
    assert (res.pred["diff_horizon"] < 1e-5).all()
    ini = res.tables["initial"]
    assert not ini["beyond_t_pred"].any() and (ini["status"] == "ok").all()
    # The flag follows t_pred: pretend the references parted at 0.3 s.
    late = tables.member_table(
        "initial", res.member_sets["initial"],
        {k: v for k, v in _merged(res).items()}, [0.5, 1.0, 1.5], I2,
        res.pred.assign(t_pred=0.3),
    )  # fmt: skip
    expect = (late["t_exceed"] >= 0.3) | late["t_exceed"].isna()
    pd.testing.assert_series_equal(late["beyond_t_pred"], expect, check_names=False)


def _merged(res):
    """Rebuild the merged arrays member_table needs from the stored initial table."""
    df = res.tables["initial"]
    hs = ["0.5s", "1s", "1.5s"]
    return {
        "final": np.stack(
            [df[f"{n}_f"] for n in ("theta1", "theta2", "theta3", "omega1", "omega2", "omega3")]
        ),
        "dev": np.stack([df[f"dev_{h}"] for h in hs]),
        "dtheta": np.stack([df[f"dtheta_{h}"] for h in hs]),
        "domega": np.stack([df[f"domega_{h}"] for h in hs]),
        "t_exceed": df["t_exceed"].to_numpy(),
        "status": df["status"].to_numpy(),
    }


def test_compiled_variational_run_matches_numpy_stm_dopri5():
    from arm3.integrators import Tolerances
    from arm3.variational import stm_dopri5

    from study.grids.ftle import stm

    k = arm3.coefficients(arm3.ArmParameters())
    y0 = np.array([[0, 0, 0, 1, 1, 1.0], [0, 0, 0, 0.1, 0.1, 0.1]]).T
    t = np.linspace(0, 0.5, 51)
    y, phi, steps, status = stm(k, y0, t, tol=Tolerances(rtol=1e-11, atol=1e-11))
    ref = stm_dopri5(k, y0, t, rtol=1e-11, atol=1e-11)
    assert (status == "ok").all() and (steps > 50).all()
    np.testing.assert_allclose(y, ref.y, rtol=0, atol=1e-9)
    np.testing.assert_allclose(phi, ref.phi, rtol=1e-7, atol=1e-7)
    # Phi also predicts the response to a small perturbation (independent of both).
    from arm3.integrators import members as cm

    d = 1e-7 * np.array([1, -2, 0.5, 1, 0, -1.0])
    tol = Tolerances(rtol=1e-13, atol=1e-13)
    a = cm.integrate(k, y0[:, :1] + d[:, None], t, tol=tol).y[-1, :, 0]
    b = cm.integrate(k, y0[:, :1] - d[:, None], t, tol=tol).y[-1, :, 0]
    np.testing.assert_allclose((a - b) / 2, phi[-1, :, :, 0] @ d, rtol=1e-4, atol=1e-12)


def test_exact_delta_selection_does_not_pool_neighbours():
    ini = pd.DataFrame(
        {
            "case": "I-2", "convention": "upright", "horizon": 5.0, "t_pred": 3.0,
            "delta": [1e-10] * 4 + [1e-9] * 4 + [1e-8] * 4,
            "t_exceed": [1.0, np.nan, np.nan, np.nan] + [1.0] * 8,
            "beyond_t_pred": False,
        }
    )  # fmt: skip
    assert rep.exact_delta(ini["delta"], 1e-10) == 1e-10
    tab = rep.divergence_table(ini, [1e-10], 0.95)
    # np.isclose(delta, 1e-10) would pool all 12 members (9/12 diverged).
    assert tab["delta 1e-10: diverged before cut-off"].iloc[0].startswith("1/4 = 25 %")


def test_wilson_interval_against_closed_forms():
    z = 1.959963984540054
    lo, hi = wilson(0, 72, 0.95)
    assert lo == 0.0 and hi == pytest.approx(z * z / (72 + z * z), rel=1e-12)
    lo, hi = wilson(72, 72, 0.95)
    assert hi == 1.0 and lo == pytest.approx(72 / (72 + z * z), rel=1e-12)
    lo, hi = wilson(36, 72, 0.95)
    assert (lo + hi) / 2 == pytest.approx(0.5) and 0.38 < lo < 0.39


@pytest.mark.parametrize("k, n", [(768, 768), (0, 72), (248, 288), (1, 4)])
def test_share_prints_bounds_rounded_outward(k, n):
    """The printed interval contains the exact Wilson bounds: 768/768 is [99.5-100 %]
    (its lower bound 99.50 %), never a rounded-up [100-100 %]."""
    lo, hi = wilson(k, n, 0.95)
    text = share(k, n, 0.95)
    plo, phi = (float(x) for x in text.split("[")[1].rstrip(" %]").split("-"))
    assert plo <= 100 * lo <= plo + 0.1 and phi - 0.1 <= 100 * hi <= phi
    if k == n == 768:
        assert text == "768/768 = 100 % [99.5-100 %]"


def test_grid_sentences_follow_the_tables(long_results):
    """Feed a modified table: the generated finding changes with it."""
    s, res = long_results
    tables = dict(res.tables, curves=res.curves, predictability=res.pred)
    tables["fmu_check"] = pd.DataFrame(
        {"agree": [True], "horizon": [1.0], "t_pred_member": [np.inf], "max_ratio": [0.1],
         "max_abs_diff_1s": [1e-9]}
    )  # fmt: skip
    ftle = res.ftle
    params = load_params(ROOT / "params.yaml")  # threshold 0.1, confidence 0.95, ...
    ini = tables["initial"]
    tiny = ini["delta"].min()
    up = (ini["convention"] == "upright") & (ini["delta"] == tiny)
    before = rep.conclusion(ftle, ini, tiny, res.pred, pd.DataFrame(), pd.DataFrame(), params)
    n = int(up.sum())
    k = int((ini.loc[up, "t_exceed"] <= 1.5).sum())
    assert f"{k}/{n} = " in before
    quiet = ini.copy()
    quiet.loc[up, "t_exceed"] = np.nan
    after = rep.conclusion(ftle, quiet, tiny, res.pred, pd.DataFrame(), pd.DataFrame(), params)
    assert f"0/{n} = 0 %" in after and after != before
    # With the t_pred stage's table, the conclusion states t_pred's range over integrators.
    from tests.study.grids.test_t_pred import FED

    over = rep.conclusion(ftle, ini, tiny, res.pred, pd.DataFrame(), pd.DataFrame(), params, FED)
    pairs = "1e-10/1e-11, 1e-12/1e-13"
    assert f"over DOPRI5 and DOP853 at the pairs {pairs} it spans 3.76-4.66 s" in over
    assert "spans 3.76-4.66 s" not in before
    # The predictability sentence follows the predictability table.
    assert "never part" in rep.predictability_sentence(res.pred)
    parted = res.pred.assign(t_pred=[0.7] * len(res.pred))
    assert "part at t_pred = 0.7 s" in rep.predictability_sentence(parted)
    # Shared initial states are read from the data, not asserted.
    tor = tables["torque"]
    two = pd.concat([tor, tor.assign(case="I-1")])
    assert rep.shared_initial_states(two) == [["I-1", "I-2"]]
    assert rep.shared_initial_states(tor) == []


def test_the_divergence_share_is_stated_with_the_share_by_the_horizon():
    """The share before t_pred rests on that cut-off: the sentence adds the share that
    diverged by the horizon (no cut-off) and the latest crossing time."""
    up = pd.DataFrame({"t_exceed": [1.0, 2.0, np.nan, 4.12], "horizon": [5.0] * 4})
    text = rep.horizon_clause(up, 0.95)
    assert "by the grid's horizon 5 s 3/4 = 75 %" in text and "the last at 4.12 s" in text
    assert "depends on the cut-off t_pred" in text


def test_t_pred_spread_covers_each_tolerance_pair():
    """t_pred_min .. t_pred_max spans the horizon of every rtol = atol pair: each pair run
    alone as the grid's own gives the same parting time; upright I-2 over 5 s parts at
    both pairs, the tighter one later."""
    from study.grids.engine import Integrator

    s = validate_grids(copy.deepcopy(LONG), "grids")
    s = dataclasses.replace(s, t_pred_rtols=(1e-12,))
    p = arm3.ArmParameters()
    base = Integrator.from_settings(s)
    pred = compute.predictability(s, I2, p, 5.0, base).set_index("convention").loc["upright"]
    alone = dataclasses.replace(s, t_pred_rtols=())
    tight = dataclasses.replace(base, tol=dataclasses.replace(base.tol, rtol=1e-12, atol=1e-12))
    t12 = compute.predictability(alone, I2, p, 5.0, tight).set_index("convention")
    t10 = compute.predictability(alone, I2, p, 5.0, base).set_index("convention")
    a, b = t10.loc["upright", "t_pred"], t12.loc["upright", "t_pred"]
    assert np.isfinite(a) and np.isfinite(b) and a < b
    assert (pred.t_pred_min, pred.t_pred_max) == (min(a, b), max(a, b))
    assert (
        pred.t_pred == a
        and pred.t_pred_pairs == f"{base.tol.rtol:g}/{base.tol.rtol / 10:g}, 1e-12/1e-13"
    )

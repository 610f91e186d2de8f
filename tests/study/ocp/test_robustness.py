"""Robustness across seeds: the members, their spreads, the t-intervals, perfect tracking,
and the closed-loop subsection of REPORT.md generated from the summary."""

import math

import arm3
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from study.ocp import robustness as R
from study.ocp.cosim import members, throw_outcome
from study.params import load_params
from tests.study import ROOT

PARAMS = load_params(ROOT / "params.yaml")
C = PARAMS.ocp.closed_loop


def test_t_interval_matches_scipy_and_covers_at_its_level():
    x = np.array([1.2, 0.7, 1.9, 1.1, 1.4])
    mean, sd, lo, hi = R.t_interval(x, 0.95)
    want = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert (lo, hi) == pytest.approx(want, rel=1e-12) and sd == pytest.approx(x.std(ddof=1))
    # Coverage of a normal mean from 5 draws, 4000 seeded repetitions: 95 % +- 1 %.
    rng = np.random.default_rng(3)
    hits = [lo <= 2.0 <= hi for lo, hi in
            (R.t_interval(rng.normal(2.0, 0.5, 5), 0.95)[2:] for _ in range(4000))]  # fmt: skip
    assert abs(np.mean(hits) - 0.95) < 0.01
    assert math.isnan(R.t_interval([1.0], 0.95)[2]) and R.t_interval([1.0], 0.95)[0] == 1.0


def test_summary_spreads_per_seed_and_shares():
    # Two seeds of a body group (3 members) and one torque group (2 members).
    sens = pd.DataFrame({
        "seed": [0, 0, 0, 1, 1, 1, 0, 0, 1, 1],
        "grid": ["body"] * 6 + ["torque"] * 4, "size": [0.01] * 6 + [1.0] * 4,
        "open_range": [10, 12, 11, 10, 14, 12, 5, 9, 5, 6],
        "closed_range": [10, 11, 10.5, 10, 13, 12, 6, 7, 5, 8],
        "perfect_range": [10, 10.5, 10.2, 10, 12, 11, 7, 7, 7, 7],
    })  # fmt: skip
    per = R.seed_spreads(sens)
    body = per[per.grid == "body"].set_index("seed")
    assert list(body.open) == [2, 4] and list(body.closed) == [1, 3]
    assert list(body.perfect) == pytest.approx([0.5, 2.0])
    out = R.summary(sens, 0.95).set_index(["grid", "quantity"])
    share = out.loc[("body", "perfect_share")]
    assert share["mean"] == pytest.approx((0.5 / 1 + 2 / 3) / 2) and share.seeds == 2
    d = out.loc[("torque", "closed_minus_open")]
    assert (d["min"], d["max"], d.positive) == (-3.0, 2.0, 1)  # 1 - 4 and 3 - 1
    assert ("torque", "perfect_share") not in out.index  # only the body groups


def test_members_are_seeded_bounded_and_independent_of_the_seed_count():
    p = arm3.ArmParameters(convention="hanging")
    y0 = np.array([-0.8, 0.4, 0.6, 0.0, 0.0, 0.0])
    a = members(C, p, y0, np.random.default_rng([C.seed, 3]))
    b = members(C, p, y0, np.random.default_rng([C.seed, 3]))
    assert [m[4] for m in a] == [m[4] for m in b]
    for grid, size, q, y, d in a:
        if grid == "body":
            for f in C.body_fields:
                assert abs(getattr(q, f) / getattr(p, f) - 1) <= size + 1e-15
        elif grid == "torque":
            assert max(abs(v) for v in d) == pytest.approx(size, rel=1e-15)
        else:
            assert np.linalg.norm(y - y0) == pytest.approx(size, rel=1e-12)
    n = len(C.body_rel) * C.body_samples + 6 * len(C.torque_amplitudes)
    assert len(a) == n + len(C.initial_deltas) * C.initial_samples


def test_perfect_tracking_moves_the_ball_only_through_the_lengths():
    from study.ocp.runs import throw_problem

    prob = throw_problem(PARAMS)
    p = arm3.ArmParameters(convention="hanging")
    x = np.array([0.9, 1.6, 2.4, 9.0, 14.0, 25.0])  # a release state (hanging)
    heavy = p.replace(m1=1.05 * p.m1, m2=0.97 * p.m2, m3=1.02 * p.m3, z2=1.03 * p.z2)
    assert throw_outcome(x, heavy, prob) == throw_outcome(x, p, prob)
    long = p.replace(L1=1.02 * p.L1, L3=0.98 * p.L3)
    # The grip point's speed written out: hanging, point (sin, -cos), grip at g L3.
    lengths = (long.L1, long.L2, prob.ball.grip * long.L3)
    v = sum(l * w * np.array([math.cos(t), math.sin(t)])
            for l, t, w in zip(lengths, x[:3], x[3:]))  # fmt: skip
    assert throw_outcome(x, long, prob)[0] == pytest.approx(np.hypot(*v), rel=1e-12)
    assert throw_outcome(x, long, prob)[1] != throw_outcome(x, p, prob)[1]


def _robust(open_m, closed_m, diff_ci, perfect=None):
    rows = []
    for q, (m, lo, hi) in (("open", open_m), ("closed", closed_m), ("closed_minus_open", diff_ci)):
        rows.append({"quantity": q, "mean": m, "ci_low": lo, "ci_high": hi,
                     "positive": 1 if q == "closed_minus_open" else 5})  # fmt: skip
    if perfect:
        rows.append({"quantity": "perfect", "mean": perfect[0], "ci_low": perfect[1],
                     "ci_high": perfect[2], "positive": 5})  # fmt: skip
        rows.append({"quantity": "perfect_share", "mean": 0.8, "ci_low": 0.6, "ci_high": 1.0,
                     "positive": 5})  # fmt: skip
    return rows


def test_closed_loop_subsection_from_the_tables():
    from study.ocp.report import closed_loop_block

    robust = pd.DataFrame(
        [{"grid": "body", "size": 0.01, **r}
         for r in _robust((2.0, 1.0, 3.0), (1.5, 1.0, 2.0), (-0.5, -1.0, 0.2), (1.2, 1.0, 1.4))]
        + [{"grid": "torque", "size": 1.0, **r}
           for r in _robust((30.0, 20.0, 40.0), (20.0, 19.0, 21.0), (-10.0, -15.0, -5.0))]
    ).assign(seeds=5, members=6, confidence=0.95)  # fmt: skip
    base = {"status": "ok", "message": "", "release_speed": 30.0, "ocp_speed": 30.0,
            "range": 68.0, "ocp_range": 68.0, "speed_rel": 1e-8, "range_rel": 2e-7,
            "feedback_max": 1e-6}  # fmt: skip
    nominal = pd.DataFrame([
        {**base, "master": "libcosim", "start_offset": 0.0, "dy_libcosim": 0.0},
        {**base, "master": "fmpy", "start_offset": 0.0, "dy_libcosim": 3e-12},
        {**base, "master": "fmpy, pythonfmu", "start_offset": 0.0, "dy_libcosim": 2e-6},
        {**base, "master": "libcosim", "start_offset": 0.01, "release_speed": 29.97,
         "speed_rel": 1e-3, "range": 67.9, "range_rel": 1.5e-3, "feedback_max": 0.2,
         "open_speed": 17.0, "open_range": 22.0, "dy_libcosim": 0.0},
        {**base, "master": "fmpy", "start_offset": 0.01, "dy_libcosim": 5e-13},
    ])  # fmt: skip
    text = closed_loop_block(PARAMS, nominal, None, robust)
    assert text.count("| libcosim | ok |") == 1  # the offset runs are a sentence, not rows
    assert "agrees with libcosim to 3.0e-12 in the state, the pythonfmu pair to 2.0e-06" in text
    assert "test the masters and the file, not the feedback" in text
    assert "releases in libcosim at 29.97 m/s, 1.0e-03 relative from the OCP" in text
    assert "the optimal torques alone from that start release at 17.00 m/s" in text
    assert "| body | 0.01 rel | 5 x 6 | 2 [1, 3] | 1.5 [1, 2] | 1 of 5 | 1.2 [1, 1.4] |" in text
    assert "less than the open loop in 1 of 2 groups (torque 1 N m)" in text
    assert "in 1 the interval of the difference includes 0" in text
    assert "+-1 %: 1.2 [1, 1.4] m, a share 0.80 [0.60, 1.00] of the closed-loop spread" in text
    assert "nothing here tests the paper's claim" in text
    assert "hypothesis holds" not in text
    b = PARAMS.ocp.throw
    assert f"shoulder [{-b.tau_extension[0]:g}, {b.tau_flexion[0]:g}]" in text

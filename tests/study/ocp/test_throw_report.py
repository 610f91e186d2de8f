"""The throw subsection of REPORT.md: every number and finding sentence from the tables."""

import math

import pandas as pd

from study.ocp.report import plausibility_block, throw_block
from study.params import load_params
from tests.study import ROOT

PARAMS = load_params(ROOT / "params.yaml")


def _row(body, problem, range_m, speed, **kw):
    r = {"problem": problem, "body": body, "status": "ok", "iterations_total": 50,
         "release_T": 0.4, "release_speed": speed, "release_angle": math.radians(40.0),
         "release_height": 1.1, "range": range_m, "range_vacuum": 1.4 * range_m,
         "replay_dtheta": 1e-9}  # fmt: skip
    for i in (1, 2, 3):
        r.update({f"angle_violation{i}": 1e-4, f"torque_violation{i}": 0.0,
                  f"peak_rate{i}": 20.0 * i, f"peak_rate{i}_nodes": 19.0 * i,
                  f"peak_tau{i}": 10.0 * i, f"peak_power{i}": 100.0 * i,
                  f"peak_power{i}_nodes": 90.0 * i})  # fmt: skip
    r.update(kw)
    return r


def _tables():
    throws = pd.DataFrame([
        _row("paper", "throw", 60.0, 30.0), _row("paper", "throw vacuum", 80.0, 31.0),
        _row("adult", "throw", 50.0, 27.0, angle_violation2=math.radians(0.5)),
    ])  # fmt: skip
    ms = pd.DataFrame({"body": ["paper"] * 3 + ["adult"] * 2, "start": [0, 1, 2, 0, 1],
                       "status": ["ok"] * 5, "objective": [-60.0, -59.0, -60.00001, -50, -50],
                       "range": [60.0, 59.0, 60.0, 50, 50],
                       "release_speed": [30.0, 29.0, 30.0, 27, 27]})  # fmt: skip
    release = pd.DataFrame({"problem": "throw", "body": "paper", "offset": [-1e-3, 1e-3],
                            "range_loss": [0.5, 0.7]})  # fmt: skip
    return throws, ms, release


def test_throw_block_numbers_come_from_the_tables():
    throws, ms, release = _tables()
    text = throw_block(PARAMS, throws, ms, release, None)
    assert "the best found from 3 starts" in text and "lands 60.0 m away" in text
    # Drag against the same release in vacuum (1.4 x) and the vacuum-optimised row.
    assert "from 84.0 m (the same release in vacuum) to 60.0 m" in text
    assert "optimised in vacuum the throw reaches 80.0 m" in text
    # Multistart: 2 of 3 paper starts within 0.1 %, two optima; the best as a range [m].
    assert "| paper | 3 | 3 | 60.0 | 67 % | 60.00 (30.00, 2); 59.00 (29.00, 1) |" in text
    assert "best objective [m]" not in text
    # The adult's 0.5 deg elbow excess fails the 0.1 deg tolerance, the others pass.
    assert "2 of 3 throws meet the tolerances" in text and "| NO |" in text
    assert "| body | problem | -1 ms | +1 ms |" in text and "| paper | throw | 0.5 | 0.7 |" in text
    assert (
        f"height {PARAMS.ocp.adult.height:g} m and body mass {PARAMS.ocp.adult.mass:g} kg" in text
    )
    assert "the only limit" not in text


def test_plausibility_flags_values_outside_comparable_ranges():
    throws, _, _ = _tables()
    # Paper ball speed 30.0: below Kageyama's 33.3-37.4 (comparable) -> a sentence; the
    # seated 1-kg throw is not comparable -> no sentence. Elbow 40 rad/s = 2292 deg/s: in
    # 2100-2700, below 4595 -> one sentence for Pappas.
    text = plausibility_block(PARAMS, throws)
    assert "The paper body's ball speed (30.0) is below Kageyama et al. 2014's 33.3-37.4" in text
    assert "Burkett et al. 2017's" not in text
    assert f"{math.degrees(40.0):,.1f}" in text
    assert "The paper body's peak elbow rate (2,291.8) is below Pappas" in text
    assert "Fleisig" in text and "(2,291.8) is below Fleisig" not in text


def test_multistart_table_shows_the_refined_range_not_the_first_solve():
    throws, ms, release = _tables()
    # The first solve of the best paper start gave 60.0 m; refined, the throw reaches 59.4 m
    # (the headline): the table's best is the refined one, the optima stay first solves.
    throws.loc[(throws.body == "paper") & (throws.problem == "throw"), "range"] = 59.4
    text = throw_block(PARAMS, throws, ms, release, None)
    assert "| paper | 3 | 3 | 59.4 | 67 % | 60.00 (30.00, 2); 59.00 (29.00, 1) |" in text
    assert "lands 59.4 m away" in text


def test_bounds_and_the_paper_body_are_cited():
    throws, ms, release = _tables()
    text = throw_block(PARAMS, throws, ms, release, None)
    t = PARAMS.ocp.throw
    for i, joint in enumerate(("shoulder", "elbow", "wrist")):
        want = (f"{joint} flexion {t.tau_flexion[i]:g} N m ({t.flexion_sources[i]}), "
                f"extension {t.tau_extension[i]:g} N m ({t.extension_sources[i]})")  # fmt: skip
        assert want in text
    assert "Drillis, Contini & Bluestein 1964" in text and "Drillis & Contini 1966" not in text


def test_reaches_beyond_the_strength_bounds_are_flagged_per_direction():
    from study.ocp.report import strength_flags

    t = PARAMS.ocp.throw
    reaches = pd.DataFrame([
        {"problem": "reach II-1", "convention": "hanging", "status": "ok",
         "peak_tau1": 290.0, "peak_tau2": 60.0, "peak_tau3": 1.0},
        {"problem": "reach II-2", "convention": "hanging", "status": "ok",
         "peak_tau1": 20.0, "peak_tau2": 10.0, "peak_tau3": 1.0},
    ])  # fmt: skip
    # II-1: shoulder flexes at 290 (bound 90) and extends at 100 (within 112); the elbow
    # extends at 60, above its extension bound 54 though below its flexion bound 62.
    traj = pd.DataFrame({
        "problem": ["reach II-1"] * 2 + ["reach II-2"] * 2, "convention": "hanging",
        "tau1": [290.0, -100.0, 20.0, -20.0], "tau2": [10.0, -60.0, 10.0, -10.0],
        "tau3": [1.0, -1.0, 1.0, -1.0],
    })  # fmt: skip
    out = strength_flags(PARAMS, reaches, traj)
    assert out == [
        f"Flagged, beyond physiological strength: II-1 (hanging) needs shoulder flexion 290 N m "
        f"(bound {t.tau_flexion[0]:g}), elbow extension 60 N m (bound {t.tau_extension[1]:g}); "
        "the bounds are the throw's cited adult strength per direction."
    ]
    # Without the trajectories, the peak |tau| against the weaker direction's bound.
    out = strength_flags(PARAMS, reaches)
    assert len(out) == 1 and "shoulder 290 N m (weaker bound 90)" in out[0]
    assert "elbow 60 N m (weaker bound 54)" in out[0]

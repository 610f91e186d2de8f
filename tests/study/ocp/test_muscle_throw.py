"""The muscle-driven throw (study.ocp.muscle_throw, muscle_runs, muscle_cosim): the plant's
right-hand side against the muscle library and the arm's accelerations, a small throw
solved and re-checked densely, the SSP system run as a file in libcosim, a failed solve
as a row."""

import dataclasses
import math
from pathlib import Path

import arm3
import casadi as ca
import numpy as np
import pytest
from arm3 import muscles as M

from study.ocp import ball as B
from study.ocp import dense as D
from study.ocp import muscle_cosim as MC
from study.ocp import muscle_runs as MR
from study.ocp import muscle_throw as MT
from study.ocp import throw as TH
from study.ocp import transcription as O
from study.params import load_params
from tests.native.conftest import build_native, need_cc

ROOT = Path(__file__).resolve().parents[3]
SET = M.load(ROOT / "models" / "muscles" / "arm_planar.yaml")
RIGID = MT.with_tendon(SET, "rigid")
BALL = B.Ball(mass=0.145, grip=0.65, diameter=0.0737, drag_coefficient=0.33, air_density=1.225)
THROW = TH.ThrowProblem(
    theta0=(-0.8, 1.2, 0.2), tau_flexion=(90.0, 62.0, 12.2), tau_extension=(112.0, 54.0, 7.1),
    shoulder=(-1.0, math.pi), elbow=(0.0, 2.6), wrist=(-1.2, 1.4), release=(0.1, 0.3),
    shoulder_height=1.4, clearance=0.05, effort_weight=1e-5, ball=BALL, flight_steps=20,
)  # fmt: skip
PROB = MT.MuscleThrowProblem(THROW, RIGID, 1e-3)
ADULT = arm3.ArmParameters.from_anthropometry(1.8, 80.0, table="de_leva_male").replace(
    convention="hanging"
)
LOADED = B.carrying(ADULT, BALL)


def _random_state(rng, ms):
    th = np.cumsum([rng.uniform(-1.0, 3.0), rng.uniform(0.0, 2.6), rng.uniform(-1.2, 1.4)])
    a = rng.uniform(0.01, 1.0, ms.n)
    x = M.equilibrium_state(ms, tuple(th), a, convention="hanging")
    return np.array([*th, *rng.uniform(-20.0, 20.0, 3), *x]), rng.uniform(0.0, 1.0, ms.n)


@pytest.mark.parametrize("ms", [RIGID, SET], ids=["rigid", "as_set"])
def test_plant_rhs_is_the_muscles_torques_through_the_arm(ms):
    """The compiled plant's rhs = (omega, arm3.accelerations under arm3.muscles.dynamics'
    torques, the muscle states' rates) at random states, and the numeric forms agree."""
    plant = MT.muscle_plant(ms)
    assert (plant.nx, plant.nu) == (6 + ms.n_states, ms.n)
    x, u = ca.SX.sym("x", plant.nx), ca.SX.sym("u", plant.nu)
    k = ca.DM(O.arm_constants(LOADED))
    f = ca.Function("f", [x, u], [ca.vertcat(*plant.rhs(x, u, k, ca))])
    fast, floats = MT.casadi_rhs(ms, LOADED), MT.muscle_rhs(ms, LOADED)
    rng = np.random.default_rng(7)
    for _ in range(5):
        y, e = _random_state(rng, ms)
        xd, tau, _ = M.dynamics(ms, y[:3], y[3:6], y[6:], e, convention="hanging")
        acc = arm3.accelerations(tuple(y[:3]), tuple(y[3:6]), tau, LOADED)
        want = np.array([*y[3:6], *acc, *xd])
        got = np.array(f(y, e)).ravel()
        assert np.allclose(got, want, rtol=1e-12, atol=1e-9 * np.abs(want).max())
        assert np.allclose(fast(0.0, y, e), floats(0.0, y, e), rtol=1e-12, atol=1e-9)


def test_rigid_variant_keeps_every_other_parameter():
    assert RIGID.n == SET.n and RIGID.n_states == SET.n and len(SET.compliant) > 0
    for a, b in zip(RIGID.muscles, SET.muscles):
        assert a.tendon == "rigid" and a.parameters == b.parameters and a.paths == b.paths
    assert MT.with_tendon(SET, "as_set") is SET
    with pytest.raises(ValueError, match="tendon"):
        MT.with_tendon(SET, "springy")


def test_start_is_relaxed_at_rest():
    x0 = MT.start_state(PROB)
    assert np.allclose(x0[:6], [*THROW.theta0, 0, 0, 0])
    assert np.allclose(x0[6:], [m.min_activation for m in RIGID.muscles])
    s = MT.muscle_start(PROB, 8, 5, 3)
    assert np.array_equal(s.x, MT.muscle_start(PROB, 8, 5, 3).x)  # seeded
    assert np.all((s.u >= 0) & (s.u <= 1)) and np.array_equal(s.x[0], x0)


@pytest.fixture(scope="module")
def solved():
    """A small throw (8 intervals, release in [0.1, 0.3] s), then the stage's dense-driven
    re-solves: (result, its dense solution, the first dense solution, re-solves)."""
    params = load_params(ROOT / "params.yaml")
    opts = O.IpoptSettings(tol=1e-8, max_iter=1500)
    res = MT.solve_muscle_throw(ADULT, PROB, O.Mesh(8, 4), opts=opts, hessian="limited-memory",
                                history=50)  # fmt: skip
    return MR.dense_refine(params, res, LOADED, PROB)


@pytest.mark.slow
def test_small_muscle_throw_meets_its_constraints_between_nodes(solved):
    res, d, first, resolves = solved
    assert res.status == "ok", res.message
    assert np.array_equal(res.x[0], MT.start_state(PROB))
    assert np.all(res.u >= -1e-8) and np.all(res.u <= 1 + 1e-8)
    assert THROW.release[0] - 1e-7 <= res.T <= THROW.release[1] + 1e-7
    assert np.diff(d.t).max() <= 1e-3 + 1e-12
    v = D.violations(d.arm, PROB.ranges, None, None)
    assert max(v.values()) <= math.radians(0.1)
    before = max(D.violations(first.arm, PROB.ranges, None, None).values())
    assert resolves == 0 or before > math.radians(0.1)  # a re-solve only where it failed
    assert MT.activation_violation(d, RIGID) <= 1e-6
    # The dense torques are the muscles' at the dense states (independent float path).
    tau, _ = MT.forces_at(RIGID, LOADED, d.x[::50], d.e[::50])
    assert np.allclose(tau, d.tau[::50], rtol=1e-12, atol=1e-9)
    # The transcription's own integration error: a continuous DOP853 run ends near the OCP.
    end = MT.reintegrate(res, LOADED, PROB, tol=1e-11)
    speed = MT.release_outcome(end, LOADED, PROB)[0]
    assert speed == pytest.approx(res.quantities["release_speed"], rel=1e-2)
    q = res.quantities
    assert q["range"] == pytest.approx(q["range_check"], rel=1e-5)


@pytest.mark.slow
def test_muscle_ssp_runs_as_a_file_and_reproduces_the_ocp(solved, tmp_path):
    """throw_muscles.ssp of the small throw, run by ssp_run.py (libcosimpy only) in a fresh
    interpreter: every connector has a unit, the step is in the SSD, the gains are bound,
    and the release speed is within 1 % of the OCP's."""
    import xml.etree.ElementTree as ET
    import zipfile

    need_cc()
    res = solved[0]
    params = load_params(ROOT / "params.yaml")
    arm = build_native(2, tmp_path / "Arm3Native_fmi2.fmu")
    d = MT.dense_solution(res, LOADED, PROB, spacing=params.ocp.muscles.ssp.step, tol=1e-11)
    path = tmp_path / "throw_muscles.ssp"
    with_body = dataclasses.replace(params.ocp.muscles, body="adult")
    params = dataclasses.replace(params, ocp=dataclasses.replace(params.ocp, muscles=with_body))
    fmus, meta = MC.build(params, res, d, LOADED, PROB, arm, tmp_path)
    MC.write_archive(path, meta["ssd"], fmus)
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    ns = {"ssd": MC.SSD_NS, "ssc": MC.SSC_NS}
    reals = root.findall(".//ssd:Connector/ssc:Real", ns)
    assert reals and all(r.get("unit") for r in reals)
    assert len(root.findall(".//ssd:Connection", ns)) == 6 + 6 + RIGID.n + 3
    names = {p.get("name") for p in root.iter(f"{{{MC.SSV_NS}}}Parameter")}
    assert {"Kp1", "Kd3", "theta1_0", "omega3_0", "m3", "hanging"} <= names
    row = MC.ssp_row(MC.run_ssp_file(path), res, LOADED, PROB, meta["steps"])
    assert row["status"] == "ok", row["message"]
    assert row["speed_rel"] <= params.ocp.muscles.ssp.match_tol


@pytest.mark.slow
def test_a_failed_solve_is_a_row_without_a_motion_log(tmp_path):
    params = load_params(ROOT / "params.yaml")
    m = dataclasses.replace(params.ocp.muscles, max_iter=1, intervals=4,
                            multistart=dataclasses.replace(params.ocp.muscles.multistart,
                                                           starts=1))  # fmt: skip
    params = dataclasses.replace(params, ocp=dataclasses.replace(params.ocp, muscles=m,
                                                                 workers=1))  # fmt: skip
    out = MR.run(params)
    row = out["table"].iloc[0]
    assert row.status == "failed" and "Maximum_Iterations" in row.message
    assert out["traj"] is None and out["release"] is None
    assert out["dense"].t.size > 1  # the SSP (a DVC out) is still built, from the last iterate
    assert out["multistart"].status.tolist() == ["failed"]
    MR.write_mcap(out, params, tmp_path / "mcap")
    assert list((tmp_path / "mcap").iterdir()) == []


def _report_tables():
    import pandas as pd

    m = {"problem": "muscle throw", "body": "adult", "convention": "hanging", "status": "ok",
         "message": "Solve_Succeeded", "muscles": 18, "release_T": 0.5, "release_speed": 14.0,
         "release_angle": 0.8, "range": 20.0, "dense_resolves": 1, "substeps_max": 8,
         "activation_violation": 1e-9, "reint_dtheta": 0.02, "reint_speed": 13.9}  # fmt: skip
    t = {"problem": "throw", "body": "adult", "status": "ok", "release_T": 0.45,
         "release_speed": 28.0, "release_angle": 0.8, "range": 60.0}  # fmt: skip
    for i, (a, b) in enumerate(((10.0, 12.0), (30.0, 70.0), (50.0, 150.0)), 1):
        m |= {f"peak_rate{i}": a, f"peak_tau{i}": 5.0 * i, f"peak_power{i}": 100.0 * i,
              f"angle_violation{i}_first": 0.01 * i, f"angle_violation{i}": 1e-4 * i}  # fmt: skip
        t |= {f"peak_rate{i}": b, f"peak_tau{i}": 9.0 * i, f"peak_power{i}": 900.0 * i}
    m |= {"peak_force_BRA": 900.0, "peak_force_DELT1": 950.0}
    ms = pd.DataFrame([{"body": "adult", "start": i, "status": "ok", "objective": -20.0 + 1e-6 * i,
                        "range": 20.0, "release_speed": 14.0} for i in range(2)])  # fmt: skip
    ssp = pd.DataFrame([{"status": "ok", "message": "", "step": 1e-3, "release_speed": 14.1,
                         "ocp_speed": 14.0, "speed_rel": 0.1 / 14.0, "range": 20.2,
                         "ocp_range": 20.0}])  # fmt: skip
    return pd.DataFrame([m]), pd.DataFrame([t]), ms, ssp


def test_muscle_report_sentences_come_from_the_tables():
    from study.ocp.muscle_report import muscle_block

    params = load_params(ROOT / "params.yaml")
    table, throws, ms, ssp = _report_tables()
    text = muscle_block(params, table, ms, ssp, throws)
    assert "| adult | muscles | ok | 0.500 | 14.00 |" in text
    assert "| adult | torques | ok | 0.450 | 28.00 |" in text
    assert "50% of the torque-driven 28.0 m/s" in text and "lower at every joint" in text
    assert "DELT1's 950 N" in text
    assert f"{math.degrees(0.03):.3f} deg before" in text and "after 1 dense-driven" in text
    assert "best found from 2 starts" in text and "100 % within" in text
    assert "relative difference 7.1e-03, within 1%" in text
    assert "upper end of its interval" in text  # T = 0.5 = ocp.throw.release[1]
    failed = table.assign(status="failed", message="Infeasible_Problem_Detected")
    text = muscle_block(params, failed, ms.assign(status="failed"), None, throws)
    assert "failed: Infeasible_Problem_Detected" in text and "50%" not in text

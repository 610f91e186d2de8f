"""Real DVC in a temporary clone with a small params.yaml: repro, no-op repro, a report
template edit that reruns its report stage only, and two clean repros that are
byte-identical (parquet, MCAP) with study.record_wall_time off."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent

# One clone for the module: keep its tests on one xdist worker, in file order.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("pipeline")]


def sh(cmd, cwd):
    env = {**os.environ, "PATH": f"{VENV_BIN}{os.pathsep}{os.environ['PATH']}", "CI": "true"}
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"{cmd} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r.stdout + r.stderr


def outputs(repo: Path) -> dict[str, bytes]:
    files = sorted((repo / "data").rglob("*"))
    return {
        str(p.relative_to(repo)): p.read_bytes()
        for p in files
        if p.is_file() and (p.suffix in {".parquet", ".mcap", ".json", ".csv"})
    }


@pytest.fixture(scope="session")
def clone(tmp_path_factory):
    repo = tmp_path_factory.mktemp("pipeline") / "repo"
    sh(["git", "clone", "-q", str(ROOT), str(repo)], cwd=repo.parent)
    raw = yaml.safe_load((repo / "params.yaml").read_text())
    raw["study"]["record_wall_time"] = False
    raw["ivp"]["cases"] = {k: raw["ivp"]["cases"][k] for k in ("I-1", "I-2")}
    raw["bvp"]["cases"] = {"II-1": raw["bvp"]["cases"]["II-1"]}
    raw["bvp"]["phases"] = [1]
    raw["bvp"]["guesses"] = {}
    for prof in raw["bvp"]["search"]["profiles"].values():  # the search: II-1 only, tiny
        prof["multistart"]["rows"] = {"II-1": {"starts": 64, "newton_starts": 2, "box": 80.0}}
    g = raw["grids"]  # the report depends on the grid stages, so keep them, but tiny
    # The grid report summarises I-2 at T = 1 s in both conventions, so keep those.
    g.update(
        cases=["I-2"], conventions=["upright", "hanging"], ftle_horizons=[0.5, 1], fmu_sample=2
    )
    g.update(mcap_members=1, workers=2)
    g["initial"].update(horizon=1.0, directions=2, deltas={"min": 1e-8, "max": 1e-4, "count": 2})
    g["torque"].update(horizon=1.0, joints=[1], kinds=["constant"], signs=[1])
    g["torque"]["amplitudes"] = {"min": 1e-2, "max": 1e-2, "count": 1}
    g["body"].update(horizon=1.0, fields=["m1"], rel=[0.01], samples=2)
    g["bvp"].update(cases=["II-1"], tf=[0.1], thetaf_deltas=[0], phases=[1], shooting_tf=[0.1])
    g["bvp"]["collocation_guesses"] = [[1, 1, 1]]
    o = raw["ocp"]  # the ocp stage, tiny: one throw on a coarse mesh, one reach per convention
    o["throw"].update(bodies=["adult"], intervals=10)
    o["reach"].update(cases=["II-1"], intervals=8)
    o["throw"].update(substeps=4)
    o["refine"].update(levels=3)
    o["closed_loop"].update(body_rel=[0.01], body_samples=2, initial_samples=2, seeds=2)
    raw["models"].update(files=["models/double_pendulum.yaml"], conventions=["hanging"], tf=0.2)
    (repo / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    first = sh(["dvc", "repro"], cwd=repo)
    return repo, first, outputs(repo)


def test_repro_runs_every_stage_and_writes_outputs(clone):
    repo, log, files = clone
    for stage in (
        "fmu",
        "ivp",
        "ivp_report",
        "bvp",
        "bvp_search",
        "bvp_report",
        "grids",
        "grids_bvp",
        "t_pred",
        "grids_report",
        "ocp",
        "ocp_report",
        "crosscheck",
        "crosscheck_report",
        "models",
        "models_report",
        "report",
    ):
        assert f"Running stage '{stage}'" in log
    assert "ivp I-1" in log and "bvp II-1" in log  # per-case progress lines
    ivp = pd.read_parquet(repo / "data/tables/ivp.parquet")
    bvp = pd.read_parquet(repo / "data/tables/bvp.parquet")
    assert set(ivp.solver) >= {"fmu", "dopri5", "ode45_like"} and ivp.wall_s.isna().all()
    fmu = ivp[ivp.solver == "fmu"]
    assert len(fmu) == 4 and (fmu.status == "ok").all() and fmu.energy_drift.max() < 1e-8
    # II-1 in both conventions: every run at the study's tolerances converges and verifies.
    assert set(bvp.convention) == {"upright", "hanging"}
    tight = bvp[bvp.role != "convergence"]
    assert tight.converged.all() and tight.verified.all() and tight.verify_error.max() <= 1e-6
    # The reviewer's check on the stage's own output: every verified run's stored
    # trajectory re-integrates sample to sample under scipy DOP853 (rtol 1e-12) and meets
    # its boundary conditions.
    import arm3

    from tests.study.bvp.test_runs import reintegrate_sample_to_sample

    traj = pd.read_parquet(repo / "data/tables/bvp_trajectories.parquet")
    for r in tight.itertuples():
        g = traj[traj.run_id == r.run_id]
        p = arm3.ArmParameters(convention=r.convention)
        assert reintegrate_sample_to_sample(g, p) < 1e-6, r.run_id
        assert abs(g.theta3.iloc[-1] - 0.25 * 3.141592653589793) < 1e-6
    assert (repo / "data/report/REPORT.md").read_text().count("M22") >= 1
    models = pd.read_parquet(repo / "data/tables/models.parquet")
    assert list(models.model) == ["double_pendulum"] and (models.status == "ok").all()
    assert "## Other bodies from model files" in (repo / "data/report/REPORT.md").read_text()
    metrics = sh(["dvc", "metrics", "show"], cwd=repo)
    assert "max_energy_drift_fmu" in metrics and "max_verify_error_verified" in metrics
    from tests.study.io.test_mcap import check_mcap_against_rows

    cols = {f"{n}_f": n for n in ("theta1", "theta2", "theta3", "omega1", "omega2", "omega3")}
    check_mcap_against_rows(repo / "data/mcap/ivp", ivp, cols)
    # BVP logs: the last logged state is the solution's end state in the trajectory table.
    last = pd.read_parquet(repo / "data/tables/bvp_trajectories.parquet").groupby("run_id").last()
    bvp = bvp[bvp.mcap != ""]  # the paper's runs and the first run of each branch
    assert len(bvp) >= 2
    runs = [m.removesuffix(".mcap") for m in bvp.mcap]
    bvp_f = bvp.assign(**{col: last.loc[runs, n].to_numpy() for col, n in cols.items()})
    check_mcap_against_rows(repo / "data/mcap/bvp", bvp_f, cols)


def test_the_ssp_file_as_is_reproduces_the_ocp_release_speed(clone, tmp_path):
    """data/ssp/throw.ssp, loaded as it stands by a fresh interpreter that imports
    libcosimpy only (study/ocp/ssp_run.py), releases the ball within 1 % of the OCP's speed;
    both FMUs in it are native (no Python inside)."""
    import zipfile

    import arm3

    from study.ocp.cosim import throw_outcome
    from study.ocp.runs import bodies, throw_problem
    from study.params import load_params

    repo, _, _ = clone
    ssp = repo / "data/ssp/throw.ssp"
    with zipfile.ZipFile(ssp) as z:
        fmus = sorted(n for n in z.namelist() if n.endswith(".fmu"))
    assert fmus == ["resources/Arm3Native_fmi2.fmu", "resources/Arm3TrackerNative.fmu"]
    out = tmp_path / "run.json"
    sh([sys.executable, str(repo / "study/ocp/ssp_run.py"), str(ssp), str(out)], cwd=tmp_path)
    run = json.loads(out.read_text())
    assert run["status"] == "ok", run["message"]
    y = [run["values"][f"arm.{n}"][-1] for n in arm3.STATE_NAMES]
    params = load_params(repo / "params.yaml")
    body = params.ocp.closed_loop.body
    arm = bodies(params)[body].replace(convention=arm3.HANGING)  # the throw's convention
    speed, range_m = throw_outcome(y, arm, throw_problem(params))
    ocp = pd.read_parquet(repo / "data/tables/ocp.parquet")
    want = ocp[(ocp.problem == "throw") & (ocp.body == body)].iloc[0]
    assert abs(speed - want.release_speed) <= 0.01 * want.release_speed
    assert abs(range_m - want.range) <= 0.01 * want.range
    robust = pd.read_parquet(repo / "data/tables/ocp_robustness.parquet")
    assert set(robust.grid) == {"body", "torque", "initial"} and (robust.seeds == 2).all()
    assert "nothing here tests the paper's claim" in (repo / "data/report/REPORT.md").read_text()


def test_second_repro_is_a_noop(clone):
    repo, _, _ = clone
    log = sh(["dvc", "repro"], cwd=repo)
    assert "Running stage" not in log
    assert "Data and pipelines are up to date" in log


def test_a_report_template_edit_reruns_that_report_stage_only(clone):
    """Prose is not code: editing Table II's template reruns bvp_report (and the assembly
    that reads its section), no computation."""
    repo, _, _ = clone
    tpl = repo / "study" / "bvp" / "report.md"
    text = tpl.read_text()
    tpl.write_text(text.replace("## Table II:", "## Table II (edited):", 1))
    try:
        status = json.loads(sh(["dvc", "status", "--json"], cwd=repo).strip().splitlines()[-1])
        assert set(status) == {"bvp_report"}, status
        ran = re.findall(r"Running stage '(\w+)'", sh(["dvc", "repro"], cwd=repo))
        assert ran == ["bvp_report", "report"], ran
        assert "## Table II (edited):" in (repo / "data/report/REPORT.md").read_text()
    finally:
        tpl.write_text(text)
        sh(["dvc", "repro"], cwd=repo)


def test_clean_repro_is_byte_identical(clone):
    repo, _, before = clone
    shutil.rmtree(repo / "data")
    (repo / "dvc.lock").unlink()
    sh(["dvc", "repro"], cwd=repo)
    after = outputs(repo)
    assert sorted(after) == sorted(before)
    differ = [k for k in before if before[k] != after[k]]
    assert differ == []
    assert any(k.endswith(".mcap") for k in after) and any(k.endswith(".parquet") for k in after)

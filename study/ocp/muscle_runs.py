"""The ``ocp_muscles`` stage's work: the muscle-driven throw's multistart, the best start's
dense check and dense-driven re-solves, its tables.

``run(params)`` solves ``ocp.muscles.multistart.starts`` level-0 starts
(``muscle_throw.muscle_start``) on ``ocp.executor``, takes the best (lowest objective;
ties: lowest index), re-integrates it densely (DOP853, <= ``ocp.replay.dense_spacing``),
re-solves it warm with doubled substeps where a joint limit is passed by more than
``ocp.replay.angle_tol`` (at most ``ocp.replay.dense_levels`` times) and returns:

- ``table``: one row (status, message, objective, iterations, mesh, release and range as
  the torque throw's, the dense joint-limit excess before and after the re-solves
  ``angle_violation{i}_first`` / ``angle_violation{i}`` [rad], ``activation_violation``
  [-], dense peaks of joint rates [rad/s], torques [N m], powers [W] and every muscle's
  peak force ``peak_force_<m>`` [N]);
- ``traj``: the dense solution (theta, omega, tau, a_<m>, e_<m>, F_<m>);
- ``multistart``: one row per start; ``release``: the release-timing rows;
- ``result``, ``loaded``, ``prob``, ``dense``: the best OcpResult (unrounded), the arm with
  the ball, the problem and the final dense solution (for the SSP and the MCAP log; for a
  failed solve, of IPOPT's last iterate: the SSP only).

A failed solve is a row with status "failed" and IPOPT's message (no motion log).
"""

from __future__ import annotations

import math

import arm3
import numpy as np
import pandas as pd
from arm3 import muscles as M
from arm3.names import INPUT_NAMES, STATE_NAMES

from study.grids.executors import run_tasks
from study.ocp import ball as B
from study.ocp import dense as D
from study.ocp import muscle_throw as MT
from study.ocp import transcription as O
from study.ocp.runs import bodies, round_frame, throw_problem

PROBLEM = "muscle throw"


def problem(params) -> MT.MuscleThrowProblem:
    """The ``MuscleThrowProblem`` of ``ocp.muscles`` (posture, ranges, ball: ``ocp.throw``'s)."""
    m = params.ocp.muscles
    ms = MT.with_tendon(M.load(m.muscle_set), m.tendon)
    return MT.MuscleThrowProblem(throw_problem(params), ms, m.effort_weight)


def body(params) -> arm3.ArmParameters:
    """The bare arm of ``ocp.muscles.body`` (hanging)."""
    return bodies(params)[params.ocp.muscles.body].replace(convention=arm3.HANGING)


def first_mesh(params) -> O.Mesh:
    m = params.ocp.muscles
    return O.Mesh(m.intervals, m.substeps, "rk4")


def _solve(params, prob, mesh, guess) -> O.OcpResult:
    m = params.ocp.muscles
    opts = O.IpoptSettings(tol=params.ocp.ipopt.tol, max_iter=m.max_iter)
    return MT.solve_muscle_throw(body(params), prob, mesh, body=m.body, opts=opts, guess=guess,
                                 hessian=m.hessian, history=m.history, problem=PROBLEM)  # fmt: skip


def solve_start(args) -> tuple[O.OcpResult, dict]:
    """Start ``index`` (``args`` = (params, index)): the level-0 solve and its
    ``ocp_muscles_multistart.parquet`` row."""
    params, index = args
    prob = problem(params)
    mesh = first_mesh(params)
    ms = params.ocp.muscles.multistart
    res = _solve(params, prob, mesh, MT.muscle_start(prob, mesh.intervals, ms.seed, index))
    q = res.quantities
    row = {"body": res.body, "start": index, "status": res.status, "message": res.message,
           "objective": res.objective, "iterations": res.iterations, "T": res.T,
           "release_speed": q["release_speed"], "range": q["range"]}  # fmt: skip
    return res, row


def _dense(params, res, loaded, prob) -> MT.MuscleDense:
    rp = params.ocp.replay
    return MT.dense_solution(res, loaded, prob, spacing=rp.dense_spacing, tol=rp.reint_tol)


def dense_refine(params, res, loaded, prob):
    """(result, its dense solution, the first dense solution, re-solves run): ``res``
    re-solved warm with doubled substeps in every interval whose dense joint angles pass
    the ranges by more than ``replay.angle_tol``, at most ``replay.dense_levels`` times."""
    rp, cap = params.ocp.replay, params.ocp.refine.max_substeps
    d = first = _dense(params, res, loaded, prob)
    resolves = 0
    for _ in range(rp.dense_levels):
        bad = D.violating_intervals(d.arm, res, prob.ranges, rp.angle_tol)
        if res.status != "ok" or not bad.any():
            break
        sub = tuple(min(cap, 2 * s) if b else s for s, b in zip(res.mesh.substeps, bad))
        mesh = O.Mesh(res.mesh.intervals, sub, res.mesh.scheme)
        if mesh == res.mesh:
            break
        again = _solve(params, prob, mesh, res)
        resolves += 1
        again.iterations += res.iterations
        res = again
        d = _dense(params, res, loaded, prob)
    return res, d, first, resolves


def table_row(res: O.OcpResult, d: MT.MuscleDense, first: MT.MuscleDense, prob, resolves: int,
              params, loaded) -> dict:  # fmt: skip
    """The ``ocp_muscles.parquet`` row of the (refined) best start (``loaded``: the arm with
    the ball)."""
    ms = prob.muscles
    row = {
        "problem": res.problem, "body": res.body, "convention": res.convention,
        "status": res.status, "message": res.message, "objective": res.objective,
        "iterations": res.iterations, "dense_resolves": resolves,
        "wall_s": res.wall_s if params.study.record_wall_time else math.nan,
        "intervals": res.mesh.intervals, "scheme": res.mesh.scheme,
        "substeps_min": min(res.mesh.substeps), "substeps_max": max(res.mesh.substeps),
        "total_substeps": res.mesh.total_substeps, "hessian": params.ocp.muscles.hessian,
        "tendon": params.ocp.muscles.tendon, "muscles": ms.n, "T": res.T,
        "constraint_violation": res.constraint_violation,
        "ball_mass": prob.throw.ball.mass, "drag_coefficient": prob.throw.ball.drag_coefficient,
        **{k: float(v) for k, v in res.quantities.items()},
    }  # fmt: skip
    end = MT.reintegrate(res, loaded, prob, tol=params.ocp.replay.reint_tol)
    row["reint_dtheta"] = float(np.abs(end[:3] - res.x[-1, :3]).max())
    row["reint_speed"] = MT.release_outcome(end, loaded, prob)[0]
    before = D.violations(first.arm, prob.ranges, None, None)
    row.update({f"{k}_first": v for k, v in before.items()})
    row.update(D.violations(d.arm, prob.ranges, None, None))
    row["activation_violation"] = MT.activation_violation(d, ms)
    row["activation_violation_first"] = MT.activation_violation(first, ms)
    row.update(D.peaks(d.arm), **node_rates(res))
    for i, name in enumerate(ms.names):
        row[f"peak_force_{name}"] = float(np.abs(d.F[:, i]).max())
    return row


def node_rates(res: O.OcpResult) -> dict:
    """Peak |joint rate| at the nodes only, ``peak_rate{i}_nodes`` [rad/s] (beside the
    dense peaks)."""
    om = res.x[:, 3:6]
    r = np.column_stack([om[:, 0], om[:, 1] - om[:, 0], om[:, 2] - om[:, 1]])
    return {f"peak_rate{i + 1}_nodes": float(np.abs(r[:, i]).max()) for i in range(3)}


def failed_row(res: O.OcpResult, params) -> dict:
    """A failed best start: status, message and what IPOPT returned; no dense check."""
    return {"problem": res.problem, "body": res.body, "convention": res.convention,
            "status": res.status, "message": res.message, "objective": res.objective,
            "iterations": res.iterations, "intervals": res.mesh.intervals,
            "T": res.T, "tendon": params.ocp.muscles.tendon}  # fmt: skip


def trajectory(res: O.OcpResult, d: MT.MuscleDense, ms: M.MuscleSet) -> pd.DataFrame:
    """The dense solution as rows: t, theta1..3, omega1..3, tau1..3 [N m], a_<m>, e_<m>,
    F_<m> [N]."""
    cols = {"problem": res.problem, "body": res.body, "convention": res.convention, "t": d.t}
    cols.update({n: d.x[:, i] for i, n in enumerate(STATE_NAMES)})
    cols.update({n: d.tau[:, i] for i, n in enumerate(INPUT_NAMES)})
    for i, m in enumerate(ms.names):
        cols[f"a_{m}"] = d.x[:, 6 + i]
        cols[f"e_{m}"] = d.e[:, i]
        cols[f"F_{m}"] = d.F[:, i]
    return pd.DataFrame(cols)


def best_start(results: list[O.OcpResult]) -> O.OcpResult:
    """The successful start with the lowest objective (ties: the lowest index); without
    one, start 0 (a failed row)."""
    ok = [r for r in results if r.status == "ok"]
    return min(ok, key=lambda r: r.objective) if ok else results[0]


def run(params) -> dict:
    """See the module docstring."""
    o, m = params.ocp, params.ocp.muscles
    tasks = [(params, i) for i in range(m.multistart.starts)]
    done = run_tasks(solve_start, tasks, executor=o.executor, workers=o.workers,
                     desc="ocp_muscles")  # fmt: skip
    prob = problem(params)
    loaded = B.carrying(body(params), prob.throw.ball)
    res = best_start([r for r, _ in done])
    out = {"multistart": round_frame(pd.DataFrame([row for _, row in done]), o.round_digits),
           "prob": prob, "loaded": loaded}  # fmt: skip
    if res.status != "ok":
        # No motion log and no dense row; the dense solution of IPOPT's last iterate still
        # builds the SSP file (a DVC out), whose row then says the OCP failed.
        out.update(table=pd.DataFrame([failed_row(res, params)]), traj=None, release=None,
                   result=res, dense=_dense(params, res, loaded, prob))  # fmt: skip
        return out
    res, d, first, resolves = dense_refine(params, res, loaded, prob)
    row = table_row(res, d, first, prob, resolves, params, loaded)
    timing = MT.release_sensitivity(res, loaded, prob, o.throw.release_offsets, o.replay.reint_tol)
    out.update(
        table=round_frame(pd.DataFrame([row]), o.round_digits),
        traj=round_frame(trajectory(res, d, prob.muscles), o.round_digits),
        release=round_frame(pd.DataFrame(timing), o.round_digits),
        result=res, dense=d,
    )  # fmt: skip
    return out


def or_empty(df: pd.DataFrame | None) -> pd.DataFrame:
    """``df``, or an empty table where a failed solve left none."""
    return df if df is not None else pd.DataFrame({"problem": pd.Series(dtype=str)})


def write_mcap(out: dict, params, out_dir) -> None:
    """One MCAP log (with its layout) of the solved throw under ``out_dir``, atomically: the
    dense states, the muscles' joint torques, every activation, excitation and force on the
    ``/arm/state`` plot channel, the table row as metadata. A failed solve writes none."""
    from study.io import atomic_dir
    from study.io.mcap import Extra, write_trajectory_mcap
    from study.ocp.runs import mcap_solver

    with atomic_dir(out_dir) as dest:
        traj = out["traj"]
        if traj is None:
            return
        row = out["table"].iloc[0]
        meta = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        meta = {k: (v.item() if hasattr(v, "item") else v) for k, v in meta.items()}
        extra = {}
        for m in out["prob"].muscles.names:
            extra[f"a_{m}"] = Extra(traj[f"a_{m}"].to_numpy(), "1", panel="activation")
            extra[f"e_{m}"] = Extra(traj[f"e_{m}"].to_numpy(), "1", panel="excitation")
            extra[f"F_{m}"] = Extra(traj[f"F_{m}"].to_numpy(), "N", panel="muscle force")
        write_trajectory_mcap(
            dest / f"muscle_throw_{row.body}_{row.convention}.mcap",
            t=traj.t.to_numpy(),
            y=traj[list(STATE_NAMES)].to_numpy().T,
            p=out["loaded"],
            metadata={"ocp": meta, **mcap_solver(row.problem, row.body, row, params.ocp)},
            family="ocp",
            view=params.viewer.log,
            extra=extra,
            torques=traj[list(INPUT_NAMES)].to_numpy().T,
            converged=True,
            verified=None,
        )

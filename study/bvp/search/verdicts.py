"""What the ``bvp_search`` stage reads and states besides its tables: the upright seeds of
the gravity paths (from the ``bvp`` stage's tables) and the per-row verdicts (metrics).

A verdict is either "N verified branches" with the least-energy branch, or "none found by
this search" with the effort spent on that row: never "has no solution".
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from arm3.names import STATE_NAMES, UPRIGHT

from study.bvp.tables import OMEGA0
from study.params import Params
from study.params.bvp_search import PATH_KINDS

NONE_FOUND = "none found by this search"


def upright_seeds(params: Params, table_path, traj_path) -> dict:
    """{case id: [(t (m,) [s], y (6, m)), ...]}: the first run of every verified upright
    branch in ``bvp.parquet`` (convergence-study runs excluded), with its stored
    trajectory; empty unless the profile has gravity paths."""
    if "gravity" not in params.bvp.search.paths:
        return {}
    t = pd.read_parquet(table_path)
    v = t[(t.convention == UPRIGHT) & (t.branch >= 0) & (t.role != "convergence")]
    first = v.groupby(["case", "branch"], sort=False).head(1)
    traj = pd.read_parquet(traj_path)
    traj = traj[traj.run_id.isin(set(first.run_id))]
    by_id = dict(list(traj.groupby("run_id", sort=False)))
    out: dict = {}
    for r in first.itertuples():
        d = by_id[r.run_id].sort_values("t")
        out.setdefault(r.case, []).append((d.t.to_numpy(), d[list(STATE_NAMES)].to_numpy().T))
    return out


def row_effort(effort: pd.DataFrame, case: str, convention: str) -> dict:
    """The effort spent on one row: its own methods plus every path that marks it."""
    e = effort[effort.convention == convention]
    on_path = e.kind.isin(PATH_KINDS)
    own = e[~on_path & (e.cases == case)]
    paths = e[on_path & e.cases.str.split(", ").apply(lambda c: case in c)]
    return {
        "screened": int(own.screened.sum()),
        "newton_starts": int(own.newton_starts.sum()),
        "newton_runs": int(own.newton_runs.sum()),
        "paths": [str(m) for m in paths.method],
        "curves": int(paths.curves.sum()),
        "continuation_steps": int(paths.steps_accepted.sum() + paths.steps_rejected.sum()),
        "phase_counts": sorted({str(p) for p in pd.concat([own.phases, paths.phases])}),
        "integrations": int(own.integrations.sum() + paths.integrations.sum()),
        "wall_s": _wall(pd.concat([own.wall_s, paths.wall_s])),
    }


def _wall(values: pd.Series) -> float | None:
    total = float(values.sum(min_count=1))
    return None if math.isnan(total) else total


def _verdict(n: int) -> str:
    return NONE_FOUND if n == 0 else f"{n} verified branch" + ("es" if n > 1 else "")


def verdicts(branches: pd.DataFrame, effort: pd.DataFrame, params: Params) -> pd.DataFrame:
    """``verdict_rows`` as a table."""
    return pd.DataFrame(verdict_rows(branches, effort, params))


def verdict_rows(branches: pd.DataFrame, effort: pd.DataFrame, params: Params) -> list[dict]:
    """One row per (case, convention): the verdict, branch count, the least-energy
    branch (kinetic energy at t = 0 [J], omega(0) [rad/s], max |omega| [rad/s], how often
    and by what it was found), the branch that collocation from the paper's guess found
    and the one Newton from the flat guess found (-1: none), and the row's effort."""
    out = []
    b = branches
    for conv in params.bvp.search.conventions:
        for case in params.bvp.cases:
            g = b[(b.case == case.case) & (b.convention == conv)].sort_values("branch")
            eff = row_effort(effort, case.case, conv)
            paper = g.branch[g.paper_guess]
            flat = g.branch[g.found_by.str.split("; ").apply(lambda m: "flat" in m)]
            best = g.iloc[0] if len(g) else None
            out.append({
                "case": case.case,
                "convention": conv,
                "verdict": _verdict(len(g)),
                "branches": int(len(g)),
                "least_kinetic_energy_0": float(g.kinetic_energy_0.iloc[0]) if len(g) else None,
                "least_energy_omega0": [float(g[c].iloc[0]) for c in OMEGA0] if len(g) else None,
                "least_energy_max_abs_omega": None if best is None else float(best.max_abs_omega),
                "least_energy_found_count": None if best is None else int(best.found_count),
                "least_energy_found_by": None if best is None else str(best.found_by),
                "paper_guess_branch": int(paper.iloc[0]) if len(paper) else -1,
                "flat_guess_branch": int(flat.iloc[0]) if len(flat) else -1,
                **{f"effort_{k}": v for k, v in eff.items()},
            })  # fmt: skip
    return out


def metrics(res, params: Params, wall: float) -> dict:
    """DVC metrics: the profile, candidate counts and every row's verdict with its
    effort; the stage's wall time [s] only when ``study.record_wall_time``."""
    t = res.table
    rows = verdict_rows(res.branches, res.effort, params)
    return {
        "profile": params.bvp.search.profile,
        "candidates": int(len(t)),
        "candidates_verified": int(t.verified.sum()),
        "branches": int(len(res.branches)),
        "max_verify_error_verified": float(t.verify_error[t.verified].max())
        if t.verified.any()
        else None,
        "wall_s": float(wall) if params.study.record_wall_time else None,
        "rows": {f"{r['case']} {r['convention']}": _plain(r) for r in rows},
    }


def _plain(d: dict) -> dict:
    """JSON-safe values: numpy scalars as Python ones, NaN (no branch) as null."""
    out = {}
    for k, v in d.items():
        v = v.item() if isinstance(v, np.generic) else v
        out[k] = None if isinstance(v, float) and math.isnan(v) else v
    return out

"""The predictability horizon over integrators and tolerance pairs (issue 19).

t_pred of one (case, convention, integrator, rtol) is the first output time at which the
case's unperturbed reference run, integrated by that integrator at rtol = atol and at 10x
tighter ones, differs by more than ``grids.threshold`` [rad] in some angle (inf: never
within the horizon). It belongs to the integrator and its tolerances, not to the arm: the
upright arm's errors grow like exp(FTLE t), so a more accurate integration parts later.
This module states it for every integrator of ``grids.t_pred_integrators`` at every pair
of the grid's rtol and ``grids.t_pred_rtols``, so that the report gives its range:

* ``dopri5``: the compiled per-member DOPRI5 of the grids (``arm3.integrators.members``),
  the same integration as the grid stage's own t_pred;
* ``dop853``: scipy's DOP853 (``scipy.integrate.solve_ivp``, an 8th-order method and code
  nobody here wrote) on the plain-float right-hand side ``arm3.make_rhs``.

Cases that start from the same state share one integration (Table I's I-1 and I-2 do).
"""

from __future__ import annotations

from dataclasses import replace

import arm3
import numpy as np
import pandas as pd
from arm3.dynamics import coefficients
from scipy.integrate import solve_ivp

from study.params import GridsSettings

from . import engine
from .checks import parting_time
from .members import Case

LABELS = {
    "dopri5": "DOPRI5 (compiled, arm3.integrators.members)",
    "dop853": "DOP853 (scipy.integrate.solve_ivp)",
}
TIGHTER = 10.0  # each rtol against rtol / TIGHTER


def horizon(s: GridsSettings) -> float:
    """[s] the longest grid horizon: the one the grid stage's t_pred is read over."""
    return max(s.initial.horizon, s.torque.horizon, s.body.horizon)


def rtols(s: GridsSettings) -> list[float]:
    """The coarser rtol = atol of every pair: the grid's own, then ``t_pred_rtols``."""
    return [s.rtol, *(r for r in s.t_pred_rtols if r != s.rtol)]


def dop853_states(body: arm3.ArmParameters, y0, t: np.ndarray, rtol: float):
    """States (n, 6) [rad, rad/s] at t (n,) [s] from y0 (6,) by scipy's DOP853 at rtol = atol
    (its dense output at t), and the RHS evaluations; raises RuntimeError if it fails."""
    f = arm3.make_rhs(body)
    zero = (0.0, 0.0, 0.0)
    sol = solve_ivp(lambda tt, y: f(tt, y.tolist(), zero), (float(t[0]), float(t[-1])),
                    np.asarray(y0, dtype=float), method="DOP853", rtol=rtol, atol=rtol,
                    t_eval=t)  # fmt: skip
    if sol.status != 0:
        raise RuntimeError(f"DOP853 at rtol {rtol:g} failed: {sol.message}")
    return sol.y.T, int(sol.nfev)


def dopri5_states(s: GridsSettings, body: arm3.ArmParameters, y0: np.ndarray, t, rtol: float):
    """States (n, 6, C) of the columns y0 (6, C) by the grids' compiled DOPRI5 at rtol = atol,
    and the RHS evaluations (all columns)."""
    integ = engine.Integrator("dopri5", replace(s.tolerances(), rtol=rtol, atol=rtol), s.dt)
    coef = engine.stack([coefficients(body)] * y0.shape[1])
    z = np.zeros((3, y0.shape[1]))
    y, rhs, status = engine.integrate_columns(integ, coef, y0, t, z, z, (0.0, 0.0))
    if np.any(status != "ok"):
        raise RuntimeError(f"DOPRI5 at rtol {rtol:g} failed: {sorted(set(status))}")
    return y, rhs


def _states(s, body, name: str, y0: np.ndarray, t, rtol: float):
    """(n, 6, C) states of the integrator ``name`` and its RHS evaluations."""
    if name == "dopri5":
        return dopri5_states(s, body, y0, t, rtol)
    runs = [dop853_states(body, y0[:, j], t, rtol) for j in range(y0.shape[1])]
    return np.stack([y for y, _ in runs], axis=2), sum(n for _, n in runs)


def t_pred_table(s: GridsSettings, cases: list[Case], body: arm3.ArmParameters) -> pd.DataFrame:
    """One row per (case, convention, integrator, rtol): ``t_pred`` [s] (inf: never parts
    within ``horizon``), the pair ``rtol`` / ``rtol_tight`` [-] (= atol), the pair's
    largest difference at 1 s and at the horizon (max over the 6 states [rad, rad/s]),
    and ``rhs_group``: the RHS evaluations of both runs of every distinct start of that
    (convention, integrator, rtol), the cost of the row's group."""
    hz = horizon(s)
    t = engine.output_times(hz, s.output_interval)
    i1 = int(np.argmin(np.abs(t - min(1.0, hz))))
    starts = sorted({c.y0 for c in cases})
    y0 = np.array(starts, dtype=float).T
    rows = []
    for conv in s.conventions:
        p = body.replace(convention=conv)
        for name in s.t_pred_integrators:
            for r in rtols(s):
                a, na = _states(s, p, name, y0, t, r)
                b, nb = _states(s, p, name, y0, t, r / TIGHTER)
                d = np.abs(a - b)
                for c in cases:
                    j = starts.index(c.y0)
                    rows.append({
                        "case": c.case, "convention": conv, "integrator": name,
                        "integrator_label": LABELS[name], "rtol": r, "rtol_tight": r / TIGHTER,
                        "t_pred": parting_time(t, a[:, :, j], b[:, :, j], s.threshold),
                        "diff_1s": float(d[i1, :, j].max()),
                        "diff_horizon": float(d[-1, :, j].max()), "horizon": hz,
                        "rhs_group": int(na + nb),
                    })  # fmt: skip
    return pd.DataFrame(rows)


def metrics(table: pd.DataFrame, wall: float | None) -> dict:
    """t_pred [s] range per convention over every integrator and pair (null: never parts
    within the horizon), and per (convention, integrator, rtol)."""
    out: dict = {"range": {}, "by_pair": {}}
    for conv, g in table.groupby("convention", sort=False):
        fin = g.t_pred[np.isfinite(g.t_pred)]
        out["range"][conv] = [float(fin.min()), float(fin.max())] if len(fin) else None
        for (name, r, rt), h in g.groupby(["integrator", "rtol", "rtol_tight"], sort=False):
            f = h.t_pred[np.isfinite(h.t_pred)]
            key = f"{conv} {name} {r:g}/{rt:g}"
            out["by_pair"][key] = [float(f.min()), float(f.max())] if len(f) else None
    out["wall_s"] = wall
    return out

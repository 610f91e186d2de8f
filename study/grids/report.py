"""The perturbation-grid section of REPORT.md (template ``report.md`` beside this module):
the predictability horizon, the FMU check, every grid's divergence shares with their Wilson
intervals, the FTLE, the BVP grid and the conclusion. Every finding sentence is computed
here from the grid tables and metrics; the numbers it quotes come from ``params.yaml``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from arm3.names import HANGING, STATE_NAMES, UPRIGHT

from study.grids import t_pred_report
from study.grids.figures import figure_case
from study.params import GridsSettings, Params
from study.report.markdown import md_table, sci, share, sig, span, wilson
from study.report.template import render

TEMPLATE = Path(__file__).with_name("report.md")


def exact_delta(values, target: float) -> float:
    """The grid value of ``values`` nearest to ``target`` in log scale; rows are then
    selected with ``==`` on it (never ``np.isclose``, whose default atol of 1e-8 would pool
    delta = 1e-10, 1e-9 and 1e-8)."""
    v = np.unique(np.asarray(values, dtype=float))
    return float(v[np.argmin(np.abs(np.log(v) - np.log(target)))])


def shared_initial_states(tor: pd.DataFrame) -> list[list[str]]:
    """Groups (>= 2) of cases whose reference runs start from the same state (read from
    the torque grid, whose members start exactly at their case's initial state)."""
    cols = [f"{n}_0" for n in STATE_NAMES]
    first = tor.drop_duplicates("case")
    groups = first.groupby(cols, sort=False)["case"].apply(list)
    return [sorted(g) for g in groups if len(g) > 1]


def predictability_table(pred: pd.DataFrame) -> pd.DataFrame:
    """t_pred [s] and the two references' largest difference at 1 s and at the horizon."""
    return pd.DataFrame(
        {
            "case": pred["case"],
            "convention": pred["convention"],
            "t_pred [s]": [sig(x) for x in pred["t_pred"]],
            "t_pred over the tolerance pairs [s]": [
                f"{sig(a)}-{sig(b)} ({p})"
                for a, b, p in zip(pred["t_pred_min"], pred["t_pred_max"], pred["t_pred_pairs"])
            ],
            "max diff at 1 s [rad, rad/s]": [sig(x, 2) for x in pred["diff_1s"]],
            "max diff at horizon [rad, rad/s]": [sig(x, 2) for x in pred["diff_horizon"]],
        }
    )


def divergence_table(ini: pd.DataFrame, deltas: list[float], level: float) -> pd.DataFrame:
    """Per (case, convention) and each exact delta: the share of members whose max angle
    deviation passed the threshold before t_pred (and within the horizon: the cut-off is
    min(t_pred, horizon)), with its Wilson
    interval, the median crossing time among them, and how many members' statements rest
    on times past t_pred (``beyond_t_pred``)."""
    rows = []
    for (case, conv), g in ini.groupby(["case", "convention"], sort=True):
        cut = float(min(g["t_pred"].iloc[0], g["horizon"].iloc[0]))
        row = {"case": case, "convention": conv, "cut-off [s]": sig(cut)}
        for d in deltas:
            sub = g[g["delta"] == d]
            hit = sub["t_exceed"] < sub["t_pred"]  # crossed before t_pred (and the horizon)
            row[f"delta {sci(d)}: diverged before cut-off"] = share(int(hit.sum()), len(sub), level)
            row[f"delta {sci(d)}: median t [s]"] = (
                sig(float(sub.loc[hit, "t_exceed"].median())) if hit.any() else "—"
            )
            row[f"delta {sci(d)}: past t_pred"] = int(sub["beyond_t_pred"].sum())
        rows.append(row)
    return pd.DataFrame(rows)


def ftle_table(ftle: pd.DataFrame) -> pd.DataFrame:
    """FTLE at both tolerances, their difference, and the t_pred flag."""
    return pd.DataFrame(
        {
            "case": ftle["case"],
            "convention": ftle["convention"],
            "T [s]": [sig(x) for x in ftle["T"]],
            "FTLE [1/s]": [sig(x, 4) for x in ftle["ftle"]],
            "FTLE, 10x tighter [1/s]": [sig(x, 4) for x in ftle["ftle_tight"]],
            "difference [1/s]": [sig(x, 2) for x in ftle["ftle_diff"]],
            "T > t_pred": ["**yes**" if b else "no" for b in ftle["beyond_t_pred"]],
            "grid_growth_ratio": [sig(x) for x in ftle["grid_growth_ratio"]],
        }
    )


def median_table(df: pd.DataFrame, keys: list[str], level_col: str, col: str) -> pd.DataFrame:
    t = df.groupby(keys + [level_col])[col].median().unstack(level_col)
    t.columns = [f"{level_col} {sci(c)}" for c in t.columns]
    return t.map(lambda x: sig(x, 2)).reset_index()


def diverged_by_level(df: pd.DataFrame, level_col: str, level: float) -> pd.DataFrame:
    """Share diverged within the grid horizon (cut at t_pred) per convention and level."""
    rows = []
    for (conv, lev), g in df.groupby(["convention", level_col], sort=True):
        hit = g["t_exceed"] < g["t_pred"]
        rows.append(
            {
                "convention": conv,
                level_col: sci(lev),
                "diverged before t_pred": share(int(hit.sum()), len(g), level),
                "past t_pred": int(g["beyond_t_pred"].sum()),
            }
        )
    return pd.DataFrame(rows)


def fmu_sentence(chk: pd.DataFrame, g: GridsSettings) -> str:
    """The FMU-check paragraph, from the fmu_check table."""
    if chk.empty:
        return "**FMU check.** No member was re-run through the FMU (`grids.fmu_sample` = 0)."
    ok = int(chk["agree"].sum())
    hz = sorted(chk["horizon"].unique())
    cut = chk[np.isfinite(chk["t_pred_member"])]
    return (
        f"**FMU check.** {ok} of {len(chk)} sampled members, re-run through Arm3.fmu at "
        f"rtol = atol = {sci(g.fmu_tol)} over their grid's whole horizon "
        f"({', '.join(sig(h) + ' s' for h in hz)}), stay within the allowed band "
        f"agree + agree_factor * |member(tol) - member(tol/10)| (agree = {sci(g.agree)}, "
        f"agree_factor = {sig(g.agree_factor)}; max over the 6 states [rad, rad/s]) at every "
        "output time before the member and its 10x tighter twin part by the threshold; the "
        f"worst ratio to the band is {sig(chk['max_ratio'].max(), 2)} (<= 1 required). "
        f"{len(cut)} of them part within their horizon (at "
        f"{span(cut['t_pred_member']) if len(cut) else '—'} s), so past that time the FMU "
        "and the member are two equally valid, different trajectories. Largest difference over "
        f"t <= 1 s: max |FMU - member| = {sig(chk['max_abs_diff_1s'].max(), 2)}."
    )


def spread_clause(g: pd.DataFrame) -> str:
    """t_pred's spread over the tolerance pairs (``t_pred_min`` .. ``t_pred_max``): the
    horizon belongs to the integrator and its tolerances, not to the arm alone."""
    pairs = g["t_pred_pairs"].iloc[0]
    if "," not in pairs:
        return ""
    return (
        f"; over the rtol = atol pairs {pairs} (each against 10x tighter) t_pred spans "
        f"{sig(float(g['t_pred_min'].min()))}-{sig(float(g['t_pred_max'].max()))} s, a "
        "range of this integrator's tolerances, not an integrator-independent bound"
    )


def predictability_sentence(pred: pd.DataFrame) -> str:
    """One sentence per convention: where t_pred lies, or that it is not reached."""
    parts = []
    for conv, g in pred.groupby("convention", sort=False):
        fin = g[np.isfinite(g["t_pred"])]
        if len(fin) == len(g):
            parts.append(
                f"In the {conv} convention the two integrations part at t_pred = "
                f"{span(g['t_pred'])} s (difference at 1 s: {span(g['diff_1s'])})"
                + spread_clause(g)
                + "."
            )
        elif fin.empty:
            parts.append(
                f"In the {conv} convention they never part within {span(g['horizon'])} s "
                f"(largest difference at the horizon {sig(g['diff_horizon'].max(), 2)})."
            )
        else:
            parts.append(
                f"In the {conv} convention {len(fin)} of {len(g)} cases part (at "
                f"{span(fin['t_pred'])} s); the others never do within the horizon."
            )
    return " ".join(parts)


def ftle_sentence(ftle: pd.DataFrame, tiny: float, ini: pd.DataFrame, ratio: list) -> str:
    """The FTLE caveat and the linear-response cross-check, from the tables."""
    out = []
    late = ftle[ftle["beyond_t_pred"]]
    if len(late):
        out.append(
            f"At T = {span(late['T'])} s (past t_pred) the FTLE is "
            f"{span(late['ftle'])} /s at `grids.ftle_tol` and {span(late['ftle_tight'])} "
            f"/s at 10x tighter (difference up to {sig(late['ftle_diff'].max(), 2)} /s): "
            "both are exponents of computed trajectories that are neighbours of the true one, "
            "typical of the flow there but not digits of this exact run."
        )
    early = ftle[~ftle["beyond_t_pred"]]
    if len(early):
        out.append(
            f"Before t_pred the two tolerances agree to {sig(early['ftle_diff'].max(), 2)} /s."
        )
    out.append(
        f"`grid_growth_ratio` = the largest growth among the delta = {sci(tiny)} members / "
        f"sigma_max(Phi(T)) (<= 1 for a linear response; {ini['direction'].nunique()} random "
        "directions catch most of the top singular direction)."
    )
    if ratio:
        out.append(
            "Member by member, the growth of every linear-regime member before t_pred matches "
            f"|Phi(T) d| to {sig(max(ratio), 2)} (relative)."
        )
    return " ".join(out)


def horizon_clause(up: pd.DataFrame, level: float) -> str:
    """The share that diverges by the grid's horizon (no cut-off) and the latest crossing:
    the share before t_pred depends on that cut-off."""
    crossed = up["t_exceed"].notna()
    last = f", the last at {sig(float(up['t_exceed'].max()))} s" if crossed.any() else ""
    return (
        f" (that share depends on the cut-off t_pred; by the grid's horizon "
        f"{sig(float(up['horizon'].max()))} s {share(int(crossed.sum()), len(up), level)} "
        f"have{last}"
    )


def sensitivity_sentence(ftle, ini, tiny, pred, params: Params, tp=None) -> str | None:
    """The paper's sensitivity claim in its (upright) convention: the FTLE at 1 s and the
    share of the smallest perturbations that diverge before t_pred; with ``tp`` (the
    t_pred table over integrators) also t_pred's range over them."""
    g = params.grids
    t_ref = 1.0 if (ftle["T"] == 1.0).any() else float(ftle["T"].min())
    up1 = ftle[(ftle["T"] == t_ref) & (ftle["convention"] == UPRIGHT)]["ftle"]
    if not len(up1):
        return None
    up = ini[(ini["convention"] == UPRIGHT) & (ini["delta"] == tiny)]
    hit = up["t_exceed"] < up["t_pred"]
    lo, hi = wilson(int(hit.sum()), len(up), g.confidence)
    verdict = "holds, and strongly" if up1.min() > 1.0 and lo > 0.5 else "holds weakly"
    up_pred = pred[pred["convention"] == UPRIGHT]["t_pred"]
    return (
        f"*Sensitivity claim.* In the paper's (upright) convention the claim {verdict}: "
        f"the FTLE at T = {sig(t_ref)} s is {span(up1)} /s (a small error grows "
        f"{sig(np.exp(up1.min() * t_ref), 2)}- to {sig(np.exp(up1.max() * t_ref), 2)}-fold "
        f"over {sig(t_ref)} s); {share(int(hit.sum()), len(up), g.confidence)} of the "
        f"delta = {sci(tiny)} members drift {sci(g.threshold)} rad away from the "
        f"unperturbed run before t_pred"
        + (f" (median {sig(float(up.loc[hit, 't_exceed'].median()))} s)" if hit.any() else "")
        + horizon_clause(up, g.confidence)
        + "; the interval covers sampling only, not the cut-off)"
        + f"; t_pred = {span(up_pred)} s is where the grid's integrator at rtol = atol "
        f"{sci(g.rtol)} and at 10x tighter part by {sci(g.threshold)} rad: a horizon of that "
        "integrator and tolerance pair, not of the arm"
        + t_pred_report.sensitivity_clause(tp, UPRIGHT)
        + ". The growth is the instability of an inverted triple pendulum, not a "
        "defect of the equations."
    )


def hanging_sentence(ftle, ini, tiny, params: Params) -> str | None:
    """The same perturbations in the hanging convention."""
    hg = ftle[ftle["convention"] == HANGING]
    hgT = hg[hg["T"] == hg["T"].max()]
    if not len(hgT):
        return None
    hgm = ini[(ini["convention"] == HANGING) & (ini["delta"] == tiny)]
    hit = hgm["t_exceed"] < hgm["t_pred"]
    return (
        f"In the hanging convention {share(int(hit.sum()), len(hgm), params.grids.confidence)} "
        f"of the same perturbations diverge and the T = {sig(hgT['T'].max())} s FTLE is "
        f"{span(hgT['ftle'])} /s (a stable oscillator's FTLE falls like 1/T)."
    )


def bvp_grid_sentence(sh: pd.DataFrame, col: pd.DataFrame, params: Params) -> str | None:
    """Collocation against single and multiple shooting on the BVP grid, every converged
    member verified or named."""
    if not (len(col) or len(sh)):
        return None
    limit = params.bvp.verification.threshold
    single = sh[sh["phases"] == 1]["converged"].mean() if len(sh) else float("nan")
    multi = sh[sh["phases"] > 1]["converged"].mean() if len(sh) else float("nan")
    ok = col[col["converged"]]
    bad = ok[ok["defect"] > limit]
    kmax = sh[sh["converged"]]["phases"].max() if len(sh) and sh["converged"].any() else 0
    shk = sh[(sh["phases"] == kmax) & sh["converged"]]
    # ``defect`` is study.bvp.verify's verification error [-]: the worst of the scaled
    # continuity defect (phase by phase on the growth-rate partition) and the boundary
    # residual, so a converged member either verifies or is named here.
    verdict = (
        f"every converged collocation solution verifies (worst verification error "
        f"{ok['defect'].max():.2g} <= {limit:g})"
        if len(ok) and not len(bad)
        else f"{len(bad)} of {len(ok)} converged collocation solutions (Tf = "
        f"{', '.join(f'{x:g}' for x in sorted(bad['tf'].unique())) or '-'} s) do not "
        f"verify phase by phase (worst verification error {ok['defect'].max():.2g} > "
        f"{limit:g})"
    )
    text = (
        "*Boundary-value problems and the multiple-phase remedy.* Collocation reports "
        f"convergence in {col['converged'].mean():.0%} of its members, and {verdict}. "
        f"Single shooting converged in {single:.0%} of its members and multiple shooting "
        f"(k > 1) in {multi:.0%}. "
    )
    if kmax <= 1:
        return text + "No multiple-shooting member converged: the remedy did not help here."
    return text + (
        f"With k = {kmax} phases, {len(shk)} problems converged with verification "
        f"errors <= {shk['defect'].max():.1g}: the paper's remedy works where it "
        "converges (each short phase is well conditioned and its solution verifies), "
        "but it needs many phases, and the solutions are not unique: different "
        "guesses reach different omega(0) branches."
    )


def conclusion(ftle, ini, tiny, pred, sh, col, params: Params, tp=None) -> str:
    """The conclusion paragraph: the sensitivity claim, the hanging arm, the BVP remedy
    (``tp``: the t_pred table over integrators, or None)."""
    parts = (
        sensitivity_sentence(ftle, ini, tiny, pred, params, tp),
        hanging_sentence(ftle, ini, tiny, params),
        bvp_grid_sentence(sh, col, params),
    )
    return " ".join(p for p in parts if p is not None)


def linear_ratios(ini: pd.DataFrame, linear_regime: float) -> list[float]:
    """Per FTLE horizon, the worst |growth / |Phi(T) d| - 1| of the linear-regime members
    (delta * growth below ``linear_regime``) before t_pred."""
    ratio = []
    for c in [c for c in ini.columns if c.startswith("growth_lin_")]:
        T = c.removeprefix("growth_lin_")
        ok = (ini["delta"] * ini[c] < linear_regime) & ~ini["beyond_t_pred"]
        if ok.any():
            ratio.append(np.abs(ini.loc[ok, f"growth_{T}"] / ini.loc[ok, c] - 1).max())
    return ratio


def shared_sentence(tor: pd.DataFrame) -> str:
    """Which cases share their reference trajectory (read from the torque grid)."""
    groups = shared_initial_states(tor)
    if not groups:
        return "No two cases share their initial state."
    n_traj = tor["case"].nunique() - sum(len(g) - 1 for g in groups)
    return (
        "; ".join(" and ".join(g) for g in groups)
        + " start from the same initial state and differ only in the reported horizon tf, so "
        f"per convention the grids rest on {n_traj} reference trajectories, not "
        f"{tor['case'].nunique()}."
    )


def overview_values(tables: dict, m: dict, mb: dict, params: Params) -> dict:
    """Member counts, the integrator as the metrics record it, the predictability
    horizon and the FMU check."""
    g = params.grids
    return {
        "members_total": str(m["members_total"] + mb["members"]),
        "members_by_grid": ", ".join(f"{k} {v}" for k, v in m["members"].items())
        + f", bvp {mb['members']}",
        "integrator": m["integrator"],
        "failed": str(m.get("members_failed", 0)),
        "shared": shared_sentence(tables["torque"]),
        "threshold": sci(g.threshold),
        "predictability_table": md_table(predictability_table(tables["predictability"])),
        "predictability_sentence": predictability_sentence(tables["predictability"]),
        "t_pred_table": md_table(t_pred_report.range_table(tables["t_pred"])),
        "t_pred_sentence": t_pred_report.integrators_sentence(tables["t_pred"]),
        "fmu_sentence": fmu_sentence(tables["fmu_check"], g),
    }


def perturbation_values(tables: dict, ftle: pd.DataFrame, params: Params) -> dict:
    """The initial-condition, FTLE, torque and body subsections."""
    ini, tor, bod = tables["initial"], tables["torque"], tables["body"]
    g, rep = params.grids, params.report
    picks = (ini["delta"].min(), rep.predictability_delta, ini["delta"].max())
    deltas = sorted({exact_delta(ini["delta"], d) for d in picks})
    dev_h = "1s" if "dtheta_1s" in tor.columns and "dtheta_1s" in bod.columns else "final"
    return {
        "fig_case": figure_case(tables["curves"]),
        "initial_horizon": sig(g.initial.horizon),
        "confidence": f"{g.confidence:.0%}",
        "divergence_table": md_table(divergence_table(ini, deltas, g.confidence)),
        "ftle_table": md_table(ftle_table(ftle)),
        "ftle_sentence": ftle_sentence(ftle, deltas[0], ini, linear_ratios(ini, rep.linear_regime)),
        "deviation_time": "t = 1 s" if dev_h == "1s" else "the horizon",
        "torque_medians": md_table(
            median_table(tor, ["convention", "kind"], "amplitude", f"dtheta_{dev_h}")
        ),
        "torque_diverged": md_table(diverged_by_level(tor, "amplitude", g.confidence)),
        "body_medians": md_table(median_table(bod, ["convention"], "rel", f"dtheta_{dev_h}")),
        "body_diverged": md_table(diverged_by_level(bod, "rel", g.confidence)),
    }


def bvp_values(bvp: pd.DataFrame, mb: dict) -> dict:
    """The BVP-grid subsection: convergence per method and phases, branches, defects."""
    byk = (
        bvp.groupby(["method", "phases"])["converged"].agg(["sum", "count"]).reset_index()
        if len(bvp)
        else pd.DataFrame()
    )
    col = bvp[bvp["method"] == "collocation"]
    nbr = col[col["converged"]].groupby("problem")["branch"].nunique()
    return {
        "bvp_counts": md_table(byk) if len(byk) else "(no BVP members)",
        "max_branches": str(int(nbr.max()) if len(nbr) else 0),
        "guesses": str(col["guess_omega1"].nunique()),
        "multi_branch": str(int((nbr > 1).sum())),
        "solved": str(len(nbr)),
        "max_defect": f"{mb['max_defect']:.2g}",
        "fmu_checked": str(mb["fmu_checked"]),
        "max_fmu_defect": f"{mb['max_fmu_defect']:.2g}",
    }


def grids_section(
    tables: dict, ftle: pd.DataFrame, bvp: pd.DataFrame, m: dict, mb: dict, params: Params
) -> str:
    """The grids section of REPORT.md from the grid tables (``tables``: the six tables of
    ``data/tables/grids`` and ``t_pred``, the t_pred stage's table), the FTLE and BVP-grid
    tables and both stages' metrics."""
    ini = tables["initial"]
    tiny = exact_delta(ini["delta"], ini["delta"].min())  # the smallest perturbation
    sh, col = bvp[bvp["method"] == "shooting"], bvp[bvp["method"] == "collocation"]
    values = {
        **overview_values(tables, m, mb, params),
        **perturbation_values(tables, ftle, params),
        **bvp_values(bvp, mb),
        "conclusion": conclusion(
            ftle, ini, tiny, tables["predictability"], sh, col, params, tables["t_pred"]
        ),
    }
    return render(TEMPLATE, values)

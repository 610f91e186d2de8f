"""The branch-search part of the Table II section (template ``report.md`` beside this
module): per row the paper's outcome beside the search's verdict, the least-energy branch
with how often it was found, every branch, and the effort. Every value comes from the
``bvp_search`` tables (``bvp_search_branches.parquet``, ``bvp_search_effort.parquet``) and
the settings the stage ran with; a row without a verified root states its effort."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from study.bvp.search.verdicts import NONE_FOUND, verdicts
from study.bvp.tables import OMEGA0
from study.bvp.verify import BACKENDS
from study.params import Params
from study.report.markdown import fmt, md_table
from study.report.template import render

SEARCH_TEMPLATE = Path(__file__).with_name("report.md")


def _omega(w) -> str:
    return "(" + ", ".join(f"{float(x):.4g}" for x in w) + ")"


def _starts(v) -> str:
    """The row's starts: 'S screened, N Newton starts (R runs)'."""
    return (f"{v.effort_screened:,} screened, {v.effort_newton_starts:,} Newton starts "
            f"({v.effort_newton_runs:,} runs)")  # fmt: skip


def _guess_text(v) -> str:
    parts = []
    for who, b in (("collocation from the paper's guess", v.paper_guess_branch),
                   ("Newton from the flat guess", v.flat_guess_branch)):  # fmt: skip
        parts.append(f"{who} finds " + (f"branch {b}" if b >= 0 else "no verified branch"))
    return "; ".join(parts)


def verdict_table(v: pd.DataFrame, params: Params) -> pd.DataFrame:
    """One row per (case, convention): the paper's outcome beside the search's verdict."""
    cases = {c.case: c for c in params.bvp.cases}
    rows = []
    for r in v.itertuples():
        c = cases[r.case]
        found = r.branches > 0
        rows.append({
            "case": r.case,
            "tf [s]": f"{c.tf - c.t0:g}",
            "thetaf [rad]": ", ".join(f"{x:.4g}" for x in c.thetaf),
            "paper (upright)": c.paper or "—",
            f"{r.convention}: verdict": r.verdict,
            "from starts": _starts(r),
            "least-energy branch omega(0) [rad/s]": _omega(r.least_energy_omega0) if found else "—",
            "its max abs omega [rad/s]": fmt(r.least_energy_max_abs_omega, ".4g") if found else "—",
            "its kinetic energy at t=0 [J]": fmt(r.least_kinetic_energy_0, ".4g")
            if found else "—",
            "found (times)": str(int(r.least_energy_found_count)) if found else "—",
        })  # fmt: skip
    return pd.DataFrame(rows)


def finding(r) -> str:
    """One row's sentence: its verdict with the least-energy branch and how often it was
    found, or "none found by this search" with the effort."""
    head = f"{r.case} {r.convention}"
    n = int(r.least_energy_found_count) if r.branches else 0
    if r.branches == 0:
        paths = ", ".join(r.effort_paths) or "no continuation path"
        wall = (
            f", {fmt(r.effort_wall_s, '.3g')} s"
            if r.effort_wall_s is not None and r.effort_wall_s == r.effort_wall_s
            else ", wall time not recorded (study.record_wall_time: false)"
        )
        return (f"{head}: {NONE_FOUND} ({_starts(r)}; phase counts "
                f"{', '.join(r.effort_phase_counts)}; {paths}; "
                f"{r.effort_integrations:,} phase integrations{wall}).")  # fmt: skip
    return (f"{head}: {r.verdict}, best found from {_starts(r)}: the least kinetic energy at "
            f"t = 0, {fmt(r.least_kinetic_energy_0, '.4g')} J, at omega(0) = "
            f"{_omega(r.least_energy_omega0)} rad/s, found {n} time{'s' if n != 1 else ''} "
            f"(by {r.least_energy_found_by}); {_guess_text(r)}.")  # fmt: skip


def branch_markdown(br: pd.DataFrame) -> str:
    """Every verified branch of the search, ranked per row."""
    if not len(br):
        return "No verified branch."
    out = pd.DataFrame({
        "case": br.case,
        "convention": br.convention,
        "branch": br.branch,
        "omega(0) [rad/s]": [_omega(r[OMEGA0]) for _, r in br.iterrows()],
        "max abs omega [rad/s]": br.max_abs_omega.map(lambda x: f"{x:.4g}"),
        "kinetic energy at t=0 [J]": br.kinetic_energy_0.map(lambda x: f"{x:.4g}"),
        "verify error": br.verify_error.map(lambda x: f"{x:.2g}"),
        "found (times)": br.found_count.astype(str),
        "found by": br.found_by,
    })  # fmt: skip
    return md_table(out)


def effort_table(v: pd.DataFrame) -> pd.DataFrame:
    """The effort per row: starts, phase counts, paths, integrations, wall time."""
    return pd.DataFrame({
        "case": v.case,
        "convention": v.convention,
        "Sobol points screened": v.effort_screened.map(lambda x: f"{x:,}"),
        "Newton starts / runs": [f"{a:,} / {b:,}" for a, b in
                                 zip(v.effort_newton_starts, v.effort_newton_runs)],
        "phase counts": v.effort_phase_counts.map(", ".join),
        "continuation paths": v.effort_paths.map(lambda p: ", ".join(p) or "—"),
        "curves / steps": [f"{a} / {b}" for a, b in zip(v.effort_curves,
                                                         v.effort_continuation_steps)],
        "phase integrations": v.effort_integrations.map(lambda x: f"{x:,}"),
        "wall [s]": v.effort_wall_s.map(lambda x: fmt(x, ".3g")),
    })  # fmt: skip


def search_values(table: pd.DataFrame, br: pd.DataFrame, effort: pd.DataFrame, params: Params):
    """The template's values from the stage's tables (``table``: its candidates)."""
    s = params.bvp.search
    ms = s.multistart
    v = verdicts(br, effort, params)
    backend = sorted(set(table.verify_backend)) or ["fmu"]
    quick = s.profile != "full"
    return {
        "conventions": ", ".join(s.conventions),
        "profile": s.profile,
        "seeds": ", ".join(map(str, ms.seeds)),
        "deflation": f"{ms.deflation_rounds} deflated round"
        + ("" if ms.deflation_rounds == 1 else "s"),
        "paths": ", ".join(s.paths) or "none in this profile",
        "verify_where": " / ".join(BACKENDS[b][0] for b in backend),
        "threshold": f"{params.bvp.verification.threshold:g}",
        "none_found": NONE_FOUND,
        "table": md_table(verdict_table(v, params)),
        "findings": " ".join(finding(r) for r in v.itertuples()),
        "branch_table": branch_markdown(br),
        "effort_table": md_table(effort_table(v)),
        "full_profile": full_profile_sentence(params) if quick else None,
    }


def full_profile_sentence(params: Params) -> str:
    """What the full profile runs (from ``bvp.search.profiles.full``) and where its
    recorded run is: this report is generated from the profile that ran."""
    full = params.bvp.search.profiles.full
    ms = full.multistart
    starts = sorted({(r.starts, r.newton_starts) for r in ms.rows})
    per_row = " or ".join(f"{a:,} screened and {b:,} Newton starts" for a, b in starts)
    return (
        f"The full search ({per_row} per row, seed{'s' if len(ms.seeds) > 1 else ''} "
        f"{', '.join(map(str, ms.seeds))}, "
        f"{ms.deflation_rounds} deflated round{'' if ms.deflation_rounds == 1 else 's'}, "
        f"paths: {', '.join(full.paths) or 'none'}) is `dvc exp run -S "
        "bvp.search.profile=full`; docs/study.md records its run on this machine (per-row "
        "branch counts, effort and wall time), which this report does not regenerate."
    )


def search_section(table: pd.DataFrame, br: pd.DataFrame, effort: pd.DataFrame, params: Params):
    """The branch-search part of the Table II section, rendered."""
    return render(SEARCH_TEMPLATE, search_values(table, br, effort, params))

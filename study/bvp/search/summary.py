"""The branch search's results as markdown, from its tables alone (docs/study.md records
the full profile's run with it):

    python -m study.bvp.search.summary data/tables/bvp_search_branches.parquet \\
        [--effort data/tables/bvp_search_effort.parquet]

prints one row per (case, convention): the verified branch count, the least kinetic
energy at t = 0 with its omega(0) and the searches that found that branch, and how many
branches each kind of search found (a branch found by several counts for each); with
``--effort`` also the rows without a branch and a second table of the effort per row.
"""

from __future__ import annotations

import argparse
import sys

import pandas as pd

from study.bvp.search.verdicts import NONE_FOUND, row_effort
from study.bvp.tables import OMEGA0
from study.params.bvp_search import PATH_KINDS
from study.report.markdown import fmt, md_table

OWN_METHODS = ("paper", "flat", "multistart")  # effort rows of one row each (not paths)


def kind(method: str) -> str:
    """The kind of search of a ``found_by`` entry: its first word ('multistart s1' ->
    'multistart', 'deflation 1 s2' -> 'deflation', 'tf II-1 -> II-4' -> 'tf')."""
    return method.split()[0]


def rows_of(branches: pd.DataFrame, effort: pd.DataFrame | None) -> list[tuple[str, str]]:
    """(case, convention) of every searched row: those with branches, and with ``effort``
    every row a search of its own ran on; sorted by convention, then case."""
    keys = set(zip(branches.case, branches.convention))
    if effort is not None:
        own = effort[effort.method.isin(OWN_METHODS)]
        keys |= set(zip(own.cases, own.convention))
    return sorted(keys, key=lambda k: (k[1], k[0]))


def _kinds(g: pd.DataFrame) -> str:
    """'multistart 12, deflation 3, tf 1': branches per kind of search, most first."""
    counts: dict[str, int] = {}
    for found in g.found_by:
        for k in dict.fromkeys(kind(m) for m in found.split("; ")):
            counts[k] = counts.get(k, 0) + 1
    return ", ".join(f"{k} {n}" for k, n in sorted(counts.items(), key=lambda kv: -kv[1]))


def branch_summary(branches: pd.DataFrame, effort: pd.DataFrame | None = None) -> pd.DataFrame:
    """The per-row table (module docstring) from ``bvp_search_branches.parquet``."""
    out = []
    for case, conv in rows_of(branches, effort):
        g = branches[(branches.case == case) & (branches.convention == conv)]
        g = g.sort_values("branch")
        best = g.iloc[0] if len(g) else None
        w = "—" if best is None else "(" + ", ".join(f"{best[c]:.4g}" for c in OMEGA0) + ")"
        out.append({
            "row": case, "convention": conv,
            "verified branches": str(len(g)) if len(g) else NONE_FOUND,
            "least kinetic energy at t=0 [J]": "—" if best is None
            else fmt(float(best.kinetic_energy_0), ".4g"),
            "its omega(0) [rad/s]": w,
            "found by (times)": "—" if best is None
            else f"{best.found_by} ({int(best.found_count)})",
            "branches per search kind": _kinds(g) if len(g) else "—",
        })  # fmt: skip
    return pd.DataFrame(out)


def effort_summary(branches: pd.DataFrame, effort: pd.DataFrame) -> pd.DataFrame:
    """The effort per row: screened starts, Newton starts / runs, phase counts, paths,
    continuation curves / steps, phase integrations and wall time [s] (NaN: not recorded)."""
    out = []
    for case, conv in rows_of(branches, effort):
        e = row_effort(effort, case, conv)
        out.append({
            "row": case, "convention": conv, "screened": f"{e['screened']:,}",
            "Newton starts / runs": f"{e['newton_starts']:,} / {e['newton_runs']:,}",
            "phase counts": ", ".join(e["phase_counts"]),
            "paths": ", ".join(e["paths"]) or "—",
            "curves / steps": f"{e['curves']} / {e['continuation_steps']:,}",
            "phase integrations": f"{e['integrations']:,}",
            "wall [s]": fmt(e["wall_s"], ".3g"),
        })  # fmt: skip
    return pd.DataFrame(out)


def summary(branches: pd.DataFrame, effort: pd.DataFrame | None = None) -> str:
    """Both tables as markdown (the effort table only with ``effort``)."""
    text = md_table(branch_summary(branches, effort))
    if effort is not None:
        paths = effort[effort.kind.isin(PATH_KINDS)]
        text += "\n\n" + md_table(effort_summary(branches, effort))
        text += f"\n\nContinuation paths traced: {len(paths)}."
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("branches", help="bvp_search_branches.parquet")
    ap.add_argument("--effort", help="bvp_search_effort.parquet")
    a = ap.parse_args(argv)
    effort = pd.read_parquet(a.effort) if a.effort else None
    print(summary(pd.read_parquet(a.branches), effort))
    return 0


if __name__ == "__main__":
    sys.exit(main())

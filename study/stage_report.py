"""DVC stage ``report``: figures reproducing Figs 2-7 and REPORT.md under one directory.

    python -m study.stage_report params.yaml --ivp data/tables/ivp.parquet \
        --ivp-traj data/tables/ivp_trajectories.parquet --bvp data/tables/bvp.parquet \
        --bvp-traj data/tables/bvp_trajectories.parquet --out data/report [--extra FILE ...]

``--extra`` markdown fragments (e.g. the grid stages' ``grids.md``) are appended verbatim;
PNGs next to a fragment are copied along so its image links keep working.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import pandas as pd

from study.bvp import VERIFIED_DEFECT
from study.config import load_params
from study.figures import plot_runs
from study.io import atomic_dir
from study.report import build_report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("params")
    for name in ("--ivp", "--ivp-traj", "--bvp", "--bvp-traj", "--out"):
        ap.add_argument(name, required=True)
    ap.add_argument("--extra", nargs="*", default=[])
    a = ap.parse_args(argv)
    params = load_params(a.params)  # validate before anything is written
    ivp, ivp_traj = pd.read_parquet(a.ivp), pd.read_parquet(a.ivp_traj)
    bvp, bvp_traj = pd.read_parquet(a.bvp), pd.read_parquet(a.bvp_traj)
    dpi = params.report.dpi
    figures = []
    with atomic_dir(a.out) as d:
        for c in params.ivp.cases:
            sel = ivp_traj[(ivp_traj.case == c.case) & (ivp_traj.convention == "upright")]
            main = sel[(sel.model == "corrected") & sel.solver.isin(["fmu", "dopri5"])]
            printed = sel[(sel.model == "printed") & (sel.solver == "dopri5")]
            name = f"fig{c.figure or c.case}_{c.case}.png"
            runs = [("corrected (FMU)", main, "-")]
            if len(printed):
                runs.append(("printed eq 17", printed, ":"))
            title = f"{c.case} (paper Fig. {c.figure or '-'}): IVP, upright convention"
            plot_runs(runs, title, d / name, dpi)
            figures.append(name)
            print(f"report: {name}")
        for c in params.bvp.cases:
            runs = []
            styles = {"collocation": "-", "shooting": "--", "multiple_shooting": "-."}
            rows = bvp[(bvp.case == c.case) & (bvp.guess == "paper")]
            if rows.converged.any():
                # Diverged Newton iterates whip to large angles and would set the axis scale.
                rows = rows[rows.converged]
            for _, row in rows.sort_values(["method", "phases"]).iterrows():
                g = bvp_traj[bvp_traj.run_id == row.mcap.removesuffix(".mcap")]
                if not (len(g) and g.theta1.notna().any()):
                    continue
                # A converged solver is not yet a trajectory: say whether the FMU re-simulation
                # of each phase reproduced it (defect, the same test as the table's).
                if not row.converged:
                    tag = "not converged"
                elif row.defect <= VERIFIED_DEFECT:
                    tag = f"verified, defect {row.defect:.1g}"
                else:
                    tag = f"NOT verified: FMU defect {row.defect:.2g}"
                label = row.method.replace("_", " ") + (
                    f" k={row.phases}" if row.phases > 1 else ""
                )
                runs.append((f"{label} ({tag})", g, styles.get(row.method, ":")))
            if not runs:
                continue
            name = f"fig{c.figure or 'X'}_{c.case}.png"
            title = f"{c.case} (paper: {c.paper or '-'}): BVP tf = {c.tf:g} s"
            plot_runs(runs, title, d / name, dpi)
            figures.append(name)
            print(f"report: {name}")
        text = build_report(params, ivp, bvp, figures)
        for extra in a.extra:
            ep = Path(extra)
            text += "\n" + ep.read_text()
            for png in sorted(ep.parent.glob("*.png")):
                shutil.copy2(png, d / png.name)
        (d / "REPORT.md").write_text(text)
    print(f"report: {a.out}/REPORT.md ({len(figures)} figures)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

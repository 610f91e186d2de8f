"""DVC stage ``ocp_report``: the optimal-movement section of REPORT.md and its figures.

    python -m study.stages.ocp_report params.yaml --table data/tables/ocp.parquet \
        --traj data/tables/ocp_trajectories.parquet --refine data/tables/ocp_refine.parquet \
        --closed-loop data/tables/ocp_closed_loop.parquet \
        --sensitivity data/tables/ocp_sensitivity.parquet --bvp data/tables/bvp.parquet \
        --multistart data/tables/ocp_multistart.parquet \
        --release data/tables/ocp_release.parquet \
        --robustness data/tables/ocp_robustness.parquet --out data/report_ocp

writes ``ocp.md`` (``study.ocp.report``, templates ``study/ocp/report.md`` and
``study/ocp/templates/``) and one PNG per problem (``study.ocp.figures``).
"""

from __future__ import annotations

import argparse
import sys

import pandas as pd

from study.io import atomic_dir
from study.ocp.figures import ocp_figures
from study.ocp.muscle_report import muscle_figure
from study.ocp.report import ocp_section
from study.ocp.runs import bodies
from study.params import load_params


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("params")
    for name in ("--table", "--traj", "--refine", "--closed-loop", "--sensitivity", "--out"):
        ap.add_argument(name, required=True)
    ap.add_argument("--bvp", help="bvp.parquet: the unforced Table II solutions to compare")
    ap.add_argument("--multistart", help="ocp_multistart.parquet: one row per start")
    ap.add_argument("--release", help="ocp_release.parquet: release-timing rows")
    ap.add_argument("--robustness", help="ocp_robustness.parquet: spreads across seeds")
    for name in ("--muscles", "--muscles-traj", "--muscles-multistart", "--muscles-ssp"):
        ap.add_argument(name, help="the ocp_muscles stage's tables (all four, or none)")
    a = ap.parse_args(argv)
    params = load_params(a.params)  # validate before anything is written
    table, traj = pd.read_parquet(a.table), pd.read_parquet(a.traj)
    refine = pd.read_parquet(a.refine)
    nominal, sens = pd.read_parquet(a.closed_loop), pd.read_parquet(a.sensitivity)
    bvp = pd.read_parquet(a.bvp) if a.bvp else None
    ms = pd.read_parquet(a.multistart) if a.multistart else None
    release = pd.read_parquet(a.release) if a.release else None
    robust = pd.read_parquet(a.robustness) if a.robustness else None
    muscles = None
    if a.muscles:
        keys = (("table", "muscles"), ("traj", "muscles_traj"),
                ("multistart", "muscles_multistart"), ("ssp", "muscles_ssp"))  # fmt: skip
        muscles = {k: pd.read_parquet(getattr(a, f)) for k, f in keys}
    with atomic_dir(a.out) as d:
        lengths = {k: b.lengths for k, b in bodies(params).items()}
        figures = ocp_figures(traj, d, dpi=params.report.dpi, lengths=lengths)
        if muscles:
            mt = muscles["traj"]
            figures += muscle_figure(mt if len(mt) else None, d, dpi=params.report.dpi)
        (d / "ocp.md").write_text(ocp_section(params, table, refine, figures, nominal, sens, bvp,
                                              ms, release, traj, robust, muscles))  # fmt: skip
    print(f"ocp_report: {a.out}/ocp.md ({len(figures)} figures)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""DVC stage ``grids_report``: the perturbation-grid section of REPORT.md and its figures.

    python -m study.stages.grids_report params.yaml --tables data/tables/grids \
        --ftle data/tables/ftle.parquet --bvp data/tables/grids_bvp.parquet \
        --metrics data/metrics/grids.json --bvp-metrics data/metrics/grids_bvp.json \
        --t-pred data/tables/t_pred.parquet --out data/report_grids

writes ``grids.md`` (``study.grids.report``, template ``study/grids/report.md``) and the
PNGs (``study.grids.figures``); the report stage assembles it into REPORT.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from study.grids.figures import write_figures
from study.grids.report import grids_section
from study.io import atomic_dir
from study.params import load_params

TABLES = ("initial", "torque", "body", "curves", "fmu_check", "predictability")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("params")
    for name in ("--tables", "--ftle", "--bvp", "--metrics", "--bvp-metrics", "--t-pred",
                 "--out"):  # fmt: skip
        ap.add_argument(name, required=True)
    a = ap.parse_args(argv)
    params = load_params(a.params)  # validate before anything is written
    tables = {n: pd.read_parquet(Path(a.tables) / f"{n}.parquet") for n in TABLES}
    tables["t_pred"] = pd.read_parquet(a.t_pred)  # the t_pred stage: over integrators
    ftle, bvp = pd.read_parquet(a.ftle), pd.read_parquet(a.bvp)
    m = json.loads(Path(a.metrics).read_text())
    mb = json.loads(Path(a.bvp_metrics).read_text())
    with atomic_dir(a.out) as d:
        write_figures(tables, ftle, bvp, Path(d), params)
        (Path(d) / "grids.md").write_text(grids_section(tables, ftle, bvp, m, mb, params))
    print(f"grids_report: {a.out}/grids.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""DVC stage ``t_pred``: the predictability horizon of every grid case's reference run over
integrators and tolerance pairs (``study.grids.t_pred``), so that the report states it as a
range rather than as one integrator's number.

    python -m study.stages.t_pred params.yaml --table data/tables/t_pred.parquet \\
        --metrics data/metrics/t_pred.json
"""

from __future__ import annotations

import os

# One BLAS thread, as in the other numerical stages (results must not depend on cores).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from study.grids.members import cases_from_params  # noqa: E402
from study.grids.t_pred import metrics, t_pred_table  # noqa: E402
from study.io import atomic_parquet, write_json  # noqa: E402
from study.params import load_params  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("params")
    ap.add_argument("--table", required=True)
    ap.add_argument("--metrics", required=True)
    a = ap.parse_args(argv)
    params = load_params(a.params)  # validate before anything is written
    s = params.grids
    t0 = time.perf_counter()
    table = t_pred_table(s, cases_from_params(params, s.cases), params.body)
    wall = time.perf_counter() - t0 if params.study.record_wall_time else None
    atomic_parquet(table, a.table)
    write_json(a.metrics, metrics(table, wall))
    print(f"t_pred: {len(table)} rows -> {a.table}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

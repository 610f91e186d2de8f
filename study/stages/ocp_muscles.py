"""DVC stage ``ocp_muscles``: the muscle-driven maximum-range throw, its multistart, dense
check and SSP system (Arm3Native + ArmMuscles + ArmMusclesController) run as a file.

    python -m study.stages.ocp_muscles params.yaml --arm-fmu data/fmu/Arm3Native_fmi2.fmu \
        --table data/tables/ocp_muscles.parquet \
        --traj data/tables/ocp_muscles_trajectories.parquet \
        --multistart data/tables/ocp_muscles_multistart.parquet \
        --release data/tables/ocp_muscles_release.parquet \
        --ssp data/ssp/throw_muscles.ssp --ssp-table data/tables/ocp_muscles_ssp.parquet \
        --mcap data/mcap/ocp_muscles
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before CasADi/MUMPS load: determinism

from study.io import atomic_parquet  # noqa: E402
from study.params import load_params  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("params")
    for name in ("--arm-fmu", "--table", "--traj", "--multistart", "--release", "--ssp",
                 "--ssp-table", "--mcap"):  # fmt: skip
        ap.add_argument(name, required=True)
    a = ap.parse_args(argv)
    params = load_params(a.params)  # validate before anything is written
    import pandas as pd

    from study.ocp import muscle_cosim as MC
    from study.ocp import muscle_runs as MR
    from study.ocp.runs import round_frame

    out = MR.run(params)
    digits = params.ocp.round_digits
    res = out["result"]
    row = MC.ssp_study(params, res, out["dense"], out["loaded"], out["prob"], a.arm_fmu, a.ssp)
    if res.status != "ok":  # the SSP file holds IPOPT's last iterate: not a throw to match
        msg = f"the OCP failed ({res.message}); the SSP holds its last iterate"
        row = {"master": row["master"], "status": "failed", "message": msg}
    if params.study.mcap:
        MR.write_mcap(out, params, a.mcap)
    atomic_parquet(round_frame(pd.DataFrame([row]), digits), a.ssp_table)
    atomic_parquet(out["table"], a.table)
    atomic_parquet(MR.or_empty(out["traj"]), a.traj)
    atomic_parquet(out["multistart"], a.multistart)
    atomic_parquet(MR.or_empty(out["release"]), a.release)
    print(f"ocp_muscles: {res.status}, {len(out['multistart'])} starts, SSP {row['status']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

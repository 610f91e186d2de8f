"""DVC stage ``ocp``: optimal throws and reaches, replayed through Arm3.fmu, and the closed
loop of the throw (the native arm and tracker in the SSP file, libcosim and fmpy; the
pythonfmu pair in fmpy), its sensitivity across seeds and the robustness summary.

    python -m study.stages.ocp params.yaml --fmu data/fmu/Arm3.fmu \
        --native-fmu data/fmu/Arm3Native_fmi2.fmu \
        --table data/tables/ocp.parquet --traj data/tables/ocp_trajectories.parquet \
        --refine data/tables/ocp_refine.parquet \
        --tracker data/fmu/Arm3Tracker.fmu --native-tracker data/fmu/Arm3TrackerNative.fmu \
        --ssp data/ssp/throw.ssp --closed-loop data/tables/ocp_closed_loop.parquet \
        --sensitivity data/tables/ocp_sensitivity.parquet \
        --robustness data/tables/ocp_robustness.parquet --mcap data/mcap/ocp \
        --multistart data/tables/ocp_multistart.parquet --release data/tables/ocp_release.parquet

The report section is the ``ocp_report`` stage's.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before CasADi/MUMPS load: determinism

# The installed pythonfmu must be imported before any FMU is instantiated in this process:
# the FMUs put their own bundled copy (without the builder's binaries) first on sys.path.
import pythonfmu.builder  # noqa: E402, F401

from study.io import atomic_parquet  # noqa: E402
from study.params import load_params  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("params")
    for name in (
        "--fmu", "--native-fmu", "--table", "--traj", "--refine", "--tracker", "--native-tracker",
        "--ssp", "--closed-loop", "--sensitivity", "--robustness", "--mcap", "--multistart",
        "--release",
    ):  # fmt: skip
        ap.add_argument(name, required=True)
    a = ap.parse_args(argv)
    params = load_params(a.params)  # validate before anything is written
    from study.ocp.cosim import LoopFmus, closed_loop_tables
    from study.ocp.robustness import summary
    from study.ocp.runs import bodies, round_frame, run_all, write_mcaps

    out = run_all(params, a.fmu)
    table, traj = out["table"], out["traj"]
    fmus = LoopFmus(*map(Path, (a.fmu, a.native_fmu, a.tracker, a.native_tracker)))
    nominal, sens = closed_loop_tables(params, out["throws"], fmus, a.ssp)
    digits = params.ocp.round_digits
    atomic_parquet(round_frame(nominal, digits), a.closed_loop)
    atomic_parquet(round_frame(sens, digits), a.sensitivity)
    robust = summary(sens, params.ocp.closed_loop.confidence)
    atomic_parquet(round_frame(robust, digits), a.robustness)
    if params.study.mcap:
        write_mcaps(traj, table, bodies(params), a.mcap, params.ocp, params.viewer.log)
    atomic_parquet(table, a.table)
    atomic_parquet(traj, a.traj)
    atomic_parquet(out["refine"], a.refine)
    atomic_parquet(out["multistart"], a.multistart)
    atomic_parquet(out["release"], a.release)
    print(f"ocp: {len(table)} problems, {int((table.status == 'ok').sum())} solved")
    return 0


if __name__ == "__main__":
    sys.exit(main())

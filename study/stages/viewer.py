"""DVC stages ``viewer_main`` and ``viewer_ocp``: screenshots of the study's MCAP files in a
real viewer, for REPORT.md.

    python -m study.stages.viewer params.yaml --mcap data/mcap --out data/report_viewer_main \
        --families ivp bvp grids
    python -m study.stages.viewer params.yaml --mcap data/mcap --out data/report_viewer_ocp \
        --families ocp --continued

Opens the runs named in ``viewer.runs`` (params.yaml; paths under data/mcap) whose first
folder is one of ``--families`` (default: all) in Lichtblick (``../shared/viewer``) with their
layouts, in headless Chromium, and writes one PNG each plus ``viewer.md``, the report section
that shows them (``study.viewer.report``; ``--continued``: without its heading, the second
part of the section). Two stages split the runs so that each lane of ``make repro`` takes its
screenshots as soon as its own MCAP files exist. Without the viewer build or Chromium the
section says so and no PNG is written, so the rest of the study still runs; CI installs both,
and the browser test fails there instead of skipping.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from study.io import atomic_dir
from study.params import load_params
from study.viewer.report import write_section


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("params")
    ap.add_argument("--mcap", type=Path, required=True, help="data/mcap (ivp/, bvp/, grids/)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--families", nargs="+", help="first folders of viewer.runs to shoot")
    ap.add_argument("--continued", action="store_true", help="no section heading")
    a = ap.parse_args(argv)
    params = load_params(a.params)  # validate before anything is written
    runs = [r for r in params.viewer.runs if a.families is None or r.split("/")[0] in a.families]
    if not runs:
        print(f"viewer: no viewer.runs in families {a.families}", file=sys.stderr)
        return 2
    with atomic_dir(a.out) as d:
        wanted = [a.mcap / rel for rel in runs]
        summary = write_section(wanted, d, params.viewer, heading=not a.continued)
    print(f"viewer: {summary} -> {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

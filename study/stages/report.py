"""DVC stage ``report``: REPORT.md assembled from the studies' report sections.

    python -m study.stages.report --out data/report \
        --sections data/report_ivp/ivp.md data/report_bvp/bvp.md ...

Each section is written by its study's report stage (``ivp_report``, ``bvp_report``,
``grids_report``, ``ocp_report``, ``crosscheck_report``, ``models_report``, and the two
viewer stages ``viewer_main``, ``viewer_ocp``); the PNGs beside a section are copied next to
REPORT.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from study.io import atomic_dir
from study.report.assemble import assemble


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--sections", nargs="+", type=Path, required=True)
    a = ap.parse_args(argv)
    missing = [str(p) for p in a.sections if not p.is_file()]
    if missing:
        print(f"report: no section file {', '.join(missing)}", file=sys.stderr)
        return 2
    with atomic_dir(a.out) as d:
        assemble(a.sections, d)
    print(f"report: {a.out}/REPORT.md ({len(a.sections)} sections)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

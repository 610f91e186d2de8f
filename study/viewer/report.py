"""The REPORT.md section "The runs in a viewer" (template ``report.md`` beside this module):
screenshots of given MCAP files, each with what the viewer showed."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

from study.params import ViewerSettings
from study.report.template import render

TEMPLATE = Path(__file__).with_name("report.md")


def unavailable() -> str | None:
    """Why screenshots cannot be taken on this machine, or None."""
    from study.viewer import shots

    if shots.viewer_tarball() is None:
        return f"no Lichtblick web build in {shots.VIEWER_DIR}"
    if not shots.CHROMIUM.exists():
        return f"no {shots.CHROMIUM} (apt-get install chromium)"
    if importlib.util.find_spec("playwright") is None:
        return "playwright is not installed (pip install -e '.[dev]')"
    return None


def shot_lines(found: list[Path], out_dir: Path, s: ViewerSettings) -> list[str]:
    """Screenshot every file of ``found`` into ``out_dir/viewer_<stem>.png``: its image
    link and what the viewer showed, per file."""
    from study.viewer.shots import file_facts, shoot

    lines = []
    for path, shot in zip(found, shoot(found, out_dir / "shots", s)):
        name = f"viewer_{shot.mcap.stem}.png"
        shutil.move(str(shot.png), out_dir / name)
        meta = file_facts(path).meta
        lines += [
            f"![{shot.mcap.name} in Lichtblick]({name})",
            "",
            f"`{shot.mcap.name}` ({meta.get('family', '?')}: {meta.get('verdict', '')}) with "
            f"its layout `{shot.layout.name}`, opened at t = {shot.shown_s:g} s, playback "
            f"{meta.get('playback_speed', '?')}x: {shot.arm_px} arm pixels, {shot.inside_px} "
            f"of them where the layout's camera puts the arm; alerts: "
            f"{', '.join(shot.alerts) or 'none'}.",
            "",
        ]
    shutil.rmtree(out_dir / "shots", ignore_errors=True)
    return lines


def write_section(wanted: list[Path], out_dir: Path, s: ViewerSettings, heading=True) -> str:
    """Screenshot every existing file of ``wanted`` and write ``out_dir/viewer.md``; returns
    a one-line summary. Without the viewer, the section says why instead. ``heading``:
    False for a part that continues another part's section (the viewer stages split the
    runs in two, one per lane of ``make repro``)."""
    found = [p for p in wanted if p.exists()]
    why = unavailable() if found else "none of the files exists"
    if why is not None:
        shots = f"Screenshots were not taken on this machine: {why}."
    else:
        shots = "\n".join(shot_lines(found, out_dir, s)).rstrip("\n")
    missing = [str(p) for p in wanted if not p.exists()]
    text = render(TEMPLATE, {
        "heading": "## The runs in a viewer" if heading else None,
        "shots": shots,
        "missing": f"Not found (no screenshot): {', '.join(missing)}." if missing else None,
    })  # fmt: skip
    (out_dir / "viewer.md").write_text(text)
    return f"{len(found)} runs ({why or 'screenshots taken'})"

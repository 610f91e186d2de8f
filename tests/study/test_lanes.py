"""`make repro`'s two lanes (Makefile LANE_A, LANE_B): two `dvc repro --single-item`
processes run side by side after the fmu stage. So each lane must list every stage upstream
of its own (except fmu) in an order that runs a stage after its inputs, no stage may be in
both (both would run it at once and one would fail on DVC's read/write lock), no stage may
write what the other lane reads, and only ``LAST`` is left for the last ``dvc repro``."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
SHARED = {"fmu"}  # run by `make repro` before the lanes start
LAST = {"ocp_report", "report"}  # run by the final `dvc repro`


def lanes() -> dict[str, list[str]]:
    text = (ROOT / "Makefile").read_text().replace("\\\n", " ")  # join continued lines
    return {
        k: re.search(rf"^{k} := (.*)$", text, re.M).group(1).split() for k in ("LANE_A", "LANE_B")
    }


def _stages() -> dict:
    return yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]


def _paths(stage: dict, key: str) -> list[str]:
    """The paths of a stage's ``deps`` or ``outs`` (an entry is a path or {path: options})."""
    return [e if isinstance(e, str) else next(iter(e)) for e in stage.get(key, [])]


def _producer(stages: dict) -> dict[str, str]:
    return {out: name for name, st in stages.items() for out in _paths(st, "outs")}


def _overlaps(a: str, b: str) -> bool:
    return a == b or a.startswith(b.rstrip("/") + "/") or b.startswith(a.rstrip("/") + "/")


def upstream(targets: list[str], stages: dict) -> set[str]:
    """``targets`` and every stage whose outs they depend on, transitively."""
    prod, seen, todo = _producer(stages), set(), list(targets)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for dep in _paths(stages[name], "deps"):
            todo += [st for out, st in prod.items() if _overlaps(dep, out)]
    return seen


def test_lanes_name_stages_and_share_only_fmu():
    stages = _stages()
    ln = lanes()
    for names in ln.values():
        assert names and set(names) <= set(stages), names
    a, b = (upstream(ln[k], stages) - SHARED for k in ("LANE_A", "LANE_B"))
    assert not a & b, f"stages in both lanes: {sorted(a & b)}"


def test_each_lane_lists_its_upstream_in_order_and_leaves_only_last():
    stages = _stages()
    ln = lanes()
    for names in ln.values():
        assert set(names) == upstream(names, stages) - SHARED, names
        for i, name in enumerate(names):
            before = upstream([name], stages) - SHARED - {name}
            assert before <= set(names[:i]), (name, sorted(before - set(names[:i])))
    assert set(stages) - SHARED - set(ln["LANE_A"]) - set(ln["LANE_B"]) == LAST


def test_no_lane_writes_what_the_other_reads():
    stages = _stages()
    ln = lanes()
    a, b = (upstream(ln[k], stages) - SHARED for k in ("LANE_A", "LANE_B"))
    for writer, reader in ((a, b), (b, a)):
        outs = [o for s in writer for o in _paths(stages[s], "outs")]
        deps = [d for s in reader for d in _paths(stages[s], "deps")]
        clash = [(o, d) for o in outs for d in deps if _overlaps(o, d)]
        assert not clash, clash


def test_the_overlap_check_can_fail():
    """A stage upstream of both lanes is found (here: bvp, if lane B also ran ocp_report)."""
    stages = _stages()
    a = upstream(["bvp_report"], stages) - SHARED
    b = upstream(["ocp_report"], stages) - SHARED
    assert "bvp" in a & b

"""The viewer stages' CLI (study.stages.viewer): the runs split by family between the two
stages, the second part without the section heading; no browser needed (no file exists)."""

from __future__ import annotations

import pytest

from study.stages import viewer as stage


@pytest.mark.parametrize("continued", [False, True])
def test_families_select_runs_and_continued_drops_the_heading(tmp_path, continued):
    out = tmp_path / "out"
    argv = ["params.yaml", "--mcap", str(tmp_path / "mcap"), "--out", str(out),
            "--families", "bvp", "ocp"] + (["--continued"] if continued else [])  # fmt: skip
    assert stage.main(argv) == 0
    text = (out / "viewer.md").read_text()
    assert ("## The runs in a viewer" in text) is not continued
    missing = text.split("Not found (no screenshot): ")[1]
    assert "bvp/" in missing and "ocp/" in missing
    assert "ivp/" not in missing and "grids/" not in missing


def test_unknown_family_is_an_error_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["params.yaml", "--mcap", str(tmp_path), "--out", str(out), "--families", "nope"]
    assert stage.main(argv) == 2
    assert "nope" in capsys.readouterr().err
    assert not out.exists()

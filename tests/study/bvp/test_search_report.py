"""The branch-search part of the Table II section is generated from the search's tables:
a row without a verified branch states "none found by this search" with its effort, a
row with branches names the least-energy one, how often it was found and from how many
starts, and which branch the paper's guess finds."""

import math

import pandas as pd
import pytest

from study.bvp.search.section import search_section
from study.bvp.search.verdicts import NONE_FOUND
from study.bvp.tables import OMEGA0
from study.params import load_params
from tests.study import ROOT

PARAMS = load_params(ROOT / "params.yaml")


def effort_row(case, method, screened=0, newton=0, runs=0, integrations=0, phases="1"):
    return {"convention": "hanging", "method": method, "kind": method, "cases": case,
            "screened": screened, "newton_starts": newton, "newton_runs": runs, "paths": 0,
            "curves": 0, "steps_accepted": 0, "steps_rejected": 0, "crossings": 0,
            "integrations": integrations, "phases": phases, "roots": 0, "curve_status": "",
            "wall_s": 1.5}  # fmt: skip


def branch_row(case, b, w, ke, count, found_by):
    return {"case": case, "convention": "hanging", "branch": b, **dict(zip(OMEGA0, w)),
            "max_abs_omega": 40.0 + b, "kinetic_energy_0": ke, "bc_residual": 1e-12,
            "verify_error": 3e-11, "verify_phases": 20, "found_by": found_by,
            "found_count": count, "paper_guess": "paper" in found_by.split("; ")}  # fmt: skip


@pytest.fixture
def tables():
    cases = [c.case for c in PARAMS.bvp.cases]
    effort = []
    for i, c in enumerate(cases):
        effort.append(effort_row(c, "paper", phases="collocation"))
        effort.append(effort_row(c, "flat", newton=1, runs=1, integrations=7))
        effort.append(effort_row(c, "multistart", screened=512 * (i + 1), newton=8 + i,
                                 runs=8 + i, integrations=1000 + i))  # fmt: skip
    branches = [
        branch_row("II-2", 0, (1.179, -19.391, 23.941), 31.5, 4, "multistart s19"),
        branch_row("II-2", 1, (5.0, 6.0, -7.0), 60.25, 1, "flat; multistart s19"),
        branch_row("II-6", 0, (50.0, -60.0, 70.0), 900.0, 2, "paper; multistart s19"),
    ]
    br = pd.DataFrame(branches)
    table = pd.DataFrame({"verify_backend": ["fmu"] * len(br)})
    return table, br, pd.DataFrame(effort)


def test_a_row_without_a_branch_states_its_search_effort(tables):
    text = search_section(*tables, PARAMS)
    ii4 = next(s for s in text.split(". ") if s.lstrip().startswith("II-4 hanging"))
    # II-4 is the 4th row: 4 * 512 screened, 8 + 3 Newton starts from the multistart plus
    # the flat guess's one, its phase integrations summed, the phase counts tried.
    assert NONE_FOUND in ii4
    assert "2,048 screened" in ii4 and "12 Newton starts (12 runs)" in ii4
    assert "1,010 phase integrations" in ii4 and "phase counts 1, collocation" in ii4
    assert "has no solution" not in text
    assert ", 4.5 s)" in ii4  # the row's tasks' wall time, when recorded
    effort = tables[2].assign(wall_s=float("nan"))
    ii4 = next(s for s in search_section(tables[0], tables[1], effort, PARAMS).split(". ")
               if s.lstrip().startswith("II-4 hanging"))  # fmt: skip
    assert "wall time not recorded" in ii4


def test_a_row_with_branches_names_the_best_and_how_often_it_was_found(tables):
    text = search_section(*tables, PARAMS)
    ii2 = next(s for s in text.split(". ") if s.lstrip().startswith("II-2 hanging"))
    assert "2 verified branches, best found from 1,024 screened, 10 Newton starts" in ii2
    assert "31.5 J" in ii2 and "(1.179, -19.39, 23.94)" in ii2 and "found 4 times" in ii2
    # The flat guess found branch 1, collocation from the paper's guess none (II-2), but
    # branch 0 on II-6: the sentence follows the table, never "finds none" beside a hit.
    assert "collocation from the paper's guess finds no verified branch" in ii2
    assert "Newton from the flat guess finds branch 1" in ii2
    ii6 = next(s for s in text.split(". ") if s.lstrip().startswith("II-6 hanging"))
    assert "collocation from the paper's guess finds branch 0" in ii6


def test_the_verdict_table_stands_beside_the_papers_outcome(tables):
    text = search_section(*tables, PARAMS)
    verdicts = text.split("\n\n")[2]  # the first table: the paper beside the verdict
    rows = {ln.split(" | ")[0].strip("| "): ln for ln in verdicts.splitlines()[2:]}
    assert "No Solution" in rows["II-5"] and NONE_FOUND in rows["II-5"]
    assert "Fig. 5" in rows["II-2"] and "2 verified branches" in rows["II-2"]
    assert math.isclose(float(rows["II-2"].split(" | ")[-1].strip(" |")), 4)


def _md_rows(text: str) -> dict[str, list[str]]:
    """{first cell: cells} of the first markdown table in ``text``."""
    table = text.split("\n\n")[0].splitlines()[2:]
    return {ln.split(" | ")[0].strip("| "): [c.strip() for c in ln.strip("|").split("|")]
            for ln in table}  # fmt: skip


def test_summary_prints_every_row_with_its_count_least_energy_and_searches(tables):
    """``python -m study.bvp.search.summary``: fed the tables, it lists every searched row
    (rows without a branch from the effort table), the least-energy branch of each and how
    many branches each kind of search found; the effort table sums the row's effort."""
    from study.bvp.search import summary as sm

    _, br, effort = tables
    text = sm.summary(br, effort)
    rows = _md_rows(text)
    assert list(rows) == [c.case for c in PARAMS.bvp.cases]
    assert rows["II-2"][2:7] == ["2", "31.5", "(1.179, -19.39, 23.94)", "multistart s19 (4)",
                                 "multistart 2, flat 1"]  # fmt: skip
    assert rows["II-4"][2] == NONE_FOUND and rows["II-4"][3] == "—"
    assert rows["II-6"][6] == "paper 1, multistart 1"
    eff = _md_rows(text.split("\n\n")[1])
    assert eff["II-4"][2:4] == ["2,048", "12 / 12"] and eff["II-4"][-1] == "4.5"
    assert "Continuation paths traced: 0." in text
    # Without the effort table only the rows with branches appear.
    assert list(_md_rows(sm.summary(br))) == ["II-2", "II-6"]


def test_summary_command_reads_the_parquet_files(tables, tmp_path, capsys):
    from study.bvp.search import summary as sm

    _, br, effort = tables
    br.to_parquet(tmp_path / "b.parquet")
    effort.to_parquet(tmp_path / "e.parquet")
    assert sm.main([str(tmp_path / "b.parquet"), "--effort", str(tmp_path / "e.parquet")]) == 0
    assert capsys.readouterr().out.strip() == sm.summary(br, effort)


def test_search_kind_is_the_first_word_of_a_method():
    from study.bvp.search.summary import kind

    assert [kind(m) for m in ("multistart s1", "deflation 1 s2", "tf II-1 -> II-4", "paper")] \
        == ["multistart", "deflation", "tf", "paper"]  # fmt: skip


def test_the_quick_report_names_the_full_profile_from_its_settings(tables):
    """The pointer to the full search quotes bvp.search.profiles.full, not typed numbers."""
    from study.bvp.search.section import full_profile_sentence

    full = PARAMS.bvp.search.profiles.full
    text = full_profile_sentence(PARAMS)
    for r in full.multistart.rows:
        assert f"{r.starts:,} screened and {r.newton_starts:,} Newton starts" in text
    assert ", ".join(full.paths) in text and "dvc exp run -S bvp.search.profile=full" in text
    assert PARAMS.bvp.search.profile == "quick" and text in search_section(*tables, PARAMS)

"""The study's layout rules, checked on the source: stages are thin and independent, no
private helper crosses a module boundary, the validator imports no solver, and every dvc
stage runs a ``study.stages`` module whose deps cover exactly the code it imports.

The deps rule (docs/study.md, *dvc deps*): each stage depends on ``fmu_src``, on
``study/params`` as a folder (every stage validates the whole params.yaml), on every other
study module it imports (found here from the import statements, nested ones included, and
their packages' ``__init__``), on every report template those modules read (a module-level
``*TEMPLATE`` path) and on its data inputs. So a change to one study's report template
reruns that study's report stage only. ``python -m tests.study.test_layout`` prints the
study deps of every stage, for dvc.yaml.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "study"
STAGES = sorted(p for p in (STUDY / "stages").glob("*.py") if p.name != "__init__.py")
FOLDER_DEPS = ("study/params",)  # shared layers depended on as a whole


def _imports(tree: ast.Module):
    """(module, names, level) of every import in ``tree``, nested ones included."""
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            yield node.module or "", [a.name for a in node.names], node.level
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, [], 0


def _module_file(dotted: str) -> Path | None:
    """The file of study module ``dotted`` (a module or a package), or None."""
    base = ROOT.joinpath(*dotted.split("."))
    for cand in (base.with_suffix(".py"), base / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _dotted(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def study_imports(path: Path) -> set[Path]:
    """The study module files that ``path`` imports directly."""
    pkg = _dotted(path) if path.name == "__init__.py" else _dotted(path).rsplit(".", 1)[0]
    out = set()
    for module, names, level in _imports(ast.parse(path.read_text())):
        if level:
            base = pkg.rsplit(".", level - 1)[0] if level > 1 else pkg
            module = f"{base}.{module}" if module else base
        if module != "study" and not module.startswith("study."):
            continue
        for dotted in [f"{module}.{n}" for n in names] + [module]:
            f = _module_file(dotted)
            if f is not None and (dotted == module or f != _module_file(module)):
                out.add(f)
    return out


def closure(stage: Path) -> set[Path]:
    """Every study module file a stage runs: its imports, transitively, and the packages'
    ``__init__`` files on the way."""
    todo, seen = [stage], set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        for parent in f.relative_to(ROOT).parents:
            init = ROOT / parent / "__init__.py"
            if init.is_file() and parent != Path("."):
                todo.append(init)
        todo.extend(study_imports(f))
    return seen


def templates(files: set[Path]) -> set[Path]:
    """The report templates the modules read: their module-level ``*TEMPLATE`` paths."""
    out = set()
    # Not the stage modules: they read no template, and importing one sets its process-wide
    # environment (BLAS threads) in this test process.
    for f in (f for f in files if not _dotted(f).startswith("study.stages")):
        mod = importlib.import_module(_dotted(f))
        for name, value in vars(mod).items():
            if name.endswith("TEMPLATE") and isinstance(value, Path):
                out.add(value.resolve())
    return out


def required_deps(stage: Path) -> set[str]:
    """The study deps a stage needs, as dvc.yaml writes them."""
    files = closure(stage)
    out = set()
    for f in files | templates(files):
        rel = f.relative_to(ROOT).as_posix()
        folder = next((d for d in FOLDER_DEPS if rel.startswith(d + "/")), None)
        out.add(folder or rel)
    return out


def dvc_stages() -> dict:
    return yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]


def stage_module(name: str, stage: dict) -> str:
    """The ``study.stages`` module a dvc stage runs: its own name, or for a stage that runs
    one part of a shared main (``viewer_main``, ``viewer_ocp``: ``viewer``) the name before
    the last underscore; its docstring must name the stage."""
    cmd = stage["cmd"].split()
    assert cmd[:2] == ["python", "-m"] and cmd[2].startswith("study.stages."), name
    module = cmd[2].removeprefix("study.stages.")
    if module != name:
        assert name.rsplit("_", 1)[0] == module, f"stage {name} runs study.stages.{module}"
        assert f"``{name}``" in (STUDY / "stages" / f"{module}.py").read_text(), name
    return module


def test_each_stage_is_one_main_and_imports_no_other_stage():
    assert {p.stem for p in STAGES} >= {
        "ivp", "ivp_report", "bvp", "bvp_report", "report", "grids", "grids_bvp",
        "grids_report", "ocp", "ocp_report", "crosscheck", "crosscheck_report", "viewer", "fmu",
    }  # fmt: skip
    for path in STAGES:
        tree = ast.parse(path.read_text())
        funcs = [n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))]
        assert funcs == ["main"], f"{path.name} defines {funcs}: library code belongs outside"
        for module, _, _ in _imports(tree):
            assert not module.startswith("study.stages"), f"{path.name} imports {module}"


def test_every_stage_module_is_a_dvc_stage():
    """Nothing in study/stages is anything but a dvc stage (on-demand CLIs live with their
    study: ``python -m study.grids.member``, ``python -m study.params``)."""
    assert {p.stem for p in STAGES} == {stage_module(n, st) for n, st in dvc_stages().items()}


def test_no_private_name_is_imported_across_study_modules():
    for path in sorted(STUDY.rglob("*.py")):
        for module, names, _ in _imports(ast.parse(path.read_text())):
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            assert not private, f"{path.relative_to(ROOT)} imports {private} from {module}"


def test_the_validator_imports_no_solver():
    """``import study.params`` in a fresh interpreter loads no study module outside
    study/params, and neither CasADi nor scipy."""
    code = (
        "import sys, study.params; print(sorted(m for m in sys.modules if m.startswith('study.')"
        " or m.split('.')[0] in ('casadi', 'scipy')))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    loaded = eval(r.stdout)  # noqa: S307 (our own printed list)
    assert [m for m in loaded if not m.startswith("study.params")] == [], loaded


def test_dvc_stages_run_study_stages_and_their_deps_cover_their_imports():
    stages = dvc_stages()
    for name, st in stages.items():
        deps = set(st["deps"])
        assert "fmu_src" in deps, name
        need = required_deps(STUDY / "stages" / f"{stage_module(name, st)}.py")
        missing = sorted(need - deps)
        assert not missing, f"stage {name}: add to its deps in dvc.yaml: {missing}"
        extra = sorted(d for d in deps if d.startswith("study") and d not in need)
        assert not extra, f"stage {name}: deps it does not import: {extra}"
        for d in deps:
            assert (ROOT / d).exists() or d.startswith("data/"), f"stage {name}: no {d}"


def test_a_report_template_is_a_dep_of_its_report_stage_only():
    """Editing a study's report template reruns that study's report stage, nothing else."""
    stages = dvc_stages()
    tpl = sorted(STUDY.rglob("*.md"))
    assert len(tpl) >= 6
    for path in tpl:
        rel = path.relative_to(ROOT).as_posix()
        users = sorted(n for n, st in stages.items() if rel in st["deps"])
        study = path.relative_to(STUDY).parts[0]
        want = {"report": ["report"], "viewer": ["viewer_main", "viewer_ocp"]}.get(
            study, [f"{study}_report"]
        )
        assert users == want, (rel, users)


if __name__ == "__main__":
    for name, st in dvc_stages().items():
        print(f"{name}:")
        for d in sorted(required_deps(STUDY / "stages" / f"{stage_module(name, st)}.py")):
            print(f"  - {d}")

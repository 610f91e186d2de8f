"""Load and validate ``params.yaml``: every number of the study, checked before any output.

Each top-level section has a validator in ``SECTIONS`` that receives the raw mapping and its
key path and returns a frozen dataclass, or raises ``ParamsError`` naming the full key path
(for example ``bvp.cases.II-3.tf``). Other packages register their own sections::

    from study.config import SECTIONS
    SECTIONS["grids"] = validate_grids      # (raw: dict, path: str) -> frozen dataclass

``load_params`` rejects unknown keys everywhere, so a typo never silently falls back to a
default. Angles may be written as numbers or as ``pi``-expressions (``pi/4``, ``3pi/4``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import arm3
import yaml


class ParamsError(ValueError):
    """A bad ``params.yaml``; the message starts with the offending key path."""

    def __init__(self, path: str, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path = path


# ---------------------------------------------------------------- primitive readers

_PI = re.compile(r"^\s*(?:(\d+(?:\.\d*)?)\s*\*?\s*)?pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$")
IVP_ID = re.compile(r"^I-[1-9][0-9]*$")
BVP_ID = re.compile(r"^II-[1-9][0-9]*$")


def mapping(raw: Any, path: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
    """``raw`` as a dict with only ``allowed`` keys and all ``required`` ones."""
    if not isinstance(raw, Mapping):
        raise ParamsError(path, f"must be a mapping, got {type(raw).__name__}")
    for key in raw:
        if key not in allowed:
            raise ParamsError(
                f"{path}.{key}", f"unknown key (allowed: {', '.join(sorted(allowed))})"
            )
    for key in sorted(required):
        if key not in raw:
            raise ParamsError(f"{path}.{key}", "missing required key")
    return dict(raw)


def number(raw: Any, path: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite float; ``pi``-expressions are accepted. ``positive``: > 0; ``nonneg``: >= 0."""
    if isinstance(raw, str):
        m = _PI.match(raw)
        if not m:
            raise ParamsError(path, f"must be a number or k*pi/d, got {raw!r}")
        value = float(m.group(1) or 1.0) * math.pi / float(m.group(2) or 1.0)
    elif isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise ParamsError(path, f"must be a number, got {raw!r}")
    else:
        value = float(raw)
    if not math.isfinite(value):
        raise ParamsError(path, f"must be finite, got {raw!r}")
    if positive and value <= 0.0:
        raise ParamsError(path, f"must be > 0, got {raw!r}")
    if nonneg and value < 0.0:
        raise ParamsError(path, f"must be >= 0, got {raw!r}")
    return value


def integer(raw: Any, path: str, *, minimum: int) -> int:
    """An int >= ``minimum``."""
    if isinstance(raw, bool) or not isinstance(raw, int):
        raise ParamsError(path, f"must be an integer, got {raw!r}")
    if raw < minimum:
        raise ParamsError(path, f"must be >= {minimum}, got {raw!r}")
    return raw


def boolean(raw: Any, path: str) -> bool:
    """A YAML boolean."""
    if not isinstance(raw, bool):
        raise ParamsError(path, f"must be true or false, got {raw!r}")
    return raw


def vector3(raw: Any, path: str) -> tuple[float, float, float]:
    """Three numbers (angles [rad] or rates [rad/s])."""
    if not isinstance(raw, (list, tuple)) or len(raw) != 3:
        raise ParamsError(path, f"must be a list of 3 numbers, got {raw!r}")
    return tuple(number(v, f"{path}[{i}]") for i, v in enumerate(raw))


def choice(raw: Any, path: str, options: tuple[str, ...]) -> str:
    """One of ``options``."""
    if raw not in options:
        raise ParamsError(path, f"must be one of {list(options)}, got {raw!r}")
    return raw


def str_list(raw: Any, path: str, options: tuple[str, ...]) -> tuple[str, ...]:
    """A non-empty list of distinct entries of ``options``."""
    if not isinstance(raw, list) or not raw:
        raise ParamsError(path, f"must be a non-empty list, got {raw!r}")
    out = tuple(choice(v, f"{path}[{i}]", options) for i, v in enumerate(raw))
    if len(set(out)) != len(out):
        raise ParamsError(path, f"has duplicates: {raw!r}")
    return out


def time_span(raw: dict, path: str) -> tuple[float, float]:
    """(t0, tf) [s] with tf - t0 > 0."""
    t0 = number(raw.get("t0", 0.0), f"{path}.t0")
    tf = number(raw["tf"], f"{path}.tf")
    if not tf - t0 > 0.0:
        raise ParamsError(f"{path}.tf", f"time span tf - t0 must be > 0 s, got {tf} - {t0}")
    return t0, tf


# ---------------------------------------------------------------- sections


@dataclass(frozen=True)
class StudySettings:
    """``study``: record_wall_time (false makes every output byte-reproducible);
    mcap (write MCAP logs)."""

    record_wall_time: bool = False
    mcap: bool = True


def validate_study(raw: dict, path: str) -> StudySettings:
    raw = mapping(raw, path, {"record_wall_time", "mcap"})
    return StudySettings(
        record_wall_time=boolean(raw.get("record_wall_time", False), f"{path}.record_wall_time"),
        mcap=boolean(raw.get("mcap", True), f"{path}.mcap"),
    )


def validate_body(raw: dict, path: str) -> arm3.ArmParameters:
    """``body``: ArmParameters fields (SI units); ``convention`` is chosen per run, not here."""
    names = set(arm3.UNITS)
    raw = mapping(raw or {}, path, names)
    values = {k: number(v, f"{path}.{k}") for k, v in raw.items()}
    try:
        return arm3.ArmParameters(**values)
    except ValueError as exc:
        field_name = str(exc).split(" ", 1)[0]
        raise ParamsError(f"{path}.{field_name}", str(exc)) from None


@dataclass(frozen=True)
class IvpCase:
    """One Table I row: output grid linspace(t0, tf, n) [s], initial state [rad, rad/s]."""

    case: str
    t0: float
    tf: float
    n: int
    theta0: tuple[float, float, float]
    omega0: tuple[float, float, float]
    paper: str = ""
    figure: str = ""


@dataclass(frozen=True)
class Ode45Settings:
    """The ode45-like comparison run: tolerances and MATLAB's minimum step 16 eps |t|."""

    rtol: float = 1e-3
    atol: float = 1e-6
    scipy_rk45: bool = True


@dataclass(frozen=True)
class IvpSettings:
    """``ivp``: integrator tolerances for the FMU and library runs, conventions, cases."""

    rtol: float
    atol: float
    conventions: tuple[str, ...]
    ode45: Ode45Settings
    cases: tuple[IvpCase, ...]


def _ivp_case(case: str, raw: Any, path: str) -> IvpCase:
    if not IVP_ID.match(str(case)):
        raise ParamsError(path, f"unknown case id {case!r}: Table I cases are named I-1, I-2, ...")
    raw = mapping(raw, path, {"t0", "tf", "n", "theta0", "omega0", "paper", "figure"}, {"tf", "n"})
    t0, tf = time_span(raw, path)
    return IvpCase(
        case=case,
        t0=t0,
        tf=tf,
        n=integer(raw["n"], f"{path}.n", minimum=2),
        theta0=vector3(raw.get("theta0", [0, 0, 0]), f"{path}.theta0"),
        omega0=vector3(raw.get("omega0", [0, 0, 0]), f"{path}.omega0"),
        paper=str(raw.get("paper", "")),
        figure=str(raw.get("figure", "")),
    )


def validate_ivp(raw: dict, path: str) -> IvpSettings:
    raw = mapping(raw, path, {"rtol", "atol", "conventions", "ode45", "cases"}, {"cases"})
    o = mapping(raw.get("ode45", {}), f"{path}.ode45", {"rtol", "atol", "scipy_rk45"})
    ode45 = Ode45Settings(
        rtol=number(o.get("rtol", 1e-3), f"{path}.ode45.rtol", positive=True),
        atol=number(o.get("atol", 1e-6), f"{path}.ode45.atol", positive=True),
        scipy_rk45=boolean(o.get("scipy_rk45", True), f"{path}.ode45.scipy_rk45"),
    )
    cases = mapping(raw["cases"], f"{path}.cases", set(raw["cases"] or {}))
    if not cases:
        raise ParamsError(f"{path}.cases", "must list at least one case")
    return IvpSettings(
        rtol=number(raw.get("rtol", 1e-10), f"{path}.rtol", positive=True),
        atol=number(raw.get("atol", 1e-10), f"{path}.atol", positive=True),
        conventions=str_list(
            raw.get("conventions", list(arm3.CONVENTIONS)), f"{path}.conventions", arm3.CONVENTIONS
        ),
        ode45=ode45,
        cases=tuple(_ivp_case(k, v, f"{path}.cases.{k}") for k, v in cases.items()),
    )


@dataclass(frozen=True)
class Guess:
    """A constant initial guess: theta [rad], omega [rad/s]."""

    name: str
    theta: tuple[float, float, float]
    omega: tuple[float, float, float]


@dataclass(frozen=True)
class BvpCase:
    """One Table II row: theta(t0) = theta0, theta(tf) = thetaf [rad], mesh of n points."""

    case: str
    t0: float
    tf: float
    n: int
    theta0: tuple[float, float, float]
    thetaf: tuple[float, float, float]
    guess: Guess
    paper: str = ""
    figure: str = ""


@dataclass(frozen=True)
class BvpSettings:
    """``bvp``: collocation tol/max_nodes, shooting tol/max_iter, phase counts, extra guesses."""

    collocation_tol: float
    max_nodes: int
    shooting_tol: float
    max_iter: int
    phases: tuple[int, ...]
    guesses: tuple[Guess, ...]
    cases: tuple[BvpCase, ...]
    verify_rtol: float = 1e-10
    verify_atol: float = 1e-10


def _guess(name: str, raw: Any, path: str) -> Guess:
    raw = mapping(raw, path, {"theta", "omega"}, {"theta", "omega"})
    return Guess(
        name, vector3(raw["theta"], f"{path}.theta"), vector3(raw["omega"], f"{path}.omega")
    )


def _bvp_case(case: str, raw: Any, path: str) -> BvpCase:
    if not BVP_ID.match(str(case)):
        raise ParamsError(path, f"unknown case id {case!r}: Table II cases are named II-1, ...")
    allowed = {"t0", "tf", "n", "theta0", "thetaf", "guess_theta", "guess_omega", "paper", "figure"}
    raw = mapping(raw, path, allowed, {"tf", "n", "thetaf"})
    t0, tf = time_span(raw, path)
    guess = Guess(
        "paper",
        vector3(raw.get("guess_theta", [0, 0, 0]), f"{path}.guess_theta"),
        vector3(raw.get("guess_omega", [1, 1, 1]), f"{path}.guess_omega"),
    )
    return BvpCase(
        case=case,
        t0=t0,
        tf=tf,
        n=integer(raw["n"], f"{path}.n", minimum=2),
        theta0=vector3(raw.get("theta0", [0, 0, 0]), f"{path}.theta0"),
        thetaf=vector3(raw["thetaf"], f"{path}.thetaf"),
        guess=guess,
        paper=str(raw.get("paper", "")),
        figure=str(raw.get("figure", "")),
    )


def validate_bvp(raw: dict, path: str) -> BvpSettings:
    allowed = {
        "collocation_tol",
        "max_nodes",
        "shooting_tol",
        "max_iter",
        "phases",
        "guesses",
        "cases",
        "verify_rtol",
        "verify_atol",
    }
    raw = mapping(raw, path, allowed, {"cases"})
    phases_raw = raw.get("phases", [1])
    if not isinstance(phases_raw, list) or not phases_raw:
        raise ParamsError(f"{path}.phases", f"must be a non-empty list, got {phases_raw!r}")
    phases = tuple(integer(v, f"{path}.phases[{i}]", minimum=1) for i, v in enumerate(phases_raw))
    guesses_raw = mapping(raw.get("guesses", {}), f"{path}.guesses", set(raw.get("guesses") or {}))
    if "paper" in guesses_raw:
        raise ParamsError(f"{path}.guesses.paper", "the name 'paper' is the case's own guess")
    cases = mapping(raw["cases"], f"{path}.cases", set(raw["cases"] or {}))
    if not cases:
        raise ParamsError(f"{path}.cases", "must list at least one case")
    return BvpSettings(
        collocation_tol=number(
            raw.get("collocation_tol", 1e-6), f"{path}.collocation_tol", positive=True
        ),
        max_nodes=integer(raw.get("max_nodes", 20000), f"{path}.max_nodes", minimum=10),
        shooting_tol=number(raw.get("shooting_tol", 1e-10), f"{path}.shooting_tol", positive=True),
        max_iter=integer(raw.get("max_iter", 50), f"{path}.max_iter", minimum=1),
        phases=phases,
        guesses=tuple(_guess(k, v, f"{path}.guesses.{k}") for k, v in guesses_raw.items()),
        cases=tuple(_bvp_case(k, v, f"{path}.cases.{k}") for k, v in cases.items()),
        verify_rtol=number(raw.get("verify_rtol", 1e-10), f"{path}.verify_rtol", positive=True),
        verify_atol=number(raw.get("verify_atol", 1e-10), f"{path}.verify_atol", positive=True),
    )


@dataclass(frozen=True)
class ReportSettings:
    """``report``: which case runs become which paper figure (figure id -> case id)."""

    figures: tuple[tuple[str, str], ...] = ()
    dpi: int = 110


def validate_report(raw: dict, path: str) -> ReportSettings:
    raw = mapping(raw or {}, path, {"figures", "dpi"})
    figs = mapping(raw.get("figures", {}), f"{path}.figures", set(raw.get("figures") or {}))
    for k, v in figs.items():
        if not isinstance(v, str):
            raise ParamsError(f"{path}.figures.{k}", f"must be a case id, got {v!r}")
    return ReportSettings(
        figures=tuple(figs.items()), dpi=integer(raw.get("dpi", 110), f"{path}.dpi", minimum=30)
    )


SECTIONS: dict[str, Callable[[dict, str], Any]] = {
    "study": validate_study,
    "body": validate_body,
    "ivp": validate_ivp,
    "bvp": validate_bvp,
    "report": validate_report,
}
REQUIRED = ("study", "body", "ivp", "bvp", "report")

from study.grids.config import validate_grids  # noqa: E402  (the grids section, issue 5)

SECTIONS["grids"] = validate_grids


@dataclass(frozen=True)
class Params:
    """Validated ``params.yaml``: ``params.ivp``, ``params.bvp``, ... (one per section)."""

    sections: dict = field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["sections"][name]
        except KeyError:
            raise AttributeError(name) from None

    def case_ids(self) -> tuple[str, ...]:
        """Every defined case id, Table I then Table II."""
        return tuple(c.case for c in self.ivp.cases) + tuple(c.case for c in self.bvp.cases)


def validate(raw: Any, source: str = "params.yaml") -> Params:
    """Validate a parsed params mapping; raises ``ParamsError`` naming the key path."""
    if not isinstance(raw, Mapping):
        raise ParamsError(source, "top level must be a mapping")
    mapping(raw, "params", set(SECTIONS), set(REQUIRED))
    params = Params({name: SECTIONS[name](raw[name], name) for name in raw})
    known = set(params.case_ids())
    for fig, case in params.report.figures:
        if case not in known:
            raise ParamsError(f"report.figures.{fig}", f"unknown case id {case!r}")
    # Cross-section references are checked here too, so that check_params catches them before
    # dvc starts (a stage would otherwise fail after earlier stages wrote their outputs).
    grids = params.sections.get("grids")
    if grids is not None:
        for path, ids, table in (
            ("grids.cases", grids.cases, params.ivp.cases),
            ("grids.bvp.cases", grids.bvp.cases, params.bvp.cases),
        ):
            defined = {c.case for c in table}
            for i, cid in enumerate(ids):
                if cid not in defined:
                    raise ParamsError(
                        f"{path}[{i}]",
                        f"unknown case id {cid!r} (not defined in {table_name(path)})",
                    )
    return params


def table_name(path: str) -> str:
    """The section that defines the case ids a grid key refers to."""
    return "bvp.cases" if path.startswith("grids.bvp") else "ivp.cases"


def load_params(path: str | Path) -> Params:
    """Read and validate ``params.yaml`` at ``path``. Call this before writing anything."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParamsError(str(path), f"cannot read: {exc}") from None
    return validate(raw, str(path))
